"""Is the fundamental motion of some normal takes closer to a held-back normal take than any of them is? (issue 13)

For each public dataset-2 gesture of ../shared/mocap/bandai with at least 3 normal takes
(``dataset-2_<gesture>_normal_<k>.bvh``), leave one normal take out in turn and:

1. **Average** the other normal takes with ``stylewarp.average_motion`` (the method of the row).
2. **Align** the held-back take to the average and, as the baselines, to each single other take, with the same
   method and in the average's basis (fitted on the averaged takes pooled), so that every cost is in one space.
3. **Cost**: the alignment's path length in that basis divided by its number of steps, i.e. the mean
   eigenposture distance between matched frames (the references have different frame counts, so raw sums do not
   compare).
4. **Event error**: the six phase events of the reference (``phase_events.py``: 20/50/80 % crossings of the
   moving hand's height, scalar kind decided on normal_001) mapped through the alignment's time map, against the
   held-back take's own events: mean absolute difference in ms. A reference whose scalar does not qualify is
   reported.

A fold counts as a *win* for the average when it beats every single take (the best single take is an oracle:
in use one does not know which take that is). Gestures with fewer than 3 normal takes are reported and skipped
(leaving one out leaves a single take, and an average needs two).

Run: ``python benches/eval_average.py [--markdown] [--per-fold] [--methods dtw velocity]``.
"""

from __future__ import annotations

import argparse
import glob
import os
import re
import sys
import time
from typing import Any

import numpy as np

import stylewarp

sys.path.insert(0, os.path.dirname(__file__))
import phase_events as pe  # noqa: E402

DEFAULT_DATA = os.path.join(os.path.dirname(__file__), "..", "..", "shared", "mocap", "bandai")
PUBLIC_GESTURES = ("wave-right-hand", "raise-up-left-hand", "raise-up-right-hand")


def normal_takes(data: str, gesture: str) -> dict[str, Any]:
    """``{normal_k: Motion}`` of one gesture, in file order."""
    pattern = re.compile(rf"dataset-2_{re.escape(gesture)}_(normal_\d+)\.bvh$")
    files = sorted(f for f in glob.glob(os.path.join(data, f"dataset-2_{gesture}_normal_*.bvh")) if pattern.search(f))
    return {pattern.search(f).group(1): stylewarp.read_bvh(f) for f in files}


def events(motion: Any, kind: str) -> np.ndarray | None:
    """The six phase events of a take (fractional frames), ``None`` when its scalar does not qualify."""
    s = pe.gesture_scalar(motion, kind)
    return None if pe.qualification(s) is not None else pe.phase_events(s)


def measure(reference: Any, held: Any, held_events: np.ndarray, kind: str, method: Any, basis: Any) -> dict:
    """Cost per step and event error (ms) of the held-back take aligned to one reference."""
    result = stylewarp.align(reference, held, method=method, basis=basis)
    x, y, path = result.reference_coords, result.other_coords, result.path
    cost = float(np.linalg.norm(x[path[:, 0]] - y[path[:, 1]], axis=1).mean())
    ref_events = events(reference, kind)
    if ref_events is None:
        error = float("nan")
    else:
        mapped = np.interp(ref_events, np.arange(len(reference)), result.time_map)
        error = float(np.mean(np.abs(mapped - held_events)) * held.frame_time * 1000.0)
    return {"cost": cost, "error_ms": error}


def evaluate(data: str, gestures: list[str], methods: list[str]) -> tuple[list[dict], list[str]]:
    """One record per (gesture, method, held-back take) and the lines of what was skipped."""
    records: list[dict] = []
    notes: list[str] = []
    for gesture in gestures:
        takes = normal_takes(data, gesture)
        if len(takes) < 3:
            notes.append(f"{gesture}: {len(takes)} normal takes; leaving one out leaves too few to average, skipped")
            continue
        kind = pe.scalar_kind(takes["normal_001"], gesture)
        all_events = {name: events(m, kind) for name, m in takes.items()}
        for name, ev in all_events.items():
            if ev is None:
                notes.append(f"{gesture} {name}: its scalar does not qualify, no event error as the held-back take")
        for method_name in methods:
            method = stylewarp.method_from_dict({"method": method_name})
            for held_name, held in takes.items():
                others = {k: v for k, v in takes.items() if k != held_name}
                start = time.perf_counter()
                average = stylewarp.average_motion(others, method=method)
                seconds = time.perf_counter() - start
                held_events = all_events[held_name]
                if held_events is None:
                    continue
                mean = measure(average.motion, held, held_events, kind, method, average.basis)
                singles = {k: measure(v, held, held_events, kind, method, average.basis) for k, v in others.items()}
                records.append(
                    {
                        "gesture": gesture,
                        "method": method_name,
                        "held": held_name,
                        "average": mean,
                        "singles": singles,
                        "iterations": average.iterations,
                        "stopped": average.stopped,
                        "cost_drop": 1.0 - average.cost / average.costs[0],
                        "seconds": seconds,
                    }
                )
    return records, notes


def _format(header: list[str], rows: list[list[str]], markdown: bool) -> str:
    if markdown:
        lines = ["| " + " | ".join(header) + " |", "|" + "---|" * len(header)]
        lines += ["| " + " | ".join(r) + " |" for r in rows]
        return "\n".join(lines)
    widths = [max(len(str(c)) for c in col) for col in zip(header, *rows)]
    return "\n".join(
        "  ".join(str(c).ljust(w) if i == 0 else str(c).rjust(w) for i, (c, w) in enumerate(zip(r, widths)))
        for r in [header, *rows]
    )


def summarize(records: list[dict], markdown: bool) -> str:
    """One row per gesture and method (and all gestures pooled): means over the folds."""
    header = [
        "gesture", "method", "folds", "updates", "cost: average", "best single", "mean single", "wins",
        "events ms: average", "best single", "mean single", "wins",
    ]
    keys = sorted({(r["gesture"], r["method"]) for r in records}) + sorted({("all", r["method"]) for r in records})
    rows = []
    for gesture, method in keys:
        recs = [r for r in records if r["method"] == method and gesture in ("all", r["gesture"])]
        cells = [gesture, method, str(len(recs)), f"{np.mean([r['iterations'] for r in recs]):.1f}"]
        for metric, digits in (("cost", 4), ("error_ms", 1)):
            avg = np.array([r["average"][metric] for r in recs])
            singles = np.array([[s[metric] for s in r["singles"].values()] for r in recs])
            best, mean = singles.min(axis=1), singles.mean(axis=1)
            wins = int(np.sum(avg < best))
            cells += [f"{np.mean(avg):.{digits}f}", f"{np.mean(best):.{digits}f}", f"{np.mean(mean):.{digits}f}",
                      f"{wins}/{len(recs)}"]
        rows.append(cells)
    return _format(header, rows, markdown)


def main() -> None:
    """Command line: run the evaluation and print the table."""
    parser = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    parser.add_argument("--data", default=DEFAULT_DATA, help="folder of BVH takes (default: ../shared/mocap/bandai)")
    parser.add_argument("--gestures", nargs="+", default=list(PUBLIC_GESTURES), help="gesture names")
    parser.add_argument("--methods", nargs="+", default=["dtw", "velocity"], help="methods to average and align with")
    parser.add_argument("--per-fold", action="store_true", help="print every fold")
    parser.add_argument("--markdown", action="store_true", help="print a markdown table")
    args = parser.parse_args()
    records, notes = evaluate(args.data, args.gestures, args.methods)
    for line in notes:
        print(line)
    if not records:
        raise SystemExit("no gesture with 3 or more normal takes")
    print(summarize(records, args.markdown))
    if args.per_fold:
        for r in records:
            singles = ", ".join(f"{k} {v['cost']:.4f} / {v['error_ms']:.0f} ms" for k, v in r["singles"].items())
            print(
                f"{r['gesture']} {r['method']} held {r['held']}: average {r['average']['cost']:.4f} / "
                f"{r['average']['error_ms']:.0f} ms ({r['iterations']} updates, {r['stopped']}, cost "
                f"-{100 * r['cost_drop']:.1f} %, {r['seconds']:.2f} s); singles {singles}"
            )


if __name__ == "__main__":
    main()
