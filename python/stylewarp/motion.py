"""The `Motion` type: a skeleton plus per-frame local joint rotations (unit quaternions) and translations.

Conventions: quaternions are float64, scalar last ``(x, y, z, w)``, shape
``(n_frames, n_joints, 4)``, local (parent-relative) rotations. Joints are the ROOT and JOINT entries of a BVH
file in file order (End Sites are not joints; they are kept in ``end_sites`` for writing).

Translations: ``positions`` is an ``(n_frames, n_joints, 3)`` array of local joint translations. Where a joint
has a BVH position channel (``channels``) it holds the channel's value; every other component holds the
joint's OFFSET. So ``positions[:, 0]`` is the root trajectory and files round-trip exactly.

A Motion is immutable by convention: its arrays are read-only copies; use :meth:`Motion.with_quaternions` to
build a motion with new rotations and translations on the same skeleton.
"""

from __future__ import annotations

from collections.abc import Sequence
from typing import Any

import numpy as np
from numpy.typing import ArrayLike, NDArray

from stylewarp._core import InvalidInputError
from stylewarp.linearization import as_quaternion_array

POSITION_CHANNELS = ("Xposition", "Yposition", "Zposition")
ROTATION_CHANNELS = ("Xrotation", "Yrotation", "Zrotation")
#: Rotation order given to joints of motions built from arrays (``Zrotation Xrotation Yrotation``).
DEFAULT_ROTATION_CHANNELS = ("Zrotation", "Xrotation", "Yrotation")
#: Quaternions whose norm is further than this from 1 are rejected; closer ones are normalised.
UNIT_NORM_TOLERANCE = 1e-3


def _read_only(array: NDArray) -> NDArray:
    """`array` itself, made read-only, when it is a C-contiguous float64 array (e.g. fresh from the Rust
    core); a read-only C-contiguous copy otherwise."""
    if isinstance(array, np.ndarray) and array.dtype == np.float64 and array.flags.c_contiguous:
        array.setflags(write=False)
        return array
    return _frozen(array)


def _frozen(array: ArrayLike, dtype=np.float64) -> NDArray:
    """A read-only, C-contiguous copy of `array`; an array that is already read-only and owns its data (another
    Motion's) is shared instead of copied."""
    if (
        isinstance(array, np.ndarray)
        and array.dtype == dtype
        and array.flags.c_contiguous
        and array.flags.owndata
        and not array.flags.writeable
    ):
        return array
    out = np.array(array, dtype=dtype, copy=True, order="C")
    out.setflags(write=False)
    return out


#: Largest |norm - 1| of quaternions that :func:`normalized_quaternions` is told need no check (``unit=True``):
#: half its rescaling threshold, so that no way of rounding the norm could make it rescale them.
UNIT_TO_ROUNDING = 2 * np.finfo(np.float64).eps


def normalized_quaternions(quaternions: Any, n_joints: int | None = None, unit: bool = False) -> NDArray[np.float64]:
    """Validated `(n, J, 4)` unit quaternions (normalised) from an array or scipy ``Rotation`` objects
    (:func:`stylewarp.linearization.as_quaternion_array`); InvalidInputError names the first bad frame and
    joint. With ``unit=True`` the caller has checked that every norm is within :data:`UNIT_TO_ROUNDING` of 1
    (e.g. ``read_bvh``, whose quaternions are products of unit rotations): the shape is checked, the values
    are returned as they are (what the norm check would leave them)."""
    q = as_quaternion_array(quaternions, n_joints)
    if q.ndim != 3 or q.shape[2] != 4:
        raise InvalidInputError(f"quaternions must have shape (n_frames, n_joints, 4), (x, y, z, w); got {q.shape}")
    if n_joints is not None and q.shape[1] != n_joints:
        raise InvalidInputError(f"quaternions have {q.shape[1]} joints but the skeleton has {n_joints}")
    if unit:
        return q
    norms = np.linalg.norm(q, axis=2)
    bad = ~(np.abs(norms - 1.0) <= UNIT_NORM_TOLERANCE)
    if bad.any():
        frame, joint = np.argwhere(bad)[0]
        raise InvalidInputError(
            f"quaternion at frame {frame}, joint {joint} has norm {norms[frame, joint]:.6g}: rotations "
            f"must be unit quaternions (x, y, z, w), scalar last (norm within {UNIT_NORM_TOLERANCE} of 1)"
        )
    # Rescale only what is not unit to rounding (no copy when nothing is), so that re-validating a motion's own
    # arrays is exact.
    off = np.abs(norms - 1.0) > 4 * np.finfo(np.float64).eps
    return np.where(off[..., None], q / norms[..., None], q) if off.any() else q


class Motion:
    """A motion: skeleton, per-frame local rotations and translations, and the BVH channel layout.

    Attributes:
        joint_names: joint names in file order (ROOT first).
        parents: ``(J,)`` int64 parent index per joint, -1 for a root; parents come before children.
        offsets: ``(J, 3)`` rest translations relative to the parent (BVH OFFSET).
        quaternions: ``(n, J, 4)`` local rotations, unit, scalar last (x, y, z, w).
        positions: ``(n, J, 3)`` local translations (position channel values, OFFSET where a joint or axis
            has no position channel).
        channels: per joint, the BVH channel names in file order (e.g. ``("Xposition", ..., "Yrotation")``).
        end_sites: ``(parent joint index, (3,) offset)`` for each End Site, in file order.
        frame_time: seconds per frame.

    Build one with :func:`stylewarp.read_bvh`, :func:`stylewarp.read_amass` or :meth:`Motion.from_arrays`.
    """

    __slots__ = ("_joint_names", "parents", "offsets", "quaternions", "positions", "channels", "end_sites",
                 "frame_time")

    def __init__(
        self,
        joint_names: Sequence[str],
        parents: ArrayLike,
        offsets: ArrayLike,
        quaternions: ArrayLike,
        positions: ArrayLike,
        channels: Sequence[Sequence[str]],
        end_sites: Sequence[tuple[int, ArrayLike]] = (),
        frame_time: float = 1.0 / 30.0,
        *,
        _unit_quaternions: bool = False,
    ):
        # `_unit_quaternions` (internal, for readers such as read_bvh): every quaternion's norm is known to be
        # within UNIT_TO_ROUNDING of 1, so the norm check is skipped (it would leave them as they are).
        names = [str(name) for name in joint_names]
        n_joints = len(names)
        if n_joints == 0:
            raise InvalidInputError("a motion needs at least one joint")
        if len(set(names)) != n_joints:
            duplicates = sorted({name for name in names if names.count(name) > 1})
            raise InvalidInputError(f"joint names must be unique; repeated: {duplicates}")
        parents_arr = np.asarray(parents)
        if parents_arr.shape != (n_joints,) or not np.issubdtype(parents_arr.dtype, np.integer):
            raise InvalidInputError(f"parents must be {n_joints} integers; got shape {parents_arr.shape}")
        for j, p in enumerate(parents_arr):
            if not (p == -1 or 0 <= p < j):
                raise InvalidInputError(
                    f"parents[{j}] = {p}: each parent must be -1 (a root) or a joint listed before its child"
                )
        if parents_arr[0] != -1:
            raise InvalidInputError("the first joint must be a root (parents[0] = -1)")
        offsets_arr = np.asarray(offsets, dtype=np.float64)
        if offsets_arr.shape != (n_joints, 3):
            raise InvalidInputError(f"offsets must have shape ({n_joints}, 3); got {offsets_arr.shape}")
        q = normalized_quaternions(quaternions, n_joints, unit=_unit_quaternions)
        n_frames = q.shape[0]
        pos = np.asarray(positions, dtype=np.float64)
        if pos.shape != (n_frames, n_joints, 3):
            raise InvalidInputError(f"positions must have shape ({n_frames}, {n_joints}, 3); got {pos.shape}")
        if len(channels) != n_joints:
            raise InvalidInputError(f"channels must list {n_joints} joints; got {len(channels)}")
        known = POSITION_CHANNELS + ROTATION_CHANNELS
        layout = []
        for j, joint_channels in enumerate(channels):
            joint_channels = tuple(str(c) for c in joint_channels)
            unknown = [c for c in joint_channels if c not in known]
            if unknown or len(set(joint_channels)) != len(joint_channels):
                raise InvalidInputError(f"joint {names[j]!r}: channels {joint_channels} must be distinct of {known}")
            layout.append(joint_channels)
        sites = []
        for parent, offset in end_sites:
            if not 0 <= int(parent) < n_joints:
                raise InvalidInputError(f"end site parent {parent} is not a joint index")
            sites.append((int(parent), _frozen(np.reshape(offset, 3))))
        if not (np.isfinite(frame_time) and frame_time > 0):
            raise InvalidInputError(f"frame_time must be a positive number of seconds; got {frame_time}")
        for name, arr in (("offsets", offsets_arr), ("positions", pos)):
            if not np.all(np.isfinite(arr)):
                raise InvalidInputError(f"{name} contain NaN or inf")

        self._joint_names = tuple(names)
        self.parents = _frozen(parents_arr, np.int64)
        self.offsets = _frozen(offsets_arr)
        self.quaternions = _frozen(q)
        self.positions = _frozen(pos)
        self.channels = tuple(layout)
        self.end_sites = tuple(sites)
        self.frame_time = float(frame_time)

    @classmethod
    def _trusted(
        cls,
        joint_names: tuple[str, ...],
        parents: NDArray[np.int64],
        offsets: NDArray[np.float64],
        quaternions: NDArray[np.float64],
        positions: NDArray[np.float64],
        channels: tuple[tuple[str, ...], ...],
        end_sites: tuple[tuple[int, NDArray[np.float64]], ...],
        frame_time: float,
    ) -> Motion:
        """A motion from arrays that a reader has already checked against every rule of :meth:`__init__`
        (unique names, parents before children with a root first, ``(J, 3)`` finite offsets, unit quaternions
        ``(n, J, 4)``, finite positions ``(n, J, 3)``, known distinct channels as tuples, end sites as
        ``(joint, (3,) array)``, a positive frame time): the arrays are made read-only and kept, not copied,
        so the caller must not keep a writeable view of them."""
        motion = cls.__new__(cls)
        motion._joint_names = joint_names
        motion.parents = _frozen(parents, np.int64)
        motion.offsets = _frozen(offsets)
        motion.quaternions = _read_only(quaternions)
        motion.positions = _read_only(positions)
        motion.channels = channels
        motion.end_sites = tuple((int(j), _frozen(np.reshape(offset, 3))) for j, offset in end_sites)
        motion.frame_time = float(frame_time)
        return motion

    def _on_skeleton(
        self, quaternions: ArrayLike, positions: ArrayLike, frame_time: float, unit: bool = False
    ) -> Motion:
        """A motion on this motion's skeleton and channel layout (already valid: not checked again) with new
        rotations, translations and frame time, which are checked as :meth:`__init__` checks them (the same
        errors). ``unit``: the caller has already applied the norm rule of :func:`normalized_quaternions` to
        fresh arrays of its own (``_core.warp_frames``), which are then kept, not copied."""
        q = normalized_quaternions(quaternions, self.n_joints, unit=unit)
        pos = np.asarray(positions, dtype=np.float64)
        if pos.shape != (q.shape[0], self.n_joints, 3):
            raise InvalidInputError(
                f"positions must have shape ({q.shape[0]}, {self.n_joints}, 3); got {pos.shape}"
            )
        if not (np.isfinite(frame_time) and frame_time > 0):
            raise InvalidInputError(f"frame_time must be a positive number of seconds; got {frame_time}")
        if not np.all(np.isfinite(pos)):
            raise InvalidInputError("positions contain NaN or inf")
        motion = Motion.__new__(Motion)
        motion._joint_names = self._joint_names
        motion.parents, motion.offsets = self.parents, self.offsets
        keep = _read_only if unit else _frozen
        motion.quaternions, motion.positions = keep(q), keep(pos)
        motion.channels, motion.end_sites = self.channels, self.end_sites
        motion.frame_time = float(frame_time)
        return motion

    @classmethod
    def from_arrays(
        cls,
        quaternions: ArrayLike,
        joint_names: Sequence[str] | None = None,
        parents: ArrayLike | None = None,
        offsets: ArrayLike | None = None,
        fps: float = 30.0,
        positions: ArrayLike | None = None,
    ) -> Motion:
        """A motion from plain arrays, for users with their own pipelines.

        Args:
            quaternions: ``(n, J, 4)`` unit quaternions, scalar last (normalised if within 1e-3 of unit).
            joint_names: J names; default ``joint_0 .. joint_{J-1}``.
            parents: J parent indices (-1 for roots, parents before children); default: joint 0 is the root
                and every other joint its child.
            offsets: ``(J, 3)`` rest offsets; default zeros.
            fps: frames per second.
            positions: ``(n, 3)`` root translations, or ``(n, J, 3)`` translations of every joint (each joint
                then gets position channels); default: the root at its offset.

        Every joint gets ``Zrotation Xrotation Yrotation`` channels; the root (or, with ``(n, J, 3)``
        positions, every joint) also gets ``Xposition Yposition Zposition``.
        """
        q = normalized_quaternions(quaternions)
        n_frames, n_joints, _ = q.shape
        names = list(joint_names) if joint_names is not None else [f"joint_{j}" for j in range(n_joints)]
        if len(names) != n_joints:
            raise InvalidInputError(f"{len(names)} joint names for {n_joints} joints")
        parents_arr = np.asarray(parents) if parents is not None else np.array([-1] + [0] * (n_joints - 1))
        offsets_arr = np.zeros((n_joints, 3)) if offsets is None else np.asarray(offsets, dtype=np.float64)
        if offsets_arr.shape != (n_joints, 3):
            raise InvalidInputError(f"offsets must have shape ({n_joints}, 3); got {offsets_arr.shape}")
        if not (np.isfinite(fps) and fps > 0):
            raise InvalidInputError(f"fps must be positive; got {fps}")
        pos = np.broadcast_to(offsets_arr, (n_frames, n_joints, 3)).copy()
        with_positions = [False] * n_joints
        with_positions[0] = True
        if positions is not None:
            given = np.asarray(positions, dtype=np.float64)
            if given.shape == (n_frames, 3):
                pos[:, 0] = given
            elif given.shape == (n_frames, n_joints, 3):
                pos[:] = given
                with_positions = [True] * n_joints
            else:
                raise InvalidInputError(
                    f"positions must have shape ({n_frames}, 3) (root) or ({n_frames}, {n_joints}, 3); "
                    f"got {given.shape}"
                )
        channels = [(POSITION_CHANNELS if p else ()) + DEFAULT_ROTATION_CHANNELS for p in with_positions]
        return cls(names, parents_arr, offsets_arr, q, pos, channels, (), 1.0 / fps)

    def with_quaternions(
        self, quaternions: ArrayLike, positions: ArrayLike | None = None, frame_time: float | None = None
    ) -> Motion:
        """A motion on the same skeleton and channel layout with new rotations (and translations).

        ``positions`` (``(n, J, 3)``, or ``(n, 3)`` for the root only, other joints at their current values if
        the frame count is unchanged, else at their offsets) may be omitted when the frame count is unchanged
        (the current translations are kept) or when no joint has position channels.
        """
        q = as_quaternion_array(quaternions, self.n_joints)  # validated once, by the new Motion
        n_frames = q.shape[0] if q.ndim == 3 else 0
        if positions is None:
            if n_frames == len(self):
                pos = self.positions
            elif not any(set(c) & set(POSITION_CHANNELS) for c in self.channels):
                pos = np.broadcast_to(self.offsets, (n_frames, self.n_joints, 3))
            else:
                raise InvalidInputError(
                    f"the new quaternions have {n_frames} frames instead of {len(self)} and the motion has "
                    "position channels: pass positions of shape (n_frames, 3) or (n_frames, n_joints, 3)"
                )
        else:
            given = np.asarray(positions, dtype=np.float64)
            if given.shape == (n_frames, 3):
                base = self.positions if n_frames == len(self) else np.broadcast_to(
                    self.offsets, (n_frames, self.n_joints, 3))
                pos = np.array(base)
                pos[:, 0] = given
            else:
                pos = given
        return self._on_skeleton(q, pos, self.frame_time if frame_time is None else frame_time)

    @property
    def joint_names(self) -> list[str]:
        """Joint names in file order (a new list)."""
        return list(self._joint_names)

    @property
    def n_joints(self) -> int:
        """Number of joints J."""
        return len(self._joint_names)

    @property
    def fps(self) -> float:
        """Frames per second, ``1 / frame_time``."""
        return 1.0 / self.frame_time

    @property
    def duration(self) -> float:
        """Length in seconds, ``n_frames * frame_time``."""
        return len(self) * self.frame_time

    @property
    def root_positions(self) -> NDArray[np.float64]:
        """``(n, 3)`` translation of the first root joint (its position channels or offset)."""
        return self.positions[:, 0]

    def rotation_order(self, joint: int | str) -> str:
        """The rotation channel order of a joint (its name, or its index; negative indices count from the end, as
        in Python) as an intrinsic scipy sequence, e.g. ``"ZXY"`` ("" if it has no rotation channels)."""
        if isinstance(joint, str):
            index = self.joint_index(joint)
        elif isinstance(joint, (int, np.integer)) and not isinstance(joint, bool) and abs(joint + 0.5) < self.n_joints:
            index = int(joint)
        else:
            raise InvalidInputError(
                f"joint must be a joint name or an index in -{self.n_joints}..{self.n_joints - 1}, got {joint!r}"
            )
        return "".join(c[0] for c in self.channels[index] if c in ROTATION_CHANNELS)

    def joint_index(self, name: str) -> int:
        """Index of the joint called `name` (InvalidInputError listing the names if there is none)."""
        try:
            return self._joint_names.index(name)
        except ValueError:
            raise InvalidInputError(f"no joint named {name!r}; joints: {list(self._joint_names)}") from None

    def __len__(self) -> int:
        return self.quaternions.shape[0]

    def __getitem__(self, frames: slice) -> Motion:
        """Frames `frames` (a slice, positive step) as a new Motion; a step multiplies ``frame_time``."""
        if not isinstance(frames, slice):
            raise InvalidInputError(f"a Motion is sliced by frames (motion[10:50]); got {type(frames).__name__}")
        step = 1 if frames.step is None else frames.step
        if step <= 0:
            raise InvalidInputError(f"frame slices need a positive step; got {step}")
        q = self.quaternions[frames]
        if len(q) == 0:
            raise InvalidInputError(f"the slice {frames} selects no frames of this {len(self)}-frame motion")
        return self._on_skeleton(q, self.positions[frames], self.frame_time * step)

    def __repr__(self) -> str:
        shown = ", ".join(self._joint_names[:4]) + (", ..." if self.n_joints > 4 else "")
        with_pos = sum(1 for c in self.channels if set(c) & set(POSITION_CHANNELS))
        return (f"Motion({len(self)} frames at {self.fps:.6g} fps ({self.duration:.3f} s), "
                f"{self.n_joints} joints [{shown}], position channels on {with_pos} joint(s), "
                f"{len(self.end_sites)} end sites)")
