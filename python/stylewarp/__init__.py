"""stylewarp: time-align motion-capture takes of one gesture sequence performed in different styles.

Quaternion log-map linearization, a weighted-PCA eigenposture space fitted on a reference take, and an
Adaptive DTW (FastDTW whose slope constraint adapts per resolution level), after Heloir et al.
"""

from stylewarp._alignment import Alignment
from stylewarp._core import (
    InfeasibleAlignmentError,
    InvalidInputError,
    MalformedFileError,
    NotConvergedError,
    StylewarpError,
    delinearize,
    linearize,
)
from stylewarp._core import __version__ as __version__
from stylewarp._dtw import dtw
from stylewarp._multilevel import adaptive_dtw, align_batch, fastdtw
from stylewarp.amass import read_amass
from stylewarp.basis import EigenpostureBasis
from stylewarp.bvh import read_bvh, write_bvh
from stylewarp.motion import Motion
from stylewarp.warp import warp_motion
from stylewarp.workflows import MotionAlignment, StyleComparison, align, compare_styles

__all__ = [
    "Alignment",
    "EigenpostureBasis",
    "InfeasibleAlignmentError",
    "InvalidInputError",
    "MalformedFileError",
    "Motion",
    "MotionAlignment",
    "NotConvergedError",
    "StyleComparison",
    "StylewarpError",
    "adaptive_dtw",
    "align",
    "align_batch",
    "compare_styles",
    "delinearize",
    "dtw",
    "fastdtw",
    "linearize",
    "read_amass",
    "read_bvh",
    "warp_motion",
    "write_bvh",
]
