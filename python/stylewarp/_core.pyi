"""Type stubs of the Rust extension module `stylewarp._core`."""

import numpy as np
from numpy.typing import ArrayLike, NDArray

__version__: str

class StylewarpError(ValueError):
    """Base class of stylewarp's errors."""

class InvalidInputError(StylewarpError):
    """Empty, non-finite, wrongly shaped or out-of-range input."""

class InfeasibleAlignmentError(StylewarpError):
    """The window or step rule admits no warping path."""

class NotConvergedError(StylewarpError):
    """An iterative estimate (e.g. a joint's Karcher mean rotation) did not converge."""

def linearize(
    q: ArrayLike, means: ArrayLike | None = None
) -> tuple[NDArray[np.float64], NDArray[np.float64]]:
    """Rotation-vector features of joint rotations about each joint's mean rotation.

    ``q``: (n_frames, n_joints, 4) unit quaternions, scalar last (x, y, z, w); signs do not matter, near-unit
    quaternions (norm within 1e-3) are normalised. ``means``: optional (n_joints, 4) mean rotations (e.g. a
    reference take's) so that several takes share one space; fitted on ``q`` when omitted (Markley's mean
    refined by Karcher iterations to 1e-12 rad). Returns ``(features, means)``: features (n_frames,
    3*n_joints), columns 3j..3j+2 = rotation vector of ``means[j]^-1 * q[:, j]`` (as scipy's
    ``Rotation.as_rotvec``); means (n_joints, 4) with w >= 0. Raises ``InvalidInputError`` (a ValueError) on
    NaN, non-unit quaternions (naming frame and joint) or wrong shapes; ``NotConvergedError`` if a mean
    does not converge. The GIL is released.
    """

def delinearize(features: ArrayLike, means: ArrayLike) -> NDArray[np.float64]:
    """Quaternions (n_frames, n_joints, 4), scalar last, from ``linearize``'s features and means.

    ``q[:, j] = means[j] * exp(features[:, 3j:3j+3])``: the exact inverse of ``linearize`` up to the sign of
    each quaternion. Raises ``InvalidInputError`` on NaN or mismatched shapes. The GIL is released.
    """

class MalformedFileError(StylewarpError):
    """A motion file (BVH, npz) does not follow its format; the message names the line and the problem."""

def parse_number_table(text: str, first_line: int, n_rows: int, n_cols: int) -> NDArray[np.float64]:
    """Whitespace-separated numbers as an (n_rows, n_cols) array: one row per non-blank line, exact counts.

    ``first_line`` is the 1-based file line of the text's first line, used in ``MalformedFileError``
    messages (truncated data, wrong frame count, non-numeric or non-finite values). The GIL is released.
    """

def intrinsic_euler_to_quaternions(angles: NDArray[np.float64], order: str) -> NDArray[np.float64]:
    """Quaternions (m, 4), scalar last, of intrinsic Euler angles (m, len(order)) in degrees.

    ``order`` is 1 to 3 upper-case axes, e.g. ``"ZXY"``, as scipy's ``Rotation.from_euler(order, angles,
    degrees=True)``. The GIL is released.
    """

DEFAULT_ROTATION_TOLERANCE_DEG: float
DEFAULT_POSITION_TOLERANCE: float

def quaternions_to_intrinsic_euler(
    quaternions: NDArray[np.float64], order: str
) -> tuple[NDArray[np.float64], NDArray[np.float64]]:
    """Nearest intrinsic Euler angles in degrees (m, len(order)) of quaternions (m, 4), and per quaternion
    the residual in degrees (m,), 0 when ``order`` (0 to 3 distinct upper-case axes) can represent it.

    The inverse of ``intrinsic_euler_to_quaternions``. The GIL is released.
    """

def format_motion_block(
    quaternions: NDArray[np.float64],
    positions: NDArray[np.float64],
    offsets: NDArray[np.float64],
    joint_order: list[int],
    names: list[str],
    channels: list[list[str]],
    rotation_tolerance: float,
    position_tolerance: float,
) -> tuple[bytes, float]:
    """The MOTION data lines of a BVH file, and the largest rotation (degrees) dropped to write them.

    Joints are written in ``joint_order``; numbers shortest-round-trip. ``InvalidInputError`` names the joint
    and frame of a rotation or translation the channels cannot hold within the tolerances. The GIL is
    released.
    """

def dtw(
    x: NDArray[np.float64],
    y: NDArray[np.float64],
    *,
    band: int | None = None,
    lo: NDArray[np.int64] | None = None,
    hi: NDArray[np.int64] | None = None,
    max_run: int | None = None,
    slope_weight: float | None = None,
    slope_weight_mode: str = "local",
) -> tuple[NDArray[np.int64], float, float]:
    """Windowed DTW of x (n, d) and y (m, d): (path (K, 2) int64, cost, distance). Use ``stylewarp.dtw``."""

def fastdtw(
    x: NDArray[np.float64], y: NDArray[np.float64], radius: int = 1
) -> tuple[NDArray[np.int64], float, float]:
    """FastDTW of x (n, d) and y (m, d): (path, cost, distance). Use ``stylewarp.fastdtw``."""

def adaptive_dtw(
    x: NDArray[np.float64],
    y: NDArray[np.float64],
    radius: int = 10,
    schedule: str = "runs",
    max_run: int = 2,
    slope_weight: float = 1.0,
    slope_increment: float = 1.0,
    slope_weight_mode: str = "accumulated",
    compensation_passes: int = 2,
    compensation_sigma: float = 8.0,
) -> tuple[NDArray[np.int64], float, float]:
    """Adaptive DTW of x and y: (path, cost, distance). Use ``stylewarp.adaptive_dtw``."""

def align_batch(
    xs: list[NDArray[np.float64]],
    ys: list[NDArray[np.float64]],
    method: str = "adaptive",
    threads: int | None = None,
    *,
    radius: int | None = None,
    band: int | None = None,
    schedule: str = "runs",
    max_run: int | None = None,
    slope_weight: float | None = None,
    slope_increment: float = 1.0,
    slope_weight_mode: str | None = None,
    compensation_passes: int = 2,
    compensation_sigma: float = 8.0,
) -> list[tuple[NDArray[np.int64], float, float]]:
    """Aligns every pair in parallel: a list of (path, cost, distance). Use ``stylewarp.align_batch``."""
