"""Named body points (knee, wrist, ...) found in a ``Motion`` of either joint-naming convention.

ASF/AMC joints are bone *ends* (joint ``lfemur`` is the knee); BVH joints are bone *starts*
(``LeftLeg`` is the knee). Both name the same 15 anatomical points used by the features.
"""
from __future__ import annotations

import numpy as np

from .errors import MocapParseError
from .motion import Motion

# point -> joint names that sit at it: (CMU ASF bone whose far end it is, CMU BVH joint)
BODY_POINTS: dict[str, tuple[str, ...]] = {
    "root": ("root", "Hips"),
    "lhip": ("lhipjoint", "LeftUpLeg"),
    "rhip": ("rhipjoint", "RightUpLeg"),
    "lknee": ("lfemur", "LeftLeg"),
    "rknee": ("rfemur", "RightLeg"),
    "lankle": ("ltibia", "LeftFoot"),
    "rankle": ("rtibia", "RightFoot"),
    "neck": ("thorax", "Neck"),
    "head": ("upperneck", "Head"),
    "lshoulder": ("lclavicle", "LeftArm"),
    "rshoulder": ("rclavicle", "RightArm"),
    "lelbow": ("lhumerus", "LeftForeArm"),
    "relbow": ("rhumerus", "RightForeArm"),
    "lwrist": ("lradius", "LeftHand"),
    "rwrist": ("rradius", "RightHand"),
}

# The body-size unit: the mean rest length of these eight long limb segments.
LIMB_SEGMENTS = (("lshoulder", "lelbow"), ("lelbow", "lwrist"), ("lhip", "lknee"),
                 ("lknee", "lankle"), ("rshoulder", "relbow"), ("relbow", "rwrist"),
                 ("rhip", "rknee"), ("rknee", "rankle"))


def body_point_indices(motion: Motion) -> dict[str, int]:
    """Joint index of every body point in ``motion``.

    Parameters
    ----------
    motion : Motion
        A motion with ASF or CMU-BVH joint names.

    Returns
    -------
    dict of str to int
        ``BODY_POINTS`` key -> joint index.

    Raises
    ------
    MocapParseError
        If the skeleton has no joint for some body point.
    """
    names = {name: index for index, name in enumerate(motion.joint_names)}
    indices = {}
    for point, candidates in BODY_POINTS.items():
        found = [names[c] for c in candidates if c in names]
        if not found:
            raise MocapParseError(motion.source or "<motion>", 1,
                                  f"skeleton has no joint for body point {point!r} "
                                  f"(looked for {', '.join(candidates)})")
        indices[point] = found[0]
    return indices


def body_unit(motion: Motion, indices: dict[str, int] | None = None) -> float:
    """The body-size unit: mean rest length of the upper/lower arm and leg segments.

    Parameters
    ----------
    motion : Motion
        The motion; only its skeleton (``rest_positions``) is used.
    indices : dict of str to int, optional
        Result of :func:`body_point_indices`, if already computed.

    Returns
    -------
    float
        In the units of ``motion.positions``; every distance feature is a multiple of it.

    Raises
    ------
    MocapParseError
        If the unit is zero or not finite (degenerate skeleton).
    """
    indices = indices or body_point_indices(motion)
    rest = motion.rest_positions
    lengths = [np.linalg.norm(rest[indices[a]] - rest[indices[b]]) for a, b in LIMB_SEGMENTS]
    unit = float(np.mean(lengths))
    if not np.isfinite(unit) or unit <= 0.0:
        raise MocapParseError(motion.source or "<motion>", 1,
                              f"degenerate skeleton: limb length unit is {unit}")
    return unit
