"""Benchmark: stylewarp.read_bvh of a generated 7000-frame, 63-joint BVH file against numpy.loadtxt of just
its MOTION numbers (which does no hierarchy parsing, validation or Euler conversion).

Run: ``python benches/bench_io.py``.
"""

import tempfile
from pathlib import Path

import numpy as np
import stylewarp
from _timing import best_time
from scipy.spatial.transform import Rotation

N_FRAMES, N_JOINTS = 7000, 63


def main() -> None:
    rng = np.random.default_rng(0)
    q = Rotation.from_rotvec(rng.normal(scale=0.5, size=(N_FRAMES * N_JOINTS, 3))).as_quat()
    parents = np.concatenate([[-1], rng.integers(0, np.arange(1, N_JOINTS))])
    motion = stylewarp.Motion.from_arrays(
        q.reshape(N_FRAMES, N_JOINTS, 4), parents=parents, offsets=rng.normal(size=(N_JOINTS, 3)),
        positions=rng.normal(size=(N_FRAMES, 3)),
    )
    with tempfile.TemporaryDirectory() as tmp:
        path = Path(tmp) / "big.bvh"
        t_write = best_time(stylewarp.write_bvh, motion, path)
        lines = path.read_text().splitlines()
        skip = next(i for i, line in enumerate(lines) if line.startswith("Frame Time")) + 1
        t_read = best_time(stylewarp.read_bvh, path)
        t_loadtxt = best_time(np.loadtxt, path, np.float64, "#", None, None, skip)
        size = path.stat().st_size
    print(f"{N_FRAMES} frames x {N_JOINTS} joints ({len(lines) - skip} data lines, {size} bytes)")
    print(f"read_bvh {t_read * 1e3:.1f} ms, numpy.loadtxt of the numbers {t_loadtxt * 1e3:.1f} ms, "
          f"speed-up {t_loadtxt / t_read:.1f}x; write_bvh {t_write * 1e3:.1f} ms")


if __name__ == "__main__":
    main()
