"""Issue 25 §2, ideas for a default that carries across recordings, each scored by the out-of-sample protocol of
``eval_out_of_sample.py`` (the same pairs, truth, peers, selection rule, LOGO and LODO).

Every idea is a family of candidates built from the library's own blocks (``take_velocity``, ``active_span``,
``activity_weighted``, ``stylewarp.dtw``, ``span_time_map``, ``velocity_time_map``'s raw maps), run in Python:

* **velocity + position**: the weighted joint velocities and the hip-relative joint positions (each take
  centred on its own mean pose, the same joint weights, unit mean spread) in one feature vector; with the
  squared cost a pair of frames costs ``‖Δv‖² + α‖Δp‖²``, ``α`` from :data:`POSITION_WEIGHTS`.
* **rests by open ends**: the reference trimmed to its active span by the speed threshold, the other take
  whole with ``Dtw(open_begin=True, open_end=True)`` (the DP finds where its gesture starts and stops); or
  both takes whole and the DP run both ways (the reference inside the other take, the other inside the
  reference), keeping the one with the lower mean cost per path step.
* **amplitude-robust joint scaling**: before the joint weighting, the other take's velocity of each joint
  divided by its RMS ratio to the reference's (clipped to [0.5, 2], *gain*), or every joint's velocity vector
  compressed to ``v·(‖v‖)^(q−1)`` in both takes (*compress q*).
* **velocity σ**: the Gaussian derivative's width, measured before only in sample on dataset 2 (round 2). The
  base grid now holds 2 and 1 frames (this study's finding); the family adds 0.5, 1.5 and 3.
* **map σ scaled by the duration ratio**: the smoothing ``map_sigma · (n/m)^β`` (``n``, ``m`` the aligned spans'
  lengths, β from :data:`RATIO_POWERS`), so that a slower other take is smoothed less in reference frames.
* **refinement kept near the velocity path**: the compensated refinement's raw map where it stays within
  ``D`` frames of the velocity path's raw map, the velocity path's elsewhere (*select*), or the refined map
  clipped to ``velocity ± D`` (*clip*); then the same smoothing.

For each family the protocol's rule chooses among the base grid (``eval_out_of_sample.GRID``) *and* the
family's candidates, so the family wins a gesture only when the rule, run without that gesture (LOGO) or without
its dataset (LODO), prefers it. The tables give in sample, LOGO and LODO per dataset (× classic DTW), the
smoothness gates of the chosen candidates, and per gesture whether the LOGO choice is below DDTW and classic DTW.

Run: ``nice -n 10 python benches/eval_default_ideas.py [--markdown] [--per-gesture] [--readme]``.
"""

from __future__ import annotations

import argparse
import os
import sys
from collections.abc import Callable
from typing import Any

import numpy as np

import stylewarp
from stylewarp._smoothing import span_time_map
from stylewarp._velocity import velocity_time_map
from stylewarp.features import active_span, activity_weighted, hip_relative_positions, take_velocity
from stylewarp.warp import time_map_from_path

sys.path.insert(0, os.path.dirname(__file__))
import eval_out_of_sample as eos  # noqa: E402
import eval_phase_events as epe  # noqa: E402
from _readme import load_average, markdown_table, replace_block  # noqa: E402

VELOCITY_SIGMA = 2.0
REST_SHARE = 0.1
MAP_SIGMAS = (4.0, 5.0, 6.5, 8.0)
POWERS = (0.5, 1.0)
POSITION_WEIGHTS = (0.02, 0.05, 0.1, 0.2, 0.5)
GAIN_CLIP = (0.5, 2.0)
COMPRESSIONS = (0.5, 0.75)
KEEP_FRAMES = (1.0, 2.0, 4.0)
VELOCITY_SIGMAS = (0.5, 1.5, 3.0)
RATIO_POWERS = (0.5, 1.0)


# ---------------------------------------------------------------------------------------------- blocks
def _velocity(take: epe.Take, sigma: float = VELOCITY_SIGMA) -> tuple[np.ndarray, np.ndarray]:
    """The take's joint-velocity features (unit mean spread) and mean joint speed, cached per ``sigma``."""
    key = ("idea_velocity", sigma)
    if key not in take.cache:
        take.cache[key] = take_velocity(take.motion, sigma)
    return take.cache[key]


def _positions(take: epe.Take) -> np.ndarray:
    """The take's hip-relative joint positions ``(n, 3J)`` centred on its own mean pose, cached."""
    if "idea_positions" not in take.cache:
        rel = hip_relative_positions(take.motion)
        rel = rel.reshape(len(rel), -1)
        take.cache["idea_positions"] = rel - rel.mean(axis=0)
    return take.cache["idea_positions"]


def _unit_spread(a: np.ndarray) -> np.ndarray:
    spread = float(np.sqrt(np.mean(np.sum(a * a, axis=1))))
    return a / spread if spread > 0 else a


def _joint_gain(x: np.ndarray, y: np.ndarray) -> np.ndarray:
    """``y`` with each joint's velocity divided by its RMS ratio to ``x``'s (clipped to :data:`GAIN_CLIP`)."""
    rx = np.sqrt(np.mean(np.sum(x.reshape(len(x), -1, 3) ** 2, axis=2), axis=0))
    ry = np.sqrt(np.mean(np.sum(y.reshape(len(y), -1, 3) ** 2, axis=2), axis=0))
    gain = np.where(rx > 0, np.clip(ry / np.where(rx > 0, rx, 1.0), *GAIN_CLIP), 1.0)
    return _unit_spread((y.reshape(len(y), -1, 3) / gain[None, :, None]).reshape(y.shape))


def _compress(v: np.ndarray, q: float) -> np.ndarray:
    """Every joint's velocity vector ``v`` as ``v·‖v‖^(q−1)`` (unit mean spread again)."""
    joints = v.reshape(len(v), -1, 3)
    norm = np.linalg.norm(joints, axis=2, keepdims=True)
    scale = np.where(norm > 0, np.power(np.where(norm > 0, norm, 1.0), q - 1.0), 0.0)
    return _unit_spread((joints * scale).reshape(v.shape))


def _features(pair: epe.Pair, p: dict[str, Any]) -> tuple[np.ndarray, np.ndarray]:
    """The two takes' features under a candidate's parameters (velocity, optional amplitude handling and
    position term), the joint weights from the reference."""
    sigma = p.get("velocity_sigma", VELOCITY_SIGMA)
    x, _ = _velocity(pair.reference, sigma)
    y, _ = _velocity(pair.other, sigma)
    if p.get("amplitude") == "gain":
        y = _joint_gain(x, y)
    elif isinstance(p.get("amplitude"), float):
        x, y = _compress(x, p["amplitude"]), _compress(y, p["amplitude"])
    fx, fy = activity_weighted(x, y, p["power"])
    alpha = p.get("position_weight", 0.0)
    if alpha > 0:
        # the reference's velocity weights on each take's positions, each at unit mean spread (same columns)
        px = activity_weighted(x, _positions(pair.reference), p["power"])[1]
        py = activity_weighted(x, _positions(pair.other), p["power"])[1]
        fx = np.hstack([fx, np.sqrt(alpha) * px])
        fy = np.hstack([fy, np.sqrt(alpha) * py])
    return fx, fy


def _subsequence(x: np.ndarray, y: np.ndarray) -> tuple[np.ndarray, float]:
    """``x`` matched whole inside ``y`` (open begin and end, squared cost): the path and its mean step cost."""
    a = stylewarp.dtw(x, y, open_begin=True, open_end=True, metric="sqeuclidean")
    return a.path, a.cost / len(a.path)


def features_method(p: dict[str, Any]) -> Callable[[epe.Pair], np.ndarray]:
    """A feature-family candidate: the features of :func:`_features`, rests by the speed threshold
    (``rests="threshold"``), by open ends on the other take (``"open other"``) or both ways (``"open both"``),
    or whole takes (``"whole"``); squared cost; the map smoothed over the aligned span as the default does."""

    def run(pair: epe.Pair) -> np.ndarray:
        fx, fy = _features(pair, p)
        n, m = len(fx), len(fy)
        rests = p["rests"]
        sigma = p.get("velocity_sigma", VELOCITY_SIGMA)
        if rests in ("threshold", "open other"):
            ra = active_span(_velocity(pair.reference, sigma)[1], REST_SHARE)
        else:
            ra = (0, n - 1)
        if rests == "threshold":
            oa = active_span(_velocity(pair.other, sigma)[1], REST_SHARE)
        else:
            oa = (0, m - 1)
        xs, ys = fx[ra[0]:ra[1] + 1], fy[oa[0]:oa[1] + 1]
        if rests in ("threshold", "whole"):
            path = stylewarp.dtw(xs, ys, metric="sqeuclidean").path
        elif rests == "open other":
            path, _ = _subsequence(xs, ys)
        else:  # open both: the reference inside the other take, or the other inside the reference
            forward, cost_forward = _subsequence(xs, ys)
            backward, cost_backward = _subsequence(ys, xs)
            path = forward if cost_forward <= cost_backward else backward[:, ::-1]
        i0, i1 = int(path[0, 0]), int(path[-1, 0])
        j0, j1 = int(path[0, 1]), int(path[-1, 1])
        core = path - [i0, j0]
        active = time_map_from_path(core, i1 - i0 + 1, j1 - j0 + 1) + oa[0] + j0
        span = (ra[0] + i0, ra[0] + i1)
        sigma = p["map_sigma"] * (len(active) / (j1 - j0 + 1)) ** p.get("map_sigma_ratio_power", 0.0)
        return span_time_map(active, span, n, m, sigma)

    return run


def keep_method(p: dict[str, Any]) -> Callable[[epe.Pair], np.ndarray]:
    """A refinement-family candidate: the compensated refinement's raw map (``passes``) kept where it stays
    within ``keep`` frames of the velocity path's raw map (``mode="select"``) or clipped to that band
    (``"clip"``), then smoothed over the reference's active span."""
    base = {"joint_weight_power": p["power"], "metric": "sqeuclidean", "map_sigma": 0.0}
    velocity = stylewarp.Velocity(**base, refine_passes=0)
    refined = stylewarp.Velocity(**base, refine_passes=p["passes"])

    def raw(pair: epe.Pair, method: Any) -> Any:
        return velocity_time_map(
            pair.reference.motion, pair.other.motion, method,
            reference_coords=pair.coords(pair.reference), other_coords=pair.coords(pair.other),
            reference_prepared=pair.prepared(pair.reference, method),
            other_prepared=pair.prepared(pair.other, method),
        )

    def run(pair: epe.Pair) -> np.ndarray:
        v, r = raw(pair, velocity), raw(pair, refined)
        dv, dr = v.raw_time_map, r.raw_time_map
        if p["mode"] == "select":
            kept = np.where(np.abs(dr - dv) <= p["keep"], dr, dv)
        else:
            kept = dv + np.clip(dr - dv, -p["keep"], p["keep"])
        a, b = v.reference_span
        return span_time_map(kept[a:b + 1], (a, b), len(dv), len(pair.other.motion), p["map_sigma"])

    return run


# ---------------------------------------------------------------------------------------------- families
def _product(**values: tuple[Any, ...]) -> list[dict[str, Any]]:
    return eos.grid(dict(values))


def _amplitude_name(amplitude: str | float) -> str:
    return amplitude if isinstance(amplitude, str) else f"compress {amplitude:g}"


def families() -> dict[str, dict[str, Callable[[epe.Pair], np.ndarray]]]:
    """Each idea's candidates by label."""
    def feat(title: str, params: list[dict[str, Any]], describe: Callable[[dict], str]) -> dict:
        return {f"{title}: {describe(q)}": features_method(q) for q in params}

    def common(q: dict) -> str:
        return f"joints^{q['power']:g}, map σ {q['map_sigma']:g}"

    out = {
        "python pipeline (sanity: must equal the base grid's rows)": feat(
            "python", _product(power=POWERS, map_sigma=MAP_SIGMAS, rests=("threshold",)), common),
        "velocity + position": feat(
            "vel+pos", _product(power=POWERS, map_sigma=MAP_SIGMAS, rests=("threshold",),
                                position_weight=POSITION_WEIGHTS),
            lambda q: f"α {q['position_weight']:g}, {common(q)}"),
        "rests by open ends": feat(
            "open ends", _product(power=POWERS, map_sigma=MAP_SIGMAS, rests=("open other", "open both")),
            lambda q: f"{q['rests']}, {common(q)}"),
        "amplitude-robust joint scaling": feat(
            "amplitude", _product(power=POWERS, map_sigma=MAP_SIGMAS, rests=("threshold", "whole"),
                                  amplitude=("gain", *COMPRESSIONS)),
            lambda q: f"{_amplitude_name(q['amplitude'])}, {q['rests']}, {common(q)}"),
        "refinement kept near the velocity path": {
            f"keep: {q['mode']} {q['keep']:g} frames, {q['passes']} passes, {common(q)}": keep_method(q)
            for q in _product(power=POWERS, map_sigma=MAP_SIGMAS, passes=(1, 2), mode=("select", "clip"),
                              keep=KEEP_FRAMES)
        },
        "velocity σ 0.5, 1.5, 3": {
            f"velocity σ {q['velocity_sigma']:g}, {common(q)}": eos.velocity_method(
                {"velocity_sigma": q["velocity_sigma"], "joint_weight_power": q["power"],
                 "map_sigma": q["map_sigma"], "metric": "sqeuclidean", "refine_passes": 0, "rest_share": REST_SHARE})
            for q in _product(power=POWERS, map_sigma=MAP_SIGMAS, velocity_sigma=VELOCITY_SIGMAS)
        },
        "map σ scaled by the spans' duration ratio": feat(
            "ratio-scaled map σ", _product(power=POWERS, map_sigma=MAP_SIGMAS, rests=("threshold",),
                                           velocity_sigma=(2.0, 1.0), map_sigma_ratio_power=RATIO_POWERS),
            lambda q: f"(n/m)^{q['map_sigma_ratio_power']:g}, velocity σ {q['velocity_sigma']:g}, {common(q)}"),
        "velocity σ 1 with the joint gain": feat(
            "σ 1 + gain", _product(power=POWERS, map_sigma=MAP_SIGMAS, rests=("threshold",), amplitude=("gain",),
                                   velocity_sigma=(1.0,)), common),
    }
    return out


# ---------------------------------------------------------------------------------------------- report
def _pooled(records: list[dict], base: list[dict]) -> str:
    return f"{eos.mean_error(records):.0f} ({eos.mean_error(records) / eos.mean_error(base):.2f}×)"


def protocol_row(results: eos.Results, candidates: list[str], gestures: list[eos.Gesture], title: str,
                 family: list[str] | None = None) -> list[str]:
    """One row: the rule's choices among ``candidates``, pooled per dataset in sample, LOGO and LODO, the LOGO
    choices' smoothness, the gestures where LOGO is not below both DDTW and classic DTW, how many of the
    distinct LOGO/LODO choices are in ``family``, and the in-sample choice."""
    oos = eos.out_of_sample(results, candidates, gestures)
    cells = [title]
    for dataset in eos.DATASETS:
        names = [g.name for g in gestures if g.dataset == dataset]
        base = eos.pairs_of(results, eos.BASE, names)
        for key in ("in_records", "logo_records", "lodo_records"):
            cells.append(_pooled([r for n in names for r in oos[n][key]], base))
    tempo, frozen = eos.smoothness([r for g in gestures for r in oos[g.name]["logo_records"]])
    cells.append(f"{tempo:.1f} / {100 * frozen:.1f}")
    beaten = [g.name for g in gestures
              if eos.mean_error(oos[g.name]["logo_records"]) >= min(
                  eos.mean_error(results[eos.DDTW][g.name]), eos.mean_error(results[eos.BASE][g.name]))]
    cells.append(", ".join(beaten) if beaten else "none")
    picks = sorted({oos[g.name]["logo"] for g in gestures} | {oos[g.name]["lodo"] for g in gestures})
    cells.append("—" if family is None else f"{sum(k in family for k in picks)} of {len(picks)}")
    cells.append(next(iter(oos.values()))["in"])
    return cells


def main() -> None:
    """Command line: every family through the protocol; prints the table."""
    parser = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    parser.add_argument("--data", default=epe.DEFAULT_DATA, help="folder of BVH takes")
    parser.add_argument("--markdown", action="store_true", help="print Markdown tables")
    parser.add_argument("--readme", action="store_true", help="also rewrite the table's block in docs/evaluation.md")
    parser.add_argument("--per-gesture", action="store_true", help="print each family's per-gesture LOGO errors")
    args = parser.parse_args()
    gestures, _ = eos.load(args.data)
    seconds: dict[str, float] = {}
    results = eos.run(gestures, {eos.BASE: epe._align("dtw"), eos.DDTW: eos.ddtw}, seconds)
    base_grid = [eos.label(p) for p in eos.grid(eos.GRID)]
    results.update(eos.run(gestures, {eos.label(p): eos.velocity_method(p) for p in eos.grid(eos.GRID)}, seconds))
    fams = families()
    for methods in fams.values():
        results.update(eos.run(gestures, methods, seconds))
    sanity = []
    for label in fams["python pipeline (sanity: must equal the base grid's rows)"]:
        q = label.split(": ", 1)[1]  # joints^P, map σ S
        power, sigma = q.split(", ")
        twin = f"vel σ {VELOCITY_SIGMA:g}, sq, {power}, 0 refinements, {sigma}, rests"
        diff = max(abs(a["error_ms"] - b["error_ms"]) for g in gestures
                   for a, b in zip(results[label][g.name], results[twin][g.name]))
        sanity.append(diff)
    print(f"sanity: the Python pipeline against the Rust default's grid rows, largest error difference "
          f"{max(sanity):.2e} ms")
    header = ["family (rule's choice among)"]
    for dataset in eos.DATASETS:
        header += [f"{dataset} in sample", f"{dataset} LOGO", f"{dataset} LODO"]
    header += ["LOGO p90 tempo / frozen %", "gestures where LOGO ≥ DDTW or DTW", "family's picks (LOGO+LODO)",
               "in-sample choice"]
    rows: list[list[str]] = []
    before = [eos.label(p) for p in eos.grid({**eos.GRID, "velocity_sigma": (VELOCITY_SIGMA,)})]
    rows.append(protocol_row(results, before, gestures, f"base grid with velocity σ {VELOCITY_SIGMA:g} only (before)"))
    rows.append(protocol_row(results, base_grid, gestures, "base grid (`eval_out_of_sample.GRID`, velocity σ 2 or 1)"))
    for title, methods in fams.items():
        if title.startswith("python pipeline"):
            continue
        family = list(methods)
        rows.append(protocol_row(results, base_grid + family, gestures, f"{title} (with the base grid)", family))
        rows.append(protocol_row(results, family, gestures, f"{title} (alone)", family))
    print(f"\nload average {load_average()}; {len(base_grid)} base candidates, "
          + ", ".join(f"{t.split(' (')[0]} {len(m)}" for t, m in fams.items()))
    table = markdown_table(header, rows)
    print(table if args.markdown else "\n".join(" | ".join(r) for r in [header, *rows]))
    if args.readme:
        replace_block("eval_default_ideas", (
            f"Ideas for the default, out of sample (`nice -n 10 python benches/eval_default_ideas.py --readme`, load "
            f"average {load_average()}): phase-event error ms (× classic DTW on the same pairs) pooled per dataset; "
            f"the rule's choice on all gestures (in sample), with the gesture left out (LOGO) and with its dataset "
            f"left out (LODO). *With the base grid*: the rule chooses among the {len(base_grid)} candidates of "
            f"`eval_out_of_sample.GRID` and the family's; *alone*: among the family's only.\n\n{table}"))
    if args.per_gesture:
        for title, methods in fams.items():
            oos = eos.out_of_sample(results, base_grid + list(methods), gestures)
            print(f"\n{title}:")
            for g in gestures:
                o = oos[g.name]
                ddtw, dtw = (eos.mean_error(results[k][g.name]) for k in (eos.DDTW, eos.BASE))
                print(f"  {g.name}: LOGO {eos.mean_error(o['logo_records']):.0f} ms [{o['logo']}], "
                      f"in {eos.mean_error(o['in_records']):.0f}, DDTW {ddtw:.0f}, DTW {dtw:.0f}")
        print("\nbest single candidate per family, in sample (mean relative error over all pairs):")
        names = [g.name for g in gestures]
        for title, methods in fams.items():
            best = min(methods, key=lambda k: eos.relative_error(results, k, names))
            per = ", ".join(f"{g.name} {eos.mean_error(results[best][g.name]):.0f}" for g in gestures)
            print(f"  {title}: {best}: {eos.relative_error(results, best, names):.3f}; {per}")


if __name__ == "__main__":
    main()
