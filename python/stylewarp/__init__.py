"""stylewarp: time-align motion-capture takes of one gesture sequence performed in different styles.

Quaternion log-map linearization, a weighted-PCA eigenposture space fitted on a reference take, and an
Adaptive DTW (FastDTW whose slope constraint adapts per resolution level), after Heloir et al.
"""

from stylewarp._alignment import Alignment
from stylewarp._core import (
    Adaptive,
    Dtw,
    FastDtw,
    InfeasibleAlignmentError,
    InvalidInputError,
    MalformedFileError,
    NotConvergedError,
    Repetitions,
    StylewarpError,
    Velocity,
    method_from_dict,
)
from stylewarp._core import __version__ as __version__
from stylewarp._dtw import dtw
from stylewarp._multilevel import adaptive_dtw, align_batch, fastdtw
from stylewarp._repetitions import RepetitionAlignment
from stylewarp.amass import read_amass
from stylewarp.annotations import (
    MissingExtraError,
    read_annotations_csv,
    read_eaf,
    write_annotations_csv,
    write_eaf,
)
from stylewarp.average import AverageMotion, average_motion
from stylewarp.basis import EigenpostureBasis
from stylewarp.blend import blend
from stylewarp.bvh import read_bvh, write_bvh
from stylewarp.corpus import align_corpus
from stylewarp.cycles import Cycles, cycles
from stylewarp.linearization import delinearize, linearize
from stylewarp.motion import Motion
from stylewarp.pipeline import align, compare_styles
from stylewarp.results import AlignmentWarning, MotionAlignment, StyleComparison
from stylewarp.search import SearchResult, find
from stylewarp.warp import retime, warp_motion

__all__ = [
    "Adaptive",
    "Alignment",
    "AlignmentWarning",
    "AverageMotion",
    "Cycles",
    "Dtw",
    "EigenpostureBasis",
    "FastDtw",
    "InfeasibleAlignmentError",
    "InvalidInputError",
    "MalformedFileError",
    "MissingExtraError",
    "Motion",
    "MotionAlignment",
    "SearchResult",
    "NotConvergedError",
    "RepetitionAlignment",
    "Repetitions",
    "StyleComparison",
    "StylewarpError",
    "Velocity",
    "adaptive_dtw",
    "align",
    "align_batch",
    "align_corpus",
    "average_motion",
    "blend",
    "compare_styles",
    "cycles",
    "delinearize",
    "dtw",
    "fastdtw",
    "find",
    "linearize",
    "method_from_dict",
    "read_amass",
    "read_annotations_csv",
    "read_bvh",
    "read_eaf",
    "retime",
    "warp_motion",
    "write_annotations_csv",
    "write_bvh",
    "write_eaf",
]
