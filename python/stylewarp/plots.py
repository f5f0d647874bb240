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
from typing import Any

import numpy as np

from stylewarp._core import InvalidInputError
from stylewarp.kinematics import joint_positions

__all__ = ["plot_alignment", "plot_poses", "plot_tempo"]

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

        from stylewarp._atomic import write_atomically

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
    basis) on the reference timeline. Right: the Euclidean distance matrix between the reference's and the
    other take's coordinates with the warping path drawn over it.
    """
    r = result.reference_coords.shape[1]
    if not 0 <= component < r:
        raise InvalidInputError(f"component={component} is outside the basis's {r} eigenpostures (0..{r - 1})")
    ref_t = _seconds(len(result.reference_coords), result.reference.frame_time)
    other_t = _seconds(len(result.other_coords), result.other.frame_time)
    warped = result.warped_coords

    fig = _figure(11.0, 4.8)
    grid = fig.add_gridspec(2, 2, width_ratios=(1.6, 1.0))
    before = fig.add_subplot(grid[0, 0])
    after = fig.add_subplot(grid[1, 0], sharex=before, sharey=before)
    matrix = fig.add_subplot(grid[:, 1])
    label = f"eigenposture {component + 1}"
    before.plot(ref_t, result.reference_coords[:, component], color=_COLORS["reference"], label="reference")
    before.plot(other_t, result.other_coords[:, component], color=_COLORS["original"], label="original take")
    before.set_title("before alignment")
    after.plot(ref_t, result.reference_coords[:, component], color=_COLORS["reference"], label="reference")
    after.plot(ref_t, warped[:, component], color=_COLORS["warped"], label="warped take")
    after.set_title(f"after alignment ({result.method.name}, longest run {result.longest_run})")
    after.set_xlabel("time (s)")
    for ax in (before, after):
        ax.set_ylabel(label)
        ax.legend(loc="best", fontsize="small")
        ax.grid(alpha=0.3)

    diff = result.reference_coords[:, None, :] - result.other_coords[None, :, :]
    distances = np.sqrt(np.sum(diff * diff, axis=-1))
    image = matrix.imshow(distances, origin="lower", aspect="auto", cmap="viridis", interpolation="nearest")
    matrix.plot(result.path[:, 1], result.path[:, 0], color="white", linewidth=1.5, label="warping path")
    matrix.set_xlabel("original take frame")
    matrix.set_ylabel("reference frame")
    matrix.set_title("path over the distance matrix")
    matrix.legend(loc="upper left", fontsize="small")
    fig.colorbar(image, ax=matrix, label="pose distance")
    return _finish(fig, path)


def _lateral_axis(positions: np.ndarray, roots: np.ndarray, groups: Any) -> np.ndarray:
    """The horizontal unit vector (x, z) along which the body is widest (shoulders, arms): the front view's
    horizontal axis, pointing to the body's left so that its right side is drawn on the viewer's left, as seen
    from the front. Assumes the BVH convention of a Y-up world."""
    horizontal = (positions - positions[:, roots[:1]])[..., [0, 2]]
    flat = horizontal.reshape(-1, 2)
    _, _, vt = np.linalg.svd(flat - flat.mean(axis=0), full_matrices=False)
    axis = vt[0]
    groups = np.asarray(groups)
    left, right = groups == "left_hand", groups == "right_hand"
    if left.any() and right.any():
        u = horizontal @ axis
        if u[:, left].mean() < u[:, right].mean():
            axis = -axis
    return axis


def plot_poses(result: Any, path: str | os.PathLike[str] | None = None, n_poses: int = 6) -> Any:
    """Fig. 4 of the paper for a :class:`stylewarp.MotionAlignment`: ``n_poses`` stick figures at equal time
    steps for the reference, the original take (equal steps of its own duration) and the warped take (the
    reference's time steps), front view, each pose centred on its root."""
    if int(n_poses) < 1:
        raise InvalidInputError(f"n_poses={n_poses} must be at least 1")
    n_poses = int(n_poses)
    rows = [("reference", result.reference), ("original", result.other), ("warped", result.warped)]
    parents = [int(p) for p in result.reference.parents]
    roots = np.flatnonzero(np.asarray(parents) == -1)
    drawn = []
    for name, motion in rows:
        positions = joint_positions(motion)
        frames = np.linspace(0, len(positions) - 1, n_poses).round().astype(int)
        drawn.append((name, motion, positions, frames))
    axis = _lateral_axis(drawn[0][2], roots, result.basis.groups_)
    # Centre horizontally on the hips-level joint under the root (the root itself may sit on the floor).
    centre = 1 if len(parents) > 1 and parents[1] == roots[0] else roots[0]

    fig = _figure(1.05 * n_poses + 0.5, 6.0)
    axes = fig.subplots(3, n_poses, squeeze=False, sharex=True, sharey=True)
    for row, (name, motion, positions, frames) in enumerate(drawn):
        p = [int(q) for q in motion.parents]
        for col, frame in enumerate(frames):
            ax = axes[row, col]
            pose = positions[frame]
            u = pose[:, [0, 2]] @ axis
            u = u - u[centre]
            v = pose[:, 1]
            for j, parent in enumerate(p):
                if parent >= 0:
                    ax.plot([u[parent], u[j]], [v[parent], v[j]], color=_COLORS[name], linewidth=2)
            ax.plot(u, v, "o", color=_COLORS[name], markersize=2)
            ax.set_aspect("equal")
            ax.set_xticks([])
            ax.set_yticks([])
            ax.set_title(f"{frame * float(motion.frame_time):.2f} s", fontsize="small")
        axes[row, 0].set_ylabel(name)
    return _finish(fig, path)


def plot_tempo(comparison: Any, path: str | os.PathLike[str] | None = None) -> Any:
    """Tempo curves of a :class:`stylewarp.StyleComparison`: for each take, the seconds of the take per second
    of the reference along the alignment, over the reference's time (1 = the reference's tempo)."""
    fig = _figure(8.0, 3.8)
    ax = fig.add_subplot(1, 1, 1)
    ref_t = _seconds(int(comparison.reference.quaternions.shape[0]), comparison.reference.frame_time)
    for name, result in comparison.alignments.items():
        ax.plot(ref_t, result.tempo, label=f"{name} (×{result.duration_ratio:.2f})")
    ax.axhline(1.0, color="black", linewidth=0.8, linestyle="--")
    ax.set_xlabel(f"time of the reference {comparison.reference_name} (s)")
    ax.set_ylabel("take seconds per reference second")
    ax.set_title(f"Tempo against the reference ({comparison.method.name})")
    ax.grid(alpha=0.3)
    ax.legend(loc="best", fontsize="small")
    return _finish(fig, path)
