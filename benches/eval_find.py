"""Subsequence search evaluation (the ``find`` tables of docs/evaluation.md): truth, speed, and peers in the same run.

1. **Cut segments** of ``dataset-1_dance-short_normal_001.bvh`` (1901 frames, 30 fps): ``--trials`` segments of
   2–5 s at random starts inside the take's active span (frames 298–1846: the first 10 s are an idle lead-in,
   where a segment has no place of its own), each time-warped by a known map (global rate 0.9–1.1× times a
   smooth local speed ``exp(0.25·g(t))``, g a cubic spline through Gaussian knots every 20 frames; scipy
   slerp) and stylized (each joint's deviation from its mean rotation scaled by 1.25 plus smooth noise of
   0.05 rad, as the known-warp evaluation does), then searched for in the whole take with
   ``stylewarp.find`` (query's basis, r = 4, the default 10 % band). Recall@1: the best match starts within
   0.2 s of the true start.
2. **Concatenated real takes**: the normal takes of ``bye``, ``byebye``, ``walk`` and ``dance-short`` concatenated
   in a shuffled order. Each is searched for (the take restyled and warped as in 1., band 15 %) and its best
   match must lie in its own take (at least half of the match; the start error is printed too); then every
   *other-style* take of ``bye``, ``byebye`` and ``walk`` (14–29 real styles each: tired, proud, childish,
   ...) is searched for with a 50 % band (styles change durations up to about 2×), and its best match must
   lie in the normal take of its gesture.
3. **Speed**: a ``--long``-frame (100 000) series of every dataset-1 take over and over, each copy warped and
   restyled afresh (as in 1.), projected on the basis of a 200-frame query cut from the dance (restyled
   too, so no exact copy exists), searched with a 10 % band (k = 5); best of 3 wall times, the
   pruned share and the counts of each bound.
4. **Peers** on the same 1-D (first eigenposture coordinate) and 4-D series, a ``--peer-long`` frame long
   series (their full-matrix methods need n × m memory): dtaidistance ``subsequence_alignment`` (C, best
   match), dtaidistance ``subsequence_search`` (LB_Keogh over the length-n windows, window = band) and tslearn
   ``dtw_subsequence_path``: time and whether their best match starts within 0.2 s of ours (their costs are
   sums of squared distances, so only locations are compared).

Parts 1 and 2 search eigenposture scores without a rest rule (``features="eigenpostures", rest=None``, ``find``'s
default before issue 27); ``benches/eval_find_takes.py`` evaluates the velocity default on long real takes.

Run: ``python benches/eval_find.py [--trials 40] [--long 100000] [--markdown]``; set ``RAYON_NUM_THREADS=2`` for
the 2-core target. Benchmarks are noisy under load: the ``uptime`` load is printed with the numbers.
"""

from __future__ import annotations

import argparse
import os
import sys
import time
from typing import Any

import numpy as np

import stylewarp
from stylewarp.motion import Motion

sys.path.insert(0, os.path.dirname(__file__))
from eval_known_warps import slerp_resample, smooth_noise, style_change  # noqa: E402

DATA = os.path.join(os.path.dirname(__file__), "..", "..", "shared", "mocap", "bandai")
DANCE = "dataset-1_dance-short_normal_001.bvh"
GESTURES = ("bye", "byebye", "walk")
#: The search these tables measure: eigenposture scores of the query's basis, every start a candidate (``find``'s
#: default before issue 27; the velocity default is evaluated by ``benches/eval_find_takes.py``).
EIGENPOSTURES: dict[str, Any] = {"features": "eigenpostures", "rest": None}


def load(name: str) -> Motion:
    return stylewarp.read_bvh(os.path.join(DATA, name))


def concatenate(takes: list[Motion]) -> Motion:
    """The takes one after the other (same skeleton); each take's root translation is kept as recorded."""
    first = takes[0]
    q = np.concatenate([t.quaternions for t in takes])
    p = np.concatenate([t.positions for t in takes])
    return Motion(
        first.joint_names, first.parents, first.offsets, q, p, first.channels, first.end_sites, first.frame_time
    )


def warped_and_styled(rng: np.random.Generator, take: Motion, means: np.ndarray, warp: bool = True) -> Motion:
    """A known smooth time warp (global rate 0.9–1.1×; none without ``warp``) and the style-like change of the
    known-warp evaluation."""
    n = len(take)
    m = int(round(n * rng.uniform(0.9, 1.1))) if warp else n
    speed = np.exp(0.25 * smooth_noise(rng, m, 1, 20)[:, 0]) if warp else np.ones(m)
    tau = np.concatenate([[0.0], np.cumsum(speed[:-1])])
    tau = tau / tau[-1] * (n - 1)
    q = style_change(rng, slerp_resample(take.quaternions, tau), means, 1.25, 0.05, 10)
    positions = np.stack(
        [np.interp(tau, np.arange(n), take.positions[:, j, k]) for j in range(take.n_joints) for k in range(3)], axis=1
    ).reshape(m, take.n_joints, 3)
    return Motion(
        take.joint_names, take.parents, take.offsets, q, positions, take.channels, take.end_sites, take.frame_time
    )


def active_span(take: Motion) -> tuple[int, int]:
    """First and last frame where the take moves: the speed of its eigenposture coordinates (Gaussian
    σ = 5 frames) at least 10 % of its 95th percentile, the velocity method's rest rule. A segment inside an
    idle lead-in has no place of its own (every start there matches equally well)."""
    from scipy.ndimage import gaussian_filter1d

    _, coords = stylewarp.EigenpostureBasis.fit_transform(take, whiten=False)
    speed = gaussian_filter1d(np.linalg.norm(np.gradient(coords, axis=0), axis=1), 5)
    moving = np.nonzero(speed >= 0.1 * np.quantile(speed, 0.95))[0]
    return int(moving[0]), int(moving[-1])


def cut_segments(trials: int, seed: int) -> dict:
    rng = np.random.default_rng(seed)
    take = load(DANCE)
    fps = 1.0 / take.frame_time
    tolerance = 0.2 * fps
    first, last = active_span(take)
    means = stylewarp.EigenpostureBasis.fit(take, whiten=False).means_
    hits, errors, times = 0, [], []
    for _ in range(trials):
        length = int(rng.integers(int(2 * fps), int(5 * fps)))
        start = int(rng.integers(first, last - length))
        query = warped_and_styled(rng, take[start : start + length], means)
        t0 = time.perf_counter()
        result = stylewarp.find(query, take, k=1, **EIGENPOSTURES)
        times.append(time.perf_counter() - t0)
        error = abs(result[0].start - start)
        errors.append(error / fps)
        hits += error <= tolerance
    return {
        "active_span": (first, last),
        "trials": trials,
        "recall_at_1": hits / trials,
        "median_start_error_s": float(np.median(errors)),
        "p90_start_error_s": float(np.quantile(errors, 0.9)),
        "mean_time_s": float(np.mean(times)),
    }


def concatenated_takes(seed: int) -> dict:
    """The normal takes of the four dataset-1 gestures concatenated; each found back (restyled, 15 % band),
    and every other-style take of bye, byebye and walk searched for (50 % band: styles change durations up
    to about 2×): the best match must lie in that gesture's take."""
    rng = np.random.default_rng(seed)
    names = [f"dataset-1_{g}_normal_001.bvh" for g in GESTURES] + [DANCE]
    order = rng.permutation(len(names))
    names = [names[i] for i in order]
    takes = [load(f) for f in names]
    long = concatenate(takes)
    bounds = np.cumsum([0] + [len(t) for t in takes])
    fps = 1.0 / long.frame_time

    def in_take(match: Any, index: int) -> bool:
        """Whether at least half of the match lies inside take ``index``."""
        lo, hi = max(match.start, bounds[index]), min(match.end + 1, bounds[index + 1])
        return hi - lo >= 0.5 * (match.end - match.start + 1)

    own, start_errors = 0, []
    for index, take in enumerate(takes):
        means = stylewarp.EigenpostureBasis.fit(take, whiten=False).means_
        query = warped_and_styled(rng, take, means)
        best = stylewarp.find(query, long, k=1, band=int(np.ceil(0.15 * len(query))), **EIGENPOSTURES)[0]
        own += in_take(best, index)
        start_errors.append(abs(best.start - bounds[index]) / fps)
    rows = []
    for gesture in GESTURES:
        index = [n.split("_")[1] for n in names].index(gesture)
        styles = sorted(f for f in os.listdir(DATA) if f.startswith(f"dataset-1_{gesture}_") and "_normal_" not in f)
        hits, pruned, landed = 0, [], {}
        for f in styles:
            query = load(f)
            result = stylewarp.find(query, long, k=1, band=len(query) // 2, **EIGENPOSTURES)
            hits += in_take(result[0], index)
            pruned.append(result.pruned_share + result.abandoned / result.candidates)
            where = names[int(np.searchsorted(bounds, (result[0].start + result[0].end) // 2, side="right") - 1)]
            landed[where.split("_")[1]] = landed.get(where.split("_")[1], 0) + 1
        rows.append((gesture, len(styles), hits / len(styles), float(np.mean(pruned)), landed))
    return {
        "frames": len(long),
        "own_found": own,
        "own_total": len(names),
        "own_start_error_s": [round(e, 3) for e in start_errors],
        "styles": rows,
    }


def long_series(total: int, query_len: int, seed: int) -> tuple[np.ndarray, np.ndarray]:
    """A ``query_len``-frame query cut from the dance (restyled, so that no exact copy exists) and a
    ``total``-frame concatenation of every dataset-1 take, over and over, each copy warped and restyled
    afresh, both on the query's basis (r = 4, PCA scores)."""
    rng = np.random.default_rng(seed)
    dance = load(DANCE)
    start = int(rng.integers(0, len(dance) - query_len))
    means = stylewarp.EigenpostureBasis.fit(dance, whiten=False).means_
    query = warped_and_styled(rng, dance[start : start + query_len], means, warp=False)
    basis, x = stylewarp.EigenpostureBasis.fit_transform(query, whiten=False)
    files = sorted(f for f in os.listdir(DATA) if f.startswith("dataset-1_") and f.endswith(".bvh"))
    takes = [load(f) for f in files]
    take_means = [stylewarp.EigenpostureBasis.fit(t, whiten=False).means_ for t in takes]
    coords, frames = [], 0
    while frames < total:
        for take, m in zip(takes, take_means):
            y = basis.transform(warped_and_styled(rng, take, m))
            coords.append(y)
            frames += len(y)
            if frames >= total:
                break
    return np.ascontiguousarray(x), np.ascontiguousarray(np.concatenate(coords)[:total])


def speed(total: int, seed: int) -> dict:
    x, y = long_series(total, 200, seed)
    band = 20
    timings = []
    for _ in range(3):
        t0 = time.perf_counter()
        result = stylewarp.find(x, y, k=5, band=band)
        timings.append(time.perf_counter() - t0)
    return {"frames": len(y), "query": len(x), "band": band, "best_s": min(timings), "result": result}


def peers(total: int, seed: int) -> list[tuple]:
    from dtaidistance.subsequence.dtw import subsequence_alignment, subsequence_search
    from tslearn.metrics import dtw_subsequence_path

    x, y = long_series(total, 200, seed + 1)
    n, band = len(x), 20
    # Warm-up (tslearn compiles with numba on first use; dtaidistance loads its C library).
    dtw_subsequence_path(x[:10], y[:50])
    dtw_subsequence_path(x[:10, :1], y[:50, :1])
    subsequence_alignment(x[:10, 0].copy(), y[:50, 0].copy(), use_c=True).best_match()
    tolerance = 6  # 0.2 s at 30 fps
    rows = []
    for label, (q, s) in (("1-D", (x[:, :1], y[:, :1])), ("4-D", (x, y))):
        t0 = time.perf_counter()
        ours = stylewarp.find(q, s, k=1, band=band)[0].start
        ours_t = time.perf_counter() - t0
        t0 = time.perf_counter()
        exhaustive = stylewarp.find(q, s, k=1, band=band, prune=False)[0].start
        exhaustive_t = time.perf_counter() - t0
        rows.append((label, "stylewarp.find (LB cascade)", ours_t, 1.0, "—"))
        rows.append(
            (
                label,
                "stylewarp.find, no pruning",
                exhaustive_t,
                exhaustive_t / ours_t,
                "yes" if exhaustive == ours else f"no ({exhaustive})",
            )
        )
        q1, s1 = (q[:, 0].copy(), s[:, 0].copy()) if q.shape[1] == 1 else (q, s)
        try:
            t0 = time.perf_counter()
            sa = subsequence_alignment(q1, s1, use_c=True)
            match = sa.best_match()
            t = time.perf_counter() - t0
            start = int(match.segment[0])
            rows.append(
                (
                    label,
                    "dtaidistance subsequence_alignment",
                    t,
                    t / ours_t,
                    "yes" if abs(start - ours) <= tolerance else f"no ({start})",
                )
            )
        except Exception as exc:  # noqa: BLE001 — a peer's limitation is a result, not a failure
            rows.append((label, "dtaidistance subsequence_alignment", float("nan"), float("nan"), f"error: {exc}"))
        try:
            windows = [s1[i : i + n] for i in range(len(s1) - n + 1)]
            t0 = time.perf_counter()
            ss = subsequence_search(q1, windows, dists_options={"window": band}, use_lb=True, use_c=True)
            match = ss.best_match()
            t = time.perf_counter() - t0
            start = int(match.idx)
            rows.append(
                (
                    label,
                    "dtaidistance subsequence_search",
                    t,
                    t / ours_t,
                    "yes" if abs(start - ours) <= tolerance else f"no ({start})",
                )
            )
        except Exception as exc:  # noqa: BLE001
            rows.append((label, "dtaidistance subsequence_search", float("nan"), float("nan"), f"error: {exc}"))
        t0 = time.perf_counter()
        path, _ = dtw_subsequence_path(q, s)
        t = time.perf_counter() - t0
        start = int(path[0][1])
        rows.append(
            (
                label,
                "tslearn dtw_subsequence_path",
                t,
                t / ours_t,
                "yes" if abs(start - ours) <= tolerance else f"no ({start})",
            )
        )
    return rows


def main() -> None:
    parser = argparse.ArgumentParser(description=__doc__.split("\n")[0])
    parser.add_argument("--trials", type=int, default=40)
    parser.add_argument("--long", type=int, default=100_000)
    parser.add_argument("--peer-long", type=int, default=20_000)
    parser.add_argument("--seed", type=int, default=0)
    parser.add_argument("--markdown", action="store_true")
    args = parser.parse_args()

    load_avg = os.getloadavg()[0]
    cut = cut_segments(args.trials, args.seed)
    print(f"cut segments: {cut}")
    concat = concatenated_takes(args.seed)
    print(f"concatenated takes: {concat}")
    fast = speed(args.long, args.seed)
    r = fast["result"]
    print(
        f"speed: {fast['frames']} frames, query {fast['query']}, band {fast['band']}: {fast['best_s']:.3f} s, "
        f"{r.candidates} candidates, pruned {100 * r.pruned_share:.2f} % (LB_Kim {r.pruned_kim}, LB_Keogh "
        f"{r.pruned_keogh}, reverse {r.pruned_keogh_reverse}), abandoned {r.abandoned}, verified {r.verified} "
        f"(rechecked {r.rechecked}); "
        "threads "
        f"{os.environ.get('RAYON_NUM_THREADS', os.cpu_count())}"
    )
    rows = peers(args.peer_long, args.seed)
    print(f"load average at start: {load_avg:.2f}, at end: {os.getloadavg()[0]:.2f}")
    if args.markdown:
        print("\n| series | method | time (s) | × ours | same best start (±0.2 s) |")
        print("|---|---|---:|---:|---|")
        for label, name, t, ratio, agree in rows:
            print(f"| {label} | {name} | {t:.3f} | {ratio:.1f} | {agree} |")
        print("\n| gesture | other-style queries | best match in the right take | landed in | pruned + abandoned |")
        print("|---|---:|---:|---|---:|")
        for gesture, count, share, pruned, landed in concat["styles"]:
            where = ", ".join(f"{k} {v}" for k, v in sorted(landed.items()))
            print(f"| {gesture} | {count} | {share:.2f} | {where} | {100 * pruned:.1f} % |")
    else:
        for row in rows:
            print(row)


if __name__ == "__main__":
    main()
