"""Vectorised quaternion helpers (float64, scalar last ``(x, y, z, w)``, any leading shape) used by the warp
and the forward kinematics."""

from __future__ import annotations

import numpy as np

# Below this angle between two rotations (radians on the unit 4-sphere) slerp is replaced by a normalised
# lerp: sin(θ) ≈ θ loses precision there, and the two agree to ~θ³.
_SMALL_ANGLE = 1e-6


def normalize(q: np.ndarray) -> np.ndarray:
    """Unit quaternions of the same shape (each ``(..., 4)`` row divided by its norm)."""
    return q / np.linalg.norm(q, axis=-1, keepdims=True)


def multiply(a: np.ndarray, b: np.ndarray) -> np.ndarray:
    """Hamilton product ``a · b`` (apply ``b`` first, then ``a``), broadcast over the leading axes."""
    ax, ay, az, aw = a[..., 0], a[..., 1], a[..., 2], a[..., 3]
    bx, by, bz, bw = b[..., 0], b[..., 1], b[..., 2], b[..., 3]
    return np.stack(
        (
            aw * bx + ax * bw + ay * bz - az * by,
            aw * by - ax * bz + ay * bw + az * bx,
            aw * bz + ax * by - ay * bx + az * bw,
            aw * bw - ax * bx - ay * by - az * bz,
        ),
        axis=-1,
    )


def rotate(q: np.ndarray, v: np.ndarray) -> np.ndarray:
    """Vectors ``v`` (``(..., 3)``) rotated by the unit quaternions ``q`` (``(..., 4)``), broadcast."""
    u = q[..., :3]
    w = q[..., 3:4]
    t = 2.0 * _cross(u, v)
    return v + w * t + _cross(u, t)


def _cross(a: np.ndarray, b: np.ndarray) -> np.ndarray:
    """``numpy.cross`` of 3-vectors ``(..., 3)``, broadcast: the same products and differences (so the same
    bits) without its axis bookkeeping, which dominates on the short arrays of one joint."""
    a0, a1, a2 = a[..., 0], a[..., 1], a[..., 2]
    b0, b1, b2 = b[..., 0], b[..., 1], b[..., 2]
    return np.stack((a1 * b2 - a2 * b1, a2 * b0 - a0 * b2, a0 * b1 - a1 * b0), axis=-1)


def slerp(q0: np.ndarray, q1: np.ndarray, u: np.ndarray) -> np.ndarray:
    """Spherical linear interpolation from ``q0`` (``u = 0``) to ``q1`` (``u = 1``) along the shorter arc.

    ``q0``, ``q1``: unit quaternions ``(..., 4)``; ``u``: fractions broadcastable to ``(...)``. ``q1`` is
    flipped into ``q0``'s hemisphere first (``q`` and ``-q`` are one rotation), so the result is the same
    rotation as scipy's ``Slerp`` between the two rotations.
    """
    u = np.asarray(u, dtype=np.float64)[..., None]
    dot = np.sum(q0 * q1, axis=-1, keepdims=True)
    q1 = np.where(dot < 0.0, -q1, q1)
    dot = np.abs(dot)
    theta = np.arccos(np.clip(dot, -1.0, 1.0))
    small = theta < _SMALL_ANGLE
    sin_theta = np.where(small, 1.0, np.sin(theta))
    w0 = np.where(small, 1.0 - u, np.sin((1.0 - u) * theta) / sin_theta)
    w1 = np.where(small, u, np.sin(u * theta) / sin_theta)
    return normalize(w0 * q0 + w1 * q1)


def interpolation_brackets(times: np.ndarray, n_samples: int) -> tuple[np.ndarray, np.ndarray]:
    """For fractional sample times in ``[0, n_samples - 1]``: the lower sample index ``k`` (so that ``k + 1``
    is a valid sample; ``k = n_samples - 2`` at the last sample) and the fraction ``u = t - k`` in ``[0, 1]``.
    A single sample gives ``k = 0`` and ``u = 0`` (use ``min(k + 1, n_samples - 1)`` as the upper index)."""
    if n_samples == 1:
        return np.zeros(times.shape, dtype=np.int64), np.zeros(times.shape)
    k = np.clip(np.floor(times).astype(np.int64), 0, n_samples - 2)
    return k, times - k


def slerp_at(quaternions: np.ndarray, times: np.ndarray) -> np.ndarray:
    """Samples a rotation track ``(m, J, 4)`` at fractional frame times ``(n,)`` in ``[0, m - 1]`` by slerp
    between the two neighbouring frames of every joint: ``(n, J, 4)``, unit quaternions."""
    m = quaternions.shape[0]
    k, u = interpolation_brackets(times, m)
    upper = np.minimum(k + 1, m - 1)
    return slerp(quaternions[k], quaternions[upper], u[:, None])


def lerp_at(values: np.ndarray, times: np.ndarray) -> np.ndarray:
    """Samples a track ``(m, ...)`` at fractional frame times ``(n,)`` in ``[0, m - 1]`` by linear
    interpolation between the two neighbouring frames: ``(n, ...)``."""
    m = values.shape[0]
    k, u = interpolation_brackets(times, m)
    upper = np.minimum(k + 1, m - 1)
    u = u.reshape((-1,) + (1,) * (values.ndim - 1))
    return (1.0 - u) * values[k] + u * values[upper]
