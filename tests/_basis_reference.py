"""Independent references for the basis tests: the real takes used, and the specified linearization
(Markley mean + Karcher iterations, rotation-vector features) and rotation angles in scipy."""

from __future__ import annotations

from pathlib import Path

import numpy as np
from scipy.spatial.transform import Rotation

DATA = Path(__file__).parent / "data" / "bandai"
REFERENCE = DATA / "dataset-2_wave-right-hand_normal_001.bvh"
SAME_STYLE = DATA / "dataset-2_wave-right-hand_normal_002.bvh"
OTHER_STYLE = DATA / "dataset-2_wave-right-hand_exhausted_001.bvh"
OTHER_GESTURE = DATA.parent / "dataset-1_bye_normal_001.bvh"  # shared with test_motion_io.py


def karcher_means(quats: np.ndarray, tol: float = 1e-12, max_iter: int = 100) -> list[Rotation]:
    """Per joint: scipy's Markley mean, then Karcher iterations mu <- mu exp(mean log(mu^-1 q))."""
    means = []
    for j in range(quats.shape[1]):
        rotations = Rotation.from_quat(quats[:, j])
        mu = rotations.mean()
        for _ in range(max_iter):
            step = (mu.inv() * rotations).as_rotvec().mean(axis=0)
            mu = mu * Rotation.from_rotvec(step)
            if np.linalg.norm(step) < tol:
                break
        means.append(mu)
    return means


def reference_features(quats: np.ndarray, means: list[Rotation]) -> np.ndarray:
    """(n, 3J) joint-major rotation vectors of mean_j^-1 q."""
    return np.concatenate(
        [(means[j].inv() * Rotation.from_quat(quats[:, j])).as_rotvec() for j in range(quats.shape[1])],
        axis=1,
    )


def rotation_angle_deg(a: np.ndarray, b: np.ndarray) -> np.ndarray:
    """Angle in degrees between two stacks of quaternions (..., 4), through scipy."""
    ra = Rotation.from_quat(a.reshape(-1, 4))
    rb = Rotation.from_quat(b.reshape(-1, 4))
    return np.degrees((ra.inv() * rb).magnitude()).reshape(a.shape[:-1])
