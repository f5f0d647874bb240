"""Gait benchmark (issue 14): walks whose number of steps differs between takes.

Pairs of ``dataset-1_walk_<style>_<take>.bvh`` (../shared/mocap/bandai): the normal take (normal_001) against
every take of every other style, and 001 against 002 within each style. Per pair, classic DTW
(``stylewarp.Dtw()``), the default (``stylewarp.Velocity()``) and the repetition-aware method
(``stylewarp.Repetitions()``) align the other take to the reference through ``stylewarp.align``.

1. **Heel strikes** of each foot, from forward kinematics (``stylewarp.kinematics``): the foot joint's height
   (world Y) swings up and down; after each swing (a peak of the height with at least 20 % of its range as
   prominence; a take that starts with the foot in the air counts its first frame as one) the strike is the
   first frame where the height is back within 10 % of the range above the following stance minimum (a
   local minimum of the height) and the foot's speed is below 25 % of its 95th percentile (near zero).
2. **Phase error** at each heel strike ``s`` of the reference: ``|τ(s) − nearest strike of the same foot in the
   other take|`` in ms of the other take, where ``τ`` is the time map the warped motion uses
   (``MotionAlignment.time_map``); the mean over both feet's strikes is the pair's error. A take starts and
   ends mid-stride, so the other take's strikes are extended by one median stride before its first and after
   its last (where the foot would have struck had the walk gone on): a reference strike mapped before the
   other take's first strike is scored against that one, not against a strike a stride away.
3. **Smoothness** of the warped take: the largest tempo ``τ(i+1) − τ(i)`` (other seconds per reference
   second; the repetition-aware method's jumps are splices, measured by the next number instead), and the
   largest pose change between consecutive warped frames (mean joint displacement of the hip-relative joint
   positions) divided by the larger of the two takes' own largest (1.0: no faster than either take itself).
4. **Groups**: pairs whose step counts (heel strikes of both feet) differ and pairs where they are equal.

Targets: the repetition-aware method's phase error ≤ 0.5× the default's where the step counts differ and no
worse where they are equal; its largest pose change no larger than the default's on the same pairs.

Run: ``python benches/eval_gait.py [--data DIR] [--markdown] [--pairs]`` (``--pairs``: one line per pair).
The wave check (cycles of the bye, byebye and wave-right takes; the event error on wave-right) is
``python benches/eval_gait.py --waves`` (event errors by ``benches/eval_phase_events.py``'s machinery).
"""

from __future__ import annotations

import argparse
import glob
import os
import re
import sys
import time
import warnings
from typing import Any

import numpy as np
from scipy.ndimage import gaussian_filter1d
from scipy.signal import find_peaks

import stylewarp
from stylewarp.features import hip_relative_positions
from stylewarp.kinematics import joint_positions

sys.path.insert(0, os.path.dirname(__file__))
import eval_phase_events as epe  # noqa: E402
from eval_phase_events import _format  # noqa: E402

DEFAULT_DATA = os.path.join(os.path.dirname(__file__), "..", "..", "shared", "mocap", "bandai")
FEET = ("Foot_L", "Foot_R")
REFERENCE = ("normal", "001")
METHODS = {
    "dtw (classic)": stylewarp.Dtw(),
    "velocity (default)": stylewarp.Velocity(),
    "repetitions": stylewarp.Repetitions(),
}
BASE = "velocity (default)"


def heel_strikes(motion: Any, foot: str) -> np.ndarray:
    """Frames of the heel strikes of one foot (module docs, step 1)."""
    j = list(motion.joint_names).index(foot)
    p = joint_positions(motion)[:, j]
    h = p[:, 1]
    speed = np.linalg.norm(np.gradient(gaussian_filter1d(p, 1.0, axis=0, mode="nearest"), axis=0), axis=1)
    span = float(np.ptp(h))
    if span == 0:
        return np.zeros(0, dtype=np.int64)
    swings, _ = find_peaks(h, prominence=0.2 * span)
    # a take that starts in the air (swinging down before its first swing peak) lands too
    if h[0] > h.min() + 0.5 * span and (swings.size == 0 or h[: swings[0]].min() < h.min() + 0.1 * span):
        swings = np.concatenate(([0], swings))
    slow = 0.25 * np.percentile(speed, 95)
    strikes = []
    for k, top in enumerate(swings):
        stop = swings[k + 1] if k + 1 < len(swings) else len(h)
        stance = h[top:stop]
        low = float(stance.min())
        ok = np.flatnonzero((stance <= low + 0.1 * span) & (speed[top:stop] <= slow))
        if ok.size:
            strikes.append(top + int(ok[0]))
    return np.asarray(strikes, dtype=np.int64)


def take_strikes(motion: Any) -> dict[str, np.ndarray]:
    return {foot: heel_strikes(motion, foot) for foot in FEET}


def phase_error_ms(tau: np.ndarray, ref: dict[str, np.ndarray], other: dict[str, np.ndarray], dt: float) -> float:
    """Mean over the reference's strikes of the distance (ms of the other take) from τ(strike) to the nearest
    strike of the same foot in the other take."""
    errors = []
    for foot in FEET:
        strikes = other[foot]
        if len(strikes) == 0:
            continue
        if len(strikes) >= 2:  # the strikes one stride before and after the take, had the walk gone on
            stride = float(np.median(np.diff(strikes)))
            strikes = np.concatenate(([strikes[0] - stride], strikes, [strikes[-1] + stride]))
        for s in ref[foot]:
            errors.append(np.min(np.abs(tau[s] - strikes)) * dt * 1000.0)
    return float(np.mean(errors)) if errors else float("nan")


def largest_pose_change(motion: Any) -> float:
    """The largest mean joint displacement between consecutive frames of the hip-relative joint positions."""
    rel = hip_relative_positions(motion, heading=False)
    return float(np.linalg.norm(np.diff(rel, axis=0), axis=2).mean(axis=1).max())


def max_tempo(tau: np.ndarray, result: Any, ref_dt: float, other_dt: float) -> float:
    """The largest tempo of the map outside the jumps of a repetition-aware path."""
    step = np.diff(tau) * (other_dt / ref_dt)
    jumps = getattr(result.alignment, "jumps", None)
    if jumps is not None and len(jumps):
        keep = np.ones(len(step), dtype=bool)
        keep[jumps[:, 0] - 1] = False
        step = step[keep]
    return float(step.max())


def walk_takes(data: str) -> dict[tuple[str, str], str]:
    out = {}
    for path in sorted(glob.glob(os.path.join(data, "dataset-1_walk_*_*.bvh"))):
        match = re.match(r"dataset-1_walk_(.+)_(\d{3})\.bvh$", os.path.basename(path))
        if match:
            out[(match.group(1), match.group(2))] = path
    return out


def pairs(takes: dict[tuple[str, str], str]) -> list[tuple[tuple[str, str], tuple[str, str], str]]:
    """(reference key, other key, kind) for the normal take against every other style's takes, then 001
    against 002 within each style."""
    out = []
    for key in sorted(takes):
        if key[0] != REFERENCE[0]:
            out.append((REFERENCE, key, "normal vs style"))
    styles = sorted({k[0] for k in takes})
    for style in styles:
        if (style, "001") in takes and (style, "002") in takes:
            out.append(((style, "001"), (style, "002"), "001 vs 002"))
    return out


def evaluate(data: str) -> tuple[list[dict[str, Any]], dict[str, float]]:
    takes = walk_takes(data)
    motions = {k: stylewarp.read_bvh(p) for k, p in takes.items()}
    strikes = {k: take_strikes(m) for k, m in motions.items()}
    own = {k: largest_pose_change(m) for k, m in motions.items()}
    records = []
    seconds = dict.fromkeys(METHODS, 0.0)
    for ref_key, other_key, kind in pairs(takes):
        ref, other = motions[ref_key], motions[other_key]
        n_ref = sum(len(v) for v in strikes[ref_key].values())
        n_other = sum(len(v) for v in strikes[other_key].values())
        rec: dict[str, Any] = {
            "pair": f"{'_'.join(ref_key)} → {'_'.join(other_key)}",
            "kind": kind,
            "steps": (n_ref, n_other),
            "differ": n_ref != n_other,
            "frames": (len(ref), len(other)),
        }
        for name, method in METHODS.items():
            start = time.perf_counter()
            with warnings.catch_warnings():
                warnings.simplefilter("ignore", stylewarp.AlignmentWarning)
                result = stylewarp.align(ref, other, method=method)
            seconds[name] += time.perf_counter() - start
            tau = result.time_map
            dt = float(other.frame_time)
            rec[name] = {
                "error_ms": phase_error_ms(tau, strikes[ref_key], strikes[other_key], dt),
                "max_tempo": max_tempo(tau, result, float(ref.frame_time), dt),
                "pose_change": largest_pose_change(result.warped) / max(own[ref_key], own[other_key]),
                "jumps": len(getattr(result.alignment, "jumps", ())),
                "cycles": (
                    [c["status"][0] for c in result.alignment.cycle_report()]
                    if hasattr(result.alignment, "cycle_report")
                    else None
                ),
            }
        records.append(rec)
    return records, seconds


def summarize(records: list[dict[str, Any]], markdown: bool) -> str:
    header = ["method", "pairs", "phase error ms", f"× {BASE.split()[0]}", "max tempo (median)",
              "pose change × own (median / max)", "≤ default's pose change", "jumps"]
    out = []
    for label, keep in (("step counts differ", True), ("step counts equal", False)):
        group = [r for r in records if r["differ"] == keep and np.isfinite(r[BASE]["error_ms"])]
        if not group:
            continue
        base = np.mean([r[BASE]["error_ms"] for r in group])
        rows = []
        for name in METHODS:
            err = np.array([r[name]["error_ms"] for r in group])
            pose = np.array([r[name]["pose_change"] for r in group])
            not_worse = sum(r[name]["pose_change"] <= r[BASE]["pose_change"] + 1e-9 for r in group)
            rows.append([
                name, str(len(group)), f"{err.mean():.1f}", f"{err.mean() / base:.2f}",
                f"{np.median([r[name]['max_tempo'] for r in group]):.2f}",
                f"{np.median(pose):.2f} / {pose.max():.2f}", f"{not_worse}/{len(group)}",
                str(sum(r[name]["jumps"] for r in group)),
            ])
        out.append(f"\n{'### ' if markdown else ''}{label}\n")
        out.append(_format(header, rows, markdown))
    return "\n".join(out)


def pair_lines(records: list[dict[str, Any]]) -> str:
    header = ["pair", "steps", *[f"{k.split()[0]} ms" for k in METHODS], "rep pose×", "vel pose×", "cycles"]
    rows = []
    for r in records:
        rep = r["repetitions"]
        rows.append([
            r["pair"], f"{r['steps'][0]}/{r['steps'][1]}", *[f"{r[k]['error_ms']:.0f}" for k in METHODS],
            f"{rep['pose_change']:.2f}", f"{r[BASE]['pose_change']:.2f}", "".join(rep["cycles"] or "-"),
        ])
    return _format(header, rows, False)


def waves(data: str, markdown: bool) -> str:
    """Cycles of every bye, byebye and wave-right take, and the wave-right event error with and without
    repetitions (``benches/eval_phase_events.py``)."""
    rows = []
    for pattern in ("dataset-1_bye_*.bvh", "dataset-1_byebye_*.bvh", "dataset-2_wave-right-hand_*.bvh"):
        paths = sorted(glob.glob(os.path.join(data, pattern)))
        found = [stylewarp.cycles(stylewarp.read_bvh(p)) for p in paths]
        counts = [len(c) for c in found if c.found]
        periods = [c.period_seconds for c in found if c.found]
        rows.append([
            pattern.split("_")[1], str(len(paths)), f"{len(counts)}/{len(paths)}",
            f"{np.median(counts):.0f}" if counts else "—",
            f"{np.median(periods):.2f}" if periods else "—",
        ])
    out = [_format(["gesture", "takes", "takes with cycles", "median cycles", "median period s"], rows, markdown)]
    only = [
        "velocity (align's default, stylewarp.Velocity())",
        "repetitions (stylewarp.Repetitions())",
        "repetitions without jumps",
    ]
    results, _, seconds = epe.evaluate(data, ["wave-right-hand"], only=only)
    out.append(epe.summarize(results, markdown))
    return "\n".join(out)


def main() -> None:
    parser = argparse.ArgumentParser(description=__doc__.split("\n")[0])
    parser.add_argument("--data", default=DEFAULT_DATA)
    parser.add_argument("--markdown", action="store_true")
    parser.add_argument("--pairs", action="store_true", help="one line per pair")
    parser.add_argument("--waves", action="store_true", help="the wave check instead of the walks")
    args = parser.parse_args()
    if args.waves:
        print(waves(args.data, args.markdown))
        return
    records, seconds = evaluate(args.data)
    if args.pairs:
        print(pair_lines(records))
    print(summarize(records, args.markdown))
    print("\nseconds per method (all pairs): " + ", ".join(f"{k} {v:.1f}" for k, v in seconds.items()))


if __name__ == "__main__":
    main()
