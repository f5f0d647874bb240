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
* :func:`joint_speed` and :func:`active_span`: where a take moves, to treat idle lead-in and lead-out
  separately (:mod:`stylewarp._smoothing`).
"""

from __future__ import annotations

from functools import lru_cache
from typing import Any

import numpy as np
from scipy.ndimage import correlate1d, gaussian_filter1d

try:  # the kernel of gaussian_filter1d, to compute its weights once per sigma
    from scipy.ndimage._filters import _gaussian_kernel1d
except ImportError:  # pragma: no cover - a scipy without the private helper: gaussian_filter1d every time
    _gaussian_kernel1d = None

from stylewarp._core import InvalidInputError, Velocity, hip_frame
from stylewarp._core import take_velocity as take_velocity_core

__all__ = [
    "DEFAULT_VELOCITY_SIGMA",
    "active_span",
    "coordinate_velocity_features",
    "gaussian_velocity",
    "hip_relative_positions",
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
    from stylewarp.kinematics import forward_kinematics, motion_forward_kinematics
    from stylewarp.motion import Motion

    if isinstance(motion, Motion):  # a valid skeleton and finite translations: no checks again
        return motion_forward_kinematics(motion)
    return forward_kinematics(motion.parents, motion.offsets, motion.quaternions, motion.positions)


def _gaussian(values: np.ndarray, sigma: float, order: int) -> np.ndarray:
    """``scipy.ndimage.gaussian_filter1d(values, sigma, axis=0, order=order, mode="nearest")`` (the same
    correlation with the same weights, so the same bits), the weights of each ``(sigma, order)`` computed
    once."""
    weights = _gaussian_weights(float(sigma), order)
    if weights is None:  # pragma: no cover - see the import of _gaussian_kernel1d
        return gaussian_filter1d(values, sigma, axis=0, order=order, mode="nearest")
    return correlate1d(values, weights, axis=0, mode="nearest")


@lru_cache(maxsize=64)
def _gaussian_weights(sigma: float, order: int) -> np.ndarray | None:
    """The correlation weights of ``gaussian_filter1d(sigma, order=order)`` (truncate 4): its reversed
    Gaussian (derivative) kernel, read-only (``None`` when scipy's kernel helper is not available)."""
    if _gaussian_kernel1d is None:  # pragma: no cover
        return None
    radius = int(4.0 * sigma + 0.5)
    weights = np.ascontiguousarray(_gaussian_kernel1d(sigma, order, radius)[::-1])
    weights.setflags(write=False)
    return weights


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
    from stylewarp._quaternion import rotate

    rel = rel.copy()
    turn = _turn(rotate(rot[:, h], np.broadcast_to([0.0, 0.0, 1.0], (len(rot), 3))).mean(axis=0))
    if turn is not None:
        c, s = turn
        x, z = rel[..., 0].copy(), rel[..., 2].copy()
        rel[..., 0] = c * x + s * z
        rel[..., 2] = -s * x + c * z
    return rel


def take_velocity(motion: Any, sigma: float = DEFAULT_VELOCITY_SIGMA) -> tuple[np.ndarray, np.ndarray]:
    """``(position_velocity_features(motion, sigma), joint_speed(motion, sigma))`` — the same bits — from one
    forward kinematics and one hip-relative position array. For a :class:`stylewarp.Motion` and ``sigma > 0``
    two Rust calls do it (``_core.hip_frame``, ``_core.take_velocity``: the numpy and scipy steps term by
    term), with numpy's trigonometry for the turn in between."""
    from stylewarp.kinematics import parents_first
    from stylewarp.motion import Motion

    weights = _gaussian_weights(float(sigma), 1) if sigma > 0 else None
    if isinstance(motion, Motion) and weights is not None and len(motion) >= 2:
        parents = tuple(motion.parents.tolist())
        h = _hips_index(motion.joint_names)
        rel, forward = hip_frame(list(parents), parents_first(parents), motion.quaternions, motion.positions, h)
        return take_velocity_core(rel, _turn(forward), weights)
    rel, rot, h = _hip_relative(motion, None)
    features = gaussian_velocity(_facing_forward(rel, rot, h).reshape(len(rel), -1), sigma)
    return features, _speed(rel, sigma)


def _speed(rel: np.ndarray, sigma: float) -> np.ndarray:
    """The mean joint speed per frame of hip-relative positions ``(n, J, 3)`` (:func:`joint_speed`)."""
    v = _gaussian(rel, sigma, 1) if sigma > 0 else np.gradient(rel, axis=0)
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
    if not sigma >= 0:
        raise InvalidInputError(f"sigma must be >= 0 frames; got {sigma}")
    v = _gaussian(x, sigma, 1) if sigma > 0 else np.gradient(x, axis=0)
    if normalize:
        spread = float(np.sqrt(np.mean(np.sum(v * v, axis=1))))
        v = v / spread if spread > 0 else np.zeros_like(v)
    return v


def position_velocity_features(
    motion: Any, sigma: float = DEFAULT_VELOCITY_SIGMA, heading: bool = True, kinematics: Any = None
) -> np.ndarray:
    """``(n, 3J)`` velocity features of a take: :func:`gaussian_velocity` of its hip-relative joint positions
    (:func:`hip_relative_positions`; ``kinematics`` as there), unit mean spread."""
    rel = hip_relative_positions(motion, heading=heading, kinematics=kinematics)
    return gaussian_velocity(rel.reshape(len(rel), -1), sigma)


def coordinate_velocity_features(coords: Any, sigma: float = DEFAULT_VELOCITY_SIGMA) -> np.ndarray:
    """``(n, r)`` velocity features of eigenposture coordinates (e.g. ``EigenpostureBasis.transform(take)``):
    :func:`gaussian_velocity`, unit mean spread."""
    return gaussian_velocity(coords, sigma)


def joint_speed(motion: Any, sigma: float = DEFAULT_VELOCITY_SIGMA, kinematics: Any = None) -> np.ndarray:
    """Mean speed of the joints relative to the hips per frame, ``(n,)``, in the skeleton's length units per
    frame (norm of the Gaussian-derivative velocity of each joint, averaged over joints; ``kinematics`` as in
    :func:`hip_relative_positions`)."""
    return _speed(hip_relative_positions(motion, heading=False, kinematics=kinematics), sigma)


def active_span(speed: Any, share: float = 0.1, percentile: float = 95.0) -> tuple[int, int]:
    """``(first, last)`` frame where a take moves: the first and last frame whose speed reaches ``share`` of its
    ``percentile``-th percentile. Frames before ``first`` and after ``last`` are the idle lead-in and lead-out.
    A take that never reaches the threshold is active throughout."""
    s = np.asarray(speed, dtype=np.float64)
    if s.ndim != 1 or s.size == 0:
        raise InvalidInputError("speed must be a non-empty 1-D array")
    above = np.flatnonzero(s >= share * np.percentile(s, percentile))
    if above.size == 0:
        return 0, s.size - 1
    return int(above[0]), int(above[-1])
