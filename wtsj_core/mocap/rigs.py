"""Joint-naming conventions of common mocap rigs, and resolving a skeleton's body points.

A *rig* maps each of the 15 body points the features use to the joint that sits at it. Joint
names are compared after :func:`normalize_joint_name` (case, separators and namespaces
ignored), and a joint also matches when its normalized name merely *ends* with the rig's name,
so prefixes such as ``CC_Base_``, ``Bip01`` or ``Character1_`` need no rig of their own.

Rigs are tried in ``RIGS`` order; the first whose every point resolves wins. The order matters
where conventions reuse a name for different places: the ASF ``lowerneck`` is above the neck
base, and the cgspeed ``LeftShoulder`` is the shoulder where MotionBuilder's (and Mixamo's,
behind its ``mixamorig:`` namespace) is the clavicle.
"""
from __future__ import annotations

import functools
import re
from collections.abc import Mapping, Sequence

BODY_POINTS: tuple[str, ...] = (
    "root", "lhip", "rhip", "lknee", "rknee", "lankle", "rankle", "neck", "head",
    "lshoulder", "rshoulder", "lelbow", "relbow", "lwrist", "rwrist")


def _sided(root, neck, head, hip, knee, ankle, shoulder, elbow, wrist) -> dict[str, str]:
    """A rig from its root, neck, head and sided names (``{s}``: l, ``{S}``: L, ``{side}``: Left)."""
    rig = {"root": root, "neck": neck, "head": head}
    for side, word in (("l", "Left"), ("r", "Right")):
        for point, pattern in (("hip", hip), ("knee", knee), ("ankle", ankle),
                               ("shoulder", shoulder), ("elbow", elbow), ("wrist", wrist)):
            rig[side + point] = pattern.format(s=side, S=side.upper(), side=word)
    return rig


# rig -> body point -> joint name. ASF joints are bone ends (``lfemur`` ends at the knee);
# BVH joints are bone starts (``LeftLeg`` starts at the knee).
RIGS: dict[str, dict[str, str]] = {
    "cmu-asf": _sided("root", "thorax", "upperneck", "{s}hipjoint", "{s}femur", "{s}tibia",
                      "{s}clavicle", "{s}humerus", "{s}radius"),
    "motionbuilder": _sided("Hips", "Neck", "Head", "{side}UpLeg", "{side}Leg", "{side}Foot",
                            "{side}Arm", "{side}ForeArm", "{side}Hand"),
    "cmu-cgspeed": _sided("Hips", "lowerneck", "Head", "{side}Hip", "{side}Knee", "{side}Ankle",
                          "{side}Shoulder", "{side}Elbow", "{side}Wrist"),
    "unity-bandai": _sided("Hips", "Neck", "Head", "UpperLeg_{S}", "LowerLeg_{S}", "Foot_{S}",
                           "UpperArm_{S}", "LowerArm_{S}", "Hand_{S}"),
    "unity-humanoid": _sided("Hips", "Neck", "Head", "{side}UpperLeg", "{side}LowerLeg",
                             "{side}Foot", "{side}UpperArm", "{side}LowerArm", "{side}Hand"),
    "character-creator": _sided("CC_Base_Hip", "CC_Base_NeckTwist01", "CC_Base_Head",
                                "CC_Base_{S}_Thigh", "CC_Base_{S}_Calf", "CC_Base_{S}_Foot",
                                "CC_Base_{S}_Upperarm", "CC_Base_{S}_Forearm", "CC_Base_{S}_Hand"),
    "unreal": _sided("pelvis", "neck_01", "head", "thigh_{s}", "calf_{s}", "foot_{s}",
                     "upperarm_{s}", "lowerarm_{s}", "hand_{s}"),
}


class RigError(ValueError):
    """No rig resolves every body point; the message names the missing ones."""


def normalize_joint_name(name: str) -> str:
    """A joint name compared case-, separator- and namespace-insensitively.

    Parameters
    ----------
    name : str
        E.g. ``"mixamorig:LeftUpLeg"``, ``"CC_Base_L_Thigh"``, ``"thigh_l"``.

    Returns
    -------
    str
        Lower case, the part after the last ``:`` or ``|``, letters and digits only
        (``"leftupleg"``, ``"ccbaselthigh"``, ``"thighl"``).
    """
    return re.sub(r"[^0-9a-z]", "", re.split(r"[:|]", name.lower())[-1])


def _find(wanted: str, normalized: Sequence[str]) -> int | None:
    """Index of the joint called ``wanted``: exact match, else the shortest suffix match."""
    key = normalize_joint_name(wanted)
    if not key:
        return None
    exact = [k for k, name in enumerate(normalized) if name == key]
    if exact:
        return exact[0]
    suffix = [k for k, name in enumerate(normalized) if name.endswith(key)]
    return min(suffix, key=lambda k: (len(normalized[k]), k)) if suffix else None


def resolve_body_points(joint_names: Sequence[str],
                        joint_map: Mapping[str, str] | None = None) -> tuple[str, dict[str, int]]:
    """Find the joint of every body point.

    A library's files mostly share a few skeletons, so the answer is kept per joint-name list
    and joint map (the rig tables are constants).

    Parameters
    ----------
    joint_names : sequence of str
        The skeleton's joint names, in joint-index order.
    joint_map : mapping of str to str, optional
        Body point -> joint name, overriding the rigs for those points (the config's
        ``[skeleton.joints]`` or ``--joint-map``).

    Returns
    -------
    rig : str
        The rig that resolved (``"custom"`` if ``joint_map`` alone names every point).
    indices : dict of str to int
        Body point -> joint index.

    Raises
    ------
    RigError
        If no rig resolves every point: the message names the missing points of the closest
        rig and lists the joint names the skeleton has.
    """
    rig, indices = _resolved(tuple(joint_names), tuple(sorted(dict(joint_map or {}).items())))
    return rig, dict(indices)


@functools.lru_cache(maxsize=1024)
def _resolved(joint_names: tuple[str, ...], joint_map: tuple[tuple[str, str], ...]) -> tuple[str, dict[str, int]]:
    # resolve_body_points, memoized; a RigError is raised (and not kept) every time.
    joint_map = dict(joint_map)
    unknown = sorted(set(joint_map) - set(BODY_POINTS))
    if unknown:
        raise RigError(f"joint map names unknown body points {', '.join(unknown)} "
                       f"(known: {', '.join(BODY_POINTS)})")
    normalized = [normalize_joint_name(name) for name in joint_names]
    candidates = [("custom", joint_map)] if set(joint_map) == set(BODY_POINTS) else []
    candidates += [(rig, {**names, **joint_map}) for rig, names in RIGS.items()]
    best = None
    for rig, names in candidates:
        found = {point: _find(names[point], normalized) for point in BODY_POINTS}
        missing = [point for point, index in found.items() if index is None]
        if not missing:
            return rig, found
        if best is None or len(missing) < len(best[2]):
            best = (rig, names, missing)
    rig, names, missing = best
    wanted = ", ".join(f"{point} ({names[point]})" for point in missing)
    raise RigError(f"skeleton has no joint for body points {wanted}; closest rig {rig!r}. "
                   f"Joints in the file: {', '.join(joint_names)}. Name them in "
                   "[skeleton.joints] or --joint-map")
