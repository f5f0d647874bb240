"""From a warping path to a warped motion: the monotone time map, slerp/lerp resampling, tempo and path stats.

A path pairs frames ``i`` of a *reference* take (column 0, ``n`` frames) with frames ``j`` of an *other* take
(column 1, ``m`` frames). Everything here puts the other take on the reference's timeline.

**Time map** (:func:`time_map_from_path`): for each reference frame ``i`` the fractional frame ``τ(i)`` of the
other take it corresponds to. It is built in two steps:

1. ``τ₀(i)`` = the mean of the ``j`` matched to ``i``. A run of horizontal steps (several other frames on one
   reference frame) becomes its midpoint. ``τ₀`` is non-decreasing because the path is monotone, and two
   neighbours are equal only inside a run of vertical steps (one other frame held over several reference
   frames).
2. Each such plateau is collapsed to a single anchor at its centre (the mean ``i`` of the run, value ``j``) —
   the symmetric counterpart of step 1 — and ``τ`` linearly interpolates the anchors. This makes ``τ``
   *strictly* increasing wherever the path has information on both sides, so a warped motion glides through a
   hold of the path instead of freezing and then jumping. Only reference frames before the first or after the
   last anchor (a path that begins or ends with a hold) keep a constant value. ``τ`` is clipped to
   ``[0, m - 1]``.

**Tempo** (:func:`tempo_curve`): the local time-scale ``dτ/di`` converted to seconds (other take's seconds per
reference second, so that its mean is close to the duration ratio ``len(other) / len(reference)``): above 1
where the other take is slower than the reference (it needs longer for the same content), below 1 where it is
faster. It is the central difference of ``τ`` smoothed by a Gaussian of ``sigma`` seconds (default 0.1 s,
three frames at 30 fps; ``mode="nearest"`` at the ends), which removes the staircase left by the integer path
while keeping changes of tempo that last a few tenths of a second.

**Warping** (:func:`warp_motion`): rotations are slerped between the two frames bracketing ``τ(i)`` (shorter
arc, per joint), local translations (position channels; ``Motion.positions``) linearly interpolated.

**Inverse and retiming** (:func:`inverse_time_map`, :func:`retime`): the inverse of a monotone time map gives
each frame of the other take a fractional reference frame (a hold, several reference frames on one other frame,
maps back to its middle); :func:`retime` plays a take along any monotone time map or tempo curve with the same
slerp as :func:`warp_motion`.
"""

from __future__ import annotations

from typing import Any

import numpy as np

from stylewarp import _core
from stylewarp._core import InvalidInputError
from stylewarp._quaternion import lerp_at, slerp_at
from stylewarp.motion import Motion

__all__ = [
    "inverse_time_map",
    "path_of_time_map",
    "retime",
    "path_statistics",
    "tempo_curve",
    "time_map_from_path",
    "validate_path",
    "warp_motion",
]


def _path_array(path: Any, n: int | None, m: int | None) -> tuple[np.ndarray, int, int]:
    """``(path as a contiguous (K, 2) int64 array, n, m)``, ``n`` and ``m`` defaulting to the last cell plus
    one; the path's steps and ends are checked by the Rust functions it is given to."""
    arr = np.asarray(path)
    if arr.ndim != 2 or arr.shape[1] != 2 or arr.shape[0] == 0:
        raise InvalidInputError(f"a warping path is a non-empty (K, 2) array of frame pairs; got shape {arr.shape}")
    if not np.issubdtype(arr.dtype, np.integer):
        raise InvalidInputError(f"a warping path holds integer frame indices; got dtype {arr.dtype}")
    arr = np.ascontiguousarray(arr, dtype=np.int64)
    n = int(arr[-1, 0]) + 1 if n is None else n
    m = int(arr[-1, 1]) + 1 if m is None else m
    for name, value in (("n", n), ("m", m)):
        if isinstance(value, bool) or not isinstance(value, (int, np.integer)) or not 0 <= value < 2**63:
            raise InvalidInputError(f"{name} must be a frame count (a whole number >= 0), got {value!r}")
    return arr, int(n), int(m)


def validate_path(path: Any, n: int | None = None, m: int | None = None) -> np.ndarray:
    """The path as a ``(K, 2)`` int64 array after checking it is a warping path (starts at ``(0, 0)``, steps
    ``(1, 0)``, ``(0, 1)``, ``(1, 1)``, ends at ``(n - 1, m - 1)`` when ``n`` and ``m`` are given).

    Raises:
        InvalidInputError: naming the first violation.
    """
    arr, n, m = _path_array(path, n, m)
    _core.time_map(arr, n, m)  # validates (the one check of a path, in Rust)
    return arr


def time_map_from_path(path: Any, n: int | None = None, m: int | None = None) -> np.ndarray:
    """For each of the ``n`` reference frames, the fractional frame of the other take, ``(n,)`` float64:
    monotone (strictly increasing except at held ends), in ``[0, m - 1]``; see the module docs.

    ``n`` and ``m`` default to the path's last cell plus one.
    """
    return _core.time_map(*_path_array(path, n, m))  # validates the path too


def path_of_time_map(time_map: Any, m: int) -> np.ndarray:
    """The warping path ``(K, 2)`` that a monotone time map follows: reference frame ``i`` on the other take's
    frame ``round(τ(i))``, consecutive cells joined by horizontal steps where the map advances more than one
    frame (a skip of that many frames, as the warped take shows it), a vertical step where it stays on a frame,
    and from ``(0, 0)`` and to ``(n − 1, m − 1)`` by horizontal steps. The path of a smoothed map (the velocity
    method's) has the holds and skips the warped take shows, not those of the path it was smoothed from.
    """
    tau = np.ascontiguousarray(time_map, dtype=np.float64)
    if tau.ndim != 1:
        raise InvalidInputError("time_map must be a non-empty, non-decreasing 1-D array of finite frames")
    if not isinstance(m, (int, np.integer)) or m < 1:
        raise InvalidInputError(f"the time map must lie in [0, m - 1] for m = {m} frames of the other take")
    return _core.path_of_time_map(tau, int(m))


def tempo_curve(
    time_map: Any, sigma: float = 0.1, reference_frame_time: float = 1.0, other_frame_time: float = 1.0
) -> np.ndarray:
    """Smoothed local time-scale of the other take against the reference, ``(n,)``: seconds of the other take
    per second of the reference (1.0 = same tempo, 2.0 = the other take is twice as slow there).

    Args:
        time_map: ``(n,)`` fractional frames of the other take per reference frame
            (:func:`time_map_from_path`).
        sigma: standard deviation of the Gaussian smoothing in *seconds of the reference*; 0 disables it.
        reference_frame_time: seconds per frame of the reference (default 1: frame units).
        other_frame_time: seconds per frame of the other take (default 1: frame units).
    """
    tau = np.asarray(time_map, dtype=np.float64)
    if tau.ndim != 1 or tau.size == 0 or not np.all(np.isfinite(tau)):
        raise InvalidInputError("time_map must be a non-empty 1-D array of finite fractional frames")
    if not sigma >= 0 or reference_frame_time <= 0 or other_frame_time <= 0:
        raise InvalidInputError("sigma must be >= 0 seconds and frame times > 0 seconds")
    if tau.size == 1:
        return np.ones(1)
    slope = np.gradient(tau) * (other_frame_time / reference_frame_time)
    sigma_frames = sigma / reference_frame_time
    if sigma_frames > 0:  # the crate's Gaussian: scipy.ndimage.gaussian_filter1d(mode="nearest")
        if not sigma_frames <= _core.MAX_SIGMA_FRAMES:
            raise InvalidInputError(
                f"sigma of {sigma:g} s is {sigma_frames:g} reference frames, above the widest Gaussian of "
                f"{_core.MAX_SIGMA_FRAMES:g} frames the crate smooths with"
            )
        slope = _core.gaussian_filter(slope[:, None], sigma_frames, 0)[:, 0]
    return slope


def path_statistics(path: Any) -> dict[str, Any]:
    """Counts of a path's steps and its holds and skips (plain Python numbers); see
    :meth:`stylewarp.Alignment.statistics` for the keys."""
    arr, _, _ = _path_array(path, None, None)
    return dict(_core.path_statistics(arr))  # validates the path too


def warp_motion(other: Any, time_map: Any, frame_time: float | None = None) -> Any:
    """The other take resampled at fractional frames: a :class:`stylewarp.Motion` with ``len(time_map)``
    frames and the other take's skeleton (joint names, parents, offsets, channels).

    Frame ``i`` of the result holds, per joint, the slerp of the other take's rotations at frames ``⌊τ(i)⌋``
    and ``⌊τ(i)⌋ + 1`` (shorter arc) and the linear interpolation of its position channels. ``frame_time`` is
    the result's seconds per frame (pass the reference's to put it on the reference timeline; default: the
    other take's).

    Raises:
        InvalidInputError: a time map that is not 1-D, empty, non-finite or outside ``[0, len(other) - 1]``.
    """
    tau = np.asarray(time_map, dtype=np.float64)
    m = int(other.quaternions.shape[0])
    if tau.ndim != 1 or tau.size == 0:
        raise InvalidInputError(
            f"time_map must be a non-empty 1-D array of fractional frames; got shape {tau.shape}"
        )
    if not np.all(np.isfinite(tau)):
        raise InvalidInputError(
            "time_map contains NaN or inf; every entry must be a fractional frame of the other take"
        )
    if tau.min() < 0.0 or tau.max() > m - 1.0:
        raise InvalidInputError(
            f"time_map spans [{tau.min():.6g}, {tau.max():.6g}] but the other take has frames 0..{m - 1}; "
            "clip it to that range"
        )
    new_frame_time = float(other.frame_time if frame_time is None else frame_time)
    if isinstance(other, Motion):
        # slerp and lerp in Rust (the formulas of slerp_at and lerp_at, and the norm rule of a Motion's
        # check, term by term), the angles by numpy's arccos in between: the same bits
        tau = np.ascontiguousarray(tau)
        dots = _core.bracket_dots(other.quaternions, tau)
        theta = np.arccos(np.clip(np.abs(dots), -1.0, 1.0))
        quaternions, positions = _core.warp_frames(other.quaternions, other.positions, tau, dots, theta)
        return other._on_skeleton(quaternions, positions, new_frame_time, unit=True)
    quaternions = slerp_at(np.asarray(other.quaternions, dtype=np.float64), tau)
    positions = lerp_at(np.asarray(other.positions, dtype=np.float64), tau)
    return other.with_quaternions(quaternions, positions=positions, frame_time=new_frame_time)


def inverse_time_map(time_map: Any, frames: Any, holds: str = "middle") -> np.ndarray:
    """The inverse of a non-decreasing time map at fractional frames of the other take: the reference's
    fractional frame for each of ``frames``, piecewise linear.

    ``holds`` says where a run of equal values of the map (a hold: several reference frames on one frame of the
    other take) maps back to:

    - ``"middle"``: the middle of its reference frames, so that the inverse is continuous and a take played along
      it glides through the hold (:attr:`stylewarp.MotionAlignment.retimed`);
    - ``"exact"``: the inverse that the map undoes exactly, ``τ(τ⁻¹(y)) = y`` for every ``y`` the map reaches
      (a value just above a hold maps to just after it, the hold's own value to a frame inside it), as
      :func:`stylewarp.blend` needs it (its weights ``(1, 0)`` return the first take's own frames).

    Frames of the other take before the map's first value or after its last land on the first or last of those
    points (the reference's start or end).

    Raises:
        InvalidInputError: a map that is not a non-empty 1-D array of finite frames, or that decreases (a
            repetition-aware map jumps back between cycles: its inverse is not a function), or another
            ``holds``.
    """
    tau = np.asarray(time_map, dtype=np.float64)
    if tau.ndim != 1 or tau.size == 0 or not np.all(np.isfinite(tau)):
        raise InvalidInputError("the time map must be a non-empty 1-D array of finite fractional frames")
    if np.any(np.diff(tau) < 0):
        raise InvalidInputError(
            "the time map jumps back (a repetition-aware alignment plays some of the other take more than once): "
            "its inverse is not a function"
        )
    y = np.asarray(frames, dtype=np.float64)
    if holds == "middle":
        values, first, counts = np.unique(tau, return_index=True, return_counts=True)
        return np.interp(y, values, first + 0.5 * (counts - 1))
    if holds != "exact":
        raise InvalidInputError(f"holds must be 'middle' or 'exact', got {holds!r}")
    if tau.size == 1:
        return np.zeros(y.shape)
    # the segment [i, i + 1] whose values bracket y, the last such (right of a hold) except at the map's end
    i = np.clip(np.searchsorted(tau, y, side="right") - 1, 0, tau.size - 2)
    rise = tau[i + 1] - tau[i]
    fraction = np.divide(y - tau[i], rise, out=np.zeros(y.shape), where=rise > 0)
    return np.clip(i + np.clip(fraction, 0.0, 1.0), 0.0, tau.size - 1.0)


def _positive_tempo(tempo: Any) -> np.ndarray:
    curve = np.atleast_1d(np.asarray(tempo, dtype=np.float64))
    if curve.ndim != 1 or curve.size == 0 or not np.all(np.isfinite(curve)) or not np.all(curve > 0):
        raise InvalidInputError("tempo must be a positive number or a non-empty 1-D array of positive numbers")
    return curve


def retime(take: Any, time_map: Any = None, *, tempo: Any = None, frame_time: float | None = None) -> Any:
    """The take played along a monotone time map or a tempo curve: a :class:`stylewarp.Motion` with the take's
    skeleton, resampled by :func:`warp_motion` (slerp of the rotations, lerp of the translations).

    Give exactly one of:

    - ``time_map``: ``(k,)`` non-decreasing fractional frames of the take, one per frame of the result (the
      inverse map of an alignment, for example).
    - ``tempo``: seconds of the take played per second of the result, as :attr:`MotionAlignment.tempo
      <stylewarp.MotionAlignment.tempo>` measures it: a positive number (2 plays the take twice as fast) or a
      curve with one value per frame of the result. The time map is its running integral from frame 0
      (trapezoids); a constant tempo gives as many frames as fit in the take, a curve must not run past the
      take's last frame.

    Args:
        take: the :class:`stylewarp.Motion` to play.
        frame_time: seconds per frame of the result (default the take's).

    Raises:
        InvalidInputError: both or neither of ``time_map`` and ``tempo``; a map that decreases or leaves the
            take; a tempo that is not positive or runs past the take's end.

    Example:
        >>> import stylewarp
        >>> take = stylewarp.read_bvh("python/stylewarp/data/dataset-1_bye_normal_001.bvh")
        >>> len(take), len(stylewarp.retime(take, tempo=2.0)), len(stylewarp.retime(take, tempo=0.5))
        (111, 56, 221)
    """
    if (time_map is None) == (tempo is None):
        raise InvalidInputError("retime needs exactly one of time_map and tempo")
    n = int(take.quaternions.shape[0])
    out_dt = float(take.frame_time if frame_time is None else frame_time)
    if not (np.isfinite(out_dt) and out_dt > 0):
        raise InvalidInputError(f"frame_time must be a positive number of seconds, got {frame_time!r}")
    step = out_dt / float(take.frame_time)  # frames of the take per frame of the result at tempo 1
    if tempo is not None:
        curve = _positive_tempo(tempo)
        if curve.size == 1 and np.ndim(tempo) == 0:
            count = int(np.floor((n - 1) / (curve[0] * step) + 1e-9)) + 1
            tau = np.minimum(np.arange(count) * (curve[0] * step), n - 1.0)
        else:
            tau = np.concatenate(([0.0], np.cumsum(0.5 * (curve[1:] + curve[:-1]) * step)))
            if tau[-1] > n - 1 + 1e-9:
                raise InvalidInputError(
                    f"the tempo curve plays {tau[-1] + 1:.6g} frames but the take has {n}; shorten the curve or "
                    "slow it down"
                )
            tau = np.minimum(tau, n - 1.0)
    else:
        tau = np.asarray(time_map, dtype=np.float64)
        if tau.ndim == 1 and tau.size > 1 and np.all(np.isfinite(tau)) and np.any(np.diff(tau) < 0):
            raise InvalidInputError("time_map must be non-decreasing (a monotone time map); it decreases")
    return warp_motion(take, tau, frame_time=out_dt)
