"""The squared Euclidean local cost (``metric="sqeuclidean"``): against tslearn's ``dtw_path`` and against
brute-force references written here (windows, slope rules, open ends, ``max_run``), through every entry
point (``dtw``, ``Dtw``, explicit windows, ``align_batch``, the low-memory programme)."""

from __future__ import annotations

import itertools

import numpy as np
import pytest

import stylewarp
from stylewarp import Dtw, InvalidInputError, StylewarpError

INF = float("inf")


# ---------------------------------------------------------------- independent references


def squared_distances(x: np.ndarray, y: np.ndarray) -> np.ndarray:
    """δ(i, j) = ‖x_i − y_j‖², the squares summed feature after feature (tslearn's order)."""
    d = np.zeros((len(x), len(y)))
    for k in range(x.shape[1]):
        d += (x[:, None, k] - y[None, :, k]) ** 2
    return d


def band_mask(n: int, m: int, r: int) -> np.ndarray:
    if n == 1 or m == 1:
        return np.ones((n, m), bool)
    i, j = np.mgrid[0:n, 0:m]
    return np.abs(j * (n - 1) - i * (m - 1)) <= r * (n - 1)


def brute_dtw(
    delta: np.ndarray,
    mask: np.ndarray,
    rule: str = "symmetric",
    k: float = 1.0,
    open_begin: bool = False,
    open_end: bool = False,
) -> tuple[float, list[tuple[int, int]]]:
    """Full accumulated-cost matrix in plain loops, then a traceback that prefers the diagonal, then the
    vertical, then the horizontal predecessor among those forming the cell's cost (our stated tie rule).
    With ``open_begin`` row 0 starts afresh at every cell; with ``open_end`` the path ends at the cheapest
    cell of the last row (the leftmost on ties)."""
    n, m = delta.shape
    g = np.full((n, m), INF)

    def candidates(i: int, j: int) -> list[tuple[float, tuple[int, int]]]:
        d = delta[i, j]
        out = []
        for (pi, pj), weight in (((i - 1, j - 1), 1.0), ((i - 1, j), k), ((i, j - 1), k)):
            if pi < 0 or pj < 0:
                continue
            prev = g[pi, pj]
            if rule == "symmetric":
                out.append((prev + d, (pi, pj)))
            elif rule == "local":
                out.append((prev + (d if weight == 1.0 else k * d), (pi, pj)))
            else:  # accumulated
                out.append(((prev if weight == 1.0 else k * prev) + d, (pi, pj)))
        return out

    for i in range(n):
        for j in range(m):
            if not mask[i, j]:
                continue
            if i == 0 and (j == 0 or open_begin):
                g[i, j] = delta[i, j]
                continue
            g[i, j] = min((c for c, _ in candidates(i, j)), default=INF)
    end = int(np.argmin(g[-1])) if open_end else m - 1
    cost = g[-1, end]
    path = [(n - 1, end)]
    i, j = n - 1, end
    while i > 0 or (j > 0 and not open_begin):
        best = g[i, j]
        for c, cell in candidates(i, j):
            if c == best:
                i, j = cell
                break
        else:  # pragma: no cover - the cost came from some candidate
            raise AssertionError("no predecessor forms the cost")
        path.append((i, j))
    return cost, path[::-1]


def all_paths(n: int, m: int):
    """Every monotone path from (0, 0) to (n-1, m-1)."""

    def go(i, j, acc):
        if (i, j) == (n - 1, m - 1):
            yield acc
            return
        for di, dj in ((1, 1), (1, 0), (0, 1)):
            if i + di < n and j + dj < m:
                yield from go(i + di, j + dj, [*acc, (i + di, j + dj)])

    yield from go(0, 0, [(0, 0)])


def longest_run(path) -> int:
    steps = [(b[0] - a[0], b[1] - a[1]) for a, b in itertools.pairwise(path)]
    best = 0
    for step, group in itertools.groupby(steps):
        if step != (1, 1):
            best = max(best, len(list(group)))
    return best


def tslearn_dtw_path(x: np.ndarray, y: np.ndarray):
    tslearn_metrics = pytest.importorskip("tslearn.metrics")
    path, sim = tslearn_metrics.dtw_path(x, y)
    return [tuple(map(int, p)) for p in path], float(sim)


def path_cost(delta: np.ndarray, path) -> float:
    return float(sum(delta[i, j] for i, j in path))


def euclidean_along(x: np.ndarray, y: np.ndarray, path) -> float:
    return float(sum(np.linalg.norm(x[i] - y[j]) for i, j in path))


# ---------------------------------------------------------------- tslearn


@pytest.mark.parametrize("seed", range(12))
def test_random_inputs_give_tslearns_path_and_squared_distance(seed):
    rng = np.random.default_rng(seed)
    n, m, d = rng.integers(1, 160), rng.integers(1, 160), rng.integers(1, 5)
    x, y = rng.standard_normal((n, d)), rng.standard_normal((m, d))
    got = stylewarp.dtw(x, y, metric="sqeuclidean")
    path, sim = tslearn_dtw_path(x, y)
    # tslearn returns the square root of the accumulated cost.
    assert got.cost == pytest.approx(sim**2, rel=1e-12, abs=1e-300)
    delta = squared_distances(x, y)
    if got.path.tolist() != [list(p) for p in path]:
        # Our tie rule compares the candidate sums γ + δ, tslearn the neighbours' γ: they can differ only
        # where two neighbours' costs round to the same sum; then both paths cost the same.
        assert path_cost(delta, path) == pytest.approx(path_cost(delta, got.path), rel=1e-12)
    assert got.cost == pytest.approx(path_cost(delta, got.path), rel=1e-12)
    assert got.distance == pytest.approx(euclidean_along(x, y, got.path), rel=1e-12)


@pytest.mark.parametrize("seed", range(12))
def test_integer_inputs_give_tslearns_path_exactly_ties_included(seed):
    """Small integers make many equal-cost paths; every sum is exact, so both tie rules (diagonal, then
    vertical, then horizontal) see the same ties and pick the same path."""
    rng = np.random.default_rng(100 + seed)
    n, m, d = rng.integers(1, 80), rng.integers(1, 80), rng.integers(1, 4)
    levels = 2 if seed % 2 else 4
    x = rng.integers(0, levels, (n, d)).astype(float)
    y = rng.integers(0, levels, (m, d)).astype(float)
    got = stylewarp.dtw(x, y, metric="sqeuclidean")
    path, sim = tslearn_dtw_path(x, y)
    assert got.path.tolist() == [list(p) for p in path]
    assert got.cost == round(sim**2)
    assert got.cost == brute_dtw(squared_distances(x, y), np.ones((n, m), bool))[0]


def test_tslearns_docstring_examples():
    a = stylewarp.dtw([1.0, 2.0, 3.0], [1.0, 2.0, 2.0, 3.0], metric="sqeuclidean")
    assert a.path.tolist() == [[0, 0], [1, 1], [1, 2], [2, 3]] and a.cost == 0.0
    b = stylewarp.dtw([1.0, 2.0, 3.0], [1.0, 2.0, 2.0, 3.0, 4.0], metric="sqeuclidean")
    assert b.cost == 1.0


# ---------------------------------------------------------------- brute force


def random_case(rng: np.random.Generator, integers: bool, max_len: int = 14):
    n, m, d = rng.integers(1, max_len), rng.integers(1, max_len), rng.integers(1, 4)
    if integers:
        return rng.integers(-2, 3, (n, d)).astype(float), rng.integers(-2, 3, (m, d)).astype(float)
    return rng.standard_normal((n, d)), rng.standard_normal((m, d))


@pytest.mark.parametrize("seed", range(40))
def test_rules_bands_and_open_ends_match_brute_force(seed):
    rng = np.random.default_rng(1000 + seed)
    integers = seed % 2 == 0
    x, y = random_case(rng, integers)
    n, m = len(x), len(y)
    delta = squared_distances(x, y)
    band = None if seed % 3 == 0 else int(abs(n - m) + rng.integers(0, 4))
    mask = np.ones((n, m), bool) if band is None else band_mask(n, m, band)
    open_begin, open_end = bool(seed % 4 == 1), bool(seed % 5 == 2)
    k = 1.0 + float(rng.integers(1, 4)) / 2
    for kwargs, rule in (
        ({}, ("symmetric", 1.0)),
        ({"slope_weight": k}, ("local", k)),
        ({"slope_weight": k, "slope_weight_mode": "accumulated"}, ("accumulated", k)),
    ):
        got = stylewarp.dtw(x, y, band=band, open_begin=open_begin, open_end=open_end, metric="sqeuclidean", **kwargs)
        cost, path = brute_dtw(delta, mask, *rule, open_begin=open_begin, open_end=open_end)
        assert got.cost == pytest.approx(cost, rel=1e-12, abs=1e-12), kwargs
        if integers:
            # Exact sums: the same tie rule gives the same path.
            assert got.path.tolist() == [list(p) for p in path], kwargs
        assert got.distance == pytest.approx(euclidean_along(x, y, got.path), rel=1e-12)


@pytest.mark.parametrize("seed", range(8))
def test_explicit_windows_match_brute_force(seed):
    rng = np.random.default_rng(2000 + seed)
    x, y = random_case(rng, integers=seed % 2 == 0)
    n, m = len(x), len(y)
    mask = band_mask(n, m, int(abs(n - m) + 1))
    lo = np.array([np.flatnonzero(r).min() for r in mask])
    hi = np.array([np.flatnonzero(r).max() for r in mask])
    got = stylewarp.dtw(x, y, window=(lo, hi), metric="sqeuclidean")
    cost, path = brute_dtw(squared_distances(x, y), mask)
    assert got.cost == pytest.approx(cost, rel=1e-12, abs=1e-12)
    if seed % 2 == 0:
        assert got.path.tolist() == [list(p) for p in path]


@pytest.mark.parametrize("seed", range(20))
def test_max_run_is_the_best_limited_path(seed):
    rng = np.random.default_rng(3000 + seed)
    n, m = int(rng.integers(1, 7)), int(rng.integers(1, 7))
    x, y = rng.standard_normal((n, 2)), rng.standard_normal((m, 2))
    delta = squared_distances(x, y)
    max_run = int(rng.integers(1, 4))
    best = min((path_cost(delta, p) for p in all_paths(n, m) if longest_run(p) <= max_run), default=INF)
    if best == INF:
        with pytest.raises(stylewarp.InfeasibleAlignmentError):
            stylewarp.dtw(x, y, max_run=max_run, metric="sqeuclidean")
        return
    got = stylewarp.dtw(x, y, max_run=max_run, metric="sqeuclidean")
    assert got.cost == pytest.approx(best, rel=1e-12)
    assert longest_run(got.path.tolist()) <= max_run


def test_the_metric_changes_the_objective_not_the_distances_definition():
    """1 → 0 costs 1 and 1 → 3 costs 2 (Euclidean) or 1 and 4 (squared): paths through the cheaper cell,
    ``distance`` the Euclidean sum in both cases."""
    rng = np.random.default_rng(5)
    x, y = rng.standard_normal((30, 3)), rng.standard_normal((25, 3))
    e = stylewarp.dtw(x, y)
    s = stylewarp.dtw(x, y, metric="sqeuclidean")
    assert e.distance == pytest.approx(euclidean_along(x, y, e.path))
    assert s.distance == pytest.approx(euclidean_along(x, y, s.path))
    # Each is optimal for its own objective.
    delta = squared_distances(x, y)
    assert s.cost <= path_cost(delta, e.path) * (1 + 1e-12)
    assert e.cost <= euclidean_along(x, y, s.path) * (1 + 1e-12)


# ---------------------------------------------------------------- entry points


def test_low_memory_gives_the_same_path_and_cost():
    rng = np.random.default_rng(11)
    x, y = rng.integers(0, 3, (700, 2)).astype(float), rng.integers(0, 3, (650, 2)).astype(float)
    for kwargs in ({}, {"max_run": 3}, {"band": 80}):
        full = stylewarp.dtw(x, y, metric="sqeuclidean", **kwargs)
        # 455 000 cells: the full traceback (about 0.7 MB) does not fit in 550 kB, the checkpointed one does.
        low = stylewarp.dtw(x, y, metric="sqeuclidean", memory_limit=550_000, **kwargs)
        assert low.path.tolist() == full.path.tolist(), kwargs
        assert low.cost == full.cost and low.distance == full.distance, kwargs


def test_align_batch_honours_the_metric():
    rng = np.random.default_rng(12)
    xs = [rng.standard_normal((40 + 5 * i, 2)) for i in range(4)]
    ys = [rng.standard_normal((35 + 3 * i, 2)) for i in range(4)]
    method = Dtw(metric="sqeuclidean")
    for threads in (None, 1, 2):
        out = stylewarp.align_batch(xs, ys, method, threads=threads)
        for a, x, y in zip(out, xs, ys, strict=True):
            single = stylewarp.dtw(x, y, metric="sqeuclidean")
            assert a.cost == single.cost and a.path.tolist() == single.path.tolist()
            assert a.cost != stylewarp.dtw(x, y).cost


def test_method_object_round_trips():
    method = Dtw(band=5, max_run=2, metric="sqeuclidean")
    assert method.metric == "sqeuclidean"
    assert Dtw().metric == "euclidean"
    assert repr(method) == "Dtw(band=5, max_run=2, metric='sqeuclidean')"
    assert repr(Dtw()) == "Dtw()"
    assert "metric" in Dtw.parameters
    d = method.to_dict()
    assert d["metric"] == "sqeuclidean" and Dtw().to_dict()["metric"] == "euclidean"
    assert Dtw.from_dict(d) == method
    assert stylewarp.method_from_dict(d) == method
    assert Dtw.from_dict({"method": "dtw"}) == Dtw()
    assert method != Dtw(band=5, max_run=2)
    assert Dtw(metric="euclidean") == Dtw()


@pytest.mark.parametrize("bad", ["cityblock", "Euclidean", "", 3, b"sqeuclidean"])
def test_bad_metric_names_the_allowed_values(bad):
    for call in (
        lambda: Dtw(metric=bad),
        lambda: stylewarp.dtw([0.0, 1.0], [0.0, 1.0], metric=bad),
        lambda: Dtw.from_dict({"method": "dtw", "metric": bad}),
    ):
        with pytest.raises(InvalidInputError, match=r'metric.*"euclidean" or "sqeuclidean"') as info:
            call()
        assert isinstance(info.value, StylewarpError) and isinstance(info.value, ValueError)
