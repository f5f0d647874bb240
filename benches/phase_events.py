"""Kinematic phase events of a one-shot gesture (issue 11 §1): the truth of the phase-event evaluation.

A gesture such as raising or waving a hand has one clear rise and fall of a scalar (the hand's height above the
hips, or minus the head's height for a bow). Its *phase events* are the fractional frames where that scalar
crosses 20, 50 and 80 % of its range:

* on the way up, the **first** frames where it crosses ``start + f·(peak − start)`` (``start`` = the first
  frame's value), searching forwards from the first frame;
* on the way down, the **last** frames where it crosses ``end + f·(peak − end)`` (``end`` = the last frame's
  value), searching backwards from the last frame;

each interpolated linearly between the two frames that bracket the level. The six events are returned in time
order: up 20, up 50, up 80, down 80, down 50, down 20.

**Waves** (the ``bye`` and ``byebye`` gestures of dataset 1 and the corpus's ``wave-both-hands``,
:func:`wave_events`) hold the hand up and wave it several times, and which wave reaches the highest point changes
from style to style. Their events are only the
20 and 50 % crossings of the raise at the start and of the lowering at the end (up 20, up 50, down 50, down 20):
those lie on the steep raise and lowering, so they barely move when another wave's peak sets the range.
:func:`peak_choice_shift` measures how far they move when the plateau's median sets it instead; a wave take
whose events move more than :data:`WAVE_STABLE_FRAMES` is not counted (:func:`wave_stability`).

A take *qualifies* only when it has one clear rise and fall (:func:`qualification`):

* the peak lies inside the take (not on its first or last frame);
* each side climbs at least half as far as the other (``min(rise, fall) ≥ 0.5 · max(rise, fall)``);
* the take starts and ends within 30 % of its range (``max − min``) above its minimum.

Everything here is plain numpy and independent of the alignment code it judges, except :func:`gesture_scalar`,
which uses the forward kinematics of :mod:`stylewarp.kinematics`.
"""

from __future__ import annotations

from collections.abc import Sequence
from typing import Any

import numpy as np

__all__ = [
    "EVENT_LEVELS",
    "EVENT_NAMES",
    "WAVE_GESTURES",
    "WAVE_LEVELS",
    "WAVE_STABLE_FRAMES",
    "gesture_scalar",
    "moving_mask",
    "peak_choice_shift",
    "phase_events",
    "qualification",
    "scalar_kind",
    "plateau_level",
    "wave_events",
    "wave_stability",
]

#: Fractions of the range at which events are taken, on each side of the peak.
EVENT_LEVELS: tuple[float, ...] = (0.2, 0.5, 0.8)

#: The events in time order.
EVENT_NAMES: tuple[str, ...] = ("up20", "up50", "up80", "down80", "down50", "down20")

#: The gestures whose events are :func:`wave_events` (dataset 1's waves, and dataset 2's wave-both-hands of the
#: corpus; dataset 2's wave-right-hand keeps the six events of :func:`phase_events`, as it was first evaluated).
WAVE_GESTURES: tuple[str, ...] = ("bye", "byebye", "wave-both-hands")

#: Fractions of the range at which a wave's events are taken.
WAVE_LEVELS: tuple[float, ...] = (0.2, 0.5)

#: The largest :func:`peak_choice_shift` of a wave take whose events are counted, frames.
WAVE_STABLE_FRAMES = 2.0

#: Qualification thresholds (issue 11 §1).
SIDE_RATIO = 0.5
END_SHARE = 0.3


# ---------------------------------------------------------------------------------------------- the scalar
def _joint(names: Sequence[str], *keys: str) -> int:
    """Index of the first joint whose lower-cased name contains every key (e.g. ``"hand", "_r"``)."""
    for j, name in enumerate(names):
        low = name.lower()
        if all(k in low for k in keys):
            return j
    raise ValueError(f"no joint whose name contains {keys}; joints: {list(names)}")


def _heights(motion: Any) -> dict[str, np.ndarray]:
    """Heights (world Y, BVH's up axis) of the left hand, right hand and head above the hips, per frame."""
    from stylewarp.kinematics import joint_positions

    names = list(motion.joint_names)
    pos = joint_positions(motion)
    hips = pos[:, _joint(names, "hips"), 1]
    return {
        "left": pos[:, _joint(names, "hand", "_l"), 1] - hips,
        "right": pos[:, _joint(names, "hand", "_r"), 1] - hips,
        "head": pos[:, _joint(names, "head"), 1] - hips,
    }


def scalar_kind(motion: Any, gesture: str = "") -> str:
    """Which scalar describes the gesture: ``"bow"`` (minus the head's height above the hips), ``"both"`` (the
    mean height of the two hands), ``"left"`` or ``"right"`` (the height of the hand that moves more).

    Rules, in order: a gesture name containing ``"bow"`` is a bow; ``"both"`` in the name means both hands;
    otherwise the hand whose height above the hips has the larger range (max − min) over the take, or both
    hands when the other hand's range is at least half of it. Decide it on the reference take and use the same
    kind for every take of the gesture.
    """
    name = gesture.lower()
    if "bow" in name:
        return "bow"
    if "both" in name:
        return "both"
    h = _heights(motion)
    left, right = float(np.ptp(h["left"])), float(np.ptp(h["right"]))
    if min(left, right) >= 0.5 * max(left, right):
        return "both"
    return "left" if left > right else "right"


def gesture_scalar(motion: Any, kind: str) -> np.ndarray:
    """The gesture's scalar per frame, ``(n,)``, for a :func:`scalar_kind` (forward kinematics, world Y up)."""
    h = _heights(motion)
    if kind == "bow":
        return -h["head"]
    if kind == "both":
        return 0.5 * (h["left"] + h["right"])
    if kind in ("left", "right"):
        return h[kind]
    raise ValueError(f"unknown scalar kind {kind!r}; use bow, both, left or right")


# ---------------------------------------------------------------------------------------------- events
def qualification(s: Any) -> str | None:
    """``None`` when the scalar curve has one clear rise and fall (module docs), else the reason it does not."""
    s = np.asarray(s, dtype=np.float64)
    if s.ndim != 1 or s.size < 3 or not np.all(np.isfinite(s)):
        return "the scalar must be a finite 1-D curve of at least 3 frames"
    p = int(np.argmax(s))
    lo, hi = float(s.min()), float(s.max())
    span = hi - lo
    if span <= 0:
        return "the scalar is constant"
    if p == 0 or p == s.size - 1:
        return f"the peak is on the {'first' if p == 0 else 'last'} frame"
    rise, fall = hi - s[0], hi - s[-1]
    if min(rise, fall) < SIDE_RATIO * max(rise, fall):
        return f"one side climbs less than half as far as the other (rise {rise:.3g}, fall {fall:.3g})"
    if s[0] - lo > END_SHARE * span:
        return f"starts {100 * (s[0] - lo) / span:.0f}% of its range above its minimum (already raised)"
    if s[-1] - lo > END_SHARE * span:
        return f"ends {100 * (s[-1] - lo) / span:.0f}% of its range above its minimum (still raised)"
    return None


def _first_up_crossing(s: np.ndarray, level: float) -> float:
    """First fractional frame where ``s`` climbs to ``level`` (``s[t] < level <= s[t + 1]``)."""
    t = int(np.flatnonzero((s[:-1] < level) & (s[1:] >= level))[0])
    return t + (level - s[t]) / (s[t + 1] - s[t])


def _events(s: np.ndarray, levels: tuple[float, ...], peak: float) -> np.ndarray:
    """First up-crossings of ``start + f·(peak − start)`` and last down-crossings of ``end + f·(peak − end)``
    for each ``f`` of ``levels``, in time order."""
    n = s.size
    up = [_first_up_crossing(s, s[0] + f * (peak - s[0])) for f in levels]
    # The last crossing on the way down is the first up-crossing of the time-reversed curve.
    rev = s[::-1]
    down = [n - 1 - _first_up_crossing(rev, s[-1] + f * (peak - s[-1])) for f in reversed(levels)]
    return np.array(up + down)


def _qualified(s: Any) -> np.ndarray:
    s = np.asarray(s, dtype=np.float64)
    reason = qualification(s)
    if reason is not None:
        raise ValueError(f"no phase events: {reason}")
    return s


def phase_events(s: Any) -> np.ndarray:
    """The six phase events of a qualifying scalar curve, fractional frames in time order (module docs).

    Raises:
        ValueError: the curve does not qualify (the message says why, see :func:`qualification`).
    """
    s = _qualified(s)
    return _events(s, EVENT_LEVELS, float(s.max()))


def wave_events(s: Any, peak: float | None = None) -> np.ndarray:
    """The four events of a wave (module docs): up 20, up 50, down 50, down 20, fractional frames.

    ``peak``: the top of the range (default the curve's maximum; :func:`peak_choice_shift` passes another
    wave's peak). Raises ValueError when the curve does not qualify.
    """
    s = _qualified(s)
    return _events(s, WAVE_LEVELS, float(s.max()) if peak is None else float(peak))


def plateau_level(s: Any) -> float:
    """The median of the curve over the frames at or above the 50 % level of its range (``min + ½·ptp``): the
    height the hand is held at while it waves, rather than the highest point of one wave."""
    s = np.asarray(s, dtype=np.float64)
    return float(np.median(s[s >= s.min() + 0.5 * np.ptp(s)]))


def peak_choice_shift(s: Any) -> float:
    """The largest shift, in frames, of any :func:`wave_events` event when the plateau's median
    (:func:`plateau_level`) sets the top of the range instead of the maximum: how much the events depend on
    which wave holds the peak."""
    s = _qualified(s)
    return float(np.max(np.abs(wave_events(s) - wave_events(s, plateau_level(s)))))


def wave_stability(s: Any) -> str | None:
    """``None`` when a wave's events are stable (:func:`peak_choice_shift` ≤ :data:`WAVE_STABLE_FRAMES`),
    else the reason they are not counted."""
    shift = peak_choice_shift(s)
    if shift > WAVE_STABLE_FRAMES:
        return f"wave events move {shift:.1f} frames when the plateau sets the peak (unstable)"
    return None


# ---------------------------------------------------------------------------------------------- smoothness
def moving_mask(positions: Any, share: float = 0.15, percentile: float = 95.0) -> np.ndarray:
    """Frames where a take moves, ``(n,)`` bool: the mean joint speed (central differences of ``(n, J, 3)``
    world positions, mean of the joints' speed norms) is at least ``share`` of its ``percentile``-th
    percentile."""
    pos = np.asarray(positions, dtype=np.float64)
    speed = np.linalg.norm(np.gradient(pos, axis=0), axis=2).mean(axis=1)
    return speed >= share * np.percentile(speed, percentile)
