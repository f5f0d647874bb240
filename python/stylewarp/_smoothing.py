"""Time maps from warping paths, smoothed, and with idle lead-in / lead-out treated as free (issue 11).

A DTW path on velocity features follows the timing of a gesture closely but moves in integer steps: holds and
skips that a viewer sees as freezes and jumps of the warped take. :func:`smooth_time_map` smooths the path's
time map (:func:`stylewarp.warp.time_map_from_path`) with a Gaussian of ``sigma`` frames of the reference and
makes it monotone; the local tempo then changes over a few hundred milliseconds instead of from one frame to
the next, and jumps of up to about ``sigma`` frames are spread evenly.

:func:`span_time_map` aligns only the *active* spans of the two takes (where they move) and maps the idle
lead-in and lead-out linearly onto each other: a rest before or after the gesture may be held or skipped
freely, and the difference in how long two takes idle no longer leaks into the timing of the motion itself.
"""

from __future__ import annotations

from typing import Any

import numpy as np

from stylewarp import _core
from stylewarp._core import InvalidInputError, Velocity

__all__ = ["DEFAULT_MAP_SIGMA", "smooth_time_map", "span_time_map"]

#: Standard deviation, in reference frames, of the time-map smoothing: ``stylewarp.Velocity()``'s (the Rust
#: default).
DEFAULT_MAP_SIGMA: float = Velocity().map_sigma


def _map(values: Any, name: str) -> np.ndarray:
    """A time map as a contiguous 1-D float64 array."""
    tau = np.ascontiguousarray(values, dtype=np.float64)
    if tau.ndim != 1:
        raise InvalidInputError(f"{name} must be a 1-D array of fractional frames; got shape {tau.shape}")
    return tau


def smooth_time_map(time_map: Any, sigma: float = DEFAULT_MAP_SIGMA, m: int | None = None) -> np.ndarray:
    """A time map smoothed by a Gaussian of ``sigma`` reference frames, made monotone (running maximum) and
    clipped to ``[0, m - 1]`` (``m`` defaults to no upper clip): ``stylewarp::velocity_align::smooth_time_map``.

    The map is extended past each end by point reflection (``τ(-k) = 2τ(0) - τ(k)``) before filtering, so
    the end values are kept and a straight map (constant tempo) is returned unchanged; a reflection about the
    end value alone (``mode="nearest"``) would pull both ends inwards. ``sigma=0`` returns the map unchanged
    apart from the monotone pass and the clip.
    """
    return _core.smooth_time_map(_map(time_map, "time_map"), float(sigma), m)


def span_time_map(
    active_map: Any,
    reference_span: tuple[int, int],
    n: int,
    m: int,
    sigma: float = DEFAULT_MAP_SIGMA,
    rest_tempo: float | None = 1.0,
) -> np.ndarray:
    """The full ``(n,)`` time map from the time map of the active spans
    (``stylewarp::velocity_align::span_time_map``).

    Args:
        active_map: ``(b - a + 1,)`` fractional frames *of the whole other take* for reference frames
            ``a..b`` (the reference's active span), e.g. ``time_map_from_path(path) + other_span[0]``.
        reference_span: ``(a, b)``, first and last active frame of the reference.
        n, m: frame counts of the reference and the other take.
        sigma: the smoothing of the active part (:func:`smooth_time_map`).
        rest_tempo: other frames per reference frame in the idle lead-in and lead-out. With a number (default
            1: the rest plays in real time) the other take's rest is *skipped* where it is longer than the
            reference's (the warped take starts part-way into it) and its first / last frame *held* where it
            is shorter. ``None`` stretches the other's rest linearly onto the reference's instead (lead-in
            ``0..a`` onto ``0..τ(a)``, lead-out ``b..n-1`` onto ``τ(b)..m-1``).

    The active part is smoothed on its own (so that a long idle stretch does not bend the motion's timing)
    and keeps its end values (:func:`smooth_time_map` reflects the map about them), so the rest joins it
    without a jump.
    """
    span = (int(reference_span[0]), int(reference_span[1]))
    tempo = None if rest_tempo is None else float(rest_tempo)
    return _core.span_time_map(_map(active_map, "active_map"), span, int(n), int(m), float(sigma), tempo)
