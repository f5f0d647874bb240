"""Forward kinematics: world positions of every joint from a skeleton's offsets and local rotations.

Conventions (those of BVH): each joint's local frame is its parent's frame translated by the joint's local
translation and then rotated by its local rotation, so for a joint ``j`` with parent ``p``

    R_world[j] = R_world[p] · R_local[j]
    x_world[j] = x_world[p] + R_world[p] · t[j]

where ``t[j]`` is the joint's offset, or its position channels when it has any (BVH position channels replace
the offset; on this project's data the non-root position channels equal the offsets). A root (parent ``-1``)
has ``x_world = t`` and ``R_world = R_local``. The joints are visited in an order where parents come first (any
parent list without cycles is accepted), frames in parallel, by the Rust core
(``_core.forward_kinematics_world``).
"""

from __future__ import annotations

from collections.abc import Sequence
from functools import lru_cache
from typing import Any

import numpy as np

from stylewarp._core import InvalidInputError, forward_kinematics_world
from stylewarp._quaternion import normalize

__all__ = ["forward_kinematics", "joint_positions", "motion_forward_kinematics"]


def _parents_first(parents: Sequence[int]) -> list[int]:
    """Joint indices ordered so that every parent precedes its children; raises on a cycle or a bad index."""
    n = len(parents)
    for j, p in enumerate(parents):
        if (p != -1 and not 0 <= p < n) or p == j:
            raise InvalidInputError(
                f"joint {j} has parent index {p}; parents must be -1 (a root) or another joint's index"
            )
    order: list[int] = []
    placed = [False] * n
    while len(order) < n:
        progress = False
        for j, p in enumerate(parents):
            if not placed[j] and (p == -1 or placed[p]):
                placed[j] = True
                order.append(j)
                progress = True
        if not progress:
            stuck = [j for j in range(n) if not placed[j]]
            raise InvalidInputError(f"the parent list has a cycle through joints {stuck}; it must describe a tree")
    return order


def forward_kinematics(
    parents: Sequence[int],
    offsets: np.ndarray,
    quaternions: np.ndarray,
    translations: np.ndarray | None = None,
) -> tuple[np.ndarray, np.ndarray]:
    """World positions and world rotations of every joint in every frame.

    Args:
        parents: parent index per joint (``-1`` for a root), length ``J``.
        offsets: ``(J, 3)`` rest offsets of the joints from their parents.
        quaternions: ``(n, J, 4)`` local rotations, scalar last.
        translations: optional ``(n, J, 3)`` local translations per frame; where finite they replace the
            offsets (a joint with position channels), ``NaN`` entries fall back to the offset.

    Returns:
        ``(positions, rotations)``: ``(n, J, 3)`` world positions and ``(n, J, 4)`` world rotations.

    Raises:
        InvalidInputError: inconsistent shapes or a parent list that is not a tree.
    """
    parents = [int(p) for p in parents]
    offsets = np.asarray(offsets, dtype=np.float64)
    quaternions = np.asarray(quaternions, dtype=np.float64)
    n_joints = len(parents)
    if offsets.shape != (n_joints, 3):
        raise InvalidInputError(
            f"offsets have shape {offsets.shape}; expected ({n_joints}, 3) for {n_joints} joints"
        )
    if quaternions.ndim != 3 or quaternions.shape[1:] != (n_joints, 4):
        raise InvalidInputError(f"quaternions have shape {quaternions.shape}; expected (n_frames, {n_joints}, 4)")
    n_frames = quaternions.shape[0]
    local_t = np.broadcast_to(offsets, (n_frames, n_joints, 3)).copy()
    if translations is not None:
        translations = np.asarray(translations, dtype=np.float64)
        if translations.shape != (n_frames, n_joints, 3):
            raise InvalidInputError(
                f"translations have shape {translations.shape}; expected ({n_frames}, {n_joints}, 3)"
            )
        given = np.isfinite(translations)
        local_t[given] = translations[given]
    local_q = np.ascontiguousarray(normalize(quaternions))
    # The products joint after joint, parents first, frames in parallel in Rust (the formulas of
    # stylewarp._quaternion's multiply and rotate, term by term: the same bits).
    return forward_kinematics_world(parents, _parents_first(parents), local_q, local_t)


@lru_cache(maxsize=64)
def _cached_order(parents: tuple[int, ...]) -> tuple[int, ...]:
    """:func:`_parents_first` of a parent tuple, remembered (one skeleton is visited in every take)."""
    return tuple(_parents_first(parents))


def parents_first(parents: tuple[int, ...]) -> list[int]:
    """The joints in an order where every parent precedes its children (remembered per parent tuple);
    raises ``InvalidInputError`` on a cycle or a bad index."""
    return list(_cached_order(parents))


def motion_forward_kinematics(motion: Any) -> tuple[np.ndarray, np.ndarray]:
    """:func:`forward_kinematics` of a :class:`stylewarp.Motion` (the same bits), without checking again
    what the Motion guarantees: a valid tree and shapes, finite translations (which then replace every
    offset, as ``forward_kinematics`` does with finite translations)."""
    parents = tuple(motion.parents.tolist())
    local_q = np.ascontiguousarray(normalize(motion.quaternions))
    local_t = np.ascontiguousarray(motion.positions)
    return forward_kinematics_world(list(parents), parents_first(parents), local_q, local_t)


def joint_positions(motion: Any) -> np.ndarray:
    """World positions ``(n, J, 3)`` of a :class:`stylewarp.Motion`'s joints: :func:`forward_kinematics` of
    its parents, offsets, local rotations and local translations (``Motion.positions``: the position channels
    where a joint has them, its offset elsewhere)."""
    return forward_kinematics(motion.parents, motion.offsets, motion.quaternions, motion.positions)[0]
