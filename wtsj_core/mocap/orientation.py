"""Which world axis is up in a motion, and turning a Z-up motion into the Y-up frame.

The features measure heights along world +Y. Exporters from Blender, 3ds Max and Unreal often
write Z-up files; their joint positions are turned by the proper rotation
``(x, y, z) -> (x, z, -y)`` (-90 degrees about X), which keeps handedness, so left stays left.
"""
from __future__ import annotations

import numpy as np

from .motion import Motion

UP_AXES = ("auto", "y", "z")


def detect_up_axis(positions: np.ndarray, root: int, head: int) -> str:
    """The world axis the body stands along: where the head is above the pelvis.

    Parameters
    ----------
    positions : ndarray, shape (n_frames, n_joints, 3)
        World joint positions.
    root, head : int
        Joint indices of the pelvis and the head.

    Returns
    -------
    {"y", "z"}
        ``"z"`` when the median head-above-pelvis offset is larger along +Z than along +Y.
        The median over all frames keeps a brief fall or handstand from deciding it.
    """
    offset = np.median(positions[:, head] - positions[:, root], axis=0)
    return "z" if offset[2] > offset[1] else "y"


def to_y_up(motion: Motion, up: str, root: int, head: int) -> Motion:
    """The motion with world +Y up.

    Parameters
    ----------
    motion : Motion
        Any motion.
    up : {"auto", "y", "z"}
        The file's up axis, or ``"auto"`` to use :func:`detect_up_axis`.
    root, head : int
        Joint indices of the pelvis and the head (for ``"auto"``).

    Returns
    -------
    Motion
        ``motion`` itself when it is Y-up; otherwise a copy with positions and rest positions
        turned by ``(x, y, z) -> (x, z, -y)``.

    Raises
    ------
    ValueError
        If ``up`` is not one of ``UP_AXES``.
    """
    if up not in UP_AXES:
        raise ValueError(f"up axis must be one of {', '.join(UP_AXES)}, got {up!r}")
    if up == "auto":
        up = detect_up_axis(motion.positions, root, head)
    if up == "y":
        return motion
    turn = np.array([0, 2, 1])
    sign = np.array([1.0, 1.0, -1.0])
    return Motion(positions=motion.positions[..., turn] * sign, joint_names=motion.joint_names,
                  parents=motion.parents, frame_rate=motion.frame_rate,
                  rest_positions=motion.rest_positions[..., turn] * sign, source=motion.source,
                  frame_lines=motion.frame_lines)
