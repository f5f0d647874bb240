"""Independent references for the basis tests: real takes loaded with a minimal BVH reader and scipy
rotations, and the DESIGN.md linearization (Markley mean + Karcher iterations, rotation-vector features)
in scipy."""

from __future__ import annotations

from pathlib import Path

import numpy as np
from scipy.spatial.transform import Rotation

DATA = Path(__file__).parent / "data" / "bandai"
REFERENCE = DATA / "dataset-2_wave-right-hand_normal_001.bvh"
SAME_STYLE = DATA / "dataset-2_wave-right-hand_normal_002.bvh"
OTHER_STYLE = DATA / "dataset-2_wave-right-hand_exhausted_001.bvh"
OTHER_GESTURE = DATA / "dataset-1_bye_normal_001.bvh"


def read_bvh_rotations(path: Path) -> tuple[list[str], list[int], np.ndarray]:
    """Joint names, parents and (n, J, 4) scalar-last local rotations of a BVH whose joints all carry
    ``Xposition Yposition Zposition Zrotation Xrotation Yrotation`` (this data's layout)."""
    lines = path.read_text().splitlines()
    names: list[str] = []
    parents: list[int] = []
    stack: list[int] = []
    pending: int | None = None
    motion_at = 0
    for i, line in enumerate(lines):
        tokens = line.split()
        if not tokens:
            continue
        if tokens[0] in ("ROOT", "JOINT"):
            names.append(tokens[1])
            parents.append(stack[-1] if stack else -1)
            pending = len(names) - 1
        elif tokens[0] == "End":
            pending = -2
        elif tokens[0] == "CHANNELS":
            assert tokens[2:] == [
                "Xposition",
                "Yposition",
                "Zposition",
                "Zrotation",
                "Xrotation",
                "Yrotation",
            ]
        elif tokens[0] == "{":
            stack.append(pending if pending is not None else -2)
        elif tokens[0] == "}":
            stack.pop()
        elif tokens[0] == "MOTION":
            motion_at = i
            break
    rows = [np.array(line.split(), dtype=np.float64) for line in lines[motion_at + 3 :] if line.strip()]
    values = np.stack(rows).reshape(len(rows), len(names), 6)
    euler = values[:, :, 3:6].reshape(-1, 3)
    quats = Rotation.from_euler("ZXY", euler, degrees=True).as_quat().reshape(len(rows), len(names), 4)
    return names, parents, quats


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
