"""The result of a DTW alignment and the path metrics computed from it."""

from __future__ import annotations

from typing import Any

import numpy as np

from stylewarp import _core
from stylewarp._core import InvalidInputError


class Alignment:
    """A warping path between two series ``x`` (n frames) and ``y`` (m frames) and its costs.

    Attributes
    ----------
    path : numpy.ndarray
        ``(K, 2)`` int64 array of matched frame pairs; column 0 indexes ``x``, column 1 indexes ``y``. It
        starts at ``(0, 0)``, ends at ``(n-1, m-1)`` and moves by ``(1, 0)``, ``(0, 1)`` or ``(1, 1)``. With
        open ends (``Dtw(open_begin=True, open_end=True)``) it starts at ``(0, j0)`` and ends at ``(n-1, j1)``:
        ``y[j0:j1 + 1]`` is the span matched to ``x`` (:attr:`span`); the statistics and the time map are
        those of that span (the time map in frames of the whole ``y``).
    cost : float
        The dynamic programme's objective at the end cell: the sum of the local costs along the path
        (squared distances under ``Dtw(metric="sqeuclidean")``), including slope weights when they are used.
    distance : float
        The plain sum of Euclidean frame distances along the path, whatever the metric (equals ``cost`` for
        unweighted rules under the default Euclidean metric).

    A method that smooths its timing (``stylewarp.Velocity``) gives its own time map, which
    :attr:`time_map` then returns instead of the path's.
    """

    __slots__ = ("_path", "_cost", "_distance", "_statistics", "_time_map")

    def __init__(self, path: np.ndarray, cost: float, distance: float, time_map: np.ndarray | None = None) -> None:
        path = np.asarray(path, dtype=np.int64)
        if path.ndim != 2 or path.shape[1] != 2 or path.shape[0] == 0:
            raise InvalidInputError(f"path must be a non-empty (K, 2) array of frame pairs, got shape {path.shape}")
        path.setflags(write=False)
        self._path = path
        self._cost = float(cost)
        self._distance = float(distance)
        self._statistics: dict[str, Any] | None = None
        self._time_map = None
        if time_map is not None:
            tau = np.array(time_map, dtype=np.float64)
            n, m = self.n_frames
            if tau.shape != (n,) or not np.all(np.isfinite(tau)) or tau.min() < 0 or tau.max() > m - 1:
                raise InvalidInputError(f"time_map must be {n} finite fractional frames in [0, {m - 1}]")
            tau.setflags(write=False)
            self._time_map = tau

    @property
    def path(self) -> np.ndarray:
        """The ``(K, 2)`` int64 warping path (read-only)."""
        return self._path

    @property
    def cost(self) -> float:
        """The DP objective at the end cell."""
        return self._cost

    @property
    def distance(self) -> float:
        """The plain sum of Euclidean frame distances along the path."""
        return self._distance

    @property
    def span(self) -> tuple[int, int]:
        """``(j0, j1)``: the first and last frame of ``y`` on the path (``(0, m-1)`` unless the ends are open)."""
        return int(self._path[0, 1]), int(self._path[-1, 1])

    def _span_path(self) -> np.ndarray:
        """The path with ``j0`` subtracted from its second column (it then starts at ``(0, 0)``)."""
        j0 = self._path[0, 1]
        return self._path if j0 == 0 else self._path - np.array([0, j0], dtype=np.int64)

    @property
    def n_frames(self) -> tuple[int, int]:
        """``(n, m)``: the frame counts of the two aligned series."""
        last = self._path[-1]
        return int(last[0]) + 1, int(last[1]) + 1

    def statistics(self) -> dict[str, Any]:
        """Step counts and the longest holds and skips of the path, as plain Python numbers.

        Keys: ``n_steps``, ``diagonal_steps``, ``vertical_steps`` (``(1, 0)``: ``x`` advances on one frame of
        ``y``, a *hold* of ``y``), ``horizontal_steps`` (``(0, 1)``: several frames of ``y`` on one frame of
        ``x``, a *skip* when ``y`` is warped onto ``x``), ``longest_hold``, ``longest_skip``, ``longest_run``
        (the larger of the two) and ``non_diagonal_share``.
        """
        if self._statistics is None:
            self._statistics = dict(_core.path_statistics(self._span_path()))
        return dict(self._statistics)

    @property
    def longest_run(self) -> int:
        """Longest run of consecutive identical non-diagonal steps (a hold or a skip); 0 for a pure diagonal.

        A run of vertical steps ``(1, 0)`` holds a frame of ``y`` while ``x`` advances, a run of horizontal
        steps ``(0, 1)`` holds a frame of ``x``; a diagonal step or a change of direction ends the run.
        """
        return int(self.statistics()["longest_run"])

    @property
    def non_diagonal_share(self) -> float:
        """Share of the path's steps that are not ``(1, 1)`` (0.0 for a single-cell path)."""
        return float(self.statistics()["non_diagonal_share"])

    @property
    def time_map(self) -> np.ndarray:
        """For each frame ``i`` of ``x``, the matched fractional frame of ``y`` (read-only float64, length n):
        the map a warped motion uses (:func:`stylewarp.warp.time_map_from_path`). Monotone, strictly increasing
        except where the path begins or ends with a hold. A method that smooths its timing gives its own map.
        A property, as :attr:`stylewarp.MotionAlignment.time_map` is."""
        if self._time_map is None:
            n, m = self.n_frames
            j0 = int(self._path[0, 1])
            tau = _core.time_map(self._span_path(), n, m - j0) + j0
            tau.setflags(write=False)
            self._time_map = tau
        return self._time_map

    def __len__(self) -> int:
        return len(self._path)

    def __repr__(self) -> str:
        n, m = self.n_frames
        return (
            f"Alignment({n}×{m} frames, {len(self._path)} steps, cost={self._cost:.6g}, "
            f"distance={self._distance:.6g}, longest_run={self.longest_run}, "
            f"non_diagonal_share={self.non_diagonal_share:.3f})"
        )
