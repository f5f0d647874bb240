"""The velocity pipeline of ``stylewarp.Velocity``, the default method of :func:`stylewarp.align`: DTW with the
squared cost on joint velocities weighted by the reference's motion, free rests, a smoothed map (compensated
refinements optional).

The pipeline runs in the Rust core (``stylewarp::velocity_align``; its module docs list the stages):

1. **Velocity features** per take: the Gaussian-derivative velocity (``velocity_sigma`` frames) of the
   hip-relative joint positions (``features="positions"``) or of the eigenposture coordinates
   (``features="eigenpostures"``), scaled to unit mean spread, then each joint (or coordinate) weighted by the
   reference's RMS speed of it to the power ``joint_weight_power`` (the same weights for both takes).
2. **Free rests**: the active span of each take (the mean joint speed at ``rest_share`` of its 95th
   percentile). Only the active spans are aligned; the idle lead-in and lead-out play at tempo 1
   (:func:`stylewarp._smoothing.span_time_map`). ``rest_share=False`` aligns the whole takes.
3. **Velocity path**: classic DTW on the velocity features of the spans, with the local cost ``metric``.
4. **Compensated refinement** (``refine_passes`` times; 0, the default, skips it): along the current path, the
   other take's eigenposture coordinates get a per-coordinate gain and a slow offset removed
   (:func:`compensate_style`), and the coordinates are re-aligned by exact DTW with ``max_run`` inside the
   current path grown by ``refine_radius`` frames.
5. **Smoothing**: the path's time map smoothed by a Gaussian of ``map_sigma`` reference frames and made
   monotone (:func:`stylewarp._smoothing.smooth_time_map`).

This module fits the eigenposture basis where the method needs one (the basis lives in Python), turns the
skeleton-without-bone-lengths case into eigenposture features with a warning, and wraps the results.
"""

from __future__ import annotations

import warnings
from dataclasses import dataclass
from typing import Any

import numpy as np

from stylewarp import _core
from stylewarp._alignment import Alignment
from stylewarp._arguments import as_series_pair
from stylewarp._core import InvalidInputError, Velocity
from stylewarp.basis import EigenpostureBasis  # basis imports this module's callers
from stylewarp.results import AlignmentWarning

__all__ = [
    "VelocityMap",
    "align_series",
    "compensate_style",
    "prepare_take",
    "velocity_alignment",
    "velocity_features",
    "velocity_time_map",
]

#: What :func:`prepare_take` returns: the take's velocity features ``(n, d)``, its active span
#: ``(first, last)`` and the columns per joint of the features (3 for positions, 1 for coordinates).
PreparedTake = tuple[np.ndarray, tuple[int, int], int]


@dataclass
class VelocityMap:
    """The result of :func:`velocity_time_map`.

    Attributes:
        time_map: ``(n,)`` fractional frame of the other take per reference frame (monotone, in
            ``[0, m - 1]``): what the warped take uses.
        path: ``(K, 2)`` DTW path *on the whole takes' frame indices* (from the two spans' first frames to
            their last frames when rests are free).
        raw_time_map: ``(n,)`` the same before smoothing (rests at tempo 1).
        reference_span, other_span: ``(first, last)`` frames that were aligned.
        cost: the DTW cost of the velocity path (step 3) on the features.
    """

    time_map: np.ndarray
    path: np.ndarray
    raw_time_map: np.ndarray
    reference_span: tuple[int, int]
    other_span: tuple[int, int]
    cost: float


def compensate_style(x: Any, y: Any, path: Any, sigma: float | None = None) -> np.ndarray:
    """``y`` with the style's gain and slow offset against ``x`` removed, given a path between them: the Rust
    compensation that Adaptive DTW uses (one implementation).

    Each frame ``j`` of ``y`` gets ``x̄(j)``, the mean of the ``x`` frames the path matches to it. Per
    coordinate ``k`` the gain ``g_k = Σ_j y_jk x̄_jk / Σ_j x̄_jk²`` (least squares, clipped to [0.5, 2]; 1 where the
    matched reference carries no energy) and the offset ``o_k(j)`` = the residual ``y_jk − g_k x̄_jk`` smoothed by
    a Gaussian of ``sigma`` frames (default ``Velocity().compensation_sigma``) are estimated, and
    ``(y − o) / g`` is returned, ``(m, d)``.
    """
    xs = np.ascontiguousarray(x, dtype=np.float64)
    ys = np.ascontiguousarray(y, dtype=np.float64)
    p = np.ascontiguousarray(path, dtype=np.int64)
    if np.any(np.bincount(p[:, 1], minlength=len(ys)) == 0):
        raise InvalidInputError("the path must visit every frame of y")
    width = Velocity().compensation_sigma if sigma is None else float(sigma)
    return _core.compensate(xs, ys, p, width)


def _usable(method: Any, reference: Any) -> Any:
    """``method``, or the same with ``features="eigenpostures"`` (and a warning) for ``"positions"`` on a
    skeleton without bone lengths (every offset zero, as in AMASS files), whose joint positions do not move."""
    if method.features == "positions" and not np.any(np.asarray(reference.offsets)):
        warnings.warn(
            "the skeleton has no bone lengths (every offset is zero, as in AMASS files), so its joint positions do "
            "not move: the velocities of the eigenposture coordinates are aligned instead",
            AlignmentWarning,
            stacklevel=4,
        )
        return Velocity.from_dict({**method.to_dict(), "features": "eigenpostures"})
    return method


def prepare_take(method: Any, take: Any, coords: np.ndarray | None = None) -> PreparedTake:
    """Steps 1-2 for one take (a :class:`stylewarp.Motion`) under ``method`` (a ``stylewarp.Velocity``): its
    velocity features, active span and columns per joint; ``coords``: its eigenposture coordinates (needed for
    ``features="eigenpostures"``). For a reference shared by many takes, prepare it once."""
    c = None if coords is None else np.ascontiguousarray(coords, dtype=np.float64)
    return _core.velocity_prepare(method, take, c)


def velocity_features(motion: Any, features: str = "positions", velocity_sigma: float | None = None,
                      basis: Any = None) -> np.ndarray:
    """Per-frame velocity features of a take: ``"positions"`` (hip-relative joint positions) or
    ``"eigenpostures"`` (the velocities of ``basis.transform(motion)``; needs ``basis``), unit mean spread."""
    sigma = Velocity().velocity_sigma if velocity_sigma is None else velocity_sigma
    method = Velocity(features=features, velocity_sigma=sigma, rest_share=False)
    if features == "eigenpostures" and basis is None:
        raise InvalidInputError('features="eigenpostures" needs the basis the takes are projected into')
    coords = basis.transform(motion) if features == "eigenpostures" else None
    return prepare_take(method, motion, coords)[0]


def velocity_time_map(
    reference: Any,
    other: Any,
    method: Any = None,
    *,
    rest_tempo: float | None = 1.0,
    basis: Any = None,
    reference_coords: np.ndarray | None = None,
    other_coords: np.ndarray | None = None,
    reference_prepared: PreparedTake | None = None,
    other_prepared: PreparedTake | None = None,
    memory_limit: int | None = None,
) -> VelocityMap:
    """Aligns ``other`` to ``reference`` (two :class:`stylewarp.Motion` takes of one skeleton) with ``method``
    (a ``stylewarp.Velocity``; default ``Velocity()``) and returns the smoothed time map (module docs).

    Args:
        reference, other: the two takes (same skeleton, same frame rate).
        method: the parameters (``Velocity(rest_share=False)`` aligns whole takes, ``max_run=False`` drops
            the refinements' run limit).
        rest_tempo: other frames per reference frame in the rests (``None`` stretches them linearly; see
            :func:`stylewarp._smoothing.span_time_map`).
        basis: the :class:`stylewarp.EigenpostureBasis` of the refinement (and of ``"eigenpostures"``
            features) when the coordinates are not given; default: fitted on the reference with 4 components,
            plain scores, as ``align`` does.
        reference_coords, other_coords: precomputed ``basis.transform`` of the takes.
        reference_prepared, other_prepared: precomputed :func:`prepare_take` of the takes under ``method``
            (e.g. the reference's, shared by many pairs).
        memory_limit: the DTW's memory budget in bytes.
    """
    method = _usable(Velocity() if method is None else method, reference)
    needs_coords = method.refine_passes > 0 or method.features == "eigenpostures"
    x, y = reference_coords, other_coords
    if needs_coords and (x is None or y is None):
        if basis is None:
            basis = EigenpostureBasis.fit(reference, n_components=4, whiten=False)
        x = basis.transform(reference) if x is None else x
        y = basis.transform(other) if y is None else y
    if not needs_coords:
        x = y = None
    xs = None if x is None else np.ascontiguousarray(x, dtype=np.float64)
    ys = None if y is None else np.ascontiguousarray(y, dtype=np.float64)
    a = prepare_take(method, reference, xs) if reference_prepared is None else reference_prepared
    b = prepare_take(method, other, ys) if other_prepared is None else other_prepared
    time_map, raw, path, cost = _core.velocity_map(method, a, b, xs, ys, rest_tempo, memory_limit)
    (a0, a1), (b0, b1) = a[1], b[1]
    return VelocityMap(time_map, path, raw, (int(a0), int(a1)), (int(b0), int(b1)), cost)


def _alignment(time_map: np.ndarray, cost: float, x: np.ndarray, y: np.ndarray) -> Alignment:
    """The :class:`stylewarp.Alignment` of a smoothed time map: the path it follows
    (:func:`stylewarp.warp.path_of_time_map`, so that its holds and skips are those the warped take shows),
    the velocity DTW's cost, the plain distance between ``x`` and ``y`` along that path and the map."""
    path = _core.path_of_time_map(time_map, len(y))
    distance = float(np.linalg.norm(x[path[:, 0]] - y[path[:, 1]], axis=1).sum())
    return Alignment(path, cost, distance, time_map=time_map)


def reference_precomputation(method: Any, reference: Any, basis: Any) -> dict[str, Any]:
    """What :func:`velocity_alignment` computes from the reference alone (its prepared take), for many pairs
    with one reference: pass it as ``velocity_alignment(..., **precomputed)``; the results are the same bits
    as without it."""
    method = _usable(method, reference)
    coords = basis.transform(reference) if method.features == "eigenpostures" else None
    return {"reference_prepared": prepare_take(method, reference, coords)}


def velocity_alignment(
    method: Any, reference: Any, other: Any, basis: Any, x: np.ndarray, y: np.ndarray, **precomputed: Any
) -> Alignment:
    """``method`` (a ``stylewarp.Velocity``) on two takes whose eigenposture coordinates in ``basis`` are
    ``x`` and ``y``: an :class:`stylewarp.Alignment` whose ``time_map`` is the smoothed map.
    ``precomputed``: :func:`reference_precomputation` of the reference (optional)."""
    vm = velocity_time_map(
        reference, other, method, basis=basis, reference_coords=x, other_coords=y, **precomputed
    )
    return _alignment(vm.time_map, vm.cost, np.asarray(x), np.asarray(y))


def align_series(method: Any, x: Any, y: Any, memory_limit: int | None = None) -> Alignment:
    """``method`` (a ``stylewarp.Velocity``) on two series, one frame per row: the velocities of the series
    themselves, rests where a series' speed is below ``rest_share`` of its 95th percentile, refinement on the
    series (``stylewarp::velocity_align::align_series``)."""
    xs, ys = as_series_pair(x, y, "velocity")
    time_map, path, cost, distance = _core.velocity_series(method, xs, ys, memory_limit)
    return Alignment(path, cost, distance, time_map=time_map)
