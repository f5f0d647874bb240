"""Cycle detection (`stylewarp.cycles`): known periods of synthetic series, none for one-shot gestures, and the
wave cycles of real takes against the period of the waving hand's own rotation (an independent signal)."""

from __future__ import annotations

import inspect
from pathlib import Path

import numpy as np
import pytest
from scipy.ndimage import gaussian_filter1d, uniform_filter1d
from scipy.signal import find_peaks
from scipy.spatial.transform import Rotation

import stylewarp
from stylewarp.cycles import Cycles, cycles_of_series

DATA = Path(__file__).parent / "data"


def periodic_series(period: float, n: int, seed: int = 0, noise: float = 0.02) -> np.ndarray:
    """A 3-D series repeating one non-sinusoidal cycle of ``period`` frames, with a slow drift and noise."""
    rng = np.random.default_rng(seed)
    t = np.arange(n) / period * 2 * np.pi
    x = np.stack((np.sin(t) + 0.4 * np.sin(2 * t + 0.5), np.cos(t) ** 3, 0.5 * np.sin(3 * t)), axis=1)
    drift = np.linspace(0, 1.5, n)[:, None]
    return x + drift + noise * rng.standard_normal(x.shape)


@pytest.mark.parametrize("period", [12, 20, 31.5])
def test_finds_the_known_period_of_a_synthetic_series(period):
    n = int(7.3 * period)
    found = cycles_of_series(periodic_series(period, n), 5, 60)
    assert isinstance(found, Cycles)
    assert abs(found.period - period) <= 1.0
    gaps = np.diff(found.boundaries)
    assert np.all(np.abs(gaps - period) <= 0.25 * period + 1)
    # every whole cycle that fits in the series is found, but for one at each end whose pose is distorted by
    # the edge of the high-pass
    assert len(found) >= int(n / period) - 2
    # the boundaries are the same phase of the cycle: similar poses
    series = periodic_series(period, n, noise=0.0)
    poses = series[found.boundaries] - np.linspace(0, 1.5, n)[found.boundaries][:, None]
    assert np.max(np.linalg.norm(poses - poses[0], axis=1)) < 0.4
    assert 0.9 <= found.strength <= 1.0


def test_a_periodic_stretch_inside_rest_is_found_where_it_is():
    period, rest = 16, 60
    wave = periodic_series(period, 5 * period)
    x = np.concatenate((np.repeat(wave[:1], rest, axis=0), wave, np.repeat(wave[-1:], rest, axis=0)))
    found = cycles_of_series(x, 5, 60)
    assert found.found and abs(found.period - period) <= 1
    assert found.boundaries[0] >= rest - period // 2 and found.boundaries[-1] <= rest + 5 * period + period // 2
    assert len(found) >= 4


def test_noise_and_a_random_walk_are_not_rhythmic():
    rng = np.random.default_rng(3)
    for series in (rng.standard_normal((300, 4)), np.cumsum(rng.standard_normal((300, 4)), axis=0)):
        found = cycles_of_series(series, 5, 60)
        assert isinstance(found, Cycles) and not found.found and not found
        assert len(found) == 0 and found.boundaries.size == 0 and found.starts.size == 0
        assert np.all(found.cycle_of(np.arange(300)) == -1)
        assert found.reason and "found=False" in repr(found)


@pytest.mark.parametrize("k", [1, 2, 3])
def test_a_one_shot_gesture_has_no_cycles(k):
    take = stylewarp.read_bvh(DATA / "bandai" / f"dataset-2_raise-up-left-hand_normal_00{k}.bvh")
    found = stylewarp.cycles(take)
    assert not found.found and len(found) == 0 and found.reason


def hand_period(take, joint: str) -> tuple[float, np.ndarray]:
    """The waving period from the peaks of the hand's own local rotation (scipy rotation vectors, high-passed):
    the median spacing and the peak frames."""
    j = list(take.joint_names).index(joint)
    rv = Rotation.from_quat(take.quaternions[:, j]).as_rotvec()
    hp = rv - gaussian_filter1d(rv, 6, axis=0, mode="nearest")
    s = hp[:, int(np.argmax(hp.var(axis=0)))]
    peaks, _ = find_peaks(s, prominence=0.25 * np.ptp(s))
    return float(np.median(np.diff(peaks))), peaks


@pytest.mark.parametrize(
    "path, joint",
    [
        (DATA / "dataset-1_bye_normal_001.bvh", "Hand_R"),
        (DATA / "dataset-1_byebye_normal_001.bvh", "Hand_R"),
        (DATA / "bandai" / "dataset-2_wave-right-hand_normal_001.bvh", "LowerArm_R"),
    ],
)
def test_finds_the_wave_cycles_of_real_takes(path, joint):
    take = stylewarp.read_bvh(path)
    found = stylewarp.cycles(take)
    assert found.found, f"no cycles found in a wave: {found.reason}"
    period, peaks = hand_period(take, joint)
    assert abs(found.period - period) <= 0.15 * period, (found.period, period)
    assert len(found) >= 4
    # the cycles lie where the hand waves (within a period of its first and last peak)
    assert found.boundaries[0] >= peaks[0] - period and found.boundaries[0] <= peaks[-1]
    assert found.period_seconds == pytest.approx(found.period * take.frame_time)


def test_walk_cycles_are_strides():
    take = stylewarp.read_bvh(DATA / "dataset-1_walk_normal_001.bvh")
    found = stylewarp.cycles(take)
    assert found.found and found.reason == "" and len(found) >= 5
    # a stride (two steps) lasts about a second; the cycle map covers every frame inside the cycles once
    assert 0.8 < found.period_seconds < 1.4
    inside = found.cycle_of(np.arange(len(take)))
    assert np.all(np.diff(inside[inside >= 0]) >= 0)
    assert (inside >= 0).sum() == found.boundaries[-1] - found.boundaries[0]


def test_bad_parameters_are_named():
    x = periodic_series(10, 100)
    for kwargs, word in [
        ({"min_period": 1}, "min_period"),
        ({"max_period": 4}, "max_period"),
        ({"cycle_threshold": 1.5}, "cycle_threshold"),
        ({"min_cycles": 1}, "min_cycles"),
    ]:
        args = {"min_period": 5, "max_period": 40, **kwargs}
        with pytest.raises(stylewarp.InvalidInputError, match=word):
            cycles_of_series(x, **args)
    with pytest.raises(stylewarp.InvalidInputError, match="non-finite"):
        cycles_of_series(np.full((50, 2), np.nan), 5, 20)
    with pytest.raises(stylewarp.InvalidInputError):
        stylewarp.cycles(42)


def test_a_weak_rhythm_is_refused_below_cycle_threshold_with_the_reason():
    # a known period under strong noise: the autocorrelation at the period drops well below a clean series' 1;
    # a threshold above it refuses the take and says why, one below it finds the period
    x = periodic_series(20, 200, noise=0.5)
    weak = cycles_of_series(x, 5, 60, cycle_threshold=0.1)
    assert weak.found and abs(weak.period - 20) <= 1 and weak.strength < 0.8
    refused = cycles_of_series(x, 5, 60, cycle_threshold=min(0.99, weak.strength + 0.05))
    assert not refused.found and "cycle_threshold" in refused.reason
    assert refused.period == weak.period and refused.strength == pytest.approx(weak.strength)


def test_the_defaults_are_those_of_repetitions():
    defaults = stylewarp.Repetitions()
    signature = inspect.signature(stylewarp.cycles)
    for name in ("min_period", "max_period", "cycle_threshold"):
        assert signature.parameters[name].default is None  # no second copy of the Rust default
    take = stylewarp.read_bvh(DATA / "dataset-1_walk_normal_001.bvh")
    implicit = stylewarp.cycles(take)
    explicit = stylewarp.cycles(
        take, min_period=defaults.min_period, max_period=defaults.max_period, cycle_threshold=defaults.cycle_threshold
    )
    assert np.array_equal(implicit.boundaries, explicit.boundaries) and implicit.period == explicit.period
    # a period range that excludes the stride (about 33 frames at 30 fps) finds no stride
    short = stylewarp.cycles(take, max_period=0.5)
    assert not short.found or short.period < 0.5 / take.frame_time + 1


def test_threshold_is_the_deprecated_name_of_cycle_threshold():
    x = periodic_series(20, 200, noise=0.5)
    with pytest.warns(DeprecationWarning, match="cycle_threshold"):
        old = cycles_of_series(x, 5, 60, threshold=0.1)
    assert np.array_equal(old.boundaries, cycles_of_series(x, 5, 60, cycle_threshold=0.1).boundaries)
    take = stylewarp.read_bvh(DATA / "dataset-1_walk_normal_001.bvh")
    with pytest.warns(DeprecationWarning):
        assert stylewarp.cycles(take, threshold=0.3).found
    with pytest.raises(stylewarp.InvalidInputError, match="cycle_threshold only"):
        stylewarp.cycles(take, cycle_threshold=0.3, threshold=0.3)


def test_bad_boundaries_are_refused():
    for bounds, word in ([[5], "at least two"], [[5, 5, 9], "increasing"]):
        with pytest.raises(stylewarp.InvalidInputError, match=word):
            Cycles(np.array(bounds), 4.0, 0.9)
    with pytest.raises(stylewarp.InvalidInputError, match="reason"):
        Cycles(np.zeros(0, dtype=np.int64), 4.0, 0.9)


def _reflected_high_pass(c: np.ndarray, lag: int) -> np.ndarray:
    """The cycle finder's high-pass written with scipy: the series point-reflected about its end values over
    ``1.5 · lag`` frames, minus its ``gaussian_filter1d`` of ``lag / 2`` frames (mode "nearest")."""
    n = len(c)
    pad = min(n - 1, int(1.5 * lag) + 1)
    head = np.array([2 * c[0] - c[k] for k in range(pad, 0, -1)])
    tail = np.array([2 * c[-1] - c[n - 2 - k] for k in range(pad)])
    padded = np.concatenate((head, c, tail))
    return c - gaussian_filter1d(padded, lag / 2, axis=0, mode="nearest")[pad : pad + n]


@pytest.mark.parametrize("lag", [3, 8, 21])
def test_the_high_pass_is_scipys_gaussian_of_the_reflected_series(lag):
    x = periodic_series(17, 150)
    assert np.allclose(stylewarp._core.cycle_high_pass(x, lag), _reflected_high_pass(x, lag), rtol=0, atol=1e-12)
    # a linear drift is removed up to the ends (but for the Gaussian's tail beyond the 1.5-lag reflection:
    # at most a few 1e-5 of the drift's range)
    ramp = np.linspace(0.0, 5.0, 90)[:, None]
    assert np.max(np.abs(stylewarp._core.cycle_high_pass(ramp, lag))) < 1e-4 * 5.0


@pytest.mark.parametrize("size", [1, 2, 5, 16, 40])
def test_the_moving_average_is_scipys_uniform_filter(size):
    v = np.random.default_rng(size).standard_normal(64)
    assert np.allclose(stylewarp._core.uniform_filter(v, size), uniform_filter1d(v, size, mode="nearest"), atol=1e-12)


def test_the_autocorrelation_is_the_brute_force_sum_over_frame_pairs():
    x = periodic_series(13, 120, noise=0.1)
    lags = [4, 9, 13, 26, 40]
    rho = stylewarp._core.cycle_autocorrelation(x, lags)
    for lag, value in zip(lags, rho):
        h = _reflected_high_pass(x, lag)
        num = sum(float(h[t] @ h[t + lag]) for t in range(len(h) - lag))
        a = sum(float(h[t] @ h[t]) for t in range(len(h) - lag))
        b = sum(float(h[t + lag] @ h[t + lag]) for t in range(len(h) - lag))
        assert value == pytest.approx(num / np.sqrt(a * b), abs=1e-12)
    # the period of the series is where the autocorrelation peaks
    assert lags[int(np.argmax(rho))] == 13
