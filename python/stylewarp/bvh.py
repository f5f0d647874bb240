"""BVH reading and writing.

Rotation channels in any order are intrinsic Euler angles in degrees (a ``Zrotation Xrotation Yrotation``
joint is ``Rotation.from_euler("ZXY", angles, degrees=True)``); position channels may sit on any joint and
any subset of axes; End Sites are kept; tabs, CRLF and odd whitespace are accepted. The hierarchy is parsed
in Python, the MOTION block by the Rust core in parallel (``_core.parse_number_table``). Malformed files raise
:class:`stylewarp.MalformedFileError` (a ValueError) naming the file, the line and the problem.
"""

from __future__ import annotations

import io
import os
from collections import defaultdict

import numpy as np
from scipy.spatial.transform import Rotation

from stylewarp._core import MalformedFileError, StylewarpError, intrinsic_euler_to_quaternions, parse_number_table
from stylewarp._files import check_input_file
from stylewarp.motion import POSITION_CHANNELS, ROTATION_CHANNELS, Motion

_CHANNEL_NAMES = {name.lower(): name for name in POSITION_CHANNELS + ROTATION_CHANNELS}
#: Largest deviation (degrees, or length units) tolerated on a component the file has no channel for.
_WRITE_TOLERANCE = 1e-6


class _Node:
    """A ROOT/JOINT or End Site while the hierarchy is parsed."""

    __slots__ = ("name", "line", "parent", "offset", "channels", "is_end_site")

    def __init__(self, name: str, line: int, parent: int, is_end_site: bool):
        self.name, self.line, self.parent, self.is_end_site = name, line, parent, is_end_site
        self.offset: list[float] | None = None
        self.channels: tuple[str, ...] | None = None


#: The most frames a BVH file may declare (``Frames:``); larger counts are refused before anything is read.
MAX_FRAMES = 100_000_000


def read_bvh(path: str | os.PathLike) -> Motion:
    """Reads a BVH file into a :class:`Motion` (FileNotFoundError if missing, InvalidInputError for a
    directory, MalformedFileError if bad)."""
    check_input_file(path, "BVH file")
    with open(path, "rb") as handle:
        raw = handle.read()
    try:
        text = raw.decode("utf-8")
    except UnicodeDecodeError:
        text = raw.decode("latin-1")
    try:
        return parse_bvh(text)
    except StylewarpError as err:  # the Motion's own checks (e.g. duplicate joint names) are file errors here
        raise MalformedFileError(f"{os.fspath(path)}: {err}") from None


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
            if keyword == "ROOT" and stack:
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
    if not seen_hierarchy:
        raise _fail(max(line_no, 1), "empty file: no HIERARCHY section")
    if motion_line is None:
        raise _fail(line_no, "no MOTION section (truncated file?)")
    if stack or pending is not None:
        open_node = nodes[stack[-1] if stack else pending]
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

    n_frames, frame_time, data_start, position = _motion_header(text, position, line_no)
    channels = [nodes[k].channels for k in joints]
    n_channels = sum(len(c) for c in channels)
    table = parse_number_table(text[position:], data_start, n_frames, n_channels)
    offsets = np.array([nodes[k].offset for k in joints])
    parents = np.array([-1 if nodes[k].parent < 0 else index_of[nodes[k].parent] for k in joints])
    end_sites = [(index_of[node.parent], node.offset) for node in nodes if node.is_end_site]
    quaternions, positions = _channels_to_pose(table, channels, offsets)
    names = [nodes[k].name for k in joints]
    if len(set(names)) != len(names):
        raise _fail(motion_line, f"joint names must be unique: {names}")
    return Motion(names, parents, offsets, quaternions, positions, channels, end_sites, frame_time)


def _motion_header(text: str, position: int, line_no: int) -> tuple[int, float, int, int]:
    """Parses ``Frames:`` and ``Frame Time:``; returns them, the next line number and text position."""
    found: dict[str, tuple[list[str], int]] = {}
    while len(found) < 2:
        if position >= len(text):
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
    if frame_time <= 0:
        raise _fail(time_line, f"'Frame Time:' must be positive; got {frame_time}")
    return n_frames, frame_time, line_no + 1, position


def _rotation_columns(
    channels: list[tuple[str, ...]],
) -> tuple[dict[str, list[tuple[int, list[int]]]], list[int]]:
    """Per rotation order, (joint, table columns of its rotation channels); and each joint's first column."""
    by_order: dict[str, list[tuple[int, list[int]]]] = defaultdict(list)
    starts = []
    column = 0
    for j, joint_channels in enumerate(channels):
        starts.append(column)
        cols = [column + k for k, c in enumerate(joint_channels) if c in ROTATION_CHANNELS]
        order = "".join(joint_channels[k - column][0] for k in cols)
        by_order[order].append((j, cols))
        column += len(joint_channels)
    return by_order, starts


def _channels_to_pose(
    table: np.ndarray, channels: list[tuple[str, ...]], offsets: np.ndarray
) -> tuple[np.ndarray, np.ndarray]:
    """Quaternions ``(n, J, 4)`` and translations ``(n, J, 3)`` from the MOTION table."""
    n_frames, n_joints = table.shape[0], len(channels)
    quaternions = np.zeros((n_frames, n_joints, 4))
    quaternions[..., 3] = 1.0
    positions = np.broadcast_to(offsets, (n_frames, n_joints, 3)).copy()
    by_order, starts = _rotation_columns(channels)
    for order, members in by_order.items():
        if not order:
            continue
        joints = [j for j, _ in members]
        angles = table[:, [c for _, cols in members for c in cols]].reshape(n_frames, len(joints), len(order))
        q = intrinsic_euler_to_quaternions(np.ascontiguousarray(angles.reshape(-1, len(order))), order)
        quaternions[:, joints] = q.reshape(n_frames, len(joints), 4)
    for j, joint_channels in enumerate(channels):
        for k, name in enumerate(joint_channels):
            if name in POSITION_CHANNELS:
                positions[:, j, POSITION_CHANNELS.index(name)] = table[:, starts[j] + k]
    return quaternions, positions


def _euler_angles(q: np.ndarray, order: str, names: list[str]) -> np.ndarray:
    """``(n, k, len(order))`` intrinsic Euler angles in degrees of ``(n, k, 4)`` quaternions."""
    n, k, _ = q.shape
    rot = Rotation.from_quat(q.reshape(-1, 4))
    missing = "".join(a for a in "XYZ" if a not in order)
    angles = rot.as_euler(order + missing, degrees=True)
    if not missing:
        return angles.reshape(n, k, 3)
    extra = np.abs(angles[:, len(order):]).max(axis=0) if angles.size else np.zeros(0)
    if np.any(extra > _WRITE_TOLERANCE):
        raise ValueError(
            f"joints {names} have only the rotation channel(s) {order} but rotate about {missing} too: "
            "they cannot be written without losing rotation"
        )
    return angles[:, : len(order)].reshape(n, k, len(order))


def write_bvh(motion: Motion, path: str | os.PathLike) -> None:
    """Writes `motion` as a BVH file, each joint with its own channels and rotation order.

    Raises ValueError if a rotation or translation the channel layout cannot hold would be lost (e.g. a joint
    with no rotation channels that does not stay at the identity).
    """
    names = motion.joint_names
    channels = list(motion.channels)
    n_frames = len(motion)
    by_order, starts = _rotation_columns(channels)
    table = np.zeros((n_frames, sum(len(c) for c in channels)))
    for order, members in by_order.items():
        joints = [j for j, _ in members]
        if not order:
            angle = Rotation.from_quat(motion.quaternions[:, joints].reshape(-1, 4)).magnitude()
            if angle.size and angle.max() > np.radians(_WRITE_TOLERANCE):
                bad = [names[j] for j in joints]
                raise ValueError(f"joints {bad} have no rotation channels but are rotated")
            continue
        angles = _euler_angles(motion.quaternions[:, joints], order, [names[j] for j in joints])
        for m, (_, cols) in enumerate(members):
            table[:, cols] = angles[:, m]
    for j, joint_channels in enumerate(channels):
        for axis, name in enumerate(POSITION_CHANNELS):
            values = motion.positions[:, j, axis]
            if name in joint_channels:
                table[:, starts[j] + joint_channels.index(name)] = values
            elif np.abs(values - motion.offsets[j, axis]).max() > _WRITE_TOLERANCE:
                raise ValueError(f"joint {names[j]!r} moves along {name[0]} but has no {name} channel")

    children: dict[int, list[int]] = defaultdict(list)
    for j, p in enumerate(motion.parents):
        children[int(p)].append(j)
    sites: dict[int, list[np.ndarray]] = defaultdict(list)
    for parent, offset in motion.end_sites:
        sites[parent].append(offset)
    out = io.StringIO()
    out.write("HIERARCHY\n")

    def fmt(values) -> str:
        return " ".join(f"{v:.10g}" for v in values)

    def write_joint(j: int, depth: int) -> None:
        pad = "\t" * depth
        out.write(f"{pad}{'ROOT' if motion.parents[j] < 0 else 'JOINT'} {names[j]}\n{pad}{{\n")
        out.write(f"{pad}\tOFFSET {fmt(motion.offsets[j])}\n")
        out.write(f"{pad}\tCHANNELS {len(channels[j])}{''.join(' ' + c for c in channels[j])}\n")
        for child in children[j]:
            write_joint(child, depth + 1)
        for offset in sites[j]:
            out.write(f"{pad}\tEnd Site\n{pad}\t{{\n{pad}\t\tOFFSET {fmt(offset)}\n{pad}\t}}\n")
        out.write(f"{pad}}}\n")

    for root in children[-1]:
        write_joint(root, 0)
    out.write(f"MOTION\nFrames: {n_frames}\nFrame Time: {motion.frame_time:.10g}\n")
    np.savetxt(out, table, fmt="%.10g", delimiter=" ")
    with open(path, "w", newline="\n") as handle:
        handle.write(out.getvalue())
