"""A motion as its file stores it: per-joint channel values, for editing and writing back.

:class:`Motion` holds joint positions, which is what the features need. Splicing clips needs
the channels themselves (root translation, joint rotations as Euler angles), so that the result
is a file of the source's own rig. A :class:`ChannelMotion` pairs those values with the rig
that reads them (:class:`wtsj_core.mocap.bvh.BvhRig` or :class:`wtsj_core.mocap.amc.AmcRig`),
which computes positions and writes the file.
"""
from __future__ import annotations

import io
from dataclasses import dataclass
from os import PathLike
from typing import Protocol

import numpy as np

from .motion import Motion
from .quaternions import euler_angles
from .rotations import euler_rotations


@dataclass(frozen=True, eq=False)
class JointChannels:
    """Where one joint's channels are in a frame's values, and how they make its rotation.

    Attributes
    ----------
    name : str
        The joint (BVH joint or ASF bone, ``"root"`` for the ASF root).
    position : tuple of int
        Value columns of its x, y, z translation, ``-1`` where the file has no such channel.
    rotation : tuple of int
        Value columns of its rotation angles in the order they are applied (first applied
        first), so the joint's rotation is ``frame @ euler_rotations(angles, axes) @ frame.T``.
    axes : str
        The axis letter of each ``rotation`` column (``"xyz"``: ``Rz @ Ry @ Rx``).
    frame : ndarray, shape (3, 3)
        The joint's fixed axis frame (ASF ``axis``); the identity for BVH.
    """

    name: str
    position: tuple[int, int, int]
    rotation: tuple[int, ...]
    axes: str
    frame: np.ndarray

    def rotations(self, values: np.ndarray) -> np.ndarray:
        """The joint's channel rotation ``euler_rotations(angles, axes)`` in every frame.

        Parameters
        ----------
        values : ndarray, shape (n_frames, n_columns)
            Frame values, angles in degrees.

        Returns
        -------
        ndarray, shape (n_frames, 3, 3)
        """
        return euler_rotations(np.deg2rad(values[:, list(self.rotation)]), self.axes)

    def set_rotations(self, values: np.ndarray, matrices: np.ndarray, reference: np.ndarray) -> None:
        """Write rotations into ``values`` as this joint's angles, each within 180 degrees of ``reference``'s.

        Either angle is the same rotation; the one nearest the reference frame's keeps curves
        continuous for animation tools. The inverse of :meth:`rotations`.

        Parameters
        ----------
        values : ndarray, shape (n_frames, n_columns)
            Frame values, changed in place.
        matrices : ndarray, shape (n_frames, 3, 3)
            The joint's new channel rotations (three rotation channels).
        reference : ndarray, shape (n_frames, n_columns)
            Values whose angles the written ones stay near (e.g. the frames before the change).

        Returns
        -------
        None
        """
        columns = list(self.rotation)
        angles = np.rad2deg(euler_angles(matrices, self.axes))
        near = reference[:, columns]
        values[:, columns] = near + wrap_degrees(angles - near)


def wrap_degrees(angles) -> np.ndarray:
    """Angles in degrees brought into ``[-180, 180)``: the short way round.

    Parameters
    ----------
    angles : array_like
        Degrees.

    Returns
    -------
    ndarray
    """
    return (np.asarray(angles, dtype=np.float64) + 180.0) % 360.0 - 180.0


class Rig(Protocol):
    """What a channel layout needs from its file format (BVH hierarchy or ASF skeleton)."""

    format: str          # "bvh" or "amc"
    suffix: str          # ".bvh" or ".amc"
    length_scale: float  # units of Motion.positions per file length unit

    def signature(self) -> tuple:
        """Joint names, parents and channels: equal signatures take each other's values."""

    def channel_joints(self) -> tuple[JointChannels, ...]:
        """The joints with channels, in value-column order."""

    def global_frames(self, values: np.ndarray) -> tuple[np.ndarray, np.ndarray]:
        """World positions ``(n, J, 3)`` and rotations ``(n, J, 3, 3)`` of every joint."""

    def motion(self, values: np.ndarray, frame_rate: float, source: str) -> Motion:
        """Joint positions of ``values`` by forward kinematics."""

    def write(self, path: str | PathLike[str], values: np.ndarray, frame_rate: float) -> None:
        """Write ``values`` as a file of this rig."""


@dataclass(frozen=True, eq=False)
class ChannelMotion:
    """Channel values of a recording and the rig that gives them meaning.

    Attributes
    ----------
    rig : Rig
        The hierarchy or skeleton.
    values : ndarray, shape (n_frames, n_columns), float64
        One row per frame in the file's column order; angles in degrees, lengths in file units.
    frame_rate : float
        Frames per second.
    source : str
        The file read ("" if built in memory).
    """

    rig: Rig
    values: np.ndarray
    frame_rate: float
    source: str = ""

    @property
    def n_frames(self) -> int:
        """Number of frames."""
        return self.values.shape[0]

    @property
    def joints(self) -> tuple[JointChannels, ...]:
        """The joints with channels (:meth:`Rig.channel_joints`)."""
        return self.rig.channel_joints()

    def with_values(self, values: np.ndarray, source: str = "") -> "ChannelMotion":
        """The same rig and rate with other frame values.

        Parameters
        ----------
        values : ndarray, shape (n, n_columns)
            New frame values.
        source : str, optional
            Where they come from.

        Returns
        -------
        ChannelMotion
        """
        values = np.asarray(values, dtype=np.float64)
        if values.ndim != 2 or values.shape[1] != self.values.shape[1]:
            raise ValueError(f"values must have shape (n, {self.values.shape[1]}), got {values.shape}")
        return ChannelMotion(self.rig, values, self.frame_rate, source)

    def positions(self) -> Motion:
        """Joint positions by the rig's forward kinematics.

        Returns
        -------
        Motion
            As the file's reader returns it (``read_bvh`` / ``read_amc``).
        """
        return self.rig.motion(self.values, self.frame_rate, self.source)

    def write(self, path: str | PathLike[str]) -> None:
        """Write the motion as a file of its rig (BVH, or AMC for its ASF).

        Parameters
        ----------
        path : str or path-like
            The file to write.

        Returns
        -------
        None
        """
        self.rig.write(path, self.values, self.frame_rate)


def format_values(values: np.ndarray) -> list[str]:
    """One text line per frame: the values with 6 decimals, separated by spaces.

    Parameters
    ----------
    values : ndarray, shape (n, k)
        Frame values.

    Returns
    -------
    list of str
    """
    rounded = np.round(np.asarray(values, dtype=np.float64), 6) + 0.0  # + 0.0: no "-0.000000"
    text = io.StringIO()
    np.savetxt(text, rounded.reshape(len(rounded), -1), fmt="%.6f", delimiter=" ")
    return text.getvalue().splitlines()
