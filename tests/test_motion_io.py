"""Motion, BVH reading/writing and AMASS input, checked against scipy's conversion of the files' numbers."""

from pathlib import Path

import numpy as np
import pytest
from scipy.spatial.transform import Rotation

import stylewarp
from stylewarp import Motion

DATA = Path(__file__).parent / "data"
REAL_FILES = sorted(DATA.glob("*.bvh"))

SYNTHETIC = (
    "HIERARCHY\r\n"
    "ROOT\tpelvis\r\n{\r\n"
    "\tOFFSET 1 2 3\r\n"
    "\tCHANNELS 6 Xposition Yposition Zposition Zrotation Yrotation Xrotation\r\n"
    "   JOINT  spine\r\n  {\r\n"
    "\t\tOFFSET 0 10 0\r\n"
    "\t\tCHANNELS 3 Xrotation Yrotation Zrotation\r\n"
    "\t\tJOINT head {\r\n"
    "\t\t\tOFFSET 0 5 0\r\n"
    "\t\t\tCHANNELS 4 Yposition Yrotation Zrotation Xrotation\r\n"
    "\t\t\tEnd Site\r\n\t\t\t{\r\n\t\t\t\tOFFSET 0 2 0\r\n\t\t\t}\r\n"
    "\t\t}\r\n"
    "\t}\r\n"
    "\tJOINT leg\r\n\t{\r\n\t\tOFFSET 1 -8 0\r\n\t\tCHANNELS 3 Zrotation Xrotation Yrotation\r\n"
    "\t\tEnd Site\r\n\t\t{\r\n\t\t\tOFFSET 0 -9 0\r\n\t\t}\r\n\t}\r\n"
    "}\r\n"
    "MOTION\r\n"
    "Frames:\t3\r\n"
    "Frame Time:  0.04\r\n"
    "0.5 2 3\t10 20 30   1 2 3  5.5 40 -50 60  -170 80 10\r\n"
    "0.6 2.1 3 -10 -20 -30 4 5 6  5.0 0 0 0  0 0 0\r\n"
    "\t0.7 2.2 3 179 -89 1 7 8 9  4.5 1 2 3  90 45 -45   \r\n"
    "\r\n"
)
# Per joint: (order, rotation column indices, position columns {axis: column}).
SYNTHETIC_LAYOUT = [("ZYX", [3, 4, 5], {0: 0, 1: 1, 2: 2}), ("XYZ", [6, 7, 8], {}),
                    ("YZX", [10, 11, 12], {1: 9}), ("ZXY", [13, 14, 15], {})]


def parse_numbers_independently(path):
    """Channel layout and MOTION numbers of a BVH file, parsed naively line by line (test reference)."""
    lines = Path(path).read_text().splitlines()
    channels = [line.split()[2:] for line in lines if line.split()[:1] == ["CHANNELS"]]
    start = next(i for i, line in enumerate(lines) if line.strip() == "MOTION") + 3
    numbers = np.array([[float(x) for x in line.split()] for line in lines[start:] if line.strip()])
    return channels, numbers


def same_rotations(a, b):
    """Largest angle (rad) between two quaternion arrays, sign-blind."""
    relative = Rotation.from_quat(a.reshape(-1, 4)).inv() * Rotation.from_quat(b.reshape(-1, 4))
    return relative.magnitude().max()


@pytest.mark.parametrize("path", REAL_FILES, ids=lambda p: p.name)
def test_real_files_match_scipy_conversion_of_their_own_angles(path):
    motion = stylewarp.read_bvh(path)
    channels, numbers = parse_numbers_independently(path)
    assert len(motion) == numbers.shape[0] and motion.n_joints == len(channels) == 22
    column = 0
    for j, names in enumerate(channels):
        rot_cols = [column + k for k, c in enumerate(names) if c.endswith("rotation")]
        order = "".join(names[k - column][0] for k in rot_cols)
        expected = Rotation.from_euler(order, numbers[:, rot_cols], degrees=True).as_quat()
        assert same_rotations(motion.quaternions[:, j], expected) < 1e-12
        for k, c in enumerate(names):
            if c.endswith("position"):
                axis = "XYZ".index(c[0])
                np.testing.assert_array_equal(motion.positions[:, j, axis], numbers[:, column + k])
        column += len(names)
    assert motion.joint_names[:3] == ["joint_Root", "Hips", "Spine"]
    assert motion.parents[0] == -1 and motion.parents[1] == 0
    offset_lines = [line.split()[1:] for line in Path(path).read_text().splitlines() if "OFFSET" in line]
    np.testing.assert_array_equal(motion.offsets[:2], np.array(offset_lines[:2], dtype=float))
    assert motion.frame_time == pytest.approx(0.0333333) and len(motion.end_sites) == 5


@pytest.mark.parametrize("path", REAL_FILES[:1], ids=lambda p: p.name)
def test_write_read_round_trip(path, tmp_path):
    motion = stylewarp.read_bvh(path)
    stylewarp.write_bvh(motion, tmp_path / "out.bvh")
    back = stylewarp.read_bvh(tmp_path / "out.bvh")
    assert same_rotations(back.quaternions, motion.quaternions) < 1e-6
    np.testing.assert_allclose(back.positions, motion.positions, atol=1e-6)
    np.testing.assert_allclose(back.offsets, motion.offsets, atol=1e-9)
    assert back.joint_names == motion.joint_names and back.channels == motion.channels
    np.testing.assert_array_equal(back.parents, motion.parents)
    assert back.frame_time == pytest.approx(motion.frame_time, abs=1e-12)
    assert [p for p, _ in back.end_sites] == [p for p, _ in motion.end_sites]


def test_synthetic_file_with_tabs_crlf_mixed_orders_and_partial_positions(tmp_path):
    path = tmp_path / "odd.bvh"
    path.write_bytes(SYNTHETIC.encode())
    motion = stylewarp.read_bvh(path)
    assert motion.joint_names == ["pelvis", "spine", "head", "leg"]
    np.testing.assert_array_equal(motion.parents, [-1, 0, 1, 0])
    assert [motion.rotation_order(j) for j in range(4)] == ["ZYX", "XYZ", "YZX", "ZXY"]
    assert motion.frame_time == 0.04 and motion.fps == pytest.approx(25.0)
    numbers = np.array([[float(x) for x in line.split()] for line in SYNTHETIC.split("\r\n")[-5:-2]])
    for j, (order, rot_cols, pos_cols) in enumerate(SYNTHETIC_LAYOUT):
        expected = Rotation.from_euler(order, numbers[:, rot_cols], degrees=True).as_quat()
        assert same_rotations(motion.quaternions[:, j], expected) < 1e-12
        for axis in range(3):
            want = numbers[:, pos_cols[axis]] if axis in pos_cols else motion.offsets[j, axis]
            np.testing.assert_array_equal(motion.positions[:, j, axis], want)
    np.testing.assert_array_equal(motion.root_positions, numbers[:, :3])
    assert [(p, list(o)) for p, o in motion.end_sites] == [(2, [0, 2, 0]), (3, [0, -9, 0])]
    stylewarp.write_bvh(motion, tmp_path / "again.bvh")
    back = stylewarp.read_bvh(tmp_path / "again.bvh")
    assert same_rotations(back.quaternions, motion.quaternions) < 1e-6
    np.testing.assert_allclose(back.positions, motion.positions, atol=1e-9)
    assert back.channels == motion.channels


def header_and_data(frames_line="Frames: 2", data=("0 0 0 1 2 3", "0 0 0 4 5 6")):
    return "\n".join(["HIERARCHY", "ROOT a", "{", "OFFSET 0 0 0",
                      "CHANNELS 6 Xposition Yposition Zposition Zrotation Xrotation Yrotation",
                      "End Site", "{", "OFFSET 0 1 0", "}", "}", "MOTION", frames_line, "Frame Time: 0.1",
                      *data]) + "\n"


MALFORMED = {
    "truncated data": (header_and_data(data=("0 0 0 1 2 3", "0 0 0 4 5")), r"line 15: 5 values where"),
    "fewer frames than announced": (header_and_data(data=("0 0 0 1 2 3",)), r"announces 2 frames but only 1"),
    "more frames than announced": (header_and_data(data=("0 0 0 1 2 3",) * 3), r"line 16: .*announces 2"),
    "non-numeric value": (header_and_data(data=("0 0 0 1 2 3", "0 0 0 4 five 6")), r"line 15: value 5"),
    "nan value": (header_and_data(data=("0 0 0 1 2 nan", "0 0 0 4 5 6")), r"line 14: value 6 .*not finite"),
    "bad frame count": (header_and_data(frames_line="Frames: two"), r"line 12: 'Frames:' needs"),
    "unbalanced open": (header_and_data().replace("}\n}\n", "}\n"), r"line 10: unbalanced braces: 'a'"),
    "unbalanced close": (header_and_data().replace("}\n}\n", "}\n}\n}\n"), r"line 11: unbalanced braces"),
    "no motion": ("\n".join(header_and_data().split("\n")[:10]) + "\n", r"no MOTION section"),
    "empty file": ("", r"empty file"),
    "blank file": ("  \n\n", r"empty file"),
    "unknown channel": (header_and_data().replace("Yrotation", "Wrotation"), r"line 5: unknown channel"),
    "channel count": (header_and_data().replace("CHANNELS 6", "CHANNELS 5"), r"line 5: CHANNELS announces 5"),
    "bad offset": (header_and_data().replace("OFFSET 0 0 0", "OFFSET 0 x 0"), r"line 4: OFFSET"),
    "not a bvh": ("hello\n", r"line 1: a BVH file starts with HIERARCHY"),
    "unknown keyword": (header_and_data().replace("End Site", "Banana"), r"line 6: unknown keyword"),
}


@pytest.mark.parametrize("case", sorted(MALFORMED))
def test_malformed_files_name_the_line_and_problem(case, tmp_path):
    text, pattern = MALFORMED[case]
    path = tmp_path / "bad.bvh"
    path.write_text(text)
    with pytest.raises(stylewarp.MalformedFileError, match=pattern) as info:
        stylewarp.read_bvh(path)
    assert isinstance(info.value, ValueError) and str(path) in str(info.value)


def test_well_formed_minimal_file_reads(tmp_path):
    path = tmp_path / "ok.bvh"
    path.write_text(header_and_data())
    motion = stylewarp.read_bvh(path)
    expected = Rotation.from_euler("ZXY", [[1, 2, 3], [4, 5, 6]], degrees=True).as_quat()
    assert same_rotations(motion.quaternions[:, 0], expected) < 1e-12


def test_missing_file():
    with pytest.raises(FileNotFoundError):
        stylewarp.read_bvh("/nonexistent/take.bvh")


def test_slicing_and_immutability():
    motion = stylewarp.read_bvh(REAL_FILES[0])
    part = motion[10:50]
    assert isinstance(part, Motion) and len(part) == 40
    np.testing.assert_array_equal(part.quaternions, motion.quaternions[10:50])
    np.testing.assert_array_equal(part.positions, motion.positions[10:50])
    every_other = motion[::2]
    assert every_other.frame_time == pytest.approx(2 * motion.frame_time)
    with pytest.raises(ValueError):
        motion.quaternions[0, 0, 0] = 1.0
    with pytest.raises(ValueError, match="no frames"):
        motion[500:600]
    with pytest.raises(stylewarp.InvalidInputError):
        motion[3]
    assert "111 frames" in repr(motion) and "22 joints" in repr(motion)


def test_from_arrays_and_with_quaternions(tmp_path):
    rng = np.random.default_rng(0)
    q = Rotation.random(5 * 3, random_state=1).as_quat().reshape(5, 3, 4)
    trans = rng.normal(size=(5, 3))
    motion = Motion.from_arrays(q, joint_names=["r", "a", "b"], parents=[-1, 0, 1], fps=50.0, positions=trans)
    assert len(motion) == 5 and motion.fps == 50.0 and motion.joint_names == ["r", "a", "b"]
    np.testing.assert_array_equal(motion.root_positions, trans)
    stylewarp.write_bvh(motion, tmp_path / "arrays.bvh")
    back = stylewarp.read_bvh(tmp_path / "arrays.bvh")
    assert same_rotations(back.quaternions, q) < 1e-6
    np.testing.assert_allclose(back.root_positions, trans, atol=1e-8)
    longer = motion.with_quaternions(np.concatenate([q, q]), positions=np.concatenate([trans, trans]))
    assert len(longer) == 10 and longer.channels == motion.channels
    with pytest.raises(ValueError, match="pass positions"):
        motion.with_quaternions(np.concatenate([q, q]))
    assert same_rotations(motion.with_quaternions(-q).quaternions, q) < 1e-12


@pytest.mark.parametrize(
    "kwargs, pattern",
    [
        ({"quaternions": np.ones((4, 2, 3))}, "shape"),
        ({"quaternions": np.full((4, 2, 4), 0.7)}, r"frame 0, joint 0 has norm 1\.4"),
        ({"joint_names": ["a"]}, "1 joint names for 2 joints"),
        ({"parents": [0, -1]}, "parents"),
        ({"parents": [-1, 1]}, "parents"),
        ({"offsets": np.zeros((3, 3))}, "offsets"),
        ({"positions": np.zeros((4, 2))}, "positions"),
        ({"fps": 0.0}, "fps"),
        ({"joint_names": ["a", "a"]}, "unique"),
    ],
)
def test_from_arrays_validation(kwargs, pattern):
    args = {"quaternions": np.tile([0.0, 0.0, 0.0, 1.0], (4, 2, 1))} | kwargs
    with pytest.raises(ValueError, match=pattern):
        Motion.from_arrays(**args)


def test_nan_quaternion_rejected():
    q = np.tile([0.0, 0.0, 0.0, 1.0], (4, 2, 1))
    q[2, 1, 0] = np.nan
    with pytest.raises(ValueError, match="frame 2, joint 1"):
        Motion.from_arrays(q)


def write_amass(path, n=6, **override):
    rng = np.random.default_rng(3)
    data = {"poses": rng.normal(scale=0.3, size=(n, 156)), "trans": rng.normal(size=(n, 3)),
            "mocap_framerate": np.array(120.0), "betas": np.zeros(16)} | override
    data = {k: v for k, v in data.items() if v is not None}
    np.savez(path, **data)
    return data


def test_read_amass(tmp_path):
    data = write_amass(tmp_path / "take.npz")
    motion = stylewarp.read_amass(tmp_path / "take.npz")
    assert motion.n_joints == 52 and len(motion) == 6 and motion.fps == 120.0
    names = motion.joint_names
    assert names[:4] == ["pelvis", "left_hip", "right_hip", "spine1"] and names[-1] == "right_thumb3"
    parents = motion.parents
    assert parents[names.index("left_index1")] == names.index("left_wrist")
    assert parents[names.index("right_thumb3")] == names.index("right_thumb2")
    assert parents[names.index("head")] == names.index("neck")
    expected = Rotation.from_rotvec(data["poses"].reshape(-1, 3)).as_quat().reshape(6, 52, 4)
    assert same_rotations(motion.quaternions, expected) < 1e-12
    np.testing.assert_array_equal(motion.root_positions, data["trans"])


@pytest.mark.parametrize(
    "override, pattern",
    [({"poses": None}, "missing"), ({"mocap_framerate": None}, "missing"),
     ({"poses": np.zeros((6, 165))}, "156"), ({"trans": np.zeros((5, 3))}, "trans"),
     ({"mocap_framerate": np.array(-1.0)}, "positive")],
)
def test_bad_amass_files(tmp_path, override, pattern):
    write_amass(tmp_path / "bad.npz", **override)
    with pytest.raises(ValueError, match=pattern):
        stylewarp.read_amass(tmp_path / "bad.npz")


def chain_file(n_joints: int, name_suffix: str = "", frames: int = 3) -> str:
    """A chain of `n_joints` joints (ZXY rotations, the root with positions), angles from a fixed generator."""
    lines = ["HIERARCHY"]
    for j in range(n_joints):
        lines += [("ROOT" if j == 0 else "JOINT") + f" joint_{j}{name_suffix}", "{", f"OFFSET {j} 1 0"]
        lines.append("CHANNELS 6 Xposition Yposition Zposition Zrotation Xrotation Yrotation" if j == 0
                     else "CHANNELS 3 Zrotation Xrotation Yrotation")
    lines += ["End Site", "{", "OFFSET 0 1 0", "}"] + ["}"] * n_joints
    values = np.random.default_rng(n_joints).uniform(-180, 180, size=(frames, 3 + 3 * n_joints))
    lines += ["MOTION", f"Frames: {frames}", "Frame Time: 0.05"]
    lines += [" ".join(repr(float(v)) for v in row) for row in values]
    return "\n".join(lines) + "\n"


@pytest.mark.parametrize("n_joints", [3, 3000])
@pytest.mark.parametrize("encoding", ["utf-8", "latin-1"])
def test_headers_longer_than_the_first_decoded_head_read_like_the_text(n_joints, encoding, tmp_path):
    # 3000 joints make a ~100 kB header: the reader decodes the file's head in growing pieces until the
    # MOTION data start; "é" is one byte in Latin-1 (not UTF-8, so the file is read as Latin-1).
    text = chain_file(n_joints, name_suffix="_é")
    path = tmp_path / "chain.bvh"
    path.write_bytes(text.encode(encoding))
    motion = stylewarp.read_bvh(path)
    assert len(text.encode(encoding)) > (1 << 16) or n_joints == 3
    assert motion.joint_names[-1] == f"joint_{n_joints - 1}_é"
    lines = text.splitlines()
    numbers = np.array([[float(x) for x in line.split()] for line in lines[lines.index("MOTION") + 3:]])
    for j in (0, n_joints // 2, n_joints - 1):
        expected = Rotation.from_euler("ZXY", numbers[:, 3 + 3 * j:6 + 3 * j], degrees=True).as_quat()
        assert same_rotations(motion.quaternions[:, j], expected) < 1e-12
    np.testing.assert_array_equal(motion.root_positions, numbers[:, :3])
    # The same as parsing the decoded text, bit for bit, and as a Motion that checks and normalises them.
    again = stylewarp.bvh.parse_bvh(path.read_bytes().decode(encoding))
    np.testing.assert_array_equal(again.quaternions, motion.quaternions)
    checked = Motion(motion.joint_names, motion.parents, motion.offsets, np.array(motion.quaternions),
                     motion.positions, motion.channels, motion.end_sites, motion.frame_time)
    np.testing.assert_array_equal(checked.quaternions, motion.quaternions)


def test_a_long_header_cut_short_names_the_missing_part(tmp_path):
    text = chain_file(3000)
    path = tmp_path / "cut.bvh"
    path.write_text(text[: text.index("MOTION")])
    with pytest.raises(stylewarp.MalformedFileError, match="no MOTION section"):
        stylewarp.read_bvh(path)
    path.write_text(text[: text.index("Frame Time")])
    with pytest.raises(stylewarp.MalformedFileError, match="no 'Frame Time:' line"):
        stylewarp.read_bvh(path)
