"""The velocity pipeline of ``stylewarp.Velocity``, the default method of :func:`stylewarp.align`: DTW with the
squared cost on joint velocities weighted by the reference's motion, free rests, a smoothed map (compensated
refinements optional).

:func:`velocity_time_map` is the whole pipeline, from two takes to the
time map that warps the other take onto the reference timeline:

1. **Velocity features** per take (:mod:`stylewarp.features`): the Gaussian-derivative velocity
   (``velocity_sigma`` frames) of the hip-relative joint positions (``features="positions"``) or of the
   eigenposture coordinates (``features="eigenpostures"``), scaled to unit mean spread, then each joint (or
   coordinate) weighted by the reference's RMS speed of it to the power ``joint_weight_power``
   (:func:`stylewarp.features.activity_weighted`; the same weights for both takes).
2. **Free rests** (``ends="rest"``): the active span of each take (:func:`stylewarp.features.active_span` of
   the mean joint speed at ``rest_share`` of its 95th percentile). Only the active spans are aligned; the idle
   lead-in and lead-out play at tempo 1 and are skipped or held where the two takes idle for different
   lengths (:func:`stylewarp._smoothing.span_time_map`). ``ends="fixed"`` aligns the whole takes.
3. **Velocity path**: classic DTW (:func:`stylewarp.dtw`) on the velocity features of the spans, with the local
   cost ``metric`` (default the squared Euclidean distance). Velocities ignore the posture offsets and
   amplitude changes of a style, so this path follows the onsets, peaks and stops of the motion.
4. **Compensated refinement** (``refine_passes`` times; 0, the default, skips it): along the current path, the
   other take's eigenposture coordinates get a per-coordinate gain and a slow offset (:func:`compensate_style`,
   the same model as :func:`stylewarp.adaptive_dtw`'s style compensation) removed, and the coordinates are
   re-aligned by exact DTW with ``max_run`` inside the current path grown by ``refine_radius`` frames
   (:func:`path_window`). Out of sample it helped the takes of one recording and hurt those of the other, so
   it is off by default.
5. **Smoothing**: the path's time map (:func:`stylewarp.warp.time_map_from_path`) smoothed by a Gaussian of
   ``map_sigma`` reference frames (point-reflected at the ends) and made monotone
   (:func:`stylewarp._smoothing.smooth_time_map`), so that the warped take has no jumps or freezes.
"""

from __future__ import annotations

import warnings
from dataclasses import dataclass
from typing import Any, Literal

import numpy as np

from stylewarp._core import InvalidInputError
from stylewarp._smoothing import span_time_map
from stylewarp.features import (
    DEFAULT_VELOCITY_SIGMA,
    active_span,
    activity_weighted,
    coordinate_velocity_features,
    joint_speed,
    motion_kinematics,
    position_velocity_features,
    take_velocity,
)
from stylewarp.results import AlignmentWarning

__all__ = [
    "VelocityMap",
    "align_series",
    "velocity_alignment",
    "compensate_style",
    "path_window",
    "velocity_features",
    "velocity_time_map",
]

def _defaults() -> dict[str, Any]:
    """The parameters of ``stylewarp.Velocity()`` (the Rust ``VelocityParams::default``), as keyword
    arguments of :func:`velocity_time_map`."""
    from stylewarp._core import Velocity

    return _keywords(Velocity())


def _usable_features(features: str, reference: Any) -> str:
    """``features``, or ``"eigenpostures"`` for ``"positions"`` on a skeleton without bone lengths (every offset
    zero, as in AMASS files), whose joint positions do not move."""
    if features == "positions" and not np.any(np.asarray(reference.offsets)):
        return "eigenpostures"
    return features


def _keywords(method: Any) -> dict[str, Any]:
    """A ``stylewarp.Velocity``'s parameters as keyword arguments of :func:`velocity_time_map`."""
    return {
        "features": method.features,
        "velocity_sigma": method.velocity_sigma,
        "map_sigma": method.map_sigma,
        "ends": "rest" if method.rest_share is not None else "fixed",
        "rest_share": method.rest_share,  # unused with ends="fixed"
        "refine_passes": method.refine_passes,
        "refine_radius": method.refine_radius,
        "max_run": method.max_run,
        "compensation_sigma": method.compensation_sigma,
        "joint_weight_power": method.joint_weight_power,
        "metric": method.metric,
    }


@dataclass
class VelocityMap:
    """The result of :func:`velocity_time_map`.

    Attributes:
        time_map: ``(n,)`` fractional frame of the other take per reference frame (monotone, in
            ``[0, m - 1]``): what the warped take uses.
        path: ``(K, 2)`` DTW path *on the whole takes' frame indices* (from the two spans' first frames to
            their last frames when ``ends="rest"``).
        raw_time_map: ``(n,)`` the same before smoothing (rests mapped linearly).
        reference_span, other_span: ``(first, last)`` frames that were aligned.
        cost: the DTW cost of the velocity path (step 3) on the features.
    """

    time_map: np.ndarray
    path: np.ndarray
    raw_time_map: np.ndarray
    reference_span: tuple[int, int]
    other_span: tuple[int, int]
    cost: float


def compensate_style(x: Any, y: Any, path: Any, sigma: float = 8.0) -> np.ndarray:
    """``y`` with the style's gain and slow offset against ``x`` removed, given a path between them: the Rust
    compensation that Adaptive DTW uses (one implementation).

    Each frame ``j`` of ``y`` gets ``x̄(j)``, the mean of the ``x`` frames the path matches to it. Per
    coordinate ``k`` the gain ``g_k = Σ_j y_jk x̄_jk / Σ_j x̄_jk²`` (least squares, clipped to [0.5, 2]; 1 where the
    matched reference carries no energy) and the offset ``o_k(j)`` = the residual ``y_jk − g_k x̄_jk`` smoothed by
    a Gaussian of ``sigma`` frames (as ``gaussian_filter1d(mode="nearest")``) are estimated, and ``(y − o) / g``
    is returned, ``(m, d)``.
    """
    from stylewarp import _core

    xs = np.ascontiguousarray(x, dtype=np.float64)
    ys = np.ascontiguousarray(y, dtype=np.float64)
    p = np.ascontiguousarray(path, dtype=np.int64)
    if np.any(np.bincount(p[:, 1], minlength=len(ys)) == 0):
        raise InvalidInputError("the path must visit every frame of y")
    return _core.compensate(xs, ys, p, float(sigma))


def path_window(path: Any, n: int, m: int, radius: int) -> tuple[np.ndarray, np.ndarray]:
    """``(lo, hi)``, ``(n,)`` int64 each: for every row ``i``, the columns the path visits there grown by
    ``radius`` on each side and clipped to ``[0, m - 1]`` (a window for :func:`stylewarp.dtw`: monotone,
    connected, covering both corners)."""
    p = np.asarray(path, dtype=np.int64)
    lo = np.full(n, m, dtype=np.int64)
    hi = np.full(n, -1, dtype=np.int64)
    np.minimum.at(lo, p[:, 0], p[:, 1])
    np.maximum.at(hi, p[:, 0], p[:, 1])
    return np.maximum(lo - radius, 0), np.minimum(hi + radius, m - 1)


def _refine(
    x: np.ndarray,
    y: np.ndarray,
    path: np.ndarray,
    radius: int,
    max_run: int | None,
    sigma: float,
    memory_limit: int | None = None,
) -> np.ndarray:
    """One compensated refinement: the new path of ``x`` against the compensated ``y`` near ``path``, with at
    most ``max_run`` holds or skips — the limit is dropped for the pass where it admits no path in the window.

    ``x``, ``y``: contiguous float64 series; ``path``: a warping path between them (a DTW's, so it visits every
    frame of ``y``: :func:`compensate_style`'s check holds). The Rust calls are made directly, as
    :func:`compensate_style` and :func:`stylewarp.dtw` make them."""
    from stylewarp import _core

    yc = _core.compensate(x, y, path, float(sigma))
    lo, hi = path_window(path, len(x), len(y), radius)
    if max_run:
        try:
            return _core.dtw_window(x, yc, lo, hi, _core.Dtw(max_run=max_run), memory_limit).path
        except _core.InfeasibleAlignmentError:
            pass
    return _core.dtw_window(x, yc, lo, hi, _core.Dtw(), memory_limit).path


def velocity_features(
    motion: Any, features: str = "positions", velocity_sigma: float = DEFAULT_VELOCITY_SIGMA, basis: Any = None
) -> np.ndarray:
    """Per-frame velocity features of a take: ``"positions"`` (:func:`position_velocity_features`) or
    ``"eigenpostures"`` (:func:`coordinate_velocity_features` of ``basis.transform(motion)``; needs
    ``basis``)."""
    if features == "positions":
        return position_velocity_features(motion, velocity_sigma)
    if features == "eigenpostures":
        if basis is None:
            raise InvalidInputError('features="eigenpostures" needs the basis the takes are projected into')
        return coordinate_velocity_features(basis.transform(motion), velocity_sigma)
    raise InvalidInputError(f"unknown features {features!r}; use 'positions' or 'eigenpostures'")


def velocity_time_map(
    reference: Any,
    other: Any,
    features: str | None = None,
    velocity_sigma: float | None = None,
    map_sigma: float | None = None,
    ends: str | None = None,
    rest_share: float | None = None,
    rest_tempo: float | None = 1.0,
    refine_passes: int | None = None,
    refine_radius: int | None = None,
    max_run: int | None | bool = None,
    compensation_sigma: float | None = None,
    joint_weight_power: float | None = None,
    metric: Literal["euclidean", "sqeuclidean"] | None = None,
    basis: Any = None,
    reference_features: np.ndarray | None = None,
    other_features: np.ndarray | None = None,
    reference_coords: np.ndarray | None = None,
    other_coords: np.ndarray | None = None,
    reference_span: tuple[int, int] | None = None,
) -> VelocityMap:
    """Aligns ``other`` to ``reference`` (two :class:`stylewarp.Motion` takes of one skeleton) with the
    velocity pipeline (module docs) and returns the smoothed time map. A parameter left at ``None`` takes
    ``stylewarp.Velocity()``'s default; ``max_run=False`` means no run limit.

    Args:
        reference, other: the two takes (same skeleton, same frame rate).
        features, velocity_sigma: the velocity features of step 1.
        map_sigma: smoothing of the time map, reference frames (0 keeps the path's own map).
        ends, rest_share, rest_tempo: free rests (step 2; see :func:`stylewarp._smoothing.span_time_map`).
        refine_passes, refine_radius, max_run, compensation_sigma: the compensated refinement (step 4).
        basis: the :class:`stylewarp.EigenpostureBasis` of the refinement (and of ``"eigenpostures"``
            features); default: fitted on the reference with 4 components, plain scores, as ``align`` does.
        reference_features, other_features: precomputed :func:`velocity_features` (e.g. the reference's,
            shared by many pairs); reference_coords, other_coords: precomputed ``basis.transform`` of the
            takes; reference_span: the reference's precomputed active span (``ends="rest"``).
    """
    import stylewarp

    given = {
        "features": features,
        "velocity_sigma": velocity_sigma,
        "map_sigma": map_sigma,
        "ends": ends,
        "rest_share": rest_share,
        "refine_passes": refine_passes,
        "refine_radius": refine_radius,
        "max_run": max_run,
        "compensation_sigma": compensation_sigma,
        "joint_weight_power": joint_weight_power,
        "metric": metric,
    }
    p = {**_defaults(), **{k: v for k, v in given.items() if v is not None}}
    features, velocity_sigma, map_sigma = p["features"], p["velocity_sigma"], p["map_sigma"]
    if _usable_features(features, reference) != features:
        warnings.warn(
            "the skeleton has no bone lengths (every offset is zero, as in AMASS files), so its joint positions do "
            "not move: the velocities of the eigenposture coordinates are aligned instead",
            AlignmentWarning,
            stacklevel=3,
        )
        features = "eigenpostures"
    ends, rest_share, refine_passes = p["ends"], p["rest_share"], p["refine_passes"]
    refine_radius, compensation_sigma = p["refine_radius"], p["compensation_sigma"]
    max_run = p["max_run"] if p["max_run"] is not False else None
    need_coords = refine_passes > 0 and (reference_coords is None or other_coords is None)
    if basis is None and (need_coords or features == "eigenpostures"):
        basis = stylewarp.EigenpostureBasis.fit(reference, n_components=4, whiten=False)
    fx, fy = reference_features, other_features
    reference_speed = other_speed = None
    # each take's forward kinematics and hip-relative positions once, for its velocity features and its speed
    if features == "positions" and ends == "rest":
        if fx is None and reference_span is None:
            fx, reference_speed = take_velocity(reference, velocity_sigma)
        if fy is None:
            fy, other_speed = take_velocity(other, velocity_sigma)
    need_reference = (fx is None and features == "positions") or (
        ends == "rest" and reference_span is None and reference_speed is None
    )
    reference_kinematics = motion_kinematics(reference) if need_reference else None
    if fx is None:
        if features == "positions":
            fx = position_velocity_features(reference, velocity_sigma, kinematics=reference_kinematics)
        else:
            fx = velocity_features(reference, features, velocity_sigma, basis)
    need = (fy is None and features == "positions") or (ends == "rest" and other_speed is None)
    other_kinematics = motion_kinematics(other) if need else None
    if fy is None:
        if features == "positions":
            fy = position_velocity_features(other, velocity_sigma, kinematics=other_kinematics)
        else:
            fy = velocity_features(other, features, velocity_sigma, basis)
    if ends == "rest":
        if reference_span is None and reference_speed is None:
            reference_speed = joint_speed(reference, velocity_sigma, kinematics=reference_kinematics)
        ra = active_span(reference_speed, rest_share) if reference_span is None else reference_span
        if other_speed is None:
            other_speed = joint_speed(other, velocity_sigma, kinematics=other_kinematics)
        oa = active_span(other_speed, rest_share)
    elif ends == "fixed":
        ra, oa = (0, len(fx) - 1), (0, len(fy) - 1)
    else:
        raise InvalidInputError(f"unknown ends {ends!r}; use 'rest' or 'fixed'")
    x = y = None
    if refine_passes > 0:
        x = basis.transform(reference) if reference_coords is None else reference_coords
        y = basis.transform(other) if other_coords is None else other_coords
    return _map_from_features(
        fx, fy, ra, oa, x, y, map_sigma, rest_tempo, refine_passes, refine_radius, max_run, compensation_sigma,
        weighting=(p["joint_weight_power"], 3 if features == "positions" else 1), metric=p["metric"],
    )


def _map_from_features(
    fx: np.ndarray,
    fy: np.ndarray,
    ra: tuple[int, int],
    oa: tuple[int, int],
    x: np.ndarray | None,
    y: np.ndarray | None,
    map_sigma: float,
    rest_tempo: float | None,
    refine_passes: int,
    refine_radius: int,
    max_run: int | None,
    compensation_sigma: float,
    memory_limit: int | None = None,
    weighting: tuple[float, int] = (0.0, 1),
    metric: Literal["euclidean", "sqeuclidean"] = "euclidean",
) -> VelocityMap:
    """Steps 3-5 of the pipeline on velocity features ``fx``, ``fy`` whose active spans are ``ra``, ``oa``;
    ``x``, ``y`` are the series the refinement compensates (unused without refinement passes).
    ``weighting``: ``(power, group)`` of :func:`stylewarp.features.activity_weighted`; ``metric``: the local
    cost of the velocity path."""
    import stylewarp
    from stylewarp.warp import time_map_from_path

    n, m = len(fx), len(fy)
    fx, fy = activity_weighted(fx, fy, *weighting)
    rs, os_ = slice(ra[0], ra[1] + 1), slice(oa[0], oa[1] + 1)
    alignment = stylewarp.dtw(fx[rs], fy[os_], metric=metric, memory_limit=memory_limit)
    path = alignment.path
    if refine_passes > 0:
        assert x is not None and y is not None
        xs = np.ascontiguousarray(np.asarray(x, dtype=np.float64)[rs])
        ys = np.ascontiguousarray(np.asarray(y, dtype=np.float64)[os_])
        for _ in range(refine_passes):
            path = _refine(xs, ys, path, refine_radius, max_run, compensation_sigma, memory_limit)
    raw_core = time_map_from_path(path) + oa[0]
    time_map = span_time_map(raw_core, ra, n, m, map_sigma, rest_tempo)
    raw = span_time_map(raw_core, ra, n, m, 0.0, rest_tempo)
    return VelocityMap(time_map, path + np.array([ra[0], oa[0]]), raw, ra, oa, float(alignment.cost))


def _corner_path(start: tuple[int, int], stop: tuple[int, int]) -> np.ndarray:
    """The cells of a monotone path from ``start`` to ``stop`` (both included) as close to the straight line
    as the steps allow."""
    (i0, j0), (i1, j1) = start, stop
    di, dj = i1 - i0, j1 - j0
    steps = max(di, dj)
    if steps == 0:
        return np.array([start], dtype=np.int64)
    t = np.arange(steps + 1) / steps
    cells = np.stack((i0 + np.round(t * di), j0 + np.round(t * dj)), axis=1).astype(np.int64)
    return cells


def _full_path(core: np.ndarray, n: int, m: int) -> np.ndarray:
    """``core`` (a path between two inner cells) extended by straight rests to ``(0, 0)`` and ``(n-1, m-1)``."""
    head = _corner_path((0, 0), (int(core[0, 0]), int(core[0, 1])))
    tail = _corner_path((int(core[-1, 0]), int(core[-1, 1])), (n - 1, m - 1))
    return np.concatenate((head[:-1], core, tail[1:]))


def _alignment(vm: VelocityMap, x: np.ndarray, y: np.ndarray) -> Any:
    """The :class:`stylewarp.Alignment` of a velocity map: the path the smoothed time map follows
    (:func:`stylewarp.warp.path_of_time_map`, so that its holds and skips are those the warped take shows),
    the velocity DTW's cost, the plain distance between ``x`` and ``y`` along that path and the smoothed map.
    ``vm.path`` keeps the velocity DTW's own path."""
    from stylewarp._alignment import Alignment
    from stylewarp.warp import path_of_time_map

    path = path_of_time_map(vm.time_map, len(y))
    distance = float(np.linalg.norm(x[path[:, 0]] - y[path[:, 1]], axis=1).sum())
    return Alignment(path, vm.cost, distance, time_map=vm.time_map)


def reference_precomputation(method: Any, reference: Any, basis: Any) -> dict[str, Any]:
    """What :func:`velocity_alignment` computes from the reference alone (its velocity features and active
    span), for many pairs with one reference: pass it as ``velocity_alignment(..., **precomputed)``; the
    results are the same bits as without it."""
    p = _keywords(method)
    features = _usable_features(p["features"], reference)
    out: dict[str, Any] = {"reference_features": velocity_features(reference, features, p["velocity_sigma"], basis)}
    if p["ends"] == "rest":
        out["reference_span"] = active_span(joint_speed(reference, p["velocity_sigma"]), p["rest_share"])
    return out


def velocity_alignment(
    method: Any, reference: Any, other: Any, basis: Any, x: np.ndarray, y: np.ndarray, **precomputed: Any
) -> Any:
    """``method`` (a ``stylewarp.Velocity``) on two takes whose eigenposture coordinates in ``basis`` are
    ``x`` and ``y``: an :class:`stylewarp.Alignment` whose ``time_map`` is the smoothed map.
    ``precomputed``: :func:`reference_precomputation` of the reference (optional)."""
    vm = velocity_time_map(
        reference, other, **_keywords(method), basis=basis, reference_coords=x, other_coords=y, **precomputed
    )
    return _alignment(vm, x, y)


def align_series(method: Any, x: Any, y: Any, memory_limit: int | None = None) -> Any:
    """``method`` (a ``stylewarp.Velocity``) on two series, one frame per row: the velocities of the series
    themselves, rests where a series' speed is below ``rest_share`` of its 95th percentile, refinement on the
    series."""
    from stylewarp._arguments import as_series_pair
    from stylewarp.features import gaussian_velocity

    xs, ys = as_series_pair(x, y, "velocity")
    p = _keywords(method)
    fx, fy = gaussian_velocity(xs, p["velocity_sigma"]), gaussian_velocity(ys, p["velocity_sigma"])
    if p["ends"] == "rest":
        speed = [np.linalg.norm(gaussian_velocity(s, p["velocity_sigma"], normalize=False), axis=1) for s in (xs, ys)]
        ra, oa = active_span(speed[0], p["rest_share"]), active_span(speed[1], p["rest_share"])
    else:
        ra, oa = (0, len(xs) - 1), (0, len(ys) - 1)
    vm = _map_from_features(
        fx, fy, ra, oa, xs, ys, p["map_sigma"], 1.0, p["refine_passes"], p["refine_radius"], p["max_run"],
        p["compensation_sigma"], memory_limit, weighting=(p["joint_weight_power"], 1), metric=p["metric"],
    )
    return _alignment(vm, xs, ys)
