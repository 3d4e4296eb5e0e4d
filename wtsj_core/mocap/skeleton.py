"""The ``Skeleton`` read from an ASF file: units, root, bones and their hierarchy."""
from __future__ import annotations

from dataclasses import dataclass, field

import numpy as np

# CMU convention: ASF/AMC lengths are in units of (1 / units.length) inches.
METERS_PER_INCH = 0.0254


@dataclass(frozen=True)
class Units:
    """The ``:units`` section: ``mass`` and ``length`` multipliers and the angle unit."""

    mass: float = 1.0
    length: float = 1.0
    angle: str = "deg"  # "deg" or "rad"


@dataclass(frozen=True, eq=False)
class Root:
    """The ``:root`` section.

    ``order`` lists the AMC root channels in file order (e.g. ``("TX", "TY", "TZ", "RX", "RY",
    "RZ")``); ``axis`` is the Euler order of ``orientation`` (e.g. ``"XYZ"``).
    """

    order: tuple[str, ...]
    axis: str
    position: np.ndarray
    orientation: np.ndarray


@dataclass(frozen=True, eq=False)
class Bone:
    """One ``:bonedata`` entry.

    ``direction`` is the unit rest direction in global coordinates (normalized on reading),
    ``length`` is in ASF length units, ``axis`` holds the Euler angles (ASF angle unit) of the bone's
    local frame in the order ``axis_order`` (e.g. ``"XYZ"``), ``dof`` the AMC channels in file order
    (e.g. ``("rx", "ry", "rz")``) and ``limits`` one ``(low, high)`` pair per dof.
    """

    id: int | None
    name: str
    direction: np.ndarray
    length: float
    axis: np.ndarray
    axis_order: str
    dof: tuple[str, ...] = ()
    limits: tuple[tuple[float, float], ...] = ()


@dataclass(frozen=True, eq=False)
class Skeleton:
    """A parsed ASF skeleton.

    ``bones`` are in topological order (every bone after its parent); joint 0 is the root and
    joint ``k + 1`` is the far end of ``bones[k]``. ``hierarchy`` maps a parent name (``"root"``
    or a bone) to its children's names in file order.
    """

    name: str
    units: Units
    root: Root
    bones: tuple[Bone, ...]
    hierarchy: dict[str, tuple[str, ...]]
    _bone_index: dict[str, int] = field(init=False, repr=False)
    _parents: np.ndarray = field(init=False, repr=False)

    def __post_init__(self) -> None:
        index = {bone.name: k for k, bone in enumerate(self.bones)}
        parents = np.full(len(self.bones) + 1, -1, dtype=np.int64)
        for parent, children in self.hierarchy.items():
            for child in children:
                parents[index[child] + 1] = 0 if parent == "root" else index[parent] + 1
        parents.setflags(write=False)
        object.__setattr__(self, "_bone_index", index)
        object.__setattr__(self, "_parents", parents)

    @property
    def joint_names(self) -> tuple[str, ...]:
        """``("root", <bone names in topological order>)``."""
        return ("root",) + tuple(bone.name for bone in self.bones)

    @property
    def parents(self) -> np.ndarray:
        """Parent joint index of every joint, ``-1`` for the root."""
        return self._parents

    @property
    def meters_per_unit(self) -> float:
        """Meters per ASF length unit (CMU: ``0.0254 / units.length``)."""
        return METERS_PER_INCH / self.units.length

    def bone(self, name: str) -> Bone:
        """Return the bone called ``name`` (``KeyError`` if there is none).

        Parameters
        ----------
        name : str
            Bone name as in the ASF file.

        Returns
        -------
        Bone
        """
        return self.bones[self._bone_index[name]]

    def channel_counts(self) -> dict[str, int]:
        """Number of AMC values expected on each line: ``"root"`` and every bone.

        Returns
        -------
        dict of str to int
            Bones without dof map to 0.
        """
        counts = {"root": len(self.root.order)}
        counts.update((bone.name, len(bone.dof)) for bone in self.bones)
        return counts
