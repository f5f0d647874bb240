"""Benchmark: stylewarp.linearize on 7000 frames x 63 joints against scipy's vectorised Rotation path.

The scipy reference does the same job: each joint's mean by ``Rotation.mean()`` (Markley's chordal mean; it
skips the Karcher refinement, so it does less work than stylewarp), then ``mean.inv() * q`` and
``as_rotvec()`` over all frames and joints in one vectorised call. Run: ``python benches/bench_linearize.py``.
"""


import numpy as np
import stylewarp
from _timing import best_time
from scipy.spatial.transform import Rotation

N_FRAMES, N_JOINTS = 7000, 63


def scipy_linearize(q: np.ndarray) -> tuple[np.ndarray, np.ndarray]:
    """Features and means the scipy way (vectorised over frames and joints; one mean() call per joint)."""
    n, j, _ = q.shape
    means = np.stack([Rotation.from_quat(q[:, k]).mean().as_quat() for k in range(j)])
    mu = Rotation.from_quat(np.broadcast_to(means, (n, j, 4)).reshape(-1, 4))
    features = (mu.inv() * Rotation.from_quat(q.reshape(-1, 4))).as_rotvec().reshape(n, 3 * j)
    return features, means


def main() -> None:
    rng = np.random.default_rng(0)
    centres = Rotation.random(N_JOINTS, random_state=1)
    noise = Rotation.from_rotvec(rng.normal(scale=0.4, size=(N_FRAMES, N_JOINTS, 3)).reshape(-1, 3))
    q = (Rotation.from_quat(np.tile(centres.as_quat(), (N_FRAMES, 1))) * noise).as_quat()
    q = q.reshape(N_FRAMES, N_JOINTS, 4)

    ours, _ = stylewarp.linearize(q)
    theirs, _ = scipy_linearize(q)
    gap = np.abs(ours - theirs).max()
    print(f"max |features - scipy| = {gap:.2e} rad (scipy's mean skips the Karcher refinement)")

    t_ours = best_time(stylewarp.linearize, q)
    t_scipy = best_time(scipy_linearize, q)
    print(f"linearize {N_FRAMES}x{N_JOINTS}: stylewarp {t_ours * 1e3:.1f} ms, scipy {t_scipy * 1e3:.1f} ms, "
          f"speed-up {t_scipy / t_ours:.1f}x")
    features, means = stylewarp.linearize(q)
    t_inv = best_time(stylewarp.delinearize, features, means)
    t_inv_scipy = best_time(
        lambda f, m: (Rotation.from_quat(np.broadcast_to(m, (N_FRAMES, N_JOINTS, 4)).reshape(-1, 4))
                      * Rotation.from_rotvec(f.reshape(-1, 3))).as_quat(),
        features, means,
    )
    print(f"delinearize: stylewarp {t_inv * 1e3:.1f} ms, scipy {t_inv_scipy * 1e3:.1f} ms, "
          f"speed-up {t_inv_scipy / t_inv:.1f}x")


if __name__ == "__main__":
    main()
