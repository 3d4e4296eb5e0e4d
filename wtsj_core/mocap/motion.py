"""The ``Motion`` record: 3-D joint positions of one recorded sequence."""
from __future__ import annotations

from dataclasses import dataclass

import numpy as np


@dataclass(frozen=True, eq=False)
class Motion:
    """Joint positions over time, from forward kinematics of an AMC or BVH file.

    Attributes
    ----------
    positions : ndarray, shape (n_frames, n_joints, 3), float64
        Global joint positions (Y up). AMC: meters; BVH: file units times ``length_scale``.
    joint_names : tuple of str
        Name of each joint. For ASF/AMC, joint 0 is ``"root"`` and every other joint is the far
        end of the ASF bone of that name; for BVH, the BVH joint names (end sites as
        ``"<parent>_End"``).
    parents : ndarray, shape (n_joints,), int64
        Index of each joint's parent, -1 for the root.
    frame_rate : float
        Frames per second (120 for CMU).
    rest_positions : ndarray, shape (n_joints, 3)
        Joint positions in the zero pose with the root at the origin (the skeleton's rest pose).
    source : str
        The file the motion was read from ("" if built in memory).
    frame_lines : ndarray, shape (n_frames,), int64, or None
        1-based line in ``source`` where each frame starts, for error messages.
    """

    positions: np.ndarray
    joint_names: tuple[str, ...]
    parents: np.ndarray
    frame_rate: float
    rest_positions: np.ndarray
    source: str = ""
    frame_lines: np.ndarray | None = None

    def __post_init__(self) -> None:
        n_joints = len(self.joint_names)
        if self.positions.ndim != 3 or self.positions.shape[1:] != (n_joints, 3):
            raise ValueError(f"positions must have shape (n_frames, {n_joints}, 3), "
                             f"got {self.positions.shape}")
        if self.parents.shape != (n_joints,) or self.rest_positions.shape != (n_joints, 3):
            raise ValueError("parents and rest_positions must have one entry per joint")
        if self.frame_lines is not None and self.frame_lines.shape != (self.n_frames,):
            raise ValueError("frame_lines must have one entry per frame")

    @property
    def n_frames(self) -> int:
        """Number of frames."""
        return self.positions.shape[0]

    @property
    def n_joints(self) -> int:
        """Number of joints."""
        return self.positions.shape[1]

    def joint_index(self, name: str) -> int:
        """Index of the joint called ``name`` (``KeyError`` if absent).

        Parameters
        ----------
        name : str
            Joint name.

        Returns
        -------
        int
        """
        try:
            return self.joint_names.index(name)
        except ValueError:
            raise KeyError(name) from None

    def frame_line(self, frame: int) -> int:
        """1-based source line where ``frame`` starts (1 if unknown).

        Parameters
        ----------
        frame : int
            0-based frame index.

        Returns
        -------
        int
        """
        return int(self.frame_lines[frame]) if self.frame_lines is not None else 1
