"""``stylewarp.find``: where does a gesture occur inside a long take?

Takes are compared by their velocities, as the default aligner does (:mod:`stylewarp.features`): the
hip-relative joint position velocities of both takes, each joint weighted by how much the *query* moves it
(square root of its RMS speed). Styles change where a body goes more than when it moves, so another style of
a gesture is closer to it in velocities than in poses. The query is trimmed to its active span (its idle
lead-in and lead-out removed), and only the candidates of the long take that start on a moving frame and can
end on one are searched (``rest``): idle matches idle at almost no cost, whatever the gesture around it.
``features="eigenpostures"`` searches the PCA scores of the query's eigenposture basis instead.

The engine then searches the long take for the ``k`` best non-overlapping matches: every admitted start
frame is a candidate, scored by the banded DTW of the query against the long take from there on with an
open end (a match spans the query's length ± the band). Lower bounds prune the candidates as the UCR suite
does (LB_Kim, then LB_Keogh in both directions; only the survivors get the exact DTW), best-first and in
parallel, in Rust; the result is exactly that of an exhaustive search over the admitted candidates, and says
how many candidates were skipped at rest and pruned by the bounds.
"""

from __future__ import annotations

from typing import Any

import numpy as np

from stylewarp import _core
from stylewarp._arguments import as_series
from stylewarp._core import Dtw, InvalidInputError
from stylewarp._takes import is_pathlike, load_motion
from stylewarp.basis import EigenpostureBasis
from stylewarp.features import (
    activity_weighted,
    gaussian_velocity,
    hip_relative_positions,
    motion_kinematics,
)
from stylewarp.motion import Motion
from stylewarp.pipeline import _check_basis, check_same_skeleton

#: The feature spaces :func:`find` searches takes in.
FEATURES = ("velocity", "eigenpostures")

#: :func:`find`'s default rest share: a frame rests when its speed (the norm of its activity-weighted velocity
#: features) is below this share of the query's 95th-percentile speed (the rule of
#: :func:`stylewarp.features.active_span`). Chosen among 0.05, 0.1 and 0.2 on the tuning gestures of
#: ``benches/eval_find_takes.py`` (bye, guide, raise-up-left-hand) and scored on the others there.
REST_SHARE: float = 0.2

#: The joint weight power of the velocity features (the default aligner's).
JOINT_WEIGHT_POWER: float = 0.5

__all__ = ["Match", "SearchResult", "find"]


class Match:
    """One match of the query inside the long take.

    Attributes:
        start, end: the first and last frame of the long take on the path (inclusive).
        cost: the banded DTW cost of the match (the DP objective; lower is better).
        path: ``(K, 2)`` int64 warping path ``(query frame, long-take frame)``, from ``(first, start)`` to
            ``(last, end)`` where ``(first, last)`` is the searched part of the query
            (``SearchResult.query_span``).
        frame_time: seconds per frame of the long take (``None`` for plain arrays).
    """

    __slots__ = ("start", "end", "cost", "path", "frame_time")

    def __init__(self, start: int, end: int, cost: float, path: np.ndarray, frame_time: float | None) -> None:
        self.start, self.end, self.cost = int(start), int(end), float(cost)
        path = np.asarray(path, dtype=np.int64)
        path.setflags(write=False)
        self.path = path
        self.frame_time = frame_time

    @property
    def n_frames(self) -> int:
        """Frames of the long take in the match (``end - start + 1``)."""
        return self.end - self.start + 1

    @property
    def start_time(self) -> float | None:
        """``start`` in seconds (``None`` without a frame time)."""
        return None if self.frame_time is None else self.start * self.frame_time

    def to_dict(self, path: bool = True) -> dict[str, Any]:
        """Plain values: ``start``, ``end``, ``cost``, ``start_time`` and (with ``path``) the path as lists."""
        out: dict[str, Any] = {"start": self.start, "end": self.end, "cost": self.cost, "start_time": self.start_time}
        if path:
            out["path"] = self.path.tolist()
        return out

    def __repr__(self) -> str:
        when = "" if self.frame_time is None else f" ({self.start * self.frame_time:.2f} s)"
        return f"Match(start={self.start}{when}, end={self.end}, cost={self.cost:.6g})"


class SearchResult:
    """What :func:`find` returns: the matches, best first, and the work the lower bounds saved.

    Attributes:
        matches: list of :class:`Match`, by increasing cost (at most ``k``).
        candidates: start frames considered (``m - n + band + 1``, ``n`` the searched query frames).
        skipped_rest: candidates skipped because they start at rest or cannot end on a moving frame.
        pruned_kim, pruned_keogh, pruned_keogh_reverse: candidates dropped by each lower bound.
        abandoned: candidates whose exact DTW stopped early (a whole row above the current threshold).
        rechecked: dropped candidates verified after the scan because the threshold rose above their bound.
        verified: candidates whose exact DTW was computed to the end.
        band, exclusion: the band half-width and the exclusion zone used, in frames.
        query_span: ``(first, last)``, the frames of the query searched (its active span for takes with a
            ``rest`` rule, the whole query otherwise).

    A result is a sequence of its matches (``len``, indexing, iteration).
    """

    def __init__(self, raw: dict[str, Any], frame_time: float | None, query_span: tuple[int, int]) -> None:
        offset = np.array([query_span[0], 0], dtype=np.int64)
        self.matches = [Match(s, e, c, np.asarray(p) + offset, frame_time) for s, e, c, p in raw["matches"]]
        self.query_span = (int(query_span[0]), int(query_span[1]))
        self.candidates = int(raw["candidates"])
        self.skipped_rest = int(raw["skipped_rest"])
        self.pruned_kim = int(raw["pruned_kim"])
        self.pruned_keogh = int(raw["pruned_keogh"])
        self.pruned_keogh_reverse = int(raw["pruned_keogh_reverse"])
        self.abandoned = int(raw["abandoned"])
        self.rechecked = int(raw["rechecked"])
        self.verified = int(raw["verified"])
        self.band = int(raw["band"])
        self.exclusion = int(raw["exclusion"])

    @property
    def pruned_share(self) -> float:
        """Share of the candidates dropped before any DTW: skipped at rest or pruned by a lower bound (the
        abandoned ones not included)."""
        pruned = self.skipped_rest + self.pruned_kim + self.pruned_keogh + self.pruned_keogh_reverse
        return pruned / self.candidates if self.candidates else 0.0

    def __len__(self) -> int:
        return len(self.matches)

    def __getitem__(self, index: int) -> Match:
        return self.matches[index]

    def __iter__(self) -> Any:
        return iter(self.matches)

    def to_dict(self, paths: bool = True) -> dict[str, Any]:
        """Plain values (JSON-ready): the matches (with their paths unless ``paths=False``) and the counts."""
        return {
            "matches": [m.to_dict(path=paths) for m in self.matches],
            "candidates": self.candidates,
            "verified": self.verified,
            "pruned_share": self.pruned_share,
            "skipped_rest": self.skipped_rest,
            "pruned_kim": self.pruned_kim,
            "pruned_keogh": self.pruned_keogh,
            "pruned_keogh_reverse": self.pruned_keogh_reverse,
            "abandoned": self.abandoned,
            "rechecked": self.rechecked,
            "band": self.band,
            "exclusion": self.exclusion,
            "query_span": list(self.query_span),
        }

    def __repr__(self) -> str:
        shown = ", ".join(repr(m) for m in self.matches)
        return (
            f"SearchResult({len(self.matches)} matches [{shown}], {self.candidates} candidates, "
            f"{100 * self.pruned_share:.1f}% pruned, {self.abandoned} abandoned, band={self.band}, "
            f"exclusion={self.exclusion})"
        )


def _search_method(method: Any) -> Any:
    """The Dtw whose step rule the search uses; any other method is refused by name."""
    if method is None:
        return Dtw()
    method = _core.as_method(method)
    if method.name != "dtw":
        raise InvalidInputError(
            f"find searches with banded DTW on candidate windows; the {method.name!r} method cannot search "
            "inside a long take. Give a stylewarp.Dtw (e.g. Dtw(max_run=2) or Dtw(slope_weight=1.5))"
        )
    return method


def _series_pair(
    query: Any, long: Any, features: str | None, rest: float | None, n_components: int, basis: Any
) -> tuple[np.ndarray, np.ndarray, float | None, tuple[int, int], np.ndarray | None]:
    """The two series searched, the query's searched span and the long take's moving frames: for takes the
    features (velocities or eigenpostures), the query trimmed to its active span and the rest mask when
    ``rest`` is set; the arrays themselves otherwise."""
    take_like = [isinstance(v, Motion) or is_pathlike(v) for v in (query, long)]
    if take_like[0] != take_like[1]:
        raise InvalidInputError(
            "query and long must both be takes (Motions or BVH paths) or both be feature arrays (n_frames, d)"
        )
    if features is not None and features not in FEATURES:
        raise InvalidInputError(f"features must be one of {FEATURES}, got {features!r}")
    if rest is not None and not (isinstance(rest, (int, float)) and 0 <= rest < 1):
        raise InvalidInputError(f"rest must be a share of the query's speed in [0, 1) or None, got {rest!r}")
    if not take_like[0]:
        for name, value in (("basis", basis), ("features", features)):
            if value is not None:
                raise InvalidInputError(f"{name} applies to takes (Motions or BVH paths), not to feature arrays")
        x, y = as_series(query, "query"), as_series(long, "long")
        return x, y, None, (0, len(x) - 1), None
    features = "velocity" if features is None else features
    if basis is not None and features != "eigenpostures":
        raise InvalidInputError('basis applies to features="eigenpostures" (velocities need no basis)')
    query, long = load_motion(query, "query"), load_motion(long, "long")
    check_same_skeleton(query, long, "long")
    if abs(float(query.frame_time) - float(long.frame_time)) > 1e-9 * float(query.frame_time):
        raise InvalidInputError(
            f"query and long have different frame rates ({1 / query.frame_time:.4g} and "
            f"{1 / long.frame_time:.4g} fps); resample one (stylewarp.warp_motion) first"
        )
    if len(query) < 2 or len(long) < 2:
        raise InvalidInputError("find needs takes of at least 2 frames (their velocities are searched)")
    # Both takes' velocities, weighted by the query's joint activity and scaled by the query's spread: the
    # norm of a frame is how fast the joints that carry the query's gesture move there.
    query_velocity, velocity = activity_weighted(
        _velocity(query), _velocity(long), JOINT_WEIGHT_POWER, common_scale=True
    )
    span, moving = (0, len(query) - 1), None
    if rest is not None:
        query_speed = np.linalg.norm(query_velocity, axis=1)
        threshold = rest * float(np.percentile(query_speed, 95))
        active = np.flatnonzero(query_speed >= threshold)
        if active.size >= 2:
            span = (int(active[0]), int(active[-1]))
        moving = np.ascontiguousarray(np.linalg.norm(velocity, axis=1) >= threshold)
    first, last = span
    if features == "velocity":
        x, y = query_velocity[first : last + 1], velocity
    else:
        active_query = query[first : last + 1]
        if basis is None:
            basis, weighted = EigenpostureBasis._fit_weighted(active_query, n_components=n_components, whiten=False)
            x = basis._project(weighted)
        else:
            x = _check_basis(basis).transform(active_query)
        y = basis.transform(long)
    return np.ascontiguousarray(x), np.ascontiguousarray(y), float(long.frame_time), span, moving


def _velocity(take: Any) -> np.ndarray:
    """A take's hip-relative joint position velocities ``(n, 3J)`` in its own units per frame, in the world's
    heading (a long take's mean facing direction would mix unrelated takes) and not normalized (the query's
    spread scales both takes)."""
    rel = hip_relative_positions(take, heading=False, kinematics=motion_kinematics(take))
    return gaussian_velocity(rel.reshape(len(rel), -1), normalize=False)


def find(
    query: Any,
    long: Any,
    *,
    k: int = 5,
    method: Any = None,
    features: str | None = None,
    rest: float | None = REST_SHARE,
    exclusion: int | None = None,
    band: int | None = None,
    n_components: int = 4,
    basis: Any = None,
    prune: bool = True,
    memory_limit: int | None = None,
) -> SearchResult:
    """The ``k`` best non-overlapping matches of ``query`` inside ``long``.

    Args:
        query: a take (:class:`stylewarp.Motion` or BVH path), or a feature array ``(n, d)`` (1-D:
            univariate) searched as it is.
        long: the take to search (same skeleton and frame rate); or a feature array ``(m, d)`` when the
            query is one.
        k: matches to return (at least 1).
        method: a :class:`stylewarp.Dtw` (or ``"dtw"``) whose step rule scores the candidates (classic DTW by
            default; ``Dtw(max_run=2)``, ``Dtw(slope_weight=...)``); its ``band`` is used when ``band`` is
            not given. Other methods raise :class:`InvalidInputError`.
        features: for takes, ``"velocity"`` (default: the hip-relative joint position velocities, each joint
            weighted by the query's activity) or ``"eigenpostures"`` (PCA scores on the query's basis).
        rest: for takes, a frame rests when its speed (the norm of its velocity features, the joints weighted
            by the query's activity) is below this share of the query's 95th-percentile speed (default 0.2);
            the query is trimmed to its active span and only the candidates that start and can end on a moving
            frame of ``long`` are searched. ``None`` searches the whole query at every start.
        exclusion: two matches start at least this many frames apart (default: half the query's length).
        band: half-width ``r`` of the band in frames, less than the query's length (default: 10 % of it,
            rounded up); a match spans ``n - r`` to ``n + r`` frames of the long take.
        n_components: eigenpostures of the basis fitted on the query (``features="eigenpostures"``).
        basis: an :class:`stylewarp.EigenpostureBasis` to project both takes on instead (the same).
        prune: use the lower bounds (default); ``False`` computes every candidate's DTW (same result).
        memory_limit: bytes each candidate's programme may allocate (default 1 GiB).

    Returns:
        a :class:`SearchResult` (``.matches``, ``.pruned_share``, ``.to_dict()``).

    Raises:
        InvalidInputError: a query longer than the long take, ``k < 1``, a negative or too wide band,
            ``exclusion < 1``, a method other than Dtw, different skeletons or frame rates, bad arrays.

    >>> import numpy as np, stylewarp
    >>> long = np.sin(np.arange(600) * 0.05) + np.arange(600) * 0.01
    >>> result = stylewarp.find(long[200:260], long, k=1)
    >>> result[0].start, result[0].end, result[0].cost
    (200, 259, 0.0)
    """
    method = _search_method(method)
    if isinstance(k, bool) or not isinstance(k, (int, np.integer)) or k < 1:
        raise InvalidInputError(f"k must be a whole number of matches ≥ 1, got {k!r}")
    x, y, frame_time, span, moving = _series_pair(query, long, features, rest, n_components, basis)
    raw = _core.find_subsequence(x, y, k, band, exclusion, method, prune, memory_limit, moving)
    return SearchResult(raw, frame_time, span)
