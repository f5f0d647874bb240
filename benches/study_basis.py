"""Study: how many eigenpostures does a reference take need, and how well do other styles' takes fit its
space?

On the Bandai takes in ../shared/mocap/bandai (or a folder given as the first argument):

* bye (15 styles, one take each), reference bye_normal_001;
* wave-right-hand (7 styles x 2 takes), reference wave-right-hand_normal_001.

Prints the reference's cumulative explained variance for r = 1..10 (body-mass weights), and for r = 0 (every
joint at the reference's mean rotation: the baseline), 2, 4 and 8 the reconstruction error (degrees, mean over
joints and frames) of the reference, of the second normal take and of every other style's take, with the share
of each take's weighted feature energy the r eigenpostures capture.

Run: ``python benches/study_basis.py [DATA_DIR]``.
"""

from __future__ import annotations

import sys
from pathlib import Path

import numpy as np

import stylewarp
from stylewarp import EigenpostureBasis

DEFAULT_DATA = Path(__file__).resolve().parents[2] / "shared" / "mocap" / "bandai"
RANKS = (0, 2, 4, 8)


def load(path: Path):
    """A take as a Motion."""
    return stylewarp.read_bvh(path)


def captured_share(basis: EigenpostureBasis, motion) -> float:
    """Share of a take's weighted feature energy (about the reference's means) inside the r-dim subspace."""
    weighted = basis.weighted_features(motion)
    inside = weighted @ basis.components_.T
    return float(np.sum(inside**2) / np.sum(weighted**2))


def mean_error(basis: EigenpostureBasis, motion, r: int) -> np.ndarray:
    """Per-joint reconstruction error in degrees; r = 0 rebuilds every joint at the reference's mean."""
    if r > 0:
        return basis.reconstruction_error(motion)
    rebuilt = np.broadcast_to(basis.means_, motion.quaternions.shape)
    dots = np.abs(np.sum(np.asarray(motion.quaternions) * rebuilt, axis=-1))
    return np.degrees(2.0 * np.arccos(np.clip(dots, 0.0, 1.0))).mean(axis=0)


def study(data: Path, gesture: str, reference_name: str) -> None:
    """Prints the variance and reconstruction table of one gesture."""
    files = sorted(data.glob(f"dataset-*_{gesture}_*.bvh"))
    reference_path = next(f for f in files if f.stem.endswith(reference_name))
    reference = load(reference_path)
    others = [(f.stem.split(f"_{gesture}_")[1], load(f)) for f in files if f != reference_path]
    full = EigenpostureBasis.fit(reference, n_components=1)
    share = np.cumsum(full.explained_variance_ratio_)
    n_frames = reference.quaternions.shape[0]
    print(f"\n## {gesture}: reference {reference_path.stem} ({n_frames} frames), {len(others)} other takes")
    print("cumulative explained variance of the reference (body-mass weights):")
    print("  r      " + " ".join(f"{r:>6d}" for r in range(1, 11)))
    print("  share  " + " ".join(f"{s:6.3f}" for s in share[:10]))
    r95, r99 = (int(np.searchsorted(share, level) + 1) for level in (0.95, 0.99))
    print(f"  r for 95 %: {r95}, for 99 %: {r99}")
    print("reconstruction error, degrees (mean over joints and frames); captured = share of the take's")
    print("weighted feature energy inside the r eigenpostures (mean over the other styles' takes)")
    print("weighted = mean error weighted by the joint weights (the joints the space cares about)")
    columns = ("r", "ref err", "normal_002", "others mean", "min", "max", "weighted", "captured")
    print("  " + " ".join(f"{c:>{w}}" for c, w in zip(columns, (2, 8, 10, 11, 6, 6, 8, 8))))
    styled = [(s, m) for s, m in others if not s.startswith("normal")]
    for r in RANKS:
        basis = EigenpostureBasis.fit(reference, n_components=max(r, 1))
        own = float(mean_error(basis, reference, r).mean())
        second = [float(mean_error(basis, m, r).mean()) for s, m in others if s == "normal_002"]
        per_joint = np.array([mean_error(basis, m, r) for _, m in styled])
        errors = per_joint.mean(axis=1)
        weighted = float(np.mean(per_joint @ basis.joint_weights_) / basis.joint_weights_.sum())
        captured = np.mean([captured_share(basis, m) for _, m in styled]) if r > 0 else 0.0
        second_text = f"{second[0]:10.2f}" if second else f"{'-':>10}"
        print(
            f"  {r:>2} {own:8.2f} {second_text} {errors.mean():11.2f} {errors.min():6.2f} "
            f"{errors.max():6.2f} {weighted:8.2f} {captured:8.3f}"
        )
    basis = EigenpostureBasis.fit(reference, n_components=4)
    style_errors = [(s, float(basis.reconstruction_error(m).mean())) for s, m in styled]
    worst = sorted(style_errors, key=lambda item: -item[1])[:3]
    per_joint = np.mean([basis.reconstruction_error(m) for _, m in styled], axis=0)
    top = np.argsort(per_joint)[::-1][:4]
    print("  worst styles at r=4: " + ", ".join(f"{s} {e:.1f}" for s, e in worst))
    names = ", ".join(f"{reference.joint_names[j]} {per_joint[j]:.1f}" for j in top)
    print(f"  joints with the largest error at r=4 (mean over styles): {names}")


def main() -> None:
    """Runs the study on both gestures."""
    data = Path(sys.argv[1]) if len(sys.argv) > 1 else DEFAULT_DATA
    study(data, "bye", "normal_001")
    study(data, "wave-right-hand", "normal_001")


if __name__ == "__main__":
    main()
