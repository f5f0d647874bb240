"""Warping, align, compare_styles and plots, on real Bandai takes and known warps.

Independent references: scipy's Rotation/Slerp for resampling and rotations, a hand computation for forward
kinematics, and known monotone time warps written to BVH by the tests themselves.
"""

from __future__ import annotations

import importlib.resources
import json
from pathlib import Path

import numpy as np
import pytest
from scipy.interpolate import interp1d
from scipy.ndimage import gaussian_filter1d
from scipy.spatial.transform import Rotation, Slerp

import stylewarp
from stylewarp.kinematics import forward_kinematics
from stylewarp.skeleton import SUBSTRUCTURES
from stylewarp.warp import path_statistics, tempo_curve, time_map_from_path, warp_motion

DATA = Path(__file__).parent / "data" / "bandai"
PACKAGE_DATA = importlib.resources.files("stylewarp") / "data"
WAVE_NORMAL = DATA / "dataset-2_wave-right-hand_normal_001.bvh"
WAVE_EXHAUSTED = DATA / "dataset-2_wave-right-hand_exhausted_001.bvh"
PNG = b"\x89PNG\r\n\x1a\n"


def bye(style: str) -> Path:
    """A bye take shipped in the package (the demo data)."""
    return Path(str(PACKAGE_DATA / f"dataset-1_bye_{style}_001.bvh"))


@pytest.fixture(scope="module")
def bye_normal():
    return stylewarp.read_bvh(bye("normal"))


@pytest.fixture(scope="module")
def wave_normal():
    return stylewarp.read_bvh(WAVE_NORMAL)


def same_rotations(a: np.ndarray, b: np.ndarray, atol: float = 1e-9) -> bool:
    """Whether two quaternion arrays hold the same rotations (q and -q are one rotation)."""
    return bool(np.all(np.abs(np.abs(np.sum(a * b, axis=-1)) - 1.0) <= atol))


def scipy_resample(motion, times: np.ndarray):
    """``motion`` sampled at fractional frames: scipy Slerp per joint, linear interpolation of positions."""
    n = len(motion)
    frames = np.arange(n)
    q = np.stack(
        [
            Slerp(frames, Rotation.from_quat(motion.quaternions[:, j]))(times).as_quat()
            for j in range(motion.n_joints)
        ],
        axis=1,
    )
    positions = interp1d(frames, motion.positions, axis=0)(times)
    return q, positions


def stylise(q: np.ndarray, scale: float, noise_deg: float, seed: int) -> np.ndarray:
    """A style-like change: every joint's deviation from its (scipy) mean rotation scaled by ``scale``, plus
    smooth noise of about ``noise_deg`` degrees."""
    rng = np.random.default_rng(seed)
    out = np.empty_like(q)
    for j in range(q.shape[1]):
        rot = Rotation.from_quat(q[:, j])
        mean = rot.mean()
        dev = (mean.inv() * rot).as_rotvec() * scale
        noise = gaussian_filter1d(rng.normal(size=dev.shape), 6.0, axis=0)
        noise *= np.radians(noise_deg) / max(np.abs(noise).max(), 1e-12)
        out[:, j] = (mean * Rotation.from_rotvec(dev + noise)).as_quat()
    return out


def known_warp(kind: str, n: int, ratio: float) -> np.ndarray:
    """τ: for each of the ``m = round(n·ratio)`` frames of the warped take, the fractional frame of the take
    it shows (monotone, τ(0) = 0, τ(m-1) = n-1). ``smooth``: local speed 0.45-2.2x; ``holds``: two segments at
    0.1x speed."""
    m = int(round(n * ratio))
    u = np.linspace(0.0, 1.0, m)
    if kind == "smooth":
        speed = np.exp(0.8 * np.sin(2 * np.pi * 1.5 * u + 0.4))
    else:
        speed = np.ones(m)
        speed[(u > 0.25) & (u < 0.33)] = 0.1
        speed[(u > 0.62) & (u < 0.70)] = 0.1
    tau = np.concatenate(([0.0], np.cumsum((speed[1:] + speed[:-1]) / 2)))
    return tau * (n - 1) / tau[-1]


def write_warped_take(reference, tau: np.ndarray, path: Path, style: bool) -> None:
    q, positions = scipy_resample(reference, tau)
    if style:
        q = stylise(q, 1.25, 2.0, seed=7)
    stylewarp.write_bvh(reference.with_quaternions(q, positions=positions), path)


# ---------------------------------------------------------------------------------------------- warp basics
def test_slerp_at_fractional_times_matches_scipy(wave_normal):
    times = np.sort(np.random.default_rng(1).uniform(0, len(wave_normal) - 1, 300))
    times[[0, -1]] = 0.0, len(wave_normal) - 1.0
    warped = warp_motion(wave_normal, times)
    q, positions = scipy_resample(wave_normal, times)
    assert same_rotations(warped.quaternions, q, atol=1e-10)
    np.testing.assert_allclose(warped.positions, positions, atol=1e-9)


def test_slerp_takes_the_short_arc_across_sign_flips():
    rng = np.random.default_rng(2)
    track = Rotation.random(12, random_state=3).as_quat()[:, None, :]
    track[::2] *= -1.0  # the same rotations with alternating signs
    motion = stylewarp.Motion.from_arrays(track)
    times = rng.uniform(0, 11, 50)
    expected = Slerp(np.arange(12), Rotation.from_quat(track[:, 0]))(times).as_quat()
    assert same_rotations(warp_motion(motion, times).quaternions[:, 0], expected, atol=1e-10)


def test_identity_path_returns_the_other_motion_unchanged(wave_normal):
    n = len(wave_normal)
    path = np.stack([np.arange(n), np.arange(n)], axis=1)
    tau = time_map_from_path(path)
    np.testing.assert_array_equal(tau, np.arange(n))
    warped = warp_motion(wave_normal, tau)
    # scipy's view: every rotation is the original one (angle of the relative rotation ~ 0).
    for j in range(wave_normal.n_joints):
        angle = Rotation.from_quat(warped.quaternions[:, j]).inv() * Rotation.from_quat(
            wave_normal.quaternions[:, j]
        )
        assert angle.magnitude().max() < 1e-12
    np.testing.assert_array_equal(warped.positions, wave_normal.positions)
    assert warped.joint_names == wave_normal.joint_names
    assert warped.frame_time == wave_normal.frame_time


def test_time_map_of_hand_made_paths():
    # (0,0) (0,1) (0,2): a horizontal run -> its midpoint; (1,3); then a vertical run (2,4) (3,4) (4,4)
    # collapsed to its centre i = 3; then (5,5) (5,6).
    path = [(0, 0), (0, 1), (0, 2), (1, 3), (2, 4), (3, 4), (4, 4), (5, 5), (5, 6)]
    tau = time_map_from_path(np.array(path))
    # anchors (0, 1), (1, 3), (3, 4), (5, 5.5); linear in between
    np.testing.assert_allclose(tau, [1.0, 3.0, 3.5, 4.0, 4.75, 5.5])
    assert np.all(np.diff(tau) > 0)
    # a path that starts with a hold: frames before the first anchor keep the other's first frame
    tau = time_map_from_path(np.array([(0, 0), (1, 0), (2, 0), (3, 1), (4, 2)]))
    np.testing.assert_allclose(tau, [0.0, 0.0, 0.5, 1.0, 2.0])


def test_time_map_rejects_non_paths():
    with pytest.raises(ValueError, match="starts at"):
        time_map_from_path(np.array([(1, 0), (2, 1)]))
    with pytest.raises(ValueError, match="only"):
        time_map_from_path(np.array([(0, 0), (2, 1)]))
    with pytest.raises(ValueError, match="ends at"):
        time_map_from_path(np.array([(0, 0), (1, 1)]), n=3, m=2)


def test_path_statistics_count_holds_and_skips():
    path = np.array([(0, 0), (1, 0), (2, 0), (3, 0), (3, 1), (4, 2), (4, 3), (4, 4)])
    stats = path_statistics(path)
    assert stats["longest_hold"] == 3 and stats["longest_skip"] == 2 and stats["longest_run"] == 3
    assert stats["diagonal_steps"] == 1 and stats["n_steps"] == 7
    assert stats["non_diagonal_share"] == pytest.approx(6 / 7)


def test_tempo_of_a_uniform_stretch_is_the_stretch():
    tau = 2.0 * np.arange(100)  # 199 frames against 100: two seconds of the other take per reference second
    np.testing.assert_allclose(
        tempo_curve(tau, sigma=0.1, reference_frame_time=1 / 30, other_frame_time=1 / 30), 2.0
    )
    with pytest.raises(ValueError):
        tempo_curve(np.array([0.0, np.nan]))


@pytest.mark.parametrize("sigma", [0.01, 0.1, 0.37, 2.0])
def test_tempo_is_scipys_smoothed_gradient(sigma):
    tau = np.cumsum(np.random.default_rng(7).uniform(0.0, 3.0, 240))
    expected = gaussian_filter1d(np.gradient(tau) * 1.2, sigma * 30, mode="nearest")
    got = tempo_curve(tau, sigma=sigma, reference_frame_time=1 / 30, other_frame_time=1 / 25)
    np.testing.assert_allclose(got, expected, rtol=0, atol=1e-12)
    with pytest.raises(stylewarp.InvalidInputError, match="widest Gaussian"):
        tempo_curve(tau, sigma=1e3, reference_frame_time=1 / 30)


def test_warp_rejects_times_outside_the_take(wave_normal):
    with pytest.raises(ValueError, match="clip"):
        warp_motion(wave_normal, np.array([0.0, len(wave_normal) - 0.5]))


# ---------------------------------------------------------------------------------------------- kinematics
def test_forward_kinematics_of_a_three_joint_chain_by_hand():
    # root at (1, 2, 3) rotated +90° about z; child offset (2, 0, 0) rotated +90° about x;
    # tip offset (0, 1, 0).
    rz = Rotation.from_euler("z", 90, degrees=True).as_quat()
    rx = Rotation.from_euler("x", 90, degrees=True).as_quat()
    quats = np.array([[rz, rx, [0, 0, 0, 1.0]]])
    offsets = np.array([[1.0, 2.0, 3.0], [2.0, 0.0, 0.0], [0.0, 1.0, 0.0]])
    positions, rotations = forward_kinematics([-1, 0, 1], offsets, quats)
    # child: root + Rz·(2,0,0) = (1,2,3) + (0,2,0);
    # tip: child + Rz·Rx·(0,1,0) = child + Rz·(0,0,1) = child + (0,0,1)
    np.testing.assert_allclose(positions[0], [[1, 2, 3], [1, 4, 3], [1, 4, 4]], atol=1e-12)
    np.testing.assert_allclose(
        Rotation.from_quat(rotations[0, 2]).as_matrix(),
        Rotation.from_euler("ZX", [90, 90], degrees=True).as_matrix(),
        atol=1e-12,
    )
    # per-frame translations replace the offsets where given
    moved = np.full((1, 3, 3), np.nan)
    moved[0, 0] = [0.0, 0.0, 0.0]
    positions, _ = forward_kinematics([-1, 0, 1], offsets, quats, moved)
    np.testing.assert_allclose(positions[0], [[0, 0, 0], [0, 2, 0], [0, 2, 1]], atol=1e-12)


def test_forward_kinematics_of_real_takes_is_scipy_composition_and_the_numpy_formulas_bit_for_bit():
    from stylewarp._quaternion import multiply, normalize, rotate

    motion = stylewarp.read_bvh(WAVE_NORMAL)
    positions, rotations = forward_kinematics(motion.parents, motion.offsets, motion.quaternions, motion.positions)
    q, t = normalize(np.array(motion.quaternions)), np.array(motion.positions)
    world_q, world_x = np.empty_like(q), np.empty_like(t)
    for j, p in enumerate(motion.parents):  # parents come first in a Motion
        if p < 0:
            world_q[:, j], world_x[:, j] = q[:, j], t[:, j]
        else:
            world_q[:, j] = multiply(world_q[:, p], q[:, j])
            world_x[:, j] = world_x[:, p] + rotate(world_q[:, p], t[:, j])
    np.testing.assert_array_equal(positions, world_x)
    np.testing.assert_array_equal(rotations, world_q)
    # And the independent reference: scipy's rotation composition along the chain of the right hand.
    j = motion.joint_names.index(next(n for n in motion.joint_names if "hand" in n.lower()))
    chain = [j]
    while motion.parents[chain[-1]] >= 0:
        chain.append(int(motion.parents[chain[-1]]))
    x = np.zeros((len(motion), 3))
    r = Rotation.identity(len(motion))
    for k in reversed(chain):
        x = x + r.apply(t[:, k])
        r = r * Rotation.from_quat(q[:, k])
    np.testing.assert_allclose(positions[:, j], x, atol=1e-9)


def test_forward_kinematics_rejects_a_cycle():
    with pytest.raises(ValueError, match="cycle"):
        forward_kinematics([1, 0], np.zeros((2, 3)), np.tile([0, 0, 0, 1.0], (1, 2, 1)))


# ---------------------------------------------------------------------------------------------- align
@pytest.mark.parametrize(
    "kind, ratio, style", [("smooth", 1.3, True), ("holds", 0.8, True), ("smooth", 1.1, False)]
)
def test_align_recovers_a_known_warp_written_as_bvh(tmp_path, wave_normal, kind, ratio, style):
    n = len(wave_normal)
    tau = known_warp(kind, n, ratio)
    other_path = tmp_path / "warped_take.bvh"
    write_warped_take(wave_normal, tau, other_path, style)
    result = stylewarp.align(WAVE_NORMAL, other_path)
    # Truth: reference frame i is shown by the warped take at the fractional frame τ⁻¹(i).
    truth = np.interp(np.arange(n), tau, np.arange(len(tau)))
    error_ms = np.mean(np.abs(result.time_map - truth)) * wave_normal.frame_time * 1000.0
    assert error_ms <= 80.0, f"{kind} ratio {ratio}: mean error {error_ms:.1f} ms"
    # the default's smoothed map stays below a tempo of about 4: runs of at most 4 frames (0.13 s at 30 fps)
    assert result.longest_run <= 4
    assert len(result.warped) == n


def test_warped_take_has_the_reference_length_and_round_trips_bvh(tmp_path, bye_normal):
    result = stylewarp.align(bye_normal, bye("tired"))
    other = result.other
    assert len(result.warped) == len(bye_normal) and len(other) == 210
    assert result.warped.frame_time == bye_normal.frame_time
    assert result.warped.joint_names == other.joint_names
    np.testing.assert_array_equal(result.warped.offsets, other.offsets)
    target = tmp_path / "warped.bvh"
    stylewarp.write_bvh(result.warped, target)
    back = stylewarp.read_bvh(target)
    assert len(back) == len(bye_normal)
    assert same_rotations(back.quaternions, result.warped.quaternions, atol=1e-9)
    np.testing.assert_allclose(back.positions, result.warped.positions, atol=1e-4)
    # the warped frames are the other take's frames at the time map (scipy's slerp)
    q, _ = scipy_resample(other, result.time_map)
    assert same_rotations(result.warped.quaternions, q, atol=1e-10)
    assert np.all(np.diff(result.time_map) >= 0) and result.time_map[-1] <= len(other) - 1


@pytest.mark.parametrize(
    "reference, other, method",
    [
        pytest.param(bye("normal"), bye("tired"), "adaptive", id="bye-tired"),
        pytest.param(bye("normal"), bye("angry"), "adaptive", id="bye-angry"),
        pytest.param(bye("normal"), bye("old"), "adaptive", id="bye-old"),
        pytest.param(WAVE_NORMAL, WAVE_EXHAUSTED, "adaptive", id="wave-exhausted"),
        pytest.param(bye("normal"), bye("tired"), stylewarp.Dtw(max_run=2), id="bye-tired-max-run"),
    ],
)
def test_real_style_pairs_have_short_runs(reference, other, method):
    result = stylewarp.align(reference, other, method=method)
    assert result.longest_run <= 3
    # classic DTW holds or skips far longer on the slow takes (the jerks the method removes): on bye tired in
    # the default space (plain PCA scores), on wave exhausted in the paper's whitened space (plain scores
    # keep classic DTW's runs at 3 there)
    if "tired" in str(other):
        assert stylewarp.align(reference, other, method="dtw").longest_run > 20
    if "exhausted" in str(other):
        assert stylewarp.align(reference, other, method="dtw", whiten=True).longest_run > 20
        # the default (its smoothed map's path): runs of at most 4 frames inside the take; at the corners its
        # free rests may start the other take part-way into its idle lead-in (a cut, not a hold or a skip)
        default = stylewarp.align(reference, other, whiten=True)
        inner = default.path[(default.path[:, 0] > 0) & (default.path[:, 0] < len(default.time_map) - 1)]
        steps = np.diff(inner, axis=0)
        vertical, horizontal = (steps[:, 0] == 1) & (steps[:, 1] == 0), (steps[:, 0] == 0) & (steps[:, 1] == 1)
        assert max(_longest_true_run(vertical), _longest_true_run(horizontal)) <= 4


def _longest_true_run(mask):
    best = run = 0
    for value in mask:
        run = run + 1 if value else 0
        best = max(best, run)
    return best


def test_methods_and_params_pass_through(bye_normal):
    basis = stylewarp.EigenpostureBasis.fit(bye_normal, n_components=4)
    other = stylewarp.read_bvh(bye("angry"))
    x, y = basis.transform(bye_normal), basis.transform(other)
    for method, direct in [
        (stylewarp.Dtw(max_run=2), stylewarp.dtw(x, y, max_run=2)),
        (stylewarp.FastDtw(radius=3), stylewarp.fastdtw(x, y, radius=3)),
        (stylewarp.Adaptive(radius=5), stylewarp.adaptive_dtw(x, y, radius=5)),
    ]:
        result = stylewarp.align(bye_normal, other, method=method, basis=basis)
        np.testing.assert_array_equal(result.path, direct.path)
        assert result.cost == pytest.approx(direct.cost) and result.method == method
    summary = json.loads(json.dumps(result.to_dict()))
    assert stylewarp.method_from_dict(summary["method"]) == stylewarp.Adaptive(radius=5)
    assert len(summary["time_map"]) == len(bye_normal) and summary["path"][0] == [0, 0]
    assert summary["duration_ratio"] == pytest.approx(110 / 111)


def test_align_errors_name_the_problem(bye_normal):
    renamed = stylewarp.Motion.from_arrays(
        bye_normal.quaternions,
        joint_names=[n if n != "Hand_L" else "LeftHand" for n in bye_normal.joint_names],
        parents=bye_normal.parents,
        offsets=bye_normal.offsets,
    )
    with pytest.raises(stylewarp.InvalidInputError, match="Hand_L.*LeftHand"):
        stylewarp.align(bye_normal, renamed)
    with pytest.raises(stylewarp.InvalidInputError, match="method.*got \"sakoe\""):
        stylewarp.align(bye_normal, bye_normal, method="sakoe")
    with pytest.raises(stylewarp.InvalidInputError, match="`method`: must be a method object"):
        stylewarp.align(bye_normal, bye_normal, method=len)
    with pytest.raises(stylewarp.InvalidInputError, match="basis must be a stylewarp.EigenpostureBasis"):
        stylewarp.align(bye_normal, bye_normal, basis="x")
    with pytest.raises(stylewarp.InvalidInputError, match="must be a stylewarp.Motion"):
        stylewarp.align(bye_normal, 42)
    with pytest.raises(stylewarp.InvalidInputError, match="is a directory"):
        stylewarp.align(bye_normal, DATA)
    with pytest.raises(FileNotFoundError):
        stylewarp.align(bye_normal, "no/such/take.bvh")


# ---------------------------------------------------------------------------------------------- compare
def test_compare_styles_reports_every_take(bye_normal):
    takes = [bye("angry"), bye("tired"), bye("old")]
    comparison = stylewarp.compare_styles(bye_normal, takes, threads=2)
    assert list(comparison.alignments) == [p.stem for p in takes]
    report = json.loads(comparison.to_json())
    assert report["reference"]["frames"] == 111 and report["method"]["method"] == "velocity"
    basis = comparison.basis
    groups = np.asarray(basis.groups_)
    for row, take in zip(report["takes"], takes):
        frames = len(stylewarp.read_bvh(take))
        assert row["frames"] == frames and row["duration_ratio"] == pytest.approx(frames / 111)
        steps = np.diff(comparison.alignments[row["take"]].path, axis=0).tolist()
        runs, run = [0], 0
        for k, step in enumerate(steps):
            run = run + 1 if step != [1, 1] and k > 0 and step == steps[k - 1] else int(step != [1, 1])
            runs.append(run)
        assert row["longest_run"] == max(runs) == max(row["longest_hold"], row["longest_skip"])
        assert row["tempo_min"] <= row["tempo_mean"] <= row["tempo_max"] and row["tempo_std"] >= 0
        assert sum(row["residual_shares"].values()) == pytest.approx(1.0)
        # independent residual: scipy rotation vectors about the basis means, weighted, summed per
        # substructure
        warped = comparison.alignments[row["take"]].warped
        energy = np.zeros(len(groups))
        for j in range(len(groups)):
            mean = Rotation.from_quat(basis.means_[j]).inv()
            a = (mean * Rotation.from_quat(warped.quaternions[:, j])).as_rotvec()
            b = (mean * Rotation.from_quat(bye_normal.quaternions[:, j])).as_rotvec()
            energy[j] = basis.joint_weights_[j] ** 2 * np.sum((a - b) ** 2) / len(a)
        expected = {g: energy[groups == g].sum() / energy.sum() for g in SUBSTRUCTURES}
        for g in SUBSTRUCTURES:
            assert row["residual_shares"][g] == pytest.approx(expected[g], abs=1e-9)
        assert row["residual_energy"] == pytest.approx(energy.sum(), rel=1e-9)
    markdown = comparison.to_markdown()
    # names are escaped for Markdown: dataset-1_bye_angry_001 is dataset-1\_bye\_angry\_001 in the tables
    assert all(p.stem.replace("_", "\\_") in markdown for p in takes)
    assert "| take |" in markdown and "right_hand" in markdown
    # the same alignments as one-by-one align() calls on the same basis
    single = stylewarp.align(bye_normal, takes[1], basis=basis)
    np.testing.assert_array_equal(comparison.alignments[takes[1].stem].path, single.path)


def test_compare_styles_input_errors(bye_normal):
    with pytest.raises(ValueError, match="named"):
        stylewarp.compare_styles(bye_normal, [bye("angry"), bye("angry")])
    with pytest.raises(ValueError, match="empty"):
        stylewarp.compare_styles(bye_normal, {})
    progress = []
    stylewarp.compare_styles(
        bye_normal, {"a": bye("angry"), "o": bye("old")}, progress=lambda d, t: progress.append((d, t))
    )
    assert progress[-1] == (2, 2)


def test_plots_write_png_figures(tmp_path, bye_normal):
    pytest.importorskip("matplotlib")
    comparison = stylewarp.compare_styles(bye_normal, {"angry": bye("angry"), "tired": bye("tired")})
    result = comparison.alignments["tired"]
    for name, draw in [
        ("fig3.png", result.plot),
        ("fig4.png", result.plot_poses),
        ("tempo.png", comparison.plot),
    ]:
        fig = draw(tmp_path / name)
        assert (tmp_path / name).read_bytes()[:8] == PNG
        assert len(fig.axes) >= 1
    assert len(result.plot_poses(n_poses=4).axes) == 12
    with pytest.raises(ValueError, match="component"):
        result.plot(component=9)
