"""The velocity pipeline (issue 11 prototype): velocity DTW, a compensated refinement, smoothed map, free rests.

:func:`velocity_time_map` is the whole candidate default of :func:`stylewarp.align`, from two takes to the
time map that warps the other take onto the reference timeline:

1. **Velocity features** per take (:mod:`stylewarp.features`): the Gaussian-derivative velocity
   (``velocity_sigma`` frames) of the hip-relative joint positions (``features="positions"``) or of the
   eigenposture coordinates (``features="eigenpostures"``), scaled to unit mean spread.
2. **Free rests** (``ends="rest"``): the active span of each take (:func:`stylewarp.features.active_span` of
   the mean joint speed at ``rest_share`` of its 95th percentile). Only the active spans are aligned; the idle
   lead-in and lead-out play at tempo 1 and are skipped or held where the two takes idle for different
   lengths (:func:`stylewarp._smoothing.span_time_map`). ``ends="fixed"`` aligns the whole takes.
3. **Velocity path**: classic DTW (:func:`stylewarp.dtw`) on the velocity features of the spans. Velocities
   ignore the posture offsets and amplitude changes of a style, so this path follows the onsets, peaks and
   stops of the motion.
4. **Compensated refinement** (``refine_passes`` times, 0 disables it): along the current path, the other
   take's eigenposture coordinates get a per-coordinate gain and a slow offset (:func:`compensate_style`,
   the same model as :func:`stylewarp.adaptive_dtw`'s style compensation) removed, and the coordinates are
   re-aligned by exact DTW with ``max_run`` inside the current path grown by ``refine_radius`` frames
   (:func:`path_window`). Velocities alone are vague where one take pauses and the other does not (both have
   no clear velocity to match); the compensated poses pin those stretches down.
5. **Smoothing**: the path's time map (:func:`stylewarp.warp.time_map_from_path`) smoothed by a Gaussian of
   ``map_sigma`` reference frames (point-reflected at the ends) and made monotone
   (:func:`stylewarp._smoothing.smooth_time_map`), so that the warped take has no jumps or freezes.
"""

from __future__ import annotations

from dataclasses import dataclass
from typing import Any

import numpy as np

from stylewarp._smoothing import span_time_map
from stylewarp.features import (
    DEFAULT_VELOCITY_SIGMA,
    active_span,
    coordinate_velocity_features,
    joint_speed,
    position_velocity_features,
)

__all__ = [
    "DEFAULT_PARAMS",
    "VelocityMap",
    "compensate_style",
    "path_window",
    "velocity_features",
    "velocity_time_map",
]

#: The candidate default's parameters, written down once (issue 11 §2; README "Phase-event evaluation").
DEFAULT_PARAMS: dict[str, Any] = {
    "features": "positions",
    "velocity_sigma": 2.0,  # frames: Gaussian derivative of the hip-relative joint positions
    "rest_share": 0.1,  # a take rests below 10 % of the 95th percentile of its mean joint speed
    "rest_tempo": 1.0,  # idle lead-in / lead-out play in real time, skipped or held
    "refine_passes": 4,  # compensated refinements of the velocity path
    "refine_radius": 20,  # frames around the current path
    "max_run": 3,  # holds / skips of the refinement's path (relaxed if infeasible in the window)
    "compensation_sigma": 8.0,  # frames: the slow offset of the style compensation
    "map_sigma": 3.0,  # reference frames: smoothing of the time map (0.1 s at 30 fps)
}

#: A take rests where its mean joint speed is below this share of its 95th percentile.
DEFAULT_REST_SHARE = DEFAULT_PARAMS["rest_share"]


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
    """``y`` with the style's gain and slow offset against ``x`` removed, given a path between them.

    Each frame ``j`` of ``y`` gets ``x̄(j)``, the mean of the ``x`` frames the path matches to it. Per
    coordinate ``k`` the gain ``g_k = Σ_j y_jk x̄_jk / Σ_j x̄_jk²`` (least squares, clipped to [0.5, 2]) and the
    offset ``o_k(j)`` = the residual ``y_jk − g_k x̄_jk`` smoothed by a Gaussian of ``sigma`` frames
    (``mode="nearest"``) are estimated, and ``(y − o) / g`` is returned, ``(m, d)``.
    """
    from scipy.ndimage import gaussian_filter1d

    x = np.asarray(x, dtype=np.float64)
    y = np.asarray(y, dtype=np.float64)
    p = np.asarray(path, dtype=np.int64)
    sums = np.zeros_like(y)
    counts = np.zeros(len(y))
    np.add.at(sums, p[:, 1], x[p[:, 0]])
    np.add.at(counts, p[:, 1], 1.0)
    if np.any(counts == 0):
        raise ValueError("the path must visit every frame of y")
    xb = sums / counts[:, None]
    gain = np.clip((y * xb).sum(axis=0) / np.maximum((xb * xb).sum(axis=0), 1e-300), 0.5, 2.0)
    offset = gaussian_filter1d(y - gain * xb, sigma, axis=0, mode="nearest") if sigma > 0 else y - gain * xb
    return (y - offset) / gain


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


def _refine(x: np.ndarray, y: np.ndarray, path: np.ndarray, radius: int, max_run: int | None, sigma: float):
    """One compensated refinement: the new path of ``x`` against the compensated ``y`` near ``path``."""
    import stylewarp

    yc = compensate_style(x, y, path, sigma)
    window = path_window(path, len(x), len(y), radius)
    if max_run:
        try:
            return stylewarp.dtw(x, yc, window=window, max_run=max_run).path
        except stylewarp.InfeasibleAlignmentError:
            pass
    return stylewarp.dtw(x, yc, window=window).path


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
            raise ValueError('features="eigenpostures" needs the basis the takes are projected into')
        return coordinate_velocity_features(basis.transform(motion), velocity_sigma)
    raise ValueError(f"unknown features {features!r}; use 'positions' or 'eigenpostures'")


def velocity_time_map(
    reference: Any,
    other: Any,
    features: str = DEFAULT_PARAMS["features"],
    velocity_sigma: float = DEFAULT_PARAMS["velocity_sigma"],
    map_sigma: float = DEFAULT_PARAMS["map_sigma"],
    ends: str = "rest",
    rest_share: float = DEFAULT_PARAMS["rest_share"],
    rest_tempo: float | None = DEFAULT_PARAMS["rest_tempo"],
    refine_passes: int = DEFAULT_PARAMS["refine_passes"],
    refine_radius: int = DEFAULT_PARAMS["refine_radius"],
    max_run: int | None = DEFAULT_PARAMS["max_run"],
    compensation_sigma: float = DEFAULT_PARAMS["compensation_sigma"],
    basis: Any = None,
    reference_features: np.ndarray | None = None,
    other_features: np.ndarray | None = None,
    reference_coords: np.ndarray | None = None,
    other_coords: np.ndarray | None = None,
) -> VelocityMap:
    """Aligns ``other`` to ``reference`` (two :class:`stylewarp.Motion` takes of one skeleton) with the
    velocity pipeline (module docs; defaults in :data:`DEFAULT_PARAMS`) and returns the smoothed time map.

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
            takes.
    """
    import stylewarp
    from stylewarp.warp import time_map_from_path

    need_coords = refine_passes > 0 and (reference_coords is None or other_coords is None)
    if basis is None and (need_coords or features == "eigenpostures"):
        basis = stylewarp.EigenpostureBasis.fit(reference, n_components=4, whiten=False)
    fx = reference_features
    if fx is None:
        fx = velocity_features(reference, features, velocity_sigma, basis)
    fy = other_features
    if fy is None:
        fy = velocity_features(other, features, velocity_sigma, basis)
    n, m = len(fx), len(fy)
    if ends == "rest":
        ra = active_span(joint_speed(reference), rest_share)
        oa = active_span(joint_speed(other), rest_share)
    elif ends == "fixed":
        ra, oa = (0, n - 1), (0, m - 1)
    else:
        raise ValueError(f"unknown ends {ends!r}; use 'rest' or 'fixed'")
    rs, os_ = slice(ra[0], ra[1] + 1), slice(oa[0], oa[1] + 1)
    alignment = stylewarp.dtw(fx[rs], fy[os_])
    path = alignment.path
    if refine_passes > 0:
        x = basis.transform(reference) if reference_coords is None else reference_coords
        y = basis.transform(other) if other_coords is None else other_coords
        for _ in range(refine_passes):
            path = _refine(x[rs], y[os_], path, refine_radius, max_run, compensation_sigma)
    raw_core = time_map_from_path(path) + oa[0]
    time_map = span_time_map(raw_core, ra, n, m, map_sigma, rest_tempo)
    raw = span_time_map(raw_core, ra, n, m, 0.0, rest_tempo)
    return VelocityMap(time_map, path + np.array([ra[0], oa[0]]), raw, ra, oa, float(alignment.cost))
