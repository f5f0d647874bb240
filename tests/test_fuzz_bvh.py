"""A bounded mutation smoke for the BVH reader and writer (the long campaign: ``python tests/test_fuzz_bvh.py
--cases N``): real takes with bytes flipped, deleted, duplicated or replaced by tokens the grammar knows. Every
mutant either reads — and then writes and reads back equal — or raises a ``stylewarp.StylewarpError``; never
another exception, a crash or a hang."""

from __future__ import annotations

import argparse
import random
import sys
import time
from pathlib import Path

import numpy as np

import stylewarp

DATA = Path(__file__).parent / "data"
SEEDS = sorted(DATA.rglob("*.bvh"))
TOKENS = [
    b"{",
    b"}",
    b"JOINT",
    b"End Site",
    b"CHANNELS",
    b"OFFSET",
    b"MOTION",
    b"Frames:",
    b"Frame Time:",
    b"Xrotation",
    b"Zposition",
    b"1e308",
    b"-0",
    b"nan",
    b"\t",
    b"\r\n",
    b"\n",
    b"999999999999",
    b"\xff",
]


def mutate(data: bytes, rng: random.Random) -> bytes:
    out = bytearray(data)
    for _ in range(rng.randint(1, 4)):
        if not out:
            break
        k = rng.randrange(len(out))
        choice = rng.random()
        if choice < 0.3:
            out[k] = rng.randrange(256)
        elif choice < 0.5:
            del out[k : k + rng.randint(1, 40)]
        elif choice < 0.7:
            out[k:k] = out[k : k + rng.randint(1, 60)]
        else:
            out[k:k] = rng.choice(TOKENS)
    return bytes(out)


def check(path: Path, tmp: Path) -> str:
    try:
        motion = stylewarp.read_bvh(path)
    except stylewarp.StylewarpError:
        return "refused"
    written = tmp / "written.bvh"
    try:
        stylewarp.write_bvh(motion, written)
    except stylewarp.StylewarpError:
        return "unwritable"
    again = stylewarp.read_bvh(written)
    assert again.joint_names == motion.joint_names and len(again) == len(motion)
    dots = np.abs(np.sum(again.quaternions * motion.quaternions, axis=-1))
    assert np.all(dots > 1 - 1e-9), "a written rotation did not read back"
    np.testing.assert_array_equal(again.positions, motion.positions)
    return "read"


def campaign(cases: int, tmp: Path, seed: int = 0) -> dict[str, int]:
    rng = random.Random(seed)
    seeds = [p.read_bytes() for p in SEEDS]
    counts: dict[str, int] = {}
    target = tmp / "mutant.bvh"
    for _ in range(cases):
        target.write_bytes(mutate(rng.choice(seeds), rng))
        outcome = check(target, tmp)
        counts[outcome] = counts.get(outcome, 0) + 1
    return counts


def test_mutated_takes_read_round_trip_or_raise_a_stylewarp_error(tmp_path):
    start = time.perf_counter()
    counts = campaign(5000, tmp_path)
    assert sum(counts.values()) == 5000 and counts.get("read", 0) > 0 and counts.get("refused", 0) > 0, counts
    assert time.perf_counter() - start < 120


if __name__ == "__main__":
    import tempfile

    parser = argparse.ArgumentParser(description=__doc__)
    parser.add_argument("--cases", type=int, default=100_000)
    parser.add_argument("--seed", type=int, default=0)
    args = parser.parse_args()
    with tempfile.TemporaryDirectory() as folder:
        t0 = time.perf_counter()
        result = campaign(args.cases, Path(folder), args.seed)
        print(f"{args.cases} cases in {time.perf_counter() - t0:.1f} s: {result}", file=sys.stderr)
