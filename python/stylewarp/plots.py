"""Figures of alignments and comparisons (matplotlib, the ``plot`` extra, imported only when a plot is drawn).

* :func:`plot_alignment` — the paper's Fig. 3: the first eigenposture coordinate over time of the reference,
  the original take and the warped take, and the warping path over the distance matrix between the two takes'
  coordinates.
* :func:`plot_poses` — the paper's Fig. 4: stick figures at equal time steps for the reference, the original
  take and the warped take (forward kinematics, :mod:`stylewarp.kinematics`), seen from the front.
* :func:`plot_tempo` — the tempo curves of a :class:`stylewarp.StyleComparison`.

Each returns a :class:`matplotlib.figure.Figure` built without pyplot (no global state, no window) and writes
it with the Agg renderer when ``path`` is given (the format follows the file's extension).
"""

from __future__ import annotations

import io
import os
import re
import warnings
from collections.abc import Sequence
from typing import Any

import numpy as np

from stylewarp._atomic import write_atomically
from stylewarp._core import InvalidInputError
from stylewarp.kinematics import joint_positions, parents_first
from stylewarp.skeleton import analyse_skeleton

__all__ = [
    "body_roots",
    "facing_axes",
    "front_view",
    "plot_alignment",
    "plot_poses",
    "plot_tempo",
    "pose_problem",
    "skeleton_bones",
]

_COLORS = {"reference": "black", "original": "tab:blue", "warped": "tab:orange"}


def _figure(width: float, height: float) -> Any:
    from matplotlib.figure import Figure

    return Figure(figsize=(width, height), layout="constrained")


def figure_format(path: str | os.PathLike[str]) -> str:
    """The image format of a figure path, from its extension (``"png"``, ``"svg"``, ``"pdf"``, ...).

    Raises:
        InvalidInputError: no extension, or one matplotlib cannot write (the message lists those it can).
    """
    from matplotlib.backends.backend_agg import FigureCanvasAgg

    supported = FigureCanvasAgg.get_supported_filetypes()
    suffix = os.path.splitext(os.fspath(path))[1].lower().lstrip(".")
    if suffix not in supported:
        problem = f"cannot write a figure as {suffix!r}" if suffix else "a figure needs an extension for its format"
        raise InvalidInputError(f"{os.fspath(path)}: {problem}; use one of {', '.join(sorted(supported))}")
    return suffix


def _finish(fig: Any, path: str | os.PathLike[str] | None) -> Any:
    if path is not None:
        from matplotlib.backends.backend_agg import FigureCanvasAgg

        image_format = figure_format(path)
        FigureCanvasAgg(fig)
        buffer = io.BytesIO()
        fig.savefig(buffer, format=image_format, dpi=120)
        write_atomically(path, [buffer.getvalue()])
    return fig


def _seconds(n_frames: int, frame_time: float) -> np.ndarray:
    return np.arange(n_frames) * float(frame_time)


def plot_alignment(result: Any, path: str | os.PathLike[str] | None = None, component: int = 0) -> Any:
    """Fig. 3 of the paper for a :class:`stylewarp.MotionAlignment`.

    Left, top: eigenposture coordinate ``component`` of the reference and of the original take, each on its
    own time axis. Left, bottom: the reference and the warped take (the warped motion projected into the same
    basis) on the reference timeline (an axis of its own, spanning the reference's duration). Right: the
    Euclidean distance matrix between the reference's and the other take's coordinates with the warping path
    drawn over it. The title names both takes (``MotionAlignment.names``) and the method.
    """
    r = result.reference_coords.shape[1]
    if not 0 <= component < r:
        raise InvalidInputError(f"component={component} is outside the basis's {r} eigenpostures (0..{r - 1})")
    ref_t = _seconds(len(result.reference_coords), result.reference.frame_time)
    other_t = _seconds(len(result.other_coords), result.other.frame_time)
    warped = result.warped_coords

    ref_name, other_name = _names(result)
    fig = _figure(11.0, 5.1)
    _title(fig, f"Fig. 3: {other_name} aligned to {ref_name} ({_method_text(result.method)})", 11.0)
    grid = fig.add_gridspec(2, 2, width_ratios=(1.6, 1.0))
    before = fig.add_subplot(grid[0, 0])
    after = fig.add_subplot(grid[1, 0], sharey=before)  # on the reference's timeline, not the take's
    matrix = fig.add_subplot(grid[:, 1])
    label = f"eigenposture {component + 1}"
    before.plot(ref_t, result.reference_coords[:, component], color=_COLORS["reference"], label=_text(ref_name))
    before.plot(other_t, result.other_coords[:, component], color=_COLORS["original"], label=_text(other_name))
    before.set_title("before alignment")
    after.plot(ref_t, result.reference_coords[:, component], color=_COLORS["reference"], label=_text(ref_name))
    after.plot(ref_t, warped[:, component], color=_COLORS["warped"], label=_text(f"{other_name} warped"))
    after.set_title(f"after alignment (longest run {result.longest_run})")
    before.set_xlabel("time of each take (s)")
    after.set_xlabel(_text(f"time of the reference {ref_name} (s)"))
    for ax in (before, after):
        ax.set_ylabel(label)
        ax.legend(loc="best", fontsize="small")
        ax.grid(alpha=0.3)

    diff = result.reference_coords[:, None, :] - result.other_coords[None, :, :]
    distances = np.sqrt(np.sum(diff * diff, axis=-1))
    image = matrix.imshow(distances, origin="lower", aspect="auto", cmap="viridis", interpolation="nearest")
    matrix.plot(result.path[:, 1], result.path[:, 0], color="white", linewidth=1.5, label="warping path")
    matrix.set_xlabel(_text(f"frame of {other_name}"))
    matrix.set_ylabel(_text(f"frame of {ref_name}"))
    matrix.set_title("path over the distance matrix")
    matrix.legend(loc="upper left", fontsize="small")
    fig.colorbar(image, ax=matrix, label="pose distance")
    return _finish(fig, path)


def _text(text: object) -> str:
    """``text`` for a matplotlib label: a ``$`` in a take's name is a dollar sign, not the start of maths."""
    return str(text).replace("$", r"\$")


def _wrap(text: str, width: int) -> str:
    """``text`` broken into lines of at most about ``width`` characters, at spaces or after the ``_`` and ``-``
    of take names (a name with neither is broken anywhere)."""
    lines: list[str] = []
    for paragraph in text.split("\n"):
        line = ""
        for piece in re.findall(r"[^\s_-]*[_-]+|[^\s_-]+|\s+", paragraph):
            while len(piece) > width:  # a piece longer than a line
                if line.strip():
                    lines.append(line.rstrip())
                lines.append(piece[:width])
                line, piece = "", piece[width:]
            if len(line) + len(piece.rstrip()) > width and line.strip():
                lines.append(line.rstrip())
                line = piece.lstrip()
            else:
                line += piece
        lines.append(line.rstrip())
    return "\n".join(lines)


def _title(fig: Any, text: str, width_inches: float) -> None:
    """A figure title, wrapped to the figure's width (at the ``medium`` font size, about 13 characters an
    inch)."""
    fig.suptitle(_text(_wrap(text, max(30, int(width_inches * 13)))), fontsize="medium")


def _names(result: Any) -> tuple[str, str]:
    """The names of an alignment's two takes (``MotionAlignment.names``; generic words when it has none)."""
    names = getattr(result, "names", None)
    return (str(names[0]), str(names[1])) if names else ("reference", "other take")


def _method_text(method: Any) -> str:
    """A method as a figure's title names it: its name and the parameters set away from their defaults
    (``"velocity"``, ``"dtw (max_run=2)"``); reports give every parameter."""
    defaults = type(method)().to_dict()
    changed = [f"{k}={v}" for k, v in method.to_dict().items() if k != "method" and defaults.get(k) != v]
    return method.name + (f" ({', '.join(changed)})" if changed else "")


def body_roots(parents: Sequence[int]) -> list[int]:
    """The joints the body hangs from, one per root of the skeleton: from each root down while a joint has
    exactly one child. A fixed root node above the moving hips (``joint_Root`` at the origin in the Bandai
    Namco takes, a reference node in many exports) is passed over, so its bone to the hips is not a bone of
    the body; for a plain chain (no joint with two children) the root itself."""
    parents = [int(p) for p in parents]
    children: list[list[int]] = [[] for _ in parents]
    for j, p in enumerate(parents):
        if p >= 0:
            children[p].append(j)
    out = []
    for root in (j for j, p in enumerate(parents) if p < 0):
        joint = root
        while len(children[joint]) == 1:
            joint = children[joint][0]
        out.append(joint if children[joint] else root)
    return out


def skeleton_bones(parents: Sequence[int]) -> list[tuple[int, int]]:
    """``[(parent, child)]``: the bones Fig. 4 draws, every joint-to-parent link below the
    :func:`body_roots` (so none from a fixed root node to the hips), parents before children."""
    parents = [int(p) for p in parents]
    drawn = set(body_roots(parents))
    bones = []
    for j in parents_first(tuple(parents)):
        if parents[j] in drawn:
            drawn.add(j)
            bones.append((parents[j], j))
    return bones


def _sided_joints(joint_names: Sequence[str], parents: Sequence[int]) -> dict[str, tuple[list[int], list[int]]]:
    """``{"hips": (left, right), "shoulders": (left, right)}``: the joints of each side at the hips (thigh
    joints) and at the shoulders (clavicle and upper-arm joints), from their names."""

    with warnings.catch_warnings():  # a joint whose name says nothing is reported by the basis, not here
        warnings.simplefilter("ignore")
        analysis = analyse_skeleton(joint_names, parents)
    def joints(side: str, segments: tuple[str, ...]) -> list[int]:
        return [j for j, (s, seg) in enumerate(zip(analysis.sides, analysis.segments)) if s == side and seg in segments]

    return {
        part: (joints("left", segments), joints("right", segments))
        for part, segments in (("hips", ("thigh",)), ("shoulders", ("clavicle", "upper_arm")))
    }


def _widest_axis(positions: np.ndarray) -> np.ndarray:
    """The horizontal unit vector ``(x, z)`` along which a take's poses are widest about each frame's centroid
    (the first principal axis; its sign is left to the caller)."""
    horizontal = positions[..., [0, 2]] - positions[..., [0, 2]].mean(axis=1, keepdims=True)
    flat = horizontal.reshape(-1, 2)
    if not np.any(flat):
        return np.array([1.0, 0.0])
    _, _, vt = np.linalg.svd(flat, full_matrices=False)
    return np.asarray(vt[0])


def _lateral_axis(positions: np.ndarray, groups: Any) -> np.ndarray:
    """The horizontal unit vector (x, z) along which one take's body is widest about each frame's centroid
    (so that a walk's trajectory does not count), pointing to the body's left hand (``groups``: the
    substructure of every joint): the viewer's fallback when the shoulders say nothing."""
    axis = _widest_axis(positions)
    groups = np.asarray(groups)
    left, right = groups == "left_hand", groups == "right_hand"
    if left.any() and right.any():
        u = positions[..., [0, 2]] @ axis
        if u[:, left].mean() < u[:, right].mean():
            axis = -axis
    return axis


def facing_axes(positions: np.ndarray, joint_names: Sequence[str], parents: Sequence[int]) -> np.ndarray:
    """``(n, 2)``: for every frame the horizontal unit vector ``(x, z)`` from the body's right to its left,
    the horizontal axis of a view from the front. BVH worlds are Y-up, so the vertical axis is Y and the
    facing direction is horizontal: this axis is the mean of the right-to-left directions of the hips (thigh
    joints) and of the shoulders (clavicle and upper-arm joints), each made horizontal and of unit length, so
    that neither a twist of the torso nor a swinging limb turns the view. A frame where neither says anything
    (no sided joints, or all of them on one spot, as in an AMASS take's zero offsets) takes the axis along
    which the take is widest."""
    positions = np.asarray(positions, dtype=np.float64)
    scale = max(float(np.ptp(positions)), 1e-300)
    lateral = np.zeros((positions.shape[0], 2))
    for left, right in _sided_joints(joint_names, parents).values():
        if left and right:
            d = positions[:, left][..., [0, 2]].mean(axis=1) - positions[:, right][..., [0, 2]].mean(axis=1)
            norm = np.hypot(d[:, 0], d[:, 1])[:, None]
            lateral += np.where(norm > 1e-6 * scale, d / np.maximum(norm, 1e-300), 0.0)
    norm = np.hypot(lateral[:, 0], lateral[:, 1])[:, None]
    known = norm[:, 0] > 1e-6
    out = np.where(known[:, None], lateral / np.maximum(norm, 1e-300), 0.0)
    if not known.all():
        axis = _widest_axis(positions)
        if known.any() and float(np.mean(out[known] @ axis)) < 0:
            axis = -axis
        out[~known] = axis
    return out


def front_view(motion: Any, frames: Sequence[int] | np.ndarray) -> tuple[list[tuple[int, int]], np.ndarray]:
    """The geometry of Fig. 4 for some frames of a :class:`stylewarp.Motion`: ``(bones, uv)``, the bones drawn
    (:func:`skeleton_bones`) and ``(len(frames), J, 2)`` front-view coordinates of every joint: ``u`` along
    the frame's :func:`facing_axes` (the body's left to the viewer's right, as seen from the front), centred
    on the body root (the hips), and ``v`` the height (Y, the BVH up axis) above the world's origin, so that
    the poses of a take share one floor."""
    frames = np.asarray(frames, dtype=np.int64)
    positions = joint_positions(motion)
    if frames.size and (frames.min() < 0 or frames.max() >= len(positions)):
        raise InvalidInputError(f"frames must lie in 0..{len(positions) - 1}; got {frames.min()}..{frames.max()}")
    parents = [int(p) for p in motion.parents]
    axes = facing_axes(positions, motion.joint_names, parents)[frames]
    chosen = positions[frames]
    u = np.einsum("fjk,fk->fj", chosen[..., [0, 2]], axes)
    u -= u[:, body_roots(parents)[0]][:, None]
    return skeleton_bones(parents), np.stack([u, chosen[..., 1]], axis=-1)


def pose_problem(motion: Any) -> str | None:
    """Why Fig. 4 cannot draw a :class:`stylewarp.Motion`, or ``None`` when it can: a skeleton whose bones have
    no length (every joint of a frame on one spot, as in an AMASS take, whose offsets are zeros without the
    SMPL body model) has no pose to show."""
    children = [child for _, child in skeleton_bones(motion.parents)]
    # the local translations of the bones' children (their offsets, or position channels): the bone lengths
    if np.abs(np.asarray(motion.positions, dtype=np.float64)[:, children]).max(initial=0.0) == 0.0:
        return "its bones have no length (all its joints on one spot, as in an AMASS take read without the SMPL " \
            "body model), so it has no pose to draw"
    return None


def plot_poses(result: Any, path: str | os.PathLike[str] | None = None, n_poses: int = 6) -> Any:
    """Fig. 4 of the paper for a :class:`stylewarp.MotionAlignment`: ``n_poses`` stick figures at equal time
    steps for the reference, the original take (equal steps of its own duration) and the warped take (the
    reference's time steps), each pose seen from its own front (:func:`front_view`: the bones below the hips,
    the body's right side drawn lighter), on equal axes shared by every pose and a floor line. The title names
    both takes and the method."""
    if int(n_poses) < 1:
        raise InvalidInputError(f"n_poses={n_poses} must be at least 1")
    n_poses = int(n_poses)
    ref_name, other_name = _names(result)
    for name, motion in ((ref_name, result.reference), (other_name, result.other)):
        problem = pose_problem(motion)
        if problem:
            raise InvalidInputError(f"Fig. 4 cannot draw {name}: {problem}")
    rows = [
        (f"reference\n{ref_name}", "reference", result.reference),
        (f"original\n{other_name}", "original", result.other),
        (f"warped\n{other_name}", "warped", result.warped),
    ]
    right_side = {
        j for part in _sided_joints(result.reference.joint_names, result.reference.parents).values() for j in part[1]
    }
    drawn = []
    for label, kind, motion in rows:
        frames = np.linspace(0, len(motion) - 1, n_poses).round().astype(int)
        bones, uv = front_view(motion, frames)
        drawn.append((label, kind, motion, frames, bones, uv))
    used = sorted({j for *_, bones, _ in drawn for bone in bones for j in bone})
    every = np.concatenate([uv[:, used] for *_, uv in drawn]).reshape(-1, 2)
    half_width = max(float(np.abs(every[:, 0]).max()), 1e-9) * 1.08
    low, high = float(every[:, 1].min()), float(every[:, 1].max())
    pad = 0.04 * max(high - low, 1e-9)
    low, high = low - pad, high + pad
    cell_height = 2.1
    cell_width = min(max(cell_height * 2 * half_width / (high - low), 0.95), 2.6)

    width = cell_width * n_poses + 1.4
    fig = _figure(width, 3 * cell_height + 0.9)
    _title(fig, f"Fig. 4: {other_name} aligned to {ref_name}, poses at equal time steps "
           f"({_method_text(result.method)})", width)
    axes = fig.subplots(3, n_poses, squeeze=False, sharex=True, sharey=True)
    for row, (label, kind, motion, frames, bones, uv) in enumerate(drawn):
        for col, frame in enumerate(frames):
            ax = axes[row, col]
            ax.axhline(low + pad, color="0.8", linewidth=0.8, zorder=0)
            for parent, child in bones:
                side = child in right_side
                ax.plot(
                    uv[col, [parent, child], 0],
                    uv[col, [parent, child], 1],
                    color=_COLORS[kind],
                    alpha=0.45 if side else 1.0,
                    linewidth=2,
                    solid_capstyle="round",
                )
            ax.set_aspect("equal")
            ax.set_xlim(-half_width, half_width)
            ax.set_ylim(low, high)
            ax.set_xticks([])
            ax.set_yticks([])
            ax.set_title(f"{frame * float(motion.frame_time):.2f} s", fontsize="small")
        kind_line, name = label.split("\n", 1)
        axes[row, 0].set_ylabel(_text(f"{kind_line}\n{_wrap(name, 26)}"), fontsize="x-small")
    return _finish(fig, path)


#: The lowest tempo the tempo figure shows (its log axis needs a floor: a take that holds still has tempo 0).
TEMPO_FLOOR = 1 / 64

#: Up to this many takes the tempo legend stays inside the axes; beyond, it goes to the right of them.
LEGEND_INSIDE = 20


def _tempo_colors(n: int) -> list[Any]:
    """``n`` colors a reader can tell apart in a legend: matplotlib's ``tab10`` up to 10, ``tab20`` up to 20,
    then evenly spaced samples of ``turbo``."""
    from matplotlib import colormaps

    if n <= 10:
        return [colormaps["tab10"](k) for k in range(n)]
    if n <= 20:
        return [colormaps["tab20"](k) for k in range(n)]
    return [colormaps["turbo"](x) for x in np.linspace(0.03, 0.97, n)]


def plot_tempo(comparison: Any, path: str | os.PathLike[str] | None = None) -> Any:
    """Tempo curves of a :class:`stylewarp.StyleComparison`: for each take, the seconds of the take per second
    of the reference along the alignment, over the reference's time (1 = the reference's tempo), on a log
    scale (powers of two; tempos below :data:`TEMPO_FLOOR` are drawn at the floor).

    The title names the reference and the method. Up to :data:`LEGEND_INSIDE` takes the legend stays inside
    the axes, in up to three columns above the curves (the vertical range grows to make room for it, and the
    figure grows with the number of rows); beyond that it goes outside the axes, to their right, in as many
    columns as it needs. Every take has a color of its own (:func:`_tempo_colors`)."""
    items = list(comparison.alignments.items())
    n = len(items)
    labels = [_text(f"{name} (×{result.duration_ratio:.2f})") for name, result in items]
    longest = max((len(label) for label in labels), default=10)
    label_width = 0.062 * longest + 0.55  # inches at x-small, with the handle
    inside = n <= LEGEND_INSIDE
    ncols = (1 if n <= 6 else 2 if n <= 12 else 3) if inside else max(1, -(-n // 40))
    legend_rows = -(-n // ncols)
    if inside:
        width, height = max(8.0, ncols * label_width + 1.2), 3.8 + 0.16 * legend_rows
    else:
        width, height = 8.0 + ncols * label_width, max(4.5, 0.14 * legend_rows + 1.0)
    fig = _figure(width, height)
    ax = fig.add_subplot(1, 1, 1)
    ref_t = _seconds(int(comparison.reference.quaternions.shape[0]), comparison.reference.frame_time)
    lowest, highest = 1.0, 1.0
    for (_, result), label, color in zip(items, labels, _tempo_colors(n)):
        ax.plot(ref_t, result.tempo, label=label, color=color, linewidth=1.3)
        lowest, highest = min(lowest, float(np.min(result.tempo))), max(highest, float(np.max(result.tempo)))
    ax.axhline(1.0, color="black", linewidth=0.8, linestyle="--")
    ax.set_xlabel(_text(f"time of the reference {comparison.reference_name} (s)"))
    ax.set_ylabel("take seconds per reference second")
    _title(
        fig,
        f"Tempo of {n} take{'' if n == 1 else 's'} against {comparison.reference_name} "
        f"({_method_text(comparison.method)})",
        width,
    )
    ax.grid(alpha=0.3, which="both")
    # A tempo is a ratio: on a log scale twice as slow and twice as fast lie at one distance from 1.
    ax.set_yscale("log", nonpositive="clip")
    low, high = np.log2(max(lowest, TEMPO_FLOOR)), np.log2(max(highest, TEMPO_FLOOR))
    pad = 0.05 * max(high - low, 0.5)
    low, high = low - pad, high + pad
    ticks = 2.0 ** np.arange(np.floor(low), np.ceil(high) + 1)
    ax.set_yticks(ticks, [f"{t:g}" if t >= 1 else f"1/{1 / t:g}" for t in ticks])
    ax.minorticks_off()
    ax.set_ylim(2.0**low, 2.0**high)
    if not n:
        return _finish(fig, path)
    if not inside:
        fig.legend(loc="outside right upper", ncols=ncols, fontsize="xx-small", frameon=False)
        return _finish(fig, path)
    legend = ax.legend(loc="upper left", ncols=ncols, fontsize="x-small", framealpha=0.9)
    # Room for the legend above the curves: measure it on the laid-out figure, then extend the y range so that
    # the curves stay below it.
    from matplotlib.backends.backend_agg import FigureCanvasAgg

    FigureCanvasAgg(fig)
    fig.draw_without_rendering()
    renderer = fig.canvas.get_renderer()
    share = legend.get_window_extent(renderer).height / ax.get_window_extent(renderer).height
    ax.set_ylim(2.0**low, 2.0 ** (low + (high - low) / max(1.0 - share - 0.05, 0.2)))
    return _finish(fig, path)
