"""Velocity features for aligning takes of one gesture in different styles (issue 11).

Styles change *where* a body goes (posture offsets, amplitude, shape) more than *when* it starts and stops
moving. Aligning velocities rather than poses makes the path follow the onsets, peaks and stops of the motion:
a pose offset between the takes vanishes under the derivative, and idle stretches of both takes (velocity ≈ 0)
match each other at almost no cost whatever their lengths.

* :func:`gaussian_velocity`: the Gaussian-derivative velocity of any ``(n, d)`` series, scaled to unit mean
  spread (the root-mean-square norm of a frame's velocity vector is 1), so that a take's overall speed, which
  depends on its tempo, does not enter the distance.
* :func:`position_velocity_features`: the velocities of the joints' world positions relative to the hips
  (forward kinematics, :mod:`stylewarp.kinematics`), in the take's mean heading frame.
* :func:`coordinate_velocity_features`: the velocities of eigenposture coordinates (or any coordinates).
* :func:`activity_weighted`: both takes' velocities with each joint (or coordinate) weighted by how much the
  *reference* moves it, so that the joints that carry the gesture decide the path and the idle sway of the
  others does not.
* :func:`joint_speed` and :func:`active_span`: where a take moves, to treat idle lead-in and lead-out
  separately (:mod:`stylewarp._smoothing`).
"""

from __future__ import annotations

from typing import Any

import numpy as np

from stylewarp import _core
from stylewarp._core import InvalidInputError, Velocity
from stylewarp._quaternion import rotate
from stylewarp.kinematics import forward_kinematics, motion_forward_kinematics
from stylewarp.motion import Motion

__all__ = [
    "DEFAULT_VELOCITY_SIGMA",
    "SAME_GESTURE_SIMILARITY",
    "active_span",
    "activity_similarity",
    "activity_weighted",
    "coordinate_velocity_features",
    "gaussian_velocity",
    "MID_GESTURE_OFFSET",
    "end_pose_offsets",
    "hip_relative_positions",
    "joint_activity",
    "joint_speed",
    "motion_kinematics",
    "position_velocity_features",
    "take_velocity",
]

#: Standard deviation, in frames, of the Gaussian derivative: ``stylewarp.Velocity()``'s (the Rust default).
DEFAULT_VELOCITY_SIGMA: float = Velocity().velocity_sigma


def _hips_index(names: list[str]) -> int:
    """The hips joint: the first joint whose name contains "hips" (case-insensitive), else the root."""
    for j, name in enumerate(names):
        if "hips" in name.lower():
            return j
    return 0


def motion_kinematics(motion: Any) -> tuple[np.ndarray, np.ndarray]:
    """``(positions, rotations)``: the world positions ``(n, J, 3)`` and rotations ``(n, J, 4)`` of a take's
    joints (forward kinematics), to compute once and pass as ``kinematics=`` to the functions below."""
    if isinstance(motion, Motion):  # a valid skeleton and finite translations: no checks again
        return motion_forward_kinematics(motion)
    return forward_kinematics(motion.parents, motion.offsets, motion.quaternions, motion.positions)


def _derivative(values: np.ndarray, sigma: float) -> np.ndarray:
    """The per-frame velocity of an array of any shape along its first axis (:func:`gaussian_velocity`
    without the scaling)."""
    v = np.ascontiguousarray(values, dtype=np.float64)
    return _core.derivative(v.reshape(len(v), -1), float(sigma)).reshape(v.shape)


def _hip_relative(motion: Any, kinematics: Any) -> tuple[np.ndarray, np.ndarray, int]:
    """``(rel, rot, h)``: the world positions minus the hips' ``(n, J, 3)``, the world rotations and the hips
    joint (:func:`hip_relative_positions` without the heading)."""
    pos, rot = motion_kinematics(motion) if kinematics is None else kinematics
    h = _hips_index(list(motion.joint_names))
    return pos - pos[:, h : h + 1], rot, h


def _turn(forward: Any) -> tuple[float, float] | None:
    """``(cos, sin)`` of the turn about the vertical that points the mean facing direction ``forward`` (3,)
    along +Z, or ``None`` when it is (nearly) vertical (numpy's trigonometry: its arctan2 is not the C
    library's in the last bit)."""
    yaw = float(np.arctan2(forward[0], forward[2]))
    if np.hypot(forward[0], forward[2]) > 1e-9:
        return float(np.cos(-yaw)), float(np.sin(-yaw))
    return None


def _facing_forward(rel: np.ndarray, rot: np.ndarray, h: int) -> np.ndarray:
    """``rel`` rotated about the vertical so that the take's mean facing direction points along +Z (a new
    array; see :func:`hip_relative_positions`)."""
    rel = rel.copy()
    turn = _turn(rotate(rot[:, h], np.broadcast_to([0.0, 0.0, 1.0], (len(rot), 3))).mean(axis=0))
    if turn is not None:
        c, s = turn
        x, z = rel[..., 0].copy(), rel[..., 2].copy()
        rel[..., 0] = c * x + s * z
        rel[..., 2] = -s * x + c * z
    return rel


def take_velocity(motion: Any, sigma: float = DEFAULT_VELOCITY_SIGMA) -> tuple[np.ndarray, np.ndarray]:
    """``(position_velocity_features(motion, sigma), joint_speed(motion, sigma))`` from one forward kinematics
    (``stylewarp::velocity_align::motion_velocity``; ``sigma=0``: central differences)."""
    return _core.motion_velocity(motion, float(sigma))


def _speed(rel: np.ndarray, sigma: float) -> np.ndarray:
    """The mean joint speed per frame of hip-relative positions ``(n, J, 3)`` (:func:`joint_speed`)."""
    v = _derivative(rel, sigma)
    return np.linalg.norm(v, axis=2).mean(axis=1)


def hip_relative_positions(motion: Any, heading: bool = True, kinematics: Any = None) -> np.ndarray:
    """World positions of a :class:`stylewarp.Motion`'s joints minus the hips' position, ``(n, J, 3)``.

    With ``heading`` (default), the result is rotated about the vertical (world Y, BVH's up axis) so that the
    take's *mean* facing direction (the hips' local +Z axis projected on the ground, averaged over the take)
    points along +Z: two takes recorded facing different ways become comparable, while the body's own turns
    during the take are kept. One constant rotation per take, so velocities are not distorted.
    ``kinematics``: the take's :func:`motion_kinematics`, when already computed.
    """
    rel, rot, h = _hip_relative(motion, kinematics)
    return _facing_forward(rel, rot, h) if heading else rel


def gaussian_velocity(series: Any, sigma: float = DEFAULT_VELOCITY_SIGMA, normalize: bool = True) -> np.ndarray:
    """Gaussian-derivative velocity of an ``(n, d)`` series (per frame; ``mode="nearest"`` at the ends),
    scaled to unit mean spread when ``normalize``: divided by ``sqrt(mean_t ‖v_t‖²)``.

    ``sigma`` is in frames; ``sigma=0`` is the central difference (``numpy.gradient``). A series that does not
    move at all is returned as zeros.
    """
    x = np.asarray(series, dtype=np.float64)
    if x.ndim == 1:
        x = x[:, None]
    if x.ndim != 2 or x.shape[0] < 2:
        raise InvalidInputError(f"series must be (n >= 2, d); got shape {np.shape(series)}")
    x = np.ascontiguousarray(x)
    return _core.series_velocity(x, float(sigma)) if normalize else _core.derivative(x, float(sigma))


def position_velocity_features(
    motion: Any, sigma: float = DEFAULT_VELOCITY_SIGMA, heading: bool = True, kinematics: Any = None
) -> np.ndarray:
    """``(n, 3J)`` velocity features of a take: :func:`gaussian_velocity` of its hip-relative joint positions
    (:func:`hip_relative_positions`; ``kinematics`` as there), unit mean spread."""
    if heading and kinematics is None:
        return take_velocity(motion, sigma)[0]
    rel = hip_relative_positions(motion, heading=heading, kinematics=kinematics)
    return gaussian_velocity(rel.reshape(len(rel), -1), sigma)


def activity_weighted(
    reference: Any, other: Any, power: float, group: int = 3, common_scale: bool = False
) -> tuple[np.ndarray, np.ndarray]:
    """Two takes' velocity features ``(n, d)`` and ``(m, d)`` with every group of ``group`` columns (a joint's
    x, y, z for :func:`position_velocity_features`; 1 for coordinates) weighted by the *reference's*
    root-mean-square speed of that group to the power ``power``, then each take scaled back to unit mean
    spread (:func:`gaussian_velocity`).

    The same weights multiply both takes, so the distance between them stays a distance in one space; they
    come from the reference alone, so every take aligned to it is compared in the same space. ``power=0``
    returns the features unchanged (all joints count alike); the default method uses 0.5 (the square root:
    a joint that the reference moves four times as much counts twice as much).

    ``common_scale``: both takes are divided by the *reference's* spread after weighting (one factor, so that a
    stretch of ``other`` equal to the reference stays equal to it; :func:`stylewarp.find` searches a long take
    that way, whose own spread depends on what else it holds), instead of each by its own.
    """
    x = np.ascontiguousarray(reference, dtype=np.float64)
    y = np.ascontiguousarray(other, dtype=np.float64)
    if power == 0 and not common_scale:  # unchanged (the core checks the other arguments)
        return x, y
    return _core.activity_weighted(x, y, float(power), int(group), bool(common_scale))


#: Below this :func:`activity_similarity` two takes are unlikely to show the same gesture: on the public takes
#: (``benches/eval_same_gesture.py``) every same-gesture style pair scores at least 0.87, and the threshold, set
#: at 0.9 × that minimum, raised no false alarm with each gesture left out of its choice.
SAME_GESTURE_SIMILARITY: float = 0.8


def joint_activity(motion: Any, sigma: float = DEFAULT_VELOCITY_SIGMA) -> np.ndarray:
    """``(J,)`` how much a take moves each joint: the root-mean-square speed of the joint relative to the hips
    (Gaussian-derivative velocity of :func:`hip_relative_positions`, ``sigma`` frames), per frame."""
    return _rms_joint_speed(hip_relative_positions(motion, heading=False), sigma)


def _rms_joint_speed(rel: np.ndarray, sigma: float) -> np.ndarray:
    """``(J,)`` root-mean-square speed per joint of positions ``(n, J, 3)`` (a turn about the vertical does not
    change it)."""
    v = _derivative(rel, sigma)
    return np.sqrt(np.mean(np.sum(v * v, axis=2), axis=0))


def activity_similarity(reference: Any, other: Any) -> float:
    """The cosine between two takes' :func:`joint_activity` vectors: 1 when they move the same joints in the
    same proportions (whatever their tempo and amplitude), lower when they move other parts of the body
    (a wave of the right hand against a bow, say). 1 when either take does not move at all."""
    a, b = np.asarray(reference, dtype=np.float64), np.asarray(other, dtype=np.float64)
    norms = float(np.linalg.norm(a) * np.linalg.norm(b))
    return float(a @ b / norms) if norms > 0 else 1.0


#: Above this :func:`end_pose_offsets` a take starts (or ends) in the middle of the gesture. On the public
#: takes, takes that contain the whole gesture score at most 1.09 (a guide that ends with the hand still raised)
#: and those that start with the hand already raised and waving at least 1.5 (dataset 1's bye and byebye).
MID_GESTURE_OFFSET: float = 1.0


def end_pose_offsets(reference: Any, other: Any) -> tuple[float, float]:
    """How far ``other``'s first and last poses are from ``reference``'s, in units of the reference's range of
    motion: the mean over joints of the distance between the two takes' hip-relative joint positions (each take
    turned to face +Z), the joints weighted by how much the reference moves them (:func:`joint_activity`),
    divided by the farthest the reference itself gets from its first or last pose.

    About 0 when both takes start and end in the same rest pose, above 1 when the other take starts (ends) in
    a pose the reference is never as far from its own start (end): the hand already raised, say, when the
    reference raises it during the take."""
    a = hip_relative_positions(reference)
    b = hip_relative_positions(other)
    if a.shape[1] != b.shape[1]:
        raise InvalidInputError(f"the takes have {a.shape[1]} and {b.shape[1]} joints")
    w = _rms_joint_speed(a, DEFAULT_VELOCITY_SIGMA)  # joint_activity of the reference, from the same positions
    if not np.any(w > 0):
        return 0.0, 0.0
    w = w / w.sum()

    def distance(p: np.ndarray, q: np.ndarray) -> np.ndarray:
        return np.sum(w * np.linalg.norm(p - q, axis=-1), axis=-1)

    reach = float(max(distance(a, a[0]).max(), distance(a, a[-1]).max()))
    if reach <= 0:
        return 0.0, 0.0
    return float(distance(b[0], a[0])) / reach, float(distance(b[-1], a[-1])) / reach


def coordinate_velocity_features(coords: Any, sigma: float = DEFAULT_VELOCITY_SIGMA) -> np.ndarray:
    """``(n, r)`` velocity features of eigenposture coordinates (e.g. ``EigenpostureBasis.transform(take)``):
    :func:`gaussian_velocity`, unit mean spread."""
    return gaussian_velocity(coords, sigma)


def joint_speed(motion: Any, sigma: float = DEFAULT_VELOCITY_SIGMA, kinematics: Any = None) -> np.ndarray:
    """Mean speed of the joints relative to the hips per frame, ``(n,)``, in the skeleton's length units per
    frame (norm of the Gaussian-derivative velocity of each joint, averaged over joints; ``kinematics`` as in
    :func:`hip_relative_positions`)."""
    if kinematics is None:
        return take_velocity(motion, sigma)[1]
    return _speed(hip_relative_positions(motion, heading=False, kinematics=kinematics), sigma)


def active_span(speed: Any, share: float | None = None) -> tuple[int, int]:
    """``(first, last)`` frame where a take moves: the first and last frame whose speed reaches ``share``
    (default ``Velocity().rest_share``) of its 95th percentile. Frames before ``first`` and after ``last`` are
    the idle lead-in and lead-out. A take that never reaches the threshold is active throughout."""
    s = np.ascontiguousarray(speed, dtype=np.float64)
    if s.ndim != 1 or s.size == 0:
        raise InvalidInputError("speed must be a non-empty 1-D array")
    default = Velocity().rest_share or 0.0  # 0: every frame reaches the threshold
    return _core.active_span(s, default if share is None else float(share))
