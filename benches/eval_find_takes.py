"""Subsequence search on long takes made of real takes with their idle parts (issue 27 §3): recall@1 of other-style
queries, pruned share and time, in and out of sample.

1. **Recall** (``--recall``). Two long takes, real takes concatenated as recorded (idle lead-ins and lead-outs
   kept, a fixed order): dataset 1 (the normal takes of ``bye``, ``byebye``, ``guide``, ``walk``, then
   ``dance-short``, 2 414 frames) and dataset 2 (the normal takes of ``raise-up-left-hand``,
   ``raise-up-right-hand``, ``wave-right-hand``, 301 frames). Every *other-style* take of each gesture (tired, proud,
   childish, ...) is searched for in its dataset's long take with ``k = 1`` and its best match must lie in its
   gesture's normal take (at least half of the match). The datasets are not mixed: dataset 1's ``bye`` and
   dataset 2's ``wave-right-hand`` are the same gesture (waving the right hand), so a match of one in the other
   is not wrong. Configurations: the feature space (eigenpostures: the old default; velocities: the new one),
   the rest share (``None``: no rest rule) and the band (share of the query's length). The tuned choice is made
   on the *tuning* gestures (``bye``, ``guide``, ``raise-up-left-hand``) and scored on the *held-out* ones
   (``byebye``, ``walk``, ``raise-up-right-hand``, ``wave-right-hand``); both are printed.
2. **Speed** (``--speed``). A ``--long``-frame (100 000) long take: every take of ``../shared/mocap/bandai``
   (149 takes, 22 651 frames, sorted by name) over and over, as recorded, cut at ``--long`` frames. Queries:
   the first 200 frames of the active span of the first other-style take (by name) of each held-out gesture
   that moves that long. Each
   query is searched with the defaults of ``stylewarp.find`` (velocities, rest 0.1, 10 % band, k = 5) and with
   the old search (eigenposture scores, no rest rule) in the same run; printed: the search time (best of 3,
   the features computed before), the pruned share (skipped at rest + pruned by the bounds) and the counts.

Run: ``RAYON_NUM_THREADS=2 python benches/eval_find_takes.py [--recall] [--speed] [--readme]``. Timings on a
shared machine are noisy; the ``uptime`` load is printed with them, and the old/new ratio is of the same run.
"""

from __future__ import annotations

import argparse
import os
import sys
import time
from typing import Any

import numpy as np

import stylewarp
from stylewarp import _core
from stylewarp.motion import Motion
from stylewarp.search import _series_pair

sys.path.insert(0, os.path.dirname(__file__))
from _readme import load_average, publish  # noqa: E402
from eval_find import concatenate  # noqa: E402

DATA = os.path.join(os.path.dirname(__file__), "..", "..", "shared", "mocap", "bandai")
LONG_TAKES = {
    "dataset-1": ("bye", "byebye", "guide", "walk", "dance-short"),
    "dataset-2": ("raise-up-left-hand", "raise-up-right-hand", "wave-right-hand"),
}
TUNING = ("bye", "guide", "raise-up-left-hand")
HELD_OUT = ("byebye", "walk", "raise-up-right-hand", "wave-right-hand")
#: (features, rest share, band share of the query) searched in the recall evaluation.
CONFIGURATIONS: tuple[tuple[str, float | None, float], ...] = (
    ("eigenpostures", None, 0.5),
    ("velocity", None, 0.5),
    ("velocity", 0.05, 0.5),
    ("velocity", 0.1, 0.5),
    ("velocity", 0.2, 0.5),
    ("velocity", 0.1, 0.1),
)
#: The search as it was before issue 27: eigenposture scores of the query's basis, every start a candidate.
OLD = {"features": "eigenpostures", "rest": None}


def gesture(name: str) -> str:
    return name.split("_")[1]


def load(name: str) -> Motion:
    return stylewarp.read_bvh(os.path.join(DATA, name))


def long_take(dataset: str) -> tuple[Motion, list[str], np.ndarray]:
    """The normal takes of ``dataset``'s gestures concatenated, their names and the first frame of each."""
    names = [f"{dataset}_{g}_normal_001.bvh" for g in LONG_TAKES[dataset]]
    takes = [load(n) for n in names]
    return concatenate(takes), names, np.cumsum([0] + [len(t) for t in takes])


def other_styles(dataset: str) -> list[str]:
    gestures = [g for g in LONG_TAKES[dataset] if g != "dance-short"]
    return sorted(
        f
        for f in os.listdir(DATA)
        if f.startswith(f"{dataset}_") and f.endswith(".bvh") and gesture(f) in gestures and "_normal_" not in f
    )


def recall(configurations: tuple[tuple[str, float | None, float], ...]) -> list[dict[str, Any]]:
    """Per configuration: hits and queries per gesture, the mean pruned share and the search time."""
    rows = []
    sets = {ds: (long_take(ds), [load(f) for f in other_styles(ds)], other_styles(ds)) for ds in LONG_TAKES}
    for features, rest, band_share in configurations:
        hits: dict[str, list[bool]] = {}
        pruned, seconds = [], 0.0
        for (long, names, starts), queries, query_names in sets.values():
            for query, name in zip(queries, query_names):
                t0 = time.perf_counter()
                span = _series_pair(query, long, features, rest, 4, None)[3]
                band = max(1, int(np.ceil(band_share * (span[1] - span[0] + 1))))
                result = stylewarp.find(query, long, k=1, features=features, rest=rest, band=band)
                seconds += time.perf_counter() - t0
                best = result[0]
                index = int(np.searchsorted(starts, (best.start + best.end) // 2, side="right") - 1)
                lo, hi = max(best.start, starts[index]), min(best.end + 1, starts[index + 1])
                inside = hi - lo >= 0.5 * best.n_frames
                hits.setdefault(gesture(name), []).append(inside and gesture(names[index]) == gesture(name))
                pruned.append(result.pruned_share)
        rows.append(
            {
                "features": features,
                "rest": rest,
                "band": band_share,
                "hits": hits,
                "pruned": float(np.mean(pruned)),
                "seconds": seconds,
            }
        )
    return rows


def share(hits: dict[str, list[bool]], gestures: tuple[str, ...]) -> tuple[int, int]:
    found = [h for g in gestures for h in hits.get(g, [])]
    return sum(found), len(found)


def speed(total: int) -> dict[str, Any]:
    files = sorted(f for f in os.listdir(DATA) if f.endswith(".bvh"))
    takes = [load(f) for f in files]
    loop: list[Motion] = []
    frames = 0
    while frames < total:
        for take in takes:
            loop.append(take)
            frames += len(take)
            if frames >= total:
                break
    long = concatenate(loop)[:total]
    queries = []
    for dataset in LONG_TAKES:
        for name in other_styles(dataset):
            if gesture(name) not in HELD_OUT:
                continue
            take = load(name)
            first, last = _series_pair(take, take, "velocity", 0.1, 4, None)[3]
            if last - first + 1 >= 200 and gesture(name) not in {gesture(n) for n, _ in queries}:
                queries.append((name, take[first : first + 200]))
    rows = []
    for name, query in queries:
        row: dict[str, Any] = {"query": name}
        for label, options in (("new", {}), ("old", OLD)):
            features = options.get("features")
            rest = options.get("rest", stylewarp.search.REST_SHARE)
            t0 = time.perf_counter()
            x, y, _, _, moving = _series_pair(query, long, features, rest, 4, None)
            row[f"{label}_features_s"] = time.perf_counter() - t0
            times, raw = [], None
            for _ in range(3):
                t0 = time.perf_counter()
                raw = _core.find_subsequence(x, y, 5, None, None, None, None, None, moving)
                times.append(time.perf_counter() - t0)
            assert raw is not None
            counted = raw["skipped_rest"] + raw["pruned_kim"] + raw["pruned_keogh"] + raw["pruned_keogh_reverse"]
            row[f"{label}_s"] = min(times)
            row[f"{label}_pruned"] = counted / raw["candidates"]
            row[f"{label}_counts"] = {
                key: raw[key]
                for key in ("candidates", "skipped_rest", "pruned_kim", "pruned_keogh", "pruned_keogh_reverse")
            } | {"abandoned": raw["abandoned"], "verified": raw["verified"]}
        rows.append(row)
        print(
            f"  {name}: new {row['new_s']:.3f} s, pruned {100 * row['new_pruned']:.2f} % {row['new_counts']}; "
            f"old {row['old_s']:.3f} s, pruned {100 * row['old_pruned']:.2f} %; "
            f"old/new {row['old_s'] / row['new_s']:.1f}×"
        )
    return {"frames": len(long), "rows": rows}


def main() -> None:
    parser = argparse.ArgumentParser(description=__doc__.split("\n")[0])
    parser.add_argument("--recall", action="store_true")
    parser.add_argument("--speed", action="store_true")
    parser.add_argument("--long", type=int, default=100_000)
    parser.add_argument("--readme", action="store_true", help="rewrite the eval_find_takes block of the docs")
    args = parser.parse_args()
    if not (args.recall or args.speed):
        args.recall = args.speed = True
    threads = os.environ.get("RAYON_NUM_THREADS", str(os.cpu_count()))
    print(f"load average at start {load_average()}, threads {threads}")
    table: list[list[str]] = []
    if args.recall:
        rows = recall(CONFIGURATIONS)
        best = max(rows, key=lambda row: (share(row["hits"], TUNING)[0], row["pruned"]))
        for row in rows:
            tuned, tuned_n = share(row["hits"], TUNING)
            held, held_n = share(row["hits"], HELD_OUT)
            label = f"{row['features']}, rest {row['rest']}, band {row['band']:.0%}"
            mark = " (chosen on the tuning gestures)" if row is best else ""
            print(
                f"recall@1 {label}: tuning {tuned}/{tuned_n} = {tuned / tuned_n:.3f}, held out {held}/{held_n} = "
                f"{held / held_n:.3f}; pruned {100 * row['pruned']:.1f} %, {row['seconds']:.1f} s{mark}"
            )
            per = ", ".join(f"{g} {sum(v)}/{len(v)}" for g, v in row["hits"].items())
            print(f"    {per}")
            table.append(
                [
                    label + mark,
                    f"{tuned / tuned_n:.3f}",
                    f"{held / held_n:.3f}",
                    f"{100 * row['pruned']:.1f} %",
                ]
            )
        held, held_n = share(best["hits"], HELD_OUT)
        print(f"TARGET recall@1 >= 0.95 (held out, chosen configuration): {held / held_n:.3f}")
    if args.speed:
        fast = speed(args.long)
        rows = fast["rows"]
        worst_pruned = min(r["new_pruned"] for r in rows)
        worst_time = max(r["new_s"] for r in rows)
        ratio = float(np.median([r["old_s"] / r["new_s"] for r in rows]))
        print(
            f"speed: {fast['frames']} frames, {len(rows)} queries of 200 frames, threads {threads}: "
            f"median old/new time {ratio:.1f}×; features of the long take "
            f"{np.median([r['new_features_s'] for r in rows]):.3f} s"
        )
        print(f"TARGET pruned >= 95 % (lowest over the queries): {100 * worst_pruned:.2f} %")
        print(f"TARGET <= 0.25 s per 200-frame query in 100 000 frames (slowest query): {worst_time:.3f} s")
        table.append(
            [
                f"speed, {len(rows)} queries in {fast['frames']} frames (new default)",
                "—",
                "—",
                f"{100 * worst_pruned:.1f} % (lowest); slowest {worst_time:.3f} s, old/new {ratio:.1f}×",
            ]
        )
    print(f"load average at end {load_average()}")
    publish(
        "eval_find_takes",
        "Subsequence search on long real takes",
        ["configuration", "recall@1 tuning", "recall@1 held out", "pruned"],
        table,
        args.readme,
    )


if __name__ == "__main__":
    main()
