"""Blending takes of one gesture in different styles, in the manner of registration curves (Kovar & Gleicher,
2003): :func:`blend`.

1. **Common timeline.** Every take is aligned (:func:`stylewarp.align`) to one timeline: the ``reference``
   take, or by default the average motion of the takes (:func:`stylewarp.average_motion`). Take ``k``'s time
   map ``τₖ`` gives its fractional frame for each frame ``u`` of that timeline. The maps are extended at tempo 1
   before the timeline's first and after its last frame until every take's first and last frame is reached (a
   lead-in or lead-out the alignment left out is kept), clamped at the take's ends.
2. **Blended timing.** The blend reaches timeline frame ``u`` at its frame ``T(u) = Σₖ wₖ τₖ(u)`` (the weights
   normalised to sum 1): its duration is the weighted mean of the takes' durations and its tempo the weighted
   mean of their tempi. Blend frame ``j`` (``0 … ⌊T(end)⌋``) is timeline frame ``u = T⁻¹(j)``, where take ``k``
   is at its frame ``τₖ(u)``; every take is resampled there (:func:`stylewarp.warp_motion`, slerp).
3. **Headings.** Each take is turned about the vertical (the world Y axis, BVH's up axis) and shifted
   horizontally so that its first frame faces and stands where the first frame of the heaviest take (the first
   of the heaviest) does: the turn is the twist about Y of the relative world rotation of the body joint (the
   first joint with two or more children, the hips), the shift that of the joints' mean position. The root
   joint's rotation and translation carry that rigid turn, so the whole body turns with it.
4. **Poses.** Per blend frame and joint, the weighted Karcher mean of the takes' rotations (the rotation
   minimising ``Σₖ wₖ d(q, qₖ)²``, ``d`` the geodesic angle; the Rust Karcher mean of
   :func:`stylewarp.average_motion`, with weights); translation channels (the root's, and any other joint's) are the
   weighted mean of the takes'.

Weights ``(1, 0)`` give the first take back on its own timeline (a take of weight 0 changes nothing); the
skeleton (offsets, channels) is that of the heaviest take.
"""

from __future__ import annotations

from collections.abc import Mapping, Sequence
from typing import Any

import numpy as np

from stylewarp import _core
from stylewarp._core import InvalidInputError
from stylewarp._quaternion import multiply, normalize, rotate
from stylewarp._takes import load_motion
from stylewarp.average import average_motion
from stylewarp.kinematics import motion_forward_kinematics
from stylewarp.pipeline import _name_takes, align, check_same_skeleton, compare_styles
from stylewarp.results import StyleComparison
from stylewarp.viewer import comparison_html
from stylewarp.warp import inverse_time_map, warp_motion

__all__ = ["blend", "blend_html", "blend_with_frames", "weighted_karcher_mean"]

def weighted_karcher_mean(quaternions: Any, weights: Any) -> np.ndarray:
    """The weighted Karcher mean of ``K`` rotation tracks: ``quaternions`` ``(K, n, J, 4)`` (scalar last, signs
    do not matter) and ``weights`` ``(K,)`` (non-negative, normalised here); returns ``(n, J, 4)`` unit
    quaternions (``w >= 0``), each the rotation minimising the weighted sum of squared geodesic angles to the
    ``K`` rotations of its frame and joint.

    The Rust core's Karcher mean (:func:`stylewarp._core.grouped_means`, the one :func:`stylewarp.average_motion`
    uses, with one weight per rotation): Newton steps in the log map from Markley's weighted mean, until a step
    is below 1e-12 rad. A track of weight 0 contributes nothing, so weights ``(1, 0, ...)`` return track 0 (up
    to the sign of each quaternion).

    Raises:
        InvalidInputError: shapes or weights that do not fit.
        NotConvergedError: no convergence (rotations spread over more than a half turn).
    """
    q = np.asarray(quaternions, dtype=np.float64)
    w = _normalised_weights(weights, q.shape[0] if q.ndim == 4 else -1)
    if q.ndim != 4 or q.shape[-1] != 4:
        raise InvalidInputError(f"quaternions must have shape (K, n, J, 4); got {q.shape}")
    k, n, j, _ = q.shape
    used = np.flatnonzero(w > 0)
    # rows: the frames of the tracks of positive weight, stacked; group f holds frame f of every such track
    stacked = np.ascontiguousarray(q[used].reshape(len(used) * n, j, 4))
    groups = np.tile(np.arange(n, dtype=np.int64), len(used))
    matches = np.ascontiguousarray(np.column_stack([groups, np.arange(len(used) * n, dtype=np.int64)]))
    means, _ = _core.grouped_means(stacked, matches, n, np.repeat(w[used], n))
    return means


def _normalised_weights(weights: Any, count: int) -> np.ndarray:
    w = np.asarray(weights, dtype=np.float64) if not isinstance(weights, (str, bytes)) else np.array([np.nan])
    if w.ndim != 1 or (count >= 0 and w.size != count):
        raise InvalidInputError(f"weights must be one number per take ({count}); got {weights!r}")
    if not np.all(np.isfinite(w)) or np.any(w < 0) or not w.sum() > 0:
        raise InvalidInputError(f"weights must be finite, >= 0 and not all 0; got {weights!r}")
    return w / w.sum()


def _body_joint(parents: Sequence[int]) -> int:
    """The first joint with two or more children (the hips of a humanoid), else joint 0."""
    children = np.bincount([p for p in parents if p >= 0], minlength=len(parents))
    branching = np.flatnonzero(children >= 2)
    return int(branching[0]) if branching.size else 0


def _placement(motion: Any) -> tuple[np.ndarray, np.ndarray]:
    """The world rotation of the body joint and the joints' mean horizontal position at frame 0."""
    positions, rotations = motion_forward_kinematics(motion[:1])
    centre = positions[0].mean(axis=0)
    centre[1] = 0.0
    return rotations[0, _body_joint(list(motion.parents))], centre


def _heading_turn(target: np.ndarray, source: np.ndarray) -> np.ndarray:
    """The rotation about Y (a quaternion) of ``target · source⁻¹``: how far to turn ``source`` to face as
    ``target`` does."""
    inverse = source * np.array([-1.0, -1.0, -1.0, 1.0])
    relative = multiply(target, inverse)
    twist = np.array([0.0, relative[1], 0.0, relative[3]])
    norm = np.linalg.norm(twist)
    return np.array([0.0, 0.0, 0.0, 1.0]) if norm < 1e-12 else twist / norm


def _turned(motion: Any, turn: np.ndarray, source: np.ndarray, target: np.ndarray) -> tuple[np.ndarray, np.ndarray]:
    """The motion's rotations and translations with its root turned by ``turn`` about the vertical through
    ``source`` and moved to ``target`` (horizontal positions)."""
    q = np.array(motion.quaternions)
    pos = np.array(motion.positions)
    roots = [j for j, p in enumerate(motion.parents) if p < 0]
    for root in roots:
        q[:, root] = normalize(multiply(turn, q[:, root]))
        pos[:, root] = rotate(turn, pos[:, root] - source) + target
    return q, pos


def _extended_maps(maps: list[np.ndarray], frames: list[int]) -> list[np.ndarray]:
    """Each take's map at the knots of the extended timeline (module docs, step 1), one knot array per take,
    all over the same knots: the timeline's frames and the points where a take reaches its first or last
    frame outside it."""
    n = maps[0].size
    before = sorted({0.0, *(-float(tau[0]) for tau in maps)})
    after = sorted({float(n - 1), *(n - 1 + (m - 1 - float(tau[-1])) for tau, m in zip(maps, frames))})
    knots = np.concatenate([np.array(before[:-1]), np.arange(n, dtype=np.float64), np.array(after[1:])])
    out = []
    for tau, m in zip(maps, frames):
        inside = np.interp(np.clip(knots, 0, n - 1), np.arange(n), tau)
        values = np.where(knots < 0, np.maximum(tau[0] + knots, 0.0), inside)
        values = np.where(knots > n - 1, np.minimum(tau[-1] + (knots - (n - 1)), m - 1.0), values)
        out.append(values)
    return out


def blend(
    takes: Any,
    weights: Any,
    *,
    reference: Any = None,
    method: Any = "velocity",
    n_components: int = 4,
) -> Any:
    """The blend of takes of one gesture with ``weights``: blended timing, blended poses (module docs).

    Args:
        takes: at least 2 takes (Motions or BVH paths, or a dict of them), all with the same joints; a take at
            another frame rate is resampled to the common timeline's.
        weights: one non-negative number per take, not all 0 (normalised to sum 1).
        reference: the common timeline (a Motion or a path, the same joints); default the average motion of the
            takes (:func:`stylewarp.average_motion`).
        method: the method that aligns each take to the timeline (as for :func:`stylewarp.align`; a
            repetition-aware map that jumps back has no inverse and is refused).
        n_components: eigenpostures of the alignments' basis.

    Returns:
        a :class:`stylewarp.Motion` on the heaviest take's skeleton, at the timeline's frame time, with
        ``⌊Σₖ wₖ (mₖ − 1)⌋ + 1`` frames for takes of ``mₖ`` frames.

    Raises:
        InvalidInputError: fewer than 2 takes, bad weights, takes with other joints.

    Example:
        >>> import stylewarp
        >>> data = "tests/data/bandai/dataset-2_wave-right-hand_"
        >>> takes = [data + "normal_001.bvh", data + "exhausted_001.bvh"]
        >>> [len(stylewarp.read_bvh(t)) for t in takes], len(stylewarp.blend(takes, [0.5, 0.5]))
        ([187, 208], 197)
    """
    return blend_with_frames(takes, weights, reference=reference, method=method, n_components=n_components)[0]


def blend_with_frames(
    takes: Any, weights: Any, *, reference: Any = None, method: Any = "velocity", n_components: int = 4
) -> tuple[Any, list[np.ndarray]]:
    """:func:`blend`, and for each take the fractional frame of it that each blend frame was sampled at
    (``(n_blend,)`` arrays, frames of the take at the timeline's frame rate): which of its frames every blend
    frame shows."""
    named = _name_takes(takes)
    if len(named) < 2:
        raise InvalidInputError(f"blend needs at least 2 takes; got {len(named)}")
    w = _normalised_weights(weights, len(named))
    motions = [load_motion(take, f"take {name!r}") for name, take in named]
    for (name, _), motion in zip(named, motions):
        check_same_skeleton(motions[0], motion, f"take {name!r}")
    timeline = average_motion(motions).motion if reference is None else load_motion(reference, "reference")
    results = [align(timeline, motion, method=method, n_components=n_components) for motion in motions]
    others = [result.other for result in results]  # at the timeline's frame rate
    maps = _extended_maps([np.asarray(r.time_map, dtype=np.float64) for r in results], [len(o) for o in others])
    blended = np.tensordot(w, np.stack(maps), axes=1)
    n_frames = int(np.floor(blended[-1] + 1e-9)) + 1
    # the fractional knot of every blend frame, by the inverse that the blended map undoes exactly
    knot = inverse_time_map(blended, np.arange(n_frames, dtype=np.float64), holds="exact")
    anchor = int(np.argmax(w))
    anchor_rotation, anchor_centre = _placement(others[anchor])
    tracks_q, tracks_pos, sampled_at = [], [], []
    frame_time = float(timeline.frame_time)
    for k, (other, tau) in enumerate(zip(others, maps)):
        frames = np.clip(np.interp(knot, np.arange(tau.size), tau), 0.0, len(other) - 1.0)
        sampled = warp_motion(other, frames, frame_time=frame_time)
        sampled_at.append(frames)
        if k == anchor:
            tracks_q.append(np.asarray(sampled.quaternions))
            tracks_pos.append(np.asarray(sampled.positions))
            continue
        rotation, centre = _placement(other)
        q, pos = _turned(sampled, _heading_turn(anchor_rotation, rotation), centre, anchor_centre)
        tracks_q.append(q)
        tracks_pos.append(pos)
    quaternions = weighted_karcher_mean(np.stack(tracks_q), w)
    positions = np.tensordot(w, np.stack(tracks_pos), axes=1)
    motion = others[anchor].with_quaternions(quaternions, positions=positions, frame_time=frame_time)
    return motion, sampled_at


def blend_html(blend: Any, takes: Mapping[str, Any], title: str | None = None) -> str:
    """The viewer page of a blend (:func:`stylewarp.blend`) beside its inputs: the blend is the page's
    reference, and each input has a row with the input in its own timing and the input warped onto the
    blend's timing (each aligned to the blend by :func:`stylewarp.compare_styles`, default method), all in
    sync.

    Args:
        blend: the blended :class:`stylewarp.Motion`.
        takes: ``{name: Motion or path}``, the inputs.
        title: the page's title (default: "stylewarp: blend of <names>").
    """
    aligned = compare_styles(blend, dict(takes), progress=False)
    comparison = StyleComparison(blend, "blend", aligned.basis, aligned.alignments, aligned.method)
    return comparison_html(comparison, title or f"stylewarp: blend of {', '.join(takes)}")
