"""Benchmark of BVH input and output, each against numpy's text I/O of the same numbers in the same run.

- ``write_bvh`` (header in Python; quaternion → Euler and shortest round-trip formatting of the MOTION
  block in Rust; atomic write) against ``numpy.savetxt`` of a table with the same number of values, both in
  numpy's default format (``%.18e``, round-trip precision like ours) and in ``%.10g`` (the old writer's),
  on the 1901-frame dance-short take of ``../shared/mocap/bandai`` and on a 7000-frame tiling of it; and on a
  generated 7000-frame, 63-joint motion. Also the old writer's path (scipy ``as_euler`` + ``savetxt``).
- ``read_bvh`` of the generated file and of the tiled dance-short take against ``numpy.loadtxt`` of just
  their MOTION numbers (which does no hierarchy parsing, validation or Euler conversion; target ≥ 5×). The
  tiled take is read twice: as ``write_bvh`` wrote it (shortest round-trip numbers, mostly 16–17 digits, since
  the angles went through quaternions) and as recorded (the file's own lines repeated to 7000 frames: its
  6-digit ``%g`` numbers, a quarter of them with exponents, as real capture files have them).

Timings are the best of ``--repeats`` rounds, the contenders interleaved in each round, so that the ratios are
same-run ratios even on a loaded machine. Run: ``python benches/bench_io.py [--repeats 7] [--readme]``;
``--readme`` rewrites the ``bench_io`` block of docs/performance.md with the table.
"""

from __future__ import annotations

import argparse
import tempfile
import time
from pathlib import Path

import numpy as np
from _readme import publish
from scipy.spatial.transform import Rotation

import stylewarp

MOCAP = Path(__file__).resolve().parents[2] / "shared" / "mocap" / "bandai"
if not MOCAP.is_dir():
    MOCAP = Path("/work/shared/mocap/bandai")
N_FRAMES, N_JOINTS = 7000, 63


def interleaved_best(contenders: dict, repeats: int) -> dict[str, float]:
    """Best wall time in seconds of each zero-argument callable, calling them in turn in every round."""
    best = dict.fromkeys(contenders, float("inf"))
    for _ in range(repeats):
        for name, fn in contenders.items():
            start = time.perf_counter()
            fn()
            best[name] = min(best[name], time.perf_counter() - start)
    return best


def legacy_write(motion: stylewarp.Motion, path: Path) -> None:
    """The previous writer's MOTION path: scipy ``as_euler`` per rotation order and ``savetxt('%.10g')``."""
    columns = []
    for j, channels in enumerate(motion.channels):
        rot = [c for c in channels if c.endswith("rotation")]
        angles = Rotation.from_quat(motion.quaternions[:, j]).as_euler("".join(c[0] for c in rot), degrees=True)
        for c in channels:
            columns.append(angles[:, rot.index(c)] if c in rot else motion.positions[:, j, "XYZ".index(c[0])])
    np.savetxt(path, np.column_stack(columns), fmt="%.10g", delimiter=" ")


def compare_write(label: str, motion: stylewarp.Motion, folder: Path, repeats: int) -> list[str]:
    """Times write_bvh against savetxt of as many values; prints them and returns the table row."""
    n_values = len(motion) * sum(len(c) for c in motion.channels)
    table = np.random.default_rng(0).normal(scale=100.0, size=(len(motion), n_values // len(motion)))
    out, txt = folder / "out.bvh", folder / "out.txt"
    times = interleaved_best({
        "write_bvh": lambda: stylewarp.write_bvh(motion, out),
        "savetxt %.18e": lambda: np.savetxt(txt, table),
        "savetxt %.10g": lambda: np.savetxt(txt, table, fmt="%.10g"),
        "old writer": lambda: legacy_write(motion, txt),
    }, repeats)
    ours = times["write_bvh"]
    size = out.stat().st_size / 1e6
    print(f"{label}: {len(motion)} frames x {motion.n_joints} joints = {n_values} values, {size:.1f} MB")
    for name, seconds in times.items():
        ratio = "" if name == "write_bvh" else f"  -> write_bvh is {seconds / ours:.1f}x faster"
        print(f"  {name:14s} {seconds * 1e3:8.1f} ms{ratio}")
    g, e = times["savetxt %.10g"], times["savetxt %.18e"]
    return [f"write_bvh {label}, {len(motion)} frames × {motion.n_joints} joints ({n_values / 1e6:.2f} M values, "
            f"{size:.1f} MB)", f"{ours * 1e3:.1f} ms",
            f"`numpy.savetxt` of as many values: `%.10g` {g * 1e3:.1f} ms, `%.18e` {e * 1e3:.1f} ms; "
            f"old scipy + `savetxt` writer {times['old writer'] * 1e3:.1f} ms",
            f"{g / ours:.1f}× / {e / ours:.1f}×", "≥ 4×"]


def write_recorded_tiling(source: Path, path: Path, n_frames: int) -> None:
    """Writes `source` with its own MOTION lines repeated to `n_frames` frames (the numbers as recorded)."""
    head, motion = source.read_text().split("MOTION", 1)
    lines = motion.strip("\n").splitlines()
    frame_time, data = lines[1], lines[2:]
    tiled = (data * -(-n_frames // len(data)))[:n_frames]
    path.write_text(f"{head}MOTION\nFrames: {n_frames}\n{frame_time}\n" + "\n".join(tiled) + "\n")


def compare_read(label: str, path: Path, repeats: int) -> list[str]:
    """Times read_bvh against numpy.loadtxt of the file's MOTION numbers; prints them, returns the table row."""
    lines = path.read_text().splitlines()
    skip = next(i for i, line in enumerate(lines) if line.startswith("Frame Time")) + 1
    motion = stylewarp.read_bvh(path)
    times = interleaved_best({
        "read_bvh": lambda: stylewarp.read_bvh(path),
        "loadtxt": lambda: np.loadtxt(path, np.float64, "#", None, None, skip),
    }, repeats)
    ours, peer = times["read_bvh"], times["loadtxt"]
    size = path.stat().st_size / 1e6
    print(f"read {label} ({size:.1f} MB): read_bvh {ours * 1e3:.1f} ms, numpy.loadtxt of the numbers "
          f"{peer * 1e3:.1f} ms, speed-up {peer / ours:.1f}x")
    return [f"read_bvh {label}, {len(motion)} frames × {motion.n_joints} joints ({size:.1f} MB)",
            f"{ours * 1e3:.1f} ms", f"`numpy.loadtxt` of its numbers {peer * 1e3:.1f} ms", f"{peer / ours:.1f}×",
            "≥ 5×"]


def main() -> None:
    parser = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    parser.add_argument("--repeats", type=int, default=7)
    parser.add_argument("--readme", action="store_true", help="rewrite the bench_io block of docs/performance.md")
    args = parser.parse_args()
    repeats = args.repeats
    rows = []
    with tempfile.TemporaryDirectory() as tmp:
        folder = Path(tmp)
        dance = sorted(MOCAP.glob("*dance-short*.bvh"))
        tiled_path = folder / "tiled.bvh"
        if dance:
            take = stylewarp.read_bvh(dance[0])
            rows.append(compare_write("dance-short", take, folder, repeats))
            tiles = -(-N_FRAMES // len(take))
            index = np.tile(np.arange(len(take)), tiles)[:N_FRAMES]
            tiled = take.with_quaternions(take.quaternions[index], take.positions[index])
            rows.append(compare_write("dance-short tiled", tiled, folder, repeats))
            stylewarp.write_bvh(tiled, tiled_path)
        else:
            print(f"no dance-short take in {MOCAP}: skipping the real-take comparison")

        rng = np.random.default_rng(0)
        q = Rotation.from_rotvec(rng.normal(scale=0.5, size=(N_FRAMES * N_JOINTS, 3))).as_quat()
        parents = np.concatenate([[-1], rng.integers(0, np.arange(1, N_JOINTS))])
        motion = stylewarp.Motion.from_arrays(
            q.reshape(N_FRAMES, N_JOINTS, 4), parents=parents, offsets=rng.normal(size=(N_JOINTS, 3)),
            positions=rng.normal(size=(N_FRAMES, 3)),
        )
        rows.append(compare_write("generated, random rotations", motion, folder, repeats))

        path = folder / "big.bvh"
        stylewarp.write_bvh(motion, path)
        rows.append(compare_read("generated, random rotations (17 digits)", path, max(3, repeats // 2)))
        if dance:
            rows.append(compare_read("dance-short tiled", tiled_path, max(3, repeats // 2)))
            recorded_path = folder / "recorded.bvh"
            write_recorded_tiling(dance[0], recorded_path, N_FRAMES)
            rows.append(compare_read("dance-short as recorded, lines tiled", recorded_path,
                                     max(3, repeats // 2)))
    publish("bench_io", f"BVH input and output, best of {repeats} interleaved rounds",
            ["workload", "stylewarp", "peer, same run", "ratio", "target"], rows, args.readme)

if __name__ == "__main__":
    main()
