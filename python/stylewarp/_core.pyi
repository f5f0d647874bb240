"""Type stubs of the Rust extension module `stylewarp._core`."""

import numpy as np
import numpy.typing as npt

__version__: str

class StylewarpError(ValueError):
    """Base class of stylewarp's errors."""

class InvalidInputError(StylewarpError):
    """Empty, non-finite, wrongly shaped or out-of-range input."""

class InfeasibleAlignmentError(StylewarpError):
    """The window or step rule admits no warping path."""

def dtw(
    x: npt.NDArray[np.float64],
    y: npt.NDArray[np.float64],
    *,
    band: int | None = None,
    lo: npt.NDArray[np.int64] | None = None,
    hi: npt.NDArray[np.int64] | None = None,
    max_run: int | None = None,
    slope_weight: float | None = None,
    slope_weight_mode: str = "local",
) -> tuple[npt.NDArray[np.int64], float, float]:
    """Windowed DTW of x (n, d) and y (m, d): (path (K, 2) int64, cost, distance). Use ``stylewarp.dtw``."""

def fastdtw(
    x: npt.NDArray[np.float64], y: npt.NDArray[np.float64], radius: int = 1
) -> tuple[npt.NDArray[np.int64], float, float]:
    """FastDTW of x (n, d) and y (m, d): (path, cost, distance). Use ``stylewarp.fastdtw``."""

def adaptive_dtw(
    x: npt.NDArray[np.float64],
    y: npt.NDArray[np.float64],
    radius: int = 10,
    schedule: str = "runs",
    max_run: int = 2,
    slope_weight: float = 1.0,
    slope_increment: float = 1.0,
    slope_weight_mode: str = "accumulated",
    compensation_passes: int = 2,
    compensation_sigma: float = 8.0,
) -> tuple[npt.NDArray[np.int64], float, float]:
    """Adaptive DTW of x and y: (path, cost, distance). Use ``stylewarp.adaptive_dtw``."""

def align_batch(
    xs: list[npt.NDArray[np.float64]],
    ys: list[npt.NDArray[np.float64]],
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
) -> list[tuple[npt.NDArray[np.int64], float, float]]:
    """Aligns every pair in parallel: a list of (path, cost, distance). Use ``stylewarp.align_batch``."""
