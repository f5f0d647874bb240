"""The velocity pipeline (issue 11 prototype): velocity features, classic DTW, smoothed time map, free rests.

:func:`velocity_time_map` is the whole candidate default of :func:`stylewarp.align`, from two takes to the
time map that warps the other take onto the reference timeline:

1. features per take (:mod:`stylewarp.features`): the Gaussian-derivative velocity (``velocity_sigma``
   frames) of the hip-relative joint positions (``features="positions"``) or of the eigenposture coordinates
   (``features="eigenpostures"``), scaled to unit mean spread;
2. with ``ends="rest"``: the active span of each take (:func:`stylewarp.features.active_span` of the mean
   joint speed at ``rest_share`` of its 95th percentile); only the active spans are aligned, the idle lead-in
   and lead-out map linearly onto each other (:func:`stylewarp._smoothing.span_time_map`). ``ends="fixed"``
   aligns the whole takes;
3. classic DTW (:func:`stylewarp.dtw`) on the features;
4. the path's time map (:func:`stylewarp.warp.time_map_from_path`) smoothed by a Gaussian of ``map_sigma``
   reference frames and made monotone (:func:`stylewarp._smoothing.smooth_time_map`).
"""

from __future__ import annotations

from dataclasses import dataclass
from typing import Any

import numpy as np

from stylewarp._smoothing import DEFAULT_MAP_SIGMA, smooth_time_map, span_time_map
from stylewarp.features import (
    DEFAULT_VELOCITY_SIGMA,
    active_span,
    coordinate_velocity_features,
    joint_speed,
    position_velocity_features,
)

__all__ = ["DEFAULT_REST_SHARE", "VelocityMap", "velocity_features", "velocity_time_map"]

#: A take rests where its mean joint speed is below this share of its 95th percentile.
DEFAULT_REST_SHARE = 0.1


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
        cost: the DTW cost on the features.
    """

    time_map: np.ndarray
    path: np.ndarray
    raw_time_map: np.ndarray
    reference_span: tuple[int, int]
    other_span: tuple[int, int]
    cost: float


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
    features: str = "positions",
    velocity_sigma: float = DEFAULT_VELOCITY_SIGMA,
    map_sigma: float = DEFAULT_MAP_SIGMA,
    ends: str = "rest",
    rest_share: float = DEFAULT_REST_SHARE,
    rest_tempo: float | None = 1.0,
    basis: Any = None,
    reference_features: np.ndarray | None = None,
    other_features: np.ndarray | None = None,
) -> VelocityMap:
    """Aligns ``other`` to ``reference`` (two :class:`stylewarp.Motion` takes of one skeleton) with the
    velocity pipeline (module docs) and returns the smoothed time map.

    ``rest_tempo``: how the idle lead-in and lead-out map (:func:`stylewarp._smoothing.span_time_map`):
    played in real time, skipped or held (1.0, default), or stretched onto each other (``None``).
    ``reference_features`` / ``other_features``: precomputed :func:`velocity_features` (e.g. the reference's,
    shared by many pairs).
    """
    import stylewarp
    from stylewarp.warp import time_map_from_path

    fx = reference_features if reference_features is not None else velocity_features(
        reference, features, velocity_sigma, basis
    )
    fy = other_features if other_features is not None else velocity_features(other, features, velocity_sigma, basis)
    n, m = len(fx), len(fy)
    if ends == "rest":
        ra = active_span(joint_speed(reference), rest_share)
        oa = active_span(joint_speed(other), rest_share)
    elif ends == "fixed":
        ra, oa = (0, n - 1), (0, m - 1)
    else:
        raise ValueError(f"unknown ends {ends!r}; use 'rest' or 'fixed'")
    alignment = stylewarp.dtw(fx[ra[0] : ra[1] + 1], fy[oa[0] : oa[1] + 1])
    raw_core = time_map_from_path(alignment.path) + oa[0]
    time_map = span_time_map(raw_core, ra, n, m, map_sigma, rest_tempo)
    raw = span_time_map(raw_core, ra, n, m, 0.0, rest_tempo)
    path = alignment.path + np.array([ra[0], oa[0]])
    return VelocityMap(time_map, path, raw, ra, oa, float(alignment.cost))
