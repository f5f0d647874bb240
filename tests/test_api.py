"""The public API's contracts: method objects (defaults, equality, dicts), one error hierarchy, one pass over
the data per call, and interoperation with scipy rotations."""

from __future__ import annotations

import inspect
import json
import re
from pathlib import Path

import numpy as np
import pytest
from scipy.spatial.transform import Rotation

import stylewarp
from stylewarp import _core

DATA = Path(__file__).parent / "data" / "bandai"
WAVE = DATA / "dataset-2_wave-right-hand_normal_001.bvh"
WAVE_2 = DATA / "dataset-2_wave-right-hand_normal_002.bvh"

DEFAULT_METHODS = [
    stylewarp.Velocity(),
    stylewarp.Dtw(),
    stylewarp.FastDtw(),
    stylewarp.Adaptive(),
    stylewarp.Adaptive.paper(),
]
SET_METHODS = [
    stylewarp.Dtw(band=7),
    stylewarp.Dtw(max_run=3),
    stylewarp.Dtw(band=4, slope_weight=1.5, slope_weight_mode="accumulated"),
    stylewarp.Dtw(open_end=True, metric="sqeuclidean"),
    stylewarp.FastDtw(radius=12),
    stylewarp.Adaptive(radius=4, max_run=3, compensation_passes=0, compensation_sigma=3.5),
    stylewarp.Adaptive.paper(k0=2.0, increment=0.5, mode="local", radius=6),
    stylewarp.Velocity(features="eigenpostures", rest_share=False, max_run=False, map_sigma=0.0),
    stylewarp.Velocity(velocity_sigma=1.5, rest_share=0.2, refine_passes=0, refine_radius=5, compensation_sigma=4.0),
]


# ---------------------------------------------------------------------------------------------- methods
@pytest.mark.parametrize("method", DEFAULT_METHODS + SET_METHODS, ids=repr)
def test_every_method_round_trips_through_a_dict_and_json(method):
    again = stylewarp.method_from_dict(method.to_dict())
    assert again == method and type(again) is type(method)
    assert type(method).from_dict(json.loads(json.dumps(method.to_dict()))) == method
    assert repr(again) == repr(method)
    assert set(method.to_dict()) - {"method"} <= set(type(method).parameters)


def test_methods_compare_by_their_parameters():
    assert stylewarp.Adaptive() == stylewarp.Adaptive(radius=None)
    assert stylewarp.Adaptive(radius=3) != stylewarp.Adaptive()
    assert stylewarp.Adaptive() != stylewarp.Adaptive.paper()
    assert stylewarp.Dtw() != stylewarp.FastDtw()
    assert stylewarp.Adaptive().schedule == "runs" and stylewarp.Adaptive.paper().schedule == "paper"
    assert type(stylewarp.Dtw()).__module__ == "stylewarp"


def test_method_names_mean_their_defaults():
    for name, cls in (
        ("velocity", stylewarp.Velocity),
        ("dtw", stylewarp.Dtw),
        ("fastdtw", stylewarp.FastDtw),
        ("adaptive", stylewarp.Adaptive),
    ):
        assert _core.as_method(name) == cls()
        assert cls().name == name


def test_a_method_aligns_like_its_sugar_function():
    t = np.linspace(0, 6, 150)
    x, y = np.sin(t), 1.1 * np.sin(t**1.1)
    for method, sugar in [
        (stylewarp.Dtw(max_run=2), stylewarp.dtw(x, y, max_run=2)),
        (stylewarp.FastDtw(radius=3), stylewarp.fastdtw(x, y, radius=3)),
        (stylewarp.Adaptive(radius=5), stylewarp.adaptive_dtw(x, y, radius=5)),
    ]:
        a = method.align(x, y)
        np.testing.assert_array_equal(a.path, sugar.path)
        assert a.cost == sugar.cost


@pytest.mark.parametrize(
    "data, match",
    [
        ({"method": "dtw", "radius": 3}, 'has no parameter "radius"'),
        ({"method": "fastdtw", "max_run": 2}, 'has no parameter "max_run"'),
        ({"method": "adaptive", "k0": 2.0}, 'has no parameter "k0"'),
        ({"method": "adaptive", "schedule": "paper", "max_run": 2}, 'has no parameter "max_run"'),
        ({"method": "adaptive", "schedule": "fast"}, "schedule"),
        ({"method": "sakoe"}, "method"),
        ({"radius": 3}, "method"),
        ({"method": "velocity", "radius": 3}, 'has no parameter "radius"'),
        ({"method": "velocity", "rest_share": 1.5}, "rest_share"),
        ({"method": "velocity", "max_run": 0}, "max_run"),
        ({"method": "velocity", "refine_passes": 101}, "refine_passes"),
        ({"method": "velocity", "features": "angles"}, "features"),
        ({"method": "velocity", "map_sigma": -1.0}, "map_sigma"),
    ],
)
def test_bad_method_dicts_are_refused(data, match):
    with pytest.raises(stylewarp.InvalidInputError, match=match):
        stylewarp.method_from_dict(data)


# ---------------------------------------------------------------------------------------------- errors
EXPECTED_CLASSES = {
    "EmptyInput": stylewarp.InvalidInputError,
    "NonFinite": stylewarp.InvalidInputError,
    "ShapeMismatch": stylewarp.InvalidInputError,
    "InvalidParameter": stylewarp.InvalidInputError,
    "InvalidWindow": stylewarp.InvalidInputError,
    "InvalidQuaternion": stylewarp.InvalidInputError,
    "NotConverged": stylewarp.NotConvergedError,
    "MalformedFile": stylewarp.MalformedFileError,
    "Io": OSError,  # a file the Rust reader or writer cannot open: what Python's open() raises
    "Infeasible": stylewarp.InfeasibleAlignmentError,
    "MemoryLimit": stylewarp.InvalidInputError,
    "OutOfMemory": stylewarp.InvalidInputError,
    "Overflow": stylewarp.InvalidInputError,
    "Unrepresentable": stylewarp.InvalidInputError,
    "Interrupted": KeyboardInterrupt,  # Ctrl-C: the cancelled computation raises what Python's handler does
}


def test_every_core_error_maps_to_its_python_class():
    samples = dict(_core._sample_errors())
    assert set(EXPECTED_CLASSES) == set(samples)
    for variant, error in samples.items():
        assert type(error) is EXPECTED_CLASSES[variant], variant
        if variant not in ("Interrupted", "Io"):
            assert isinstance(error, stylewarp.StylewarpError) and isinstance(error, ValueError)
            assert type(error).__module__ == "stylewarp"


def _bad_calls(tmp_path: Path):
    motion = stylewarp.read_bvh(WAVE)
    x = np.random.default_rng(0).standard_normal((20, 3))
    bad_npz = tmp_path / "bad.npz"
    np.save(tmp_path / "single.npy", np.zeros(3))
    bad_npz.write_bytes(b"not a zip archive")
    return [
        lambda: stylewarp.dtw(x, x, band=-1),
        lambda: stylewarp.dtw(x, x, band=2**64),
        lambda: stylewarp.dtw(x, x, max_run=2, slope_weight=2.0),
        lambda: stylewarp.dtw(x, x, slope_weight_mode="local"),
        lambda: stylewarp.dtw(x, x + 1j),
        lambda: stylewarp.dtw(np.ma.masked_array(x, mask=x > 1), x),
        lambda: stylewarp.dtw(x, x, window=(np.zeros(3, int), np.zeros(3, int))),
        lambda: stylewarp.fastdtw(x, x, radius="3"),
        lambda: stylewarp.adaptive_dtw(x, x, compensation_sigma="wide"),
        lambda: stylewarp.align_batch(None, None),
        lambda: stylewarp.align_batch([x], [x], method=object()),
        lambda: stylewarp.align_batch([x], [x], threads=2**64),
        lambda: stylewarp.Adaptive(max_run=2.5),
        lambda: stylewarp.align(motion, motion, basis="x"),
        lambda: stylewarp.align(motion, motion, method="sakoe"),
        lambda: stylewarp.align(motion, 3),
        lambda: stylewarp.align(motion, DATA),
        lambda: stylewarp.compare_styles(motion, "not a list"),
        lambda: stylewarp.compare_styles(motion, []),
        lambda: stylewarp.read_amass(bad_npz),
        lambda: stylewarp.read_amass(tmp_path / "single.npy"),
        lambda: stylewarp.read_bvh(DATA),
        lambda: stylewarp.linearize(np.zeros((3, 2, 4))),
        lambda: stylewarp.linearize(np.ones((3, 2, 4)) * 1j),
        lambda: stylewarp.Motion.from_arrays(np.zeros((2, 1, 4))),
        lambda: motion.rotation_order("NoSuchJoint"),
        lambda: motion.rotation_order(99),
        lambda: motion["a"],
        lambda: stylewarp.Alignment(np.zeros((0, 2)), 0, 0),
        lambda: stylewarp.warp_motion(motion, [0.0, 1e9]),
        lambda: stylewarp.EigenpostureBasis.fit(motion, n_components=0),
    ]


def test_every_entry_point_raises_a_stylewarp_error_on_bad_input(tmp_path):
    for k, call in enumerate(_bad_calls(tmp_path)):
        with pytest.raises(stylewarp.StylewarpError):
            call()
        assert k >= 0


def test_malformed_files_raise_malformed_file_error(tmp_path):
    bad = tmp_path / "bad.npz"
    bad.write_bytes(b"PK\x03\x04 truncated")
    with pytest.raises(stylewarp.MalformedFileError, match="bad.npz"):
        stylewarp.read_amass(bad)
    bvh = tmp_path / "bad.bvh"
    text = WAVE.read_text()
    assert re.search(r"Frames:\s*\d+", text)
    bvh.write_text(re.sub(r"Frames:\s*(\d+)", "Frames: \u00b2", text, count=1))
    with pytest.raises(stylewarp.MalformedFileError, match="Frames"):
        stylewarp.read_bvh(bvh)
    bvh.write_text(re.sub(r"Frames:\s*(\d+)", "Frames: 18446744073709551616", text, count=1))
    with pytest.raises(stylewarp.MalformedFileError, match="limit"):
        stylewarp.read_bvh(bvh)
    with pytest.raises(FileNotFoundError):
        stylewarp.read_bvh(tmp_path / "missing.bvh")


# ---------------------------------------------------------------------------------------------- one pass
def test_one_align_call_linearizes_each_take_once(monkeypatch):
    calls: list[int] = []
    original = _core.linearize

    def counting(q, means=None):
        calls.append(len(q))
        return original(q, means)

    monkeypatch.setattr(_core, "linearize", counting)
    reference, other = stylewarp.read_bvh(WAVE), stylewarp.read_bvh(WAVE_2)
    result = stylewarp.align(reference, other)
    assert sorted(calls) == sorted([len(reference), len(other)])
    result.residual_energy()
    result.plot()
    result.to_dict()
    # the warped take (reference frame count) once more, for both the energies and the figure
    assert sorted(calls) == sorted([len(reference), len(other), len(reference)])


def test_compare_styles_linearizes_each_take_once(monkeypatch):
    calls: list[int] = []
    original = _core.linearize
    monkeypatch.setattr(_core, "linearize", lambda q, means=None: calls.append(len(q)) or original(q, means))
    reference, other = stylewarp.read_bvh(WAVE), stylewarp.read_bvh(WAVE_2)
    comparison = stylewarp.compare_styles(reference, {"b": other, "c": other})
    assert sorted(calls) == sorted([len(reference), len(other), len(other)])
    comparison.to_dict()
    assert len(calls) == 5  # plus each warped take once


def test_fit_transform_equals_fit_then_transform():
    reference = stylewarp.read_bvh(WAVE)
    basis, coords = stylewarp.EigenpostureBasis.fit_transform(reference, n_components=3)
    np.testing.assert_allclose(coords, stylewarp.EigenpostureBasis.fit(reference, n_components=3).transform(reference))
    assert coords.shape == (len(reference), 3) and basis.n_components_ == 3


# ---------------------------------------------------------------------------------------------- interop
def test_scipy_rotations_are_accepted_where_quaternions_are():
    rng = np.random.default_rng(3)
    rots = Rotation.random(12 * 3, random_state=rng)
    q = rots.as_quat().reshape(12, 3, 4)
    from_array = stylewarp.Motion.from_arrays(q)
    per_joint = [Rotation.from_quat(q[:, j]) for j in range(3)]
    assert np.allclose(stylewarp.Motion.from_arrays(per_joint).quaternions, from_array.quaternions)
    motion = stylewarp.Motion.from_arrays(q)
    flat = Rotation.from_quat(q.reshape(-1, 4))
    assert np.allclose(motion.with_quaternions(flat).quaternions, q)
    features, means = stylewarp.linearize(per_joint)
    expected, _ = stylewarp.linearize(q)
    np.testing.assert_allclose(features, expected, atol=1e-12)
    # the rotation vectors are scipy's, about the means
    mean0 = Rotation.from_quat(means[0])
    np.testing.assert_allclose(features[:, :3], (mean0.inv() * per_joint[0]).as_rotvec(), atol=1e-9)
    again, _ = stylewarp.linearize(per_joint, Rotation.from_quat(means))
    np.testing.assert_allclose(again, features, atol=1e-12)


def test_rotation_order_takes_a_name_or_an_index():
    motion = stylewarp.read_bvh(WAVE)
    name = motion.joint_names[3]
    assert motion.rotation_order(name) == motion.rotation_order(3) != ""
    assert motion.rotation_order(-1) == motion.rotation_order(motion.n_joints - 1)


def test_the_velocity_method_gives_a_valid_path_and_a_smooth_monotone_time_map():
    reference, other = (
        stylewarp.read_bvh(WAVE),
        stylewarp.read_bvh(DATA / "dataset-2_wave-right-hand_exhausted_001.bvh"),
    )
    result = stylewarp.align(reference, other)
    assert result.method == stylewarp.Velocity()
    path, n, m = result.path, len(reference), len(other)
    assert tuple(path[0]) == (0, 0) and tuple(path[-1]) == (n - 1, m - 1)
    steps = np.diff(path, axis=0)
    assert np.all((steps >= 0) & (steps <= 1)) and np.all(steps.sum(axis=1) >= 1)
    tau = result.time_map
    assert tau.shape == (n,) and np.all(np.diff(tau) >= 0) and tau[0] >= 0 and tau[-1] <= m - 1
    np.testing.assert_array_equal(tau, result.alignment.time_map)  # one time map
    np.testing.assert_allclose(
        result.distance,
        np.linalg.norm(result.reference_coords[path[:, 0]] - result.other_coords[path[:, 1]], axis=1).sum(),
    )
    assert len(result.warped) == n


def test_the_velocity_method_recovers_a_known_warp_of_a_real_take():
    from stylewarp.warp import warp_motion

    reference = stylewarp.read_bvh(WAVE)
    n = len(reference)
    m = int(n * 1.3)
    s = np.linspace(0, 1, m)
    tau = (n - 1) * (0.7 * s + 0.3 * s**2)  # other(j) = reference(tau(j)), slerped
    other = warp_motion(reference, tau)
    expected = np.interp(np.arange(n), tau, np.arange(m))  # the reference frame i is other frame tau⁻¹(i)
    error = np.abs(stylewarp.align(reference, other).time_map - expected)
    # at most a frame: at the start the other take idles 1.3× as long as the reference, and the free rest
    # plays in real time, skipping the extra idle frame rather than stretching the idle
    assert error.mean() < 0.5 and error.max() <= 1.0 + 1e-9, (error.mean(), error.max())


def test_align_batch_defaults_to_align_s_method():
    x = np.sin(np.linspace(0, 6, 80))[:, None] * [1.0, 0.5]
    y = np.sin(np.linspace(0, 6, 95) ** 1.05)[:, None] * [1.0, 0.5]
    (default,) = stylewarp.align_batch([x], [y])
    expected = stylewarp.Velocity().align(x, y)
    np.testing.assert_array_equal(default.time_map, expected.time_map)
    assert default.cost == expected.cost
    assert inspect.signature(stylewarp.align_batch).parameters["method"].default == (
        inspect.signature(stylewarp.align).parameters["method"].default)


def test_a_resource_bomb_is_refused_before_allocating(tmp_path):
    # 2000 zero-channel joints × 20 000 frames: 119 KB of text that would need gigabytes as a Motion
    lines = ["HIERARCHY", "ROOT r", "{", "OFFSET 0 0 0", "CHANNELS 1 Xrotation"]
    lines += [f"JOINT j{k}\n{{\nOFFSET 0 0 0\nCHANNELS 0\n}}" for k in range(2000)]
    lines += ["}", "MOTION", "Frames: 20000", "Frame Time: 0.033333"] + ["0"] * 20000
    bomb = tmp_path / "bomb.bvh"
    bomb.write_text("\n".join(lines) + "\n")
    with pytest.raises(stylewarp.MalformedFileError, match="joint-frames"):
        stylewarp.read_bvh(bomb)


def test_compare_styles_gives_each_take_the_alignment_align_gives_it():
    reference = stylewarp.read_bvh(WAVE)
    takes = {
        "b": stylewarp.read_bvh(WAVE_2),
        "c": stylewarp.read_bvh(DATA / "dataset-2_wave-right-hand_exhausted_001.bvh"),
    }
    comparison = stylewarp.compare_styles(reference, takes)
    for name, take in takes.items():
        alone = stylewarp.align(reference, take)
        np.testing.assert_array_equal(comparison.alignments[name].time_map, alone.time_map)
        np.testing.assert_array_equal(comparison.alignments[name].path, alone.path)
