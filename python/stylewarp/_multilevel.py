"""``stylewarp.fastdtw``, ``stylewarp.adaptive_dtw`` and ``stylewarp.align_batch``: multi-level alignment."""

from __future__ import annotations

from collections.abc import Sequence
from typing import Any

from stylewarp import _core
from stylewarp._alignment import Alignment
from stylewarp._arguments import as_count, as_series, checked_params, required_count
from stylewarp._core import InvalidInputError

_METHODS = ("dtw", "fastdtw", "adaptive")
# Keyword parameters each batch method accepts (the single-pair functions' parameters).
_BATCH_PARAMS = {
    "dtw": {"band", "max_run", "slope_weight", "slope_weight_mode", "memory_limit"},
    "fastdtw": {"radius"},
    "adaptive": {
        "radius",
        "schedule",
        "max_run",
        "slope_weight",
        "slope_increment",
        "slope_weight_mode",
        "compensation_passes",
        "compensation_sigma",
    },
}


def fastdtw(x: Any, y: Any, radius: int = 1) -> Alignment:
    """FastDTW (Salvador & Chan 2007) of ``x`` (n × d) against ``y`` (m × d), Euclidean frame distances.

    Follows the authors' reference (Java) code: when either series has at most ``radius + 2`` frames the
    problem is solved exactly; otherwise both series are halved (pairs of frames averaged, an odd last frame
    kept), aligned recursively, and the coarse path is projected to full resolution (2 × 2 blocks plus
    diagonal connectors), grown by ``radius`` cells and refined by exact windowed DTW. Unlike the PyPI
    ``fastdtw`` package it does not drop odd tails, does not double the radius and uses the Euclidean metric.

    The cost is never below the exact DTW cost and equals it when ``radius + 2 >= min(n, m)``. Time and memory
    are O((n + m) · radius). The GIL is released while it runs.

    Parameters
    ----------
    x, y : array_like
        The two series, one frame per row (a 1-D array is one feature).
    radius : int
        Search radius around the projected path at every level (>= 0).

    Returns
    -------
    Alignment

    >>> import numpy as np, stylewarp
    >>> t = np.linspace(0, 6, 200)
    >>> a = stylewarp.fastdtw(np.sin(t), np.sin(t ** 1.1), radius=2)
    >>> a.path[0].tolist(), a.path[-1].tolist()
    ([0, 0], [199, 199])
    """
    xs, ys = as_series(x, "x"), as_series(y, "y")
    return Alignment(*_core.fastdtw(xs, ys, required_count(radius, "radius")))


def adaptive_dtw(
    x: Any,
    y: Any,
    radius: int = 10,
    schedule: str = "runs",
    max_run: int = 2,
    slope_weight: float = 1.0,
    slope_increment: float = 1.0,
    slope_weight_mode: str = "accumulated",
    compensation_passes: int = 2,
    compensation_sigma: float = 8.0,
) -> Alignment:
    """Adaptive DTW (the paper's FastDTW with a per-level step rule) followed by style compensation.

    1. **Multi-level pass**: the FastDTW recursion with a step rule chosen per level by ``schedule``:

       * ``"runs"`` (default): classic DTW at the coarsest level; at each finer level the exact ``max_run``
         rule with per-row/per-column limits derived from the coarse path's local slope (the coarse time
         map's mean slope over ±4 coarse rows: ``limit = max(max_run, ceil(slope) - 1)``). Runs stay
         ≤ ``max_run`` wherever the local tempo ratio is ≤ ``max_run + 1`` and grow only where the tempo is
         steeper, so the problem stays feasible. If a refinement is still
         infeasible inside its window (rare), its limits are doubled until a path fits.
       * ``"paper"``: the paper's literal schedule, slope weight ``slope_weight`` at the coarsest level plus
         ``slope_increment`` at each finer level, in ``slope_weight_mode`` (``"accumulated"`` is the paper's
         formula ``d + min(g↘, k·g↓, k·g→)``, ``"local"`` weights the local distance).

    2. **Style compensation** (``compensation_passes`` times, 0 disables it): along the current path every
       frame of ``y`` gets its matched ``x`` frame; a per-feature gain (least squares, clipped to [0.5, 2])
       and a slow offset (the residual smoothed by a Gaussian of ``compensation_sigma`` frames, like
       ``scipy.ndimage.gaussian_filter1d(mode="nearest")``) are removed from ``y``, and ``x`` is re-aligned
       with the compensated ``y`` at full resolution inside the previous path grown by ``radius``, under the
       schedule's finest-level rule. Styles scale and drift poses; without compensation these amplitude
       differences pull the path away from the true timing.

    The defaults (``radius=10``, ``schedule="runs"``, ``max_run=2``, two compensation passes,
    ``compensation_sigma=8``) are what the known-warp evaluation chose (``benches/eval_known_warps.py``, table
    in the README): on plain PCA scores the compensated default reaches 0.55× classic DTW's timing error
    (29.5 ms against 53.4), exact ``max_run=2`` alone 0.91×.

    ``cost`` is the DP objective of the final pass (on the compensated ``y`` when compensation is on);
    ``distance`` is always the plain sum of Euclidean distances between the original ``x`` and ``y`` along the
    final path. With ``compensation_passes=0`` and ``radius + 2 >= min(n, m)`` the result is the exact optimum
    of the coarsest level's rule. Time and memory are O((n + m) · radius); the GIL is released.

    >>> import numpy as np, stylewarp
    >>> t = np.linspace(0, 6, 300)
    >>> a = stylewarp.adaptive_dtw(np.sin(t), 1.2 * np.sin(t ** 1.1) + 0.1)
    >>> a.longest_run <= 3
    True
    """
    xs, ys = as_series(x, "x"), as_series(y, "y")
    params = checked_params(
        radius=radius,
        schedule=schedule,
        max_run=max_run,
        slope_weight=slope_weight,
        slope_increment=slope_increment,
        slope_weight_mode=slope_weight_mode,
        compensation_passes=compensation_passes,
        compensation_sigma=compensation_sigma,
    )
    return Alignment(*_core.adaptive_dtw(xs, ys, **params))


def align_batch(
    xs: Sequence[Any],
    ys: Sequence[Any],
    method: str = "adaptive",
    threads: int | None = None,
    **params: Any,
) -> list[Alignment]:
    """Aligns ``xs[k]`` with ``ys[k]`` for every ``k``, in parallel across pairs (rayon, GIL released).

    Parameters
    ----------
    xs, ys : sequences of array_like
        The pairs, one ``y`` per ``x``; each series as in :func:`stylewarp.dtw`.
    method : {"adaptive", "fastdtw", "dtw"}
        The aligner, with its keyword parameters in ``params``: ``"adaptive"`` takes those of
        :func:`adaptive_dtw`, ``"fastdtw"`` ``radius``, ``"dtw"`` ``band``, ``max_run``, ``slope_weight`` and
        ``slope_weight_mode`` and ``memory_limit`` (as :func:`stylewarp.dtw`, the limit applying to each pair;
        default full matrix, classic DTW).
    threads : int, optional
        ``None``: one thread per core; ``1``: serial; ``k``: a pool of ``k`` threads. The results are
        identical for any value.

    Returns
    -------
    list of Alignment
        One per pair, in order.

    Raises
    ------
    stylewarp.InvalidInputError
        A bad parameter, differing numbers of ``xs`` and ``ys``, or a bad pair — the message starts with
        ``"pair k:"`` naming the first bad pair.
    stylewarp.InfeasibleAlignmentError
        A pair admits no path (``method="dtw"`` with ``max_run``), also naming the pair.

    >>> import numpy as np, stylewarp
    >>> t = np.linspace(0, 6, 120)
    >>> out = stylewarp.align_batch([np.sin(t), np.cos(t)], [np.sin(t ** 1.1), np.cos(t ** 1.1)], "fastdtw")
    >>> len(out)
    2
    """
    if not isinstance(method, str) or method not in _METHODS:
        raise InvalidInputError(f'method must be one of "dtw", "fastdtw", "adaptive", got {method!r}')
    unknown = sorted(set(params) - _BATCH_PARAMS[method])
    if unknown:
        raise InvalidInputError(
            f"method={method!r} does not take {', '.join(unknown)}; it takes "
            f"{', '.join(sorted(_BATCH_PARAMS[method]))}"
        )
    xs, ys = list(xs), list(ys)
    if len(xs) != len(ys):
        raise InvalidInputError(f"xs has {len(xs)} series but ys has {len(ys)}; give one y per x")
    series_x, series_y = [], []
    for k, (x, y) in enumerate(zip(xs, ys)):
        try:
            series_x.append(as_series(x, "x"))
            series_y.append(as_series(y, "y"))
        except InvalidInputError as exc:
            raise InvalidInputError(f"pair {k}: {exc}") from None
    threads = as_count(threads, "threads")
    results = _core.align_batch(series_x, series_y, method, threads, **checked_params(**params))
    return [Alignment(path, cost, distance) for path, cost, distance in results]
