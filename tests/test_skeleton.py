"""Skeleton knowledge: substructure classification of four skeleton families, de Leva body-mass weights."""

from __future__ import annotations

import warnings

import numpy as np
import pytest
from _basis_reference import REFERENCE, read_bvh_rotations
from stylewarp.skeleton import SUBSTRUCTURES, analyse_skeleton, classify_joints, joint_weights, moved_mass

L, R, U, W = "left_hand", "right_hand", "upper_body", "lower_body"

# This data (Bandai Namco), with the groups the module's documented decision gives (arm chain = hand).
BANDAI = {
    "joint_Root": W, "Hips": W, "Spine": U, "Chest": U, "Neck": U, "Head": U,
    "Shoulder_L": L, "UpperArm_L": L, "LowerArm_L": L, "Hand_L": L,
    "Shoulder_R": R, "UpperArm_R": R, "LowerArm_R": R, "Hand_R": R,
    "UpperLeg_L": W, "LowerLeg_L": W, "Foot_L": W, "Toes_L": W,
    "UpperLeg_R": W, "LowerLeg_R": W, "Foot_R": W, "Toes_R": W,
}  # fmt: skip

# CMU / Xia 31-joint skeleton, BVH order, with parents.
CMU = [
    ("Hips", -1, W), ("LHipJoint", 0, W), ("LeftUpLeg", 1, W), ("LeftLeg", 2, W), ("LeftFoot", 3, W),
    ("LeftToeBase", 4, W), ("RHipJoint", 0, W), ("RightUpLeg", 6, W), ("RightLeg", 7, W), ("RightFoot", 8, W),
    ("RightToeBase", 9, W), ("LowerBack", 0, U), ("Spine", 11, U), ("Spine1", 12, U), ("Neck", 13, U),
    ("Neck1", 14, U), ("Head", 15, U), ("LeftShoulder", 13, L), ("LeftArm", 17, L), ("LeftForeArm", 18, L),
    ("LeftHand", 19, L), ("LeftFingerBase", 20, L), ("LeftHandIndex1", 21, L), ("LThumb", 20, L),
    ("RightShoulder", 13, R), ("RightArm", 24, R), ("RightForeArm", 25, R), ("RightHand", 26, R),
    ("RightFingerBase", 27, R), ("RightHandIndex1", 28, R), ("RThumb", 27, R),
]  # fmt: skip

FINGERS = ("Thumb", "Index", "Middle", "Ring", "Pinky")


def mixamo() -> dict[str, str]:
    """The Mixamo rig with its namespace prefix, every finger joint included."""
    names = {"Hips": W, "Spine": U, "Spine1": U, "Spine2": U, "Neck": U, "Head": U, "HeadTop_End": U,
             "LeftEye": U, "RightEye": U}  # fmt: skip
    for side, group in (("Left", L), ("Right", R)):
        names.update(
            {f"{side}Shoulder": group, f"{side}Arm": group, f"{side}ForeArm": group, f"{side}Hand": group}
        )
        names.update({f"{side}Hand{finger}{k}": group for finger in FINGERS for k in range(1, 5)})
        names.update(
            {f"{side}UpLeg": W, f"{side}Leg": W, f"{side}Foot": W, f"{side}ToeBase": W, f"{side}Toe_End": W}
        )
    return {f"mixamorig:{n}": g for n, g in names.items()}


# SMPL-H: the 22 SMPL body joints, then 15 finger joints per hand (the official order and parents).
SMPL_BODY = [
    ("pelvis", -1, W), ("left_hip", 0, W), ("right_hip", 0, W), ("spine1", 0, U), ("left_knee", 1, W),
    ("right_knee", 2, W), ("spine2", 3, U), ("left_ankle", 4, W), ("right_ankle", 5, W), ("spine3", 6, U),
    ("left_foot", 7, W), ("right_foot", 8, W), ("neck", 9, U), ("left_collar", 9, L), ("right_collar", 9, R),
    ("head", 12, U), ("left_shoulder", 13, L), ("right_shoulder", 14, R), ("left_elbow", 16, L),
    ("right_elbow", 17, R), ("left_wrist", 18, L), ("right_wrist", 19, R),
]  # fmt: skip


def smplh() -> list[tuple[str, int, str]]:
    joints = list(SMPL_BODY)
    for side, wrist, group in (("left", 20, L), ("right", 21, R)):
        for finger in ("index", "middle", "pinky", "ring", "thumb"):
            for k in range(1, 4):
                joints.append((f"{side}_{finger}{k}", wrist if k == 1 else len(joints) - 1, group))
    return joints


def no_warnings(func, *args, **kwargs):
    with warnings.catch_warnings():
        warnings.simplefilter("error")
        return func(*args, **kwargs)


def test_this_data_skeleton_from_a_real_take():
    names, parents, _ = read_bvh_rotations(REFERENCE)
    assert sorted(names) == sorted(BANDAI)
    assert no_warnings(classify_joints, names, parents) == [BANDAI[n] for n in names]
    assert no_warnings(classify_joints, names) == [BANDAI[n] for n in names]


def test_cmu_xia_skeleton():
    names, parents, expected = zip(*CMU)
    assert len(names) == 31
    assert no_warnings(classify_joints, names, parents) == list(expected)


def test_mixamo_skeleton():
    rig = mixamo()
    assert no_warnings(classify_joints, list(rig)) == list(rig.values())


def test_smpl_and_smplh_skeletons():
    smpl = SMPL_BODY + [("left_hand", 20, L), ("right_hand", 21, R)]
    for joints in (smpl, smplh()):
        names, parents, expected = zip(*joints)
        assert no_warnings(classify_joints, names, parents) == list(expected)
    assert len(smplh()) == 52
    # SMPL's collar -> shoulder chain: the second shoulder-like joint moves the upper arm.
    names, parents, _ = zip(*smplh())
    segments = dict(zip(names, analyse_skeleton(names, parents).segments))
    assert segments["left_collar"] == "clavicle" and segments["left_shoulder"] == "upper_arm"
    assert segments["left_elbow"] == "forearm" and segments["left_thumb3"] == "hand"


# de Leva 1996 (percent body mass), written out independently of the module.
HEAD, TRUNK, UPPER_ARM, FOREARM, HAND, THIGH, SHANK, FOOT = 6.94, 43.46, 2.71, 1.62, 0.61, 14.16, 4.33, 1.37
ARM, LEG = UPPER_ARM + FOREARM + HAND, THIGH + SHANK + FOOT


def test_moved_mass_of_this_data_is_de_levas_subtree_mass():
    names, parents, _ = read_bvh_rotations(REFERENCE)
    mass = dict(zip(names, moved_mass(analyse_skeleton(names, parents))))
    trunk_share = TRUNK / 4  # joint_Root, Hips, Spine, Chest share the trunk
    expected = {
        "joint_Root": 100.0, "Hips": 100.0 - trunk_share, "Spine": 2 * trunk_share + HEAD + 2 * ARM,
        "Chest": trunk_share + HEAD + 2 * ARM, "Neck": HEAD, "Head": HEAD / 2,
        "Shoulder_L": ARM, "UpperArm_L": ARM, "LowerArm_L": FOREARM + HAND, "Hand_L": HAND,
        "UpperLeg_R": LEG, "LowerLeg_R": SHANK + FOOT, "Foot_R": FOOT, "Toes_R": FOOT / 2,
    }  # fmt: skip
    for name, value in expected.items():
        assert mass[name] == pytest.approx(value, abs=1e-9), name


def test_body_mass_weights_of_this_data():
    names, parents, _ = read_bvh_rotations(REFERENCE)
    weights = dict(zip(names, joint_weights(names, parents)))
    top = max(weights.values())
    assert top == pytest.approx(1.0)
    assert all(weights[n] <= 0.5 * top + 1e-12 for n, g in BANDAI.items() if g == W)
    assert all(weights[n] > 0 for n, g in BANDAI.items() if g in (L, R))
    assert weights["UpperArm_R"] == pytest.approx(1.0)
    assert weights["LowerArm_R"] == pytest.approx((FOREARM + HAND) / ARM)
    assert weights["Hand_L"] == pytest.approx(HAND / ARM)
    spine = TRUNK / 2 + HEAD + 2 * ARM
    assert weights["Spine"] == pytest.approx(1.0)
    assert weights["Neck"] == pytest.approx(HEAD / spine)
    assert weights["joint_Root"] == pytest.approx(0.5)
    assert weights["UpperLeg_L"] == pytest.approx(0.5 * LEG / 100.0)


def test_mass_is_conserved_on_full_skeletons():
    for joints in (CMU, smplh()):
        names, parents, _ = zip(*joints)
        mass = moved_mass(analyse_skeleton(names, parents))
        assert mass[0] == pytest.approx(100.0)
        weights = joint_weights(names, parents)
        groups = np.array(classify_joints(names, parents))
        for group in SUBSTRUCTURES:
            assert weights[groups == group].max() == pytest.approx(1.0 if group != W else 0.5)


def test_fingers_share_the_hand_mass():
    names, parents, _ = zip(*smplh())
    mass = dict(zip(names, moved_mass(analyse_skeleton(names, parents))))
    share = HAND / 16  # wrist + 15 finger joints
    assert mass["left_wrist"] == pytest.approx(HAND)
    assert mass["left_index1"] == pytest.approx(3 * share)
    assert mass["right_thumb3"] == pytest.approx(share)
    assert mass["left_shoulder"] == pytest.approx(ARM)


def test_missing_distal_segment_hands_its_mass_up():
    mass = moved_mass(analyse_skeleton(["Hips", "LeftUpLeg", "LeftLeg"], [-1, 0, 1]))
    assert mass[2] == pytest.approx(SHANK + FOOT)
    assert mass[1] == pytest.approx(LEG)
    assert mass[0] == pytest.approx(TRUNK + HEAD + LEG)


def test_override_moves_a_joint_and_reweights():
    names, parents, _ = read_bvh_rotations(REFERENCE)
    groups = classify_joints(names, parents, groups={"Shoulder_L": U})
    assert groups[names.index("Shoulder_L")] == U
    weights = dict(zip(names, joint_weights(names, parents, groups={"Shoulder_L": U})))
    assert weights["Shoulder_L"] == pytest.approx(ARM / (TRUNK / 2 + HEAD + 2 * ARM))
    assert weights["UpperArm_L"] == pytest.approx(1.0)


def test_unknown_joints_fall_back_to_the_parent_and_warn_once():
    names, parents, _ = read_bvh_rotations(REFERENCE)
    names = names + ["Prop_R", "Gizmo"]
    parents = parents + [names.index("Hand_R"), names.index("Head")]
    with pytest.warns(UserWarning) as caught:
        groups = classify_joints(names, parents)
    assert len(caught) == 1
    message = str(caught[0].message)
    assert "Prop_R" in message and "Gizmo" in message and "groups=" in message
    assert groups[-2:] == [R, U]
    # The fallback joint shares the segment of its parent: the hand's mass is split between Hand_R and Prop_R.
    mass = moved_mass(analyse_skeleton(names, parents, groups={"Prop_R": R, "Gizmo": U}))
    assert mass[names.index("Hand_R")] == pytest.approx(HAND)
    assert mass[names.index("Prop_R")] == pytest.approx(HAND / 2)
    # Overriding every unknown joint silences the warning.
    no_warnings(classify_joints, names, parents, groups={"Prop_R": R, "Gizmo": U})


def test_unsided_arm_joint_warns():
    with pytest.warns(UserWarning, match="no side"):
        groups = classify_joints(["Hips", "Spine", "Hand"], [-1, 0, 1])
    assert groups == [W, U, U]


def test_weight_schemes_and_validation():
    names, parents, _ = read_bvh_rotations(REFERENCE)
    assert np.array_equal(joint_weights(names, parents, weights="uniform"), np.ones(22))
    custom = np.linspace(0.0, 1.0, 22)
    assert np.array_equal(joint_weights(names, parents, weights=custom), custom)
    with pytest.raises(ValueError, match="one weight per joint"):
        joint_weights(names, parents, weights=np.ones(21))
    with pytest.raises(ValueError, match="non-negative"):
        joint_weights(names, parents, weights=-custom)
    with pytest.raises(ValueError, match="finite"):
        joint_weights(names, parents, weights=np.full(22, np.nan))
    with pytest.raises(ValueError, match="all zero"):
        joint_weights(names, parents, weights=np.zeros(22))
    with pytest.raises(ValueError, match="not a scheme"):
        joint_weights(names, parents, weights="mass")
    with pytest.raises(ValueError, match="hierarchy"):
        joint_weights(names, None)
    with pytest.raises(ValueError, match="not in the skeleton"):
        classify_joints(names, parents, groups={"Tail": U})
    with pytest.raises(ValueError, match="unknown substructures"):
        classify_joints(names, parents, groups={"Hips": "torso"})
    with pytest.raises(ValueError, match="duplicate"):
        classify_joints(["Hips", "Hips"])
    with pytest.raises(ValueError, match="before its child"):
        classify_joints(["Hips", "Spine"], [1, -1])
