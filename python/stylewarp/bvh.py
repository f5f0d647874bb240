"""BVH reading and writing.

Rotation channels in any order are intrinsic Euler angles in degrees (a ``Zrotation Xrotation Yrotation``
joint is ``Rotation.from_euler("ZXY", angles, degrees=True)``); position channels may sit on any joint and
any subset of axes; End Sites are kept; tabs, CRLF and odd whitespace are accepted. The file is read once as
bytes and parsed by the Rust core in one call (``_core.read_bvh_bytes``, the crate's ``bvh_header`` and
``bvh_read``): the header decoded as UTF-8, else Latin-1, then the MOTION block's numbers converted to
quaternions and translations in parallel. Malformed files raise :class:`stylewarp.MalformedFileError` (a
ValueError) naming the file, the line and the problem. Writing (:func:`write_bvh`) is the inverse: the header
in Python, the MOTION block converted and formatted in Rust (``_core.format_motion_block``), written
atomically.
"""

from __future__ import annotations

import os
import weakref
from collections import defaultdict
from typing import Any

from stylewarp._atomic import check_output_path, write_atomically
from stylewarp._core import (
    BVH_FRAME_TIME_RANGE,
    BVH_MAX_FRAMES,
    BVH_MAX_JOINT_FRAMES,
    DEFAULT_POSITION_TOLERANCE,
    DEFAULT_ROTATION_TOLERANCE_DEG,
    InvalidInputError,
    MalformedFileError,
    StylewarpError,
    format_motion_block,
    read_bvh_bytes,
    reformat_number_table,
)
from stylewarp._files import check_input_file
from stylewarp.motion import UNIT_TO_ROUNDING, Motion

#: Rotation residual (degrees) that is rounding, not projection: a representable rotation is never refused.
_ROUNDING_DEG = 1e-9

#: The most frames a BVH file may declare (``Frames:``); larger counts are refused before anything is read.
MAX_FRAMES = BVH_MAX_FRAMES
#: The range of ``Frame Time:`` (seconds) a BVH file may hold: 1 µs (1 MHz) to 10 s (0.1 fps). Beyond it the
#: value is a typo or a unit error, and resampling such a take to a reference's rate would be absurd.
FRAME_TIME_RANGE = BVH_FRAME_TIME_RANGE
#: The most joint-frames (frames × joints) a BVH file may hold: a Motion keeps 7 float64 per joint and frame, so
#: this bounds its arrays at about 1.1 GB. Larger files are refused before anything is allocated.
MAX_JOINT_FRAMES = BVH_MAX_JOINT_FRAMES


def read_bvh(path: str | os.PathLike) -> Motion:
    """Reads a BVH file into a :class:`Motion` (FileNotFoundError if missing, InvalidInputError for a
    directory, MalformedFileError if bad)."""
    check_input_file(path, "BVH file")
    with open(path, "rb") as handle:
        raw = handle.read()
    try:
        motion, data_start = _parse_bvh_bytes(raw)
    except StylewarpError as err:  # the Motion's own checks (e.g. duplicate joint names) are file errors here
        raise MalformedFileError(f"{os.fspath(path)}: {err}") from None
    _remember_source(motion, raw, *data_start)
    return motion


# ------------------------------------------------------------------------------ the numbers a take was read from
#: ``id(motion.quaternions)`` → (weak references to the Motion's quaternion and position arrays, its channels,
#: the file's bytes, the MOTION data's byte offset and first line). A Motion read from a file and written
#: unchanged prints the file's own numbers again (shortest round trip) instead of angles recomputed from its
#: quaternions, which may differ in the last digits: writing is then idempotent, write(read(write(m))) is
#: write(m) byte for byte. The entry (and the bytes) go with the Motion's arrays.
_SOURCES: dict[int, tuple[Any, Any, Any, Any, bytes, int, int]] = {}


def _remember_source(motion: Motion, raw: bytes, start: int, line: int) -> None:
    """Remembers that `motion` was read from `raw`, whose MOTION data lines start at byte `start`, line `line`."""
    key = id(motion.quaternions)

    def forget(_: Any, key: int = key) -> None:
        _SOURCES.pop(key, None)

    try:
        _SOURCES[key] = (
            weakref.ref(motion.quaternions, forget), weakref.ref(motion.positions), weakref.ref(motion.offsets),
            motion.channels, raw, start, line,
        )
    except TypeError:  # pragma: no cover - arrays always take weak references
        return


def _source_block(motion: Motion, order: list[int]) -> bytes | None:
    """The MOTION data lines of the file `motion` was read from, printed as the writer prints numbers, when
    `motion` is that file's take unchanged (its very arrays, channels and joint order); else ``None``."""
    key = id(motion.quaternions)
    entry = _SOURCES.get(key)
    if entry is None:
        return None
    quaternions, positions, offsets, channels, raw, start, line = entry
    if (
        quaternions() is not motion.quaternions
        or positions() is not motion.positions
        or offsets() is not motion.offsets
        or channels != motion.channels
        or list(order) != list(range(motion.n_joints))
    ):
        return None
    try:
        return reformat_number_table(raw, start, line, len(motion), sum(len(c) for c in motion.channels))
    except StylewarpError:
        return None


def _parse_bvh_bytes(raw: bytes) -> tuple[Motion, tuple[int, int]]:
    """Parses a BVH file's bytes in one Rust call (``_core.read_bvh_bytes``): the take, and the byte offset and
    line of its first MOTION data line. A UTF-8 byte order mark at the start is skipped."""
    names, parents, offsets, channels, end_sites, frame_time, quaternions, positions, deviation, start = (
        read_bvh_bytes(raw)
    )
    layout = tuple(tuple(c) for c in channels)
    if deviation <= UNIT_TO_ROUNDING:  # products of unit rotations: the norm check would change nothing
        # Every rule of a Motion was checked by the Rust reader (names, tree, offsets, channels, frame time,
        # finite numbers), so the arrays are kept as they are.
        motion = Motion._trusted(
            tuple(names), parents, offsets, quaternions, positions, layout, tuple(end_sites), frame_time
        )
    else:
        motion = Motion(names, parents, offsets, quaternions, positions, layout, end_sites, frame_time)
    return motion, start


def parse_bvh(text: str) -> Motion:
    """Parses the text of a BVH file (see :func:`read_bvh`); errors name the line but not the file."""
    return _parse_bvh_bytes(text.encode("utf-8", "surrogatepass"))[0]


def _number(value: float) -> str:
    """The shortest text that reads back as the same float (``repr``), without a trailing ``.0``."""
    text = repr(float(value))
    return text[:-2] if text.endswith(".0") else text


def _check_name(name: str, j: int) -> None:
    """A joint name the reader gives back unchanged: non-empty, single spaces between words."""
    try:
        name.encode("utf-8")
    except UnicodeEncodeError:
        raise InvalidInputError(f"joint {j} is named {name!r}, which has no UTF-8 encoding") from None
    if not name or " ".join(name.split()) != name:
        raise InvalidInputError(
            f"joint {j} is named {name!r}: a BVH joint name cannot be empty or hold line breaks, tabs or "
            "runs of spaces (readers split names into words), so it would not read back unchanged"
        )


def _hierarchy(motion: Motion) -> tuple[str, list[int]]:
    """The HIERARCHY section's text and the joints in file (depth-first) order, without recursion.

    End Sites go where the motion's ``end_sites`` order puts them: each one as early in its joint's block as
    that order allows (so a file's End Site before a JOINT stays before it).
    """
    names = motion.joint_names
    children: dict[int, list[int]] = defaultdict(list)
    for j, p in enumerate(motion.parents):
        children[int(p)].append(j)
    sites = [(int(p), offset) for p, offset in motion.end_sites]
    sites_of: dict[int, list[int]] = defaultdict(list)
    for k, (parent, _) in enumerate(sites):
        sites_of[parent].append(k)
    emitted = [False] * len(sites)
    next_site = 0
    lines = ["HIERARCHY"]
    order: list[int] = []

    def offset_line(pad: str, offset) -> None:
        lines.append(f"{pad}OFFSET {' '.join(_number(v) for v in offset)}")

    def site(k: int, pad: str) -> None:
        emitted[k] = True
        lines.extend([f"{pad}End Site", f"{pad}{{"])
        offset_line(pad + "\t", sites[k][1])
        lines.append(f"{pad}}}")

    def emit_due_sites(joint: int, pad: str) -> None:
        nonlocal next_site
        while next_site < len(sites) and (emitted[next_site] or sites[next_site][0] == joint):
            if not emitted[next_site]:
                site(next_site, pad)
            next_site += 1

    def close(joint: int, depth: int) -> None:
        pad = "\t" * (depth + 1)
        emit_due_sites(joint, pad)
        for k in sites_of[joint]:  # any that the order could not place earlier
            if not emitted[k]:
                site(k, pad)
        lines.append("\t" * depth + "}")

    # Each stack entry: (joint, depth, index of the next child to open).
    stack: list[list[int]] = []
    for root in reversed(children[-1]):
        stack.append([root, 0, -1])
    while stack:
        entry = stack[-1]
        joint, depth, next_child = entry
        pad = "\t" * depth
        if next_child < 0:
            order.append(joint)
            name = names[joint]
            _check_name(name, joint)
            keyword = "ROOT" if motion.parents[joint] < 0 else "JOINT"
            # A name whose last word is "{" must share the line with the opening brace to read back.
            if name.split()[-1] == "{":
                lines.append(f"{pad}{keyword} {name} {{")
            else:
                lines.extend([f"{pad}{keyword} {name}", f"{pad}{{"])
            offset_line(pad + "\t", motion.offsets[joint])
            channels = motion.channels[joint]
            lines.append(f"{pad}\tCHANNELS {len(channels)}{''.join(' ' + c for c in channels)}")
            entry[2] = next_child = 0
        kids = children[joint]
        if next_child < len(kids):
            emit_due_sites(joint, pad + "\t")
            entry[2] += 1
            stack.append([kids[next_child], depth + 1, -1])
        else:
            close(joint, depth)
            stack.pop()
    return "\n".join(lines) + "\n", order


def write_bvh(
    motion: Motion, path: str | os.PathLike, *, rotation_tolerance: float = DEFAULT_ROTATION_TOLERANCE_DEG
) -> float:
    """Writes `motion` as a BVH file, each joint with its own channels and rotation order; returns the largest
    rotation (degrees) that had to be dropped to fit a joint's rotation channels (0.0 when none).

    The MOTION block is converted and formatted by the Rust core (in parallel, the GIL released): rotations
    become intrinsic Euler angles in each joint's channel order, and every number is printed in the shortest
    form that reads back as the same float (so ``read_bvh`` gives back the same positions, offsets and frame
    time exactly, and rotations within rounding, ≲ 1e-12°).

    Joints with fewer than three rotation channels: a rotation the channels can represent is written exactly
    (e.g. ``Xrotation Zrotation`` with the second angle beyond ±90°). One they cannot represent exactly — a
    warped or slerped rotation between two representable ones leaves the two-axis manifold by about
    Δα·Δβ/8 (radians) for the steps Δα, Δβ between the bracketing frames — is replaced by the nearest
    representable rotation (closed form, exact nearest in geodesic angle) if that is within
    `rotation_tolerance` degrees; this is what lets a warp of such a skeleton be written (the CLI's
    ``align --out`` included). Beyond it :class:`stylewarp.InvalidInputError` names the joint, the first such
    frame and the distance. The default, ``stylewarp._core.DEFAULT_ROTATION_TOLERANCE_DEG`` = 5°: warps of the
    60 real Bandai Namco style pairs cut to two-channel joints needed at most 2.07° (90th percentile 0.32°),
    while a visible rotation about a missing axis (data meant for another layout) is still refused. Pass
    ``rotation_tolerance=0`` to refuse any projection beyond rounding (1e-9°). The return value says how much
    was dropped. Translations are never projected: a joint component without a position channel must equal
    its OFFSET (to 1e-9 relative).

    Joints are written depth-first (the order ``read_bvh`` gives back; a motion read from a file is already
    in it); End Sites keep their order whenever it fits the depth-first layout (always for a motion read from
    a file; otherwise each stays with its joint); the header is written without recursion, so any nesting
    depth the reader accepts is written. The file is written atomically: into a temporary file in the same folder that
    then replaces `path`, so a failure never leaves a truncated file nor destroys the previous one.

    Raises :class:`stylewarp.InvalidInputError` for what the BVH format or the channel layout cannot hold
    (a joint name that would not read back, no frames, no channels at all, a rotation or translation beyond
    the tolerances), ``IsADirectoryError`` if `path` is a directory, ``FileNotFoundError`` if its folder does
    not exist.
    """
    if not isinstance(motion, Motion):
        raise InvalidInputError(f"write_bvh writes a stylewarp.Motion; got {type(motion).__name__}")
    try:
        tolerance = float(rotation_tolerance)
    except (TypeError, ValueError):
        tolerance = float("nan")
    if not tolerance >= 0:
        raise InvalidInputError(f"rotation_tolerance must be zero or positive degrees; got {rotation_tolerance!r}")
    target = check_output_path(path)
    header, order = _hierarchy(motion)
    n_frames = len(motion)
    source = _source_block(motion, order)
    if source is not None:  # a take read from a file, unchanged: its own numbers
        body, residual = source, 0.0
    else:
        body, residual = format_motion_block(
            motion.quaternions, motion.positions, motion.offsets, order, motion.joint_names,
            [list(c) for c in motion.channels], max(tolerance, _ROUNDING_DEG), DEFAULT_POSITION_TOLERANCE,
        )
    header += f"MOTION\nFrames: {n_frames}\nFrame Time: {_number(motion.frame_time)}\n"
    write_atomically(target, (header.encode("utf-8"), body))
    return residual
