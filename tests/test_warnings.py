"""Doubtful results are reported in one line each (``MotionAlignment.warnings`` and ``AlignmentWarning``),
and a take at another frame rate is resampled to the reference's rate before aligning."""

from __future__ import annotations

import warnings
from pathlib import Path

import numpy as np
import pytest
from scipy.spatial.transform import Rotation, Slerp

import stylewarp

DATA = Path(__file__).parent / "data" / "bandai"
WAVE = DATA / "dataset-2_wave-right-hand_normal_001.bvh"
WAVE_2 = DATA / "dataset-2_wave-right-hand_normal_002.bvh"


def scipy_resample(motion, times: np.ndarray, frame_time: float):
    """The motion at fractional frames, rotations by scipy's Slerp per joint, positions by np.interp."""
    frames = np.arange(len(motion))
    q = np.stack(
        [Slerp(frames, Rotation.from_quat(motion.quaternions[:, j]))(times).as_quat() for j in range(motion.n_joints)],
        axis=1,
    )
    p = np.stack(
        [[np.interp(times, frames, motion.positions[:, j, a]) for a in range(3)] for j in range(motion.n_joints)],
        axis=0,
    ).transpose(2, 0, 1)
    return motion.with_quaternions(q, positions=p, frame_time=frame_time)


def same_rotations(a: np.ndarray, b: np.ndarray, atol: float) -> bool:
    return bool(np.all(np.abs(np.abs(np.sum(a * b, axis=-1)) - 1.0) < atol))


def test_a_take_at_another_frame_rate_is_resampled_to_the_reference_rate():
    reference = stylewarp.read_bvh(WAVE)
    other30 = stylewarp.read_bvh(WAVE_2)
    # the same take at 60 fps (every second frame interpolated)
    other60 = scipy_resample(other30, np.arange(2 * len(other30) - 1) / 2.0, other30.frame_time / 2)
    with pytest.warns(stylewarp.AlignmentWarning, match="resampled from 60 fps to the reference's 30 fps"):
        result = stylewarp.align(reference, other60)
    expected = scipy_resample(other60, np.arange(len(other30)) * 2.0, other30.frame_time)
    assert len(result.other) == len(other30) and result.other.frame_time == pytest.approx(other30.frame_time)
    assert same_rotations(result.other.quaternions, expected.quaternions, 1e-9)
    np.testing.assert_allclose(result.other.positions, expected.positions, atol=1e-9)
    # and the path is the 30 fps take's
    np.testing.assert_array_equal(result.path, stylewarp.align(reference, other30).path)


def test_a_long_hold_is_reported_with_where_it_is():
    reference = stylewarp.read_bvh(WAVE)
    n = len(reference)
    # the other take freezes for 1.5 s at frame 90, then goes on: classic DTW skips those frames
    times = np.concatenate((np.arange(90), np.full(45, 90.0), np.arange(90, n)))
    other = scipy_resample(reference, times, reference.frame_time)
    result = stylewarp.align(reference, other, method="dtw")
    assert any("skips for 1.5" in w and "at 3.00 s of the reference" in w for w in result.warnings), result.warnings


def test_a_path_at_its_tempo_limit_is_reported():
    reference = stylewarp.read_bvh(WAVE)
    n = len(reference)
    # 2 s of the take played four times slower: beyond what max_run=2 can follow (a tempo ratio of 3)
    times = np.concatenate((np.arange(60), 60 + np.arange(240) / 4.0, np.arange(120, n)))
    other = scipy_resample(reference, times, reference.frame_time)
    result = stylewarp.align(reference, other, method=stylewarp.Dtw(max_run=2))
    assert any("allowed tempo (max_run=2)" in w for w in result.warnings), result.warnings


def test_an_implausible_pair_is_reported():
    reference = stylewarp.read_bvh(WAVE)
    # the other take is only the first second of the gesture (its idle start): nothing else to match
    fragment = reference[:30]
    result = stylewarp.align(reference, fragment, method="dtw")
    assert any("diagonal" in w for w in result.warnings), result.warnings


@pytest.mark.parametrize("other", ["normal_002", "normal_003"])
@pytest.mark.parametrize("gesture", ["raise-up-left-hand"])
def test_control_pairs_give_no_warning(gesture, other):
    with warnings.catch_warnings():
        warnings.simplefilter("error", stylewarp.AlignmentWarning)
        result = stylewarp.align(
            DATA / f"dataset-2_{gesture}_normal_001.bvh", DATA / f"dataset-2_{gesture}_{other}.bvh"
        )
    assert result.warnings == []


def test_the_wave_control_pair_gives_no_warning():
    with warnings.catch_warnings():
        warnings.simplefilter("error", stylewarp.AlignmentWarning)
        assert stylewarp.align(WAVE, WAVE_2).warnings == []
