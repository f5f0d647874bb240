"""Known-warp evaluation (the known-warp table of docs/evaluation.md): how close does each method land to a known warp?

For every real take of ../shared/mocap/bandai (or --data DIR) and every (family, seed, global ratio):

1. a known monotone time map τ (``other(j) = take(τ(j))``) from one of two families:
   * ``smooth``: local speed exp(0.6·g(t)) clipped to 0.15–2.5×, g a cubic spline through Gaussian knots every
     20 frames;
   * ``hold``: one to three segments of 8–24 frames at 0.1× speed, 1× elsewhere;
   rescaled so that the other take has ``round(n · ratio)`` frames;
2. the take slerp-resampled at τ (scipy), then the style-like change: each joint's deviation from its mean rotation
   (the linearized features) scaled by ``--gain`` (1.25) plus smooth noise (``--noise`` rad, a cubic spline
   through Gaussian knots every ``--noise-frames`` frames, independently per feature);
3. both projected with the eigenposture basis of the original take (r = 4, body-mass weights, plain PCA scores
   as ``stylewarp.align`` uses by default; ``--components``, ``--whiten``);
4. every method aligns (original, other); the error is, per frame j of the other take, |mean matched i − τ(j)|,
   averaged and converted to milliseconds at the take's frame rate. Methods that return a time map instead of a
   path (the velocity pipeline of issue 11, which aligns Motions, not coordinates: the other take is rebuilt as
   a Motion from the changed rotations and the lerped translations) are scored on the inverse of their map,
   ``i(j)`` such that ``τ̂(i(j)) = j``; "dtw, map" scores classic DTW's own ``time_map_from_path`` the same
   way, for a like-for-like comparison.

Reported per method: mean error (ms) and its ratio to classic DTW's, the error per family, the longest hold/skip
run (p50/p90 over pairs), the distance excess over exact DTW (plain sum of Euclidean pose distances along the
path), and the mean time per pair. Run: ``python benches/eval_known_warps.py [--seeds 3] [--markdown]``;
``--candidate velocity_sigma=1 ...`` adds ``stylewarp.Velocity`` with those parameters, ``--every 3`` every third
take.
"""

from __future__ import annotations

import argparse
import glob
import os
import time
from collections.abc import Callable

import numpy as np
from scipy.interpolate import CubicSpline
from scipy.spatial.transform import Rotation, Slerp

import stylewarp

DEFAULT_DATA = os.path.join(os.path.dirname(__file__), "..", "..", "shared", "mocap", "bandai")


def smooth_noise(rng: np.random.Generator, m: int, dims: int, knot_frames: float) -> np.ndarray:
    """Smooth Gaussian noise: a cubic spline through standard-normal knots every ``knot_frames`` frames."""
    k = max(4, int(m / knot_frames) + 2)
    return CubicSpline(np.linspace(0, m - 1, k), rng.standard_normal((k, dims)))(np.arange(m))


def known_time_map(rng: np.random.Generator, n: int, family: str, ratio: float) -> np.ndarray:
    """A monotone τ over ``round(n·ratio)`` frames with τ(0) = 0 and τ(end) = n − 1."""
    m = int(round(n * ratio))
    if family == "smooth":
        speed = np.clip(np.exp(0.6 * smooth_noise(rng, m, 1, 20)[:, 0]), 0.15, 2.5)
    elif family == "hold":
        speed = np.ones(m)
        for _ in range(rng.integers(1, 4)):
            length = rng.integers(8, 25)
            start = rng.integers(0, m - length)
            speed[start : start + length] = 0.1
    else:
        raise ValueError(f"unknown family {family!r}")
    tau = np.concatenate([[0.0], np.cumsum(speed[:-1])])
    return tau / tau[-1] * (n - 1)


def slerp_resample(q: np.ndarray, tau: np.ndarray) -> np.ndarray:
    """Rotations of every joint at fractional frames ``tau`` (scipy's Slerp, independent of stylewarp)."""
    n, n_joints, _ = q.shape
    out = np.empty((len(tau), n_joints, 4))
    for j in range(n_joints):
        out[:, j] = Slerp(np.arange(n), Rotation.from_quat(q[:, j]))(tau).as_quat()
    return out


def style_change(rng, q, means, gain: float, noise: float, noise_frames: float) -> np.ndarray:
    """Scale each joint's deviation from its mean rotation by ``gain`` and add smooth noise (radians)."""
    features, _ = stylewarp.linearize(q, means)
    features = gain * features + noise * smooth_noise(rng, len(features), features.shape[1], noise_frames)
    return stylewarp.delinearize(features, means)


def error_ms(path: np.ndarray, tau: np.ndarray, fps: float) -> float:
    """Mean over frames j of the other take of |mean matched reference frame − τ(j)|, in milliseconds."""
    sums = np.zeros(len(tau))
    counts = np.zeros(len(tau))
    np.add.at(sums, path[:, 1], path[:, 0])
    np.add.at(counts, path[:, 1], 1)
    return float(np.mean(np.abs(sums / counts - tau)) * 1000.0 / fps)


def longest_run(path: np.ndarray) -> int:
    """Longest run of consecutive horizontal or vertical steps (computed here, independently of stylewarp)."""
    steps = np.diff(path, axis=0)
    kind = steps[:, 0] * 2 + steps[:, 1]  # 3 diagonal, 2 vertical, 1 horizontal
    best = current = 0
    previous = -1
    for k in kind:
        current = 0 if k == 3 else (current + 1 if k == previous else 1)
        previous = k
        best = max(best, current)
    return best


def path_distance(x: np.ndarray, y: np.ndarray, path: np.ndarray) -> float:
    """Plain sum of Euclidean pose distances along a path."""
    return float(np.linalg.norm(x[path[:, 0]] - y[path[:, 1]], axis=1).sum())


def peer_methods() -> dict[str, Callable[[np.ndarray, np.ndarray], np.ndarray]]:
    """The peer libraries that are installed, each as ``(x, y) -> path``."""
    peers: dict[str, Callable] = {}
    try:
        import fastdtw as pypi_fastdtw

        peers["fastdtw (PyPI) r10"] = lambda x, y: np.asarray(pypi_fastdtw.fastdtw(x, y, radius=10, dist=2)[1])
    except ImportError:
        pass
    try:
        from dtaidistance import dtw_ndim

        peers["dtaidistance"] = lambda x, y: np.asarray(
            dtw_ndim.warping_path(np.ascontiguousarray(x), np.ascontiguousarray(y))
        )
    except ImportError:
        pass
    try:
        from tslearn.metrics import dtw_path

        peers["tslearn"] = lambda x, y: np.asarray(dtw_path(x, y)[0])
    except ImportError:
        pass
    return peers


def map_error_ms(time_map: np.ndarray, tau: np.ndarray, fps: float) -> float:
    """Mean over frames j of the other take of |i(j) − τ(j)| in ms, where i(j) inverts the estimated map
    (reference frame i → other frame τ̂(i)); flat stretches of τ̂ are broken by a negligible ramp."""
    n = len(time_map)
    xp = np.maximum.accumulate(np.asarray(time_map, dtype=np.float64)) + 1e-9 * np.arange(n)
    inverse = np.interp(np.arange(len(tau)), xp, np.arange(n, dtype=np.float64))
    return float(np.mean(np.abs(inverse - tau)) * 1000.0 / fps)


def map_methods(candidate: dict | None = None) -> dict[str, Callable]:
    """Methods scored on a time map, each as ``(reference Motion, other Motion, x, y) -> τ̂ (n,)``;
    ``candidate``: also ``stylewarp.Velocity(**candidate)`` (``--candidate``)."""
    from stylewarp._velocity import velocity_time_map
    from stylewarp.warp import time_map_from_path

    extra = {}
    if candidate:
        method = stylewarp.Velocity(**candidate)
        extra[f"velocity, {candidate_label(candidate)}"] = lambda ref, other, x, y: velocity_time_map(
            ref, other, method, reference_coords=x, other_coords=y
        ).time_map
    return {
        "dtw, map": lambda ref, other, x, y: time_map_from_path(stylewarp.dtw(x, y).path, len(x), len(y)),
        "velocity (the default)": lambda ref, other, x, y: velocity_time_map(
            ref, other, reference_coords=x, other_coords=y
        ).time_map,
        "velocity only (pos-vel, map σ 6)": lambda ref, other, x, y: velocity_time_map(
            ref, other, stylewarp.Velocity(refine_passes=0, map_sigma=6.0)
        ).time_map,
        **extra,
    }


def candidate_label(candidate: dict) -> str:
    """``key=value, ...`` of a candidate's parameters."""
    return ", ".join(f"{k}={v}" for k, v in candidate.items())


def parse_candidate(items: list[str]) -> dict:
    """``["velocity_sigma=1", ...]`` as ``stylewarp.Velocity`` keyword arguments (numbers where they parse)."""
    out: dict = {}
    for item in items:
        key, sep, value = item.partition("=")
        if not sep or not key:
            raise SystemExit(f"--candidate takes KEY=VALUE items; got {item!r}")
        try:
            out[key] = int(value) if value.lstrip("-").isdigit() else float(value)
        except ValueError:
            out[key] = value
    return out


def methods() -> dict[str, Callable[[np.ndarray, np.ndarray], np.ndarray]]:
    """Every method of the comparison, classic DTW first (the reference of the ratios and the excess)."""
    ours = {
        "dtw (classic)": lambda x, y: stylewarp.dtw(x, y).path,
        "max_run=2": lambda x, y: stylewarp.dtw(x, y, max_run=2).path,
        "max_run=3": lambda x, y: stylewarp.dtw(x, y, max_run=3).path,
        "fastdtw r10": lambda x, y: stylewarp.fastdtw(x, y, radius=10).path,
        "adaptive (paper)": lambda x, y: stylewarp.Adaptive.paper().align(x, y).path,
        "adaptive, no compensation": lambda x, y: stylewarp.adaptive_dtw(x, y, compensation_passes=0).path,
        "adaptive": lambda x, y: stylewarp.adaptive_dtw(x, y).path,
    }
    return {**ours, **peer_methods()}


def evaluate(files, seeds, ratios, gain, noise, noise_frames, only=None, n_components=4, whiten=False,
             candidate=None):
    """Runs every method on every known-warp pair; returns {method: list of per-pair records}."""
    table = {name: fn for name, fn in methods().items() if only is None or name in only or name == "dtw (classic)"}
    by_map = {name: fn for name, fn in map_methods(candidate).items()
              if only is None or name in only or (candidate and name == f"velocity, {candidate_label(candidate)}")}
    records: dict[str, list[dict]] = {name: [] for name in [*table, *by_map]}
    for file_index, path in enumerate(files):
        take = stylewarp.read_bvh(path)
        basis = stylewarp.EigenpostureBasis.fit(take, n_components=n_components, whiten=whiten)
        x = basis.transform(take)
        for family_index, family in enumerate(("smooth", "hold")):
            for seed in seeds:
                for ratio in ratios:
                    rng = np.random.default_rng([file_index, family_index, seed, int(round(ratio * 100))])
                    tau = known_time_map(rng, len(take), family, ratio)
                    other_q = style_change(
                        rng, slerp_resample(take.quaternions, tau), basis.means_, gain, noise, noise_frames
                    )
                    y = basis.transform(other_q)
                    if by_map:
                        positions = np.stack(
                            [np.interp(tau, np.arange(len(take)), c) for c in take.positions.reshape(len(take), -1).T],
                            axis=1,
                        ).reshape(len(tau), *take.positions.shape[1:])
                        other = take.with_quaternions(other_q, positions=positions)
                    for name, fn in by_map.items():
                        start = time.perf_counter()
                        tm = fn(take, other, x, y)
                        seconds = time.perf_counter() - start
                        records[name].append(
                            {
                                "family": family,
                                "error_ms": map_error_ms(tm, tau, take.fps),
                                "longest_run": None,
                                "excess": None,
                                "seconds": seconds,
                            }
                        )
                    exact = None
                    for name, fn in table.items():
                        start = time.perf_counter()
                        p = np.asarray(fn(x, y), dtype=np.int64)
                        seconds = time.perf_counter() - start
                        distance = path_distance(x, y, p)
                        if exact is None:
                            exact = distance
                        records[name].append(
                            {
                                "family": family,
                                "error_ms": error_ms(p, tau, take.fps),
                                "longest_run": longest_run(p),
                                "excess": distance / exact - 1.0,
                                "seconds": seconds,
                            }
                        )
    return records


def summarize(records, markdown: bool) -> str:
    """The results table (plain text or markdown)."""
    base = np.mean([r["error_ms"] for r in records["dtw (classic)"]])
    header = ["method", "error ms", "× DTW", "smooth ms", "hold ms", "run p50", "run p90", "excess %", "ms/pair"]
    rows = []
    for name, recs in records.items():
        err = np.array([r["error_ms"] for r in recs])
        fam = np.array([r["family"] for r in recs])
        runs = np.array([r["longest_run"] for r in recs if r["longest_run"] is not None])
        excess = [r["excess"] for r in recs if r["excess"] is not None]
        rows.append(
            [
                name,
                f"{err.mean():.1f}",
                f"{err.mean() / base:.3f}",
                f"{err[fam == 'smooth'].mean():.1f}",
                f"{err[fam == 'hold'].mean():.1f}",
                f"{np.median(runs):.0f}" if runs.size else "—",
                f"{np.percentile(runs, 90):.0f}" if runs.size else "—",
                f"{100 * np.mean(excess):.1f}" if excess else "—",
                f"{1000 * np.mean([r['seconds'] for r in recs]):.2f}",
            ]
        )
    if markdown:
        lines = ["| " + " | ".join(header) + " |", "|" + "---|" * len(header)]
        lines += ["| " + " | ".join(r) + " |" for r in rows]
    else:
        widths = [max(len(str(c)) for c in col) for col in zip(header, *rows)]
        lines = ["  ".join(str(c).rjust(w) for c, w in zip(r, widths)) for r in [header, *rows]]
    return "\n".join(lines)


def main() -> None:
    parser = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    parser.add_argument("--data", default=DEFAULT_DATA, help="folder of BVH takes (default: ../shared/mocap/bandai)")
    parser.add_argument("--seeds", type=int, default=2, help="seeds per (take, family, ratio)")
    parser.add_argument("--ratios", type=float, nargs="+", default=[0.7, 1.0, 1.3], help="global duration ratios")
    parser.add_argument("--gain", type=float, default=1.25, help="scale of each joint's deviation from its mean")
    parser.add_argument("--noise", type=float, default=0.08, help="smooth noise amplitude (rad)")
    parser.add_argument("--noise-frames", type=float, default=30.0, help="knot spacing of the smooth noise")
    parser.add_argument("--max-frames", type=int, default=400, help="skip takes longer than this")
    parser.add_argument("--components", type=int, default=4, help="eigenpostures of the basis (r)")
    parser.add_argument("--whiten", action="store_true", help="whitened coordinates instead of plain PCA scores")
    parser.add_argument("--only", nargs="*", help="run only these methods (classic DTW always runs)")
    parser.add_argument("--candidate", nargs="*", default=[], metavar="KEY=VALUE",
                        help="also score stylewarp.Velocity(KEY=VALUE, ...), e.g. velocity_sigma=1")
    parser.add_argument("--every", type=int, default=1, metavar="K", help="only every K-th take (a quicker run)")
    parser.add_argument("--markdown", action="store_true", help="print a markdown table")
    args = parser.parse_args()
    files = sorted(glob.glob(os.path.join(args.data, "*.bvh")))
    files = [f for f in files if len(stylewarp.read_bvh(f)) <= args.max_frames][:: args.every]
    if not files:
        raise SystemExit(f"no BVH takes of at most {args.max_frames} frames in {args.data}")
    records = evaluate(
        files,
        range(args.seeds),
        args.ratios,
        args.gain,
        args.noise,
        args.noise_frames,
        only=args.only,
        n_components=args.components,
        whiten=args.whiten,
        candidate=parse_candidate(args.candidate),
    )
    n_pairs = len(records["dtw (classic)"])
    print(
        f"{n_pairs} known-warp pairs from {len(files)} takes; gain {args.gain}, noise {args.noise} rad "
        f"every {args.noise_frames:g} frames; r = {args.components}, "
        f"{'whitened' if args.whiten else 'plain PCA scores'}"
    )
    print(summarize(records, args.markdown))


if __name__ == "__main__":
    main()
