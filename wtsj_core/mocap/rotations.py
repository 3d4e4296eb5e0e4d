"""Batched rotation matrices from Euler angles (one 3 x 3 matrix per frame)."""
from __future__ import annotations

import numpy as np

_AXIS_INDEX = {"x": 0, "y": 1, "z": 2}


def axis_rotations(angles: np.ndarray, axis: str) -> np.ndarray:
    """Rotation matrices about one coordinate axis.

    Parameters
    ----------
    angles : ndarray, shape (n,)
        Angles in radians (right-hand rule, counter-clockwise looking down the axis).
    axis : {"x", "y", "z"}
        The axis (case-insensitive).

    Returns
    -------
    ndarray, shape (n, 3, 3)
        ``R[k] @ v`` rotates the column vector ``v`` by ``angles[k]``.
    """
    a = _AXIS_INDEX[axis.lower()]
    b, c = (a + 1) % 3, (a + 2) % 3  # cyclic successors: (y, z) for x, (z, x) for y, (x, y) for z
    cos, sin = np.cos(angles), np.sin(angles)
    rotations = np.zeros((len(angles), 3, 3))
    rotations[:, a, a] = 1.0
    rotations[:, b, b] = cos
    rotations[:, c, c] = cos
    rotations[:, b, c] = -sin
    rotations[:, c, b] = sin
    return rotations


def euler_rotations(angles: np.ndarray, axes: str) -> np.ndarray:
    """Compose per-axis rotations, the first listed axis applied first.

    ``euler_rotations(a, "xyz")`` is ``Rz(a[:, 2]) @ Ry(a[:, 1]) @ Rx(a[:, 0])``: the Acclaim
    ASF/AMC reading of ``axis XYZ`` and ``dof rx ry rz``. (BVH lists its channels the other way
    round: ``Zrotation Yrotation Xrotation`` is the same matrix, so pass reversed columns and axes.)

    Parameters
    ----------
    angles : ndarray, shape (n, k)
        Angles in radians, column ``j`` about ``axes[j]``.
    axes : str
        ``k`` axis letters from ``"xyz"`` (case-insensitive).

    Returns
    -------
    ndarray, shape (n, 3, 3)
    """
    angles = np.asarray(angles, dtype=np.float64)
    if angles.ndim != 2 or angles.shape[1] != len(axes):
        raise ValueError(f"angles must have shape (n, {len(axes)}), got {angles.shape}")
    result = np.broadcast_to(np.eye(3), (angles.shape[0], 3, 3)).copy()
    for column, axis in enumerate(axes):
        result = axis_rotations(angles[:, column], axis) @ result
    return result
