"""The repetition-aware method (`stylewarp.Repetitions`): skips and repeats of whole cycles on synthetic
series built from one cycle, the method object, and a real walk pair (no visible splice)."""

from __future__ import annotations

import json
import warnings
from pathlib import Path

import numpy as np
import pytest

import stylewarp
from stylewarp._repetitions import repetition_alignment, repetition_inputs
from stylewarp.cli import main
from stylewarp.features import hip_relative_positions

DATA = Path(__file__).parent / "data"
PERIOD, REST = 20, 15


def cycle_take(n_cycles: int, seed: int) -> np.ndarray:
    """``n_cycles`` repetitions of one cycle of PERIOD frames between two rests of REST frames, with noise."""
    t = np.arange(n_cycles * PERIOD + 1) / PERIOD * 2 * np.pi
    c = np.stack((np.sin(t) + 0.4 * np.sin(2 * t + 0.5), np.cos(t) ** 3 - 1, 0.5 * np.sin(3 * t)), axis=1)
    c = np.concatenate((np.repeat(c[:1], REST, axis=0), c, np.repeat(c[-1:], REST, axis=0)))
    return c + 0.01 * np.random.default_rng(seed).standard_normal(c.shape)


def phase(frame: np.ndarray) -> np.ndarray:
    return np.mod(np.asarray(frame) - REST, PERIOD)


def phase_error(tau: np.ndarray, rows: np.ndarray) -> np.ndarray:
    d = np.abs(phase(tau[rows]) - phase(rows))
    return np.minimum(d, PERIOD - d)


def test_three_cycles_against_five_skip_two_whole_cycles():
    x, y = cycle_take(3, 0), cycle_take(5, 1)
    a = stylewarp.Repetitions().align(x, y)
    assert isinstance(a, stylewarp.RepetitionAlignment)
    assert a.cycles.found and abs(a.cycles.period - PERIOD) <= 1
    # one forward jump over exactly two whole cycles, at a cycle boundary of y
    assert len(a.jumps) == 1
    row, frm, to = a.jumps[0]
    assert to - frm - 1 == 2 * PERIOD
    assert frm + 1 in a.cycles.boundaries and to in a.cycles.boundaries
    report = a.cycle_report()
    assert [c["status"] for c in report].count("skipped") == 2
    assert all(c["status"] != "repeated" for c in report)
    # the three cycles of x are matched one to one: every frame of x inside its cycles lands on the same phase
    # of y, one frame of y per frame of x
    tau = a.time_map
    rows = np.arange(REST, REST + 3 * PERIOD)
    assert phase_error(tau, rows).max() <= 1.0
    steps = np.diff(tau[rows])
    steps = np.delete(steps, np.flatnonzero(rows[:-1] == row - 1))
    assert np.allclose(steps, 1.0, atol=0.35)
    stats = a.statistics()
    assert stats["jump_steps"] == 1 and stats["n_steps"] == len(a.path) - 1


def test_five_cycles_against_three_repeat_two_cycles():
    x, y = cycle_take(5, 2), cycle_take(3, 3)
    a = stylewarp.Repetitions().align(x, y)
    visits = a.cycle_visits()
    assert visits.sum() - len(visits) == 2  # two extra traversals
    assert all(c["status"] in ("matched", "repeated") for c in a.cycle_report())
    assert len(a.jumps) >= 1 and np.all(a.jumps[:, 2] < a.jumps[:, 1])  # backward jumps only
    tau = a.time_map
    rows = np.arange(REST, REST + 5 * PERIOD)
    assert phase_error(tau, rows).max() <= 1.0


def test_equal_cycle_counts_do_not_jump():
    x, y = cycle_take(4, 4), cycle_take(4, 5)
    a = stylewarp.Repetitions().align(x, y)
    assert len(a.jumps) == 0
    assert all(c["status"] == "matched" for c in a.cycle_report())


def test_a_series_without_cycles_is_aligned_without_jumps():
    rng = np.random.default_rng(0)
    x, y = np.cumsum(rng.standard_normal((80, 2)), axis=0), np.cumsum(rng.standard_normal((90, 2)), axis=0)
    a = stylewarp.Repetitions(rest_share=0).align(x, y)
    assert not a.cycles.found and len(a.jumps) == 0 and a.cycle_report() == []
    assert len(a.cycle_visits()) == 0 and "cycle_threshold" in a.cycles.reason
    plain = stylewarp.dtw(stylewarp.features.gaussian_velocity(x), stylewarp.features.gaussian_velocity(y))
    assert np.array_equal(a.path, plain.path)


def test_method_object():
    m = stylewarp.Repetitions(jump_penalty=3, slope_weight=1.5)
    assert m.name == "repetitions" and m.jump_penalty == 3.0 and m.slope_weight == 1.5
    assert stylewarp.method_from_dict(m.to_dict()) == m
    assert set(m.to_dict()) == {"method", *stylewarp.Repetitions.parameters}
    assert "jump_penalty=3" in repr(m)
    assert stylewarp._core.as_method("repetitions") == stylewarp.Repetitions()
    for kwargs, name in [
        ({"jump_penalty": -1}, "jump_penalty"),
        ({"slope_weight": 0.5}, "slope_weight"),
        ({"min_period": 0}, "min_period"),
        ({"max_period": 0.1}, "max_period"),
        ({"cycle_threshold": 1.0}, "cycle_threshold"),
        ({"map_sigma": "x"}, "map_sigma"),
        ({"rest_share": 1.0}, "rest_share"),
        ({"splice_blend": -1}, "splice_blend"),
    ]:
        with pytest.raises(stylewarp.InvalidInputError, match=name):
            stylewarp.Repetitions(**kwargs)
    with pytest.raises(stylewarp.InvalidInputError, match="parallel engine"):
        stylewarp.align_batch([np.zeros((5, 2))], [np.zeros((5, 2))], method=m)  # type: ignore[arg-type]
    with pytest.raises(stylewarp.InvalidInputError, match="boundaries"):
        stylewarp._core.jump_dtw(np.zeros((4, 1)), np.zeros((5, 1)), np.array([0, 9]), 1.0, 1.0)


def largest_pose_change(motion) -> float:
    rel = hip_relative_positions(motion, heading=False)
    return float(np.linalg.norm(np.diff(rel, axis=0), axis=2).mean(axis=1).max())


def test_real_walks_with_different_stride_counts_splice_invisibly():
    reference = stylewarp.read_bvh(DATA / "dataset-1_walk_normal_001.bvh")
    other = stylewarp.read_bvh(DATA / "dataset-1_walk_happy_002.bvh")
    with warnings.catch_warnings():
        warnings.simplefilter("ignore", stylewarp.AlignmentWarning)
        result = stylewarp.align(reference, other, method="repetitions")
    a = result.alignment
    assert isinstance(a, stylewarp.RepetitionAlignment) and a.cycles.found
    # the reference has more strides than the other take: some cycle is repeated, none skipped
    assert len(a.jumps) >= 1
    assert any(c["status"] == "repeated" for c in a.cycle_report())
    # every jump leaves a cycle end for a cycle start
    b = a.cycles.boundaries
    for _, frm, to in a.jumps:
        assert frm + 1 in b and to in b
    # no visible splice: the warped take changes pose between frames no more than the takes themselves
    own = max(largest_pose_change(reference), largest_pose_change(other))
    assert largest_pose_change(result.warped) <= 1.5 * own
    rel = hip_relative_positions(result.warped, heading=False)
    change = np.linalg.norm(np.diff(rel, axis=0), axis=2).mean(axis=1)
    for row in a.jumps[:, 0]:
        assert change[row - 1] <= own  # the step into the jump's row
    # cut without the cross-fade, the warped take is the plain resampling at the map (but for the root)
    cut = a.warp_motion(other, frame_time=float(reference.frame_time), blend=0)
    plain = stylewarp.warp_motion(other, result.time_map, frame_time=float(reference.frame_time))
    assert np.allclose(cut.quaternions, plain.quaternions)
    # the root walks on across a backward jump instead of stepping back (the ground-plane displacement per
    # frame stays within the other take's own)
    root = np.asarray(result.warped.positions)[:, 0, [0, 2]]
    own_root = np.asarray(other.positions)[:, 0, [0, 2]]
    assert np.linalg.norm(np.diff(root, axis=0), axis=1).max() <= 1.5 * np.linalg.norm(
        np.diff(own_root, axis=0), axis=1
    ).max()
    assert len(result.warped) == len(reference)
    # compare_styles runs the method pair by pair
    with warnings.catch_warnings():
        warnings.simplefilter("ignore", stylewarp.AlignmentWarning)
        report = stylewarp.compare_styles(reference, {"happy": other}, method=stylewarp.Repetitions())
    assert np.array_equal(report.alignments["happy"].time_map, result.time_map)


def test_cli_align_reports_the_cycles(tmp_path):
    out = tmp_path / "r.json"
    code = main([
        "align", str(DATA / "dataset-1_walk_normal_001.bvh"), str(DATA / "dataset-1_walk_happy_002.bvh"),
        "--method", "repetitions", "--json", str(out),
    ])
    assert code == 0
    data = json.loads(out.read_text())
    assert data["method"]["method"] == "repetitions"
    statuses = [c["status"] for c in data["cycles"]]
    assert "repeated" in statuses and len(data["jumps"]) >= 1
    detection = data["cycle_detection"]
    assert detection["found"] is True and detection["reason"] == "" and 0.8 < detection["period_seconds"] < 1.4
    # the tempo statistics leave out the splices: no negative tempo at a backward jump
    assert data["tempo"]["min"] > 0


def test_a_min_period_under_two_frames_is_clamped_not_refused():
    # Repetitions validates periods in seconds; at 30 fps 0.05 s is 1.5 frames, below the 2 a cycle needs:
    # the take path clamps to 2 frames as the plain-series path does, instead of refusing every take.
    walk = stylewarp.read_bvh(DATA / "dataset-1_walk_normal_001.bvh")
    happy = stylewarp.read_bvh(DATA / "dataset-1_walk_happy_002.bvh")
    result = stylewarp.align(walk, happy, method=stylewarp.Repetitions(min_period=0.05))
    assert len(result.time_map) == len(walk)


def test_cycles_refuses_arguments_that_are_not_numbers():
    walk = stylewarp.read_bvh(DATA / "dataset-1_walk_normal_001.bvh")
    for bad in ({"min_period": "a"}, {"cycle_threshold": "0.3"}, {"min_cycles": "2"}):
        with pytest.raises(stylewarp.InvalidInputError):
            stylewarp.cycles(walk, **bad)


def test_cli_align_says_why_a_one_shot_gesture_has_no_cycles(tmp_path):
    raise_hand = DATA / "bandai" / "dataset-2_raise-up-left-hand_normal_00{}.bvh"
    out = tmp_path / "r.json"
    code = main([
        "align", str(raise_hand).format(1), str(raise_hand).format(2), "--method", "repetitions", "--json", str(out),
    ])
    assert code == 0
    data = json.loads(out.read_text())
    assert data["cycle_detection"]["found"] is False and data["cycle_detection"]["reason"]
    assert data["cycles"] == [] and data["jumps"] == []


def test_precomputed_inputs_must_match_the_method():
    walk = stylewarp.read_bvh(DATA / "dataset-1_walk_normal_001.bvh")
    happy = stylewarp.read_bvh(DATA / "dataset-1_walk_happy_002.bvh")
    basis = stylewarp.EigenpostureBasis.fit(walk, whiten=False)
    x, y = basis.transform(walk), basis.transform(happy)
    inputs = repetition_inputs(stylewarp.Repetitions(), walk, happy)
    # the inputs serve every jump penalty (the study of benches/eval_repetitions_out_of_sample.py relies on it)
    for penalty in (4.0, 16.0):
        method = stylewarp.Repetitions(jump_penalty=penalty)
        reused = repetition_alignment(method, walk, happy, basis, x, y, inputs=inputs)
        with warnings.catch_warnings():
            warnings.simplefilter("ignore", stylewarp.AlignmentWarning)
            direct = stylewarp.align(walk, happy, method=method, basis=basis)
        assert np.array_equal(reused.time_map, direct.time_map)
    with pytest.raises(stylewarp.InvalidInputError, match="cycle_threshold"):
        repetition_alignment(stylewarp.Repetitions(cycle_threshold=0.5), walk, happy, basis, x, y, inputs=inputs)
