"""``read_amc``: parse an AMC motion file against its ASF skeleton into a :class:`Motion`.

Two parsers give identical results. The fast one handles the usual layout (every frame lists
the same bones in the same order, frame numbers consecutive) with a few C-level operations per
bone column; anything else falls back to the line-by-line parser, which also produces the
precise error for malformed files.
"""
from __future__ import annotations

from dataclasses import dataclass
from os import PathLike

import numpy as np

from .channels import ChannelMotion, JointChannels, format_values
from .errors import MocapParseError
from .kinematics import axis_frame, forward_kinematics, forward_kinematics_with_rotations, rest_positions
from .motion import Motion
from .skeleton import Skeleton
from .source import parse_floats, read_lines

CMU_FRAME_RATE = 120.0
_ANGLE_KEYWORDS = {":DEGREES": "deg", ":RADIANS": "rad"}


@dataclass(frozen=True, eq=False)
class AmcChannels:
    """The raw values of an AMC file.

    Attributes
    ----------
    values : dict of str to ndarray
        ``"root"`` and every bone with dof -> array of shape (n_frames, n_values).
    frame_numbers : ndarray, shape (n_frames,)
        The frame numbers written in the file.
    frame_lines : ndarray, shape (n_frames,)
        1-based line of each frame-number line.
    angle_unit : {"deg", "rad"}
        From ``:DEGREES`` / ``:RADIANS``, else the skeleton's.
    """

    values: dict[str, np.ndarray]
    frame_numbers: np.ndarray
    frame_lines: np.ndarray
    angle_unit: str


def read_amc(path: str | PathLike[str], skeleton: Skeleton,
             frame_rate: float = CMU_FRAME_RATE) -> Motion:
    """Read an AMC file and compute its joint positions by forward kinematics.

    Parameters
    ----------
    path : str or path-like
        The ``.amc`` file (LF or CRLF line endings).
    skeleton : Skeleton
        The subject's skeleton (:func:`read_asf`).
    frame_rate : float, optional
        Frames per second; AMC files do not store it (CMU: 120).

    Returns
    -------
    Motion
        ``positions`` in meters, one joint per skeleton joint (root first).

    Raises
    ------
    MocapParseError
        For malformed input: empty file, truncated frame, unknown bone, wrong value count,
        non-numeric or non-finite value, out-of-sequence frame number, no frames.
    """
    channels = read_amc_channels(path, skeleton)
    positions = forward_kinematics(skeleton, channels.values, channels.angle_unit)
    finite = np.isfinite(positions).all(axis=(1, 2))
    if not finite.all():
        frame = int(np.argmin(finite))
        raise MocapParseError(path, int(channels.frame_lines[frame]),
                              f"non-finite joint position in frame {channels.frame_numbers[frame]}")
    return Motion(positions=positions, joint_names=skeleton.joint_names,
                  parents=skeleton.parents.copy(), frame_rate=float(frame_rate),
                  rest_positions=rest_positions(skeleton), source=str(path),
                  frame_lines=channels.frame_lines)


def read_amc_channels(path: str | PathLike[str], skeleton: Skeleton,
                      fast: bool = True) -> AmcChannels:
    """Parse an AMC file into per-bone value arrays, checking it against the skeleton.

    Parameters
    ----------
    path : str or path-like
        The ``.amc`` file.
    skeleton : Skeleton
        The subject's skeleton.
    fast : bool, optional
        Try the fast column parser first (default). ``False`` forces the line-by-line parser.

    Returns
    -------
    AmcChannels
    """
    lines = read_lines(path)
    start, angle_unit = _skip_header(path, lines, skeleton.units.angle)
    counts = skeleton.channel_counts()
    parsed = _parse_columns(lines, start, counts) if fast else None
    if parsed is None:
        parsed = _parse_lines(path, lines, start, counts)
    values, frame_numbers, frame_lines = parsed
    values.setdefault("root", np.zeros((len(frame_numbers), 0)))  # a root without channels
    return AmcChannels(values=values, frame_numbers=frame_numbers, frame_lines=frame_lines,
                       angle_unit=angle_unit)


def _is_frame_number(tokens: list[str]) -> bool:
    return len(tokens) == 1 and tokens[0].isdigit()


def _skip_header(path, lines: list[str], angle_unit: str) -> tuple[int, str]:
    """Index of the first frame-number line, and the angle unit declared in the header."""
    for index, line in enumerate(lines):
        tokens = line.split()
        if not tokens or tokens[0].startswith("#"):
            continue
        if tokens[0].startswith(":"):
            angle_unit = _ANGLE_KEYWORDS.get(tokens[0].upper(), angle_unit)
            continue
        if _is_frame_number(tokens):
            return index, angle_unit
        raise MocapParseError(path, index + 1,
                              f"expected a frame number, got {line.strip()[:40]!r}")
    raise MocapParseError(path, len(lines), "no frames")


def _required_bones(counts: dict[str, int]) -> set[str]:
    """Bones that must appear in every frame: the root and every bone with dof."""
    return {name for name, count in counts.items() if count > 0 or name == "root"}


def _parse_columns(lines: list[str], start: int, counts: dict[str, int]):
    """Fast parser for the regular layout; ``None`` if the file is not regular or not valid."""
    data = lines[start:]
    while data and not data[-1].strip():
        data.pop()
    if any(_is_number(name) for name in counts):
        return None  # a numeric bone name would defeat the name-position check below
    stride = next((k for k in range(1, len(data)) if data[k].isdigit()), len(data))
    names = [line.split(maxsplit=1)[0] if line.strip() else "" for line in data[1:stride]]
    regular = (len(data) % stride == 0 and len(set(names)) == len(names)
               and set(names) <= counts.keys() and _required_bones(counts) <= set(names))
    if not regular:
        return None
    n_frames = len(data) // stride
    first = int(data[0])
    if data[0::stride] != [str(first + k) for k in range(n_frames)]:
        return None
    values = {}
    for position, name in enumerate(names, start=1):
        count = counts[name]
        tokens = "\n".join(data[position::stride]).split()
        # Right total and the name at every (count + 1)-th token <=> every line has `count` values.
        if len(tokens) != n_frames * (count + 1) or tokens[0::count + 1].count(name) != n_frames:
            return None
        del tokens[0::count + 1]
        try:
            column = np.array(list(map(float, tokens)), dtype=np.float64)
        except ValueError:
            return None
        if not np.isfinite(column).all():
            return None
        if count:
            values[name] = column.reshape(n_frames, count)
    frame_numbers = np.arange(first, first + n_frames, dtype=np.int64)
    frame_lines = start + 1 + stride * np.arange(n_frames, dtype=np.int64)
    return values, frame_numbers, frame_lines


def _is_number(text: str) -> bool:
    try:
        float(text)
    except ValueError:
        return False
    return True


def _parse_lines(path, lines: list[str], start: int, counts: dict[str, int]):
    """Line-by-line parser: any bone order per frame; raises on the first malformed line."""
    required = _required_bones(counts)
    rows: dict[str, list[list[float]]] = {name: [] for name in counts if counts[name]}
    frame_numbers: list[int] = []
    frame_lines: list[int] = []
    seen: set[str] = set()

    def check_complete(at_end: bool) -> None:
        missing = required - seen
        if missing:
            listed = ", ".join(repr(name) for name in sorted(missing))
            where = " (file ends mid-frame)" if at_end else ""
            raise MocapParseError(path, frame_lines[-1],
                                  f"frame {frame_numbers[-1]} is missing bone(s) {listed}{where}")

    for number, line in enumerate(lines[start:], start=start + 1):
        tokens = line.split()
        if not tokens:
            continue
        if _is_frame_number(tokens):
            if frame_numbers:
                check_complete(at_end=False)
            frame_number = int(tokens[0])
            if frame_numbers and frame_number != frame_numbers[-1] + 1:
                raise MocapParseError(path, number, f"frame number {frame_number} out of sequence "
                                                    f"(expected {frame_numbers[-1] + 1})")
            frame_numbers.append(frame_number)
            frame_lines.append(number)
            seen = set()
            continue
        name, values = tokens[0], tokens[1:]
        if name not in counts:
            raise MocapParseError(path, number, f"unknown bone {name!r}")
        if name in seen:
            raise MocapParseError(path, number, f"bone {name!r} given twice in frame "
                                                f"{frame_numbers[-1]}")
        if len(values) != counts[name]:
            raise MocapParseError(path, number, f"wrong value count for bone {name!r} "
                                                f"(expected {counts[name]}, got {len(values)})")
        numbers = parse_floats(values, path, number, f"bone {name!r}")
        if counts[name]:
            rows[name].append(numbers)
        seen.add(name)
    check_complete(at_end=True)

    n_frames = len(frame_numbers)
    values = {name: np.array(row, dtype=np.float64).reshape(n_frames, counts[name])
              for name, row in rows.items()}
    return values, np.array(frame_numbers, dtype=np.int64), np.array(frame_lines, dtype=np.int64)


def read_amc_channel_motion(path: str | PathLike[str], skeleton: Skeleton, asf: str | PathLike[str] = "",
                            frame_rate: float = CMU_FRAME_RATE) -> ChannelMotion:
    """Read an AMC file's channel values, to edit them and write an AMC back.

    Parameters
    ----------
    path : str or path-like
        The ``.amc`` file.
    skeleton : Skeleton
        Its skeleton.
    asf : str or path-like, optional
        The skeleton's file, named in the header of files written.
    frame_rate : float, optional
        Frames per second (AMC files do not store it).

    Returns
    -------
    ChannelMotion
        Its rig is an :class:`AmcRig`; angles converted to degrees.

    Raises
    ------
    MocapParseError
        As :func:`read_amc`.
    """
    read_amc(path, skeleton, frame_rate)  # the checks of read_amc, including finite positions
    channels = read_amc_channels(path, skeleton)
    rig = AmcRig(skeleton, str(asf))
    to_degrees = np.rad2deg if channels.angle_unit == "rad" else np.asarray
    columns = []
    for name, _, rotation in rig.layout():
        value = np.asarray(channels.values[name], dtype=np.float64)
        if rotation is not None:
            value = value.copy()
            value[:, rotation] = to_degrees(value[:, rotation])
        columns.append(value)
    return ChannelMotion(rig, np.concatenate(columns, axis=1), float(frame_rate), str(path))


@dataclass(frozen=True, eq=False)
class AmcRig:
    """An ASF skeleton as the rig of AMC channel values (root first, then bones with dof).

    Attributes
    ----------
    skeleton : Skeleton
        The parsed skeleton.
    asf : str
        Its file ("" if unknown), named in the header of AMC files written.
    """

    skeleton: Skeleton
    asf: str = ""
    format = "amc"
    suffix = ".amc"

    @property
    def length_scale(self) -> float:
        """Meters per ASF length unit (``Motion.positions`` of AMC are in meters)."""
        return self.skeleton.meters_per_unit

    def layout(self) -> list[tuple[str, int, list[int] | None]]:
        """``(name, value count, rotation columns within its values)`` of the root and every bone with dof.

        Returns
        -------
        list of tuple
        """
        root = self.skeleton.root.order
        entries = [("root", len(root), [k for k, c in enumerate(root) if c.startswith("R")])]
        entries += [(bone.name, len(bone.dof), list(range(len(bone.dof)))) for bone in self.skeleton.bones
                    if bone.dof]
        return entries

    def signature(self) -> tuple:
        """The root channels, and every bone's name, parent and dof.

        Returns
        -------
        tuple
        """
        parents = self.skeleton.parents
        return (self.skeleton.root.order,) + tuple(
            (bone.name, int(parents[k + 1]), bone.dof) for k, bone in enumerate(self.skeleton.bones))

    def channel_joints(self) -> tuple[JointChannels, ...]:
        """The root and the bones with dof, in :meth:`layout` order.

        Returns
        -------
        tuple of JointChannels
        """
        unit = self.skeleton.units.angle
        root = self.skeleton.root
        joints = [JointChannels(
            name="root", position=tuple(root.order.index(f"T{a}") if f"T{a}" in root.order else -1 for a in "XYZ"),
            rotation=tuple(k for k, c in enumerate(root.order) if c.startswith("R")),
            axes="".join(c[1].lower() for c in root.order if c.startswith("R")),
            frame=axis_frame(root.orientation, root.axis, unit))]
        column = len(root.order)
        for bone in self.skeleton.bones:
            if not bone.dof:
                continue
            joints.append(JointChannels(
                name=bone.name, position=(-1, -1, -1), rotation=tuple(range(column, column + len(bone.dof))),
                axes="".join(d[1] for d in bone.dof), frame=axis_frame(bone.axis, bone.axis_order, unit)))
            column += len(bone.dof)
        return tuple(joints)

    def global_frames(self, values: np.ndarray) -> tuple[np.ndarray, np.ndarray]:
        """World position (meters) and rotation of every joint in every frame.

        Parameters
        ----------
        values : ndarray, shape (n_frames, n_columns)
            Frame values, angles in degrees.

        Returns
        -------
        positions : ndarray, shape (n_frames, n_joints, 3)
        rotations : ndarray, shape (n_frames, n_joints, 3, 3)
            The rotation applied to the joint's children's offsets (``L`` of its bone).
        """
        return forward_kinematics_with_rotations(self.skeleton, self.split(values), "deg")

    def split(self, values: np.ndarray) -> dict[str, np.ndarray]:
        """Frame values as the per-bone arrays of :func:`forward_kinematics` (angles in degrees).

        Parameters
        ----------
        values : ndarray, shape (n_frames, n_columns)

        Returns
        -------
        dict of str to ndarray
        """
        channels, column = {}, 0
        for name, count, _ in self.layout():
            channels[name] = values[:, column : column + count]
            column += count
        return channels

    def motion(self, values: np.ndarray, frame_rate: float, source: str = "") -> Motion:
        """Joint positions (meters) of channel values by ASF/AMC forward kinematics.

        Parameters
        ----------
        values : ndarray, shape (n_frames, n_columns)
            Frame values, angles in degrees.
        frame_rate : float
            Frames per second.
        source : str, optional
            File name for messages.

        Returns
        -------
        Motion
        """
        positions = forward_kinematics(self.skeleton, self.split(values), "deg")
        return Motion(positions=positions, joint_names=self.skeleton.joint_names,
                      parents=self.skeleton.parents.copy(), frame_rate=float(frame_rate),
                      rest_positions=rest_positions(self.skeleton), source=source)

    def write(self, path: str | PathLike[str], values: np.ndarray, frame_rate: float) -> None:
        """Write an AMC file (``:FULLY-SPECIFIED``, ``:DEGREES``, frames numbered from 1).

        Parameters
        ----------
        path : str or path-like
            The file.
        values : ndarray, shape (n_frames, n_columns)
            Frame values, angles in degrees.
        frame_rate : float
            Not stored: AMC files have no rate (the header comment names it).

        Returns
        -------
        None
        """
        names = [name for name, _, _ in self.layout()]
        per_bone = {name: format_values(part) for name, part in self.split(values).items()}
        lines = [f"# {len(values)} frames at {frame_rate:g} frames per second",
                 f"#!OML:ASF {self.asf}" if self.asf else "#!OML:ASF", ":FULLY-SPECIFIED", ":DEGREES"]
        for frame in range(len(values)):
            lines.append(str(frame + 1))
            lines += [f"{name} {per_bone[name][frame]}" for name in names]
        with open(path, "w", encoding="latin-1", newline="\n") as handle:
            handle.write("\n".join(lines) + "\n")
