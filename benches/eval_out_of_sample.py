"""Out-of-sample evaluation of the default method on real style pairs: peers side by side, every tuned choice
made with one gesture or one dataset left out.

The truth is the phase events of :mod:`phase_events` (``eval_phase_events.py`` describes the scoring): normal_001
of each gesture is the reference, every other take is aligned to it, and a pair's error is the mean distance in
ms between the reference's events carried through the time map and the other take's own events. The dataset-1
waves (bye, byebye) use the four wave events (:func:`phase_events.wave_events`) and count only takes whose events
are stable (:func:`phase_events.wave_stability`).

* **Peers**, in the same run on the same pairs: classic DTW (on the eigenposture coordinates, as ``align`` fits
  them), derivative DTW (DDTW: tslearn's ``dtw_path`` on hip-relative joint velocities from forward kinematics,
  Gaussian derivative σ = 2 frames, one common scale), soft-DTW's expected alignment (γ = 1, on the
  coordinates), CTW (tslearn, on the coordinates), the linear stretch, and the round-2 default (four
  compensated refinements, Euclidean cost, map σ 3, equal joints).
* **Candidates**: a grid over the velocity pipeline's stages (:data:`GRID`: the velocity's Gaussian-derivative
  width, the local cost, the joint weighting, the refinement passes, the map smoothing, the free rests).
* **The selection rule** (:func:`choose`): among the candidates whose pooled smoothness meets the targets (p90 of
  the per-pair largest tempo while moving ≤ 4, frozen share ≤ 2 %), the one with the lowest mean over pairs of
  (the pair's error / classic DTW's mean error on its gesture).
* **Leave one gesture out (LOGO)**: for each gesture the rule picks a candidate on the other gestures, and that
  candidate's error on the left-out gesture is the out-of-sample score. **Leave one dataset out (LODO)**: the same
  with the whole dataset left out. The in-sample column is the candidate the rule picks on every gesture — the
  default of ``stylewarp.Velocity()`` must be that candidate (``--check`` says so when it is not).
* **Ablation** (:data:`ABLATIONS`): the same protocol on the grid with one stage held off or on, so each row says
  what the stage adds out of sample on each dataset.

Run: ``python benches/eval_out_of_sample.py [--markdown] [--readme] [--check]``. ``--check`` (``.ci/run``) scores
only ``stylewarp.Velocity()`` and the peers and exits non-zero when the default loses to DDTW (or to classic
DTW) on any gesture.
"""

from __future__ import annotations

import argparse
import itertools
import os
import sys
import time
import warnings
from collections.abc import Callable, Iterable
from dataclasses import dataclass
from typing import Any

import numpy as np

import stylewarp
from stylewarp.features import gaussian_velocity, hip_relative_positions
from stylewarp.warp import time_map_from_path

sys.path.insert(0, os.path.dirname(__file__))
import eval_phase_events as epe  # noqa: E402
from _readme import load_average, markdown_table, replace_block  # noqa: E402

#: The public gestures per dataset (the two datasets were recorded separately).
DATASETS: dict[str, tuple[str, ...]] = {
    "dataset 2": ("wave-right-hand", "raise-up-left-hand", "raise-up-right-hand"),
    "dataset 1": ("guide", "bye", "byebye"),
}
MAX_TEMPO_P90 = 4.0
MAX_FROZEN = 0.02
BASE = "dtw (classic)"
DDTW = "DDTW (tslearn)"

#: The candidates' grid: every combination of these values of ``stylewarp.Velocity``'s parameters.
GRID: dict[str, tuple[Any, ...]] = {
    "velocity_sigma": (2.0, 1.0),  # 1: benches/eval_default_ideas.py (issue 25 §2)
    "metric": ("sqeuclidean", "euclidean"),
    "joint_weight_power": (0.5, 0.0, 1.0),
    "refine_passes": (0, 1, 2),
    "map_sigma": (6.5, 4.0, 5.0, 6.0, 7.0, 8.0),
    "rest_share": (0.1, False),
}

#: Ablation rows: a label and the grid values a stage is held to (the rest of the grid is free).
ABLATIONS: dict[str, dict[str, tuple[Any, ...]]] = {
    "the protocol's choice": {},
    "Euclidean cost instead of squared": {"metric": ("euclidean",)},
    "all joints alike (no joint weighting)": {"joint_weight_power": (0.0,)},
    "with compensated refinement (1-2 passes)": {"refine_passes": (1, 2)},
    "no smoothing of the map": {"map_sigma": (0.0,)},
    "whole takes (no free rests)": {"rest_share": (False,)},
    "velocity σ 2 frames only (no σ 1)": {"velocity_sigma": (2.0,)},
}


# ---------------------------------------------------------------------------------------------- peers
def _ddtw_features(take: epe.Take) -> np.ndarray:
    """Hip-relative joint velocities (Gaussian derivative σ = 2 frames), one common scale (not per take)."""
    if "ddtw" not in take.cache:
        rel = hip_relative_positions(take.motion)
        take.cache["ddtw"] = gaussian_velocity(rel.reshape(len(rel), -1), 2.0, normalize=False)
    return take.cache["ddtw"]


def ddtw(pair: epe.Pair) -> np.ndarray:
    """Derivative DTW: tslearn's ``dtw_path`` (squared cost) on hip-relative joint velocities."""
    from tslearn.metrics import dtw_path

    x, y = _ddtw_features(pair.reference), _ddtw_features(pair.other)
    return time_map_from_path(np.asarray(dtw_path(x, y)[0], dtype=np.int64), len(x), len(y))


def soft_dtw(pair: epe.Pair) -> np.ndarray:
    """Soft-DTW's expected alignment (γ = 1, tslearn) on the eigenposture coordinates: the mean matched frame."""
    from tslearn.metrics import soft_dtw_alignment

    x, y = pair.coords(pair.reference), pair.coords(pair.other)
    a = np.asarray(soft_dtw_alignment(x, y, gamma=1.0)[0])
    tau = (a @ np.arange(len(y), dtype=np.float64)) / a.sum(axis=1)
    return np.clip(np.maximum.accumulate(tau), 0.0, len(y) - 1.0)


def ctw(pair: epe.Pair) -> np.ndarray:
    """Canonical time warping (tslearn's ``ctw_path``) on the eigenposture coordinates."""
    from tslearn.metrics import ctw_path

    x, y = pair.coords(pair.reference), pair.coords(pair.other)
    return time_map_from_path(np.asarray(ctw_path(x, y)[0], dtype=np.int64), len(x), len(y))


def peers() -> dict[str, Callable[[epe.Pair], np.ndarray]]:
    """The methods a user could pick instead, classic DTW first (the base of the ratios)."""
    return {
        BASE: epe._align("dtw"),
        "linear stretch": epe._linear,
        DDTW: ddtw,
        "soft-DTW γ=1 (tslearn)": soft_dtw,
        "CTW (tslearn)": ctw,
        "round-2 default": velocity_method(
            {"refine_passes": 4, "map_sigma": 3.0, "metric": "euclidean", "joint_weight_power": 0.0}
        ),
    }


# ---------------------------------------------------------------------------------------------- candidates
def velocity_method(params: dict[str, Any]) -> Callable[[epe.Pair], np.ndarray]:
    """``stylewarp.Velocity(**params)``'s time map on a pair (its velocity features cached on the takes)."""
    return epe._velocity(**params)


def label(params: dict[str, Any]) -> str:
    """A candidate's short name."""
    rests = "rests" if params["rest_share"] is not False else "whole takes"
    cost = "sq" if params["metric"] == "sqeuclidean" else "euc"
    return (f"vel σ {params['velocity_sigma']:g}, {cost}, joints^{params['joint_weight_power']:g}, "
            f"{params['refine_passes']} refinements, map σ {params['map_sigma']:g}, {rests}")


def default_params() -> dict[str, Any]:
    """``stylewarp.Velocity()``'s values of the grid's parameters (``False`` for no rests)."""
    method = stylewarp.Velocity()
    params = {k: getattr(method, k) for k in GRID}
    if params["rest_share"] is None:
        params["rest_share"] = False
    return params


def grid(values: dict[str, tuple[Any, ...]]) -> list[dict[str, Any]]:
    """Every combination of the grid's values."""
    return [dict(zip(values, combo)) for combo in itertools.product(*values.values())]


# ---------------------------------------------------------------------------------------------- running
@dataclass
class Gesture:
    """A gesture's pairs and the dataset it belongs to."""

    name: str
    dataset: str
    pairs: list[epe.Pair]


def load(data: str) -> tuple[list[Gesture], list[str]]:
    """Every public gesture with its qualifying pairs, and the lines of the takes that dropped out."""
    gestures, dropped = [], []
    for dataset, names in DATASETS.items():
        for name in names:
            reference, others, lines = epe.load_gesture(data, name)
            dropped += lines
            if reference is None or not others:
                continue
            basis = stylewarp.EigenpostureBasis.fit(reference.motion, n_components=4, whiten=False)
            gestures.append(Gesture(name, dataset, [epe.Pair(name, reference, o, basis) for o in others]))
    return gestures, dropped


Results = dict[str, dict[str, list[dict]]]  # method -> gesture -> one record per pair


def run(gestures: list[Gesture], methods: dict[str, Callable], seconds: dict[str, float]) -> Results:
    """Scores every method on every pair; adds each method's time to ``seconds``."""
    results: Results = {}
    for name, fn in methods.items():
        start = time.perf_counter()
        results[name] = {}
        with warnings.catch_warnings():
            warnings.simplefilter("ignore", stylewarp.AlignmentWarning)
            for g in gestures:
                results[name][g.name] = [{**epe.score(p, fn(p)), "take": p.other.name} for p in g.pairs]
        seconds[name] = seconds.get(name, 0.0) + time.perf_counter() - start
    return results


def pairs_of(results: Results, method: str, gestures: Iterable[str]) -> list[dict]:
    return [r for g in gestures for r in results[method][g]]


def mean_error(records: list[dict]) -> float:
    return float(np.mean([r["error_ms"] for r in records]))


def smoothness(records: list[dict]) -> tuple[float, float]:
    """(p90 of the per-pair largest tempo while moving, mean frozen share)."""
    return (float(np.percentile([r["max_tempo"] for r in records], 90)),
            float(np.mean([r["frozen"] for r in records])))


def relative_error(results: Results, method: str, gestures: Iterable[str]) -> float:
    """Mean over the pairs of ``gestures`` of the pair's error / classic DTW's mean error on its gesture."""
    values = [r["error_ms"] / mean_error(results[BASE][g]) for g in gestures for r in results[method][g]]
    return float(np.mean(values))


def choose(results: Results, candidates: list[str], gestures: list[str]) -> str:
    """The selection rule on ``gestures`` (module docs); the first candidate wins a tie."""
    def smooth(k: str) -> bool:
        tempo, frozen = smoothness(pairs_of(results, k, gestures))
        return tempo <= MAX_TEMPO_P90 and frozen <= MAX_FROZEN

    eligible = [k for k in candidates if smooth(k)] or candidates
    return min(eligible, key=lambda k: relative_error(results, k, gestures))


def out_of_sample(results: Results, candidates: list[str], gestures: list[Gesture]) -> dict[str, dict]:
    """Per gesture: the LOGO and LODO choices, their records on the gesture and the in-sample choice's."""
    names = [g.name for g in gestures]
    inside = choose(results, candidates, names)
    out: dict[str, dict] = {}
    for g in gestures:
        logo = choose(results, candidates, [h for h in names if h != g.name])
        lodo = choose(results, candidates, [h.name for h in gestures if h.dataset != g.dataset])
        out[g.name] = {
            "logo": logo, "lodo": lodo, "in": inside,
            "logo_records": results[logo][g.name], "lodo_records": results[lodo][g.name],
            "in_records": results[inside][g.name],
        }
    return out


# ---------------------------------------------------------------------------------------------- tables
def peer_table(results: Results, oos: dict[str, dict] | None, gestures: list[Gesture]) -> tuple[list, list]:
    """The README's results table: per gesture and pooled per dataset, error ms (× classic DTW)."""
    columns = (["default, LOGO", "default, LODO", "default, in sample"] if oos else ["default"])
    columns += [k for k in results if k != "default"]
    header = ["gesture", "pairs", *columns]

    def cell(records: list[dict], base: list[dict]) -> str:
        return f"{mean_error(records):.0f} ({mean_error(records) / mean_error(base):.2f}×)"

    def column_records(column: str, names: list[str]) -> list[dict]:
        if oos is None or not column.startswith("default,"):
            return pairs_of(results, column, names)
        key = {"default, LOGO": "logo_records", "default, LODO": "lodo_records",
               "default, in sample": "in_records"}[column]
        return [r for n in names for r in oos[n][key]]

    rows = []
    groups = [([g.name], f"{g.name} ({g.dataset})") for g in gestures]
    for dataset in DATASETS:
        names = [g.name for g in gestures if g.dataset == dataset]
        if names:
            groups.append((names, f"**all of {dataset}**"))
    for names, title in groups:
        base = pairs_of(results, BASE, names)
        rows.append([title, str(len(base))] + [cell(column_records(c, names), base) for c in columns])
    return header, rows


def smoothness_table(results: Results, gestures: list[Gesture]) -> tuple[list, list]:
    """p90 largest tempo while moving, frozen %, same-style control error, per dataset and method."""
    header = ["method"] + [f"{d}: p90 tempo / frozen % / control ms" for d in DATASETS]
    rows = []
    for k in results:
        cells = [k]
        for dataset in DATASETS:
            names = [g.name for g in gestures if g.dataset == dataset]
            recs = pairs_of(results, k, names)
            tempo, frozen = smoothness(recs)
            control = [r["error_ms"] for r in recs if r["take"].startswith("normal_")]
            cells.append(f"{tempo:.1f} / {100 * frozen:.1f} / " + (f"{np.mean(control):.0f}" if control else "—"))
        rows.append(cells)
    return header, rows


def ablation_table(results: Results, gestures: list[Gesture]) -> tuple[list, list]:
    """Out-of-sample (LOGO) error per dataset for the protocol's choice and for each stage held off or on."""
    header = ["variant (chosen by LOGO on the rest of the grid)"] + [f"{d}, LOGO ms (× DTW)" for d in DATASETS]
    rows = []
    for title, held in ABLATIONS.items():
        subset = [label(p) for p in grid({**GRID, **held})]
        missing = [k for k in subset if k not in results]
        if missing:
            continue
        oos = out_of_sample(results, subset, gestures)
        cells = [title]
        for dataset in DATASETS:
            names = [g.name for g in gestures if g.dataset == dataset]
            recs = [r for n in names for r in oos[n]["logo_records"]]
            base = pairs_of(results, BASE, names)
            cells.append(f"{mean_error(recs):.0f} ({mean_error(recs) / mean_error(base):.2f}×)")
        rows.append(cells)
    return header, rows


def main() -> None:
    """Command line: run the evaluation and print (or publish) the tables."""
    parser = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    parser.add_argument("--data", default=epe.DEFAULT_DATA, help="folder of BVH takes")
    parser.add_argument("--check", action="store_true",
                        help="score only the default and the peers; fail if the default loses to DDTW anywhere")
    parser.add_argument("--markdown", action="store_true", help="print Markdown tables")
    parser.add_argument("--readme", action="store_true",
                        help="also rewrite the results blocks (README and docs/evaluation.md)")
    args = parser.parse_args()
    gestures, dropped = load(args.data)
    print(f"{len(dropped)} takes dropped out (no clear rise and fall, or unstable wave events):")
    for line in dropped:
        print("  " + line)
    seconds: dict[str, float] = {}
    methods = {"default": velocity_method({}), **peers()}
    if args.check:  # the two peers the check judges by, to keep it short
        methods = {k: v for k, v in methods.items() if k in ("default", BASE, DDTW)}
    results = run(gestures, methods, seconds)
    oos = None
    if not args.check:
        candidates = {label(p): velocity_method(p) for p in grid(GRID)}
        for held in ABLATIONS.values():
            for p in grid({**GRID, **held}):
                candidates.setdefault(label(p), velocity_method(p))
        results.update(run(gestures, candidates, seconds))
        oos = out_of_sample(results, list(candidates), gestures)
        default = label(default_params())
        chosen = next(iter(oos.values()))["in"]
        print(f"\nin-sample choice: {chosen}\nstylewarp.Velocity(): {default}"
              + ("" if chosen == default else "   <-- NOT the protocol's choice"))
        for g in gestures:
            o = oos[g.name]
            print(f"  {g.name}: LOGO picks [{o['logo']}], LODO picks [{o['lodo']}]")
        shown = {k: v for k, v in results.items() if k in methods}
    else:
        shown = results
    header, rows = peer_table(shown, oos, gestures)
    table = markdown_table(header, rows)
    print("\nPhase-event error, ms (× classic DTW on the same pairs):\n")
    print(table)
    sh, srows = smoothness_table(shown, gestures)
    print("\nSmoothness while the other take moves, and the same-style control:\n")
    print(markdown_table(sh, srows))
    if oos is not None:
        ah, arows = ablation_table(results, gestures)
        print("\nOut-of-sample ablation:\n")
        ablation = markdown_table(ah, arows)
        print(ablation)
        if args.readme:
            replace_block("eval_out_of_sample", (
                f"Phase-event error on the public gestures, out of sample (`python benches/eval_out_of_sample.py "
                f"--readme`, load average {load_average()}): ms (× classic DTW on the same pairs). *LOGO*: the "
                f"default's parameters chosen with the gesture left out; *LODO*: with its whole dataset left "
                f"out.\n\n{table}"))
            replace_block("eval_out_of_sample_details", (
                f"Smoothness while the other take moves, and the same-style control (dataset 2's normal_002/003; "
                f"dataset 1 has one take per style):\n\n{markdown_table(sh, srows)}\n\n"
                f"What each stage adds, out of sample (each row redoes the leave-one-gesture-out choice on the "
                f"grid with that stage held):\n\n{ablation}"))
    print("\nseconds per method (all pairs): " + ", ".join(f"{k} {v:.1f}" for k, v in seconds.items()
                                                            if k in methods))
    if args.check:
        failures = []
        for g in gestures:
            ours = mean_error(results["default"][g.name])
            for peer in (DDTW, BASE):
                theirs = mean_error(results[peer][g.name])
                if ours >= theirs:
                    failures.append(f"{g.name}: the default {ours:.1f} ms is not below {peer} {theirs:.1f} ms")
        if failures:
            raise SystemExit("\n".join(failures))
        print("check passed: the default is below DDTW and classic DTW on every gesture")


if __name__ == "__main__":
    main()
