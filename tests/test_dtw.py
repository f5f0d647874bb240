"""Tests of ``stylewarp.dtw`` against independent brute-force references written here."""

from __future__ import annotations

import re
from pathlib import Path

import numpy as np
import pytest
from hypothesis import given, settings
from hypothesis import strategies as st

import stylewarp
from stylewarp import Alignment, InfeasibleAlignmentError, InvalidInputError

INF = float("inf")
DATA = Path(__file__).parent / "data" / "mocap"


# ---------------------------------------------------------------- independent references


def local_distances(x: np.ndarray, y: np.ndarray) -> np.ndarray:
    x, y = np.atleast_2d(x.T).T, np.atleast_2d(y.T).T
    return np.sqrt(((x[:, None, :] - y[None, :, :]) ** 2).sum(-1))


def band_mask(n: int, m: int, r: int) -> np.ndarray:
    if n == 1 or m == 1:
        return np.ones((n, m), bool)
    i, j = np.mgrid[0:n, 0:m]
    return np.abs(j * (n - 1) - i * (m - 1)) <= r * (n - 1)


def brute_dp(delta: np.ndarray, mask: np.ndarray, rule: str = "symmetric", k: float = 1.0) -> float:
    """Full cost matrix in plain Python loops; cells outside ``mask`` are unreachable."""
    n, m = delta.shape
    g = np.full((n, m), INF)
    for i in range(n):
        for j in range(m):
            if not mask[i, j]:
                continue
            d = delta[i, j]
            if i == 0 and j == 0:
                g[i, j] = d
                continue
            diag = g[i - 1, j - 1] if i and j else INF
            up = g[i - 1, j] if i else INF
            left = g[i, j - 1] if j else INF
            if rule == "symmetric":
                g[i, j] = d + min(diag, up, left)
            elif rule == "local":
                g[i, j] = min(diag + d, up + k * d, left + k * d)
            else:
                g[i, j] = d + min(diag, k * up, k * left)
    return g[-1, -1]


def brute_max_run_states(delta: np.ndarray, mask: np.ndarray, max_run: int) -> float:
    """Exhaustive DP over (cell, last step kind, run length) with explicit state tuples, pushed forward cell by
    cell in row-major order (every predecessor of a cell comes before it). The states are kept per cell, so each
    stored state is expanded once: linear in the number of states."""
    n, m = delta.shape
    best: dict[tuple[int, int], dict[tuple[str, int], float]] = {(0, 0): {("d", 0): delta[0, 0]}}
    for i in range(n):
        for j in range(m):
            here = best.get((i, j), {}) if (i, j) == (n - 1, m - 1) else best.pop((i, j), {})
            for (kind, run), cost in here.items():
                for step, di, dj in (("d", 1, 1), ("v", 1, 0), ("h", 0, 1)):
                    pi, pj = i + di, j + dj
                    if pi >= n or pj >= m or not mask[pi, pj]:
                        continue
                    new_run = 0 if step == "d" else (run + 1 if step == kind else 1)
                    if new_run > max_run:
                        continue
                    states = best.setdefault((pi, pj), {})
                    states[(step, new_run)] = min(states.get((step, new_run), INF), cost + delta[pi, pj])
    return min(best.get((n - 1, m - 1), {}).values(), default=INF)


def all_paths(n: int, m: int):
    """Every monotone path from (0, 0) to (n-1, m-1) with steps (1,1), (1,0), (0,1)."""

    def go(path):
        i, j = path[-1]
        if (i, j) == (n - 1, m - 1):
            yield path
            return
        for di, dj in ((1, 1), (1, 0), (0, 1)):
            if i + di < n and j + dj < m:
                yield from go(path + [(i + di, j + dj)])

    yield from go([(0, 0)])


def runs(path) -> int:
    steps = [(b[0] - a[0], b[1] - a[1]) for a, b in zip(path, path[1:])]
    longest = current = 0
    last = (1, 1)
    for s in steps:
        current = 0 if s == (1, 1) else (current + 1 if s == last else 1)
        last = s
        longest = max(longest, current)
    return longest


def assert_valid_path(path: np.ndarray, n: int, m: int, mask: np.ndarray | None = None) -> None:
    assert path.dtype == np.int64 and path.ndim == 2 and path.shape[1] == 2
    assert tuple(path[0]) == (0, 0) and tuple(path[-1]) == (n - 1, m - 1)
    steps = {tuple(s) for s in np.diff(path, axis=0)}
    assert steps <= {(1, 1), (1, 0), (0, 1)}
    if mask is not None:
        assert mask[path[:, 0], path[:, 1]].all()


def random_pair(rng: np.random.Generator, max_len: int = 12):
    n, m, d = rng.integers(1, max_len + 1), rng.integers(1, max_len + 1), rng.integers(1, 5)
    return rng.normal(size=(n, d)), rng.normal(size=(m, d))


def min_band(n: int, m: int) -> int:
    return next(r for r in range(max(n, m) + 1) if _connected(band_mask(n, m, r)))


def _connected(mask: np.ndarray) -> bool:
    rows = [np.flatnonzero(r) for r in mask]
    if any(len(r) == 0 for r in rows):
        return False
    return all(b[0] <= a[-1] + 1 for a, b in zip(rows, rows[1:]))


# ---------------------------------------------------------------- against the brute force


@pytest.mark.parametrize("seed", range(40))
def test_one_state_rules_match_brute_force(seed):
    rng = np.random.default_rng(seed)
    x, y = random_pair(rng)
    delta = local_distances(x, y)
    n, m = delta.shape
    k = float(rng.uniform(1.0, 3.0))
    full = np.ones((n, m), bool)
    r = min_band(n, m) + int(rng.integers(0, 3))
    for kwargs, rule, mask in (
        ({}, "symmetric", full),
        ({"band": r}, "symmetric", band_mask(n, m, r)),
        ({"slope_weight": k}, "local", full),
        ({"slope_weight": k, "band": r}, "local", band_mask(n, m, r)),
        ({"slope_weight": k, "slope_weight_mode": "accumulated"}, "accumulated", full),
        ({"slope_weight": k, "slope_weight_mode": "accumulated", "band": r}, "accumulated", band_mask(n, m, r)),
    ):
        a = stylewarp.dtw(x, y, **kwargs)
        want = brute_dp(delta, mask, rule, k)
        assert a.cost == pytest.approx(want, rel=1e-10, abs=1e-12), kwargs
        assert_valid_path(a.path, n, m, mask)
        plain = delta[a.path[:, 0], a.path[:, 1]].sum()
        assert a.distance == pytest.approx(plain, rel=1e-10, abs=1e-12)
        if rule == "symmetric":
            assert a.cost == pytest.approx(a.distance, rel=1e-10, abs=1e-12)
        else:
            assert a.distance <= a.cost + 1e-9  # weights only add


@pytest.mark.parametrize("seed", range(40))
def test_max_run_matches_exhaustive_state_dp(seed):
    rng = np.random.default_rng(100 + seed)
    x, y = random_pair(rng, max_len=9)
    delta = local_distances(x, y)
    n, m = delta.shape
    for max_run in (0, 1, 2, 3):
        for band in (None, min_band(n, m) + 1):
            mask = np.ones((n, m), bool) if band is None else band_mask(n, m, band)
            want = brute_max_run_states(delta, mask, max_run)
            if want == INF:
                with pytest.raises(InfeasibleAlignmentError, match="max_run"):
                    stylewarp.dtw(x, y, max_run=max_run, band=band)
                continue
            a = stylewarp.dtw(x, y, max_run=max_run, band=band)
            assert a.cost == pytest.approx(want, rel=1e-10, abs=1e-12)
            assert a.cost == pytest.approx(a.distance, rel=1e-10, abs=1e-12)
            assert_valid_path(a.path, n, m, mask)
            assert a.longest_run <= max_run


@pytest.mark.parametrize("seed", range(25))
def test_max_run_is_optimal_over_all_paths(seed):
    """Enumeration of every monotone path proves the state DP optimal (not a greedy run counter)."""
    rng = np.random.default_rng(500 + seed)
    n, m = int(rng.integers(1, 7)), int(rng.integers(1, 7))
    x, y = rng.normal(size=(n, 2)), rng.normal(size=(m, 2))
    delta = local_distances(x, y)
    paths = list(all_paths(n, m))
    costs = np.array([sum(delta[i, j] for i, j in p) for p in paths])
    lengths = np.array([runs(p) for p in paths])
    for max_run in (1, 2):
        allowed = lengths <= max_run
        if not allowed.any():
            with pytest.raises(InfeasibleAlignmentError):
                stylewarp.dtw(x, y, max_run=max_run)
            continue
        a = stylewarp.dtw(x, y, max_run=max_run)
        assert a.cost == pytest.approx(costs[allowed].min(), rel=1e-10, abs=1e-12)
    assert stylewarp.dtw(x, y).cost == pytest.approx(costs.min(), rel=1e-10, abs=1e-12)


def test_max_run_beats_a_greedy_run_counter_case():
    """A case where following the argmin predecessor's run counter is sub-optimal: the exact DP must find
    the cheaper constrained path found by enumeration."""
    rng = np.random.default_rng(7)
    limited = [np.array(p) for p in all_paths(5, 7) if runs(p) <= 1]  # the paths do not depend on the series
    for _ in range(200):
        x, y = rng.normal(size=(5, 1)), rng.normal(size=(7, 1))
        delta = local_distances(x, y)
        best = min(delta[p[:, 0], p[:, 1]].sum() for p in limited)
        assert stylewarp.dtw(x, y, max_run=1).cost == pytest.approx(best, rel=1e-10)


def test_explicit_window_semantics():
    rng = np.random.default_rng(3)
    x, y = rng.normal(size=(8, 2)), rng.normal(size=(10, 2))
    lo = np.array([0, 0, 1, 2, 3, 5, 6, 7])
    hi = np.array([2, 3, 4, 5, 7, 8, 9, 9])
    mask = np.zeros((8, 10), bool)
    for i in range(8):
        mask[i, lo[i] : hi[i] + 1] = True
    a = stylewarp.dtw(x, y, window=(lo, hi))
    assert a.cost == pytest.approx(brute_dp(local_distances(x, y), mask), rel=1e-12)
    assert_valid_path(a.path, 8, 10, mask)
    # A list pair works as well as arrays.
    assert stylewarp.dtw(x, y, window=(lo.tolist(), hi.tolist())).cost == a.cost


# ---------------------------------------------------------------- properties

series = st.integers(1, 14).flatmap(
    lambda n: st.lists(st.floats(-10, 10, allow_nan=False), min_size=n, max_size=n).map(np.array)
)


@settings(max_examples=60, deadline=None)
@given(series, series)
def test_symmetric_cost_is_swap_symmetric_and_non_negative(x, y):
    a, b = stylewarp.dtw(x, y), stylewarp.dtw(y, x)
    assert a.cost >= 0
    assert a.cost == pytest.approx(b.cost, rel=1e-12, abs=1e-12)


@settings(max_examples=40, deadline=None)
@given(series)
def test_identical_series_cost_zero_on_the_diagonal(x):
    # Distinct consecutive frames so that the diagonal is the unique zero-cost path.
    x = np.cumsum(np.abs(x) + 1.0)
    for kwargs in ({}, {"max_run": 1}, {"slope_weight": 2.0}, {"band": 0}):
        a = stylewarp.dtw(x, x, **kwargs)
        assert a.cost == 0.0
        n = len(x)
        assert a.path.tolist() == [[i, i] for i in range(n)]
        assert a.longest_run == 0 and a.non_diagonal_share == 0.0


@settings(max_examples=40, deadline=None)
@given(series, series, st.integers(0, 5))
def test_wider_window_never_costs_more(x, y, extra):
    r = min_band(len(x), len(y)) + extra
    narrow, wide, full = (
        stylewarp.dtw(x, y, band=r).cost,
        stylewarp.dtw(x, y, band=r + 1).cost,
        stylewarp.dtw(x, y).cost,
    )
    assert full <= wide + 1e-9 and wide <= narrow + 1e-9


@settings(max_examples=40, deadline=None)
@given(series, series, st.integers(1, 4))
def test_max_run_paths_respect_the_limit(x, y, max_run):
    n, m = len(x), len(y)
    if max(n, m) > (max_run + 1) * min(n, m):
        with pytest.raises(InfeasibleAlignmentError, match="max_run ≥"):
            stylewarp.dtw(x, y, max_run=max_run)
        return
    a = stylewarp.dtw(x, y, max_run=max_run)
    assert a.longest_run <= max_run
    assert runs(a.path.tolist()) <= max_run
    assert a.cost >= stylewarp.dtw(x, y).cost - 1e-9


# ---------------------------------------------------------------- path metrics


def test_alignment_metrics_on_a_known_path():
    path = np.array([[0, 0], [1, 0], [2, 0], [3, 1], [3, 2], [3, 3], [4, 4]])
    a = Alignment(path, 1.5, 1.0)
    assert a.longest_run == 2  # two vertical steps, then (after a diagonal) two horizontal ones
    assert a.non_diagonal_share == pytest.approx(4 / 6)
    # Rows 0-2 hold column 0: one anchor at their centre (row 1), interpolated towards (3, 2); row 3 matches
    # columns 1-3 (mean 2).
    np.testing.assert_allclose(a.time_map, [0, 0, 1, 2, 4])
    assert "5×5 frames" in repr(a) and "cost=1.5" in repr(a) and "longest_run=2" in repr(a)
    h_then_v = Alignment(np.array([[0, 0], [0, 1], [1, 1], [1, 2]]), 0, 0)
    assert h_then_v.longest_run == 1  # a horizontal step then a vertical one are two runs of 1
    single = Alignment(np.array([[0, 0]]), 0.0, 0.0)
    assert single.longest_run == 0 and single.non_diagonal_share == 0.0


# ---------------------------------------------------------------- input handling


def test_accepts_f32_strided_and_1d_inputs():
    rng = np.random.default_rng(11)
    x64, y64 = rng.normal(size=(30, 3)), rng.normal(size=(40, 6))[:, ::2]
    ref = brute_dp(local_distances(x64, y64), np.ones((30, 40), bool))
    assert stylewarp.dtw(x64, y64).cost == pytest.approx(ref, rel=1e-12)
    x32 = x64.astype(np.float32)
    a32 = stylewarp.dtw(x32, y64)
    assert a32.cost == pytest.approx(
        brute_dp(local_distances(x32.astype(np.float64), y64), np.ones((30, 40), bool)), rel=1e-12
    )
    one_d = stylewarp.dtw(x64[:, 0], y64[:, 0])
    assert one_d.cost == pytest.approx(stylewarp.dtw(x64[:, :1], y64[:, :1]).cost)
    assert stylewarp.dtw(np.arange(5), np.arange(5)).cost == 0.0  # integer input


@pytest.mark.parametrize(
    "x, y, kwargs, match",
    [
        (np.zeros((0, 2)), np.zeros((3, 2)), {}, "x is empty"),
        (np.zeros((3, 2)), np.zeros((3, 0)), {}, "y is empty"),
        (np.zeros((3, 2, 1)), np.zeros((3, 2)), {}, "ndim=3"),
        (np.float64(1.0), np.zeros((3, 1)), {}, "ndim=0"),
        (np.array([[0.0], [np.nan]]), np.zeros((3, 1)), {}, "non-finite.*row 1"),
        (np.zeros((3, 1)), np.array([[0.0], [np.inf]]), {}, "non-finite"),
        (np.zeros((3, 2)), np.zeros((3, 3)), {}, "2 features.*3"),
        (np.array([["a"]]), np.zeros((3, 1)), {}, "numeric"),
        (np.zeros((3, 1)), np.zeros((9, 1)), {"band": 1}, "at least 2"),
        (np.zeros((3, 1)), np.zeros((4, 1)), {"band": -1}, "non-negative"),
        (np.zeros((3, 1)), np.zeros((4, 1)), {"band": 1.5}, "non-negative whole number"),
        (np.zeros((3, 1)), np.zeros((4, 1)), {"band": 1, "window": ([0, 0, 0], [3, 3, 3])}, "exclusive"),
        (np.zeros((3, 1)), np.zeros((4, 1)), {"window": ([0, 3, 3], [1, 3, 3])}, "not connected"),
        (np.zeros((3, 1)), np.zeros((4, 1)), {"window": ([1, 1, 1], [3, 3, 3])}, "lo\\[0\\] = 0"),
        (np.zeros((3, 1)), np.zeros((4, 1)), {"window": ([0, 0, 0], [3, 3, 2])}, "hi\\[2\\] = 3"),
        (np.zeros((3, 1)), np.zeros((4, 1)), {"window": ([0, 2, 1], [3, 3, 3])}, "not monotone"),
        (np.zeros((3, 1)), np.zeros((4, 1)), {"window": ([0, 0], [3, 3])}, "one entry per frame"),
        (np.zeros((3, 1)), np.zeros((4, 1)), {"window": ([0, -1, 0], [3, 3, 3])}, "negative"),
        (np.zeros((3, 1)), np.zeros((4, 1)), {"window": ([0, 0, 0], [3, 3, 9])}, "hi\\[2\\] = 3"),
        (np.zeros((3, 1)), np.zeros((4, 1)), {"window": ([0.5, 0, 0], [3, 3, 3])}, "integer"),
        (np.zeros((3, 1)), np.zeros((4, 1)), {"window": 5}, "pair"),
        (np.zeros((3, 1)), np.zeros((4, 1)), {"max_run": 1, "slope_weight": 2.0}, "exclusive"),
        (np.zeros((3, 1)), np.zeros((4, 1)), {"max_run": -2}, "non-negative"),
        (np.zeros((3, 1)), np.zeros((4, 1)), {"slope_weight": 0.5}, "≥ 1"),
        (np.zeros((3, 1)), np.zeros((4, 1)), {"slope_weight": float("nan")}, "finite"),
        (np.zeros((3, 1)), np.zeros((4, 1)), {"slope_weight": "2"}, "number"),
        (np.zeros((3, 1)), np.zeros((4, 1)), {"slope_weight": 2.0, "slope_weight_mode": "x"}, "accumulated"),
    ],
)
def test_bad_input_raises_value_error_naming_the_problem(x, y, kwargs, match):
    with pytest.raises(InvalidInputError, match=match) as info:
        stylewarp.dtw(x, y, **kwargs)
    assert isinstance(info.value, ValueError)


def test_infeasible_max_run_says_what_to_change():
    with pytest.raises(InfeasibleAlignmentError, match=r"ratio 3\.333.*max_run ≥ 3") as info:
        stylewarp.dtw(np.zeros((3, 1)), np.zeros((10, 1)), max_run=2)
    assert isinstance(info.value, ValueError)
    with pytest.raises(InfeasibleAlignmentError, match="too narrow"):
        # Length ratio 1 is fine for max_run=0, but a band that forces a detour is not.
        stylewarp.dtw(np.zeros((4, 1)), np.zeros((4, 1)), max_run=0, window=([0, 2, 3, 3], [1, 3, 3, 3]))


# ---------------------------------------------------------------- real data


def read_bvh_motion(path: Path) -> tuple[list[str], np.ndarray]:
    """Tiny BVH reader for the tests: joint names (all have 6 channels here) and the MOTION numbers."""
    text = path.read_text()
    header, motion = text.split("MOTION", 1)
    names = re.findall(r"(?:ROOT|JOINT)\s+(\S+)", header)
    assert header.count("CHANNELS 6") == len(names)
    rows = [line.split() for line in motion.strip().splitlines()[2:]]
    return names, np.array(rows, dtype=np.float64)


@pytest.fixture(scope="module")
def wave_takes():
    takes = []
    for name in ("dataset-2_wave-right-hand_normal_001.bvh", "dataset-2_wave-right-hand_normal_002.bvh"):
        joints, frames = read_bvh_motion(DATA / name)
        cols = [6 * joints.index(j) + 3 + c for j in ("UpperArm_R", "LowerArm_R", "Hand_R") for c in range(3)]
        takes.append(frames[:, cols] / 30.0)  # right-arm Euler angles (degrees, scaled)
    return takes


def test_real_takes_match_brute_force_and_dtw_python(wave_takes):
    x, y = wave_takes
    x, y = x[::2], y[::2]  # ~95 × 105 frames keeps the Python reference fast
    delta = local_distances(x, y)
    n, m = delta.shape
    a = stylewarp.dtw(x, y)
    assert a.cost == pytest.approx(brute_dp(delta, np.ones((n, m), bool)), rel=1e-12)
    dtw_python = pytest.importorskip("dtw")
    peer = dtw_python.dtw(x, y, dist_method="euclidean", step_pattern="symmetric1")
    assert a.cost == pytest.approx(peer.distance, rel=1e-9)
    limited = stylewarp.dtw(x, y, max_run=2)
    assert limited.cost == pytest.approx(brute_max_run_states(delta, np.ones((n, m), bool), 2), rel=1e-12)
    assert limited.longest_run <= 2 and limited.cost >= a.cost
    r = min_band(n, m) + 10
    banded = stylewarp.dtw(x, y, band=r)
    assert banded.cost == pytest.approx(brute_dp(delta, band_mask(n, m, r)), rel=1e-12)


def test_real_takes_full_resolution_against_dtw_python(wave_takes):
    x, y = wave_takes
    a = stylewarp.dtw(x, y)
    dtw_python = pytest.importorskip("dtw")
    peer = dtw_python.dtw(x, y, dist_method="euclidean", step_pattern="symmetric1")
    assert a.cost == pytest.approx(peer.distance, rel=1e-9)
    assert_valid_path(a.path, len(x), len(y))
    tm = a.time_map
    assert tm.shape == (len(x),) and np.all(np.diff(tm) >= 0)


def test_runs_of_holds_and_skips_against_a_plain_loop():
    from stylewarp import _core

    rng = np.random.default_rng(5)
    for _ in range(50):
        steps = rng.choice(3, size=rng.integers(0, 40))
        moves = np.array([[1, 1], [1, 0], [0, 1]])[steps]
        path = np.vstack([[0, 0], np.cumsum(moves, axis=0)]) if len(moves) else np.zeros((1, 2), int)
        expected, k = [], 0
        while k < len(steps):  # independent: scan the step kinds
            if steps[k] == 0:
                k += 1
                continue
            start = k
            while k < len(steps) and steps[k] == steps[start]:
                k += 1
            expected.append([0 if steps[start] == 1 else 1, start, k - start])
        assert _core.path_runs(np.ascontiguousarray(path, dtype=np.int64)).tolist() == expected
