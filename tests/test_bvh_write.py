"""BVH writing (Rust MOTION block, iterative header, atomic output), checked against independent references:
scipy's rotations, the reader, and naive parses of the written text."""

from __future__ import annotations

import os
import subprocess
import sys
import textwrap
from pathlib import Path

import numpy as np
import pytest
from hypothesis import HealthCheck, given, settings
from hypothesis import strategies as st
from scipy.optimize import minimize
from scipy.spatial.transform import Rotation

import stylewarp
from stylewarp import InvalidInputError, Motion
from stylewarp._core import DEFAULT_ROTATION_TOLERANCE_DEG, quaternions_to_intrinsic_euler
from stylewarp.bvh import parse_bvh

SHARED = Path(__file__).resolve().parents[1].parent / "shared" / "mocap"
if not SHARED.is_dir():
    SHARED = Path("/work/shared/mocap")
BANDAI = sorted((SHARED / "bandai").glob("*.bvh"))
CORPUS = sorted((SHARED / "bandai-corpus").glob("*.bvh"))[::10]
PACKAGE_DATA = sorted((Path(stylewarp.__file__).parent / "data").glob("*.bvh"))
POSITIONS = ("Xposition", "Yposition", "Zposition")
ROTATIONS = ("Xrotation", "Yrotation", "Zrotation")


def rotation_error_deg(a: np.ndarray, b: np.ndarray) -> float:
    """Largest angle in degrees between two quaternion arrays (scipy; sign-blind)."""
    if a.size == 0:
        return 0.0
    relative = Rotation.from_quat(a.reshape(-1, 4)).inv() * Rotation.from_quat(b.reshape(-1, 4))
    return float(np.degrees(relative.magnitude().max()))


def naive_parse(text: str) -> tuple[list[list[str]], np.ndarray]:
    """Channel names per joint and the MOTION numbers, parsed line by line with float() (test reference)."""
    lines = text.splitlines()
    channels = [line.split()[2:] for line in lines if line.split()[:1] == ["CHANNELS"]]
    start = next(i for i, line in enumerate(lines) if line.strip() == "MOTION") + 3
    rows = [[float(x) for x in line.split()] for line in lines[start:] if line.strip()]
    return channels, np.array(rows)


def scipy_rotations(channels: list[list[str]], numbers: np.ndarray) -> np.ndarray:
    """(n, J, 4) quaternions of the file's rotation channels by scipy's intrinsic from_euler (reference)."""
    out = np.zeros((numbers.shape[0], len(channels), 4))
    out[..., 3] = 1
    column = 0
    for j, names in enumerate(channels):
        cols = [column + k for k, c in enumerate(names) if c.lower().endswith("rotation")]
        if cols:
            order = "".join(names[k - column][0].upper() for k in cols)
            out[:, j] = Rotation.from_euler(order, numbers[:, cols], degrees=True).as_quat()
        column += len(names)
    return out


def assert_same_motion(back: Motion, motion: Motion, max_deg: float = 1e-9) -> None:
    """`back` (re-read) equals `motion`: rotations within `max_deg`, everything else exactly."""
    assert back.joint_names == motion.joint_names
    assert back.channels == motion.channels
    np.testing.assert_array_equal(back.parents, motion.parents)
    np.testing.assert_array_equal(back.offsets, motion.offsets)
    np.testing.assert_array_equal(back.positions, motion.positions)
    assert back.frame_time == motion.frame_time
    assert [p for p, _ in back.end_sites] == [p for p, _ in motion.end_sites]
    for (_, a), (_, b) in zip(back.end_sites, motion.end_sites):
        np.testing.assert_array_equal(a, b)
    assert rotation_error_deg(back.quaternions, motion.quaternions) <= max_deg


# --- real takes ---------------------------------------------------------------------------------------------


def check_real_take(path: Path, tmp_path: Path) -> None:
    motion = stylewarp.read_bvh(path)
    out = tmp_path / "out.bvh"
    assert stylewarp.write_bvh(motion, out) < 1e-9
    back = stylewarp.read_bvh(out)
    assert_same_motion(back, motion, max_deg=1e-9)
    # Against scipy, independently of the reader: the written angles are the file's rotations ...
    channels, original = naive_parse(path.read_text())
    written_channels, written = naive_parse(out.read_text())
    assert written_channels == channels and written.shape == original.shape
    assert rotation_error_deg(scipy_rotations(written_channels, written), scipy_rotations(channels, original)) < 1e-9
    # ... and, away from gimbal lock, scipy's own Euler angles of them (angles compared modulo 360°).
    column = 0
    for names in channels:
        cols = [column + k for k, c in enumerate(names) if c.endswith("rotation")]
        order = "".join(names[k - column][0] for k in cols)
        column += len(names)
        if len(cols) != 3:
            continue
        expected = Rotation.from_euler(order, original[:, cols], degrees=True).as_euler(order, degrees=True)
        away = np.abs(expected[:, 1]) < 89
        diff = (written[:, cols] - expected + 180) % 360 - 180
        assert np.abs(diff[away]).max(initial=0) < 1e-6


@pytest.mark.skipif(not BANDAI, reason="the shared mocap takes are not on this machine")
@pytest.mark.parametrize("path", BANDAI, ids=lambda p: p.name)
def test_every_bandai_take_round_trips(path, tmp_path):
    check_real_take(path, tmp_path)


@pytest.mark.skipif(not CORPUS, reason="the shared mocap corpus is not on this machine")
@pytest.mark.parametrize("path", CORPUS, ids=lambda p: p.name)
def test_a_sample_of_the_corpus_round_trips(path, tmp_path):
    check_real_take(path, tmp_path)


@pytest.mark.parametrize("path", PACKAGE_DATA, ids=lambda p: p.name)
def test_the_shipped_takes_round_trip(path, tmp_path):
    check_real_take(path, tmp_path)


# --- quaternion -> Euler against scipy ----------------------------------------------------------------------

THREE_AXES = ["XYZ", "XZY", "YXZ", "YZX", "ZXY", "ZYX"]
TWO_AXES = ["XY", "XZ", "YX", "YZ", "ZX", "ZY"]


@pytest.mark.parametrize("order", THREE_AXES)
def test_three_axis_angles_match_scipy_away_from_gimbal_lock(order):
    rotations = Rotation.random(20000, random_state=1)
    expected = rotations.as_euler(order, degrees=True)
    got, residual = quaternions_to_intrinsic_euler(rotations.as_quat(), order)
    away = np.abs(expected[:, 1]) < 89.9
    diff = (got - expected + 180) % 360 - 180
    assert np.abs(diff[away]).max() < 1e-9
    assert np.all(residual == 0)
    # Near and at gimbal lock the angles still give back the rotation.
    for beta in (90.0, -90.0, 90 - 1e-7, -90 + 1e-9):
        angles = np.column_stack([np.linspace(-179, 179, 50), np.full(50, beta), np.linspace(30, -60, 50)])
        q = Rotation.from_euler(order, angles, degrees=True)
        back, _ = quaternions_to_intrinsic_euler(q.as_quat(), order)
        assert rotation_error_deg(Rotation.from_euler(order, back, degrees=True).as_quat(), q.as_quat()) < 1e-9


@pytest.mark.parametrize("order", TWO_AXES + ["X", "Y", "Z"])
def test_representable_rotations_give_back_their_angles(order):
    rng = np.random.default_rng(2)
    angles = rng.uniform(-179.9, 179.9, size=(20000, len(order)))  # the second angle well beyond ±90°
    q = Rotation.from_euler(order, angles, degrees=True).as_quat()
    q[::2] *= -1  # either sign of each quaternion
    got, residual = quaternions_to_intrinsic_euler(q, order)
    assert np.abs(got - angles).max() < 1e-9
    assert residual.max() < 1e-9


@pytest.mark.parametrize("order", TWO_AXES[:3] + ["Y"])
def test_the_projection_is_the_nearest_representable_rotation(order):
    """The residual and angles of an off-manifold rotation against a numerical optimisation with scipy."""
    rotations = Rotation.random(24, random_state=3)
    got, residual = quaternions_to_intrinsic_euler(rotations.as_quat(), order)
    for k, rotation in enumerate(rotations):
        def distance(angles, rotation=rotation):
            return np.degrees((Rotation.from_euler(order, angles, degrees=True).inv() * rotation).magnitude())

        starts = [got[k] + 40 * d for d in np.random.default_rng(k).normal(size=(4, len(order)))]
        best = min(minimize(distance, s, method="Nelder-Mead", options={"xatol": 1e-10, "fatol": 1e-12}).fun
                   for s in starts)
        assert residual[k] <= best + 1e-6
        assert distance(got[k]) == pytest.approx(residual[k], abs=1e-9)


# --- generated valid files ----------------------------------------------------------------------------------

ANGLES = st.one_of(st.floats(-720, 720), st.sampled_from([0.0, -0.0, 90.0, -90.0, 180.0, -180.0, 89.99999999]))
NUMBERS = st.one_of(
    st.floats(allow_nan=False, allow_infinity=False),
    st.sampled_from([1.7e308, -1.7976931348623157e308, 5e-324, -0.0, 1e-300, 123456789.123456789]),
)


@st.composite
def bvh_texts(draw, max_joints=8):
    """The text of a valid BVH file: random tree (several roots possible), channel subsets and orders (0 to 3
    rotation channels, any position subset, mixed case), End Sites anywhere in a block, odd names and
    whitespace, extreme numbers."""
    n_joints = draw(st.integers(1, max_joints))
    parents = [-1] + [draw(st.integers(-1, j - 1)) for j in range(1, n_joints)]
    all_channels = POSITIONS + ROTATIONS
    channels = []
    for j in range(n_joints):
        perm = draw(st.permutations(all_channels))
        count = draw(st.integers(1 if j == 0 else 0, 6))
        names = [c.upper() if draw(st.integers(0, 9)) == 0 else c for c in perm[:count]]
        channels.append(names)
    suffixes = draw(st.lists(st.sampled_from(["", "", " left", " a {", " {", "_ü"]), min_size=n_joints,
                             max_size=n_joints))
    names = [f"j{j}{suffixes[j]}" for j in range(n_joints)]
    children: dict[int, list[int]] = {j: [] for j in range(-1, n_joints)}
    for j, p in enumerate(parents):
        children[p].append(j)
    n_frames = draw(st.integers(1, 3))
    number = lambda v: draw(st.sampled_from([repr(v), f"{v:.17g}"]))  # noqa: E731
    lines = ["HIERARCHY"]
    order: list[int] = []
    stack = [(root, 0, None) for root in reversed(children[-1])]
    while stack:
        joint, depth, close = stack.pop()
        pad = draw(st.sampled_from(["\t", "  "])) * depth
        if close is not None:  # an End Site slot or the closing brace
            if close == "site":
                offset = " ".join(number(draw(NUMBERS)) for _ in range(3))
                lines += [f"{pad}End Site", f"{pad}{{", f"{pad}  OFFSET {offset}", f"{pad}}}"]
            else:
                lines.append(f"{pad}}}")
            continue
        order.append(joint)
        keyword = "ROOT" if parents[joint] < 0 else "JOINT"
        if names[joint].endswith("{"):  # the reader strips a last word "{" unless another one follows
            lines.append(f"{pad}{keyword} {names[joint]} {{")
        else:
            lines += [f"{pad}{keyword} {names[joint]}", f"{pad}{{"]
        lines.append(f"{pad}\tOFFSET {' '.join(number(draw(NUMBERS)) for _ in range(3))}")
        lines.append(f"{pad}\tCHANNELS {len(channels[joint])} {' '.join(channels[joint])}".rstrip())
        items: list[tuple[int, int, str | None]] = [(k, depth + 1, None) for k in children[joint]]
        for _ in range(draw(st.integers(0, 1))):
            items.insert(draw(st.integers(0, len(items))), (joint, depth + 1, "site"))
        stack.append((joint, depth, "close"))
        stack.extend(reversed(items))
    frame_time = draw(st.floats(1e-4, 10))
    lines += ["MOTION", f"Frames: {n_frames}", f"Frame Time: {frame_time!r}"]
    for _ in range(n_frames):
        values = []
        for joint in order:
            for c in channels[joint]:
                values.append(number(draw(ANGLES if c.lower().endswith("rotation") else NUMBERS)))
        lines.append(" ".join(values))
    return draw(st.sampled_from(["\n", "\r\n"])).join(lines) + "\n"


def check_generated(text: str, folder: Path) -> None:
    motion = parse_bvh(text)
    out = folder / "generated.bvh"
    stylewarp.write_bvh(motion, out)
    written = out.read_text()
    back = stylewarp.read_bvh(out)
    assert_same_motion(back, motion, max_deg=1e-9)
    # The written numbers against scipy's conversion of the original numbers, without our reader.
    channels, original = naive_parse(text)
    written_channels, numbers = naive_parse(written)
    assert [[c.lower() for c in names] for names in written_channels] == [[c.lower() for c in n] for n in channels]
    assert rotation_error_deg(scipy_rotations(written_channels, numbers), scipy_rotations(channels, original)) < 1e-9
    position_columns = [k for k, c in enumerate(c for names in channels for c in names) if "position" in c.lower()]
    np.testing.assert_array_equal(numbers[:, position_columns], original[:, position_columns])


@settings(max_examples=300, deadline=None, suppress_health_check=[HealthCheck.too_slow, HealthCheck.data_too_large])
@given(text=bvh_texts())
def test_generated_valid_files_round_trip(text, tmp_path_factory):
    check_generated(text, tmp_path_factory.mktemp("gen"))


def chain_text(depth: int, seed: int) -> str:
    """A valid BVH file of a chain of `depth` joints with random channel subsets and orders (too large for
    hypothesis to draw joint by joint; hypothesis draws the depth and the seed)."""
    rng = np.random.default_rng(seed)
    specials = np.array([1.7e308, -1.7976931348623157e308, 5e-324, -0.0, 1e-300, 0.0])
    lines = ["HIERARCHY"]
    layout = []
    for j in range(depth):
        names = list(rng.permutation(POSITIONS + ROTATIONS)[: rng.integers(1 if j == 0 else 0, 7)])
        layout.append(names)
        pad = " " * j
        lines += [f"{pad}{'ROOT' if j == 0 else 'JOINT'} j{j}", f"{pad}{{",
                  f"{pad} OFFSET {' '.join(repr(float(v)) for v in rng.choice(specials, 3))}",
                  f"{pad} CHANNELS {len(names)} {' '.join(names)}".rstrip()]
    lines += [" " * depth + "End Site", " " * depth + "{", " " * depth + " OFFSET 0 1 0", " " * depth + "}"]
    lines += [" " * j + "}" for j in reversed(range(depth))]
    n_frames = int(rng.integers(1, 4))
    lines += ["MOTION", f"Frames: {n_frames}", "Frame Time: 0.008333333"]
    for _ in range(n_frames):
        values = []
        for names in layout:
            for c in names:
                if c in ROTATIONS:
                    values.append(repr(float(rng.uniform(-400, 400))))
                else:
                    values.append(repr(float(rng.choice(specials) if rng.random() < 0.3 else rng.normal(0, 1e3))))
        lines.append(" ".join(values))
    return "\n".join(lines) + "\n"


@settings(max_examples=6, deadline=None)
@given(depth=st.integers(200, 1000), seed=st.integers(0, 2**32 - 1))
def test_generated_deep_chains_round_trip(depth, seed, tmp_path_factory):
    check_generated(chain_text(depth, seed), tmp_path_factory.mktemp("deep"))


def test_joints_nested_1000_deep_are_written_without_recursion(tmp_path):
    n = 1000
    q = Rotation.random(3 * n, random_state=4).as_quat().reshape(3, n, 4)
    motion = Motion.from_arrays(q, parents=np.arange(-1, n - 1), offsets=np.ones((n, 3)))
    limit = sys.getrecursionlimit()
    sys.setrecursionlimit(200)  # far below the depth: only an iterative writer gets through
    try:
        stylewarp.write_bvh(motion, tmp_path / "deep.bvh")
    finally:
        sys.setrecursionlimit(limit)
    assert_same_motion(stylewarp.read_bvh(tmp_path / "deep.bvh"), motion)


def test_extreme_magnitudes_round_trip_exactly(tmp_path):
    big = np.finfo(np.float64).max
    positions = np.array([[big, -big, 1.7e308], [5e-324, -0.0, 1e-300]])
    q = np.tile([0.0, 0.0, 0.0, 1.0], (2, 2, 1))
    motion = Motion.from_arrays(q, offsets=[[big, 0, -5e-324], [1e308, 2.5, -1e-7]], positions=positions)
    stylewarp.write_bvh(motion, tmp_path / "big.bvh")
    text = (tmp_path / "big.bvh").read_text()
    assert "1.7976931348623157e+308" in text and "e+308" in text
    back = stylewarp.read_bvh(tmp_path / "big.bvh")
    assert_same_motion(back, motion, max_deg=0)
    assert np.signbit(back.positions[1, 0, 1])


def test_joints_out_of_depth_first_order_are_written_in_file_order(tmp_path):
    q = Rotation.random(2 * 4, random_state=5).as_quat().reshape(2, 4, 4)
    motion = Motion.from_arrays(q, joint_names=["root", "a", "b", "a child"], parents=[-1, 0, 0, 1])
    stylewarp.write_bvh(motion, tmp_path / "order.bvh")
    back = stylewarp.read_bvh(tmp_path / "order.bvh")
    assert back.joint_names == ["root", "a", "a child", "b"]
    assert rotation_error_deg(back.quaternions, motion.quaternions[:, [0, 1, 3, 2]]) < 1e-9


def test_end_sites_before_child_joints_keep_their_place(tmp_path):
    text = textwrap.dedent("""\
        HIERARCHY
        ROOT r
        {
          OFFSET 0 0 0
          CHANNELS 3 Zrotation Xrotation Yrotation
          End Site
          {
            OFFSET 1 0 0
          }
          JOINT c
          {
            OFFSET 0 1 0
            CHANNELS 1 Yrotation
            End Site
            {
              OFFSET 0 2 0
            }
          }
          End Site
          {
            OFFSET 3 0 0
          }
        }
        MOTION
        Frames: 1
        Frame Time: 0.1
        10 20 30 40
        """)
    motion = parse_bvh(text)
    stylewarp.write_bvh(motion, tmp_path / "sites.bvh")
    assert_same_motion(stylewarp.read_bvh(tmp_path / "sites.bvh"), motion)


def test_end_sites_in_an_order_no_file_can_have_stay_with_their_joints(tmp_path):
    single = np.tile([0.0, 0, 0, 1], (1, 3, 1))
    motion = Motion(["r", "a", "b"], [-1, 0, 0], np.zeros((3, 3)), single, np.zeros((1, 3, 3)),
                    [("Xrotation",)] * 3, end_sites=[(2, [0, 0, 2]), (1, [0, 0, 1])])
    stylewarp.write_bvh(motion, tmp_path / "sites.bvh")
    back = stylewarp.read_bvh(tmp_path / "sites.bvh")
    assert sorted((p, tuple(o)) for p, o in back.end_sites) == [(1, (0, 0, 1)), (2, (0, 0, 2))]


@pytest.mark.parametrize("name", ["", "two  spaces", "tab\there", "line\nbreak", " leading", "trailing ", "nbsp\xa0x",
                                  "surrogate\udc80"])
def test_names_that_would_not_read_back_are_refused(name, tmp_path):
    motion = Motion.from_arrays(np.tile([0.0, 0, 0, 1], (1, 2, 1)), joint_names=["root", name])
    with pytest.raises(InvalidInputError, match="joint 1 is named"):
        stylewarp.write_bvh(motion, tmp_path / "names.bvh")
    assert not (tmp_path / "names.bvh").exists()


def test_motions_the_format_cannot_hold_are_refused(tmp_path):
    empty = Motion.from_arrays(np.zeros((0, 2, 4)) + [0, 0, 0, 1])
    with pytest.raises(InvalidInputError, match="at least one frame"):
        stylewarp.write_bvh(empty, tmp_path / "empty.bvh")
    single = Motion.from_arrays(np.tile([0.0, 0, 0, 1], (2, 1, 1)))
    no_channels = Motion(["r"], [-1], [[0, 0, 0]], single.quaternions, single.positions, [()])
    with pytest.raises(InvalidInputError, match="no joint has a channel"):
        stylewarp.write_bvh(no_channels, tmp_path / "none.bvh")
    q = Rotation.from_euler("Y", [[0], [10]], degrees=True).as_quat().reshape(2, 1, 4)
    rotated = Motion(["r"], [-1], [[0, 0, 0]], q, single.positions, [("Xposition",)])
    with pytest.raises(InvalidInputError, match=r"joint 'r', frame 1: .*no rotation channels.*10\.0+°"):
        stylewarp.write_bvh(rotated, tmp_path / "rotated.bvh")
    moved = Motion(["r"], [-1], [[0, 0, 0]], single.quaternions, [[[0, 0, 0]], [[0, 0, 1e-3]]], [("Xposition",)])
    with pytest.raises(InvalidInputError, match=r"joint 'r', frame 1: .*no Zposition channel"):
        stylewarp.write_bvh(moved, tmp_path / "moved.bvh")
    for bad in (-1, float("nan"), "five", None):
        with pytest.raises(InvalidInputError, match="rotation_tolerance"):
            stylewarp.write_bvh(single, tmp_path / "x.bvh", rotation_tolerance=bad)
    with pytest.raises(InvalidInputError, match="writes a stylewarp.Motion"):
        stylewarp.write_bvh(single.quaternions, tmp_path / "x.bvh")
    assert list(tmp_path.iterdir()) == []


# --- two rotation channels ----------------------------------------------------------------------------------


def two_channel_motion(alpha_deg, beta_deg, order="XZ") -> Motion:
    angles = np.column_stack([alpha_deg, beta_deg])
    q = Rotation.from_euler(order, angles, degrees=True).as_quat()
    n = len(q)
    quaternions = np.stack([np.tile([0.0, 0, 0, 1], (n, 1)), q], axis=1)
    channels = [POSITIONS + ("Zrotation", "Xrotation", "Yrotation"), tuple(f"{a}rotation" for a in order)]
    return Motion(["root", "elbow"], [-1, 0], np.zeros((2, 3)), quaternions, np.zeros((n, 2, 3)), channels)


def test_two_channel_rotations_are_written_exactly_beyond_90_degrees(tmp_path):
    rng = np.random.default_rng(6)
    alpha, beta = rng.uniform(-179, 179, 500), rng.uniform(-179, 179, 500)
    beta[:4] = [91, -91, 150, -179.5]
    motion = two_channel_motion(alpha, beta)
    assert stylewarp.write_bvh(motion, tmp_path / "two.bvh") < 1e-9
    _, numbers = naive_parse((tmp_path / "two.bvh").read_text())
    np.testing.assert_allclose(numbers[:, 6:8], np.column_stack([alpha, beta]), rtol=0, atol=1e-9)
    assert_same_motion(stylewarp.read_bvh(tmp_path / "two.bvh"), motion)


def test_off_manifold_two_channel_rotations_project_within_the_tolerance(tmp_path):
    # Slerp halfway between two XZ rotations: generally not an XZ rotation.
    a = Rotation.from_euler("XZ", [[0, 0]], degrees=True)
    b = Rotation.from_euler("XZ", [[8, 8]], degrees=True)
    middle = Rotation.from_quat((a.as_quat() + b.as_quat()) / np.linalg.norm(a.as_quat() + b.as_quat()))
    motion = two_channel_motion([0, 0], [0, 0])
    q = np.array(motion.quaternions)
    q[1, 1] = middle.as_quat()[0]
    motion = motion.with_quaternions(q)
    residual = stylewarp.write_bvh(motion, tmp_path / "slerp.bvh")
    assert 1e-4 < residual < DEFAULT_ROTATION_TOLERANCE_DEG
    back = stylewarp.read_bvh(tmp_path / "slerp.bvh")
    # The written rotation is the nearest XZ rotation (numerical optimisation with scipy as reference).
    def distance(angles):
        return np.degrees((Rotation.from_euler("XZ", angles, degrees=True).inv() * middle[0]).magnitude())

    best = minimize(distance, [4, 4], method="Nelder-Mead", options={"xatol": 1e-10, "fatol": 1e-13})
    assert residual == pytest.approx(best.fun, abs=1e-7)
    assert rotation_error_deg(back.quaternions[1, 1], middle.as_quat()[0]) == pytest.approx(residual, abs=1e-9)
    with pytest.raises(InvalidInputError, match=r"joint 'elbow', frame 1: .*Xrotation Zrotation"):
        stylewarp.write_bvh(motion, tmp_path / "strict.bvh", rotation_tolerance=0)
    far = motion.with_quaternions(np.concatenate([q[:1], [[q[1, 0], Rotation.from_euler("Y", 6, degrees=True)
                                                          .as_quat()]]]))
    with pytest.raises(InvalidInputError, match=r"joint 'elbow', frame 1: .* 6\.0+° away"):
        stylewarp.write_bvh(far, tmp_path / "far.bvh")
    assert stylewarp.write_bvh(far, tmp_path / "far.bvh", rotation_tolerance=7) == pytest.approx(6, abs=1e-9)


def make_two_channel_take(source: Path, target: Path) -> None:
    """`source` with the rotation channels `Zrotation Xrotation Yrotation` of every joint but the first two
    cut to `Xrotation Zrotation` (its X and Z columns kept, Y dropped): a valid file of a skeleton with
    two-channel joints."""
    lines = source.read_text().splitlines()
    start = lines.index("MOTION")
    layout, column, keep = 0, 0, []
    for i, line in enumerate(lines[:start]):
        words = line.split()
        if words[:1] == ["CHANNELS"]:
            names = words[2:]
            if layout >= 2 and names[-3:] == ["Zrotation", "Xrotation", "Yrotation"]:
                first = names[:-3]
                lines[i] = line.replace(" ".join(words), " ".join(["CHANNELS", str(len(first) + 2), *first,
                                                                     "Xrotation", "Zrotation"]))
                rot = column + len(first)
                keep += list(range(column, rot)) + [rot + 1, rot]
            else:
                keep += list(range(column, column + len(names)))
            column += len(names)
            layout += 1
    rows = [" ".join(line.split()[k] for k in keep) for line in lines[start + 3:] if line.strip()]
    target.write_text("\n".join(lines[:start + 3] + rows) + "\n")


@pytest.mark.slow
def test_the_cli_writes_the_warp_of_a_two_channel_skeleton(tmp_path):
    data = Path(stylewarp.__file__).parent / "data"
    make_two_channel_take(data / "dataset-1_bye_normal_001.bvh", tmp_path / "ref.bvh")
    make_two_channel_take(data / "dataset-1_bye_tired_001.bvh", tmp_path / "other.bvh")
    reference = stylewarp.read_bvh(tmp_path / "ref.bvh")
    two = [j for j, c in enumerate(reference.channels) if [n for n in c if n in ROTATIONS] == ["Xrotation",
                                                                                                "Zrotation"]]
    assert len(two) >= 15
    run = subprocess.run([sys.executable, "-m", "stylewarp.cli", "align", str(tmp_path / "ref.bvh"),
                          str(tmp_path / "other.bvh"), "--out", str(tmp_path / "warped.bvh")],
                         capture_output=True, text=True)
    assert run.returncode == 0, run.stderr
    warped_file = stylewarp.read_bvh(tmp_path / "warped.bvh")
    result = stylewarp.align(tmp_path / "ref.bvh", tmp_path / "other.bvh")
    assert len(warped_file) == len(reference) and warped_file.channels == reference.channels
    error = rotation_error_deg(warped_file.quaternions, result.warped.quaternions)
    assert error < DEFAULT_ROTATION_TOLERANCE_DEG
    # The written rotations are each one the two channels can hold, and at least as close as scipy's
    # Euler angles with the third one dropped.
    for j in two:
        full = Rotation.from_quat(result.warped.quaternions[:, j]).as_euler("XZY", degrees=True)
        dropped = Rotation.from_euler("XZ", full[:, :2], degrees=True)
        naive = rotation_error_deg(dropped.as_quat(), result.warped.quaternions[:, j])
        assert rotation_error_deg(warped_file.quaternions[:, j], result.warped.quaternions[:, j]) <= naive + 1e-9


# --- atomic output ------------------------------------------------------------------------------------------


@pytest.fixture
def good_file(tmp_path):
    motion = stylewarp.read_bvh(PACKAGE_DATA[0])
    path = tmp_path / "take.bvh"
    stylewarp.write_bvh(motion, path)
    return motion, path, path.read_bytes()


def test_a_write_failing_midway_keeps_the_previous_file(good_file, monkeypatch):
    motion, path, before = good_file
    import stylewarp._atomic as atomic

    real_fdopen = os.fdopen

    class Failing:
        def __init__(self, fd, mode):
            self.handle = real_fdopen(fd, mode)

        def __enter__(self):
            return self

        def __exit__(self, *exc):
            self.handle.close()

        def write(self, chunk):
            self.handle.write(chunk[: len(chunk) // 2])
            self.handle.flush()
            raise OSError(28, "No space left on device")

    monkeypatch.setattr(atomic.os, "fdopen", Failing)
    other = motion.with_quaternions(motion.quaternions[::-1].copy(), motion.positions[::-1].copy())
    with pytest.raises(OSError, match="No space left"):
        stylewarp.write_bvh(other, path)
    assert path.read_bytes() == before
    assert sorted(p.name for p in path.parent.iterdir()) == ["take.bvh"]


def test_an_interrupted_write_leaves_no_temporary_file(good_file, monkeypatch):
    motion, path, before = good_file
    import stylewarp._atomic as atomic

    def interrupt(*_):
        raise KeyboardInterrupt

    monkeypatch.setattr(atomic.os, "replace", interrupt)
    with pytest.raises(KeyboardInterrupt):
        stylewarp.write_bvh(motion, path)
    assert path.read_bytes() == before
    assert sorted(p.name for p in path.parent.iterdir()) == ["take.bvh"]


@pytest.mark.skipif(sys.platform == "win32", reason="RLIMIT_FSIZE is POSIX")
def test_a_full_disk_keeps_the_previous_file(good_file):
    """A real kernel-level failure mid-write: a file-size limit (EFBIG) below the new file's size."""
    motion, path, before = good_file
    script = textwrap.dedent(f"""
        import resource, signal, stylewarp
        motion = stylewarp.read_bvh({str(PACKAGE_DATA[0])!r})
        longer = motion.with_quaternions(motion.quaternions[list(range(len(motion))) * 3],
                                         motion.positions[list(range(len(motion))) * 3])
        signal.signal(signal.SIGXFSZ, signal.SIG_IGN)
        resource.setrlimit(resource.RLIMIT_FSIZE, ({len(before)}, {len(before)}))
        try:
            stylewarp.write_bvh(longer, {str(path)!r})
        except OSError as err:
            print("failed:", err.errno)
    """)
    run = subprocess.run([sys.executable, "-c", script], capture_output=True, text=True)
    assert run.returncode == 0, run.stderr
    assert run.stdout.startswith("failed: 27")  # EFBIG
    assert path.read_bytes() == before
    assert sorted(p.name for p in path.parent.iterdir()) == ["take.bvh"]


def test_a_refused_motion_keeps_the_previous_file(good_file):
    motion, path, before = good_file
    channels = [c if j == 0 else tuple(n for n in c if n in POSITIONS) for j, c in enumerate(motion.channels)]
    bad = Motion(motion.joint_names, motion.parents, motion.offsets, motion.quaternions, motion.positions, channels)
    with pytest.raises(InvalidInputError, match="no rotation channels"):
        stylewarp.write_bvh(bad, path)
    assert path.read_bytes() == before


def test_outputs_replace_files_keep_modes_and_refuse_directories(good_file, tmp_path):
    motion, path, _ = good_file
    os.chmod(path, 0o640)
    stylewarp.write_bvh(motion.with_quaternions(motion.quaternions[::-1].copy(), motion.positions[::-1].copy()), path)
    assert (path.stat().st_mode & 0o777) == 0o640
    with pytest.raises(IsADirectoryError, match="is a directory"):
        stylewarp.write_bvh(motion, tmp_path)
    with pytest.raises(FileNotFoundError):
        stylewarp.write_bvh(motion, tmp_path / "missing" / "x.bvh")
    link = tmp_path / "link.bvh"
    link.symlink_to(path)
    stylewarp.write_bvh(motion, link)
    assert link.is_symlink() and stylewarp.read_bvh(path).joint_names == motion.joint_names
