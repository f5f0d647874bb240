"""Repetitions' parameters chosen leave-one-dataset-out (issue 25 §4).

Groups of style pairs, each scored by its own truth, independent of the alignment code:

* **walks** (dataset 1, ``dataset-1_walk_*``): the 43 pairs of ``benches/eval_gait.py`` (normal_001 against every
  take of the other styles, 001 against 002 within each style), its heel-strike **gait error** (ms), also split
  into the pairs whose step counts differ and those where they are equal;
* **waves** (dataset 1, ``bye`` and ``byebye``): normal_001 against the other takes of its gesture, the **wave
  event error** of ``benches/eval_phase_events.py`` (20/50 % of the raise and of the lowering; takes whose events
  are unstable or that have no clear raise and lowering drop out, as there);
* **corpus** (dataset 2, ``wave-both-hands``, ../shared/mocap/bandai-corpus): normal_001 against the other 207
  takes, the same wave event error (the mean height of both hands);
* **wave-right** (dataset 2, ``wave-right-hand``): the six-event error of ``benches/eval_phase_events.py``,
  never used to choose, only checked (the target: no worse than the default's).

A small grid of ``stylewarp.Repetitions`` parameters (``GRID``: the jump penalty, the smoothing of the time map,
the width of the velocity features, the longest period and the threshold of the cycle search; the rest stays at
its default) is run on every pair. The features, rests and cycles of a pair are computed once per
``velocity_sigma``, ``max_period`` and ``cycle_threshold`` (``stylewarp._repetitions.repetition_inputs``) and
reused for the other parameters; the harness checks that its time maps equal ``stylewarp.align``'s on the first
pair of every group.

**Choice**: for the groups of one dataset, the grid point with the lowest mean over those groups of its error
relative to the default's (``stylewarp.Velocity()``) on the same pairs. **In sample**: the choice made on the
group's own dataset. **Out of sample**: the choice made on the other dataset (dataset 1: walks and waves;
dataset 2: the corpus). Classic DTW (``stylewarp.Dtw()``), the default and ``Repetitions()`` with its current
defaults run on the same pairs in the same run.

Targets (issue 25 §4): out of sample, the walks' gait error ≤ 0.6× the default's, and the wave-right event error
not above the default's.

Run: ``nice python benches/eval_repetitions_out_of_sample.py [--grid] [--corpus-every K] [--readme]``
(``--grid``: every grid point's ratios; ``--corpus-every K``: every K-th corpus take, for a quick look;
``--readme``: rewrite the results block of docs/evaluation.md).
"""

from __future__ import annotations

import argparse
import itertools
import os
import sys
import time
import warnings
from dataclasses import dataclass, field
from typing import Any, Callable

import numpy as np

import stylewarp
from stylewarp._repetitions import repetition_alignment, repetition_inputs

sys.path.insert(0, os.path.dirname(__file__))
import eval_gait as eg  # noqa: E402
import eval_phase_events as epe  # noqa: E402
from _readme import load_average, markdown_table, replace_block  # noqa: E402

HERE = os.path.dirname(os.path.abspath(__file__))
DEFAULT_DATA = os.path.join(HERE, "..", "..", "shared", "mocap", "bandai")
DEFAULT_CORPUS = os.path.join(HERE, "..", "..", "shared", "mocap", "bandai-corpus")

#: The grid: every combination of these values (the default's own values are among them).
#: ``slope_weight`` 2 and ``jump_penalty`` 2 were tried on a tenth of the corpus and left out: the slope weight was
#: worse on every group (1.7-1.9× the default on the corpus against 1.0-1.3 with 1), a penalty of 2 no better
#: than 4; ``rest_share`` 0 / 0.05 / 0.2 and ``min_period`` 0.4 changed no group by more than 0.03.
GRID: dict[str, tuple[float, ...]] = {
    "jump_penalty": (4.0, 8.0, 16.0),
    "map_sigma": (3.0, 6.0),
    "velocity_sigma": (1.0, 2.0),
    "max_period": (1.5, 2.5),
    "cycle_threshold": (0.3, 0.5),
}

#: The groups, their dataset, and whether they take part in a choice.
GROUPS: dict[str, tuple[int, bool]] = {
    "walks": (1, True),
    "waves": (1, True),
    "corpus": (2, True),
    "wave-right": (2, False),
}
LABELS = {
    "walks": "walks (dataset 1), gait error",
    "waves": "bye, byebye waves (dataset 1), wave events",
    "corpus": "wave-both-hands corpus (dataset 2), wave events",
    "wave-right": "wave-right-hand (dataset 2, check only), events",
}
DEFAULT = "velocity (default)"
DTW = "dtw (classic)"
CURRENT = "Repetitions()"


@dataclass
class Case:
    """One pair: the takes, the basis and coordinates the alignment uses, and its truth as a scorer."""

    group: str
    name: str
    reference: Any
    other: Any
    basis: Any
    score: Callable[[np.ndarray], float]
    differ: bool | None = None  # walks: whether the step counts differ
    inputs: dict = field(default_factory=dict)
    coords: tuple[np.ndarray, np.ndarray] | None = None

    def align(self, method: Any) -> np.ndarray:
        """The time map of ``stylewarp.align`` with the case's basis."""
        with warnings.catch_warnings():
            warnings.simplefilter("ignore", stylewarp.AlignmentWarning)
            return np.asarray(stylewarp.align(self.reference, self.other, method=method, basis=self.basis).time_map)

    def repetitions(self, method: Any) -> np.ndarray:
        """The time map of ``method`` (a ``stylewarp.Repetitions``), its features and cycles cached."""
        if self.coords is None:
            self.coords = (self.basis.transform(self.reference), self.basis.transform(self.other))
        key = (method.velocity_sigma, method.rest_share, method.min_period, method.max_period, method.cycle_threshold)
        if key not in self.inputs:
            self.inputs[key] = repetition_inputs(method, self.reference, self.other)
        x, y = self.coords
        a = repetition_alignment(method, self.reference, self.other, self.basis, x, y, inputs=self.inputs[key])
        return np.asarray(a.time_map)


def walk_cases(data: str) -> list[Case]:
    """The walk pairs of ``eval_gait.py`` with its heel-strike gait error."""
    takes = eg.walk_takes(data)
    motions = {k: stylewarp.read_bvh(p) for k, p in takes.items()}
    strikes = {k: eg.take_strikes(m) for k, m in motions.items()}
    out = []
    for ref_key, other_key, _ in eg.pairs(takes):
        ref, other = motions[ref_key], motions[other_key]
        basis = stylewarp.EigenpostureBasis.fit(ref, n_components=4, whiten=False)
        dt = float(other.frame_time)

        def score(tau: np.ndarray, r: Any = strikes[ref_key], o: Any = strikes[other_key], dt: float = dt) -> float:
            return eg.phase_error_ms(tau, r, o, dt)

        n_ref = sum(len(v) for v in strikes[ref_key].values())
        n_other = sum(len(v) for v in strikes[other_key].values())
        name = f"{'_'.join(ref_key)} → {'_'.join(other_key)}"
        out.append(Case("walks", name, ref, other, basis, score, differ=n_ref != n_other))
    return out


def event_cases(group: str, data: str, gestures: tuple[str, ...], every: int = 1) -> tuple[list[Case], list[str]]:
    """The pairs of ``eval_phase_events.py`` for ``gestures`` (normal_001 as the reference), its event error."""
    out, dropped = [], []
    for gesture in gestures:
        reference, others, lines = epe.load_gesture(data, gesture)
        dropped += lines
        if reference is None:
            continue
        basis = stylewarp.EigenpostureBasis.fit(reference.motion, n_components=4, whiten=False)
        for other in others[::every]:
            pair = epe.Pair(gesture, reference, other, basis)

            def score(tau: np.ndarray, pair: epe.Pair = pair) -> float:
                return epe.score(pair, tau)["error_ms"]

            out.append(Case(group, f"{gesture} {other.name}", reference.motion, other.motion, basis, score))
    return out, dropped


def grid_methods() -> list[Any]:
    """Every grid point as a ``stylewarp.Repetitions``."""
    names = list(GRID)
    return [stylewarp.Repetitions(**dict(zip(names, values))) for values in itertools.product(*GRID.values())]


def label(method: Any) -> str:
    """The grid parameters of a Repetitions, short."""
    return ", ".join(f"{k} {float(getattr(method, k)):g}" for k in GRID)


def mean_errors(cases: list[Case], errors: dict[str, dict[str, float]], name: str, keep: Any = None) -> float:
    picked = [c for c in cases if keep is None or c.differ == keep]
    return float(np.mean([errors[c.name][name] for c in picked]))


def run(cases: list[Case]) -> tuple[dict[str, dict[str, float]], list[Any], dict[str, float]]:
    """Errors per case name and method label, the grid, seconds per method family."""
    grid = grid_methods()
    errors: dict[str, dict[str, float]] = {}
    seconds = {"dtw": 0.0, "velocity": 0.0, "repetitions grid": 0.0}
    checked: set[str] = set()
    for case in cases:
        if case.reference.frame_time != case.other.frame_time:
            raise SystemExit(f"{case.name}: frame times differ; the harness aligns without resampling")
        row: dict[str, float] = {}
        for name, method, family in ((DTW, stylewarp.Dtw(), "dtw"), (DEFAULT, stylewarp.Velocity(), "velocity")):
            start = time.perf_counter()
            row[name] = case.score(case.align(method))
            seconds[family] += time.perf_counter() - start
        start = time.perf_counter()
        for method in grid:
            row[label(method)] = case.score(case.repetitions(method))
        seconds["repetitions grid"] += time.perf_counter() - start
        current = stylewarp.Repetitions()
        tau = case.repetitions(current)
        if case.group not in checked:  # the harness's maps are align's
            if not np.array_equal(tau, case.align(current)):
                raise SystemExit(f"{case.name}: the cached Repetitions map differs from stylewarp.align's")
            checked.add(case.group)
        row[CURRENT] = case.score(tau)
        case.inputs.clear()
        errors[case.name] = row
    return errors, grid, seconds


def ratios(by_group: dict[str, list[Case]], errors: dict[str, dict[str, float]], name: str) -> dict[str, float]:
    """Per group, the mean error of ``name`` over the default's on the same pairs."""
    return {g: mean_errors(cs, errors, name) / mean_errors(cs, errors, DEFAULT) for g, cs in by_group.items()}


def choose(by_group: dict[str, list[Case]], errors: dict[str, dict[str, float]], grid: list[Any], dataset: int) -> Any:
    """The grid point with the lowest mean ratio to the default over the choosing groups of ``dataset``."""
    groups = [g for g, (d, chooses) in GROUPS.items() if d == dataset and chooses and g in by_group]

    def objective(method: Any) -> float:
        r = ratios({g: by_group[g] for g in groups}, errors, label(method))
        return float(np.mean(list(r.values())))

    return min(grid, key=objective)


def table(by_group, errors, chosen: dict[int, Any]) -> tuple[list[str], list[list[str]]]:
    """One row per group (and the walks' two subgroups): classic DTW, the default, Repetitions(), the in-sample
    and the out-of-sample choice, ms and × the default."""
    header = ["group", "pairs", "classic DTW ms", "default ms", "Repetitions() ms (× default)",
              "in sample ms (× default)", "out of sample ms (× default)"]
    rows = []
    for g, cases in by_group.items():
        own = GROUPS[g][0]
        text = LABELS[g]
        if g == "waves":  # the gestures whose reference qualifies (byebye's normal_001 has unstable events)
            text = text.replace("bye, byebye", ", ".join(sorted({c.name.split()[0] for c in cases})))
        subsets: list[tuple[str, Any]] = [(text, None)]
        if g == "walks":
            subsets += [("— step counts differ", True), ("— step counts equal", False)]
        for text, keep in subsets:
            picked = [c for c in cases if keep is None or c.differ == keep]
            base = mean_errors(picked, errors, DEFAULT)

            def cell(name: str, base: float = base, picked: list[Case] = picked) -> str:
                e = mean_errors(picked, errors, name)
                return f"{e:.1f} ({e / base:.2f})"

            rows.append([
                text, str(len(picked)), f"{mean_errors(picked, errors, DTW):.1f}", f"{base:.1f}", cell(CURRENT),
                cell(label(chosen[own])), cell(label(chosen[3 - own])),
            ])
    return header, rows


def grid_lines(by_group, errors, grid) -> str:
    header = ["grid point", *[f"{g} × default" for g in by_group]]
    rows = [[label(m), *[f"{r:.2f}" for r in ratios(by_group, errors, label(m)).values()]] for m in grid]
    return epe._format(header, rows, False)


def verdict(by_group, errors, chosen: dict[int, Any]) -> list[str]:
    """The targets, out of sample (walks: the choice made on dataset 2; wave-right: on dataset 1)."""
    lines = []
    walk = ratios({"walks": by_group["walks"]}, errors, label(chosen[2]))["walks"]
    differ = mean_errors(by_group["walks"], errors, label(chosen[2]), True) / mean_errors(
        by_group["walks"], errors, DEFAULT, True
    )
    ok = walk <= 0.6
    lines.append(
        f"walks, out of sample (chosen on dataset 2: {label(chosen[2])}): {walk:.2f}× the default's gait error "
        f"({differ:.2f}× where the step counts differ) — target ≤ 0.6×: {'met' if ok else 'missed'}"
    )
    if "wave-right" in by_group:
        for d in (1, 2):
            r = ratios({"wave-right": by_group["wave-right"]}, errors, label(chosen[d]))["wave-right"]
            where = "out of sample" if d == 1 else "same dataset"
            lines.append(
                f"wave-right, {where} (chosen on dataset {d}): {r:.2f}× the default's event error — target ≤ 1: "
                f"{'met' if r <= 1 else 'missed'}"
            )
    return lines


def main() -> None:
    parser = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    parser.add_argument("--data", default=DEFAULT_DATA)
    parser.add_argument("--corpus", default=DEFAULT_CORPUS)
    parser.add_argument("--corpus-every", type=int, default=1, metavar="K", help="every K-th corpus take only")
    parser.add_argument("--grid", action="store_true", help="print every grid point's ratios")
    parser.add_argument("--readme", action="store_true", help="rewrite the block of docs/evaluation.md")
    args = parser.parse_args()
    start = time.perf_counter()
    waves, dropped = event_cases("waves", args.data, ("bye", "byebye"))
    corpus, lines = event_cases("corpus", args.corpus, ("wave-both-hands",), args.corpus_every)
    right, more = event_cases("wave-right", args.data, ("wave-right-hand",))
    dropped += lines + more
    cases = walk_cases(args.data) + waves + corpus + right
    print("\n".join(dropped) or "no take dropped out")
    errors, grid, seconds = run(cases)
    by_group = {g: [c for c in cases if c.group == g] for g in GROUPS}
    chosen = {d: choose(by_group, errors, grid, d) for d in (1, 2)}
    header, rows = table(by_group, errors, chosen)
    if args.grid:
        print(grid_lines(by_group, errors, grid))
    print(f"\nchosen on dataset 1 (walks, waves): {label(chosen[1])}")
    print(f"chosen on dataset 2 (corpus): {label(chosen[2])}")
    print(f"the current default: {label(stylewarp.Repetitions())}\n")
    print(markdown_table(header, rows))
    checks = verdict(by_group, errors, chosen)
    print("\n" + "\n".join(checks))
    total = time.perf_counter() - start
    print(f"\nseconds: {total:.0f} in all ({', '.join(f'{k} {v:.1f}' for k, v in seconds.items())}; "
          f"{len(grid)} grid points, load average {load_average()})")
    if args.readme:
        every = f", every {args.corpus_every}th corpus take" if args.corpus_every > 1 else ""
        body = "\n".join([
            f"Chosen leave-one-dataset-out (`nice python benches/eval_repetitions_out_of_sample.py --readme`"
            f"{every}, {len(grid)} grid points, load average {load_average()}): on dataset 1 (walks, waves) "
            f"{label(chosen[1])}; on dataset 2 (corpus) {label(chosen[2])}; `Repetitions()` today "
            f"{label(stylewarp.Repetitions())}. In sample: the choice on the group's own dataset; out of sample: "
            "the choice on the other one.",
            "",
            markdown_table(header, rows),
            "",
            *[f"- {line}" for line in checks],
        ])
        replace_block("eval_repetitions_out_of_sample", body)


if __name__ == "__main__":
    main()
