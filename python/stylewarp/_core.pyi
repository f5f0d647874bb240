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
