"""Blending styles (issue 30 §3): stylewarp.blend, its weighted Karcher mean and ``stylewarp blend``.

Truth: closed forms of the weighted mean rotation (scipy's Slerp for two rotations, the weighted mean angle
about one axis, scipy's rotation vectors for the first-order condition), the inputs themselves for weights
(1, 0) and (0, 1), and on real public takes the phase events of benches/phase_events.py, the inputs' largest
pose change between frames and the inputs' resting feet (forward kinematics).
"""

from __future__ import annotations

import json
import re
import subprocess
import sys
from pathlib import Path

import numpy as np
import pytest
from scipy.spatial.transform import Rotation, Slerp

import stylewarp
from stylewarp.blend import blend_html, blend_with_frames, weighted_karcher_mean
from stylewarp.kinematics import joint_positions

sys.path.insert(0, str(Path(__file__).resolve().parents[1] / "benches"))
import phase_events as pe  # noqa: E402

DATA = Path(__file__).parent / "data"
WAVE = DATA / "bandai" / "dataset-2_wave-right-hand_"
WALK = DATA / "dataset-1_walk_"
#: A foot moving less than this (mm per frame; the takes are in cm) stands still.
STILL_MM_PER_FRAME = 2.0


def angles(a, b):
    """Rotation angles (rad) between unit quaternions, well conditioned near 0."""
    sign = np.where(np.sum(a * b, axis=-1, keepdims=True) < 0, -1.0, 1.0)
    return 2 * np.arctan2(np.linalg.norm(a - sign * b, axis=-1), np.linalg.norm(a + sign * b, axis=-1))


@pytest.fixture(scope="module")
def wave():
    return stylewarp.read_bvh(str(WAVE) + "normal_001.bvh"), stylewarp.read_bvh(str(WAVE) + "exhausted_001.bvh")


@pytest.fixture(scope="module")
def walk():
    return stylewarp.read_bvh(str(WALK) + "normal_001.bvh"), stylewarp.read_bvh(str(WALK) + "happy_002.bvh")


# ---------------------------------------------------------------------------------------------- the mean
def test_the_weighted_mean_of_two_rotations_is_their_slerp():
    rng = np.random.default_rng(3)
    a, b = Rotation.random(20, random_state=rng), Rotation.random(20, random_state=rng)
    q = np.stack([a.as_quat(), b.as_quat()])[:, :, None, :]  # (2, 20 frames, 1 joint, 4)
    for w in (0.0, 0.3, 0.5, 0.9):
        mean = weighted_karcher_mean(q, [1 - w, w])[:, 0]
        expected = np.array([Slerp([0, 1], Rotation.concatenate([a[i], b[i]]))(w).as_quat() for i in range(20)])
        assert angles(mean, expected).max() < 1e-9


def test_the_weighted_mean_about_one_axis_is_the_weighted_mean_angle():
    axis = np.array([0.3, -0.5, 0.8]) / np.linalg.norm([0.3, -0.5, 0.8])
    thetas, w = np.array([0.1, 0.9, -0.4]), np.array([2.0, 1.0, 1.0])
    q = Rotation.from_rotvec(thetas[:, None] * axis).as_quat()[:, None, None, :]
    q[1] *= -1  # signs do not matter
    mean = weighted_karcher_mean(q, w)[0, 0]
    expected = Rotation.from_rotvec(np.dot(w, thetas) / w.sum() * axis).as_quat()
    assert angles(mean, expected) < 1e-9


def test_the_weighted_mean_zeroes_the_weighted_log_map():
    rng = np.random.default_rng(7)
    centre = Rotation.random(random_state=rng)
    takes = [centre * Rotation.from_rotvec(0.6 * rng.standard_normal((30, 3))) for _ in range(4)]
    w = np.array([0.1, 0.2, 0.3, 0.4])
    mean = Rotation.from_quat(weighted_karcher_mean(np.stack([t.as_quat() for t in takes])[:, :, None], w)[:, 0])
    gradient = sum(wk * (mean.inv() * t).as_rotvec() for wk, t in zip(w, takes))
    assert np.abs(gradient).max() < 1e-9


# ---------------------------------------------------------------------------------------------- blend truth
@pytest.mark.parametrize("reference", ["average", "first"])
def test_a_weight_of_one_gives_the_input_back_on_its_own_timeline(wave, reference):
    timeline = None if reference == "average" else wave[0]
    for k, weights in enumerate([(1.0, 0.0), (0.0, 1.0)]):
        result = stylewarp.blend(list(wave), weights, reference=timeline)
        take = wave[k]
        assert len(result) == len(take) and result.frame_time == pytest.approx(take.frame_time)
        assert angles(result.quaternions, take.quaternions).max() < 1e-9
        np.testing.assert_allclose(result.positions, take.positions, atol=1e-9)


@pytest.fixture(scope="module")
def halves(wave, walk):
    """50/50 blends of the wave pair (on the average motion) and of the walk pair (on the normal walk)."""
    return {"wave": (wave, *blend_with_frames(list(wave), [0.5, 0.5])),
            "walk": (walk, *blend_with_frames(list(walk), [0.5, 0.5], reference=walk[0]))}


def test_a_50_50_blend_puts_every_phase_event_between_the_takes(halves):
    (a, b), mixed, _ = halves["wave"]
    kind = pe.scalar_kind(a, "wave-right-hand")
    events = [pe.phase_events(pe.gesture_scalar(m, kind)) * m.frame_time for m in (a, b, mixed)]
    low, high = np.minimum(events[0], events[1]), np.maximum(events[0], events[1])
    assert np.all(high - low > 0.1)  # the styles' events are apart: "between" says something
    assert np.all((events[2] > low) & (events[2] < high))
    # near the middle: within a quarter of the gap from it
    assert np.all(np.abs(events[2] - 0.5 * (low + high)) < 0.25 * (high - low))
    assert len(mixed) == int(np.floor(0.5 * (len(a) - 1) + 0.5 * (len(b) - 1))) + 1


def test_a_blend_of_three_takes_keeps_its_events_within_theirs():
    takes = [stylewarp.read_bvh(DATA / "bandai" / f"dataset-2_raise-up-left-hand_normal_00{i}.bvh") for i in (1, 2, 3)]
    weights = np.array([0.2, 0.3, 0.5])
    mixed = stylewarp.blend(takes, weights)
    assert len(mixed) == int(np.floor(weights @ [len(t) - 1 for t in takes])) + 1
    kind = pe.scalar_kind(takes[0], "raise-up-left-hand")
    events = np.array([pe.phase_events(pe.gesture_scalar(m, kind)) * m.frame_time for m in (*takes, mixed)])
    assert np.all((events[3] >= events[:3].min(axis=0)) & (events[3] <= events[:3].max(axis=0)))


@pytest.mark.parametrize("pair", ["wave", "walk"])
def test_blended_rotations_are_unit_and_move_no_faster_than_the_inputs(halves, pair):
    (a, b), mixed, _ = halves[pair]
    assert np.abs(np.linalg.norm(mixed.quaternions, axis=-1) - 1).max() < 1e-12

    def largest_change(m):
        return angles(m.quaternions[1:], m.quaternions[:-1]).max()

    assert largest_change(mixed) <= max(largest_change(a), largest_change(b))


def feet_speed_mm(motion):
    """Speed (mm per frame, central differences) of every foot and toe joint, ``(n, feet)``."""
    feet = [j for j, name in enumerate(motion.joint_names) if "foot" in name.lower() or "toe" in name.lower()]
    return 10.0 * np.linalg.norm(np.gradient(joint_positions(motion)[:, feet], axis=0), axis=-1)


@pytest.mark.parametrize("pair, still_share", [("wave", 0.99), ("walk", 0.1)])
def test_feet_still_in_both_inputs_stay_still_in_the_blend(halves, pair, still_share):
    (a, b), mixed, frames = halves[pair]
    speeds = [feet_speed_mm(m)[np.rint(f).astype(int)] for m, f in zip((a, b), frames)]
    still = (speeds[0] < STILL_MM_PER_FRAME) & (speeds[1] < STILL_MM_PER_FRAME)
    assert still.mean() >= still_share  # a standing gesture stands throughout, a walk plants its feet
    skate = feet_speed_mm(mixed)[still]
    print(f"{pair}: foot skate where both inputs stand {skate.mean():.2f} mm/frame (max {skate.max():.2f}); "
          f"inputs there {speeds[0][still].mean():.2f} and {speeds[1][still].mean():.2f}")
    assert skate.mean() < STILL_MM_PER_FRAME


def test_bad_blends_are_refused(wave):
    for takes, weights, fragment in [
        ([wave[0]], [1.0], "at least 2"),
        (list(wave), [1.0], "one number per take"),
        (list(wave), [1.0, -0.5], ">= 0"),
        (list(wave), [0.0, 0.0], "not all 0"),
        (list(wave), [np.nan, 1.0], "finite"),
    ]:
        with pytest.raises(stylewarp.InvalidInputError) as info:
            stylewarp.blend(takes, weights, reference=wave[0])
        assert fragment in str(info.value)


# ---------------------------------------------------------------------------------------------- viewer
def test_the_viewer_shows_the_blend_beside_its_inputs(halves):
    (a, b), mixed, _ = halves["wave"]
    page = blend_html(mixed, {"normal": a, "exhausted": b})
    found = re.search(r'<script type="application/json" id="stylewarp-data">(.*?)</script>', page, re.S)
    assert found
    data = json.loads(found.group(1))
    step, n_joints = data["quantum"], len(data["parents"])
    assert data["reference"]["name"] == "blend" and data["reference"]["frames"] == len(mixed)
    assert [row["name"] for row in data["rows"]] == ["normal", "exhausted"]
    for take, motion in ((data["reference"], mixed), (data["rows"][0]["other"], a), (data["rows"][1]["other"], b)):
        shown = np.asarray(take["positions"], dtype=np.float64).reshape(take["frames"], n_joints, 3) * step
        np.testing.assert_allclose(shown, joint_positions(motion), rtol=0, atol=step / 2 + 1e-9)
    assert all(row["warped"]["frames"] == len(mixed) for row in data["rows"])
    assert "blend of normal, exhausted" in page


# ---------------------------------------------------------------------------------------------- CLI
def run(*args: str) -> subprocess.CompletedProcess:
    return subprocess.run([sys.executable, "-m", "stylewarp.cli", *args], capture_output=True, text=True,
                          timeout=300)


@pytest.mark.slow
def test_cli_blend_writes_the_blend(tmp_path, wave):
    out = tmp_path / "blend.bvh"
    takes = [str(WAVE) + "normal_001.bvh", str(WAVE) + "exhausted_001.bvh"]
    proc = run("blend", *takes, "--weights", "0", "1", "--out", str(out), "--reference", takes[0])
    assert proc.returncode == 0, proc.stderr
    assert f"wrote {out} (blend, {len(wave[1])} frames)" in proc.stdout
    written = stylewarp.read_bvh(out)
    assert np.degrees(angles(written.quaternions, wave[1].quaternions)).max() < 1e-3  # BVH's printed digits
    page = tmp_path / "blend.html"
    again = run("blend", *takes, "--weights", "0.3", "0.7", "--out", str(out), "--reference", takes[0],
                "--html", str(page))
    assert again.returncode == 0 and f"overwrote {out}" in again.stdout and f"wrote {page} (viewer)" in again.stdout
    assert "dataset-2_wave-right-hand_exhausted_001" in page.read_text()
    assert len(stylewarp.read_bvh(out)) == int(np.floor(0.3 * (len(wave[0]) - 1) + 0.7 * (len(wave[1]) - 1))) + 1
    for args, fragment in [(["--weights", "1"], "one weight per take"), (["--weights", "1", "-1"], ">= 0")]:
        proc = run("blend", *takes, *args, "--out", str(tmp_path / "x.bvh"))
        assert proc.returncode == 2 and fragment in proc.stderr
    proc = run("blend", *takes, "--weights", "1", "1", "--out", takes[0])
    assert proc.returncode == 2 and "input file" in proc.stderr
