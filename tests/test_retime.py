"""Timing transfer (issue 30 §2): stylewarp.retime and MotionAlignment.retimed.

Independent references: scipy's Slerp (rotations) and np.interp (translations) at fractional frames computed
here in closed form (a known monotone map, scipy's cumulative trapezoid of a tempo curve, np.interp's inverse
of a strictly increasing time map), compared to 1e-6 degrees; and the phase events of benches/phase_events.py
(forward kinematics) for the timing of a retimed real take.
"""

from __future__ import annotations

import subprocess
import sys
from pathlib import Path

import numpy as np
import pytest
from scipy.integrate import cumulative_trapezoid
from scipy.spatial.transform import Rotation, Slerp

import stylewarp
from stylewarp.warp import inverse_time_map

sys.path.insert(0, str(Path(__file__).resolve().parents[1] / "benches"))
import phase_events as pe  # noqa: E402

DATA = Path(__file__).parent / "data" / "bandai"
WAVE = DATA / "dataset-2_wave-right-hand_"
#: The default method's mean event error on wave-right-hand in the phase-event benchmark (docs/evaluation.md), ms.
WAVE_EVENT_ERROR_MS = 36.1


@pytest.fixture(scope="module")
def take():
    return stylewarp.read_bvh(str(WAVE) + "normal_001.bvh")


def slerp_reference(motion, tau):
    """Rotations ``(k, J, 4)`` by scipy's Slerp and translations ``(k, J, 3)`` by np.interp at frames ``tau``."""
    frames = np.arange(len(motion))
    q = np.stack([Slerp(frames, Rotation.from_quat(motion.quaternions[:, j]))(tau).as_quat()
                  for j in range(motion.n_joints)], axis=1)
    flat = motion.positions.reshape(len(motion), -1)
    pos = np.stack([np.interp(tau, frames, column) for column in flat.T], axis=1)
    return q, pos.reshape(len(tau), motion.n_joints, 3)


def angles_deg(a, b):
    """Rotation angle between unit quaternions, degrees, well conditioned near 0 (2·atan2(|a − ±b|, |a + ±b|))."""
    sign = np.where(np.sum(a * b, axis=-1, keepdims=True) < 0, -1.0, 1.0)
    return np.degrees(2 * np.arctan2(np.linalg.norm(a - sign * b, axis=-1), np.linalg.norm(a + sign * b, axis=-1)))


def assert_resampled(motion, result, tau, frame_time):
    q, pos = slerp_reference(motion, tau)
    assert len(result) == len(tau) and result.frame_time == pytest.approx(frame_time)
    assert result.joint_names == motion.joint_names
    assert angles_deg(result.quaternions, q).max() < 1e-6
    np.testing.assert_allclose(result.positions, pos, atol=1e-9)


def test_retime_along_a_time_map_is_the_slerp_resampled_take(take):
    n = len(take)
    u = np.linspace(0.0, 1.0, 150)
    tau = (n - 1) * (u + 0.15 * np.sin(2 * np.pi * u) / (2 * np.pi) * 2)  # monotone, tempo 0.7-1.3
    assert np.all(np.diff(tau) > 0)
    assert_resampled(take, stylewarp.retime(take, tau), tau, take.frame_time)
    assert_resampled(take, stylewarp.retime(take, tau, frame_time=0.02), tau, 0.02)


def test_retime_along_a_tempo(take):
    n = len(take)
    assert_resampled(take, stylewarp.retime(take, tempo=2.0), 2.0 * np.arange((n - 1) // 2 + 1), take.frame_time)
    assert_resampled(take, stylewarp.retime(take, tempo=0.5), 0.5 * np.arange(2 * (n - 1) + 1), take.frame_time)
    # a curve per frame of the result: fast, then slow, at 60 fps (half the take's frame time)
    curve = np.concatenate([np.linspace(1.5, 0.5, 200), np.full(50, 0.5)])
    tau = cumulative_trapezoid(curve * 0.5, initial=0.0)
    assert tau[-1] < n - 1
    assert_resampled(take, stylewarp.retime(take, tempo=curve, frame_time=take.frame_time / 2), tau,
                     take.frame_time / 2)


def test_retime_refuses_bad_timing(take):
    n = len(take)
    for kwargs, fragment in [
        ({}, "exactly one"),
        ({"time_map": np.arange(5.0), "tempo": 1.0}, "exactly one"),
        ({"time_map": np.array([0.0, 2.0, 1.0])}, "non-decreasing"),
        ({"time_map": np.array([0.0, n + 5.0])}, "frames 0.."),
        ({"tempo": 0.0}, "positive"),
        ({"tempo": np.full(3 * n, 1.0)}, "frames but the take has"),
        ({"tempo": 1.0, "frame_time": -1.0}, "frame_time"),
    ]:
        with pytest.raises(stylewarp.InvalidInputError) as info:
            stylewarp.retime(take, **kwargs)
        assert fragment in str(info.value)


@pytest.fixture(scope="module")
def exhausted(take):
    return stylewarp.align(take, stylewarp.read_bvh(str(WAVE) + "exhausted_001.bvh"))


def test_retimed_plays_the_reference_at_the_inverse_map(exhausted):
    tau = np.asarray(exhausted.time_map)
    n, m = len(exhausted.reference), len(exhausted.other)
    inner = (tau > tau[0]) & (tau < tau[-1])  # the map's held ends aside, it is strictly increasing
    assert np.all(np.diff(tau[inner]) > 0)
    retimed = exhausted.retimed
    assert len(retimed) == m and retimed.frame_time == pytest.approx(exhausted.other.frame_time)
    # independent inverse: np.interp over the strictly increasing inner part, the held ends' middles outside
    first, last = np.flatnonzero(tau == tau[0]), np.flatnonzero(tau == tau[-1])
    xs = np.concatenate(([tau[0]], tau[inner], [tau[-1]]))
    ys = np.concatenate(([first.mean()], np.arange(n)[inner], [last.mean()]))
    sigma = np.interp(np.arange(m), xs, ys)
    np.testing.assert_allclose(inverse_time_map(tau, np.arange(m)), sigma, atol=1e-12)
    assert_resampled(exhausted.reference, retimed, sigma, exhausted.other.frame_time)


def test_retimed_has_the_other_takes_timing(exhausted):
    kind = pe.scalar_kind(exhausted.reference, "wave-right-hand")
    other_events = pe.phase_events(pe.gesture_scalar(exhausted.other, kind))
    retimed_events = pe.phase_events(pe.gesture_scalar(exhausted.retimed, kind))
    reference_events = pe.phase_events(pe.gesture_scalar(exhausted.reference, kind))
    dt = exhausted.other.frame_time * 1000.0
    error = np.mean(np.abs(retimed_events - other_events)) * dt
    assert error <= WAVE_EVENT_ERROR_MS
    # the reference's own timing is further from the other take's (without retiming it would not pass)
    assert np.mean(np.abs(reference_events - other_events)) * dt > 3 * error


def test_retimed_onto_the_same_take_is_the_take(take):
    retimed = stylewarp.align(take, take).retimed
    assert angles_deg(retimed.quaternions, take.quaternions).max() < 1e-6
    np.testing.assert_allclose(retimed.positions, take.positions, atol=1e-9)


def test_the_exact_inverse_is_undone_by_the_map():
    rng = np.random.default_rng(5)
    steps = rng.choice([0.0, 0.0, 0.4, 1.0, 2.5], size=60)  # holds (zero steps), slow and fast stretches
    tau = np.concatenate(([0.0], np.cumsum(steps)))
    y = np.linspace(0.0, tau[-1], 500)
    back = inverse_time_map(tau, y, holds="exact")
    np.testing.assert_allclose(np.interp(back, np.arange(tau.size), tau), y, atol=1e-9)
    middle = inverse_time_map(tau, y)  # continuous: a hold maps to its middle
    assert np.all(np.diff(middle) >= 0)
    with pytest.raises(stylewarp.InvalidInputError, match="holds"):
        inverse_time_map(tau, y, holds="first")


def run(*args: str) -> subprocess.CompletedProcess:
    return subprocess.run([sys.executable, "-m", "stylewarp.cli", *args], capture_output=True, text=True,
                          timeout=300)


@pytest.mark.slow
def test_cli_retime(tmp_path, take):
    other = stylewarp.read_bvh(str(WAVE) + "exhausted_001.bvh")
    out = tmp_path / "retimed.bvh"
    proc = run("retime", str(WAVE) + "normal_001.bvh", "--timing-of", str(WAVE) + "exhausted_001.bvh",
               "--out", str(out))
    assert proc.returncode == 0, proc.stderr
    retimed = stylewarp.read_bvh(out)
    assert len(retimed) == len(other) and f"wrote {out} (retimed take, {len(other)} frames)" in proc.stdout
    kind = pe.scalar_kind(take, "wave-right-hand")
    error = np.mean(np.abs(pe.phase_events(pe.gesture_scalar(retimed, kind))
                           - pe.phase_events(pe.gesture_scalar(other, kind)))) * other.frame_time * 1000.0
    assert error <= WAVE_EVENT_ERROR_MS
    proc = run("retime", str(WAVE) + "normal_001.bvh", "--tempo", "2", "--out", str(out))
    assert proc.returncode == 0 and f"overwrote {out}" in proc.stdout
    q, _ = slerp_reference(take, 2.0 * np.arange((len(take) - 1) // 2 + 1))
    assert angles_deg(stylewarp.read_bvh(out).quaternions, q).max() < 1e-3  # BVH's printed digits
    for args, fragment in [(["--tempo", "0"], "> 0"), ([], "required"),
                           (["--tempo", "1", "--timing-of", str(WAVE) + "exhausted_001.bvh"], "not allowed")]:
        proc = run("retime", str(WAVE) + "normal_001.bvh", *args, "--out", str(tmp_path / "x.bvh"))
        assert proc.returncode == 2 and fragment in proc.stderr, proc.stderr
