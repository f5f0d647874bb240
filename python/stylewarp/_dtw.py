"""``stylewarp.dtw``: exact windowed DTW (classic, slope-weighted or with a maximum run length), as sugar over
the method object :class:`stylewarp.Dtw`."""

from __future__ import annotations

from typing import Any, Literal

import numpy as np

from stylewarp import _core
from stylewarp._alignment import Alignment
from stylewarp._arguments import as_series
from stylewarp._core import Dtw, InvalidInputError


def _as_columns(a: Any, name: str) -> np.ndarray:
    """One bound of ``window=(lo, hi)`` as a contiguous int64 array."""
    arr = np.asarray(a)
    if arr.ndim != 1 or not (np.issubdtype(arr.dtype, np.integer) or arr.size == 0):
        raise InvalidInputError(f"window {name} must be a 1-D integer array (one column per frame of x)")
    return np.ascontiguousarray(arr, dtype=np.int64)


def dtw(
    x: Any,
    y: Any,
    *,
    band: int | None = None,
    window: tuple[Any, Any] | None = None,
    max_run: int | None = None,
    slope_weight: float | None = None,
    slope_weight_mode: str | None = None,
    open_begin: bool = False,
    open_end: bool = False,
    metric: Literal["euclidean", "sqeuclidean"] = "euclidean",
    memory_limit: int | None = None,
) -> Alignment:
    """Exact dynamic time warping of ``x`` (n × d) against ``y`` (m × d) with Euclidean (or squared Euclidean)
    frame distances: ``Dtw(band=..., max_run=..., slope_weight=..., slope_weight_mode=..., metric=...).align(x,
    y)``, plus explicit windows.

    Parameters
    ----------
    x, y : array_like
        The two series, one frame per row; any real dtype and any strides (converted once to contiguous
        float64). A 1-D array is a univariate series of shape (n, 1).
    band : int, optional
        Only cells with ``|j - i·(m-1)/(n-1)| <= band`` (a slanted Sakoe-Chiba band). Exclusive with
        ``window``.
    window : (lo, hi), optional
        Two integer arrays of length n: row ``i`` may use the columns ``lo[i]..=hi[i]``. It must be monotone,
        connected (``lo[i+1] <= hi[i] + 1``) and cover ``(0, 0)`` and ``(n-1, m-1)``.
    max_run : int, optional
        At most this many consecutive vertical or horizontal steps (holds or skips), solved exactly by a
        state-augmented programme. Exclusive with ``slope_weight``.
    slope_weight : float, optional
        Weight ``k >= 1`` of non-diagonal steps.
    slope_weight_mode : {"local", "accumulated"}, optional
        With ``slope_weight``: ``"local"`` (the default) ``min(g↘ + d, g↓ + k·d, g→ + k·d)``;
        ``"accumulated"`` (the paper's formula) ``d + min(g↘, k·g↓, k·g→)``.
    open_begin, open_end : bool, optional
        Free ends for subsequence matching: ``x`` is matched whole inside ``y``. With ``open_begin`` the path
        may start at any frame of ``y`` (any cell ``(0, j)`` of the window's first row, with no cost for the
        frames of ``y`` before it); with ``open_end`` it ends at the cheapest cell ``(n-1, j)`` of the last
        row. The path then starts at ``(0, j0)`` / ends at ``(n-1, j1)``: ``y[j0:j1 + 1]`` is the match.
    metric : {"euclidean", "sqeuclidean"}, optional
        The local cost of a pair of frames: ``"euclidean"`` (the default) ``‖x_i − y_j‖``, or
        ``"sqeuclidean"`` ``‖x_i − y_j‖²``, the cost that tslearn's ``dtw_path`` and dtaidistance accumulate.
        With it, classic DTW gives tslearn's ``dtw_path``: the same path, and ``cost`` equal to the square of
        the value tslearn returns (it returns the square root of the accumulated cost). Among equal-cost
        predecessors the path takes the diagonal step, then the vertical ``(i-1, j)``, then the horizontal
        ``(i, j-1)``, tslearn's order; the two can differ only where neighbours' costs that differ by less
        than a rounding make equal sums (never when the costs are computed exactly, e.g. on small integers),
        and then with the same cost. ``distance`` stays the sum of Euclidean distances along the path.
    memory_limit : int, optional
        Bytes the programme may allocate (default 1 GiB). The full-matrix traceback takes about one byte per
        window cell (1.6 GB for 40 000 × 40 000 frames); above the limit the same exact programme runs in low
        memory (checkpointed recomputation: the same path, ties included, and cost, in about
        ``2·m·√(8n)`` bytes, e.g. 180 MB for 100 000 × 100 000, at about twice the time). When even that does
        not fit, the call raises :class:`stylewarp.InvalidInputError` at once, naming both sizes and the
        alternatives (``band=``, :func:`fastdtw`, :func:`adaptive_dtw`).

    Returns
    -------
    Alignment
        The path (``(K, 2)`` int64), ``cost`` (the DP objective: the sum of the local costs along the path,
        weights included) and ``distance`` (plain sum of Euclidean distances along the path).

    Raises
    ------
    stylewarp.InvalidInputError
        Empty, non-finite, wrongly shaped input, differing feature counts, a bad window or parameter.
    stylewarp.InfeasibleAlignmentError
        ``max_run`` admits no path (length ratio above ``max_run + 1`` or a window too narrow).
    KeyboardInterrupt
        Ctrl-C while the kernel runs (it stops within a few rows of work).

    The GIL is released while the kernel runs.

    >>> import numpy as np, stylewarp
    >>> a = stylewarp.dtw(np.array([0.0, 1.0, 2.0]), np.array([0.0, 1.0, 1.0, 2.0]))
    >>> a.cost, a.path.tolist()
    (0.0, [[0, 0], [1, 1], [1, 2], [2, 3]])
    >>> b = stylewarp.dtw(np.array([1.0, 2.0]), np.array([5.0, 1.0, 2.0, 7.0]), open_begin=True, open_end=True)
    >>> b.cost, b.path.tolist()
    (0.0, [[0, 1], [1, 2]])
    >>> c = stylewarp.dtw(np.array([0.0, 3.0]), np.array([0.0, 1.0, 3.0]), metric="sqeuclidean")
    >>> c.cost, c.distance
    (1.0, 1.0)
    """
    method = Dtw(
        band=band,
        max_run=max_run,
        slope_weight=slope_weight,
        slope_weight_mode=slope_weight_mode,
        open_begin=open_begin,
        open_end=open_end,
        metric=metric,
    )
    if window is None:
        return method.align(x, y, memory_limit=memory_limit)
    if band is not None:
        raise InvalidInputError("band and window are exclusive; give one of them")
    try:
        lo, hi = window
    except (TypeError, ValueError):
        raise InvalidInputError("window must be a pair (lo, hi) of integer arrays of length n") from None
    xs, ys = as_series(x, "x"), as_series(y, "y")
    return _core.dtw_window(xs, ys, _as_columns(lo, "lo"), _as_columns(hi, "hi"), method, memory_limit)
