"""``stylewarp.linearize``: rotation-vector features of joint rotations about each joint's mean rotation, and
the conversion of scipy ``Rotation`` objects to the quaternion arrays the package uses everywhere."""

from __future__ import annotations

from collections.abc import Sequence
from typing import Any

import numpy as np

from stylewarp import _core
from stylewarp._core import InvalidInputError


def _is_rotation(value: Any) -> bool:
    try:
        from scipy.spatial.transform import Rotation
    except ImportError:  # pragma: no cover - scipy is a dependency
        return False
    return isinstance(value, Rotation)


def as_quaternion_array(value: Any, n_joints: int | None = None, what: str = "quaternions") -> np.ndarray:
    """``(n_frames, n_joints, 4)`` float64 quaternions, scalar last, from an array or from scipy rotations.

    Accepted rotations: a ``Rotation`` of shape ``(n_frames, n_joints)`` (scipy ≥ 1.16 has N-D rotations); a
    flat ``Rotation`` of ``n_frames × n_joints`` rotations in frame-major order (``n_joints`` must be known,
    or it is one joint); or a sequence of ``n_joints`` flat ``Rotation`` objects of ``n_frames`` each (one
    per joint). Arrays are returned as float64 without a copy where possible.
    """
    if _is_rotation(value):
        q = np.asarray(value.as_quat(), dtype=np.float64)
        if q.ndim == 1:
            q = q.reshape(1, 1, 4)
        elif q.ndim == 2:
            joints = 1 if n_joints is None else int(n_joints)
            if joints == 0 or len(q) % joints:
                raise InvalidInputError(
                    f"{what}: a flat Rotation of {len(q)} rotations cannot be split into frames of "
                    f"{joints} joints; give a Rotation of shape (n_frames, n_joints) or one per joint"
                )
            q = q.reshape(-1, joints, 4)
        return q
    if (
        isinstance(value, Sequence)
        and not isinstance(value, (str, bytes))
        and len(value) > 0
        and all(_is_rotation(r) for r in value)
    ):
        per_joint = [np.asarray(r.as_quat(), dtype=np.float64).reshape(-1, 4) for r in value]
        if len({len(p) for p in per_joint}) != 1:
            raise InvalidInputError(
                f"{what}: the per-joint Rotation objects hold different numbers of frames "
                f"({sorted({len(p) for p in per_joint})}); give each joint the same frames"
            )
        return np.stack(per_joint, axis=1)
    if np.iscomplexobj(value):
        raise InvalidInputError(f"{what} is complex; quaternions are real (x, y, z, w)")
    try:
        return np.asarray(value, dtype=np.float64)
    except (TypeError, ValueError) as exc:
        raise InvalidInputError(
            f"{what} must be an array of shape (n_frames, n_joints, 4) or scipy Rotation objects: {exc}"
        ) from None


def _means_array(means: Any) -> Any:
    """Per-joint mean rotations ``(n_joints, 4)`` from a scipy ``Rotation`` of ``n_joints``; anything else as
    it is (the callers convert and check arrays)."""
    if _is_rotation(means):
        return np.asarray(means.as_quat(), dtype=np.float64).reshape(-1, 4)
    return means


def linearize(q: Any, means: Any = None) -> tuple[np.ndarray, np.ndarray]:
    """Rotation-vector features of joint rotations about each joint's mean rotation.

    ``q``: ``(n_frames, n_joints, 4)`` unit quaternions, scalar last (x, y, z, w), or scipy ``Rotation``
    objects (see :func:`as_quaternion_array`); signs do not matter, near-unit quaternions (norm within 1e-3)
    are normalised. ``means``: optional ``(n_joints, 4)`` mean rotations (e.g. a reference take's, or a
    ``Rotation`` of ``n_joints``) so that several takes share one space; fitted on ``q`` when omitted
    (Markley's mean refined by Karcher iterations to 1e-12 rad).

    Returns ``(features, means)``: features ``(n_frames, 3 * n_joints)``, columns ``3j..3j+2`` = rotation
    vector of ``means[j]⁻¹ · q[:, j]`` (as scipy's ``Rotation.as_rotvec``); means ``(n_joints, 4)`` with
    ``w ≥ 0``.

    Raises ``InvalidInputError`` on NaN, non-unit quaternions (naming frame and joint) or wrong shapes;
    ``NotConvergedError`` if a mean does not converge. The GIL is released.

    >>> import numpy as np, stylewarp
    >>> from scipy.spatial.transform import Rotation
    >>> features, means = stylewarp.linearize(Rotation.from_rotvec([[0.1, 0, 0], [-0.1, 0, 0]]))
    >>> np.round(features, 6).tolist()
    [[0.1, 0.0, 0.0], [-0.1, 0.0, 0.0]]
    """
    quats = as_quaternion_array(q, what="q")
    if means is not None:
        means = as_quaternion_array(_means_array(means), what="means")
    return _core.linearize(quats, means)


def delinearize(features: Any, means: Any) -> np.ndarray:
    """Quaternions ``(n_frames, n_joints, 4)``, scalar last, from :func:`linearize`'s features ``(n_frames,
    3 * n_joints)`` and means ``(n_joints, 4)`` (an array or a scipy ``Rotation``): ``q[:, j] = means[j] ·
    exp(features[:, 3j:3j+3])``, the exact inverse of :func:`linearize` up to each quaternion's sign.

    Raises ``InvalidInputError`` on non-numeric, complex, NaN or mismatched input. The GIL is released.
    """
    means = _means_array(means)
    converted = []
    for name, value in (("features", features), ("means", means)):
        if np.iscomplexobj(value):
            raise InvalidInputError(f"{name} is complex; give real numbers")
        try:
            converted.append(np.asarray(value, dtype=np.float64))
        except (TypeError, ValueError) as exc:
            raise InvalidInputError(f"{name} must be a numeric array: {exc}") from None
    return _core.delinearize(converted[0], converted[1])
