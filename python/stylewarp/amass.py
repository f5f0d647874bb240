"""AMASS / SMPL-H input: ``.npz`` files with ``poses`` (n, 156) axis-angle, ``trans`` (n, 3) and
``mocap_framerate``.

The 52 joints are SMPL-H's, in its order and kinematic tree: 22 body joints (pelvis ... right_wrist) then 15
left-hand and 15 right-hand finger joints (index, middle, pinky, ring, thumb; 1 = proximal ... 3 = distal).
``trans`` becomes the pelvis's position channels. SMPL has no fixed bone lengths (they follow from the body
shape ``betas`` through the SMPL model, which stylewarp does not ship), so the offsets are zeros: rotations
and the root trajectory are exact, and the skeleton is meant for alignment, not for drawing.
"""

from __future__ import annotations

import os
import zipfile

import numpy as np
from scipy.spatial.transform import Rotation

from stylewarp._core import MalformedFileError
from stylewarp._files import check_input_file
from stylewarp.motion import Motion

SMPLH_BODY_JOINTS = (
    "pelvis", "left_hip", "right_hip", "spine1", "left_knee", "right_knee", "spine2", "left_ankle",
    "right_ankle", "spine3", "left_foot", "right_foot", "neck", "left_collar", "right_collar", "head",
    "left_shoulder", "right_shoulder", "left_elbow", "right_elbow", "left_wrist", "right_wrist",
)
SMPLH_BODY_PARENTS = (-1, 0, 0, 0, 1, 2, 3, 4, 5, 6, 7, 8, 9, 9, 9, 12, 13, 14, 16, 17, 18, 19)
_FINGERS = ("index", "middle", "pinky", "ring", "thumb")


def _smplh_skeleton() -> tuple[tuple[str, ...], tuple[int, ...]]:
    names, parents = list(SMPLH_BODY_JOINTS), list(SMPLH_BODY_PARENTS)
    for side, wrist in (("left", 20), ("right", 21)):
        for finger in _FINGERS:
            for k in (1, 2, 3):
                parents.append(wrist if k == 1 else len(names) - 1)
                names.append(f"{side}_{finger}{k}")
    return tuple(names), tuple(parents)


#: The 52 SMPL-H joint names and parents (body, then left and right fingers).
SMPLH_JOINT_NAMES, SMPLH_PARENTS = _smplh_skeleton()


def read_amass(path: str | os.PathLike) -> Motion:
    """Reads an AMASS SMPL-H ``.npz`` into a 52-joint :class:`Motion` (see the module docs for offsets).

    Raises FileNotFoundError for a missing file and MalformedFileError for missing keys, wrong shapes or
    non-finite values.
    """
    check_input_file(path, "AMASS .npz file")
    try:
        data = np.load(path, allow_pickle=False)
        if not isinstance(data, np.lib.npyio.NpzFile):
            data = None
            raise ValueError("it holds a single array, not the named arrays of an .npz archive")
    except (ValueError, OSError, EOFError, zipfile.BadZipFile) as err:
        if isinstance(err, FileNotFoundError):
            raise
        raise MalformedFileError(f"{os.fspath(path)}: not a readable .npz file ({err})") from None
    with data:
        missing = [key for key in ("poses", "trans") if key not in data.files]
        rate_key = next((k for k in ("mocap_framerate", "mocap_frame_rate") if k in data.files), None)
        if rate_key is None:
            missing.append("mocap_framerate")
        if missing or rate_key is None:
            raise MalformedFileError(f"{os.fspath(path)}: not an AMASS SMPL-H file, missing {missing} "
                             f"(keys present: {sorted(data.files)})")
        try:
            poses, trans, rate = data["poses"], data["trans"], data[rate_key]
        except (ValueError, OSError, EOFError, zipfile.BadZipFile) as err:  # e.g. pickled object arrays
            raise MalformedFileError(f"{os.fspath(path)}: an entry cannot be read ({err})") from None
    for key, values in (("poses", poses), ("trans", trans), (rate_key, rate)):
        if values.dtype.kind not in "biuf":
            raise MalformedFileError(f"{os.fspath(path)}: '{key}' holds {values.dtype} values, not numbers")
    n_joints = len(SMPLH_JOINT_NAMES)
    if poses.ndim != 2 or poses.shape[1] != 3 * n_joints or poses.shape[0] == 0:
        raise MalformedFileError(f"{os.fspath(path)}: 'poses' must have shape (n_frames, {3 * n_joints}) (SMPL-H "
                         f"axis-angle, n_frames >= 1); got {poses.shape}")
    if trans.shape != (poses.shape[0], 3):
        raise MalformedFileError(
            f"{os.fspath(path)}: 'trans' must have shape ({poses.shape[0]}, 3); got {trans.shape}"
        )
    if np.size(rate) != 1 or not np.isfinite(float(rate)) or float(rate) <= 0:
        raise MalformedFileError(f"{os.fspath(path)}: '{rate_key}' must be one positive number; got {rate!r}")
    for key, values in (("poses", poses), ("trans", trans)):
        if not np.all(np.isfinite(values)):
            raise MalformedFileError(f"{os.fspath(path)}: '{key}' contains NaN or inf")
    quaternions = Rotation.from_rotvec(poses.reshape(-1, 3).astype(np.float64)).as_quat()
    return Motion.from_arrays(
        quaternions.reshape(poses.shape[0], n_joints, 4),
        joint_names=SMPLH_JOINT_NAMES,
        parents=SMPLH_PARENTS,
        offsets=np.zeros((n_joints, 3)),
        fps=float(rate),
        positions=trans,
    )
