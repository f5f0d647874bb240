"""stylewarp: time-align motion-capture takes of one gesture sequence performed in different styles.

Quaternion log-map linearization, a weighted-PCA eigenposture space fitted on a reference take, and an
Adaptive DTW (FastDTW whose slope constraint adapts per resolution level), after Heloir et al.
"""

from stylewarp._alignment import Alignment
from stylewarp._core import (
    InfeasibleAlignmentError,
    InvalidInputError,
    StylewarpError,
)
from stylewarp._core import __version__ as __version__
from stylewarp._dtw import dtw
from stylewarp._multilevel import adaptive_dtw, align_batch, fastdtw

__all__ = [
    "Alignment",
    "InfeasibleAlignmentError",
    "InvalidInputError",
    "StylewarpError",
    "adaptive_dtw",
    "align_batch",
    "dtw",
    "fastdtw",
]
