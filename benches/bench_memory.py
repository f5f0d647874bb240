"""Peak memory and time of exact DTW with its path when the full traceback does not fit (low memory).

Each run is a fresh Python process (so its peak resident memory, ``VmHWM``, is that run's): it builds two 4-D
random walks, records its resident memory before the call (interpreter, numpy, stylewarp and the inputs), runs
the alignment (best of ``--repeat`` calls below ``--n``, one call at ``--n`` and for linmdtw) and reports the
wall time, the peak resident memory of the whole process and the growth of the peak over that baseline.
Runs, all in one invocation so the ratios are same-run:

* ``--n`` × ``--n`` (default 100 000²) with stylewarp's default budget (1 GiB: the one-level plan) and with
  ``memory_limit=--budget`` (default 128 MiB: the two-level plan);
* 7000 × 5950 (the speed table's size) with the full matrix and forced into the one- and two-level plans, for
  the per-cell time ratio of the low-memory programme to the full-matrix one;
* linmdtw (Tralie & Dempsey's linear-memory exact DTW, CPU) on ``--peer-n`` × ``--peer-n`` (default 10 000²;
  its CPU version is slow enough that 100 000² would take hours) against stylewarp at the same size.

Run: ``python benches/bench_memory.py [--n 100000] [--budget 134217728] [--peer-n 10000] [--readme]``;
``--readme`` rewrites the ``bench_memory`` block of docs/performance.md.
"""

from __future__ import annotations

import argparse
import json
import os
import subprocess
import sys
import textwrap

from _readme import publish

CHILD = textwrap.dedent(
    """
    import json, sys, time
    import numpy as np

    def series(n, seed):
        rng = np.random.default_rng(seed)
        steps = rng.normal(size=(n + 20, 4))
        kernel = np.ones(20) / 20
        smooth = np.stack([np.convolve(steps[:, k], kernel, mode="valid")[:n] for k in range(4)], axis=1)
        return np.cumsum(smooth, axis=0)

    def status(key):
        with open("/proc/self/status") as f:
            for line in f:
                if line.startswith(key + ":"):
                    return int(line.split()[1]) / 1024
        return float("nan")

    tool, n, m, limit, repeat = sys.argv[1], int(sys.argv[2]), int(sys.argv[3]), int(sys.argv[4]), int(sys.argv[5])
    x, y = series(n, 1), series(m, 2)
    if tool == "stylewarp":
        import stylewarp
        run = lambda: stylewarp.dtw(x, y, memory_limit=limit or None)
        stylewarp.dtw(x[:50], y[:50])
    else:
        import linmdtw
        run = lambda: linmdtw.linmdtw(x, y, do_gpu=False)
    base = status("VmRSS")
    elapsed = cpu = float("inf")
    for _ in range(repeat):
        start, start_cpu = time.perf_counter(), time.process_time()
        result = run()
        elapsed = min(elapsed, time.perf_counter() - start)
        cpu = min(cpu, time.process_time() - start_cpu)
    cost = result.cost if tool == "stylewarp" else float(result[0])
    path = len(result.path) if tool == "stylewarp" else len(result[1])
    print(json.dumps({"seconds": elapsed, "cpu_seconds": cpu, "base_mb": base, "peak_mb": status("VmHWM"), "cost": cost,
                      "path": path}))
    """
)


def measure(tool: str, n: int, m: int, limit: int, repeat: int) -> dict:
    """Best time of ``repeat`` calls in a fresh process and its peak memory; ``limit`` 0 is the default budget."""
    out = subprocess.run(
        [sys.executable, "-c", CHILD, tool, str(n), str(m), str(limit), str(repeat)],
        check=True,
        capture_output=True,
        text=True,
    )
    return json.loads(out.stdout.strip().splitlines()[-1])


def main() -> None:
    parser = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    parser.add_argument("--n", type=int, default=100_000)
    parser.add_argument("--budget", type=int, default=128 * 2**20)
    parser.add_argument("--peer-n", type=int, default=10_000)
    parser.add_argument("--repeat", type=int, default=5, help="calls per run below --n (best time)")
    parser.add_argument("--skip-large", action="store_true", help="skip the --n × --n runs")
    parser.add_argument("--readme", action="store_true", help="rewrite the bench_memory block of docs/performance.md")
    args = parser.parse_args()
    runs = []
    if not args.skip_large:
        runs += [
            (f"stylewarp {args.n}² default 1 GiB budget (2 levels)", "stylewarp", args.n, args.n, 0),
            (f"stylewarp {args.n}² memory_limit={args.budget >> 20} MiB", "stylewarp", args.n, args.n, args.budget),
        ]
    runs += [
        ("stylewarp 7000×5950 full matrix", "stylewarp", 7000, 5950, 0),
        ("stylewarp 7000×5950 low memory, 1 level", "stylewarp", 7000, 5950, 16 << 20),
        ("stylewarp 7000×5950 low memory, 2 levels", "stylewarp", 7000, 5950, 3 << 20),
        ("stylewarp 30000² full matrix (memory_limit=2 GiB)", "stylewarp", 30_000, 30_000, 2 << 30),
        ("stylewarp 30000² low memory, 1 level", "stylewarp", 30_000, 30_000, 256 << 20),
        ("stylewarp 30000² low memory, 2 levels", "stylewarp", 30_000, 30_000, 16 << 20),
    ]
    try:
        import linmdtw  # noqa: F401

        p = args.peer_n
        runs += [
            (f"stylewarp {p}² low memory, 1 level", "stylewarp", p, p, 16 << 20),
            (f"linmdtw {p}² (CPU)", "linmdtw", p, p, 0),
        ]
    except ImportError:
        print("linmdtw is not installed (pip install cython wheel; pip install --no-build-isolation linmdtw)")
    load = os.getloadavg()[0]
    rows = []
    for name, tool, n, m, limit in runs:
        repeat = 1 if n >= args.n or tool == "linmdtw" else args.repeat if n < 30_000 else 2
        r = measure(tool, n, m, limit, repeat)
        r.update(name=name, ns_cell=r["seconds"] / (n * m) * 1e9, cpu_ns_cell=r["cpu_seconds"] / (n * m) * 1e9)
        rows.append(r)
        print(json.dumps(r), file=sys.stderr, flush=True)
    fulls = {r["name"].split()[1]: r for r in rows if "full matrix" in r["name"]}
    print(f"load average at start: {load:.2f}, at end: {os.getloadavg()[0]:.2f}")
    table = []
    for r in rows:
        # Against the full matrix of the same size where there is one, else the widest one measured.
        full = fulls.get(r["name"].split()[1], fulls.get("30000²"))
        wall_ratio = r["ns_cell"] / full["ns_cell"] if full else float("nan")
        cpu_ratio = r["cpu_ns_cell"] / full["cpu_ns_cell"] if full else float("nan")
        table.append([
            r["name"], f"{r['seconds']:.2f}", f"{r['ns_cell']:.2f}", f"{wall_ratio:.2f}×", f"{r['cpu_ns_cell']:.2f}",
            f"{cpu_ratio:.2f}×", f"{r['peak_mb']:.0f}", f"{r['peak_mb'] - r['base_mb']:.0f}", f"{r['cost']:.6g}",
        ])
    publish(
        "bench_memory",
        "Exact DTW with its path in low memory: 4-D random walks, each run a fresh process, peak = `VmHWM` of the "
        "whole process (its interpreter with numpy and stylewarp takes about 70 MB before the call); ratios "
        "against the full-matrix kernel of the same size, or of 30 000² for the sizes whose full matrix does not "
        "fit; targets: 100 000² under 200 MB at ≤ 3× the full matrix's time per cell",
        ["run", "wall s", "ns/cell wall", "wall × full matrix", "ns/cell CPU", "CPU × full matrix", "peak RSS MB",
         "over baseline MB", "cost"],
        table,
        args.readme,
    )


if __name__ == "__main__":
    main()
