"""Does the same-gesture warning tell style pairs from pairs of different gestures? (issue 25 §3)

``stylewarp.align`` warns when the two takes move different parts of the body: the cosine between their
per-joint activity vectors (:func:`stylewarp.features.activity_similarity`) below
:data:`stylewarp.features.SAME_GESTURE_SIMILARITY`. This script scores that rule on the public takes of
``../shared/mocap/bandai`` (the dance has one take and is left out):

* **same-gesture pairs**: each gesture's normal_001 against every other take of the gesture (the style pairs
  the warning must stay silent on);
* **different-gesture pairs**: each gesture's normal_001 against every take of every other gesture, across both
  datasets.

It prints the false-alarm rate (same-gesture pairs warned) and the miss rate (different-gesture pairs not warned),
in sample and with the threshold chosen with each gesture left out (0.9 × the lowest same-gesture similarity of
the other gestures, the rule that set the library's 0.8), and which gesture pairs the warning misses.

Run: ``python benches/eval_same_gesture.py [--readme]``.
"""

from __future__ import annotations

import argparse
import collections
import glob
import os
import re
import sys

import numpy as np

import stylewarp
from stylewarp.features import SAME_GESTURE_SIMILARITY, activity_similarity, joint_activity

sys.path.insert(0, os.path.dirname(__file__))
from _readme import markdown_table, replace_block  # noqa: E402

DEFAULT_DATA = os.path.join(os.path.dirname(__file__), "..", "..", "shared", "mocap", "bandai")
NAME = re.compile(r"(dataset-\d+)_(.+)_([a-z-]+_\d+)\.bvh$")
MARGIN = 0.9


def load(data: str) -> dict[tuple[str, str, str], np.ndarray]:
    """``{(dataset, gesture, style_take): joint activity}`` of every take of a gesture with a normal_001."""
    out = {}
    for path in sorted(glob.glob(os.path.join(data, "*.bvh"))):
        match = NAME.search(os.path.basename(path))
        if match:
            out[match.groups()] = joint_activity(stylewarp.read_bvh(path))
    gestures = collections.Counter(k[:2] for k in out)
    return {k: v for k, v in out.items() if gestures[k[:2]] > 1 and (k[0], k[1], "normal_001") in out}


def pairs(activity: dict) -> list[dict]:
    """Every reference (normal_001) against every other take: gesture names, same or not, similarity."""
    rows = []
    for ref in (k for k in activity if k[2] == "normal_001"):
        for other in activity:
            if other != ref:
                rows.append({"reference": ref[1], "other": other[1], "same": other[:2] == ref[:2],
                             "similarity": activity_similarity(activity[ref], activity[other])})
    return rows


def rates(rows: list[dict], threshold: float) -> tuple[int, int, int, int]:
    """(false alarms, same-gesture pairs, misses, different-gesture pairs) at ``threshold``."""
    same = [r for r in rows if r["same"]]
    other = [r for r in rows if not r["same"]]
    return (sum(r["similarity"] < threshold for r in same), len(same),
            sum(r["similarity"] >= threshold for r in other), len(other))


def main() -> None:
    """Command line: score the warning and print (or publish) the table."""
    parser = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    parser.add_argument("--data", default=DEFAULT_DATA)
    parser.add_argument("--readme", action="store_true", help="also rewrite the README's block")
    args = parser.parse_args()
    rows = pairs(load(args.data))
    gestures = sorted({r["reference"] for r in rows})
    fa, n_same, miss, n_other = rates(rows, SAME_GESTURE_SIMILARITY)
    # leave one gesture out: the threshold from the other gestures' style pairs, scored on the left-out one's
    lfa = lmiss = 0
    for g in gestures:
        train = [r["similarity"] for r in rows if r["same"] and r["reference"] != g]
        threshold = MARGIN * min(train)
        test = [r for r in rows if r["reference"] == g]
        f, _, m, _ = rates(test, threshold)
        lfa, lmiss = lfa + f, lmiss + m
    lowest = min(r["similarity"] for r in rows if r["same"])
    table = markdown_table(
        ["threshold", "false alarms (style pairs warned)", "misses (other gestures not warned)"],
        [[f"{SAME_GESTURE_SIMILARITY} (the library's)", f"{fa} of {n_same} ({fa / n_same:.0%})",
          f"{miss} of {n_other} ({miss / n_other:.0%})"],
         [f"{MARGIN} × the lowest style-pair similarity of the other gestures (leave one gesture out)",
          f"{lfa} of {n_same} ({lfa / n_same:.0%})", f"{lmiss} of {n_other} ({lmiss / n_other:.0%})"]],
    )
    print(f"lowest same-gesture similarity {lowest:.3f}\n")
    print(table)
    missed = collections.Counter(
        tuple(sorted((r["reference"], r["other"]))) for r in rows
        if not r["same"] and r["similarity"] >= SAME_GESTURE_SIMILARITY
    )
    print("\nmissed different-gesture pairs (both directions):")
    for (a, b), count in missed.most_common():
        print(f"  {a} / {b}: {count}")
    if args.readme:
        top = ", ".join(f"{a} / {b}" for (a, b), _ in missed.most_common(4))
        replace_block("eval_same_gesture", f"The same-gesture warning on the public takes "
                      f"(`python benches/eval_same_gesture.py --readme`):\n\n{table}\n\nThe misses are gestures "
                      f"of the same body part, mostly {top}.")


if __name__ == "__main__":
    main()
