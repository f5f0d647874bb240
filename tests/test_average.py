"""The fundamental motion (``stylewarp.average_motion``): the Karcher means against a brute-force minimiser and
scipy, the costs recomputed by a plain DTW, warped copies of one take, bad input and the ``average`` command."""

from __future__ import annotations

import json
import subprocess
import sys
from pathlib import Path

import numpy as np
import pytest
from scipy.optimize import minimize
from scipy.spatial.transform import Rotation
from test_multilevel import brute_dtw  # classic DTW over the full matrix, plain loops

import stylewarp
from stylewarp import _core
from stylewarp.average import squared_path_cost

DATA = Path(__file__).parent / "data" / "bandai"
LEFT = [DATA / f"dataset-2_raise-up-left-hand_normal_00{k}.bvh" for k in (1, 2, 3)]
PNG = b"\x89PNG\r\n\x1a\n"


# ---------------------------------------------------------------------------------------------- references
def brute_karcher(rotations: Rotation) -> Rotation:
    """The rotation minimising the sum of squared geodesic angles, by Nelder-Mead/BFGS from many starts."""

    def objective(r: np.ndarray) -> float:
        return float(np.sum((Rotation.from_rotvec(r).inv() * rotations).magnitude() ** 2))

    starts = [rotations.mean().as_rotvec(), *rotations.as_rotvec()]
    best = min((minimize(objective, s, method="BFGS", options={"gtol": 1e-12}) for s in starts), key=lambda r: r.fun)
    return Rotation.from_rotvec(best.x)


def angles(a: np.ndarray, b: np.ndarray) -> np.ndarray:
    """Geodesic angles (rad) between two quaternion arrays ``(..., 4)`` (scipy)."""
    ra = Rotation.from_quat(a.reshape(-1, 4))
    rb = Rotation.from_quat(b.reshape(-1, 4))
    return (ra.inv() * rb).magnitude().reshape(a.shape[:-1])


# ---------------------------------------------------------------------------------------------- Karcher means
def test_karcher_means_across_180_degrees_match_a_brute_force_minimiser():
    rng = np.random.default_rng(5)
    axis = np.array([0.3, -0.8, 0.5]) / np.linalg.norm([0.3, -0.8, 0.5])
    groups = []
    for centre, spread in ((179.0, 8.0), (-178.0, 12.0), (180.0, 3.0), (90.0, 20.0)):
        deg = centre + rng.uniform(-spread, spread, size=7)  # on both sides of ±180° for the first three
        tilt = rng.normal(scale=0.05, size=(7, 3))
        groups.append(Rotation.from_rotvec(np.radians(deg)[:, None] * axis + tilt))
    q = np.concatenate([g.as_quat() for g in groups])
    q[::2] *= -1  # signs must not matter
    matches = np.array([[g, 7 * g + k] for g in range(4) for k in range(7)], dtype=np.int64)
    means, spread = _core.grouped_means(q.reshape(-1, 1, 4), matches, 4)
    for g, rotations in enumerate(groups):
        expected = brute_karcher(rotations)
        got = Rotation.from_quat(means[g, 0])
        assert (expected.inv() * got).magnitude() < 1e-6, g
        assert spread[g, 0] == pytest.approx(np.mean((expected.inv() * rotations).magnitude()), abs=1e-6)
        if g < 3:  # the mean of rotations straddling ±180° is itself near 180°, not near the identity
            assert got.magnitude() > np.radians(170)
    # scipy's (chordal) mean is close to the Karcher mean for these tight groups
    assert (Rotation.from_quat(means[2, 0]).inv() * groups[2].mean()).magnitude() < np.radians(0.1)


def test_grouped_means_reject_bad_matches():
    q = np.tile([0.0, 0.0, 0.0, 1.0], (3, 2, 1))
    with pytest.raises(stylewarp.InvalidInputError, match="group 1 has no matched row"):
        _core.grouped_means(q, np.array([[0, 0], [0, 1]], dtype=np.int64), 2)
    with pytest.raises(stylewarp.InvalidInputError, match="row 5"):
        _core.grouped_means(q, np.array([[0, 5]], dtype=np.int64), 1)


def test_average_of_symmetric_takes_through_180_degrees_is_their_centre():
    # One moving joint rotating about x through 180°; three takes tilted by 5° in three directions 120° apart:
    # their frame-by-frame Karcher mean is the untilted motion.
    n = 40
    theta = np.radians(180.0 + 25.0 * np.sin(np.linspace(0, 2 * np.pi, n)))
    base = Rotation.from_rotvec(theta[:, None] * [1.0, 0.0, 0.0])
    takes = []
    for k in range(3):
        phi = 2 * np.pi * k / 3
        tilt = Rotation.from_rotvec(np.radians(5.0) * np.array([0.0, np.cos(phi), np.sin(phi)]))
        q = np.stack([np.tile([0.0, 0.0, 0.0, 1.0], (n, 1)), (base * tilt).as_quat()], axis=1)
        takes.append(stylewarp.Motion.from_arrays(q, joint_names=["Hips", "Spine"]))
    result = stylewarp.average_motion(takes, n_components=3)
    assert result.iterations >= 1 and result.costs[1] < result.costs[0]
    assert np.max(angles(result.motion.quaternions[:, 1], base.as_quat())) < np.radians(0.01)
    assert np.max(np.abs(result.spread_by_joint[:, 1] - np.radians(5.0))) < np.radians(0.01)


# ---------------------------------------------------------------------------------------------- the iteration
def test_costs_fall_on_real_takes_and_match_a_plain_dtw():
    result = stylewarp.average_motion(LEFT)
    takes = [stylewarp.read_bvh(p) for p in LEFT]
    ys = [result.basis.transform(t) for t in takes]

    def dtw_paths(x: np.ndarray) -> list[np.ndarray]:
        """Exact DTW paths to every take, each checked optimal against the plain-loop DTW."""
        paths = [stylewarp.Dtw().align(x, y).path for y in ys]
        for path, y in zip(paths, ys):
            length = np.linalg.norm(x[path[:, 0]] - y[path[:, 1]], axis=1).sum()
            assert length == pytest.approx(brute_dtw(x, y), rel=1e-9)
        return paths

    def squared(x: np.ndarray, paths: list[np.ndarray]) -> float:
        return float(sum(((x[p[:, 0]] - y[p[:, 1]]) ** 2).sum() for p, y in zip(paths, ys)))

    # several updates happen and each lowers the cost
    assert result.iterations >= 2
    assert all(b < a for a, b in zip(result.costs, result.costs[1:]))
    assert result.costs[-1] < 0.8 * result.costs[0]
    # every reported cost is the squared distance of that iterate's frames to the takes' frames DTW matches
    for iterate, cost in zip(result.iterates, result.costs):
        x = result.basis.transform(iterate)
        assert cost == pytest.approx(squared(x, dtw_paths(x)), rel=1e-9)
    # the start is the medoid: the take with the least such cost to the takes
    totals = [squared(ys[a], dtw_paths(ys[a])) for a in range(3)]
    assert result.costs[0] == pytest.approx(min(totals), rel=1e-9)
    assert result.start == LEFT[int(np.argmin(totals))].stem
    # the returned alignments are those of the final average
    x = result.basis.transform(result.motion)
    for name, y in zip([p.stem for p in LEFT], ys):
        path = result.alignments[name].path
        assert np.linalg.norm(x[path[:, 0]] - y[path[:, 1]], axis=1).sum() == pytest.approx(brute_dtw(x, y), rel=1e-9)
    assert result.cost == pytest.approx(
        sum(squared_path_cost(x, y, a.path) for y, a in zip(ys, result.alignments.values())), rel=1e-12
    )
    assert result.stopped in ("converged", "no improvement", "iterations")
    if result.rejected_cost is not None:
        assert result.rejected_cost >= result.cost


def test_each_full_update_is_the_karcher_mean_of_the_matched_rotations():
    result = stylewarp.average_motion(LEFT, iterations=1)
    assert result.steps == [1.0]
    start, update = result.iterates
    takes = [stylewarp.read_bvh(p) for p in LEFT]
    x = result.basis.transform(start)
    paths = [stylewarp.Dtw().align(x, result.basis.transform(t)).path for t in takes]
    for frame in (0, 17, len(start) - 1):
        matched = [(t, j) for t, p in zip(takes, paths) for i, j in p if i == frame]
        for joint in (0, 5, 13):
            rotations = Rotation.from_quat([t.quaternions[j, joint] for t, j in matched])
            expected = brute_karcher(rotations)
            got = Rotation.from_quat(update.quaternions[frame, joint])
            assert (expected.inv() * got).magnitude() < 1e-6
        root = np.mean([t.positions[j, 0] for t, j in matched], axis=0)
        np.testing.assert_allclose(update.positions[frame, 0], root, atol=1e-9)


def test_backtracked_updates_lie_part_way_to_the_karcher_mean_and_lower_the_cost():
    method = stylewarp.Velocity()  # its paths are not optimal for the cost: full updates get rejected
    result = stylewarp.average_motion(LEFT, method=method)
    assert min(result.steps) < 1.0, result.steps  # the backtracking ran
    assert all(b < a for a, b in zip(result.costs, result.costs[1:]))
    takes = [stylewarp.read_bvh(p) for p in LEFT]
    ys = [result.basis.transform(t) for t in takes]

    def paths(average: stylewarp.Motion) -> list[np.ndarray]:
        return [stylewarp.align(average, t, method=method, basis=result.basis).path for t in takes]

    for k, step in enumerate(result.steps, start=1):
        x = result.basis.transform(result.iterates[k])
        squared = sum(((x[p[:, 0]] - y[p[:, 1]]) ** 2).sum() for p, y in zip(paths(result.iterates[k]), ys))
        assert result.costs[k] == pytest.approx(squared, rel=1e-9)
        if step == 1.0:
            continue
        previous = result.iterates[k - 1]
        matched_paths = paths(previous)
        for frame in (0, 20, len(previous) - 1):
            matched = [(t, j) for t, p in zip(takes, matched_paths) for i, j in p if i == frame]
            for joint in (4, 13):
                full = brute_karcher(Rotation.from_quat([t.quaternions[j, joint] for t, j in matched]))
                start = Rotation.from_quat(previous.quaternions[frame, joint])
                expected = start * Rotation.from_rotvec(step * (start.inv() * full).as_rotvec())
                got = Rotation.from_quat(result.iterates[k].quaternions[frame, joint])
                assert (expected.inv() * got).magnitude() < 1e-6


def pose_error(motion: stylewarp.Motion, take: stylewarp.Motion, times: np.ndarray) -> np.ndarray:
    """Per frame of ``motion``, the least over ``t`` within one frame of ``times[i]`` of the largest joint angle
    (scipy) between frame ``i`` and the take slerped at ``t``: the pose error up to a one-frame timing jitter
    (the wave take turns its forearm by up to 14° per frame, so a frame-exact comparison measures timing)."""
    from stylewarp._quaternion import slerp_at

    m = len(take)
    out = np.empty(len(motion))
    for i, centre in enumerate(times):
        ts = np.clip(centre + np.linspace(-1.0, 1.0, 41), 0.0, m - 1.0)
        samples = slerp_at(take.quaternions, ts)
        out[i] = angles(np.broadcast_to(motion.quaternions[i], samples.shape), samples).max(axis=1).min()
    return out


def warped_copies(take: stylewarp.Motion) -> tuple[list[stylewarp.Motion], list[np.ndarray]]:
    """Two slower copies of the take on known, non-linear time maps (frames of the take per copy frame)."""
    m = len(take)
    maps = [(m - 1) * np.linspace(0.0, 1.0, n) ** power for n, power in ((int(1.6 * m), 1.3), (int(2.1 * m), 0.8))]
    return [stylewarp.warp_motion(take, tau) for tau in maps], maps


def test_average_of_time_warped_copies_is_the_take_from_a_noisy_start():
    take = stylewarp.read_bvh(DATA / "dataset-2_wave-right-hand_normal_001.bvh")
    copies, _ = warped_copies(take)
    rng = np.random.default_rng(1)
    flat = Rotation.from_quat(take.quaternions.reshape(-1, 4))
    noise = Rotation.from_rotvec(rng.normal(scale=np.radians(3.0) / np.sqrt(3), size=(len(flat), 3)))
    noisy = take.with_quaternions((flat * noise).as_quat().reshape(take.quaternions.shape))
    frames = np.arange(len(take), dtype=float)
    assert np.median(pose_error(noisy, take, frames)) > np.radians(2.0)  # the start is far from the take
    result = stylewarp.average_motion([take, *copies], reference=noisy)
    assert len(result.motion) == len(take) and result.iterations >= 2
    worst = pose_error(result.motion, take, frames).max()
    assert worst < np.radians(1.0), np.degrees(worst)


def test_average_of_time_warped_copies_from_the_medoid_is_the_take():
    take = stylewarp.read_bvh(DATA / "dataset-2_wave-right-hand_normal_001.bvh")
    copies, maps = warped_copies(take)
    result = stylewarp.average_motion({"take": take, "slow": copies[0], "slower": copies[1]})
    times = {"take": np.arange(len(take), dtype=float), "slow": maps[0], "slower": maps[1]}[result.start]
    assert len(result.motion) == len(times)
    worst = pose_error(result.motion, take, times).max()
    assert worst < np.radians(1.0), np.degrees(worst)
    assert all(b < a for a, b in zip(result.costs, result.costs[1:]))


def test_result_summary_json_and_plot(tmp_path):
    result = stylewarp.average_motion({"a": LEFT[0], "b": LEFT[1], "c": LEFT[2]}, method=stylewarp.Velocity())
    assert set(result.alignments) == {"a", "b", "c"}
    assert result.spread.shape == (len(result.motion),)
    assert result.spread_by_joint.shape == (len(result.motion), result.motion.n_joints)
    assert all(b < a for a, b in zip(result.costs, result.costs[1:]))
    data = json.loads(json.dumps(result.to_dict()))
    assert data["costs"] == pytest.approx(result.costs) and data["method"]["method"] == "velocity"
    assert len(data["takes"]["a"]["time_map"]) == len(result.motion)
    assert "AverageMotion(" in repr(result) and result.stopped in repr(result)
    out = tmp_path / "spread.png"
    result.plot(out)
    assert out.read_bytes().startswith(PNG)


def test_takes_at_another_frame_rate_are_resampled_to_the_start():
    first = stylewarp.read_bvh(LEFT[0])
    second = stylewarp.read_bvh(LEFT[1])
    fast = stylewarp.warp_motion(second, np.linspace(0, len(second) - 1, 2 * len(second) - 1), frame_time=1 / 60)
    result = stylewarp.average_motion({"first": first, "fast": fast, "third": LEFT[2]})
    assert result.motion.frame_time == pytest.approx(first.frame_time)
    assert len(result.alignments["fast"].other) == len(second)  # back on 30 fps before aligning
    assert any("resampled" in line for line in result.alignments["fast"].warnings)


@pytest.mark.parametrize(
    "takes, match",
    [
        ([], "at least 2 takes"),
        ({}, "at least 2 takes"),
        ([LEFT[0]], "at least 2 takes"),
        ("takes.bvh", "must be a dict"),
    ],
)
def test_bad_take_lists(takes, match):
    with pytest.raises(stylewarp.InvalidInputError, match=match):
        stylewarp.average_motion(takes)


def test_other_skeletons_and_bad_parameters_are_refused():
    first = stylewarp.read_bvh(LEFT[0])
    names = first.joint_names
    names[3] = "Renamed"
    other = stylewarp.Motion(names, first.parents, first.offsets, first.quaternions, first.positions, first.channels)
    with pytest.raises(stylewarp.InvalidInputError, match="Renamed"):
        stylewarp.average_motion([first, other])
    with pytest.raises(stylewarp.InvalidInputError, match="Renamed"):
        stylewarp.average_motion([first, LEFT[1]], reference=other)
    for kwargs, match in (
        ({"iterations": -1}, "iterations"),
        ({"tol": float("nan")}, "tol"),
        ({"method": "nonsense"}, "nonsense"),
    ):
        with pytest.raises(stylewarp.StylewarpError, match=match):
            stylewarp.average_motion(LEFT[:2], **kwargs)


# ---------------------------------------------------------------------------------------------- the command
def run(*args: str) -> subprocess.CompletedProcess:
    return subprocess.run(
        [sys.executable, "-m", "stylewarp.cli", *args], capture_output=True, text=True, timeout=120
    )


@pytest.mark.slow
def test_cli_writes_a_readable_bvh_a_plot_and_json(tmp_path):
    out, plot, js = tmp_path / "mean.bvh", tmp_path / "spread.png", tmp_path / "mean.json"
    proc = run("average", *map(str, LEFT), "--out", str(out), "--plot", str(plot), "--json", str(js))
    assert proc.returncode == 0, proc.stderr
    mean = stylewarp.read_bvh(out)
    api = stylewarp.average_motion(LEFT)
    assert mean.joint_names == api.motion.joint_names and len(mean) == len(api.motion)
    assert np.max(angles(mean.quaternions, api.motion.quaternions)) < np.radians(0.01)  # BVH rounding only
    assert plot.read_bytes().startswith(PNG)
    assert json.loads(js.read_text())["costs"] == pytest.approx(api.costs)
    assert "wrote" in proc.stdout and "total cost" in proc.stdout


@pytest.mark.parametrize(
    "extra, fragment",
    [
        (["--out", "{input}"], "is an input file"),
        (["--out", "{tmp}/missing/mean.bvh"], "does not exist"),
        (["--out", "{tmp}/mean.bvh", "--plot", "{tmp}/spread.xyz"], "cannot write a figure"),
        (["--out", "{tmp}/mean.bvh", "--plot", "{tmp}/mean.bvh"], "both write"),
        (["--out", "{tmp}/mean.bvh", "--tol", "-1"], "--tol"),
        (["--out", "{tmp}/mean.bvh", "--method", "velocity", "--band", "3"], "--band"),
    ],
)
@pytest.mark.slow
def test_cli_checks_its_outputs_and_options_before_any_work(tmp_path, extra, fragment):
    before = LEFT[0].read_bytes()
    args = [a.format(input=LEFT[0], tmp=tmp_path) for a in extra]
    proc = run("average", *map(str, LEFT), *args)
    assert proc.returncode == 2, proc.stderr
    assert proc.stderr.startswith("stylewarp: error: ") and fragment in proc.stderr, proc.stderr
    assert LEFT[0].read_bytes() == before
    assert not (tmp_path / "mean.bvh").exists()


@pytest.mark.slow
def test_cli_needs_two_takes(tmp_path):
    proc = run("average", str(LEFT[0]), "--out", str(tmp_path / "mean.bvh"))
    assert proc.returncode == 2 and "at least 2 takes" in proc.stderr


@pytest.mark.slow
def test_cli_help_and_data_errors(tmp_path):
    proc = run("average", "--help")
    assert proc.returncode == 0 and "--reference" in proc.stdout and "(default: dtw)" in proc.stdout
    first = stylewarp.read_bvh(LEFT[1])
    names = first.joint_names
    names[3] = "Renamed"
    other = tmp_path / "other.bvh"
    stylewarp.write_bvh(
        stylewarp.Motion(names, first.parents, first.offsets, first.quaternions, first.positions, first.channels,
                         first.end_sites, first.frame_time),
        other,
    )
    proc = run("average", str(LEFT[0]), str(other), "--out", str(tmp_path / "mean.bvh"))
    assert proc.returncode == 1 and proc.stderr.startswith("stylewarp: error: ") and "Renamed" in proc.stderr
    assert "Traceback" not in proc.stderr and not (tmp_path / "mean.bvh").exists()
