"""Forward kinematics of the ASF/AMC (Acclaim, CMU) convention, vectorized over frames.

For a bone ``b`` with parent ``p``, local axes ``C_b`` (from the ASF ``axis``) and AMC rotation
``M_b`` (from its dof values)::

    L_b = L_p @ C_b @ M_b @ C_b.T               (global rotation of the bone)
    end_b = end_p + L_b @ (direction_b * length_b * meters_per_unit)

with ``L_root = C_root @ M_root @ C_root.T`` and ``end_root`` the root translation. Rotations are
orthonormal, so every bone keeps its ASF length in every frame.
"""
from __future__ import annotations

import numpy as np

from .rotations import euler_rotations
from .skeleton import Skeleton


def _radians(values: np.ndarray, angle_unit: str) -> np.ndarray:
    return np.deg2rad(values) if angle_unit == "deg" else np.asarray(values, dtype=np.float64)


def axis_frame(angles: np.ndarray, order: str, angle_unit: str) -> np.ndarray:
    """The constant 3 x 3 matrix ``C`` of an ASF ``axis``/``orientation`` entry.

    Parameters
    ----------
    angles : ndarray, shape (3,)
        The entry's angles.
    order : str
        Their axis order, e.g. ``"XYZ"``.
    angle_unit : {"deg", "rad"}
        The skeleton's angle unit.

    Returns
    -------
    ndarray, shape (3, 3)
    """
    return euler_rotations(_radians(angles, angle_unit)[None, :], order.lower())[0]


def rest_positions(skeleton: Skeleton) -> np.ndarray:
    """Joint positions of the zero pose (all AMC values 0) with the root at the origin.

    Parameters
    ----------
    skeleton : Skeleton
        Parsed ASF skeleton.

    Returns
    -------
    ndarray, shape (n_joints, 3)
        In meters; joint order as ``skeleton.joint_names``.
    """
    scale = skeleton.meters_per_unit
    positions = np.zeros((len(skeleton.bones) + 1, 3))
    for k, bone in enumerate(skeleton.bones):
        positions[k + 1] = positions[skeleton.parents[k + 1]] + bone.direction * bone.length * scale
    return positions


def forward_kinematics(skeleton: Skeleton, channels: dict[str, np.ndarray],
                       angle_unit: str | None = None) -> np.ndarray:
    """Global joint positions for every frame.

    Parameters
    ----------
    skeleton : Skeleton
        Parsed ASF skeleton.
    channels : dict of str to ndarray
        ``"root"`` -> shape (n_frames, len(skeleton.root.order)) and, for every bone with dof,
        its name -> shape (n_frames, len(bone.dof)); values in ASF order, angles in
        ``angle_unit``, translations in ASF length units.
    angle_unit : {"deg", "rad"}, optional
        Unit of the angles in ``channels``; defaults to the skeleton's.

    Returns
    -------
    ndarray, shape (n_frames, n_joints, 3)
        In meters; joint order as ``skeleton.joint_names``.
    """
    return _solve(skeleton, channels, angle_unit, keep_rotations=False)[0]


def forward_kinematics_with_rotations(skeleton: Skeleton, channels: dict[str, np.ndarray],
                                      angle_unit: str | None = None
                                      ) -> tuple[np.ndarray, np.ndarray]:
    """Joint positions and the global rotation ``L`` of every bone, for every frame.

    Parameters
    ----------
    skeleton, channels, angle_unit
        As for :func:`forward_kinematics`.

    Returns
    -------
    positions : ndarray, shape (n_frames, n_joints, 3)
        As :func:`forward_kinematics`.
    rotations : ndarray, shape (n_frames, n_joints, 3, 3)
        ``rotations[:, 0]`` is ``L_root``, ``rotations[:, k + 1]`` is ``L`` of ``bones[k]``.
    """
    positions, rotations = _solve(skeleton, channels, angle_unit, keep_rotations=True)
    return positions, np.stack([rotations[j] for j in range(positions.shape[1])], axis=1)


def _solve(skeleton: Skeleton, channels: dict[str, np.ndarray], angle_unit: str | None,
           keep_rotations: bool) -> tuple[np.ndarray, dict[int, np.ndarray]]:
    angle_unit = angle_unit or skeleton.units.angle
    scale = skeleton.meters_per_unit
    root = skeleton.root
    root_values = np.asarray(channels["root"], dtype=np.float64)
    n_frames = root_values.shape[0]
    has_children = set(skeleton.parents.tolist())

    positions = np.empty((n_frames, len(skeleton.bones) + 1, 3))
    positions[:, 0] = root.position * scale
    rotation_columns, rotation_axes = [], ""
    for column, channel in enumerate(root.order):
        if channel.startswith("T"):
            positions[:, 0, "XYZ".index(channel[1])] = root_values[:, column] * scale
        else:
            rotation_columns.append(column)
            rotation_axes += channel[1].lower()
    frame = axis_frame(root.orientation, root.axis, skeleton.units.angle)
    motion = euler_rotations(_radians(root_values[:, rotation_columns], angle_unit), rotation_axes)
    global_rotations = {0: frame @ motion @ frame.T}

    for k, bone in enumerate(skeleton.bones):
        joint, parent = k + 1, int(skeleton.parents[k + 1])
        rotation = global_rotations[parent]
        if bone.dof:
            frame = axis_frame(bone.axis, bone.axis_order, skeleton.units.angle)
            local = euler_rotations(_radians(channels[bone.name], angle_unit),
                                    "".join(d[1] for d in bone.dof))
            rotation = rotation @ (frame @ local @ frame.T)
        if keep_rotations or joint in has_children:
            global_rotations[joint] = rotation
        offset = bone.direction * (bone.length * scale)
        positions[:, joint] = positions[:, parent] + rotation @ offset
    return positions, global_rotations
