"""The default method's stages and its warnings (issue 25): the joint weighting, the squared cost, the wave events
of the out-of-sample evaluation, and the notes that a pair may not show the same gesture or may start mid-gesture.

Independent references: closed-form features (known per-joint speeds), synthetic wave curves whose crossings
are exact under linear interpolation, and the public takes whose content is known by eye (a walk is not a wave;
the tired bye keeps its hand raised throughout).
"""

from __future__ import annotations

import sys
import warnings
from pathlib import Path

import numpy as np
import pytest

import stylewarp
from stylewarp.features import (
    MID_GESTURE_OFFSET,
    SAME_GESTURE_SIMILARITY,
    activity_similarity,
    activity_weighted,
    end_pose_offsets,
    joint_activity,
)

sys.path.insert(0, str(Path(__file__).resolve().parents[1] / "benches"))
import phase_events as pe  # noqa: E402

DATA = Path(__file__).parent / "data"
PACKAGE_DATA = Path(stylewarp.__file__).parent / "data"


# ---------------------------------------------------------------------------------------------- joint weighting
def test_activity_weighting_scales_joints_by_the_reference_speed():
    rng = np.random.default_rng(3)
    speeds = np.array([4.0, 1.0, 0.25])  # per joint, RMS norm of the joint's velocity in the reference
    x = np.concatenate([s * rng.standard_normal((200, 3)) / np.sqrt(3) for s in speeds], axis=1)
    y = rng.standard_normal((150, 9))
    measured = np.sqrt(np.mean(np.sum(x.reshape(200, 3, 3) ** 2, axis=2), axis=0))
    for power in (0.5, 1.0, 2.0):
        wx, wy = activity_weighted(x, y, power, group=3)
        # each joint of the reference is multiplied by its own RMS speed to the power: RMS ratios grow by it
        got = np.sqrt(np.mean(np.sum(wx.reshape(200, 3, 3) ** 2, axis=2), axis=0))
        np.testing.assert_allclose(got / got[1], (measured / measured[1]) ** (1 + power), rtol=1e-12)
        # the other take gets the same weights (column ratios to the unweighted take are per-joint constants)
        ratio = (wy / y).reshape(150, 3, 3)
        np.testing.assert_allclose(ratio, np.broadcast_to(ratio[:1, :, :1], ratio.shape), rtol=1e-12)
        np.testing.assert_allclose(ratio[0, :, 0] / ratio[0, 1, 0], (measured / measured[1]) ** power, rtol=1e-12)
        for v in (wx, wy):  # both back to unit mean spread
            assert np.sqrt(np.mean(np.sum(v * v, axis=1))) == pytest.approx(1.0, rel=1e-12)
    wx, wy = activity_weighted(x, y, 0.0)
    assert wx is x and wy is y


def test_activity_weighting_refuses_bad_arguments():
    x = np.ones((10, 6))
    with pytest.raises(stylewarp.StylewarpError, match="power"):
        activity_weighted(x, x, -1.0)
    with pytest.raises(stylewarp.StylewarpError, match="grouped"):
        activity_weighted(x, np.ones((10, 5)), 0.5, group=3)


def test_velocity_parameters_round_trip_and_refuse_bad_values():
    method = stylewarp.Velocity()
    assert method.metric == "sqeuclidean" and method.joint_weight_power == 0.5 and method.refine_passes == 0
    assert "metric='sqeuclidean'" in repr(method) and "joint_weight_power=0.5" in repr(method)
    other = stylewarp.Velocity(metric="euclidean", joint_weight_power=0.0, refine_passes=2)
    assert stylewarp.method_from_dict(other.to_dict()) == other
    with pytest.raises(stylewarp.StylewarpError, match="metric"):
        stylewarp.Velocity(metric="cityblock")
    for bad in (-0.5, float("nan"), 5.0):
        with pytest.raises(stylewarp.StylewarpError, match="joint_weight_power"):
            stylewarp.Velocity(joint_weight_power=bad)


def test_the_stages_change_the_path_on_real_takes():
    reference = stylewarp.read_bvh(PACKAGE_DATA / "dataset-1_bye_normal_001.bvh")
    other = stylewarp.read_bvh(PACKAGE_DATA / "dataset-1_bye_angry_001.bvh")
    maps = {}
    for name, method in {
        "default": stylewarp.Velocity(),
        "euclidean": stylewarp.Velocity(metric="euclidean"),
        "equal joints": stylewarp.Velocity(joint_weight_power=0.0),
    }.items():
        with warnings.catch_warnings():
            warnings.simplefilter("ignore", stylewarp.AlignmentWarning)
            maps[name] = stylewarp.align(reference, other, method=method).time_map
    assert not np.allclose(maps["default"], maps["euclidean"])
    assert not np.allclose(maps["default"], maps["equal joints"])
    for tau in maps.values():
        assert np.all(np.diff(tau) >= 0) and tau[0] >= 0 and tau[-1] <= len(other) - 1


# ---------------------------------------------------------------------------------------------- wave events
def ramp(n, knots):
    t, v = zip(*knots)
    return np.interp(np.arange(n, dtype=float), t, v)


def test_wave_events_are_the_raise_and_lowering_crossings():
    # raise 10 -> 20 from 0 to 10, wave between 8 and 10 at the top, lower from 9 at 70 to 0 at 90
    s = ramp(100, [(0, 0), (10, 0), (20, 10), (30, 8), (40, 10), (50, 8), (60, 9.5), (70, 9), (90, 0), (99, 0)])
    # peak 10: up 20 % at 2 -> frame 12, up 50 % at 5 -> frame 15; down from 10 to the end value 0 likewise
    np.testing.assert_allclose(pe.wave_events(s), [12.0, 15.0, 70 + 20 * 4 / 9, 70 + 20 * 7 / 9 + 0.0], atol=1e-12)
    assert pe.plateau_level(s) < 10.0
    assert pe.peak_choice_shift(s) < pe.WAVE_STABLE_FRAMES and pe.wave_stability(s) is None


def test_a_wave_whose_range_depends_on_its_peak_is_unstable():
    # a slow rise to a low plateau with one short spike: the plateau, not the spike, is the held height
    s = ramp(100, [(0, 0), (5, 0), (45, 4), (50, 10), (52, 4), (80, 4), (95, 0), (99, 0)])
    reason = pe.wave_stability(s)
    assert reason is not None and "unstable" in reason


# ---------------------------------------------------------------------------------------------- notes
def aligned_warnings(reference, other):
    with warnings.catch_warnings(record=True) as caught:
        warnings.simplefilter("always", stylewarp.AlignmentWarning)
        stylewarp.align(reference, other)
    return [str(w.message) for w in caught]


def test_activity_similarity_is_a_cosine():
    a = np.array([1.0, 2.0, 0.0])
    assert activity_similarity(a, 3 * a) == pytest.approx(1.0)
    assert activity_similarity(a, np.array([0.0, 0.0, 5.0])) == pytest.approx(0.0)
    assert activity_similarity(a, np.zeros(3)) == 1.0


def test_a_walk_against_a_wave_is_flagged_and_a_style_pair_is_not():
    bye = stylewarp.read_bvh(PACKAGE_DATA / "dataset-1_bye_normal_001.bvh")
    angry = stylewarp.read_bvh(PACKAGE_DATA / "dataset-1_bye_angry_001.bvh")
    walk = stylewarp.read_bvh(DATA / "dataset-1_walk_normal_001.bvh")
    assert activity_similarity(joint_activity(bye), joint_activity(walk)) < SAME_GESTURE_SIMILARITY
    assert any("different parts of the body" in w for w in aligned_warnings(bye, walk))
    assert activity_similarity(joint_activity(bye), joint_activity(angry)) >= SAME_GESTURE_SIMILARITY
    assert not any("different parts of the body" in w for w in aligned_warnings(bye, angry))


def test_a_take_that_keeps_its_hand_raised_is_said_to_start_mid_gesture():
    bye = stylewarp.read_bvh(PACKAGE_DATA / "dataset-1_bye_normal_001.bvh")
    tired = stylewarp.read_bvh(PACKAGE_DATA / "dataset-1_bye_tired_001.bvh")  # waves with the hand up throughout
    angry = stylewarp.read_bvh(PACKAGE_DATA / "dataset-1_bye_angry_001.bvh")  # raises, waves, lowers
    start, end = end_pose_offsets(bye, tired)
    assert start > MID_GESTURE_OFFSET and end > MID_GESTURE_OFFSET
    assert max(end_pose_offsets(bye, angry)) < MID_GESTURE_OFFSET
    assert end_pose_offsets(bye, bye) == (0.0, 0.0)
    notes = aligned_warnings(bye, tired)
    assert any("middle of the gesture" in w and "starts" in w and "ends" in w for w in notes)
    assert not any("middle of the gesture" in w for w in aligned_warnings(bye, angry))


def test_a_skeleton_without_bone_lengths_aligns_its_eigenposture_velocities(tmp_path):
    # AMASS takes have zero offsets: their joint positions never move, so the default says so and aligns the
    # velocities of the eigenposture coordinates; the truth is the known time change between the two takes
    def take(t):
        poses = np.zeros((len(t), 156))
        for j, (amplitude, frequency) in enumerate([(0.8, 1.0), (0.5, 1.7), (0.3, 2.3), (0.6, 0.7), (0.4, 1.3)]):
            poses[:, 3 * (15 + j) + j % 3] = amplitude * np.sin(frequency * t)
        return poses

    ta, tb = np.linspace(0, 6, 90), 6 * np.linspace(0, 1, 120) ** 1.3
    for name, t in (("a", ta), ("b", tb)):
        np.savez(tmp_path / f"{name}.npz", poses=take(t), trans=np.zeros((len(t), 3)), mocap_framerate=30.0)
    a, b = stylewarp.read_amass(tmp_path / "a.npz"), stylewarp.read_amass(tmp_path / "b.npz")
    with warnings.catch_warnings(record=True) as caught:
        warnings.simplefilter("always", stylewarp.AlignmentWarning)
        result = stylewarp.align(a, b)
    assert any("no bone lengths" in str(w.message) for w in caught)
    truth = np.interp(ta, tb, np.arange(len(tb), dtype=float))  # reference frame i is shown at other frame τ(i)
    assert np.mean(np.abs(result.time_map - truth)) < 1.0
