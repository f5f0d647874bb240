"""Speed of the multi-level aligners, as same-run ratios (the speed tables of docs/performance.md).

Run: ``python benches/bench_multilevel.py [--readme]`` (after ``maturin develop --release``; ``--readme``
rewrites the ``bench_multilevel`` block of docs/performance.md with the table). Series: smooth random 4-D
signals; the second of each pair is a known warp of the first (local speed 0.6–1.6), scaled by 1.25, plus
noise.

* our ``fastdtw(radius=10)`` vs PyPI ``fastdtw.fastdtw(x, y, radius=10, dist=2)`` at 7000 frames
  (target ≥ 300×; PyPI is run once, it takes seconds);
* ``adaptive_dtw`` (defaults) vs our ``fastdtw(10)`` (target ≤ 2×), and without its compensation passes;
* linearity: ``adaptive_dtw`` at 28000 vs 7000 frames (target ≤ 5.5× the time for 4× the frames);
* ``align_batch`` (Adaptive) of 16 pairs (1000 frames), ``threads=None`` vs ``threads=1`` (target ≥ 0.75 × cores);
* peak memory of ``adaptive_dtw`` at 100 000 frames: in a fresh subprocess that has loaded the inputs, the
  peak-RSS counter is reset (``/proc/self/clear_refs``, Linux) and the growth of ``VmHWM`` over ``VmRSS``
  during the call is reported (the path's numpy array included; the interpreter and inputs not).
"""

from __future__ import annotations

import argparse
import os
import subprocess
import sys
import tempfile
import time

import numpy as np
from _readme import publish
from _timing import best_time
from scipy.ndimage import gaussian_filter1d

import stylewarp


def smooth_signal(n: int, seed: int, d: int = 4) -> np.ndarray:
    """White noise low-passed by a Gaussian of 15 frames, normalised to unit variance per feature."""
    noise = np.random.default_rng(seed).standard_normal((n, d))
    signal = gaussian_filter1d(noise, 15.0, axis=0, mode="nearest")
    return signal / signal.std(axis=0)


def warped_pair(n: int, seed: int) -> tuple[np.ndarray, np.ndarray]:
    rng = np.random.default_rng(seed + 1000)
    x = smooth_signal(n, seed)
    m = int(n * 0.85)
    speed = 1.1 + 0.5 * np.sin(np.linspace(0, 8, m) + rng.uniform(0, 6))
    tau = np.cumsum(speed)
    tau = (tau - tau[0]) / (tau[-1] - tau[0]) * (n - 1)
    grid = np.arange(n)
    y = 1.25 * np.stack([np.interp(tau, grid, x[:, c]) for c in range(x.shape[1])], axis=1)
    return x, y + 0.02 * rng.standard_normal(y.shape)


MEMORY_CHILD = """
import sys, numpy as np, stylewarp

def status_kb(field):
    with open("/proc/self/status") as f:
        return next(int(line.split()[1]) for line in f if line.startswith(field + ":"))

x, y = np.load(sys.argv[1]), np.load(sys.argv[2])
with open("/proc/self/clear_refs", "w") as f:
    f.write("5")  # reset the peak-RSS counter (VmHWM) to the current RSS
before = status_kb("VmRSS")
a = stylewarp.adaptive_dtw(x, y)
print((status_kb("VmHWM") - before) / 1024.0, len(a.path))
"""


def peak_memory_mb(n: int, workdir: str) -> tuple[float, int]:
    """Peak-RSS growth (MB) of one adaptive_dtw call on n frames in a fresh interpreter (inputs excluded)."""
    x, y = warped_pair(n, 7)
    paths = [os.path.join(workdir, name) for name in ("x.npy", "y.npy")]
    np.save(paths[0], x)
    np.save(paths[1], y)
    command = [sys.executable, "-c", MEMORY_CHILD, *paths]
    out = subprocess.run(command, capture_output=True, text=True, check=True)
    growth, k = out.stdout.split()
    return float(growth), int(k)


def main() -> None:
    import fastdtw as pypi_fastdtw

    parser = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    parser.add_argument("--readme", action="store_true", help="rewrite its block of docs/performance.md")
    args = parser.parse_args()
    rows: list[list[str]] = []
    x, y = warped_pair(7000, 1)

    ours_fast = best_time(lambda: stylewarp.fastdtw(x, y, radius=10), repeats=15)
    pypi = best_time(lambda: pypi_fastdtw.fastdtw(x, y, radius=10, dist=2), repeats=1)
    rows.append(["fastdtw radius 10, 7000×5950×4", f"{ours_fast * 1e3:.2f} ms",
                 f"PyPI `fastdtw(radius=10, dist=2)` {pypi:.2f} s", f"{pypi / ours_fast:.0f}×", "≥ 300×"])

    # Interleaved rounds of CPU time (one thread each), so that the ratio is a same-run one on a loaded machine.
    contenders = {
        "adaptive": lambda: stylewarp.adaptive_dtw(x, y),
        "plain": lambda: stylewarp.adaptive_dtw(x, y, compensation_passes=0),
        "fast": lambda: stylewarp.fastdtw(x, y, radius=10),
    }
    cpu = dict.fromkeys(contenders, float("inf"))
    for _ in range(30):
        for name, fn in contenders.items():
            start = time.process_time()
            fn()
            cpu[name] = min(cpu[name], time.process_time() - start)
    adaptive, plain, fast = cpu["adaptive"], cpu["plain"], cpu["fast"]
    rows.append(["adaptive_dtw (defaults), 7000 frames, CPU time", f"{adaptive * 1e3:.2f} ms",
                 f"our fastdtw(10) {fast * 1e3:.2f} ms", f"{adaptive / fast:.2f}×", "≤ 2×"])
    rows.append(["adaptive_dtw without compensation passes, CPU time", f"{plain * 1e3:.2f} ms",
                 f"our fastdtw(10) {fast * 1e3:.2f} ms", f"{plain / fast:.2f}×", "—"])

    x4, y4 = warped_pair(28000, 2)
    adaptive4 = best_time(lambda: stylewarp.adaptive_dtw(x4, y4), repeats=5)
    x1, y1 = warped_pair(7000, 2)
    adaptive1 = best_time(lambda: stylewarp.adaptive_dtw(x1, y1), repeats=15)
    rows.append(["adaptive_dtw 28000 vs 7000 frames", f"{adaptive4 * 1e3:.1f} ms vs {adaptive1 * 1e3:.2f} ms", "—",
                 f"{adaptive4 / adaptive1:.2f}× time for 4× frames", "≤ 5.5×"])

    with tempfile.TemporaryDirectory() as workdir:
        memory, k = peak_memory_mb(100_000, workdir)
    rows.append(["adaptive_dtw peak memory, 100 000 × 85 000 frames", f"{memory:.1f} MB (VmHWM growth)",
                 f"path of {k} cells", "—", "O(n·radius)"])

    pairs = [warped_pair(1000, 10 + k) for k in range(16)]
    xs, ys = [p[0] for p in pairs], [p[1] for p in pairs]
    # Interleaved rounds after a warm-up call of each (the first parallel calls start rayon's pool): on a
    # virtual machine a run of slow calls can last a second, and back-to-back blocks of five calls each put
    # the ratio anywhere between 1.15× and 1.95× in three runs.
    batches = {
        "serial": lambda: stylewarp.align_batch(xs, ys, "adaptive", threads=1),
        "parallel": lambda: stylewarp.align_batch(xs, ys, "adaptive", threads=None),
    }
    for fn in batches.values():
        fn()
    batch_times = dict.fromkeys(batches, float("inf"))
    for _ in range(15):
        for name, fn in batches.items():
            batch_times[name] = min(batch_times[name], best_time(fn, repeats=1))
    serial, parallel = batch_times["serial"], batch_times["parallel"]
    cores = os.cpu_count() or 1
    rows.append(["align_batch 16 pairs × 1000 frames", f"{parallel * 1e3:.2f} ms all cores",
                 f"{serial * 1e3:.2f} ms `threads=1`",
                 f"{serial / parallel:.2f}× = {serial / parallel / cores:.2f} × cores", "≥ 0.75 × cores"])

    publish("bench_multilevel", "Multi-level aligners", ["workload", "stylewarp", "peer, same run", "ratio", "target"],
            rows, args.readme)

if __name__ == "__main__":
    main()
