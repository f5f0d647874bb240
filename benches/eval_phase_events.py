"""Phase-event evaluation on real style pairs (issue 11 §1): does the time map follow the gesture's timing?

For each one-shot gesture of ../shared/mocap/bandai (``dataset-2_<gesture>_<style>_<take>.bvh``; default the
public sets wave-right-hand, raise-up-left-hand, raise-up-right-hand):

1. **Scalar** (:mod:`phase_events`): the height above the hips of the hand that moves more (both hands: their
   mean; bows: minus the head's height), from forward kinematics (``stylewarp.kinematics``). The kind is
   decided on the reference take and used for every take of the gesture.
2. **Events**: the first crossings of 20/50/80 % of the range on the way up (start level → peak), the last
   crossings on the way down (peak → end level), linearly interpolated to fractional frames. Takes that do not
   have one clear rise and fall drop out; the script prints which and why. The waves of dataset 1 (bye, byebye)
   use the four wave events (20/50 % of the raise and of the lowering, :func:`phase_events.wave_events`), and a
   wave take whose events move more than 2 frames when the plateau instead of the highest wave sets the range is
   not counted (:func:`phase_events.wave_stability`).
3. **Pairs**: normal_001 is the reference; every other take of the gesture is aligned to it. Same-style pairs
   (normal_002/003) are the control.
4. **Error**: mean over the six events of |τ(event of the reference) − event of the other take|, in ms of the
   other take, where τ is the time map the warped motion uses (``MotionAlignment.time_map`` for the methods of
   ``stylewarp.align``).
5. **Smoothness** over the reference frames where the other take moves (its mean joint speed at
   round((τ(i) + τ(i+1))/2) is ≥ 15 % of its 95th percentile): the largest local tempo τ(i+1) − τ(i) (other
   seconds per reference second; p90 over pairs) and the share of moving frames with tempo < 0.2 (frozen).

Run: ``python benches/eval_phase_events.py [--markdown] [--sensitivity] [--gestures G ...] [--only M ...]``.
"""

from __future__ import annotations

import argparse
import glob
import os
import re
import sys
import time
from collections.abc import Callable
from dataclasses import dataclass, field
from typing import Any

import numpy as np

import stylewarp
from stylewarp._velocity import PreparedTake, prepare_take, velocity_time_map
from stylewarp.kinematics import joint_positions

sys.path.insert(0, os.path.dirname(__file__))
import phase_events as pe  # noqa: E402

DEFAULT_DATA = os.path.join(os.path.dirname(__file__), "..", "..", "shared", "mocap", "bandai")
PUBLIC_GESTURES = ("wave-right-hand", "raise-up-left-hand", "raise-up-right-hand")
REFERENCE_STYLE = "normal_001"  # --reference changes it (a robustness check, not the protocol)
FRAMES_MOVING_SHARE = 0.15
FROZEN_TEMPO = 0.2
RESIDUALS = False  # set by --residuals


@dataclass
class Take:
    """One take with what the evaluation needs of it."""

    name: str
    motion: Any
    events: np.ndarray
    moving: np.ndarray
    cache: dict = field(default_factory=dict)


@dataclass
class Pair:
    """A reference take, another take and the basis fitted on the reference (as ``align`` fits it)."""

    gesture: str
    reference: Take
    other: Take
    basis: Any

    def coords(self, take: Take) -> np.ndarray:
        """Eigenposture coordinates of a take in the reference's basis, cached."""
        if "coords" not in take.cache:
            take.cache["coords"] = self.basis.transform(take.motion)
        return take.cache["coords"]

    def prepared(self, take: Take, method: Any) -> PreparedTake:
        """A take's velocity features and active span under a ``stylewarp.Velocity``, cached per (features,
        velocity_sigma, rest_share)."""
        key = (method.features, method.velocity_sigma, method.rest_share)
        if key not in take.cache:
            coords = self.coords(take) if method.features == "eigenpostures" else None
            take.cache[key] = prepare_take(method, take.motion, coords)
        return take.cache[key]


def pad_idle(motion: Any, lead_in: int, lead_out: int) -> Any:
    """The take with its first frame held ``lead_in`` times before it and its last frame ``lead_out`` times
    after it (an idle rest added by hand, for the ``--pad-idle`` stress test)."""
    idx = np.concatenate([np.zeros(lead_in, int), np.arange(len(motion)), np.full(lead_out, len(motion) - 1)])
    return motion.with_quaternions(motion.quaternions[idx], positions=motion.positions[idx])


def load_gesture(data: str, gesture: str, pad: int = 0) -> tuple[Take | None, list[Take], list[str]]:
    """The reference take, the other qualifying takes and one line per take that dropped out.

    ``pad > 0``: every take but the reference gets an idle lead-in and lead-out of 0..pad held frames each
    (drawn per take from a fixed seed), its events shifted accordingly.
    """
    pattern = re.compile(rf"dataset-\d+_{re.escape(gesture)}_(.+)\.bvh$")
    files = sorted(f for f in glob.glob(os.path.join(data, f"*_{gesture}_*.bvh")) if pattern.search(f))
    motions = {pattern.search(f).group(1): stylewarp.read_bvh(f) for f in files}
    if pad > 0:
        rng = np.random.default_rng(11)
        for name in sorted(motions):
            if name != REFERENCE_STYLE:
                motions[name] = pad_idle(motions[name], int(rng.integers(0, pad + 1)), int(rng.integers(0, pad + 1)))
    dropped: list[str] = []
    if REFERENCE_STYLE not in motions:
        return None, [], [f"{gesture}: no {REFERENCE_STYLE} take, gesture skipped"]
    kind = pe.scalar_kind(motions[REFERENCE_STYLE], gesture)
    events_of = pe.wave_events if gesture in pe.WAVE_GESTURES else pe.phase_events
    takes: dict[str, Take] = {}
    for name, motion in motions.items():
        s = pe.gesture_scalar(motion, kind)
        reason = pe.qualification(s)
        if reason is None and gesture in pe.WAVE_GESTURES:
            reason = pe.wave_stability(s)
        if reason is not None:
            dropped.append(f"{gesture} {name}: dropped, {reason}")
            continue
        moving = pe.moving_mask(joint_positions(motion), FRAMES_MOVING_SHARE)
        takes[name] = Take(name, motion, events_of(s), moving)
    if REFERENCE_STYLE not in takes:
        return None, [], dropped + [f"{gesture}: the reference {REFERENCE_STYLE} dropped out, gesture skipped"]
    reference = takes.pop(REFERENCE_STYLE)
    return reference, list(takes.values()), dropped


# ---------------------------------------------------------------------------------------------- methods
Method = Callable[[Pair], np.ndarray]


def _align(method: str, **params: Any) -> Method:
    aligner = stylewarp.method_from_dict({"method": method, **params})

    def run(pair: Pair) -> np.ndarray:
        result = stylewarp.align(pair.reference.motion, pair.other.motion, method=aligner, basis=pair.basis)
        return result.time_map

    return run


def _linear(pair: Pair) -> np.ndarray:
    n, m = len(pair.reference.motion), len(pair.other.motion)
    return np.linspace(0.0, m - 1.0, n)


def _velocity(rest_tempo: float | None = 1.0, ends: str = "rest", **params: Any) -> Method:
    """``stylewarp.Velocity(**params)`` on a pair (``ends="fixed"``: whole takes), its takes prepared once."""
    method = stylewarp.Velocity(**params, **({"rest_share": False} if ends == "fixed" else {}))

    def run(pair: Pair) -> np.ndarray:
        return velocity_time_map(
            pair.reference.motion,
            pair.other.motion,
            method,
            rest_tempo=rest_tempo,
            reference_coords=pair.coords(pair.reference),
            other_coords=pair.coords(pair.other),
            reference_prepared=pair.prepared(pair.reference, method),
            other_prepared=pair.prepared(pair.other, method),
        ).time_map

    return run


#: The chosen candidate (README): velocity DTW, 4 compensated refinements, map σ 3, free rests: stylewarp.Velocity().
CANDIDATE = "velocity + refine (candidate)"


def methods(sensitivity: bool = False) -> dict[str, Method]:
    """Every method of the comparison, classic DTW first (the base of the ratios)."""
    table: dict[str, Method] = {
        "dtw (classic)": _align("dtw"),
        "linear stretch": _linear,
        "fastdtw (align, radius 1)": _align("fastdtw"),
        "max_run=2": _align("dtw", max_run=2),
        "adaptive": _align("adaptive"),
        "velocity (align's default, stylewarp.Velocity())": _align("velocity"),
        "repetitions (stylewarp.Repetitions())": _align("repetitions"),
        "repetitions without jumps": _align("repetitions", jump_penalty=1e9),
        "eig-vel, raw": _velocity("eigenpostures", refine_passes=0, map_sigma=0.0, ends="fixed"),
        "eig-vel, smooth 6, free rests": _velocity("eigenpostures", refine_passes=0, map_sigma=6.0),
        "pos-vel, raw": _velocity(refine_passes=0, map_sigma=0.0, ends="fixed"),
        "pos-vel, smooth 6": _velocity(refine_passes=0, map_sigma=6.0, ends="fixed"),
        "pos-vel, smooth 6, free rests": _velocity(refine_passes=0, map_sigma=6.0),
        CANDIDATE: _velocity(),
    }
    if sensitivity:
        variants = {
            "map σ 2": {"map_sigma": 2.0},
            "map σ 4": {"map_sigma": 4.0},
            "map σ 6": {"map_sigma": 6.0},
            "map σ 8": {"map_sigma": 8.0},
            "vel σ 1": {"velocity_sigma": 1.0},
            "vel σ 3": {"velocity_sigma": 3.0},
            "0 passes": {"refine_passes": 0},
            "2 passes": {"refine_passes": 2},
            "6 passes": {"refine_passes": 6},
            "radius 10": {"refine_radius": 10},
            "radius 30": {"refine_radius": 30},
            "no run limit": {"max_run": False},
            "rest 0.05": {"rest_share": 0.05},
            "rest 0.2": {"rest_share": 0.2},
            "rests stretched": {"rest_tempo": None},
            "fixed ends": {"ends": "fixed"},
            "eigenposture velocities": {"features": "eigenpostures"},
        }
        for label, params in variants.items():
            table[f"candidate [{label}]"] = _velocity(**params)
        # Adaptive's compensation passes (its default is 2): their cost in time is in bench_multilevel.py.
        for passes in (0, 1, 3):
            table[f"adaptive [{passes} compensation passes]"] = _align("adaptive", compensation_passes=passes)
    return table


# ---------------------------------------------------------------------------------------------- scoring
def residual_energy(pair: Pair, tau: np.ndarray) -> float:
    """The rotation-based residual that ``compare_styles`` reports: mean squared weighted-feature difference
    per frame between the other take warped at ``tau`` and the reference (sum over substructures)."""
    warped = stylewarp.warp_motion(pair.other.motion, tau, frame_time=float(pair.reference.motion.frame_time))
    if "weighted" not in pair.reference.cache:
        pair.reference.cache["weighted"] = pair.basis.weighted_features(pair.reference.motion)
    diff = pair.basis.weighted_features(warped) - pair.reference.cache["weighted"]
    return float(sum(pair.basis.energy_by_group(diff).values()))


def score(pair: Pair, tau: np.ndarray, residuals: bool = False) -> dict[str, float]:
    """Event error (ms), largest tempo while moving and frozen share for one time map (and, with
    ``residuals``, the residual energy of the warped take)."""
    ref, other = pair.reference, pair.other
    n, m = len(ref.motion), len(other.motion)
    tau = np.asarray(tau, dtype=np.float64)
    if tau.shape != (n,) or not np.all(np.isfinite(tau)) or tau.min() < 0 or tau.max() > m - 1 + 1e-9:
        raise ValueError(f"bad time map for {pair.gesture} {other.name}")
    mapped = np.interp(ref.events, np.arange(n), tau)
    error_ms = float(np.mean(np.abs(mapped - other.events)) * other.motion.frame_time * 1000.0)
    tempo = np.diff(tau) * (other.motion.frame_time / ref.motion.frame_time)
    mid = np.clip(np.rint(0.5 * (tau[1:] + tau[:-1])).astype(int), 0, m - 1)
    moving = other.moving[mid]
    if moving.any():
        max_tempo = float(tempo[moving].max())
        frozen = float(np.mean(tempo[moving] < FROZEN_TEMPO))
    else:
        max_tempo, frozen = 0.0, 0.0
    out = {"error_ms": error_ms, "max_tempo": max_tempo, "frozen": frozen}
    if residuals:
        out["residual"] = residual_energy(pair, tau)
    return out


def evaluate(data: str, gestures, only=None, sensitivity=False, pad=0, residuals=False):
    """{gesture: {method: [record per pair]}}, the lines of dropped takes, and seconds per method."""
    table = {k: f for k, f in methods(sensitivity).items() if only is None or k in only or k == "dtw (classic)"}
    results: dict[str, dict[str, list[dict]]] = {}
    dropped: list[str] = []
    seconds = dict.fromkeys(table, 0.0)
    for gesture in gestures:
        reference, others, lines = load_gesture(data, gesture, pad)
        dropped += lines
        if reference is None or not others:
            continue
        basis = stylewarp.EigenpostureBasis.fit(reference.motion, n_components=4, whiten=False)
        results[gesture] = {k: [] for k in table}
        for other in others:
            pair = Pair(gesture, reference, other, basis)
            for name, fn in table.items():
                start = time.perf_counter()
                try:
                    tau = fn(pair)
                except stylewarp.StylewarpError as exc:  # e.g. max_run=2 on a pair with a ratio above 3
                    results[gesture][name].append({"failed": str(exc), "take": other.name})
                    continue
                seconds[name] += time.perf_counter() - start
                rec = score(pair, tau, residuals)
                rec["control"] = other.name.startswith(REFERENCE_STYLE.split("_")[0] + "_")
                rec["take"] = other.name
                results[gesture][name].append(rec)
    return results, dropped, seconds


def _row(name: str, recs: list[dict], base: float) -> list[str]:
    failed = sum("failed" in r for r in recs)
    recs = [r for r in recs if "failed" not in r]
    if not recs:
        return [name, "—", "—", "—", "—", "—", str(failed)] + (["—"] if RESIDUALS else [])
    err = np.array([r["error_ms"] for r in recs])
    ctrl = np.array([r["error_ms"] for r in recs if r["control"]])
    cells = [
        name,
        f"{err.mean():.1f}",
        f"{err.mean() / base:.2f}",
        f"{ctrl.mean():.1f}" if ctrl.size else "—",
        f"{np.percentile([r['max_tempo'] for r in recs], 90):.2f}",
        f"{100 * np.mean([r['frozen'] for r in recs]):.1f}",
        str(failed),
    ]
    if "residual" in recs[0]:
        cells.append(f"{np.mean([r['residual'] for r in recs]):.4f}")
    return cells


def _format(header: list[str], rows: list[list[str]], markdown: bool) -> str:
    if markdown:
        lines = ["| " + " | ".join(header) + " |", "|" + "---|" * len(header)]
        lines += ["| " + " | ".join(r) + " |" for r in rows]
    else:
        widths = [max(len(str(c)) for c in col) for col in zip(header, *rows)]
        lines = ["  ".join(str(c).ljust(w) if i == 0 else str(c).rjust(w) for i, (c, w) in enumerate(zip(r, widths)))
                 for r in [header, *rows]]
    return "\n".join(lines)


def summarize(results, markdown: bool) -> str:
    """One table per gesture and one over all pairs; ratios are to classic DTW on the same pairs."""
    header = ["method", "event error ms", "× DTW", "control ms", "p90 max tempo", "frozen %", "failed"]
    if RESIDUALS:
        header.append("residual rad²")
    out = []
    names = list(next(iter(results.values())))
    pooled: dict[str, list[dict]] = {k: [] for k in names}
    for gesture, by_method in results.items():
        base = np.mean([r["error_ms"] for r in by_method["dtw (classic)"]])
        rows = [_row(k, recs, base) for k, recs in by_method.items()]
        n_pairs = len(by_method["dtw (classic)"])
        out.append(f"\n{'### ' if markdown else ''}{gesture} ({n_pairs} pairs)\n")
        out.append(_format(header, rows, markdown))
        for k in names:
            pooled[k] += by_method[k]
    base = np.mean([r["error_ms"] for r in pooled["dtw (classic)"]])
    out.append(f"\n{'### ' if markdown else ''}all gestures ({len(pooled['dtw (classic)'])} pairs)\n")
    out.append(_format(header, [_row(k, recs, base) for k, recs in pooled.items()], markdown))
    return "\n".join(out)


def main() -> None:
    """Command line: run the evaluation and print the tables."""
    global RESIDUALS, REFERENCE_STYLE
    parser = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    parser.add_argument("--data", default=DEFAULT_DATA, help="folder of BVH takes (default: ../shared/mocap/bandai)")
    parser.add_argument("--gestures", nargs="+", default=list(PUBLIC_GESTURES), help="gesture names to evaluate")
    parser.add_argument("--only", nargs="*", help="run only these methods (classic DTW always runs)")
    parser.add_argument("--sensitivity", action="store_true", help="also the candidate with its parameters varied")
    parser.add_argument("--pad-idle", type=int, default=0, metavar="N",
                        help="stress test: give every other take an idle lead-in and lead-out of 0..N held frames")
    parser.add_argument("--reference", default=REFERENCE_STYLE,
                        help="style_take of the reference (default normal_001, the issue's protocol)")
    parser.add_argument("--residuals", action="store_true",
                        help="also the rotation-based residual energy of the warped take (as compare_styles reports)")
    parser.add_argument("--per-pair", action="store_true", help="print every pair's error per method")
    parser.add_argument("--markdown", action="store_true", help="print markdown tables")
    args = parser.parse_args()
    RESIDUALS = args.residuals
    REFERENCE_STYLE = args.reference
    results, dropped, seconds = evaluate(
        args.data, args.gestures, args.only, args.sensitivity, args.pad_idle, args.residuals
    )
    for line in dropped:
        print(line)
    if not dropped:
        print("no take dropped out")
    if not results:
        raise SystemExit("no gesture with a qualifying reference and other takes")
    print(summarize(results, args.markdown))
    if args.per_pair:
        for gesture, by_method in results.items():
            print(f"\n{gesture} per pair (ms):")
            names = list(by_method)
            for i, rec in enumerate(by_method[names[0]]):
                cells = " ".join(f"{by_method[k][i].get('error_ms', np.nan):6.0f}" for k in names)
                print(f"  {rec['take']:16s} {cells}")
            print("  columns: " + " | ".join(names))
    print("\nseconds per method (all pairs): " + ", ".join(f"{k} {v:.2f}" for k, v in seconds.items()))


if __name__ == "__main__":
    main()
