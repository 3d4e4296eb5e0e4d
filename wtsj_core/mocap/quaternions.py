"""Unit quaternions for blending joint rotations, and Euler angles back from rotation matrices.

Quaternions are ``(w, x, y, z)`` arrays with a last axis of 4; ``q`` and ``-q`` are the same
rotation, and every function returns the one with ``w >= 0``. Matrices act on column vectors,
as in :mod:`wtsj_core.mocap.rotations`.
"""
from __future__ import annotations

import numpy as np

from .rotations import euler_rotations

_AXIS_INDEX = {"x": 0, "y": 1, "z": 2}
_GIMBAL = 1.0 - 1e-12


def _canonical(q: np.ndarray) -> np.ndarray:
    q = q / np.linalg.norm(q, axis=-1, keepdims=True)
    return np.where(q[..., :1] < 0, -q, q)


def quaternions_from_matrices(matrices) -> np.ndarray:
    """Unit quaternions of rotation matrices.

    Parameters
    ----------
    matrices : array_like, shape (..., 3, 3)
        Rotation matrices.

    Returns
    -------
    ndarray, shape (..., 4)
        ``(w, x, y, z)`` with ``w >= 0``.
    """
    m = np.asarray(matrices, dtype=np.float64)
    # Shepperd's method: take the square root of the largest of four diagonal combinations, so
    # the division below is never by a number near zero.
    diagonal = np.stack([m[..., 0, 0] + m[..., 1, 1] + m[..., 2, 2],
                         m[..., 0, 0] - m[..., 1, 1] - m[..., 2, 2],
                         -m[..., 0, 0] + m[..., 1, 1] - m[..., 2, 2],
                         -m[..., 0, 0] - m[..., 1, 1] + m[..., 2, 2]], axis=-1)
    pick = np.argmax(diagonal, axis=-1)
    root = np.sqrt(np.maximum(1.0 + np.take_along_axis(diagonal, pick[..., None], -1)[..., 0], 0.0))
    s = 0.5 / root
    zx, xy, yz = m[..., 0, 2] - m[..., 2, 0], m[..., 1, 0] - m[..., 0, 1], m[..., 2, 1] - m[..., 1, 2]
    xy_sum, xz_sum, yz_sum = m[..., 0, 1] + m[..., 1, 0], m[..., 0, 2] + m[..., 2, 0], m[..., 1, 2] + m[..., 2, 1]
    candidates = np.stack([
        np.stack([0.5 * root, yz * s, zx * s, xy * s], axis=-1),
        np.stack([yz * s, 0.5 * root, xy_sum * s, xz_sum * s], axis=-1),
        np.stack([zx * s, xy_sum * s, 0.5 * root, yz_sum * s], axis=-1),
        np.stack([xy * s, xz_sum * s, yz_sum * s, 0.5 * root], axis=-1),
    ], axis=-2)
    return _canonical(np.take_along_axis(candidates, pick[..., None, None], -2)[..., 0, :])


def matrices_from_quaternions(quaternions) -> np.ndarray:
    """Rotation matrices of quaternions (normalized first).

    Parameters
    ----------
    quaternions : array_like, shape (..., 4)
        ``(w, x, y, z)``, not necessarily unit.

    Returns
    -------
    ndarray, shape (..., 3, 3)
    """
    q = np.asarray(quaternions, dtype=np.float64)
    w, x, y, z = np.moveaxis(q / np.linalg.norm(q, axis=-1, keepdims=True), -1, 0)
    return np.stack([
        np.stack([1 - 2 * (y * y + z * z), 2 * (x * y - w * z), 2 * (x * z + w * y)], axis=-1),
        np.stack([2 * (x * y + w * z), 1 - 2 * (x * x + z * z), 2 * (y * z - w * x)], axis=-1),
        np.stack([2 * (x * z - w * y), 2 * (y * z + w * x), 1 - 2 * (x * x + y * y)], axis=-1),
    ], axis=-2)


def slerp(q0, q1, t) -> np.ndarray:
    """Spherical linear interpolation along the shorter arc.

    Parameters
    ----------
    q0, q1 : array_like, shape (..., 4)
        Unit quaternions (broadcast against each other).
    t : float or array_like
        Weights (broadcast against ``q0[..., 0]``): 0 gives ``q0``, 1 gives ``q1``.

    Returns
    -------
    ndarray, shape (..., 4)
        Unit quaternions with ``w >= 0``; the rotation angle from ``q0`` grows linearly in ``t``.
    """
    q0, q1 = np.broadcast_arrays(np.asarray(q0, dtype=np.float64), np.asarray(q1, dtype=np.float64))
    t = np.asarray(t, dtype=np.float64)[..., None]
    dot = np.sum(q0 * q1, axis=-1, keepdims=True)
    q1 = np.where(dot < 0, -q1, q1)
    dot = np.clip(np.abs(dot), -1.0, 1.0)
    angle = np.arccos(dot)
    small = angle < 1e-9
    sin = np.where(small, 1.0, np.sin(angle))
    w0 = np.where(small, 1.0 - t, np.sin((1.0 - t) * angle) / sin)
    w1 = np.where(small, t, np.sin(t * angle) / sin)
    return _canonical(w0 * q0 + w1 * q1)


def euler_angles(matrices, axes: str) -> np.ndarray:
    """Angles that rebuild rotation matrices with :func:`euler_rotations` (its inverse).

    Parameters
    ----------
    matrices : array_like, shape (n, 3, 3)
        Rotation matrices.
    axes : str
        Three distinct axis letters, the first applied first (``"xyz"``: ``Rz @ Ry @ Rx``).

    Returns
    -------
    ndarray, shape (n, 3)
        Radians; the middle angle in ``[-pi/2, pi/2]``, the others in ``(-pi, pi]``. At gimbal
        lock (middle angle ``±pi/2``) the first angle is 0 and the last carries the rotation.

    Raises
    ------
    ValueError
        If ``axes`` is not three distinct letters of ``"xyz"``.
    """
    letters = axes.lower()
    if len(letters) != 3 or sorted(letters) != ["x", "y", "z"]:
        raise ValueError(f"Euler axes must be three distinct letters of xyz, got {axes!r}")
    i, j, k = (_AXIS_INDEX[a] for a in letters)
    sign = 1.0 if (j - i) % 3 == 1 else -1.0  # +1 for cyclic orders (xyz, yzx, zxy)
    m = np.asarray(matrices, dtype=np.float64).reshape(-1, 3, 3)
    sin_b = np.clip(-sign * m[:, k, i], -1.0, 1.0)
    b = np.arctan2(sin_b, np.hypot(m[:, k, j], m[:, k, k]))  # accurate near +-pi/2, unlike arcsin
    a = np.arctan2(sign * m[:, k, j], m[:, k, k])
    c = np.arctan2(sign * m[:, j, i], m[:, i, i])
    locked = np.abs(sin_b) >= _GIMBAL
    if locked.any():
        # R = Rk(c) Rj(+-pi/2) Ri(a) only fixes c - a (or c + a): take a = 0.
        a[locked] = 0.0
        c[locked] = np.arctan2(-sign * m[locked, i, j], m[locked, j, j])
    return np.stack([a, b, c], axis=1)


def rotations_about(axis: int, angles) -> np.ndarray:
    """Rotation matrices about one world axis.

    Parameters
    ----------
    axis : {0, 1, 2}
        The axis index (x, y, z).
    angles : array_like, shape (n,)
        Radians, right-hand rule.

    Returns
    -------
    ndarray, shape (n, 3, 3)
    """
    return euler_rotations(np.asarray(angles, dtype=np.float64).reshape(-1, 1), "xyz"[axis])
