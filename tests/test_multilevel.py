"""Multi-level alignment (fastdtw, adaptive_dtw, align_batch) against independent references: brute-force
dynamic programmes written here, and synthetic pairs with a known warp."""

from __future__ import annotations

from pathlib import Path

import numpy as np
import pytest

import stylewarp
from stylewarp import InfeasibleAlignmentError, InvalidInputError


def smooth_series(n: int, d: int, seed: int) -> np.ndarray:
    """Smooth random signals: a few random sinusoids per feature."""
    rng = np.random.default_rng(seed)
    t = np.arange(n, dtype=np.float64)[:, None]
    out = np.zeros((n, d))
    for _ in range(4):
        out += rng.uniform(0.3, 1.0, d) * np.sin(t * rng.uniform(0.05, 0.3, d) + rng.uniform(0, 6, d))
    return out


def warp(x: np.ndarray, tau: np.ndarray) -> np.ndarray:
    """x resampled at the fractional frames tau (linear interpolation per feature)."""
    grid = np.arange(len(x))
    return np.stack([np.interp(tau, grid, x[:, c]) for c in range(x.shape[1])], axis=1)


def cdist(x: np.ndarray, y: np.ndarray) -> np.ndarray:
    return np.sqrt(((x[:, None, :] - y[None, :, :]) ** 2).sum(-1))


def brute_dtw(x: np.ndarray, y: np.ndarray) -> float:
    """Classic DTW cost over the full matrix."""
    d = cdist(x, y)
    n, m = d.shape
    g = np.full((n + 1, m + 1), np.inf)
    g[0, 0] = 0.0
    for i in range(1, n + 1):
        for j in range(1, m + 1):
            g[i, j] = d[i - 1, j - 1] + min(g[i - 1, j - 1], g[i - 1, j], g[i, j - 1])
    return float(g[n, m])


def brute_accumulated_slope(x: np.ndarray, y: np.ndarray, k: float) -> float:
    """The paper's g = d + min(g↘, k·g↓, k·g→) over the full matrix."""
    d = cdist(x, y)
    n, m = d.shape
    g = np.full((n, m), np.inf)
    for i in range(n):
        for j in range(m):
            if i == 0 and j == 0:
                g[i, j] = d[0, 0]
                continue
            best = min(
                g[i - 1, j - 1] if i and j else np.inf,
                k * g[i - 1, j] if i else np.inf,
                k * g[i, j - 1] if j else np.inf,
            )
            g[i, j] = d[i, j] + best
    return float(g[n - 1, m - 1])


def brute_max_run(x: np.ndarray, y: np.ndarray, limit: int) -> float:
    """Exact max_run DP: state (cell, direction, run length), at most `limit` equal non-diagonal steps."""
    d = cdist(x, y)
    n, m = d.shape
    inf = np.inf
    # best[i][j][(kind, run)]; kind 0 = diagonal/start, 1 = vertical, 2 = horizontal
    best: list[list[dict[tuple[int, int], float]]] = [[{} for _ in range(m)] for _ in range(n)]
    best[0][0][(0, 0)] = d[0, 0]
    for i in range(n):
        for j in range(m):
            cell = best[i][j]
            if i and j:
                prev = best[i - 1][j - 1]
                if prev:
                    cell[(0, 0)] = min(cell.get((0, 0), inf), min(prev.values()) + d[i, j])
            for kind, (pi, pj) in ((1, (i - 1, j)), (2, (i, j - 1))):
                if pi < 0 or pj < 0:
                    continue
                for (pkind, run), cost in best[pi][pj].items():
                    new_run = run + 1 if pkind == kind else 1
                    if new_run <= limit:
                        key = (kind, new_run)
                        cell[key] = min(cell.get(key, inf), cost + d[i, j])
    return min(best[n - 1][m - 1].values())


def assert_valid_path(path: np.ndarray, n: int, m: int) -> None:
    assert path.dtype == np.int64 and path.shape[1] == 2
    assert path[0].tolist() == [0, 0] and path[-1].tolist() == [n - 1, m - 1]
    steps = np.diff(path, axis=0)
    assert {tuple(s) for s in steps.tolist()} <= {(1, 0), (0, 1), (1, 1)}


def path_distance(x: np.ndarray, y: np.ndarray, path: np.ndarray) -> float:
    return float(np.linalg.norm(x[path[:, 0]] - y[path[:, 1]], axis=1).sum())


def tau_error(alignment: stylewarp.Alignment, tau: np.ndarray) -> float:
    """Mean |i(j) - tau(j)| over the frames j of y, i(j) the mean matched frame of x."""
    path = alignment.path
    m = len(tau)
    matched = np.bincount(path[:, 1], weights=path[:, 0].astype(float), minlength=m) / np.bincount(path[:, 1])
    return float(np.mean(np.abs(matched - tau)))


# ---------------------------------------------------------------------------------------------- fastdtw


@pytest.mark.parametrize(
    ("n", "m", "radius"), [(31, 27, 1), (40, 40, 0), (25, 39, 2), (33, 17, 3), (29, 31, 5)]
)
def test_fastdtw_never_below_the_exact_optimum(n: int, m: int, radius: int) -> None:
    x, y = smooth_series(n, 3, 1), smooth_series(m, 3, 2)
    a = stylewarp.fastdtw(x, y, radius=radius)
    assert_valid_path(a.path, n, m)
    assert a.cost >= brute_dtw(x, y) - 1e-9
    assert a.distance == pytest.approx(path_distance(x, y, a.path))
    assert a.cost == pytest.approx(a.distance)


@pytest.mark.parametrize(("n", "m"), [(21, 17), (17, 21), (23, 23), (9, 30)])
def test_fastdtw_is_exact_with_a_covering_radius(n: int, m: int) -> None:
    x, y = smooth_series(n, 2, 3), smooth_series(m, 2, 4)
    exact = brute_dtw(x, y)
    assert stylewarp.fastdtw(x, y, radius=min(n, m)).cost == pytest.approx(exact, abs=1e-9)
    # radius + 2 == min(n, m) is the reference code's base case as well.
    assert stylewarp.fastdtw(x, y, radius=min(n, m) - 2).cost == pytest.approx(exact, abs=1e-9)


def test_fastdtw_on_odd_lengths_recovers_a_known_warp() -> None:
    # n and m odd and different: every level has odd tails; the known warp must be found closely.
    x = smooth_series(301, 2, 5)
    tau = np.linspace(0, 1, 237) ** 1.2 * 300
    y = warp(x, tau)
    a = stylewarp.fastdtw(x, y, radius=3)
    assert_valid_path(a.path, 301, 237)
    assert tau_error(a, tau) < 1.0


# ---------------------------------------------------------------------------------------------- adaptive


def test_adaptive_runs_equal_the_exact_max_run_dp_when_the_window_covers_the_matrix() -> None:
    # 25 × 23, radius 20: one refinement level (the 13 × 12 base case) whose window covers the matrix; the
    # tempo ratio is close to 1, so every slope-derived limit is max_run itself.
    x, y = smooth_series(25, 2, 6), warp(smooth_series(25, 2, 6), np.linspace(0, 24, 23))
    y = y + 0.05 * smooth_series(23, 2, 7)
    for max_run in (1, 2):
        a = stylewarp.adaptive_dtw(x, y, radius=20, max_run=max_run, compensation_passes=0)
        assert a.cost == pytest.approx(brute_max_run(x, y, max_run), abs=1e-9)
        assert a.longest_run <= max_run


def test_adaptive_with_a_covering_radius_is_exact_at_the_base_case() -> None:
    x, y = smooth_series(14, 2, 8), smooth_series(11, 2, 9)
    runs = stylewarp.adaptive_dtw(x, y, radius=20, compensation_passes=0)
    assert runs.cost == pytest.approx(brute_dtw(x, y), abs=1e-9)
    paper = stylewarp.Adaptive.paper(radius=20, k0=1.5, compensation_passes=0).align(x, y)
    assert paper.cost == pytest.approx(brute_accumulated_slope(x, y, 1.5), abs=1e-9)


@pytest.mark.parametrize("seed", [0, 1, 2])
def test_adaptive_keeps_runs_within_max_run_when_the_tempo_allows_it(seed: int) -> None:
    # Smooth tempo, local speed in [0.6, 1.8] (ratio ≤ 2): the slope-derived limits are max_run everywhere.
    rng = np.random.default_rng(seed)
    x = smooth_series(600, 3, 10 + seed)
    speed = 1.2 + 0.6 * np.sin(np.linspace(0, rng.uniform(3, 6), 450) + rng.uniform(0, 3))
    tau = np.cumsum(speed)
    tau = (tau - tau[0]) / (tau[-1] - tau[0]) * 599
    y = 1.2 * warp(x, tau) + 0.1
    for max_run in (2, 3):
        a = stylewarp.adaptive_dtw(x, y, max_run=max_run)
        assert_valid_path(a.path, 600, 450)
        assert a.longest_run <= max_run
        assert a.distance == pytest.approx(path_distance(x, y, a.path))


def test_adaptive_stays_feasible_where_the_tempo_is_steeper_than_max_run_allows() -> None:
    x = smooth_series(400, 2, 12)
    y = warp(x, np.linspace(0, 399, 90))  # ratio 4.4 > max_run + 1
    with pytest.raises(InfeasibleAlignmentError):
        stylewarp.dtw(x, y, max_run=2)
    a = stylewarp.adaptive_dtw(x, y, radius=5)
    assert_valid_path(a.path, 400, 90)
    assert a.longest_run <= 8


def test_paper_schedule_gives_valid_paths_and_penalises_runs() -> None:
    x = smooth_series(300, 2, 13)
    tau = np.linspace(0, 1, 260) ** 1.3 * 299
    y = warp(x, tau)
    for mode in ("accumulated", "local"):
        a = stylewarp.Adaptive.paper(mode=mode, compensation_passes=0).align(x, y)
        assert_valid_path(a.path, 300, 260)
        assert a.cost >= a.distance - 1e-9  # weights ≥ 1 never lower the objective
    classic = stylewarp.fastdtw(x, y, radius=10)
    heavy = stylewarp.Adaptive.paper(increment=3.0, compensation_passes=0).align(x, y)
    assert heavy.non_diagonal_share <= classic.non_diagonal_share


def test_compensation_brings_the_path_closer_to_a_known_warp() -> None:
    # y(j) = 1.25 · x(τ(j)) + a slow offset + noise, local speed in [0.57, 1.71]: the gain and the drift
    # mislead the plain alignment; compensation must land closer to the known τ than no compensation (and
    # than classic DTW).
    for seed in (0, 1):
        rng = np.random.default_rng(seed)
        x = smooth_series(800, 4, 20 + seed)
        tau = np.linspace(0, 1, 700)
        tau = (tau + 0.04 * np.sin(2 * np.pi * 2 * tau)) * 799
        offset = smooth_series(700, 4, 30 + seed)
        offset = np.stack([np.convolve(o, np.ones(60) / 60, mode="same") for o in offset.T], axis=1)
        y = 1.25 * warp(x, tau) + offset + 0.1 * rng.standard_normal((700, 4))
        plain = tau_error(stylewarp.adaptive_dtw(x, y, compensation_passes=0), tau)
        classic = tau_error(stylewarp.dtw(x, y), tau)
        compensated = stylewarp.adaptive_dtw(x, y)
        error = tau_error(compensated, tau)
        assert error < 0.8 * plain and error < 0.8 * classic, (seed, error, plain, classic)
        assert compensated.distance == pytest.approx(path_distance(x, y, compensated.path))
        assert compensated.cost != pytest.approx(compensated.distance)  # cost is on the compensated y
        assert compensated.longest_run <= 2


# ---------------------------------------------------------------------------------------------- batch


@pytest.mark.parametrize(
    ("method", "single"),
    [
        ("adaptive", lambda x, y: stylewarp.adaptive_dtw(x, y)),
        (stylewarp.Adaptive.paper(radius=3), lambda x, y: stylewarp.Adaptive.paper(radius=3).align(x, y)),
        (stylewarp.FastDtw(radius=2), lambda x, y: stylewarp.fastdtw(x, y, radius=2)),
        (stylewarp.Dtw(max_run=3), lambda x, y: stylewarp.dtw(x, y, max_run=3)),
        (stylewarp.Dtw(band=8, slope_weight=2.0), lambda x, y: stylewarp.dtw(x, y, band=8, slope_weight=2.0)),
        ("velocity", lambda x, y: stylewarp.Velocity().align(x, y)),
        (stylewarp.Velocity(refine_passes=1, rest_share=False), lambda x, y: stylewarp.Velocity(
            refine_passes=1, rest_share=False).align(x, y)),
    ],
)
def test_batch_equals_serial_and_single_calls(method, single) -> None:
    xs = [smooth_series(60 + 9 * k, 2, 40 + k) for k in range(5)]
    ys = [smooth_series(70 - 4 * k, 2, 50 + k) for k in range(5)]
    expected = [single(x, y) for x, y in zip(xs, ys)]
    for threads in (None, 1, 2):
        got = stylewarp.align_batch(xs, ys, method=method, threads=threads)
        assert len(got) == len(expected)
        for g, e in zip(got, expected):
            np.testing.assert_array_equal(g.path, e.path)
            assert (g.cost, g.distance) == (e.cost, e.distance)
            np.testing.assert_array_equal(g.time_map, e.time_map)  # Velocity's smoothed map, the path's else


def test_batch_names_the_bad_pair() -> None:
    good = smooth_series(30, 2, 60)
    bad = good.copy()
    bad[4, 1] = np.nan
    with pytest.raises(InvalidInputError, match=r"pair 1: y contains a non-finite value .* row 4, column 1"):
        stylewarp.align_batch([good, good, good], [good, bad, good], method="fastdtw")
    with pytest.raises(InvalidInputError, match="pair 2: x must have shape"):
        stylewarp.align_batch([good, good, np.zeros((3, 2, 2))], [good, good, good])
    with pytest.raises(InfeasibleAlignmentError, match="pair 0"):
        stylewarp.align_batch([good[:5]], [good], method=stylewarp.Dtw(max_run=1))


@pytest.mark.parametrize(
    ("kwargs", "match"),
    [
        ({"method": "dtw2"}, 'method.*"adaptive", "fastdtw", "dtw", "velocity" or "repetitions"'),
        ({"method": 3}, "`method`: must be a method object"),
        ({"method": None}, "`method`: must be a method object"),
        ({"threads": 0}, "threads"),
        ({"threads": -2}, "threads"),
        ({"threads": 2**64}, "threads"),
        ({"threads": 1.5}, "threads"),
    ],
)
def test_batch_rejects_bad_parameters(kwargs: dict, match: str) -> None:
    x = smooth_series(20, 2, 61)
    with pytest.raises(InvalidInputError, match=match):
        stylewarp.align_batch([x], [x], **kwargs)


def test_batch_needs_one_y_per_x() -> None:
    x = smooth_series(20, 2, 62)
    with pytest.raises(InvalidInputError, match="one y per x"):
        stylewarp.align_batch([x, x], [x])
    assert stylewarp.align_batch([], []) == []


# ---------------------------------------------------------------------------------------------- bad inputs


@pytest.mark.parametrize("func", [stylewarp.fastdtw, stylewarp.adaptive_dtw])
def test_bad_inputs_raise_value_errors_naming_the_problem(func) -> None:
    x = smooth_series(30, 3, 70)
    nan = x.copy()
    nan[7, 2] = np.inf
    cases = [
        ((nan, x), {}, "x contains a non-finite value .* row 7, column 2"),
        ((x, np.zeros((0, 3))), {}, "y is empty"),
        ((x, np.zeros((5, 3, 1))), {}, "ndim=3"),
        ((x, x[:, :2]), {}, "3 features per frame but y has 2"),
        ((x, x), {"radius": -1}, "radius.*must be a non-negative whole number"),
        ((x, x), {"radius": 1.5}, "radius.*must be a non-negative whole number"),
        ((x, x), {"radius": 2**64}, "radius.*must be a non-negative whole number"),
        ((x, x + 1j), {}, "complex"),
        ((np.ma.masked_array(x, mask=x > 0), x), {}, "masked"),
        ((x, [["a"]]), {}, "numeric array"),
    ]
    for args, kwargs, match in cases:
        with pytest.raises(ValueError, match=match):
            func(*args, **kwargs)


@pytest.mark.parametrize(
    ("kwargs", "match"),
    [
        ({"max_run": -1}, "max_run"),
        ({"max_run": True}, "max_run"),
        ({"compensation_passes": -1}, "compensation_passes"),
        ({"compensation_sigma": float("nan")}, "compensation_sigma"),
        ({"compensation_sigma": 1e19}, "compensation_sigma"),
        ({"paper": True, "k0": 0.5}, "k0"),
        ({"paper": True, "increment": -1.0}, "increment"),
        ({"paper": True, "mode": "global"}, "mode"),
        ({"paper": True, "k0": "2"}, "k0"),
    ],
)
def test_adaptive_rejects_bad_parameters(kwargs: dict, match: str) -> None:
    kwargs = dict(kwargs)
    build = stylewarp.Adaptive.paper if kwargs.pop("paper", False) else stylewarp.Adaptive
    with pytest.raises(InvalidInputError, match=match):
        build(**kwargs)


def test_univariate_and_strided_inputs_are_accepted() -> None:
    x = smooth_series(50, 4, 72)
    strided = x[:, ::2]
    a = stylewarp.fastdtw(strided, np.ascontiguousarray(strided[::-1]), radius=2)
    assert_valid_path(a.path, 50, 50)
    b = stylewarp.adaptive_dtw(x[:, 0], x[::-1, 0].astype(np.float32))
    assert_valid_path(b.path, 50, 50)


def numpy_compensation(x: np.ndarray, y: np.ndarray, path: np.ndarray, sigma: float) -> np.ndarray:
    """The documented style compensation, written with numpy and scipy: per frame of y the mean of its matched x
    frames, per coordinate a least-squares gain clipped to [0.5, 2] and the residual smoothed by a Gaussian
    (``gaussian_filter1d(mode="nearest")``, support 4σ) as the slow offset; ``(y - offset) / gain``."""
    from scipy.ndimage import gaussian_filter1d

    matched = np.zeros_like(y)
    np.add.at(matched, path[:, 1], x[path[:, 0]])
    matched /= np.bincount(path[:, 1], minlength=len(y))[:, None]
    gains = np.clip((matched * y).sum(axis=0) / (matched * matched).sum(axis=0), 0.5, 2.0)
    offsets = gaussian_filter1d(y - gains * matched, sigma, axis=0, mode="nearest", truncate=4.0)
    return (y - offsets) / gains


def test_adaptive_on_real_takes_equals_dtw_of_the_compensated_take_when_the_radius_covers_it():
    # Real eigenposture coordinates of two styles. With a radius above both lengths there is no coarser level,
    # so adaptive_dtw is classic DTW, and each compensation pass is classic DTW of x against y compensated
    # along the previous path: checked against the exact DP and the compensation written with numpy/scipy.
    data = Path(__file__).parent / "data"
    reference = stylewarp.read_bvh(data / "dataset-1_bye_normal_001.bvh")
    other = stylewarp.read_bvh(data / "dataset-1_bye_tired_001.bvh")
    basis = stylewarp.EigenpostureBasis.fit(reference, n_components=4)
    x, y = basis.transform(reference), basis.transform(other)
    radius = max(len(x), len(y))
    plain = stylewarp.adaptive_dtw(x, y, radius=radius, compensation_passes=0)
    assert plain.cost == pytest.approx(brute_dtw(x, y), rel=1e-12)
    path = np.asarray(stylewarp.dtw(x, y).path)
    np.testing.assert_array_equal(np.asarray(plain.path), path)
    for passes in (1, 2):
        path = np.asarray(stylewarp.dtw(x, numpy_compensation(x, y, path, 8.0)).path)
        adaptive = stylewarp.adaptive_dtw(x, y, radius=radius, compensation_passes=passes)
        np.testing.assert_array_equal(np.asarray(adaptive.path), path)
        assert adaptive.distance == pytest.approx(np.linalg.norm(x[path[:, 0]] - y[path[:, 1]], axis=1).sum())
