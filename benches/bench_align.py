"""End-to-end ``stylewarp.align`` of two ~200-frame takes on one core, stage by stage.

The takes are real Bandai Namco gestures from ``../shared/mocap/bandai`` (``--reference``, ``--other``; by default
the wave of dataset 2, normal_002 against exhausted_001, 207 and 208 frames of 22 joints). The stages are those of
:func:`stylewarp.align` with the default method (``Velocity``), each timed on its own with the results of the
stages before it:

1. read: ``read_bvh`` of both files;
2. fit: the eigenposture basis of the reference (its linearization included);
3. project: the reference's and the other take's eigenposture coordinates (the other's linearization included);
4. align: the velocity method (forward kinematics, velocities, DTW, the compensated refinements, the time map);
5. result: the :class:`MotionAlignment` and its warnings (what ``align`` returns);
6. warp: ``result.warped``, the other take resampled onto the reference timeline.

Then the whole, ``stylewarp.align(path, path).warped``, against the target of 2 ms. Threads: one core
(``OPENBLAS_NUM_THREADS=1``, ``RAYON_NUM_THREADS=1``, set before numpy and stylewarp are imported). Times are
the best of ``--repeats`` calls. Run: ``python benches/bench_align.py [--repeats 200] [--readme]``;
``--readme`` rewrites the ``bench_align`` block of docs/performance.md.
"""

from __future__ import annotations

import os

os.environ["OPENBLAS_NUM_THREADS"] = "1"
os.environ["RAYON_NUM_THREADS"] = "1"

import argparse  # noqa: E402
import time  # noqa: E402
import warnings  # noqa: E402
from pathlib import Path  # noqa: E402

from _readme import publish  # noqa: E402

import stylewarp  # noqa: E402
from stylewarp import _core  # noqa: E402
from stylewarp.basis import EigenpostureBasis  # noqa: E402
from stylewarp.pipeline import _align_pair, _emit  # noqa: E402
from stylewarp.results import MotionAlignment  # noqa: E402

MOCAP = Path(__file__).resolve().parents[2] / "shared" / "mocap" / "bandai"
if not MOCAP.is_dir():
    MOCAP = Path("/work/shared/mocap/bandai")
TARGET_MS = 2.0


def best_ms(fn, repeats: int) -> tuple[float, float]:
    """Best wall time and best CPU time of the process (all its threads) in milliseconds of `repeats` calls of
    ``fn()``. On one core the two agree on an idle machine; on a loaded one the CPU time is the stable figure."""
    wall = cpu = float("inf")
    for _ in range(repeats):
        start, start_cpu = time.perf_counter(), time.process_time()
        fn()
        cpu = min(cpu, time.process_time() - start_cpu)
        wall = min(wall, time.perf_counter() - start)
    return wall * 1e3, cpu * 1e3


def main() -> None:
    parser = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    parser.add_argument("--reference", default="dataset-2_wave-right-hand_normal_002.bvh")
    parser.add_argument("--other", default="dataset-2_wave-right-hand_exhausted_001.bvh")
    parser.add_argument("--repeats", type=int, default=200)
    parser.add_argument("--readme", action="store_true", help="rewrite the bench_align block of docs/performance.md")
    args = parser.parse_args()
    ref_path, other_path = MOCAP / args.reference, MOCAP / args.other
    repeats = args.repeats
    warnings.simplefilter("ignore", stylewarp.AlignmentWarning)

    method = _core.as_method("velocity")
    reference, other = stylewarp.read_bvh(ref_path), stylewarp.read_bvh(other_path)
    basis, features = EigenpostureBasis._fit_weighted(reference, n_components=4, whiten=False)
    x, y = basis._project(features), basis.transform(other)
    alignment = _align_pair(method, reference, other, basis, x, y)

    def result() -> MotionAlignment:
        return _emit(MotionAlignment(reference, other, alignment, basis, method, x, y, features))

    stages = {
        "read both files": lambda: (stylewarp.read_bvh(ref_path), stylewarp.read_bvh(other_path)),
        "fit the basis (reference linearized)": lambda: EigenpostureBasis._fit_weighted(
            reference, n_components=4, whiten=False),
        "project both takes (other linearized)": lambda: (basis._project(features), basis.transform(other)),
        "align (Velocity)": lambda: _align_pair(method, reference, other, basis, x, y),
        "result and its warnings": result,
        "warp the other take": lambda: MotionAlignment(
            reference, other, alignment, basis, method, x, y, features).warped,
    }
    times = {name: best_ms(fn, repeats) for name, fn in stages.items()}
    total = best_ms(lambda: stylewarp.align(ref_path, other_path).warped, repeats)
    check = stylewarp.align(ref_path, other_path)
    assert (check.path == alignment.path).all() if hasattr(check.path, "all") else check.path == alignment.path

    total_cpu = total[1]
    rows = [[name, f"{cpu:.3f} ms", f"{wall:.3f} ms", f"{100 * cpu / total_cpu:.0f} %"]
            for name, (wall, cpu) in times.items()]
    sums = [sum(t[k] for t in times.values()) for k in (0, 1)]
    rows.append(["sum of the stages", f"{sums[1]:.3f} ms", f"{sums[0]:.3f} ms", f"{100 * sums[1] / total_cpu:.0f} %"])
    rows.append([f"**`align(...).warped` end to end** (target ≤ {TARGET_MS:g} ms)", f"**{total_cpu:.3f} ms**",
                 f"{total[0]:.3f} ms", "100 %"])
    header = (f"`{args.reference}` ({len(reference)} frames) against `{args.other}` ({len(other)} frames), "
              f"{reference.n_joints} joints")
    print(header)
    publish("bench_align", f"End-to-end `align` of a ~200-frame pair, {header}, one core, best of {repeats}",
            ["stage", "CPU time (one core)", "wall time", "share of the CPU time"], rows, args.readme)

if __name__ == "__main__":
    main()
