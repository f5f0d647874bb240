"""The Rust stages of ``stylewarp.align``'s hot path against independent references (issues 15 and 26).

Independent references: scipy's ``gaussian_filter1d``, the generic (checking) ``forward_kinematics``, the
velocity formulas written out with numpy and scipy, ``analyse_skeleton`` + ``joint_weights`` called directly,
and a ``Motion`` built by its checking constructor.
"""

from __future__ import annotations

import warnings
from pathlib import Path

import numpy as np
import pytest
from scipy.ndimage import gaussian_filter1d
from scipy.spatial.transform import Rotation

import stylewarp
from stylewarp import _core
from stylewarp._quaternion import rotate
from stylewarp.features import joint_speed, position_velocity_features, take_velocity
from stylewarp.kinematics import forward_kinematics, motion_forward_kinematics
from stylewarp.motion import Motion
from stylewarp.skeleton import analyse_skeleton, joint_weights, skeleton_weights

DATA = Path(__file__).parent / "data" / "bandai"
TAKES = sorted(DATA.glob("*.bvh"))


def same_bits(a: np.ndarray, b: np.ndarray) -> bool:
    a, b = np.asarray(a), np.asarray(b)
    return a.shape == b.shape and a.dtype == b.dtype and a.tobytes() == b.tobytes()


@pytest.mark.parametrize("sigma", [0.5, 1.0, 2.0, 3.0, 2.7, 8.0])
@pytest.mark.parametrize("order", [0, 1])
@pytest.mark.parametrize("shape", [(1, 1), (5, 1), (40, 1), (207, 66), (33, 21)])
def test_rust_gaussian_is_scipys_filter(sigma, order, shape):
    x = np.random.default_rng(len(shape) * 10 + order).standard_normal(shape)
    expected = gaussian_filter1d(x, sigma, axis=0, order=order, mode="nearest")
    np.testing.assert_allclose(_core.gaussian_filter(x, sigma, order), expected, rtol=1e-13, atol=1e-15)


@pytest.mark.parametrize("path", TAKES, ids=lambda p: p.stem)
def test_motion_kinematics_is_the_checking_forward_kinematics(path):
    motion = stylewarp.read_bvh(path)
    fast = motion_forward_kinematics(motion)
    slow = forward_kinematics(list(motion.parents), motion.offsets, motion.quaternions, motion.positions)
    assert all(same_bits(a, b) for a, b in zip(fast, slow))


def _old_velocity(motion, sigma):
    """The velocity features and joint speed as computed before the shortcuts (scipy's filter on each)."""
    pos, rot = forward_kinematics(list(motion.parents), motion.offsets, motion.quaternions, motion.positions)
    h = next((j for j, n in enumerate(motion.joint_names) if "hips" in n.lower()), 0)
    rel = pos - pos[:, h : h + 1]
    speed = np.linalg.norm(gaussian_filter1d(rel, sigma, axis=0, order=1, mode="nearest"), axis=2).mean(axis=1)
    forward = rotate(rot[:, h], np.broadcast_to([0.0, 0.0, 1.0], (len(rot), 3))).mean(axis=0)
    yaw = float(np.arctan2(forward[0], forward[2]))
    c, s = np.cos(-yaw), np.sin(-yaw)
    x, z = rel[..., 0].copy(), rel[..., 2].copy()
    rel[..., 0] = c * x + s * z
    rel[..., 2] = -s * x + c * z
    v = gaussian_filter1d(rel.reshape(len(rel), -1), sigma, axis=0, order=1, mode="nearest")
    return v / float(np.sqrt(np.mean(np.sum(v * v, axis=1)))), speed


@pytest.mark.parametrize("path", TAKES, ids=lambda p: p.stem)
@pytest.mark.parametrize("sigma", [2.0, 3.5])
def test_take_velocity_is_scipys_filter_of_the_forward_kinematics(path, sigma):
    motion = stylewarp.read_bvh(path)
    features, speed = take_velocity(motion, sigma)
    old_features, old_speed = _old_velocity(motion, sigma)
    np.testing.assert_allclose(features, old_features, rtol=1e-12, atol=1e-13)
    np.testing.assert_allclose(speed, old_speed, rtol=1e-12, atol=1e-13)
    assert same_bits(position_velocity_features(motion, sigma), features)
    assert same_bits(joint_speed(motion, sigma), speed)


def test_take_velocity_of_a_turned_take_is_the_take_facing_forward():
    # a take turned by a constant yaw about the vertical gives the same features (to rounding) and speed
    motion = stylewarp.read_bvh(TAKES[0])
    turn = Rotation.from_euler("y", 70, degrees=True)
    q = motion.quaternions.copy()
    q[:, 0] = (turn * Rotation.from_quat(q[:, 0])).as_quat()
    p = motion.positions.copy()
    p[:, 0] = turn.apply(p[:, 0])
    turned = motion.with_quaternions(q, positions=p)
    (f0, s0), (f1, s1) = take_velocity(motion), take_velocity(turned)
    np.testing.assert_allclose(f1, f0, atol=1e-9)
    np.testing.assert_allclose(s1, s0, rtol=1e-9)


def test_remembered_skeleton_weights_are_the_analysis_and_weights_and_stay_unchanged():
    motion = stylewarp.read_bvh(TAKES[0])
    names, parents = motion.joint_names, [int(p) for p in motion.parents]
    expected_analysis = analyse_skeleton(names, parents)
    expected = joint_weights(names, parents, analysis=expected_analysis)
    first_analysis, first = skeleton_weights(names, parents)
    first[:] = -1.0  # the caller's array is its own: the remembered weights do not change
    analysis, again = skeleton_weights(names, parents)
    assert analysis == expected_analysis == first_analysis
    assert same_bits(again, expected)
    uniform_analysis, uniform = skeleton_weights(names, parents, weights="uniform")
    assert same_bits(uniform, np.ones(len(names)))
    groups = {names[0]: "upper_body"}
    _, overridden = skeleton_weights(names, parents, groups)
    assert same_bits(overridden, joint_weights(names, parents, groups=groups))


def test_a_skeleton_that_warns_warns_every_time():
    names, parents = ["Hips", "Mystery", "Widget"], [-1, 0, 1]
    for _ in range(3):
        with warnings.catch_warnings(record=True) as caught:
            warnings.simplefilter("always")
            _, weight = skeleton_weights(names, parents)
        assert any("could not classify" in str(w.message) for w in caught)
        assert same_bits(weight, joint_weights(names, parents))


@pytest.mark.parametrize("path", TAKES, ids=lambda p: p.stem)
def test_read_bvh_gives_the_motion_the_checking_constructor_builds(path):
    motion = stylewarp.read_bvh(path)
    checked = Motion(
        motion.joint_names, motion.parents, motion.offsets, motion.quaternions, motion.positions,
        motion.channels, motion.end_sites, motion.frame_time,
    )
    for name in ("parents", "offsets", "quaternions", "positions"):
        array = getattr(motion, name)
        assert same_bits(array, getattr(checked, name)) and not array.flags.writeable and array.flags.c_contiguous
    assert motion.joint_names == checked.joint_names and motion.channels == checked.channels
    assert motion.frame_time == checked.frame_time
    assert all(p == q and same_bits(a, b) for (p, a), (q, b) in zip(motion.end_sites, checked.end_sites))
    assert all(not a.flags.writeable for _, a in motion.end_sites)


def test_motions_on_the_same_skeleton_are_checked_as_before():
    motion = stylewarp.read_bvh(TAKES[0])
    bad = motion.quaternions.copy()
    bad[3, 2] *= 2.0
    with pytest.raises(stylewarp.InvalidInputError, match="frame 3, joint 2 has norm 2"):
        motion.with_quaternions(bad)
    positions = motion.positions.copy()
    positions[1, 0, 0] = np.nan
    with pytest.raises(stylewarp.InvalidInputError, match="positions contain NaN or inf"):
        motion.with_quaternions(motion.quaternions, positions=positions)
    with pytest.raises(stylewarp.InvalidInputError, match="positions must have shape"):
        motion.with_quaternions(motion.quaternions, positions=positions[:, :3])
    with pytest.raises(stylewarp.InvalidInputError, match="frame_time must be a positive"):
        motion.with_quaternions(motion.quaternions, frame_time=0.0)
    part = motion[10:50:2]
    assert same_bits(part.quaternions, motion.quaternions[10:50:2]) and part.frame_time == 2 * motion.frame_time
    assert part.joint_names == motion.joint_names and not part.quaternions.flags.writeable
    scaled = motion.with_quaternions(motion.quaternions * (1 + 1e-6))  # near-unit: normalised as before
    assert np.allclose(np.linalg.norm(scaled.quaternions, axis=2), 1.0, atol=1e-15)


def _old_warp(other, tau, frame_time):
    """The warp as computed before the Rust path: numpy slerp/lerp, then a Motion's checking constructor."""
    from stylewarp._quaternion import lerp_at, slerp_at

    q = slerp_at(np.asarray(other.quaternions), tau)
    p = lerp_at(np.asarray(other.positions), tau)
    return Motion(other.joint_names, other.parents, other.offsets, q, p, other.channels, other.end_sites, frame_time)


def _time_maps(m, rng):
    """Monotone fractional time maps into ``[0, m - 1]``: a random one, a held one, the ends, integers."""
    random = np.sort(rng.uniform(0, m - 1, 150))
    return [random, np.full(20, 0.0), np.full(20, m - 1.0), np.arange(m, dtype=float), np.linspace(0, m - 1, 3 * m)]


@pytest.mark.parametrize("path", TAKES, ids=lambda p: p.stem)
def test_rust_warp_is_the_numpy_slerp_and_lerp_bit_for_bit(path):
    from stylewarp.warp import warp_motion

    other = stylewarp.read_bvh(path)
    for tau in _time_maps(len(other), np.random.default_rng(7)):
        warped, old = warp_motion(other, tau, frame_time=0.02), _old_warp(other, tau, 0.02)
        assert same_bits(warped.quaternions, old.quaternions) and same_bits(warped.positions, old.positions)
        assert warped.frame_time == 0.02 and warped.joint_names == other.joint_names
        assert not warped.quaternions.flags.writeable and not warped.positions.flags.writeable


def test_rust_warp_agrees_with_scipys_slerp():
    from scipy.spatial.transform import Slerp

    from stylewarp.warp import warp_motion

    other = stylewarp.read_bvh(TAKES[0])
    tau = np.sort(np.random.default_rng(3).uniform(0, len(other) - 1, 300))
    warped = warp_motion(other, tau)
    for j in (0, 5, other.n_joints - 1):
        expected = Slerp(np.arange(len(other)), Rotation.from_quat(other.quaternions[:, j]))(tau)
        got = Rotation.from_quat(warped.quaternions[:, j])
        assert np.max((got * expected.inv()).magnitude()) < 1e-9
    expected = np.stack([np.interp(tau, np.arange(len(other)), other.positions[:, 0, c]) for c in range(3)], axis=1)
    np.testing.assert_allclose(warped.positions[:, 0], expected, rtol=1e-12, atol=1e-9)


def test_rust_warp_and_velocity_refuse_bad_input_with_stylewarp_errors():
    from stylewarp import _core

    q = stylewarp.read_bvh(TAKES[0]).quaternions
    with pytest.raises(stylewarp.InvalidInputError, match="fractional frame"):
        _core.bracket_dots(q, np.array([0.0, len(q) + 0.5]))
    with pytest.raises(stylewarp.InvalidInputError, match="fractional frame"):
        _core.bracket_dots(q, np.array([np.nan]))
    dots = _core.bracket_dots(q, np.array([0.5]))
    with pytest.raises(stylewarp.InvalidInputError, match="do not fit"):
        _core.warp_frames(q, np.zeros((len(q), 2, 3)), np.array([0.5]), dots, dots)
    with pytest.raises(stylewarp.InvalidInputError, match="2 frames"):
        _core.derivative(np.zeros((1, 2)), 2.0)
    with pytest.raises(stylewarp.InvalidInputError, match="sigma"):
        _core.gaussian_filter(np.zeros((4, 2)), 0.0, 1)
    motion = stylewarp.read_bvh(TAKES[0])
    with pytest.raises(stylewarp.InvalidInputError, match="hips"):
        _core.hip_frame(list(motion.parents), list(range(motion.n_joints)), motion.quaternions,
                        motion.positions, motion.n_joints)
    with pytest.raises(stylewarp.InvalidInputError):
        _core.hip_frame([-1, 0], [1, 0], motion.quaternions[:, :2], motion.positions[:, :2], 0)
    with pytest.raises(stylewarp.InvalidInputError, match=r"\(n, J, 4\)"):
        _core.hip_frame([-1, 0], [0, 1], motion.quaternions[:, :2, :3], motion.positions[:, :2], 0)
    with pytest.raises(stylewarp.InvalidInputError, match="fit"):
        _core.warp_frames(q[:, :, :3], np.zeros((len(q), q.shape[1], 3)), np.array([0.5]), dots, dots)


def test_take_velocity_of_short_or_unfiltered_takes():
    motion = stylewarp.read_bvh(TAKES[0])
    with pytest.raises(stylewarp.InvalidInputError, match="2 frames"):
        take_velocity(motion[:1], 2.0)
    features, speed = take_velocity(motion, 0.0)  # sigma 0: central differences
    rel = stylewarp.features.hip_relative_positions(motion, heading=False)
    np.testing.assert_allclose(speed, np.linalg.norm(np.gradient(rel, axis=0), axis=2).mean(axis=1), rtol=1e-12)
    assert features.shape == (len(motion), 3 * motion.n_joints)


EXTRA_TOKENS = [b"1_0", "\u00e9".encode(), b"\x1c", b"\xc2\xa0", b"\x0b", b"ROOT", b"HIERARCHY", b"hierarchy",
                b"Frames: 0", b"+3", b"CHANNELS 0", b"Xrotation Xrotation", b"End", b"Site", b"\x00", b":"]


@pytest.mark.parametrize("seed", range(3))
def test_every_mutated_header_reads_or_names_its_line(seed):
    """Headers mutated byte by byte and token by token: each reads (and writes back to the same joints), or
    is a MalformedFileError whose message starts with the line number of a line the mutated file has."""
    import random

    from test_fuzz_bvh import SEEDS, TOKENS

    rng = random.Random(seed)
    tokens = TOKENS + EXTRA_TOKENS
    outcomes = set()
    for case in range(150):
        raw = SEEDS[case % len(SEEDS)].read_bytes()
        head_end = raw.index(b"Frame Time") + 40
        head = bytearray(raw[:head_end])
        for _ in range(rng.randint(1, 3)):
            k = rng.randrange(len(head))
            choice = rng.random()
            if choice < 0.5:
                head[k:k] = rng.choice(tokens) + (b" " if rng.random() < 0.5 else b"")
            elif choice < 0.7:
                del head[k : k + rng.randint(1, 12)]
            else:
                head[k] = rng.randrange(256)
        mutant = bytes(head) + raw[head_end:]
        try:
            motion = stylewarp.bvh.parse_bvh(mutant.decode("latin-1"))
        except stylewarp.MalformedFileError as err:
            line = int(str(err).split(":")[0].removeprefix("line "))
            assert 1 <= line <= mutant.count(b"\n") + 1, str(err)
            outcomes.add("error")
        else:
            assert len(motion) > 0 and motion.n_joints == len(motion.joint_names)
            outcomes.add("motion")
    assert outcomes == {"error", "motion"}  # both kinds were exercised


@pytest.mark.parametrize("path", TAKES, ids=lambda p: p.stem)
def test_a_non_ascii_name_in_either_encoding_reads_as_the_ascii_file(path, tmp_path):
    raw = path.read_bytes()
    plain = stylewarp.bvh.parse_bvh(raw.decode("ascii").replace("JOINT Hips", "JOINT Hxps", 1))
    for encoding, bom in (("utf-8", b""), ("utf-8", b"\xef\xbb\xbf"), ("latin-1", b"")):
        file = tmp_path / f"{encoding}.bvh"
        file.write_bytes(bom + raw.replace(b"JOINT Hips", "JOINT H\u00efps".encode(encoding), 1))
        other = stylewarp.read_bvh(file)
        names = [name.replace("H\u00efps", "Hxps") for name in other.joint_names]
        assert names == plain.joint_names and "H\u00efps" in other.joint_names
        assert same_bits(other.quaternions, plain.quaternions) and same_bits(other.positions, plain.positions)


def _window(path, n, m, radius):
    """The columns a path visits per row grown by ``radius``, clipped (numpy, for the reference below)."""
    lo, hi = np.full(n, m), np.full(n, -1)
    np.minimum.at(lo, path[:, 0], path[:, 1])
    np.maximum.at(hi, path[:, 0], path[:, 1])
    return np.maximum(lo - radius, 0), np.minimum(hi + radius, m - 1)


def _refined_map(reference, other, x, y, passes, radius, max_run):
    """The velocity method without rests and smoothing, composed from the public functions: weighted
    velocity features, classic DTW with the squared cost, then ``passes`` compensated run-limited DTWs
    inside the path grown by ``radius`` (the limit dropped where it admits no path)."""
    from stylewarp._velocity import compensate_style
    from stylewarp.features import activity_weighted
    from stylewarp.warp import time_map_from_path

    fx, fy = activity_weighted(take_velocity(reference)[0], take_velocity(other)[0], 0.5, group=3)
    path = stylewarp.dtw(fx, fy, metric="sqeuclidean").path
    for _ in range(passes):
        yc = compensate_style(x, y, path, 8.0)
        window = _window(path, len(x), len(y), radius)
        try:
            path = stylewarp.dtw(x, yc, window=window, max_run=max_run).path
        except stylewarp.InfeasibleAlignmentError:
            path = stylewarp.dtw(x, yc, window=window).path
    return time_map_from_path(path, len(x), len(y))


@pytest.mark.parametrize("max_run", [1, 3])
def test_refinements_are_the_public_compensation_and_dtw(max_run):
    from stylewarp._velocity import velocity_time_map

    reference, other = stylewarp.read_bvh(TAKES[0]), stylewarp.read_bvh(TAKES[-1])
    basis = stylewarp.EigenpostureBasis.fit(reference, n_components=4, whiten=False)
    x, y = basis.transform(reference), basis.transform(other)
    for radius in (1, 20):  # radius 1 with max_run 1 leaves no run-limited path: the limit is dropped
        method = stylewarp.Velocity(refine_passes=2, refine_radius=radius, max_run=max_run, rest_share=False,
                                    map_sigma=0.0)
        got = velocity_time_map(reference, other, method, reference_coords=x, other_coords=y).time_map
        np.testing.assert_array_equal(got, _refined_map(reference, other, x, y, 2, radius, max_run))
