"""``stylewarp.fastdtw``, ``stylewarp.adaptive_dtw`` and ``stylewarp.align_batch``: sugar over the method
objects :class:`stylewarp.FastDtw` and :class:`stylewarp.Adaptive`, and the parallel batch of series."""

from __future__ import annotations

from collections.abc import Sequence
from typing import Any, Union

from stylewarp import _core
from stylewarp._alignment import Alignment
from stylewarp._arguments import as_series
from stylewarp._core import Adaptive, Dtw, FastDtw, InvalidInputError, Repetitions, Velocity

#: A method object, or the name of a method with its default parameters.
MethodLike = Union[Velocity, Dtw, FastDtw, Adaptive, Repetitions, str]
#: The methods the parallel Rust engine runs on series (every one but Repetitions).
BatchMethod = Union[Velocity, Dtw, FastDtw, Adaptive, str]


def fastdtw(x: Any, y: Any, radius: int | None = None) -> Alignment:
    """FastDTW (Salvador & Chan 2007) of ``x`` (n × d) against ``y`` (m × d), Euclidean frame distances:
    ``FastDtw(radius=radius).align(x, y)``.

    Follows the authors' reference (Java) code: when either series has at most ``radius + 2`` frames the
    problem is solved exactly; otherwise both series are halved (pairs of frames averaged, an odd last frame
    kept), aligned recursively, and the coarse path is projected to full resolution (2 × 2 blocks plus
    diagonal connectors), grown by ``radius`` cells and refined by exact windowed DTW. Unlike the PyPI
    ``fastdtw`` package it does not drop odd tails, does not double the radius and uses the Euclidean metric.

    The cost is never below the exact DTW cost and equals it when ``radius + 2 >= min(n, m)``. Time and memory
    are O((n + m) · radius). The GIL is released while it runs. ``radius=None`` is the default of
    :class:`stylewarp.FastDtw` (see ``repr(stylewarp.FastDtw())``).

    >>> import numpy as np, stylewarp
    >>> t = np.linspace(0, 6, 200)
    >>> a = stylewarp.fastdtw(np.sin(t), np.sin(t ** 1.1), radius=2)
    >>> a.path[0].tolist(), a.path[-1].tolist()
    ([0, 0], [199, 199])
    """
    return FastDtw(radius=radius).align(x, y)


def adaptive_dtw(
    x: Any,
    y: Any,
    radius: int | None = None,
    max_run: int | None = None,
    compensation_passes: int | None = None,
    compensation_sigma: float | None = None,
) -> Alignment:
    """Adaptive DTW (FastDTW with a per-level step rule) followed by style compensation:
    ``Adaptive(radius=..., max_run=..., ...).align(x, y)``; ``None`` keeps a parameter's default.

    1. **Multi-level pass**: the FastDTW recursion. Classic DTW at the coarsest level; at each finer level
       the exact ``max_run`` rule with per-row/per-column limits derived from the coarse path's local slope
       (the coarse time map's mean slope over ±4 coarse rows: ``limit = max(max_run, ceil(slope) - 1)``).
       Runs stay ≤ ``max_run`` wherever the local tempo ratio is ≤ ``max_run + 1`` and grow only where the
       tempo is steeper, so the problem stays feasible. If a refinement is still infeasible inside its window
       (rare), its limits are doubled until a path fits.
    2. **Style compensation** (``compensation_passes`` times, 0 disables it): along the current path every
       frame of ``y`` gets its matched ``x`` frame; a per-feature gain (least squares, clipped to [0.5, 2])
       and a slow offset (the residual smoothed by a Gaussian of ``compensation_sigma`` frames, like
       ``scipy.ndimage.gaussian_filter1d(mode="nearest")``) are removed from ``y``, and ``x`` is re-aligned
       with the compensated ``y`` at full resolution inside the previous path grown by ``radius``. Styles
       scale and drift poses; without compensation these amplitude differences pull the path away from the
       true timing.

    The paper's literal schedule (slope weight incremented per finer level) is
    ``stylewarp.Adaptive.paper().align(x, y)``. The defaults and how they were chosen are in the evaluation
    tables of docs/evaluation.md; ``repr(stylewarp.Adaptive())`` shows them.

    ``cost`` is the DP objective of the final pass (on the compensated ``y`` when compensation is on);
    ``distance`` is always the plain sum of Euclidean distances between the original ``x`` and ``y`` along the
    final path. Time and memory are O((n + m) · radius); the GIL is released.

    >>> import numpy as np, stylewarp
    >>> t = np.linspace(0, 6, 300)
    >>> a = stylewarp.adaptive_dtw(np.sin(t), 1.2 * np.sin(t ** 1.1) + 0.1)
    >>> a.longest_run <= 3
    True
    """
    method = Adaptive(
        radius=radius,
        max_run=max_run,
        compensation_passes=compensation_passes,
        compensation_sigma=compensation_sigma,
    )
    return method.align(x, y)


def align_batch(
    xs: Sequence[Any],
    ys: Sequence[Any],
    method: BatchMethod = "velocity",
    threads: int | None = None,
    memory_limit: int | None = None,
) -> list[Alignment]:
    """Aligns ``xs[k]`` with ``ys[k]`` for every ``k``, in parallel across pairs (rayon, GIL released).

    Parameters
    ----------
    xs, ys : sequences of array_like
        The pairs, one ``y`` per ``x``; each series as in :func:`stylewarp.dtw`.
    method : stylewarp.Velocity, stylewarp.Adaptive, stylewarp.FastDtw, stylewarp.Dtw or their name
        The aligner and its parameters; a name (``"velocity"``, ``"adaptive"``, ``"fastdtw"``, ``"dtw"``)
        means that method with its defaults. The default is ``"velocity"``, as for :func:`stylewarp.align`:
        each pair gets exactly what ``Velocity().align(x, y)`` gives (the velocities of the series themselves,
        free rests, the smoothed time map as the alignment's ``time_map``). ``Repetitions`` is refused: its
        cycle search runs one pair at a time.
    threads : int, optional
        ``None``: one thread per core; ``1``: serial; ``k``: a pool of ``k`` threads. The results are
        identical for any value.
    memory_limit : int, optional
        Bytes one pair's programme may allocate (default 1 GiB; pairs running in parallel each get it).

    Returns
    -------
    list of Alignment
        One per pair, in order.

    Raises
    ------
    stylewarp.InvalidInputError
        A bad method, differing numbers of ``xs`` and ``ys``, or a bad pair — the message starts with
        ``"pair k:"`` naming the first bad pair.
    stylewarp.InfeasibleAlignmentError
        A pair admits no path (``Dtw(max_run=...)``), also naming the pair.

    >>> import numpy as np, stylewarp
    >>> t = np.linspace(0, 6, 120)
    >>> out = stylewarp.align_batch([np.sin(t), np.cos(t)], [np.sin(t ** 1.1), np.cos(t ** 1.1)], "fastdtw")
    >>> len(out)
    2
    """
    if isinstance(xs, (str, bytes)) or isinstance(ys, (str, bytes)):
        raise InvalidInputError("xs and ys must be sequences of series (one array per pair)")
    try:
        xs, ys = list(xs), list(ys)
    except TypeError:
        raise InvalidInputError(
            f"xs and ys must be sequences of series, got {type(xs).__name__} and {type(ys).__name__}"
        ) from None
    if len(xs) != len(ys):
        raise InvalidInputError(f"xs has {len(xs)} series but ys has {len(ys)}; give one y per x")
    series_x, series_y = [], []
    for k, (x, y) in enumerate(zip(xs, ys)):
        try:
            series_x.append(as_series(x, "x"))
            series_y.append(as_series(y, "y"))
        except InvalidInputError as exc:
            raise InvalidInputError(f"pair {k}: {exc}") from None
    return list(_core.align_batch(series_x, series_y, method, threads, memory_limit))
