"""Named body points (knee, wrist, ...) found in a ``Motion``, and the body-size unit.

The joint of each point comes from the rig tables of :mod:`wtsj_core.mocap.rigs` (CMU ASF, the
CMU BVH releases, Unity, Bandai, Mixamo, Character Creator, Unreal) or a user joint map.
"""
from __future__ import annotations

from collections.abc import Mapping

import numpy as np

from .errors import MocapParseError
from .motion import Motion
from .rigs import RigError, resolve_body_points

# The body-size unit: the mean rest length of these eight long limb segments.
LIMB_SEGMENTS = (("lshoulder", "lelbow"), ("lelbow", "lwrist"), ("lhip", "lknee"),
                 ("lknee", "lankle"), ("rshoulder", "relbow"), ("relbow", "rwrist"),
                 ("rhip", "rknee"), ("rknee", "rankle"))


def body_point_indices(motion: Motion, joint_map: Mapping[str, str] | None = None) -> dict[str, int]:
    """Joint index of every body point in ``motion``.

    Parameters
    ----------
    motion : Motion
        A motion of any rig in :data:`wtsj_core.mocap.rigs.RIGS`.
    joint_map : mapping of str to str, optional
        Body point -> joint name, overriding the rigs for those points.

    Returns
    -------
    dict of str to int
        ``BODY_POINTS`` name -> joint index.

    Raises
    ------
    MocapParseError
        If the skeleton has no joint for some body point: the message names the missing points
        and lists the file's joint names.
    """
    try:
        return resolve_body_points(motion.joint_names, joint_map)[1]
    except RigError as exc:
        raise MocapParseError(motion.source or "<motion>", 1, str(exc)) from None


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
