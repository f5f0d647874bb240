"""Open-begin/open-end DTW and stylewarp.find against brute force (plain numpy recursions over every
sub-range / every candidate), pruning against exhaustive search (hypothesis), bad inputs, and real takes."""

from __future__ import annotations

from pathlib import Path

import numpy as np
import pytest
from hypothesis import given, settings
from hypothesis import strategies as st
from hypothesis.extra.numpy import arrays

import stylewarp
from stylewarp import Dtw, InvalidInputError, StylewarpError

DATA = Path(__file__).parent / "data"
BYE = DATA / "dataset-1_bye_normal_001.bvh"
WAVE = DATA / "bandai" / "dataset-2_wave-right-hand_normal_001.bvh"


def closed_dtw(x: np.ndarray, y: np.ndarray) -> float:
    """Classic DTW from (0, 0) to (n-1, m-1), cell by cell."""
    d = np.sqrt(((x[:, None, :] - y[None, :, :]) ** 2).sum(-1))
    n, m = d.shape
    g = np.full((n + 1, m + 1), np.inf)
    g[0, 0] = 0.0
    for i in range(1, n + 1):
        for j in range(1, m + 1):
            g[i, j] = d[i - 1, j - 1] + min(g[i - 1, j - 1], g[i - 1, j], g[i, j - 1])
    return float(g[n, m])


def banded_candidate(q: np.ndarray, y: np.ndarray, s: int, r: int) -> float:
    """The search's candidate cost: DTW from (0, s), |j - s - i| <= r, best cell of the last row."""
    n, m = len(q), len(y)
    g = np.full((n, m), np.inf)
    for i in range(n):
        for j in range(s, m):
            if abs(j - s - i) > r:
                continue
            d = float(np.sqrt(((q[i] - y[j]) ** 2).sum()))
            if i == 0 and j == s:
                g[i, j] = d
                continue
            best = min(
                g[i - 1, j - 1] if i > 0 and j > s else np.inf,
                g[i - 1, j] if i > 0 else np.inf,
                g[i, j - 1] if j > s else np.inf,
            )
            g[i, j] = d + best
    return float(g[n - 1].min())


def exhaustive(q: np.ndarray, y: np.ndarray, k: int, r: int, excl: int) -> list[tuple[int, float]]:
    costs = sorted((banded_candidate(q, y, s, r), s) for s in range(len(y) - len(q) + r + 1))
    picks: list[tuple[int, float]] = []
    for c, s in costs:
        if len(picks) < k and all(abs(s - p) >= excl for p, _ in picks):
            picks.append((s, c))
    return picks


def path_cost(x: np.ndarray, y: np.ndarray, path: np.ndarray) -> float:
    return float(np.sqrt(((x[path[:, 0]] - y[path[:, 1]]) ** 2).sum(-1)).sum())


@pytest.mark.parametrize("ends", [(True, False), (False, True), (True, True)])
def test_open_ends_equal_the_best_closed_dtw_over_every_prefix_suffix_and_sub_range(ends):
    rng = np.random.default_rng(3)
    begin, end = ends
    for _ in range(25):
        n, m, d = rng.integers(1, 6), rng.integers(1, 12), rng.integers(1, 3)
        x, y = rng.normal(size=(n, d)), rng.normal(size=(m, d))
        a = stylewarp.dtw(x, y, open_begin=begin, open_end=end)
        starts = range(m) if begin else [0]
        best = min(
            closed_dtw(x, y[j0 : j1 + 1]) for j0 in starts for j1 in (range(j0, m) if end else [m - 1]) if j1 >= j0
        )
        assert a.cost == pytest.approx(best, rel=1e-12, abs=1e-12)
        path = a.path
        assert path[0, 0] == 0 and path[-1, 0] == n - 1
        assert {tuple(step) for step in np.diff(path, axis=0).tolist()} <= {(1, 0), (0, 1), (1, 1)}
        assert path_cost(x, y, path) == pytest.approx(best, rel=1e-12, abs=1e-12)
        if not begin:
            assert path[0, 1] == 0
        if not end:
            assert path[-1, 1] == m - 1
        j0, j1 = a.span
        assert a.time_map[0] >= j0 and a.time_map[-1] <= j1


def test_dtw_method_carries_the_switches():
    method = Dtw(band=5, open_begin=True, open_end=True)
    assert (method.open_begin, method.open_end) == (True, True)
    assert repr(method) == "Dtw(band=5, open_begin=True, open_end=True)"
    assert Dtw.from_dict(method.to_dict()) == method
    assert Dtw().to_dict()["open_begin"] is False
    assert Dtw(open_end=np.True_).open_end is True
    with pytest.raises(InvalidInputError, match="open_end"):
        Dtw(open_end="yes")
    with pytest.raises(InvalidInputError, match="open_begin"):
        Dtw(open_begin=1)
    # The explicit window honours them too.
    y = np.array([5.0, 1.0, 2.0, 3.0, 9.0])
    a = stylewarp.dtw([1.0, 2.0, 3.0], y, window=([0, 0, 0], [4, 4, 4]), open_begin=True, open_end=True)
    assert a.cost == 0.0 and a.span == (1, 3)


def test_find_equals_an_exhaustive_search_on_small_inputs():
    rng = np.random.default_rng(11)
    for case in range(12):
        n, d = int(rng.integers(2, 9)), int(rng.integers(1, 3))
        y = np.cumsum(rng.normal(size=(int(rng.integers(n, n + 40)), d)), axis=0)
        q = y[(at := int(rng.integers(0, len(y) - n + 1))) : at + n] + 0.1 * rng.normal(size=(n, d))
        k, r, excl = int(rng.integers(1, 4)), int(rng.integers(0, n)), int(rng.integers(1, n + 1))
        want = exhaustive(q, y, k, r, excl)
        got = stylewarp.find(q, y, k=k, band=r, exclusion=excl)
        assert [m.start for m in got] == [s for s, _ in want], case
        np.testing.assert_allclose([m.cost for m in got], [c for _, c in want], rtol=1e-10, atol=1e-12)
        for m in got:
            assert m.path[0].tolist() == [0, m.start] and m.path[-1].tolist() == [n - 1, m.end]
            assert path_cost(q, y, m.path) == pytest.approx(m.cost, rel=1e-10, abs=1e-12)
        assert got.candidates == len(y) - n + r + 1


@settings(max_examples=60, deadline=None)
@given(
    data=st.data(),
    n=st.integers(2, 12),
    extra=st.integers(0, 60),
    d=st.integers(1, 3),
    k=st.integers(1, 3),
)
def test_pruning_never_drops_the_true_best_matches(data, n, extra, d, k):
    values = st.floats(-5, 5, allow_nan=False, width=32)
    y = data.draw(arrays(np.float64, (n + extra, d), elements=values))
    q = data.draw(arrays(np.float64, (n, d), elements=values))
    r = data.draw(st.integers(0, n - 1))
    pruned = stylewarp.find(q, y, k=k, band=r)
    full = stylewarp.find(q, y, k=k, band=r, prune=False)
    assert full.verified == full.candidates
    assert [m.start for m in pruned] == [m.start for m in full]
    np.testing.assert_allclose([m.cost for m in pruned], [m.cost for m in full], rtol=1e-12, atol=1e-12)
    best = min(banded_candidate(q, y, s, r) for s in range(len(y) - n + r + 1))
    assert pruned[0].cost == pytest.approx(best, rel=1e-9, abs=1e-9)


def test_the_bounds_prune_most_candidates_of_a_long_random_walk():
    rng = np.random.default_rng(5)
    y = np.cumsum(rng.normal(size=(6000, 3)), axis=0)
    q = y[2500:2600] + 0.05 * rng.normal(size=(100, 3))
    result = stylewarp.find(q, y, k=3)
    assert result[0].start == 2500
    assert result.pruned_share > 0.9
    pruned = result.pruned_kim + result.pruned_keogh + result.pruned_keogh_reverse
    assert pruned + result.abandoned + result.verified - result.rechecked == result.candidates
    assert "pruned" in repr(result) and result.to_dict()["matches"][0]["start"] == 2500


@pytest.mark.parametrize(
    "kwargs, needle",
    [
        ({"k": 0}, "k"),
        ({"k": 2.5}, "k"),
        ({"band": -1}, "band"),
        ({"band": 10}, "band"),
        ({"exclusion": 0}, "exclusion"),
        ({"method": "velocity"}, "velocity"),
        ({"method": stylewarp.Adaptive()}, "adaptive"),
        ({"method": Dtw(open_end=True)}, "ends"),
    ],
)
def test_bad_search_arguments_are_named(kwargs, needle):
    q, y = np.zeros((10, 2)), np.ones((40, 2))
    with pytest.raises(StylewarpError, match=needle):
        stylewarp.find(q, y, **kwargs)


def test_bad_search_inputs_are_named():
    with pytest.raises(InvalidInputError, match="more than the"):
        stylewarp.find(np.zeros((50, 2)), np.zeros((40, 2)))
    with pytest.raises(InvalidInputError, match="features"):
        stylewarp.find(np.zeros((5, 2)), np.zeros((40, 3)))
    with pytest.raises(InvalidInputError, match="long"):
        stylewarp.find(np.zeros((5, 2)), np.full((40, 2), np.nan))
    with pytest.raises(InvalidInputError, match="both be"):
        stylewarp.find(BYE, np.zeros((40, 2)))


def test_a_cut_and_time_warped_segment_of_a_real_take_is_found_back():
    from stylewarp.warp import warp_motion

    take = stylewarp.read_bvh(WAVE)
    start, length = 60, 80
    segment = take[start : start + length]
    # Slower by 8 % with a smooth tempo change (known warp), then searched in the whole take.
    u = np.linspace(0.0, 1.0, int(length * 1.08))
    times = (length - 1) * (u + 0.04 * np.sin(np.pi * u))
    warped = warp_motion(segment, np.clip(times, 0, length - 1))
    # rest=None: the segment is cut mid-gesture, so the whole of it is searched (the rule would trim its slow
    # first frames and the match would start with them later).
    result = stylewarp.find(warped, take, k=3, rest=None)
    assert abs(result[0].start - start) <= 2
    assert abs(result[0].end - (start + length - 1)) <= 3
    assert result[0].start_time == pytest.approx(result[0].start * take.frame_time)


def test_align_with_open_ends_matches_a_segment_inside_the_longer_take():
    take = stylewarp.read_bvh(WAVE)
    segment = take[40:120]
    result = stylewarp.align(segment, take, method=Dtw(), open_begin=True, open_end=True)
    assert len(result.other) <= 84 and abs(len(result.other) - 80) <= 4
    j0, j1 = result.other_span
    assert abs(j0 - 40) <= 2 and abs(j1 - 119) <= 2 and len(result.other) == j1 - j0 + 1
    assert result.path[0].tolist() == [0, 0]
    assert result.cost < 1e-6
    with pytest.raises(InvalidInputError, match="velocity"):
        stylewarp.align(segment, take, open_end=True)
    with pytest.raises(InvalidInputError, match="adaptive"):
        stylewarp.align(segment, take, method="adaptive", open_begin=True)


def test_cli_find_prints_the_matches_and_writes_json(tmp_path, capsys):
    import json

    from stylewarp.cli import main

    query = tmp_path / "query.bvh"
    stylewarp.write_bvh(stylewarp.read_bvh(WAVE)[50:130], query)
    out = tmp_path / "matches.json"
    assert main(["find", str(query), str(WAVE), "--k", "2", "--json", str(out)]) == 0
    printed = capsys.readouterr().out
    assert "1. frames 5" in printed and "pruned" in printed and "(its frames 0-79)" in printed
    data = json.loads(out.read_text())
    # The cut's velocities differ from the take's within the Gaussian derivative's reach of its ends.
    assert abs(data["matches"][0]["start"] - 50) <= 2 and len(data["matches"]) == 2
    assert data["query_span"] == [0, 79]
    assert main(["find", str(query), str(WAVE), "--k", "1", "--features", "eigenpostures", "--no-rest"]) == 0
    assert "1. frames 50-129" in capsys.readouterr().out
    assert data["method"]["method"] == "dtw"
    # Outputs are checked before any work: an input as output, a missing folder.
    assert main(["find", str(query), str(WAVE), "--json", str(query)]) == 2
    assert main(["find", str(query), str(WAVE), "--json", str(tmp_path / "no" / "m.json")]) == 2
    assert main(["find", str(WAVE), str(query)]) == 1  # the query is longer than the take searched
    assert "more than the" in capsys.readouterr().err


@pytest.mark.parametrize(
    "method", [Dtw(max_run=2), Dtw(slope_weight=1.5), Dtw(slope_weight=1.3, slope_weight_mode="accumulated")]
)
def test_pruning_is_exact_under_every_step_rule(method):
    rng = np.random.default_rng(21)
    y = np.cumsum(rng.normal(size=(900, 2)), axis=0)
    q = y[300:360] + 0.1 * rng.normal(size=(60, 2))
    pruned = stylewarp.find(q, y, k=3, method=method)
    full = stylewarp.find(q, y, k=3, method=method, prune=False)
    assert [m.start for m in pruned] == [m.start for m in full] and pruned[0].start == 300
    np.testing.assert_allclose([m.cost for m in pruned], [m.cost for m in full], rtol=1e-12)
    assert pruned.verified < full.verified


def test_a_k_beyond_the_candidates_gives_every_match_there_is():
    # More matches than candidates is impossible: a huge k returns what fits, it does not allocate for k.
    rng = np.random.default_rng(3)
    query, long = rng.standard_normal((6, 2)), rng.standard_normal((40, 2))
    found = stylewarp.find(query, long, k=2**62, exclusion=3)
    starts = [m.start for m in found]
    assert 1 <= len(starts) <= 40 - 6 + 1
    assert all(abs(a - b) >= 3 for i, a in enumerate(starts) for b in starts[i + 1 :])
    assert len(stylewarp.find(query, long, k=2**62, exclusion=3, prune=False)) == len(starts)


def test_candidates_without_a_path_are_left_out_with_and_without_pruning():
    # With max_run=1 the last candidates (4 columns for 10 rows) have no path: they are not matches, and
    # pruning changes nothing.
    series = np.arange(10.0)[:, None]
    kwargs = dict(k=10, exclusion=1, band=6, method=Dtw(max_run=1))
    pruned = stylewarp.find(series, series, **kwargs)
    exhaustive = stylewarp.find(series, series, prune=False, **kwargs)
    assert [(m.start, m.end, m.cost) for m in pruned] == [(m.start, m.end, m.cost) for m in exhaustive]
    assert all(np.isfinite(m.cost) for m in pruned) and len(pruned) >= 1


SHARED = Path(__file__).resolve().parents[1].parent / "shared" / "mocap" / "bandai"
if not SHARED.exists():
    SHARED = Path("/work/shared/mocap/bandai")
DANCE = SHARED / "dataset-1_dance-short_normal_001.bvh"


def _concatenated(*paths: Path) -> stylewarp.Motion:
    """Real takes one after the other, each as recorded (idle parts kept)."""
    takes = [stylewarp.read_bvh(p) for p in paths]
    first = takes[0]
    return stylewarp.Motion(
        first.joint_names,
        first.parents,
        first.offsets,
        np.concatenate([t.quaternions for t in takes]),
        np.concatenate([t.positions for t in takes]),
        first.channels,
        first.end_sites,
        first.frame_time,
    )


def _banded_costs(q: np.ndarray, y: np.ndarray, r: int) -> np.ndarray:
    """Every start's candidate cost (classic DTW from (0, s), |j - s - i| <= r, best last-row cell), one
    start at a time over the band's 2r + 1 diagonals (vectorized over nothing but the distances)."""
    n, m = len(q), len(y)
    costs = np.full(m - n + r + 1, np.inf)
    for s in range(m - n + r + 1):
        width = min(n + r, m - s)
        d = np.sqrt(((q[:, None, :] - y[None, s : s + width, :]) ** 2).sum(-1))
        g = np.full((n, width), np.inf)
        for i in range(n):
            for j in range(max(0, i - r), min(width, i + r + 1)):
                if i == 0 and j == 0:
                    g[0, 0] = d[0, 0]
                    continue
                best = min(
                    g[i - 1, j - 1] if i and j else np.inf,
                    g[i - 1, j] if i else np.inf,
                    g[i, j - 1] if j else np.inf,
                )
                g[i, j] = d[i, j] + best
        costs[s] = g[n - 1].min()
    return costs


def test_find_on_real_takes_equals_a_brute_force_sliding_dtw_over_the_admitted_starts():
    from stylewarp.search import REST_SHARE, _series_pair

    # A real gesture (another style) searched in two real takes with their idle lead-ins: the search's own
    # series, scored at every start by a plain recursion; the starts at rest are left out by the rule.
    query = stylewarp.read_bvh(DATA / "dataset-1_bye_tired_001.bvh")[40:70]
    long = _concatenated(BYE, DATA / "dataset-1_byebye_normal_001.bvh")
    x, y, _, span, moving = _series_pair(query, long, None, REST_SHARE, 4, None)
    r, n = 3, len(x)
    costs = _banded_costs(x, y, r)
    starts = np.arange(len(costs))
    last = np.minimum(starts + n - 1 + r, len(y) - 1)
    first = np.maximum(starts + n - 1 - r, starts)
    can_end = np.array([moving[a : b + 1].any() for a, b in zip(first, last)])
    admitted = moving[starts] & can_end
    assert 0 < admitted.sum() < len(costs)  # the rule leaves out some starts, not all
    want = int(starts[admitted][np.argmin(costs[admitted])])
    for prune in (True, False):
        result = stylewarp.find(query, long, k=1, band=r, prune=prune)
        assert result.skipped_rest == int((~admitted).sum())
        assert result[0].start == want
        assert result[0].cost == pytest.approx(costs[want], rel=1e-9)
        assert result.query_span == span and result[0].path[0].tolist() == [span[0], want]


def test_a_query_cut_from_a_long_real_take_finds_its_own_position():
    long = _concatenated(BYE, DATA / "dataset-1_walk_normal_001.bvh", DATA / "dataset-1_byebye_normal_001.bvh")
    for start, length in ((20, 60), (150, 120), (len(long) - 100, 80)):
        result = stylewarp.find(long[start : start + length], long, k=1)
        first, last = result.query_span
        # The query's first searched frame is at start + first in the long take (the velocities at the cut
        # differ from the long take's within the Gaussian derivative's reach: allow 2 frames, 0.07 s).
        assert abs(result[0].start - (start + first)) <= 2, (start, result[0], result.query_span)
        assert abs(result[0].end - (start + last)) <= 4  # the open end: 0.13 s


@pytest.mark.skipif(not DANCE.exists(), reason="the shared mocap takes are not on this machine")
def test_the_idle_lead_in_of_dance_short_no_longer_wins():
    # Issue 27: another style of a gesture searched in dance-short landed in its idle lead-in (frames 0-174)
    # on eigenposture scores without a rest rule; the default search starts no match there.
    dance = stylewarp.read_bvh(DANCE)
    query = DATA / "dataset-1_walk_normal_001.bvh"
    old = stylewarp.find(query, dance, k=1, features="eigenpostures", rest=None)[0]
    assert old.start <= 174  # the failure the issue reports
    for path in (query, DATA / "dataset-1_bye_tired_001.bvh", BYE):
        result = stylewarp.find(path, dance, k=3)
        assert all(m.start > 174 for m in result), (path, result)
        assert result.skipped_rest >= 150


def test_find_refuses_features_and_rest_it_cannot_use():
    with pytest.raises(InvalidInputError, match="features must be one of"):
        stylewarp.find(BYE, BYE, features="poses")
    with pytest.raises(InvalidInputError, match="rest must be"):
        stylewarp.find(BYE, BYE, rest=1.5)
    with pytest.raises(InvalidInputError, match="features applies to takes"):
        stylewarp.find(np.zeros((5, 2)), np.zeros((40, 2)), features="velocity")
    with pytest.raises(InvalidInputError, match="basis applies to"):
        stylewarp.find(BYE, BYE, basis=stylewarp.EigenpostureBasis.fit(stylewarp.read_bvh(BYE)))
