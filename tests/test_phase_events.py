"""The phase-event detector of benches/phase_events.py and the velocity pipeline it judges (issue 11).

Independent references: synthetic rise-and-fall curves whose crossings are known in closed form (piecewise
linear, so linear interpolation is exact; a Gaussian bump, crossings ``c ± w·sqrt(-2 ln f)``), and a real take
resampled by a known monotone warp with scipy's Slerp: its events must map onto the copy's own events.
"""

from __future__ import annotations

import sys
from pathlib import Path

import numpy as np
import pytest
from scipy.ndimage import gaussian_filter1d
from scipy.spatial.transform import Rotation, Slerp

import stylewarp
from stylewarp._smoothing import smooth_time_map, span_time_map
from stylewarp._velocity import compensate_style, velocity_time_map
from stylewarp.features import active_span, gaussian_velocity, hip_relative_positions, position_velocity_features

sys.path.insert(0, str(Path(__file__).resolve().parents[1] / "benches"))
import phase_events as pe  # noqa: E402

WAVE = Path(__file__).parent / "data" / "bandai" / "dataset-2_wave-right-hand_normal_001.bvh"


def ramp_curve(n, knots):
    """Piecewise-linear curve through ``(frame, value)`` knots, sampled at integer frames."""
    t, v = zip(*knots)
    return np.interp(np.arange(n), t, v)


# ---------------------------------------------------------------------------------------------- events
def test_piecewise_linear_crossings_are_exact():
    # rest at 0 to frame 10, rise to 1 at frame 27, plateau to 50, fall to 0.2 at 79, rest to the end.
    s = ramp_curve(90, [(0, 0.0), (10, 0.0), (27, 1.0), (50, 1.0), (79, 0.2), (89, 0.2)])
    events = pe.phase_events(s)
    up = [10 + 17 * f for f in (0.2, 0.5, 0.8)]
    # down: level 0.2 + f·0.8 is crossed on the fall 50 → 79 at 50 + 29·(1 − f)
    down = [50 + 29 * (1 - f) for f in (0.8, 0.5, 0.2)]
    np.testing.assert_allclose(events, up + down, atol=1e-9)


def test_first_crossing_up_and_last_crossing_down():
    # a hesitant rise: a bump to 0.6, a dip to 0.4, then the full rise; a fall with a rebound from 0.3 to 0.55.
    s = ramp_curve(
        100, [(0, 0.0), (10, 0.6), (15, 0.4), (25, 1.0), (50, 1.0), (60, 0.3), (65, 0.55), (80, 0.0), (99, 0.0)]
    )
    events = pe.phase_events(s)
    assert events[0] == pytest.approx(10 * 0.2 / 0.6)  # 20 %: first reached on the bump
    assert events[1] == pytest.approx(10 * 0.5 / 0.6)  # 50 %: also on the bump
    assert events[2] == pytest.approx(15 + 10 * (0.8 - 0.4) / 0.6)  # 80 %: only on the final rise
    assert events[3] == pytest.approx(50 + 10 * 0.2 / 0.7)  # 80 % down: the fall 50 → 60 (1.0 → 0.3)
    # 50 % and 20 % down: the last crossings, on the fall after the rebound (65 → 80, 0.55 → 0)
    assert events[4] == pytest.approx(65 + 15 * (0.55 - 0.5) / 0.55)
    assert events[5] == pytest.approx(65 + 15 * (0.55 - 0.2) / 0.55)


def test_gaussian_bump_crossings():
    t = np.arange(401) / 2.0  # half-frame sampling of a smooth bump over 0..200, symmetric about c
    c, w = 100.0, 15.0
    s = np.exp(-0.5 * ((t - c) / w) ** 2)
    s -= s[0]  # start and end levels exactly 0 (symmetric about c)
    s /= s.max()
    events = pe.phase_events(s) / 2.0
    g0 = np.exp(-0.5 * (c / w) ** 2)
    for k, f in enumerate((0.2, 0.5, 0.8)):
        d = w * np.sqrt(-2 * np.log(f * (1 - g0) + g0))
        assert events[k] == pytest.approx(c - d, abs=0.02)
        assert events[5 - k] == pytest.approx(c + d, abs=0.02)


@pytest.mark.parametrize(
    "knots, reason",
    [
        ([(0, 1.0), (30, 0.0), (59, 0.0)], "first frame"),
        ([(0, 0.0), (59, 1.0)], "last frame"),
        ([(0, 0.0), (20, 1.0), (40, 0.7), (59, 0.7)], "half as far"),
        ([(0, 0.5), (10, 0.0), (20, 1.0), (59, 0.0)], "already raised"),
        ([(0, 0.0), (20, 1.0), (40, 0.0), (50, 0.4), (59, 0.4)], "still raised"),
    ],
)
def test_takes_without_one_clear_rise_and_fall_drop_out(knots, reason):
    s = ramp_curve(60, knots)
    assert reason in pe.qualification(s)
    with pytest.raises(ValueError, match="no phase events"):
        pe.phase_events(s)


def test_a_clear_rise_and_fall_qualifies():
    assert pe.qualification(ramp_curve(60, [(0, 0.1), (10, 0.0), (25, 1.0), (45, 0.05), (59, 0.0)])) is None


def test_moving_mask_finds_the_moving_frames():
    pos = np.zeros((60, 3, 3))
    pos[20:40, :, 0] = np.arange(20)[:, None] * 1.0  # moves at 1 unit per frame from 20 to 39
    pos[40:, :, 0] = 19.0
    moving = pe.moving_mask(pos)
    assert not moving[:19].any() and moving[21:39].all() and not moving[41:].any()


def test_scalar_kind_and_scalar_on_a_real_wave():
    take = stylewarp.read_bvh(WAVE)
    assert pe.scalar_kind(take, "wave-right-hand") == "right"
    assert pe.scalar_kind(take, "bow") == "bow"
    s = pe.gesture_scalar(take, "right")
    assert s.shape == (len(take),) and pe.qualification(s) is None


# ---------------------------------------------------------------------------------------------- known warps
def warped_copy(take, tau):
    """The take resampled at fractional frames ``tau`` with scipy's Slerp (rotations) and np.interp
    (translations): ``copy(j) = take(tau(j))``."""
    q = np.empty((len(tau), take.n_joints, 4))
    for j in range(take.n_joints):
        q[:, j] = Slerp(np.arange(len(take)), Rotation.from_quat(take.quaternions[:, j]))(tau).as_quat()
    flat = take.positions.reshape(len(take), -1)
    pos = np.stack([np.interp(tau, np.arange(len(take)), c) for c in flat.T], axis=1)
    return take.with_quaternions(q, positions=pos.reshape(len(tau), take.n_joints, 3))


@pytest.fixture(scope="module")
def wave_pair():
    take = stylewarp.read_bvh(WAVE)
    n = len(take)
    m = int(round(1.3 * n))
    u = np.linspace(0.0, 1.0, m)
    tau = (n - 1) * (u + 0.08 * np.sin(2 * np.pi * u) / (2 * np.pi) * 2)  # smooth, monotone, tempo 0.7–1.5×
    assert np.all(np.diff(tau) > 0)
    return take, warped_copy(take, tau)


@pytest.mark.parametrize("method", ["candidate", "dtw", "adaptive"])
def test_events_of_a_warped_copy_map_within_a_frame(wave_pair, method):
    take, copy = wave_pair
    kind = pe.scalar_kind(take, "wave-right-hand")
    ref_events = pe.phase_events(pe.gesture_scalar(take, kind))
    copy_events = pe.phase_events(pe.gesture_scalar(copy, kind))
    if method == "candidate":
        time_map = velocity_time_map(take, copy).time_map
    else:
        time_map = stylewarp.align(take, copy, method=method).time_map
    mapped = np.interp(ref_events, np.arange(len(take)), time_map)
    assert np.max(np.abs(mapped - copy_events)) < 1.0


# ---------------------------------------------------------------------------------------------- pipeline parts
def test_gaussian_velocity_of_a_ramp_is_constant_and_unit_spread():
    x = np.outer(np.arange(50.0), [3.0, -4.0])
    v = gaussian_velocity(x, sigma=2.0)
    np.testing.assert_allclose(v[10:40], np.tile(v[25], (30, 1)), atol=1e-9)  # constant inside
    assert v[25, 1] / v[25, 0] == pytest.approx(-4.0 / 3.0)
    assert np.mean(np.sum(v * v, axis=1)) == pytest.approx(1.0)  # unit mean spread over all frames
    raw = gaussian_velocity(x, sigma=2.0, normalize=False)
    np.testing.assert_allclose(raw[10:40], np.tile([3.0, -4.0], (30, 1)), rtol=1e-3)  # sampled kernel


def test_position_features_ignore_the_facing_direction():
    take = stylewarp.read_bvh(WAVE)[:60]
    turn = Rotation.from_euler("y", 70, degrees=True)
    q = take.quaternions.copy()
    q[:, 0] = (turn * Rotation.from_quat(q[:, 0])).as_quat()  # the root turned by 70° about the vertical
    pos = take.positions.copy()
    pos[:, 0] = turn.apply(pos[:, 0])
    turned = take.with_quaternions(q, positions=pos)
    np.testing.assert_allclose(hip_relative_positions(turned), hip_relative_positions(take), atol=1e-6)
    np.testing.assert_allclose(position_velocity_features(turned), position_velocity_features(take), atol=1e-6)


def test_smooth_time_map_keeps_straight_maps_and_ends():
    straight = np.linspace(3.0, 80.0, 40)
    np.testing.assert_allclose(smooth_time_map(straight, 8.0), straight, atol=1e-9)
    stairs = np.repeat(np.arange(20.0), 3)  # a staircase: holds of 3 frames
    out = smooth_time_map(stairs, 4.0, m=20)
    assert out[0] == pytest.approx(0.0) and out[-1] == pytest.approx(19.0)
    assert np.all(np.diff(out) >= 0)
    assert np.max(np.diff(out)) < 0.5  # the stairs' jumps of 1 are spread evenly (true tempo 1/3)


def test_span_time_map_plays_rests_at_tempo_one():
    # reference active 10..29 (40 frames); its map on the other (60 frames) covers other frames 25..44
    core = np.linspace(25.0, 44.0, 20)
    tau = span_time_map(core, (10, 29), 40, 60, sigma=0.0)
    np.testing.assert_allclose(tau[10:30], core)
    np.testing.assert_allclose(tau[:10], np.arange(15.0, 25.0))  # lead-in: the other's first 15 frames skipped
    np.testing.assert_allclose(tau[30:], np.arange(45.0, 55.0))  # lead-out at tempo 1
    held = span_time_map(np.linspace(2.0, 21.0, 20), (10, 29), 40, 25, sigma=0.0)
    assert np.all(held[:9] == 0.0) and np.all(held[-6:] == 24.0)  # shorter rests of the other are held


def test_active_span():
    speed = np.r_[np.zeros(12), np.ones(30), np.full(8, 0.01)]
    assert active_span(speed, 0.1) == (12, 41)
    assert active_span(np.zeros(5)) == (0, 4)


def test_compensate_style_removes_a_known_gain_and_offset():
    rng = np.random.default_rng(0)
    x = np.cumsum(rng.standard_normal((120, 3)), axis=0)
    x -= x.mean(axis=0)
    offset = np.outer(np.ones(120), [0.5, -1.0, 2.0])
    y = x * [1.5, 0.8, 1.2] + offset
    diagonal = np.column_stack([np.arange(120), np.arange(120)])
    np.testing.assert_allclose(compensate_style(x, y, diagonal, sigma=8.0), x, atol=0.35)


def test_idle_lead_in_and_lead_out_are_free(wave_pair):
    # the warped copy with 25 held frames before it and 12 after it: the events still map within a frame.
    take, copy = wave_pair
    idx = np.concatenate([np.zeros(25, int), np.arange(len(copy)), np.full(12, len(copy) - 1)])
    padded = copy.with_quaternions(copy.quaternions[idx], positions=copy.positions[idx])
    kind = pe.scalar_kind(take, "wave-right-hand")
    ref_events = pe.phase_events(pe.gesture_scalar(take, kind))
    padded_events = pe.phase_events(pe.gesture_scalar(padded, kind))
    np.testing.assert_allclose(padded_events, pe.phase_events(pe.gesture_scalar(copy, kind)) + 25, atol=1e-6)
    result = velocity_time_map(take, padded)
    mapped = np.interp(ref_events, np.arange(len(take)), result.time_map)
    assert np.max(np.abs(mapped - padded_events)) < 1.0
    assert result.other_span[0] >= 20  # the held lead-in is recognised as rest


def test_smooth_time_map_is_scipys_filter_of_the_point_reflected_map():
    # independent reference: numpy's odd reflection and scipy's Gaussian, then the running maximum and the clip
    tau = np.cumsum(np.random.default_rng(5).uniform(0.0, 2.0, 70))
    for sigma, values in ((6.5, tau), (3.0, tau[:9]), (2.0, tau[:2])):
        pad = int(np.ceil(4.0 * sigma)) + 1
        ext = np.pad(values, pad, mode="reflect", reflect_type="odd")
        expected = gaussian_filter1d(ext, sigma, mode="nearest")[pad : pad + values.size]
        expected = np.clip(np.maximum.accumulate(expected), 0.0, 100.0)
        np.testing.assert_allclose(smooth_time_map(values, sigma, m=101), expected, rtol=1e-13, atol=1e-12)


def test_active_span_is_the_threshold_on_numpys_percentile():
    rng = np.random.default_rng(9)
    for share in (0.05, 0.1, 0.3):
        speed = np.abs(rng.standard_normal(157)) * np.r_[np.full(20, 0.01), np.ones(117), np.full(20, 0.01)]
        above = np.flatnonzero(speed >= share * np.percentile(speed, 95))
        assert active_span(speed, share) == (above[0], above[-1])


# ---------------------------------------------------------------------------------------------- align_batch
#: The default's mean phase-event error per gesture on the 53 public pairs (docs/evaluation.md), in ms.
DEFAULT_ERROR_MS = {"wave-right-hand": 36.1, "raise-up-left-hand": 22.2}


@pytest.mark.parametrize(
    ("gesture", "other"), [("wave-right-hand", "exhausted_001"), ("raise-up-left-hand", "normal_002")]
)
def test_align_batch_velocity_meets_the_phase_events_of_real_pairs(gesture, other):
    """align_batch's Velocity on the takes' hip-relative joint positions: the reference's phase events mapped by
    its time map land on the other take's own events within the default's benchmark error for the gesture."""
    data = WAVE.parent
    reference = stylewarp.read_bvh(data / f"dataset-2_{gesture}_normal_001.bvh")
    take = stylewarp.read_bvh(data / f"dataset-2_{gesture}_{other}.bvh")

    def series(motion):
        return hip_relative_positions(motion, heading=False).reshape(len(motion), -1)

    (alignment,) = stylewarp.align_batch([series(reference)], [series(take)], threads=2)
    kind = pe.scalar_kind(reference, gesture)
    mapped = np.interp(pe.phase_events(pe.gesture_scalar(reference, kind)), np.arange(len(reference)),
                       alignment.time_map)
    error_ms = np.mean(np.abs(mapped - pe.phase_events(pe.gesture_scalar(take, kind)))) * take.frame_time * 1e3
    assert error_ms <= DEFAULT_ERROR_MS[gesture], error_ms
