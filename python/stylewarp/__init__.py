"""stylewarp: time-align motion-capture takes of one gesture sequence performed in different styles.

Quaternion log-map linearization, a weighted-PCA eigenposture space fitted on a reference take, and an
Adaptive DTW (FastDTW whose slope constraint adapts per resolution level), after Heloir et al.
"""

from stylewarp._core import (
    InfeasibleAlignmentError,
    InvalidInputError,
    NotConvergedError,
    StylewarpError,
    delinearize,
    linearize,
)
from stylewarp._core import __version__ as __version__
from stylewarp.basis import EigenpostureBasis

__all__ = [
    "EigenpostureBasis",
    "InfeasibleAlignmentError",
    "InvalidInputError",
    "NotConvergedError",
    "StylewarpError",
    "delinearize",
    "linearize",
]
