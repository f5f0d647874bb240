"""Times full DTW with its path on two 4-D series of 7000 and 5950 frames, in one run, against peers.

Compared: ``stylewarp.dtw`` (full matrix, path) on all cores (the wavefront), on one core
(``RAYON_NUM_THREADS=1``) and on one core with the portable kernel (``STYLEWARP_SIMD=portable``), the last two in
child processes started from this run; the same with ``metric="sqeuclidean"`` (the peers' squared local cost) on
all cores and on one core, against tslearn on that same cost (its path is checked to be ours);
``tslearn.metrics.dtw_path`` (path), ``dtaidistance.dtw_ndim.warping_paths`` (full cost matrix, path by
``best_path``) and ``dtaidistance.dtw_ndim.distance`` (C, distance only, no path). Each
is timed as the best of ``--repeat`` runs (after one warm-up run for the numba-compiled tslearn). Memory: the
peak of Python-heap allocations traced by ``tracemalloc`` during one call (numpy buffers are traced; Rust's own
allocations are not, so stylewarp's Rust-side peak is reported separately as the growth of the process's peak
RSS, ``ru_maxrss``, across its first call, which runs before any peer).

Run: ``python benches/bench_dtw.py [--n 7000] [--m 5950] [--repeat 5] [--write-readme]``; ``--write-readme``
replaces the README's speed table between the ``<!-- bench_dtw:begin -->`` and ``<!-- bench_dtw:end -->`` markers
(``_readme.replace_block``). On a
busy machine the two wavefront workers are rarely scheduled at once; ``chrt -f 10 python benches/bench_dtw.py``
(real-time priority, root) stands in for an idle machine, and the table's header then says so.

``python benches/bench_dtw.py --under-load [--n 7000] [--rounds 5]`` times instead the parallel DP on a shared
machine (issue 27 §2): ``stylewarp.dtw`` on n × n frames on all cores against one core (``RAYON_NUM_THREADS=1``, a
child process), on the machine as it is and with one busy-loop process pinned to the last CPU (``taskset -c <last>
sh -c 'while :; do :; done'``, started and stopped around each loaded measurement), in interleaved rounds, and
prints the ratios with their spread over the rounds (targets: ≤ 0.55× quiet, ≤ 1.1× under the busy loop).
"""

from __future__ import annotations

import argparse
import json
import os
import re
import resource
import subprocess
import sys
import time
import tracemalloc
from pathlib import Path

import numpy as np
from _readme import replace_block
from _timing import best_time

import stylewarp


def series(n: int, seed: int) -> np.ndarray:
    """A smooth 4-D random walk (cumulative sum of smoothed Gaussian steps)."""
    rng = np.random.default_rng(seed)
    steps = rng.normal(size=(n + 20, 4))
    kernel = np.ones(20) / 20
    smooth = np.stack([np.convolve(steps[:, k], kernel, mode="valid")[:n] for k in range(4)], axis=1)
    return np.cumsum(smooth, axis=0)


def traced_peak(fn) -> float:
    tracemalloc.start()
    fn()
    peak = tracemalloc.get_traced_memory()[1]
    tracemalloc.stop()
    return peak / 2**20


def maxrss_mb() -> float:
    return resource.getrusage(resource.RUSAGE_SELF).ru_maxrss / 1024


def load_average() -> float:
    return os.getloadavg()[0]


def cpu_kernel() -> str:
    """The strip kernel stylewarp picks on this CPU (the best of AVX-512, AVX2, portable)."""
    try:
        flags = Path("/proc/cpuinfo").read_text()
    except OSError:
        return "portable"
    if all(re.search(rf"\b{f}\b", flags) for f in ("avx512f", "avx512vl", "avx512dq")):
        return "AVX-512"
    return "AVX2" if re.search(r"\bavx2\b", flags) else "portable"


def time_in_child(args: argparse.Namespace, env: dict[str, str], metric: str = "euclidean") -> float:
    """Best time of ``stylewarp.dtw`` under ``metric`` in a child process with extra environment ``env``."""
    command = [sys.executable, __file__, "--child", "--n", str(args.n), "--m", str(args.m),
               "--repeat", str(args.repeat), "--metric", metric]
    out = subprocess.run(command, env={**os.environ, **env}, check=True, capture_output=True, text=True)
    return float(json.loads(out.stdout.strip().splitlines()[-1])["time"])


def under_load(args: argparse.Namespace) -> None:
    """Prints all cores against one core, quiet and beside a pinned busy loop, as ratios (``--under-load``)."""
    n = args.n
    x, y = series(n, 1), series(n, 2)
    child = argparse.Namespace(n=n, m=n, repeat=1)
    last_cpu = (os.cpu_count() or 1) - 1
    all_cores = lambda: stylewarp.dtw(x, y)  # noqa: E731
    all_cores()
    times: dict[str, list[float]] = {"quiet one": [], "quiet all": [], "busy one": [], "busy all": []}
    print(f"under load: {n}x{n}x4, {os.cpu_count()} cpus, {args.rounds} interleaved rounds, "
          f"load average before {load_average():.2f}", flush=True)
    for _ in range(args.rounds):
        times["quiet one"].append(time_in_child(child, {"RAYON_NUM_THREADS": "1"}))
        times["quiet all"].append(best_time(all_cores, repeats=1))
        busy = subprocess.Popen(["taskset", "-c", str(last_cpu), "sh", "-c", "while :; do :; done"])
        try:
            time.sleep(0.05)
            times["busy one"].append(time_in_child(child, {"RAYON_NUM_THREADS": "1"}))
            times["busy all"].append(best_time(all_cores, repeats=1))
        finally:
            busy.kill()
            busy.wait()
    for name, ts in times.items():
        print(f"  {name:<10} best {min(ts) * 1e3:7.1f} ms (spread {min(ts) * 1e3:.1f}-{max(ts) * 1e3:.1f} ms)")
    for load, target in (("quiet", 0.55), ("busy", 1.1)):
        one, every = times[f"{load} one"], times[f"{load} all"]
        rounds = [a / b for a, b in zip(every, one)]
        ratio = min(every) / min(one)
        print(f"  {load}: all cores / one core = {ratio:.2f}x (best over best; per round {min(rounds):.2f}-"
              f"{max(rounds):.2f}x); target <= {target}x{'' if ratio <= target else ' (missed)'}")
    print(f"  load average after {load_average():.2f}")


def main() -> None:
    parser = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    parser.add_argument("--n", type=int, default=7000)
    parser.add_argument("--m", type=int, default=5950)
    parser.add_argument("--repeat", type=int, default=5)
    parser.add_argument("--write-readme", action="store_true", help="regenerate the README's DTW engine table")
    parser.add_argument("--under-load", action="store_true",
                        help="all cores against one core on n x n frames, quiet and beside a pinned busy loop")
    parser.add_argument("--rounds", type=int, default=5, help="interleaved rounds of --under-load")
    parser.add_argument("--child", action="store_true", help=argparse.SUPPRESS)
    parser.add_argument("--metric", default="euclidean", help=argparse.SUPPRESS)
    args = parser.parse_args()
    if args.under_load:
        under_load(args)
        return
    x, y = series(args.n, 1), series(args.m, 2)
    cells = args.n * args.m
    if args.child:
        stylewarp.dtw(x, y, metric=args.metric)
        best = best_time(lambda: stylewarp.dtw(x, y, metric=args.metric), repeats=args.repeat)
        print(json.dumps({"time": best}))
        return
    load_before = load_average()

    rss_before = maxrss_mb()
    ours = stylewarp.dtw(x, y)
    rss_growth = maxrss_mb() - rss_before

    from dtaidistance import dtw as dtai_dtw
    from dtaidistance import dtw_ndim
    from tslearn.metrics import dtw_path

    def dtai_paths():
        _, paths = dtw_ndim.warping_paths(x, y, use_c=True)
        return dtai_dtw.best_path(paths)

    runs = {
        "ours": lambda: stylewarp.dtw(x, y),
        "sqeuclidean": lambda: stylewarp.dtw(x, y, metric="sqeuclidean"),
        "band": lambda: stylewarp.dtw(x, y, band=args.n // 10),
        "max_run": lambda: stylewarp.dtw(x, y, max_run=2),
        "tslearn": lambda: dtw_path(x, y),
        "dtai_paths": dtai_paths,
        "dtai_distance": lambda: dtw_ndim.distance(x, y, use_c=True),
    }
    dtw_path(x[:50], y[:50])  # numba compilation outside the timing
    results: dict[str, tuple[float, float]] = {}
    for name, fn in runs.items():
        t = best_time(fn, repeats=1 if name == "dtai_paths" else args.repeat)
        results[name] = (t, traced_peak(fn))
        print(f"  timed {name}: {t:.4f} s", flush=True)
    one_core = time_in_child(args, {"RAYON_NUM_THREADS": "1"})
    portable = time_in_child(args, {"RAYON_NUM_THREADS": "1", "STYLEWARP_SIMD": "portable"})
    print(f"  timed one core: {one_core:.4f} s, portable kernel on one core: {portable:.4f} s", flush=True)
    sq_one_core = time_in_child(args, {"RAYON_NUM_THREADS": "1"}, metric="sqeuclidean")
    print(f"  timed sqeuclidean on one core: {sq_one_core:.4f} s", flush=True)
    peer_path, peer_sim = dtw_path(x, y)
    squared = stylewarp.dtw(x, y, metric="sqeuclidean")
    same_path = squared.path.tolist() == [list(p) for p in peer_path]
    same_cost = abs(squared.cost - float(peer_sim) ** 2) <= 1e-9 * squared.cost
    load = max(load_before, load_average())

    t = {name: r[0] for name, r in results.items()}
    ns = lambda s: s / cells * 1e9  # noqa: E731
    missed = lambda met: "" if met else " (missed)"  # noqa: E731
    ratio = t["tslearn"] / t["ours"]
    sq_ratio = t["tslearn"] / t["sqeuclidean"]
    sq_one_ratio = t["tslearn"] / sq_one_core
    kernel = cpu_kernel()
    realtime = hasattr(os, "sched_getscheduler") and os.sched_getscheduler(0) in (os.SCHED_FIFO, os.SCHED_RR)
    priority = ", real-time priority (`chrt -f`) for every contender" if realtime else ""
    rows = [
        f"DTW engine (`python benches/bench_dtw.py --write-readme`, {args.n}×{args.m}×4 = {cells / 1e6:.1f} M "
        f"cells, best of {args.repeat}, {kernel} kernel,",
        f"{os.cpu_count()} cores, load average {load:.1f}{priority}):",
        "",
        "| workload | stylewarp | peer, same run | ratio | target |",
        "|---|---|---|---|---|",
        f"| full DTW + path, wavefront on {os.cpu_count()} cores | {t['ours']:.4f} s ({ns(t['ours']):.2f} ns/cell) "
        f"| tslearn `dtw_path` {t['tslearn']:.3f} s | {ratio:.1f}× | ≥ 15× (aim 20×){missed(ratio >= 15)} |",
        f"| same, one core (`RAYON_NUM_THREADS=1`) | {one_core:.4f} s ({ns(one_core):.2f} ns/cell) "
        f"| tslearn `dtw_path` | {t['tslearn'] / one_core:.1f}× | — |",
        f"| full DTW + path, `metric=\"sqeuclidean\"` (the peers' cost), {os.cpu_count()} cores "
        f"| {t['sqeuclidean']:.4f} s ({ns(t['sqeuclidean']):.2f} ns/cell) | tslearn `dtw_path` {t['tslearn']:.3f} s"
        f"{'' if same_path and same_cost else ' (path or cost differs!)'} | {sq_ratio:.1f}× "
        f"| ≥ 20× (aim 30×){missed(sq_ratio >= 20)} |",
        f"| same, one core | {sq_one_core:.4f} s ({ns(sq_one_core):.2f} ns/cell) | tslearn `dtw_path` "
        f"| {sq_one_ratio:.1f}× | ≥ 8×{missed(sq_one_ratio >= 8)} |",
        f"| one core, portable kernel (`STYLEWARP_SIMD=portable`) | {portable:.4f} s "
        f"({ns(portable):.2f} ns/cell) | our {kernel} kernel, one core | {portable / one_core:.2f}× time | — |",
        f"| full DTW + path | {t['ours']:.4f} s | dtaidistance C distance only, no path, {t['dtai_distance']:.3f} s "
        f"| {t['dtai_distance'] / t['ours']:.1f}× | ≥ 2.5×{missed(t['dtai_distance'] / t['ours'] >= 2.5)} |",
        f"| same | {t['ours']:.4f} s | dtaidistance C `warping_paths` {t['dtai_paths']:.3f} s "
        f"| {t['dtai_paths'] / t['ours']:.0f}× | — |",
        f"| exact `max_run=2`, full matrix (serial) | {t['max_run']:.3f} s ({ns(t['max_run']):.1f} ns/cell) "
        "| — | — | — |",
        f"| banded DTW, radius n/10 | {t['band']:.4f} s | — | — | — |",
        f"| peak memory, full DTW + path | +{rss_growth:.0f} MB RSS (1 byte per cell) "
        f"| tslearn {results['tslearn'][1]:.0f} MB, dtaidistance {results['dtai_paths'][1]:.0f} MB traced "
        "| — | < 100 MB |",
    ]
    table = "\n".join(rows)
    print(f"stylewarp cost {ours.cost:.3f}, path {len(ours.path)} cells")
    print(
        f"sqeuclidean vs tslearn dtw_path: {sq_ratio:.1f}x on {os.cpu_count()} cores, {sq_one_ratio:.1f}x on one "
        f"core; same path: {same_path}, cost {squared.cost:.6g} vs tslearn {float(peer_sim) ** 2:.6g}"
    )
    print(table)
    if args.write_readme:
        replace_block("bench_dtw", table)


if __name__ == "__main__":
    main()
