"""BVH reading and writing.

Rotation channels in any order are intrinsic Euler angles in degrees (a ``Zrotation Xrotation Yrotation``
joint is ``Rotation.from_euler("ZXY", angles, degrees=True)``); position channels may sit on any joint and
any subset of axes; End Sites are kept; tabs, CRLF and odd whitespace are accepted. The file is read once as
bytes; a plain-ASCII header is parsed by the Rust core together with the MOTION block in one call
(``_core.read_bvh_fast``); any other header (non-ASCII names, or a malformed file, whose error message the Python
parser words) is parsed in Python from its decoded head, and the MOTION block is handed to the Rust core without
a copy, which parses the numbers and converts the channels to quaternions and translations in parallel
(``_core.read_motion_block``). Malformed files raise
:class:`stylewarp.MalformedFileError` (a ValueError) naming the file, the line and the problem. Writing
(:func:`write_bvh`) is the inverse: the header in Python, the MOTION block converted and formatted in Rust
(``_core.format_motion_block``), written atomically.
"""

from __future__ import annotations

import os
import re
import weakref
from collections import defaultdict
from typing import Any

import numpy as np

from stylewarp._atomic import check_output_path, write_atomically
from stylewarp._core import (
    DEFAULT_POSITION_TOLERANCE,
    DEFAULT_ROTATION_TOLERANCE_DEG,
    InvalidInputError,
    MalformedFileError,
    StylewarpError,
    format_motion_block,
    read_bvh_fast,
    read_motion_block,
    reformat_number_table,
)
from stylewarp._files import check_input_file
from stylewarp.motion import POSITION_CHANNELS, ROTATION_CHANNELS, UNIT_TO_ROUNDING, Motion

_CHANNEL_NAMES = {name.lower(): name for name in POSITION_CHANNELS + ROTATION_CHANNELS}
#: Rotation residual (degrees) that is rounding, not projection: a representable rotation is never refused.
_ROUNDING_DEG = 1e-9


class _Node:
    """A ROOT/JOINT or End Site while the hierarchy is parsed."""

    __slots__ = ("name", "line", "parent", "offset", "channels", "is_end_site")

    def __init__(self, name: str, line: int, parent: int, is_end_site: bool):
        self.name, self.line, self.parent, self.is_end_site = name, line, parent, is_end_site
        self.offset: list[float] | None = None
        self.channels: tuple[str, ...] | None = None


#: The most frames a BVH file may declare (``Frames:``); larger counts are refused before anything is read.
MAX_FRAMES = 100_000_000
#: The range of ``Frame Time:`` (seconds) a BVH file may hold: 1 µs (1 MHz) to 10 s (0.1 fps). Beyond it the
#: value is a typo or a unit error, and resampling such a take to a reference's rate would be absurd.
FRAME_TIME_RANGE = (1e-6, 10.0)
#: The most joint-frames (frames × joints) a BVH file may hold: a Motion keeps 7 float64 per joint and frame, so
#: this bounds its arrays at about 1.1 GB. Larger files are refused before anything is allocated.
MAX_JOINT_FRAMES = 20_000_000


def read_bvh(path: str | os.PathLike) -> Motion:
    """Reads a BVH file into a :class:`Motion` (FileNotFoundError if missing, InvalidInputError for a
    directory, MalformedFileError if bad)."""
    check_input_file(path, "BVH file")
    with open(path, "rb") as handle:
        raw = handle.read()
    try:
        motion = _parse_bvh_bytes(raw)
    except StylewarpError as err:  # the Motion's own checks (e.g. duplicate joint names) are file errors here
        raise MalformedFileError(f"{os.fspath(path)}: {err}") from None
    _remember_source(motion, raw[len(_BOM) :] if raw.startswith(_BOM) else raw)
    return motion


# ------------------------------------------------------------------------------ the numbers a take was read from
#: ``id(motion.quaternions)`` → (weak references to the Motion's quaternion and position arrays, its channels,
#: the file's bytes, the MOTION data's byte offset and first line). A Motion read from a file and written
#: unchanged prints the file's own numbers again (shortest round trip) instead of angles recomputed from its
#: quaternions, which may differ in the last digits: writing is then idempotent, write(read(write(m))) is
#: write(m) byte for byte. The entry (and the bytes) go with the Motion's arrays.
_SOURCES: dict[int, tuple[Any, Any, Any, Any, bytes, int, int]] = {}

#: What may stand around ``MOTION`` on its line: spaces and tabs before it, spaces, tabs and a ``\r`` after it.
_MOTION_SUFFIX = re.compile(rb"[ \t]*\r?")


def _motion_lines(raw: bytes) -> list[int]:
    """The end (the position of its ``\n``, or the end of the data) of every line of `raw` that holds only the
    word ``MOTION`` (the lines ``(?m)^[ \t]*MOTION[ \t]*\r?$`` matches), found by searching for the word
    rather than by trying the pattern at every line."""
    ends = []
    at = raw.find(b"MOTION")
    while at >= 0:
        start = raw.rfind(b"\n", 0, at) + 1
        end = raw.find(b"\n", at)
        end = len(raw) if end < 0 else end
        if not raw[start:at].strip(b" \t") and _MOTION_SUFFIX.fullmatch(raw, at + 6, end):
            ends.append(end)
        at = raw.find(b"MOTION", at + 1)
    return ends



def _data_start(raw: bytes) -> tuple[int, int] | None:
    """Byte offset and 1-based line number of the first MOTION data line of a file that was read, or
    ``None`` when it cannot be told for sure."""
    found = _motion_lines(raw)
    if len(found) != 1:
        return None
    position = raw.find(b"\n", found[0])
    if position < 0:
        return None
    position += 1
    seen: set[str] = set()
    while len(seen) < 2:
        end = raw.find(b"\n", position)
        line = raw[position : len(raw) if end < 0 else end].strip().lower()
        if line.startswith(b"frame time:"):
            seen.add("time")
        elif line.startswith(b"frames:"):
            seen.add("frames")
        elif line:
            return None
        if end < 0:
            return None
        position = end + 1
    return position, raw.count(b"\n", 0, position) + 1


def _remember_source(motion: Motion, raw: bytes) -> None:
    start = _data_start(raw)
    if start is None:
        return
    key = id(motion.quaternions)

    def forget(_: Any, key: int = key) -> None:
        _SOURCES.pop(key, None)

    try:
        _SOURCES[key] = (
            weakref.ref(motion.quaternions, forget), weakref.ref(motion.positions), weakref.ref(motion.offsets),
            motion.channels, raw, *start,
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


#: The UTF-8 byte order mark some editors put at the start of a text file.
_BOM = b"\xef\xbb\xbf"

#: Bytes of a file decoded at first to parse its header; a longer header is decoded in ever larger heads.
_HEAD_BYTES = 1 << 16


class _NeedMore(Exception):
    """The head of the file given to the header parser ends before the MOTION data does."""


def _parse_bvh_bytes(raw: bytes) -> Motion:
    """Parses a BVH file's bytes: in one Rust call when its header is plain ASCII and well formed
    (``_core.read_bvh_fast``, which accepts exactly what :func:`_parse` accepts there, with the same values);
    otherwise — a non-ASCII header, any malformed part — with :func:`_parse`, which gives the result or the
    error message. A UTF-8 byte order mark at the start is skipped."""
    if raw.startswith(_BOM):
        raw = raw[len(_BOM) :]
    fast = read_bvh_fast(raw)
    if fast is not None:
        names, parents, offsets, channels, end_sites, frame_time, quaternions, positions, deviation = fast
        layout = tuple(tuple(c) for c in channels)
        if deviation <= UNIT_TO_ROUNDING:  # see the end of _parse
            return Motion._trusted(
                tuple(names), parents, offsets, quaternions, positions, layout, tuple(end_sites), frame_time
            )
        return Motion(names, parents, offsets, quaternions, positions, layout, end_sites, frame_time)
    return _parse_head(raw)


def _parse_head(raw: bytes) -> Motion:
    """Parses a BVH file's bytes: the header from a decoded head of the file (UTF-8, else Latin-1), the MOTION
    data lines straight from `raw` (no copy of the numbers is made in Python)."""
    size = _HEAD_BYTES
    while True:
        # The head ends at a line break, so that every line the header parser sees is whole.
        end = len(raw) if size >= len(raw) else raw.rfind(b"\n", 0, size) + 1
        head = raw[:end]
        try:
            text, encoding = head.decode("utf-8"), "utf-8"
        except UnicodeDecodeError:
            text, encoding = head.decode("latin-1"), "latin-1"
        try:
            return _parse(text, end == len(raw), raw, encoding)
        except _NeedMore:
            size *= 4


def _fail(line: int, problem: str) -> MalformedFileError:
    return MalformedFileError(f"line {line}: {problem}")


def _floats(tokens: list[str], count: int, line: int, what: str) -> list[float]:
    if len(tokens) != count:
        raise _fail(line, f"{what} needs {count} numbers; got {len(tokens)}")
    try:
        values = [float(t) for t in tokens]
    except ValueError:
        raise _fail(line, f"{what} holds a value that is not a number: {' '.join(tokens)}") from None
    if not all(np.isfinite(values)):
        raise _fail(line, f"{what} holds a non-finite value: {' '.join(tokens)}")
    return values


def parse_bvh(text: str) -> Motion:
    """Parses the text of a BVH file (see :func:`read_bvh`); errors name the line but not the file."""
    return _parse(text[1:] if text.startswith("\ufeff") else text, True, None, "utf-8")


def _parse(text: str, complete: bool, data: bytes | None, encoding: str) -> Motion:
    """Parses a BVH file whose head (whole lines) is `text`, the whole file if `complete` (else _NeedMore is
    raised when the header runs past it); the MOTION data lines are read from `data`, the file's bytes, whose
    head is `text` in `encoding`, or from `text` when `data` is None."""
    nodes: list[_Node] = []
    stack: list[int] = []  # indices into nodes of the open blocks
    pending: int | None = None  # a ROOT/JOINT/End Site waiting for its "{"
    position = 0
    line_no = 0
    seen_hierarchy = False
    motion_line = None
    while position < len(text):
        end = text.find("\n", position)
        end = len(text) if end < 0 else end
        line_no += 1
        tokens = text[position:end].split()
        position = end + 1
        if not tokens:
            continue
        keyword = tokens[0]
        if not seen_hierarchy:
            if keyword.upper() != "HIERARCHY":
                raise _fail(line_no, f"a BVH file starts with HIERARCHY; found {keyword!r}")
            seen_hierarchy = True
            continue
        if keyword == "MOTION":
            motion_line = line_no
            break
        if pending is not None and keyword != "{":
            raise _fail(line_no, f"expected '{{' to open {nodes[pending].name!r}; found {keyword!r}")
        top = nodes[stack[-1]] if stack else None
        if keyword in ("ROOT", "JOINT"):
            if keyword == "ROOT" and top is not None:
                raise _fail(line_no, f"ROOT inside {top.name!r}: is a '}}' missing?")
            if keyword == "JOINT" and (top is None or top.is_end_site):
                raise _fail(line_no, "JOINT outside a ROOT or JOINT block")
            opens = tokens[-1] == "{"
            name = " ".join(tokens[1:-1] if opens else tokens[1:])
            if not name:
                raise _fail(line_no, f"{keyword} without a name")
            nodes.append(_Node(name, line_no, stack[-1] if stack else -1, False))
            pending = len(nodes) - 1
            if opens:
                stack.append(pending)
                pending = None
        elif keyword == "End":
            if len(tokens) < 2 or tokens[1] != "Site" or top is None or top.is_end_site:
                raise _fail(line_no, "'End Site' must follow the name End and sit inside a JOINT block")
            nodes.append(_Node("End Site", line_no, stack[-1], True))
            pending = len(nodes) - 1
            if tokens[-1] == "{":
                stack.append(pending)
                pending = None
        elif keyword == "{":
            if pending is None:
                raise _fail(line_no, "'{' without a ROOT, JOINT or End Site before it")
            stack.append(pending)
            pending = None
        elif keyword == "}":
            if not stack:
                raise _fail(line_no, "unbalanced braces: '}' closes nothing")
            stack.pop()
        elif keyword == "OFFSET":
            if top is None:
                raise _fail(line_no, "OFFSET outside a joint")
            top.offset = _floats(tokens[1:], 3, line_no, "OFFSET")
        elif keyword == "CHANNELS":
            if top is None or top.is_end_site:
                raise _fail(line_no, "CHANNELS outside a ROOT or JOINT block")
            try:
                count = int(tokens[1])
            except (IndexError, ValueError):
                raise _fail(line_no, "CHANNELS needs a channel count") from None
            names = tokens[2:]
            if len(names) != count:
                raise _fail(line_no, f"CHANNELS announces {count} channels but names {len(names)}")
            unknown = [n for n in names if n.lower() not in _CHANNEL_NAMES]
            if unknown:
                known = sorted(_CHANNEL_NAMES.values())
                raise _fail(line_no, f"unknown channel name(s) {unknown}; known: {known}")
            channels = tuple(_CHANNEL_NAMES[n.lower()] for n in names)
            if len(set(channels)) != len(channels):
                raise _fail(line_no, f"repeated channel in {names}")
            top.channels = channels
        else:
            raise _fail(line_no, f"unknown keyword {keyword!r} in the HIERARCHY section")
    if motion_line is None and not complete:
        raise _NeedMore
    if not seen_hierarchy:
        raise _fail(max(line_no, 1), "empty file: no HIERARCHY section")
    if motion_line is None:
        raise _fail(line_no, "no MOTION section (truncated file?)")
    if stack or pending is not None:
        open_node = nodes[stack[-1]] if stack else nodes[pending if pending is not None else 0]
        problem = f"unbalanced braces: {open_node.name!r} (line {open_node.line}) is never closed"
        raise _fail(motion_line, problem)
    joints = [k for k, node in enumerate(nodes) if not node.is_end_site]
    if not joints:
        raise _fail(motion_line, "the HIERARCHY section defines no joints")
    index_of = {k: j for j, k in enumerate(joints)}
    for node in nodes:
        if node.offset is None:
            raise _fail(node.line, f"{node.name!r} has no OFFSET")
        if not node.is_end_site and node.channels is None:
            raise _fail(node.line, f"joint {node.name!r} has no CHANNELS line")

    n_frames, frame_time, data_start, position = _motion_header(text, position, line_no, complete)
    if n_frames * len(joints) > MAX_JOINT_FRAMES:
        raise _fail(
            motion_line,
            f"{n_frames} frames × {len(joints)} joints exceed the limit of {MAX_JOINT_FRAMES} joint-frames a BVH "
            "file may hold (about 1.1 GB of rotations and translations); split the take",
        )
    layout = [nodes[k].channels or () for k in joints]  # every joint has its CHANNELS (checked above)
    offsets = np.array([nodes[k].offset for k in joints])
    if data is None:
        data, start = text[position:].encode("utf-8", "surrogatepass"), 0
    else:  # the data lines start after `position` characters of the head, or at the end of a file without them
        start = len(text[:position].encode(encoding)) if position <= len(text) else len(data)
    quaternions, positions, deviation = read_motion_block(
        data, start, data_start, n_frames, [list(c) for c in layout], offsets
    )
    parents = np.array([-1 if nodes[k].parent < 0 else index_of[nodes[k].parent] for k in joints])
    end_sites = [(index_of[node.parent], np.asarray(node.offset)) for node in nodes if node.is_end_site]
    names = [nodes[k].name for k in joints]
    if len(set(names)) != len(names):
        raise _fail(motion_line, f"joint names must be unique: {names}")
    if deviation <= UNIT_TO_ROUNDING:  # products of unit rotations: the norm check would change nothing
        # Every rule of a Motion was checked above (names, tree, offsets, channels, frame time) or by the Rust
        # reader (finite numbers), so the arrays are kept as they are.
        return Motion._trusted(
            tuple(names), parents, offsets, quaternions, positions, tuple(layout), tuple(end_sites), frame_time
        )
    return Motion(names, parents, offsets, quaternions, positions, layout, end_sites, frame_time)


def _motion_header(text: str, position: int, line_no: int, complete: bool) -> tuple[int, float, int, int]:
    """Parses ``Frames:`` and ``Frame Time:``; returns them, the next line number and text position (_NeedMore
    when `text` is not `complete` and ends before them)."""
    found: dict[str, tuple[list[str], int]] = {}
    while len(found) < 2:
        if position >= len(text):
            if not complete:
                raise _NeedMore
            missing = "Frames" if "frames" not in found else "Frame Time"
            raise _fail(line_no, f"the MOTION section has no '{missing}:' line (truncated file?)")
        end = text.find("\n", position)
        end = len(text) if end < 0 else end
        line_no += 1
        tokens = text[position:end].replace(":", ": ").split()
        position = end + 1
        if not tokens:
            continue
        if tokens[0].lower() == "frames:" and "frames" not in found:
            found["frames"] = (tokens[1:], line_no)
        elif len(tokens) >= 2 and tokens[0].lower() == "frame" and tokens[1].lower() == "time:":
            found["time"] = (tokens[2:], line_no)
        else:
            expected = "'Frames: N' and 'Frame Time: T' after MOTION"
            raise _fail(line_no, f"expected {expected}; found {tokens[0]!r}")
    (frames_tokens, frames_line), (time_tokens, time_line) = found["frames"], found["time"]
    if len(frames_tokens) != 1 or not (frames_tokens[0].isascii() and frames_tokens[0].isdigit()):
        shown = " ".join(frames_tokens)
        shown = shown if len(shown) <= 40 else shown[:37] + "..."
        raise _fail(frames_line, f"'Frames:' needs a whole number; got {shown!r}")
    if len(frames_tokens[0].lstrip("0")) > len(str(MAX_FRAMES)) or int(frames_tokens[0]) > MAX_FRAMES:
        raise _fail(frames_line, f"'Frames:' is above the limit of {MAX_FRAMES} frames a BVH file may hold")
    n_frames = int(frames_tokens[0])
    if n_frames == 0:
        raise _fail(frames_line, "the file holds no frames (Frames: 0)")
    (frame_time,) = _floats(time_tokens, 1, time_line, "'Frame Time:'")
    low, high = FRAME_TIME_RANGE
    if not low <= frame_time <= high:
        raise _fail(
            time_line,
            f"'Frame Time:' must be between {low:g} and {high:g} seconds per frame ({1 / high:g} to "
            f"{1 / low:g} fps); got {frame_time:g}",
        )
    return n_frames, frame_time, line_no + 1, position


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
