"""Times full DTW with its path on two 4-D series of 7000 and 5950 frames, in one run, against peers.

Compared: ``stylewarp.dtw`` (full matrix, path), ``tslearn.metrics.dtw_path`` (path),
``dtaidistance.dtw_ndim.warping_paths`` (full cost matrix, path by ``best_path``) and
``dtaidistance.dtw_ndim.distance`` (C, distance only, no path). Each is timed as the best of ``--repeat`` runs
(after one warm-up run for the numba-compiled tslearn). Memory: the peak of Python-heap allocations traced by
``tracemalloc`` during one call (numpy buffers are traced; Rust's own allocations are not, so stylewarp's
Rust-side peak is reported separately as the growth of the process's peak RSS, ``ru_maxrss``, across its
first call, which runs before any peer).

Run: ``python benches/bench_dtw.py [--n 7000] [--m 5950] [--repeat 3]``.
"""

from __future__ import annotations

import argparse
import resource
import tracemalloc

import numpy as np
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


def main() -> None:
    parser = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    parser.add_argument("--n", type=int, default=7000)
    parser.add_argument("--m", type=int, default=5950)
    parser.add_argument("--repeat", type=int, default=3)
    args = parser.parse_args()
    x, y = series(args.n, 1), series(args.m, 2)
    cells = args.n * args.m

    rss_before = maxrss_mb()
    ours = stylewarp.dtw(x, y)
    rss_growth = maxrss_mb() - rss_before

    from dtaidistance import dtw_ndim
    from tslearn.metrics import dtw_path

    def dtai_paths():
        _, paths = dtw_ndim.warping_paths(x, y, use_c=True)
        from dtaidistance import dtw

        return dtw.best_path(paths)

    runs = {
        "stylewarp.dtw (path)": lambda: stylewarp.dtw(x, y),
        "stylewarp.dtw band=n/10 (path)": lambda: stylewarp.dtw(x, y, band=args.n // 10),
        "stylewarp.dtw max_run=2 (path)": lambda: stylewarp.dtw(x, y, max_run=2),
        "tslearn dtw_path (path)": lambda: dtw_path(x, y),
        "dtaidistance warping_paths (path)": dtai_paths,
        "dtaidistance distance (C, no path)": lambda: dtw_ndim.distance(x, y, use_c=True),
    }
    dtw_path(x[:50], y[:50])  # numba compilation outside the timing
    results = {}
    for name, fn in runs.items():
        t = best_time(fn, repeats=1 if "warping_paths" in name else args.repeat)
        results[name] = (t, traced_peak(fn))
        print(f"  timed {name}: {t:.3f} s", flush=True)

    # Same objective check: tslearn and dtaidistance accumulate squared distances (sqrt at the end), so only
    # the path lengths are comparable; stylewarp's cost is the sum of Euclidean distances.
    print(f"full DTW with path, {args.n} x {args.m} x 4 ({cells / 1e6:.1f} M cells); best of {args.repeat}")
    print(f"stylewarp cost {ours.cost:.3f}, path {len(ours.path)} cells; first call grew peak RSS by "
          f"{rss_growth:.1f} MB (Rust buffers included)")
    ref = results["stylewarp.dtw (path)"][0]
    print(f"{'method':<38}{'time s':>9}{'ns/cell':>9}{'x ours':>9}{'traced MB':>11}")
    for name, (t, peak) in results.items():
        print(f"{name:<38}{t:>9.3f}{t / cells * 1e9:>9.2f}{t / ref:>9.2f}{peak:>11.1f}")
    print(f"speed-up vs tslearn dtw_path: {results['tslearn dtw_path (path)'][0] / ref:.1f}x (target >= 8x)")
    print(f"speed-up vs dtaidistance distance-only: "
          f"{results['dtaidistance distance (C, no path)'][0] / ref:.2f}x (target >= 2.5x)")


if __name__ == "__main__":
    main()
