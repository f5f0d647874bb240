"""Skeleton knowledge: which substructure a joint belongs to and how much body mass its rotation moves.

The paper (Heloir et al., "Introducing Weighted PCA") weights joints so that the eigenposture space highlights
arm and hand motion: "both hands, upper body and lower body as four substructures of respective global weights
{1.0, 1.0, 1.0, 0.5}. Inside a substructure, weights are derived from the relative amount of body mass
influenced by each joint." This module turns that sentence into numbers for the skeletons users have (this
data's 22 joints, CMU/Xia, Mixamo, SMPL/SMPL-H/SMPL-X) from joint names, with the joint tree as a fallback.

Decisions (the paper leaves them open):

* **What a "hand" substructure is.** The paper introduces the weighting "to highlight arm and hand motion" and
  then names four substructures, both hands being two of them; the arm is the only place where that highlight
  can live. So a hand substructure is the whole **arm chain**: clavicle/shoulder, upper arm, forearm, wrist
  and every finger joint of that side. The upper body is the spine above the pelvis, the neck and the head;
  the lower body is the pelvis/root (whose rotation is the pelvis segment and, at the root, the global
  orientation) and both legs. (Were the hands only wrist + fingers, a finger-less skeleton such as this
  data's would have one joint per hand and the arms, which carry most of a communicative gesture, would get a
  few percent of the spine's weight.)
* **Body mass a joint moves.** Each joint is assigned the de Leva (1996) segment its own rotation moves
  (:data:`SEGMENT_MASS_PERCENT`); joints that share a segment share its mass equally (the fingers and the
  wrist share the hand's 0.61 %, the toes and the ankle share the foot's, all trunk joints share the trunk's,
  the neck and head joints share the head's, whose de Leva segment includes the neck). Clavicle-like joints
  own no mass (de Leva counts the shoulder girdle in the trunk). The mass a joint moves is the sum of the
  shares of its subtree, itself included; a segment with no joint at all (say a skeleton without feet) adds
  its mass to the nearest present segment of its limb, so the shank still moves the foot.
* **Normalisation inside a substructure: max = 1.** The joint that moves the most mass in a substructure gets
  the substructure's weight, the others a proportional share (sum = 1 would make a joint's weight depend on
  how many joints a skeleton happens to have in that substructure). A joint weight is therefore
  ``SUBSTRUCTURE_WEIGHTS[g] * mass_j / max(mass in g)``; lower-body weights are ≤ 0.5.

Names are matched case-insensitively after dropping any namespace prefix (``mixamorig:``, ``Armature|``);
sides come from ``Left``/``Right``, ``left_``/``right_``, ``_L``/``_R``/``.L``/``.R`` suffixes, ``L_``/``R_``
prefixes and CMU's ``LHipJoint``/``RThumb`` style. A joint whose name says nothing takes its parent's segment,
substructure and side (an unrecognised root becomes the pelvis); a single :func:`warnings.warn` per call names
every such joint. ``groups={joint_name: group}`` overrides the substructure of any joint.
"""

from __future__ import annotations

import re
import warnings
from collections.abc import Mapping, Sequence
from dataclasses import dataclass

import numpy as np

from stylewarp._core import InvalidInputError

__all__ = [
    "SEGMENT_MASS_PERCENT",
    "SUBSTRUCTURES",
    "SUBSTRUCTURE_WEIGHTS",
    "SkeletonAnalysis",
    "analyse_skeleton",
    "check_joint_names",
    "classify_joints",
    "joint_weights",
    "moved_mass",
]

#: The four substructures, in the order used by reports.
SUBSTRUCTURES: tuple[str, ...] = ("left_hand", "right_hand", "upper_body", "lower_body")

#: The paper's global substructure weights.
SUBSTRUCTURE_WEIGHTS: dict[str, float] = {
    "left_hand": 1.0,
    "right_hand": 1.0,
    "upper_body": 1.0,
    "lower_body": 0.5,
}

#: Segment masses in percent of body mass (de Leva 1996, male, Table 4). ``head`` includes the neck; one
#: arm and one leg each; the six limb segments appear twice in a body, so the table sums to 100 %.
SEGMENT_MASS_PERCENT: dict[str, float] = {
    "head": 6.94,
    "trunk": 43.46,
    "upper_arm": 2.71,
    "forearm": 1.62,
    "hand": 0.61,
    "thigh": 14.16,
    "shank": 4.33,
    "foot": 1.37,
    "clavicle": 0.0,
}

# Limb chains, proximal to distal: a segment missing from a skeleton hands its mass to the nearest present
# proximal segment of the same side.
_LIMB_CHAINS: tuple[tuple[str, ...], ...] = (("upper_arm", "forearm", "hand"), ("thigh", "shank", "foot"))
_ARM_SEGMENTS = frozenset({"clavicle", "upper_arm", "forearm", "hand"})

# Ordered keyword rules on the normalised (lower-case, prefix-free) name: the first rule with a matching
# keyword decides. "pelvis" is the trunk segment in the lower body, "spine" the trunk segment in the upper
# body. Sided "hip" joints (SMPL's left_hip, CMU's LHipJoint) are thighs; an unsided "hip"/"hips" is the
# pelvis.
_KEYWORD_RULES: tuple[tuple[str, tuple[str, ...]], ...] = (
    ("hand", ("thumb", "index", "middle", "ring", "pinky", "little", "finger", "carpal", "palm")),
    ("hand", ("hand", "wrist")),
    ("forearm", ("forearm", "lowerarm", "lower_arm", "elbow")),
    ("upper_arm", ("upperarm", "upper_arm", "humerus", "arm")),
    ("clavicle", ("clavicle", "collar", "shoulder", "scapula")),
    ("thigh", ("upleg", "upperleg", "upper_leg", "thigh", "femur")),
    ("shank", ("lowerleg", "lower_leg", "knee", "shin", "calf", "tibia", "leg")),
    ("foot", ("foot", "ankle", "toe", "heel")),
    ("head", ("head", "neck", "jaw", "eye", "skull")),
    ("pelvis", ("pelvis", "hips", "root")),
    (
        "spine",
        ("spine", "chest", "torso", "back", "abdomen", "waist", "belly", "thorax", "lumbar", "thoracic"),
    ),
)

_LEFT_PATTERNS = (
    re.compile(r"left", re.I),
    re.compile(r"(^|[_.\s-])l([_.\s-]|$)", re.I),
    re.compile(r"^L[A-Z][a-z]"),
)
_RIGHT_PATTERNS = (
    re.compile(r"right", re.I),
    re.compile(r"(^|[_.\s-])r([_.\s-]|$)", re.I),
    re.compile(r"^R[A-Z][a-z]"),
)


@dataclass(frozen=True)
class SkeletonAnalysis:
    """What the names (and the tree) say about every joint of a skeleton.

    Attributes:
        joint_names: the joint names, in skeleton order.
        parents: parent index per joint (-1 for a root), or ``None`` when no hierarchy was given.
        groups: substructure per joint, one of :data:`SUBSTRUCTURES`.
        segments: the de Leva segment each joint's rotation moves (a key of :data:`SEGMENT_MASS_PERCENT`).
        sides: ``"left"``, ``"right"`` or ``""`` (central or unknown) per joint.
        unrecognised: names of the joints whose segment came from the tree, not from the name.
    """

    joint_names: tuple[str, ...]
    parents: tuple[int, ...] | None
    groups: tuple[str, ...]
    segments: tuple[str, ...]
    sides: tuple[str, ...]
    unrecognised: tuple[str, ...]


def _strip_namespace(name: str) -> str:
    """Drops a ``namespace:`` or ``Armature|`` prefix (Mixamo, FBX exports)."""
    return re.split(r"[:|]", name)[-1]


def _side_from_name(name: str) -> str:
    base = _strip_namespace(name)
    left = any(p.search(base) for p in _LEFT_PATTERNS)
    right = any(p.search(base) for p in _RIGHT_PATTERNS)
    if left and not right:
        return "left"
    if right and not left:
        return "right"
    return ""


def _kind_from_name(name: str, side: str) -> str | None:
    """The keyword kind of a name (a segment, or "pelvis"/"spine" for the trunk), None if unrecognised."""
    low = _strip_namespace(name).lower()
    if side and re.search(r"hip", low) and not re.search(r"hips", low):
        return "thigh"
    for kind, keywords in _KEYWORD_RULES:
        if any(k in low for k in keywords):
            return kind
    if re.search(r"hip", low):
        return "pelvis"
    return None


def _validate_parents(parents: Sequence[int], n_joints: int) -> tuple[int, ...]:
    parents = tuple(int(p) for p in parents)
    if len(parents) != n_joints:
        raise InvalidInputError(
            f"parents has {len(parents)} entries for {n_joints} joints; give one per joint"
        )
    for j, p in enumerate(parents):
        if p >= j or p < -1:
            raise InvalidInputError(
                f"parents[{j}] = {p}: every parent must come before its child (-1 for a root), as in a BVH "
                "hierarchy; reorder the joints"
            )
    return parents


def analyse_skeleton(
    joint_names: Sequence[str],
    parents: Sequence[int] | None = None,
    groups: Mapping[str, str] | None = None,
) -> SkeletonAnalysis:
    """Classifies every joint into a substructure and a body segment from its name, the tree as a fallback.

    Args:
        joint_names: joint names in skeleton order.
        parents: parent index per joint, -1 for a root, parents before children (BVH order). Optional, but
            without it an unrecognised joint can only be guessed as upper body.
        groups: ``{joint_name: group}`` overrides of the substructure (one of :data:`SUBSTRUCTURES`).

    Returns:
        A :class:`SkeletonAnalysis`. Emits one ``UserWarning`` naming every joint whose name was not
        recognised and saying what it was given.

    Raises:
        InvalidInputError (a ValueError): duplicate or empty names, malformed parents, an override naming an
            unknown joint or an unknown group.

    Example:
        >>> analyse_skeleton(["Hips", "Spine", "LeftArm"], [-1, 0, 1]).groups
        ('lower_body', 'upper_body', 'left_hand')
    """
    names = tuple(str(n) for n in joint_names)
    if not names:
        raise InvalidInputError("joint_names is empty: a skeleton needs at least one joint")
    duplicates = sorted({n for n in names if names.count(n) > 1})
    if duplicates:
        raise InvalidInputError(f"duplicate joint names {duplicates}: every joint needs a unique name")
    tree = None if parents is None else _validate_parents(parents, len(names))
    overrides = dict(groups or {})
    unknown_overrides = sorted(set(overrides) - set(names))
    if unknown_overrides:
        raise InvalidInputError(f"groups names joints that are not in the skeleton: {unknown_overrides}")
    bad_groups = sorted({g for g in overrides.values() if g not in SUBSTRUCTURES})
    if bad_groups:
        raise InvalidInputError(
            f"groups uses unknown substructures {bad_groups}; use one of {list(SUBSTRUCTURES)}"
        )

    sides: list[str] = []
    kinds: list[str] = []
    unrecognised: list[str] = []
    for j, name in enumerate(names):
        parent = -1 if tree is None else tree[j]
        side = _side_from_name(name) or (sides[parent] if parent >= 0 else "")
        kind = _kind_from_name(name, side)
        if kind is None:
            unrecognised.append(name)
            if parent >= 0:
                kind = kinds[parent]
            else:
                kind = "pelvis" if tree is not None else "spine"
        sides.append(side)
        kinds.append(kind)
    # SMPL's collar -> shoulder chain: a clavicle-like joint below another one of its side moves the upper
    # arm.
    if tree is not None:
        for j, kind in enumerate(kinds):
            if kind == "clavicle" and tree[j] >= 0 and kinds[tree[j]] == "clavicle":
                kinds[j] = "upper_arm"

    result_groups: list[str] = []
    unsided_arm: list[str] = []
    for name, kind, side in zip(names, kinds, sides):
        if name in overrides:
            result_groups.append(overrides[name])
        elif kind in _ARM_SEGMENTS:
            if side == "":
                unsided_arm.append(name)
            result_groups.append(f"{side}_hand" if side else "upper_body")
        elif kind == "spine" or kind == "head":
            result_groups.append("upper_body")
        else:
            result_groups.append("lower_body")
    segments = tuple("trunk" if k in ("pelvis", "spine") else k for k in kinds)

    guessed = [n for n in unrecognised if n not in overrides]
    unsided_arm = [n for n in unsided_arm if n not in overrides]
    if guessed or unsided_arm:
        message = []
        if guessed:
            where = "their parent's substructure and body segment" if tree is not None else "the upper body"
            detail = ", ".join(f"{n} -> {result_groups[names.index(n)]}" for n in guessed)
            message.append(
                f"stylewarp could not classify joints {guessed} from their names; gave them {where} "
                f"({detail})"
            )
        if unsided_arm:
            message.append(
                f"arm/hand joints {unsided_arm} have no side (left/right) in their name or ancestors; "
                "put them in the upper body"
            )
        warnings.warn(
            "; ".join(message) + ". Pass groups={joint_name: group} to set them.", UserWarning, stacklevel=2
        )
    return SkeletonAnalysis(names, tree, tuple(result_groups), segments, tuple(sides), tuple(unrecognised))


def classify_joints(
    joint_names: Sequence[str],
    parents: Sequence[int] | None = None,
    groups: Mapping[str, str] | None = None,
) -> list[str]:
    """The substructure of every joint (one of :data:`SUBSTRUCTURES`); see :func:`analyse_skeleton`.

    Example:
        >>> classify_joints(["mixamorig:Hips", "mixamorig:RightHandIndex1", "mixamorig:LeftLeg"])
        ['lower_body', 'right_hand', 'lower_body']
    """
    return list(analyse_skeleton(joint_names, parents, groups).groups)


def moved_mass(analysis: SkeletonAnalysis) -> np.ndarray:
    """Percent of body mass moved by each joint's rotation: the de Leva mass of its subtree (itself included).

    Joints sharing a segment (same segment and side) share its mass equally; a limb segment with no joint
    hands its mass to the nearest present proximal segment of its limb (a limb with no joint at all moves
    nothing, so its mass is not counted). Needs the hierarchy.

    Example:
        >>> a = analyse_skeleton(["Hips", "LeftUpLeg", "LeftLeg"], [-1, 0, 1])
        >>> moved_mass(a).round(2).tolist()
        [70.26, 19.86, 5.7]
    """
    if analysis.parents is None:
        raise InvalidInputError(
            "body-mass weights need the joint hierarchy: pass parents= (or a Motion, which carries it)"
        )
    members: dict[tuple[str, str], list[int]] = {}
    for j, (segment, side) in enumerate(zip(analysis.segments, analysis.sides)):
        key = (segment, "" if segment in ("trunk", "head") else side)
        members.setdefault(key, []).append(j)
    segment_mass = {key: SEGMENT_MASS_PERCENT[key[0]] for key in members}
    for side in {s for (_, s) in members}:
        for chain in _LIMB_CHAINS:
            carried = 0.0
            for segment in reversed(chain):
                key = (segment, side)
                if key in members:
                    segment_mass[key] += carried
                    carried = 0.0
                else:
                    carried += SEGMENT_MASS_PERCENT[segment]
    if ("head", "") not in members and ("trunk", "") in members:
        segment_mass[("trunk", "")] += SEGMENT_MASS_PERCENT["head"]
    mass = np.zeros(len(analysis.joint_names))
    for key, joints in members.items():
        mass[joints] = segment_mass[key] / len(joints)
    # Parents precede children, so one reverse sweep accumulates every subtree.
    for j in range(len(mass) - 1, -1, -1):
        parent = analysis.parents[j]
        if parent >= 0:
            mass[parent] += mass[j]
    return mass


def joint_weights(
    joint_names: Sequence[str],
    parents: Sequence[int] | None = None,
    *,
    groups: Mapping[str, str] | None = None,
    weights: str | Sequence[float] | np.ndarray = "body-mass",
    analysis: SkeletonAnalysis | None = None,
) -> np.ndarray:
    """Per-joint weights of the weighted PCA, shape ``(J,)``.

    Args:
        joint_names: joint names in skeleton order.
        parents: parent index per joint (required for ``"body-mass"``).
        groups: substructure overrides, as in :func:`analyse_skeleton`.
        weights: ``"body-mass"`` (the paper's scheme: substructure weight × moved mass normalised to max 1 in
            the substructure), ``"uniform"`` (every joint 1.0, i.e. plain PCA), or an array of ``J`` finite,
            non-negative weights, not all zero.
        analysis: a precomputed :func:`analyse_skeleton` result for these joints (avoids a second warning).

    Example:
        >>> names = ["Hips", "Spine", "Head", "LeftArm", "LeftForeArm", "LeftUpLeg", "LeftLeg"]
        >>> joint_weights(names, [-1, 0, 1, 1, 3, 0, 5]).round(3).tolist()
        [0.5, 1.0, 0.206, 1.0, 0.451, 0.132, 0.038]
    """
    n_joints = len(joint_names)
    if isinstance(weights, str):
        if weights == "uniform":
            return np.ones(n_joints)
        if weights != "body-mass":
            raise InvalidInputError(
                f"weights={weights!r} is not a scheme: use 'body-mass', 'uniform' "
                f"or an array of {n_joints} weights"
            )
        if analysis is None:
            analysis = analyse_skeleton(joint_names, parents, groups)
        mass = moved_mass(analysis)
        out = np.zeros(n_joints)
        group_array = np.asarray(analysis.groups)
        for group in SUBSTRUCTURES:
            in_group = group_array == group
            if not in_group.any():
                continue
            top = mass[in_group].max()
            # A substructure of massless joints only (e.g. an override holding bare clavicles) weighs
            # uniformly.
            share = mass[in_group] / top if top > 0 else np.ones(int(in_group.sum()))
            out[in_group] = SUBSTRUCTURE_WEIGHTS[group] * share
        return out
    array = np.asarray(weights, dtype=np.float64)
    if array.shape != (n_joints,):
        raise InvalidInputError(
            f"weights has shape {array.shape}; give one weight per joint, shape ({n_joints},)"
        )
    if not np.all(np.isfinite(array)) or np.any(array < 0):
        raise InvalidInputError("weights must be finite and non-negative")
    if not np.any(array > 0):
        raise InvalidInputError("weights are all zero: at least one joint must count")
    return array.copy()


#: Skeletons whose body-mass weights :func:`skeleton_weights` remembers (the most recent ones).
_WEIGHT_CACHE_SIZE = 32
_weight_cache: dict[tuple[tuple[str, ...], tuple[int, ...]], tuple[SkeletonAnalysis, np.ndarray]] = {}


def _warns(analysis: SkeletonAnalysis) -> bool:
    """Whether :func:`analyse_skeleton` warned about this analysis without overrides (an unrecognised joint,
    or an arm joint without a side)."""
    unsided = any(seg in _ARM_SEGMENTS and not side for seg, side in zip(analysis.segments, analysis.sides))
    return bool(analysis.unrecognised) or unsided


def skeleton_weights(
    joint_names: Sequence[str],
    parents: Sequence[int] | None,
    groups: Mapping[str, str] | None = None,
    weights: str | Sequence[float] | np.ndarray = "body-mass",
) -> tuple[SkeletonAnalysis, np.ndarray]:
    """``(analyse_skeleton(joint_names, parents, groups), joint_weights(..., weights=weights))`` — the same
    results, errors and warnings — with the body-mass weights of a skeleton without overrides remembered, so
    that fitting many bases on one skeleton classifies its names once (the weights returned are a new array
    each time). A skeleton whose analysis warns is never remembered: every call warns again."""
    key = None
    if groups is None and parents is not None and isinstance(weights, str) and weights == "body-mass":
        key = (tuple(str(n) for n in joint_names), tuple(int(p) for p in parents))
        hit = _weight_cache.get(key)
        if hit is not None:
            return hit[0], hit[1].copy()
    analysis = analyse_skeleton(joint_names, parents, groups)
    weight = joint_weights(joint_names, parents, groups=groups, weights=weights, analysis=analysis)
    if key is not None and not _warns(analysis):
        if len(_weight_cache) >= _WEIGHT_CACHE_SIZE:
            _weight_cache.clear()
        frozen = weight.copy()
        frozen.setflags(write=False)
        _weight_cache[key] = (analysis, frozen)
    return analysis, weight


#: The most joint names an error message lists of one kind.
_NAMES_SHOWN = 8


def _some_names(names: Sequence[str]) -> str:
    """``the joint 'a'``, ``the joints 'a', 'b'``, or the first :data:`_NAMES_SHOWN` and ``and N more``."""
    shown = ", ".join(repr(n) for n in names[:_NAMES_SHOWN])
    more = f" and {len(names) - _NAMES_SHOWN} more" if len(names) > _NAMES_SHOWN else ""
    return f"the joint{'' if len(names) == 1 else 's'} {shown}{more}"


def check_joint_names(
    names: Sequence[str],
    expected: Sequence[str],
    what: str,
    against: str,
    what_file: str | None = None,
    against_file: str | None = None,
) -> None:
    """Raises ``InvalidInputError`` (a ValueError) unless ``names`` are ``expected`` in the same order.

    The message names both sides, ``what`` and ``against`` (e.g. ``"the other take"`` and
    ``"the reference"``, or ``"the basis"``) with their files when given, then only the differences there
    are: the joints only ``against`` has and those only ``what`` has (at most :data:`_NAMES_SHOWN` of each,
    then how many more), or the first joint out of order, and says how to fix it.
    """
    names, expected = list(names), list(expected)
    if names == expected:
        return
    missing = [n for n in expected if n not in names]
    extra = [n for n in names if n not in expected]
    named_what = f"{what} {what_file}" if what_file else what
    named_against = f"{against} {against_file}" if against_file else against
    if missing or extra:
        differences = []
        if missing:
            differences.append(f"only {against} has {_some_names(missing)}")
        if extra:
            differences.append(f"only {what} has {_some_names(extra)}")
        raise InvalidInputError(
            f"{named_what} has another skeleton than {named_against}: {'; '.join(differences)}; retarget {what} "
            f"to the skeleton of {against} first"
        )
    first = next(k for k, (a, b) in enumerate(zip(names, expected)) if a != b)
    raise InvalidInputError(
        f"{named_what} has the joints of {named_against} in another order (position {first}: {names[first]!r} "
        f"where {against} has {expected[first]!r}); reorder its joints to the order of {against}"
    )
