"""Type stubs of the Rust extension module `stylewarp._core` (its classes and errors are re-exported by
`stylewarp`, whose module they name)."""

from typing import Any, ClassVar, Literal

import numpy as np
from numpy.typing import ArrayLike, NDArray

from stylewarp._alignment import Alignment

__version__: str

class StylewarpError(ValueError):
    """Base class of stylewarp's errors."""

class InvalidInputError(StylewarpError):
    """Empty, non-finite, wrongly typed or shaped input, or a parameter out of range."""

class InfeasibleAlignmentError(StylewarpError):
    """The window or step rule admits no warping path."""

class NotConvergedError(StylewarpError):
    """An iterative estimate (e.g. a joint's Karcher mean rotation) did not converge."""

class MalformedFileError(StylewarpError):
    """A motion file (BVH, npz) does not follow its format; the message names the line and the problem."""

def _sample_errors() -> list[tuple[str, StylewarpError]]:
    """One exception per core error variant, by variant name (for the mapping test)."""

class Dtw:
    """Exact windowed DTW: classic, banded, run-limited (exact) or slope-weighted; Euclidean or squared
    Euclidean local cost."""

    parameters: ClassVar[list[str]]
    def __init__(
        self,
        *,
        band: int | None = None,
        max_run: int | None = None,
        slope_weight: float | None = None,
        slope_weight_mode: str | None = None,
        open_begin: bool | None = None,
        open_end: bool | None = None,
        metric: Literal["euclidean", "sqeuclidean"] | None = None,
    ) -> None: ...
    @property
    def name(self) -> str: ...
    @property
    def band(self) -> int | None: ...
    @property
    def open_begin(self) -> bool: ...
    @property
    def open_end(self) -> bool: ...
    @property
    def metric(self) -> Literal["euclidean", "sqeuclidean"]: ...
    @property
    def max_run(self) -> int | None: ...
    @property
    def slope_weight(self) -> float | None: ...
    @property
    def slope_weight_mode(self) -> str | None: ...
    def to_dict(self) -> dict[str, Any]: ...
    @classmethod
    def from_dict(cls, data: dict[str, Any]) -> Dtw: ...
    def align(self, x: ArrayLike, y: ArrayLike, *, memory_limit: int | None = None) -> Alignment: ...

class Repetitions:
    """Repetition-aware alignment: JumpDTW over the other take's cycles (skip or repeat whole cycles)."""

    parameters: ClassVar[list[str]]
    def __init__(
        self,
        *,
        velocity_sigma: float | None = None,
        jump_penalty: float | None = None,
        slope_weight: float | None = None,
        map_sigma: float | None = None,
        min_period: float | None = None,
        max_period: float | None = None,
        cycle_threshold: float | None = None,
        rest_share: float | None = None,
        splice_blend: float | None = None,
    ) -> None: ...
    @property
    def name(self) -> str: ...
    @property
    def velocity_sigma(self) -> float: ...
    @property
    def jump_penalty(self) -> float: ...
    @property
    def slope_weight(self) -> float: ...
    @property
    def map_sigma(self) -> float: ...
    @property
    def min_period(self) -> float: ...
    @property
    def max_period(self) -> float: ...
    @property
    def cycle_threshold(self) -> float: ...
    @property
    def rest_share(self) -> float: ...
    @property
    def splice_blend(self) -> float: ...
    def to_dict(self) -> dict[str, Any]: ...
    @classmethod
    def from_dict(cls, data: dict[str, Any]) -> Repetitions: ...
    def align(self, x: ArrayLike, y: ArrayLike, *, memory_limit: int | None = None) -> Alignment: ...

class FastDtw:
    """FastDTW with a search radius."""

    parameters: ClassVar[list[str]]
    def __init__(self, *, radius: int | None = None) -> None: ...
    @property
    def name(self) -> str: ...
    @property
    def radius(self) -> int: ...
    def to_dict(self) -> dict[str, Any]: ...
    @classmethod
    def from_dict(cls, data: dict[str, Any]) -> FastDtw: ...
    def align(self, x: ArrayLike, y: ArrayLike, *, memory_limit: int | None = None) -> Alignment: ...

class Adaptive:
    """Adaptive DTW: multi-level, per-level step rule, style compensation."""

    parameters: ClassVar[list[str]]
    def __init__(
        self,
        *,
        radius: int | None = None,
        max_run: int | None = None,
        compensation_passes: int | None = None,
        compensation_sigma: float | None = None,
    ) -> None: ...
    @staticmethod
    def paper(
        *,
        k0: float | None = None,
        increment: float | None = None,
        mode: str | None = None,
        radius: int | None = None,
        compensation_passes: int | None = None,
        compensation_sigma: float | None = None,
    ) -> Adaptive: ...
    @property
    def name(self) -> str: ...
    @property
    def schedule(self) -> str: ...
    @property
    def radius(self) -> int: ...
    @property
    def max_run(self) -> int | None: ...
    @property
    def k0(self) -> float | None: ...
    @property
    def increment(self) -> float | None: ...
    @property
    def mode(self) -> str | None: ...
    @property
    def compensation_passes(self) -> int: ...
    @property
    def compensation_sigma(self) -> float: ...
    def to_dict(self) -> dict[str, Any]: ...
    @classmethod
    def from_dict(cls, data: dict[str, Any]) -> Adaptive: ...
    def align(self, x: ArrayLike, y: ArrayLike, *, memory_limit: int | None = None) -> Alignment: ...

def as_method(
    value: Velocity | Dtw | FastDtw | Adaptive | Repetitions | str,
) -> Velocity | Dtw | FastDtw | Adaptive | Repetitions:
    """The method object of a method object (itself) or of a method name (with its defaults)."""

def method_from_dict(data: dict[str, Any]) -> Velocity | Dtw | FastDtw | Adaptive | Repetitions:
    """The method object a method's ``to_dict()`` describes."""

def linearize(
    q: ArrayLike, means: ArrayLike | None = None
) -> tuple[NDArray[np.float64], NDArray[np.float64]]:
    """Rotation-vector features about each joint's mean rotation; use ``stylewarp.linearize``."""

def delinearize(features: ArrayLike, means: ArrayLike) -> NDArray[np.float64]:
    """Quaternions (n_frames, n_joints, 4), scalar last, from ``linearize``'s features and means.

    ``q[:, j] = means[j] * exp(features[:, 3j:3j+3])``: the exact inverse of ``linearize`` up to the sign of
    each quaternion. Raises ``InvalidInputError`` on NaN or mismatched shapes. The GIL is released.
    """

def grouped_means(
    q: ArrayLike, matches: NDArray[np.int64], n_groups: int, weights: NDArray[np.float64] | None = None
) -> tuple[NDArray[np.float64], NDArray[np.float64]]:
    """Karcher means ``(n_groups, n_joints, 4)`` of each joint over the rows ``q[row]`` matched to each group
    (``matches``: ``(n_matches, 2)`` int64 pairs ``(group, row)``; ``weights``: one per match, or equal) and
    the spreads ``(n_groups, n_joints)``, the (weighted) mean geodesic distance (rad) of those rotations to
    their mean. Used by ``stylewarp.average_motion`` and ``stylewarp.blend``."""

def parse_number_table(text: str, first_line: int, n_rows: int, n_cols: int) -> NDArray[np.float64]:
    """Whitespace-separated numbers as an (n_rows, n_cols) array: one row per non-blank line, exact counts."""

def read_bvh_bytes(
    data: bytes,
) -> tuple[
    list[str],
    NDArray[np.int64],
    NDArray[np.float64],
    list[list[str]],
    list[tuple[int, NDArray[np.float64]]],
    float,
    NDArray[np.float64],
    NDArray[np.float64],
    float,
    tuple[int, int],
]:
    """A whole BVH file: names, parents, offsets, channels, End Sites, frame time, quaternions, translations,
    largest |norm - 1|, and (byte offset, line) of the first MOTION data line; MalformedFileError names the
    line and the problem."""

#: The most frames a BVH file may declare.
BVH_MAX_FRAMES: int
#: The most joint-frames (frames × joints) a BVH file may hold.
BVH_MAX_JOINT_FRAMES: int
#: The range of a BVH file's ``Frame Time:`` in seconds.
BVH_FRAME_TIME_RANGE: tuple[float, float]

def forward_kinematics_world(
    parents: list[int], order: list[int], local_q: NDArray[np.float64], local_t: NDArray[np.float64]
) -> tuple[NDArray[np.float64], NDArray[np.float64]]:
    """World positions (n, J, 3) and rotations (n, J, 4) from local unit rotations and translations, joint by
    joint in ``order`` (parents first)."""

def hip_frame(
    parents: list[int],
    order: list[int],
    quaternions: NDArray[np.float64],
    translations: NDArray[np.float64],
    hips: int,
) -> tuple[NDArray[np.float64], tuple[float, float, float]]:
    """Hip-relative world positions (n, J, 3) of a take (local rotations normalised, forward kinematics in
    ``order``, minus joint ``hips``) and the mean over frames of the hips' world rotation applied to +Z."""

_Prepared = tuple[NDArray[np.float64], tuple[int, int], int]

def velocity_prepare(method: Velocity, take: Any, coords: NDArray[np.float64] | None = None) -> _Prepared:
    """A Motion's velocity features (n, d), active span and columns per joint under ``method``."""

def velocity_map(
    method: Velocity,
    reference: _Prepared,
    other: _Prepared,
    x: NDArray[np.float64] | None = None,
    y: NDArray[np.float64] | None = None,
    rest_tempo: float | None = 1.0,
    memory_limit: int | None = None,
) -> tuple[NDArray[np.float64], NDArray[np.float64], NDArray[np.int64], float]:
    """Smoothed time map, raw time map, velocity DTW path (whole takes) and its cost of two prepared takes."""

def velocity_series(
    method: Velocity, x: NDArray[np.float64], y: NDArray[np.float64], memory_limit: int | None = None
) -> tuple[NDArray[np.float64], NDArray[np.int64], float, float]:
    """The velocity method on two series: time map, the path it follows, cost, distance."""

def motion_velocity(take: Any, sigma: float) -> tuple[NDArray[np.float64], NDArray[np.float64]]:
    """A Motion's velocity features (n, 3J) and mean joint speed (n,)."""

def gaussian_filter(values: NDArray[np.float64], sigma: float, order: int) -> NDArray[np.float64]:
    """``gaussian_filter1d(values, sigma, axis=0, order=order, mode="nearest")`` of an (n, d) array."""

def series_velocity(series: NDArray[np.float64], sigma: float) -> NDArray[np.float64]:
    """The velocity of an (n, d) series scaled to unit mean spread."""

def derivative(series: NDArray[np.float64], sigma: float) -> NDArray[np.float64]:
    """The velocity of an (n, d) series (Gaussian derivative; central differences for sigma 0)."""

def active_span(speed: NDArray[np.float64], share: float) -> tuple[int, int]:
    """First and last frame whose speed reaches ``share`` of its 95th percentile."""

def activity_weighted(
    reference: NDArray[np.float64], other: NDArray[np.float64], power: float, group: int, common_scale: bool = False
) -> tuple[NDArray[np.float64], NDArray[np.float64]]:
    """Both takes' features weighted by the reference's RMS speed per group of columns to ``power``, each scaled
    to unit mean spread (``common_scale``: both by the weighted reference's spread)."""

def smooth_time_map(time_map: NDArray[np.float64], sigma: float, m: int | None = None) -> NDArray[np.float64]:
    """The map smoothed (point reflection at the ends), monotone, clipped to [0, m - 1]."""

def span_time_map(
    active_map: NDArray[np.float64],
    span: tuple[int, int],
    n: int,
    m: int,
    sigma: float,
    rest_tempo: float | None,
) -> NDArray[np.float64]:
    """The full time map from the active spans' map."""

def path_of_time_map(time_map: NDArray[np.float64], m: int) -> NDArray[np.int64]:
    """The warping path (K, 2) a monotone time map follows."""

def bracket_dots(quaternions: NDArray[np.float64], times: NDArray[np.float64]) -> NDArray[np.float64]:
    """Dot products (n, J) of the rotations (m, J, 4) bracketing each fractional frame of ``times`` (n,)."""

def warp_frames(
    quaternions: NDArray[np.float64],
    positions: NDArray[np.float64],
    times: NDArray[np.float64],
    dots: NDArray[np.float64],
    theta: NDArray[np.float64],
) -> tuple[NDArray[np.float64], NDArray[np.float64]]:
    """Rotations (n, J, 4) slerped (shorter arc, normalised by a Motion's rule) and translations (n, J, 3)
    lerped at ``times``, given ``bracket_dots`` and ``theta`` = arccos(clip(|dots|, -1, 1))."""

def intrinsic_euler_to_quaternions(angles: NDArray[np.float64], order: str) -> NDArray[np.float64]:
    """Quaternions (m, 4), scalar last, of intrinsic Euler angles (m, len(order)) in degrees."""

DEFAULT_ROTATION_TOLERANCE_DEG: float
DEFAULT_POSITION_TOLERANCE: float
#: The widest Gaussian (standard deviations in frames) the crate smooths with.
MAX_SIGMA_FRAMES: float

def quaternions_to_intrinsic_euler(
    quaternions: NDArray[np.float64], order: str
) -> tuple[NDArray[np.float64], NDArray[np.float64]]:
    """Nearest intrinsic Euler angles in degrees (m, len(order)) of quaternions (m, 4), and per quaternion
    the residual in degrees (m,), 0 when ``order`` (0 to 3 distinct upper-case axes) can represent it.

    The inverse of ``intrinsic_euler_to_quaternions``. The GIL is released.
    """

def reformat_number_table(data: bytes, start: int, first_line: int, n_rows: int, n_cols: int) -> bytes:
    """The MOTION data lines of ``data[start:]`` printed again as the writer prints numbers (shortest round
    trip, one space between values, ``\\n`` after each line). MalformedFileError names a bad line."""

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

def dtw_window(
    x: NDArray[np.float64],
    y: NDArray[np.float64],
    lo: NDArray[np.int64],
    hi: NDArray[np.int64],
    method: Dtw,
    memory_limit: int | None = None,
) -> Alignment:
    """DTW inside explicit per-row column ranges; use ``stylewarp.dtw(..., window=(lo, hi))``."""

def jump_dtw(
    x: NDArray[np.float64],
    y: NDArray[np.float64],
    boundaries: NDArray[np.int64],
    penalty: float,
    slope_weight: float,
    memory_limit: int | None = None,
) -> Alignment:
    """Repetition-aware DTW (JumpDTW) over ``y``'s cycle boundaries; use ``stylewarp.Repetitions``."""

_CycleTuple = tuple[NDArray[np.int64], float, float, str]
_MapTuple = tuple[NDArray[np.int64], float, float, NDArray[np.float64]]
_Spans = tuple[tuple[int, int], tuple[int, int]] | None

def find_cycles(
    coords: NDArray[np.float64], min_period: float, max_period: float, cycle_threshold: float, min_cycles: int
) -> _CycleTuple:
    """The cycles of an (n, d) series, periods in frames: (boundaries, period, strength, reason)."""

def repetition_cycles(method: Repetitions, coords: NDArray[np.float64], frame_time: float) -> _CycleTuple:
    """The cycles ``method`` uses for a take whose pose series is ``coords``."""

def repetition_features(
    method: Repetitions, reference: Any, other: Any
) -> tuple[NDArray[np.float64], NDArray[np.float64], _Spans]:
    """The velocity features of two Motions and their active spans (None: whole takes)."""

def repetition_map(
    method: Repetitions,
    fx: NDArray[np.float64],
    fy: NDArray[np.float64],
    spans: _Spans,
    boundaries: NDArray[np.int64],
    x: NDArray[np.float64],
    y: NDArray[np.float64],
    memory_limit: int | None = None,
) -> _MapTuple:
    """The jump programme on prepared features: path, cost, distance of x and y along it, time map."""

def repetition_series(
    method: Repetitions, x: NDArray[np.float64], y: NDArray[np.float64], memory_limit: int | None = None
) -> tuple[_MapTuple, _CycleTuple]:
    """The repetition-aware method on two series: (path, cost, distance, time map) and y's cycles."""

def cycle_high_pass(c: NDArray[np.float64], lag: int) -> NDArray[np.float64]:
    """The cycle finder's high-pass of an (n, d) series at the scale of ``lag`` frames."""

def cycle_autocorrelation(c: NDArray[np.float64], lags: list[int]) -> NDArray[np.float64]:
    """The cycle finder's normalised autocorrelation at every lag."""

def uniform_filter(values: NDArray[np.float64], size: int) -> NDArray[np.float64]:
    """``uniform_filter1d(values, size, mode="nearest")`` of a 1-D array."""

def path_jumps(path: NDArray[np.int64]) -> tuple[NDArray[np.int64], NDArray[np.int64]]:
    """The cut indices (cells after every jump) and the (J, 3) jumps of a path."""

def align_batch(
    xs: list[NDArray[np.float64]],
    ys: list[NDArray[np.float64]],
    method: Velocity | Dtw | FastDtw | Adaptive | str,
    threads: int | None = None,
    memory_limit: int | None = None,
) -> list[Alignment]:
    """Aligns every pair in parallel; use ``stylewarp.align_batch``."""

def compensate(
    x: NDArray[np.float64], y: NDArray[np.float64], path: NDArray[np.int64], sigma: float
) -> NDArray[np.float64]:
    """``y`` compensated towards ``x`` along ``path`` (per-feature gain and slow offset removed)."""

def path_runs(path: NDArray[np.int64]) -> NDArray[np.int64]:
    """The runs of holds (kind 0) and skips (kind 1) of a path: ``(R, 3)`` rows of (kind, first step, steps)."""

def time_map(path: NDArray[np.int64], n: int, m: int) -> NDArray[np.float64]:
    """The monotone time map of a warping path of an n × m problem."""

def path_statistics(path: NDArray[np.int64]) -> dict[str, Any]:
    """Step counts and longest holds and skips of a warping path."""

class Velocity:
    """DTW (squared cost) on joint velocities weighted by the reference's motion, with free rests and a smoothed
    time map (compensated refinements optional)."""

    parameters: ClassVar[list[str]]
    def __init__(
        self,
        *,
        features: str | None = None,
        velocity_sigma: float | None = None,
        rest_share: float | Literal[False] | None = None,
        metric: Literal["euclidean", "sqeuclidean"] | None = None,
        joint_weight_power: float | None = None,
        refine_passes: int | None = None,
        refine_radius: int | None = None,
        max_run: int | Literal[False] | None = None,
        compensation_sigma: float | None = None,
        map_sigma: float | None = None,
    ) -> None: ...
    @property
    def name(self) -> str: ...
    @property
    def features(self) -> str: ...
    @property
    def velocity_sigma(self) -> float: ...
    @property
    def rest_share(self) -> float | None: ...
    @property
    def metric(self) -> Literal["euclidean", "sqeuclidean"]: ...
    @property
    def joint_weight_power(self) -> float: ...
    @property
    def refine_passes(self) -> int: ...
    @property
    def refine_radius(self) -> int: ...
    @property
    def max_run(self) -> int | None: ...
    @property
    def compensation_sigma(self) -> float: ...
    @property
    def map_sigma(self) -> float: ...
    def to_dict(self) -> dict[str, Any]: ...
    @classmethod
    def from_dict(cls, data: dict[str, Any]) -> Velocity: ...
    def align(self, x: ArrayLike, y: ArrayLike, *, memory_limit: int | None = None) -> Alignment: ...

def find_subsequence(
    query: NDArray[np.float64],
    long: NDArray[np.float64],
    k: int,
    band: int | None = None,
    exclusion: int | None = None,
    method: Dtw | None = None,
    prune: bool | None = None,
    memory_limit: int | None = None,
    moving: NDArray[np.bool_] | None = None,
) -> dict[str, Any]:
    """The k best non-overlapping banded open-end DTW matches of query inside long, and pruning counts; with
    ``moving`` (one bool per frame of long) only the starts that start and can end on a moving frame."""
