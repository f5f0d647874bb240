"""The figures as a researcher would put them in a paper: Fig. 4's geometry (the bones drawn, the front view,
proportions), the titles, the tempo legend, and report.md's embedded figures and escaped names.

The geometry is tested on the functions that compute it (stylewarp.plots.front_view and friends), not on
pixels; the layout on the laid-out matplotlib objects (window extents)."""

from __future__ import annotations

import importlib.resources
import io
import re
import warnings
from pathlib import Path

import numpy as np
import pytest
from scipy.spatial.transform import Rotation

import stylewarp
from stylewarp.motion import Motion

pytest.importorskip("matplotlib", reason="the figures need the plot extra (pip install 'stylewarp[plot]')")

from stylewarp.cli import main  # noqa: E402
from stylewarp.plots import (  # noqa: E402  (after the importorskip)
    LEGEND_INSIDE,
    body_roots,
    facing_axes,
    front_view,
    plot_alignment,
    plot_poses,
    plot_tempo,
    pose_problem,
    skeleton_bones,
)
from stylewarp.results import markdown_text  # noqa: E402

DATA = Path(__file__).parent / "data"
PACKAGE_DATA = importlib.resources.files("stylewarp") / "data"
WALK, WALK_HAPPY = DATA / "dataset-1_walk_normal_001.bvh", DATA / "dataset-1_walk_happy_002.bvh"
WAVE = DATA / "bandai" / "dataset-2_wave-right-hand_normal_001.bvh"
WAVE_EXHAUSTED = DATA / "bandai" / "dataset-2_wave-right-hand_exhausted_001.bvh"
BYE = str(PACKAGE_DATA / "dataset-1_bye_normal_001.bvh")
BYE_TAKES = [str(PACKAGE_DATA / f"dataset-1_bye_{style}_001.bvh") for style in ("angry", "old", "tired")]
SHARED = Path(__file__).resolve().parents[1].parent / "shared" / "mocap" / "bandai"
if not SHARED.is_dir():
    SHARED = Path("/work/shared/mocap/bandai")
DANCE = SHARED / "dataset-1_dance-short_normal_001.bvh"


def quiet_align(reference: object, other: object, **kwargs: object) -> stylewarp.MotionAlignment:
    with warnings.catch_warnings():
        warnings.simplefilter("ignore", stylewarp.AlignmentWarning)
        return stylewarp.align(reference, other, **kwargs)


def sided(motion: Motion, *names: str) -> list[int]:
    return [list(motion.joint_names).index(name) for name in names]


# --------------------------------------------------------------------------------------------- the bones
def test_bones_hang_from_the_hips_not_from_the_fixed_root():
    motion = stylewarp.read_bvh(WALK)
    names = list(motion.joint_names)
    assert names[0] == "joint_Root" and names[1] == "Hips"
    positions = stylewarp.kinematics.joint_positions(motion)
    assert np.ptp(positions[:, 0], axis=0).max() == 0  # the root node stays at the origin ...
    assert np.ptp(positions[:, 1, [0, 2]], axis=0).max() > 100  # ... while the hips walk away (cm)
    bones = skeleton_bones(motion.parents)
    assert body_roots(motion.parents) == [1]
    assert all(0 not in bone for bone in bones)
    # every joint below the hips is drawn once, as the child of its own parent
    assert sorted(child for _, child in bones) == list(range(2, len(names)))
    assert all(parent == motion.parents[child] for parent, child in bones)


@pytest.mark.parametrize(
    "parents, roots, bones",
    [
        ([-1, 0, 1, 1], [1], [(1, 2), (1, 3)]),  # a fixed node above a branching pelvis
        ([-1, 0, 0, 1], [0], [(0, 1), (0, 2), (1, 3)]),  # the root branches: it is the pelvis
        ([-1, 0, 1], [0], [(0, 1), (1, 2)]),  # a plain chain keeps all its bones
        ([-1, 0, 0, -1, 3, 3], [0, 3], [(0, 1), (0, 2), (3, 4), (3, 5)]),  # two skeletons
    ],
)
def test_body_roots_and_bones_of_small_trees(parents, roots, bones):
    assert body_roots(parents) == roots
    assert sorted(skeleton_bones(parents)) == bones


# ------------------------------------------------------------------------------------------ the front view
def frames_of(motion: Motion, n: int = 6) -> np.ndarray:
    return np.linspace(0, len(motion) - 1, n).round().astype(int)


@pytest.mark.parametrize("path", [WALK, WALK_HAPPY, WAVE, WAVE_EXHAUSTED, Path(BYE)])
def test_front_view_shows_the_body_from_the_front_and_upright(path):
    motion = stylewarp.read_bvh(path)
    bones, uv = front_view(motion, frames_of(motion))
    drawn = sorted({j for bone in bones for j in bone})
    # the body's left on the viewer's right (seen from the front, not the back), at hips and shoulders
    for left, right in (("UpperLeg_L", "UpperLeg_R"), ("UpperArm_L", "UpperArm_R")):
        k_left, k_right = sided(motion, left, right)
        assert np.all(uv[:, k_left, 0] > uv[:, k_right, 0])
    # centred on the hips; the head above the hips above the feet (Y is up)
    hips, head, foot = sided(motion, "Hips", "Head", "Foot_L")
    np.testing.assert_allclose(uv[:, hips, 0], 0.0, atol=1e-9)
    assert np.all(uv[:, head, 1] > uv[:, hips, 1]) and np.all(uv[:, hips, 1] > uv[:, foot, 1])
    # a front view of a person: narrower than tall, never a strip many times wider than the body is high
    width = np.ptp(uv[:, drawn, 0], axis=1)
    height = np.ptp(uv[:, drawn, 1], axis=1)
    assert np.all(width < 0.9 * height) and np.all(width > 0.1 * height)


def rotated_about_y(motion: Motion, degrees: float) -> Motion:
    """The take with its whole body turned about the world's vertical axis through the origin (the root
    node's rotation pre-multiplied)."""
    q = motion.quaternions.copy()
    q[:, 0] = (Rotation.from_euler("y", degrees, degrees=True) * Rotation.from_quat(q[:, 0])).as_quat()
    return Motion(motion.joint_names, motion.parents, motion.offsets, q, motion.positions, motion.channels,
                  motion.end_sites, motion.frame_time)


@pytest.mark.parametrize("degrees", [90.0, 180.0, -37.0])
def test_the_view_follows_the_body_not_the_world_axes(degrees):
    motion = stylewarp.read_bvh(WALK)
    frames = frames_of(motion)
    turned = rotated_about_y(motion, degrees)
    world = stylewarp.kinematics.joint_positions(turned)[frames, 1]
    assert np.abs(world - stylewarp.kinematics.joint_positions(motion)[frames, 1]).max() > 10  # it did turn
    np.testing.assert_allclose(front_view(turned, frames)[1], front_view(motion, frames)[1], atol=1e-6)


def test_facing_comes_from_the_hips_and_shoulders_and_falls_back_without_sides():
    motion = stylewarp.read_bvh(WAVE)
    positions = stylewarp.kinematics.joint_positions(motion)
    axes = facing_axes(positions, motion.joint_names, motion.parents)
    np.testing.assert_allclose(np.hypot(axes[:, 0], axes[:, 1]), 1.0)
    left, right = sided(motion, "UpperLeg_L", "UpperLeg_R")
    hips = positions[:, left, [0, 2]] - positions[:, right, [0, 2]]
    hips /= np.linalg.norm(hips, axis=1, keepdims=True)
    assert np.all(np.sum(axes * hips, axis=1) > np.cos(np.radians(30)))  # close to the hips' own axis
    # no side in any name: the axis along which the take is widest, still a unit vector
    anonymous = [f"j{k}" for k in range(motion.n_joints)]
    with warnings.catch_warnings():
        warnings.simplefilter("ignore")
        fallback = facing_axes(positions, anonymous, motion.parents)
    np.testing.assert_allclose(np.hypot(fallback[:, 0], fallback[:, 1]), 1.0)
    assert np.ptp(fallback, axis=0).max() == 0  # one axis for the whole take


@pytest.mark.skipif(not DANCE.exists(), reason="the shared mocap takes are not on this machine")
def test_the_dance_is_seen_from_the_front_while_it_turns():
    motion = stylewarp.read_bvh(DANCE)
    frames = frames_of(motion, 24)
    _, uv = front_view(motion, frames)
    for left, right in (("UpperLeg_L", "UpperLeg_R"), ("Shoulder_L", "Shoulder_R")):
        k_left, k_right = sided(motion, left, right)
        assert np.all(uv[:, k_left, 0] > uv[:, k_right, 0])


def test_front_view_refuses_frames_outside_the_take():
    motion = stylewarp.read_bvh(WALK)
    with pytest.raises(ValueError, match="frames must lie in 0..194"):
        front_view(motion, [0, 195])


# ------------------------------------------------------------------------------------------------ Fig. 4
def test_fig4_of_a_walk_is_readable_and_titled():
    result = quiet_align(WALK, WALK_HAPPY)
    fig = plot_poses(result, n_poses=6)
    width, height = fig.get_size_inches()
    assert height >= 6.0
    axes = fig.axes
    assert len(axes) == 18
    for ax in axes:
        (x0, x1), (y0, y1) = ax.get_xlim(), ax.get_ylim()
        assert ax.get_aspect() == 1.0  # equal axes: a centimetre is a centimetre both ways
        assert 0.25 < (x1 - x0) / (y1 - y0) < 1.2  # the panel is a person's shape, not a strip
        # no line reaches the origin of the world (where the fixed root node sits) unless a joint is there
        for line in ax.get_lines()[1:]:  # [0] is the floor
            assert np.ptp(line.get_xdata()) <= x1 - x0
    title = fig._suptitle.get_text().replace("\n", "")
    assert "dataset-1_walk_happy_002" in title and "dataset-1_walk_normal_001" in title and "velocity" in title
    labels = [ax.get_ylabel() for ax in axes if ax.get_ylabel()]
    assert [label.split("\n")[0] for label in labels] == ["reference", "original", "warped"]
    # the bones drawn in a panel are the figure's bones, none from the root node
    n_bones = len(skeleton_bones(result.reference.parents))
    assert all(len(ax.get_lines()) == 1 + n_bones for ax in axes)


def test_titles_name_the_takes_and_the_method_even_with_odd_names(tmp_path):
    result = quiet_align(BYE, BYE_TAKES[2], method=stylewarp.Dtw(max_run=2))
    result.names = ("ref $x$", "a_*b*|c $")  # a "$" would start maths and an unmatched one would not draw
    for plot in (plot_alignment, plot_poses):
        fig = plot(result, tmp_path / f"{plot.__name__}.png")
        title = fig._suptitle.get_text().replace("\n", "")
        assert "ref \\$x\\$" in title and "a_*b*|c \\$" in title and "dtw (max_run=2)" in title
        assert (tmp_path / f"{plot.__name__}.png").read_bytes()[:4] == b"\x89PNG"


# -------------------------------------------------------------------------------------------- tempo legend
def comparison_of(n: int) -> stylewarp.StyleComparison:
    takes = {f"dataset-1_bye_{k:02d}_{Path(BYE_TAKES[k % 3]).stem}": BYE_TAKES[k % 3] for k in range(n)}
    with warnings.catch_warnings():
        warnings.simplefilter("ignore", stylewarp.AlignmentWarning)
        return stylewarp.compare_styles(BYE, takes, method="dtw")


def extent(artist, renderer):
    return artist.get_window_extent(renderer)


def laid_out(fig):
    """The renderer of the figure as it is saved (Agg, laid out)."""
    from matplotlib.backends.backend_agg import FigureCanvasAgg

    canvas = FigureCanvasAgg(fig)
    fig.savefig(io.BytesIO(), format="png")
    return canvas.get_renderer()


@pytest.mark.parametrize("n", [1, 7, LEGEND_INSIDE])
def test_tempo_legend_stays_inside_the_axes_above_the_curves(n):
    comparison = comparison_of(n)
    fig = plot_tempo(comparison)
    renderer = laid_out(fig)
    (ax,) = fig.axes
    legend, box = extent(ax.get_legend(), renderer), extent(ax, renderer)
    assert box.x0 <= legend.x0 and legend.x1 <= box.x1 and box.y0 <= legend.y0 and legend.y1 <= box.y1
    assert len(ax.get_legend().get_texts()) == n
    for line in ax.get_lines()[:n]:  # the tempo curves (the dashed line at 1 comes last)
        points = ax.transData.transform(np.column_stack([line.get_xdata(), line.get_ydata()]))
        inside = (points[:, 0] > legend.x0) & (points[:, 0] < legend.x1) & (points[:, 1] > legend.y0)
        assert not inside.any(), "a curve runs under the legend"
    colors = {tuple(line.get_color()) for line in ax.get_lines()[:n]}
    assert len(colors) == n  # every take its own color
    title = fig._suptitle.get_text().replace("\n", "")
    assert comparison.reference_name in title and "dtw" in title


def test_tempo_legend_leaves_the_axes_beyond_twenty_takes():
    fig = plot_tempo(comparison_of(LEGEND_INSIDE + 1))
    renderer = laid_out(fig)
    (ax,) = fig.axes
    assert ax.get_legend() is None and len(fig.legends) == 1
    legend, box = extent(fig.legends[0], renderer), extent(ax, renderer)
    assert legend.x0 >= box.x1  # to the right of the axes, not over the curves
    figure = fig.bbox
    assert legend.x1 <= figure.x1 + 1 and legend.y0 >= figure.y0 - 1  # and still on the figure
    assert len(fig.legends[0].get_texts()) == LEGEND_INSIDE + 1


# ---------------------------------------------------------------------------------------------- report.md
def unescape(cell: str) -> str:
    return re.sub(r"\\(.)", r"\1", cell.strip())


def cells(row: str) -> list[str]:
    """A Markdown table row split at its unescaped pipes (GFM)."""
    return re.split(r"(?<!\\)\|", row.strip())[1:-1]


def test_markdown_text_escapes_everything_a_table_or_heading_could_read_as_markup():
    for name in ("a_*b*|c", "[x](y)", "`tick`", "<b>&amp;</b>", "#1 $5 ~ok~ \\", "plain-name.001"):
        escaped = markdown_text(name)
        assert unescape(escaped) == name
        assert not re.search(r"(?<!\\)[|*_`\[\]<>&$~]", escaped)
    assert markdown_text("two\nlines") == "two lines"


def test_report_md_keeps_tables_whole_and_embeds_its_figures():
    comparison = comparison_of(2)
    names = list(comparison.alignments)
    odd = {"a_*b*|c": comparison.alignments[names[0]], "plain": comparison.alignments[names[1]]}
    renamed = stylewarp.StyleComparison(comparison.reference, "ref|erence_*1*", comparison.basis, odd,
                                        comparison.method)
    figures = {"a_*b*|c": [("Fig. 3 of a_*b*|c", "a_b_c_fig3.png"), ("Fig. 4", "sub dir/a (1).png")]}
    text = renamed.to_markdown(tempo_figure="tempo.png", take_figures=figures)
    lines = text.splitlines()
    assert lines[0] == "# Style comparison against ref\\|erence\\_\\*1\\*"
    tables = [k for k, line in enumerate(lines) if line.startswith("| take |")]
    assert len(tables) == 2
    for start in tables:
        width = len(cells(lines[start]))
        rows = lines[start + 2 : start + 4]
        assert [len(cells(row)) for row in rows] == [width, width]
        assert [unescape(cells(row)[0]) for row in rows] == ["a_*b*|c", "plain"]
    images = re.findall(r"!\[(.*?)\]\((.*?)\)", text)
    assert images == [
        ("Tempo curves of every take", "tempo.png"),
        ("Fig. 3 of a\\_\\*b\\*\\|c", "a_b_c_fig3.png"),
        ("Fig. 4", "sub%20dir/a%20%281%29.png"),
    ]
    assert "### a\\_\\*b\\*\\|c" in lines
    with pytest.raises(ValueError, match="not in the comparison"):
        renamed.to_markdown(take_figures={"nobody": [("x", "x.png")]})


def test_fig4_refuses_a_skeleton_without_bone_lengths_and_compare_leaves_it_out(tmp_path, capsys):
    walk = stylewarp.read_bvh(WALK)
    flat = Motion.from_arrays(walk.quaternions, walk.joint_names, walk.parents)  # offsets: zeros, as AMASS
    assert pose_problem(walk) is None and "no length" in pose_problem(flat)
    result = quiet_align(flat, flat)
    with pytest.raises(ValueError, match="Fig. 4 cannot draw reference: its bones have no length"):
        plot_poses(result)
    plot_alignment(result)  # Fig. 3 does not need bone lengths
    path = tmp_path / "flat.bvh"
    stylewarp.write_bvh(flat, path)
    assert main(["compare", str(path), str(path), "--out-dir", str(tmp_path / "out")]) == 0
    out = capsys.readouterr().out
    assert "left out" in out and "Fig. 4 of flat cannot be drawn" in out
    assert not (tmp_path / "out" / "flat_poses.png").exists() and (tmp_path / "out" / "flat_fig3.png").exists()
    assert "poses" not in (tmp_path / "out" / "report.md").read_text()
