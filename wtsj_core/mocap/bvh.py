"""``read_bvh``: parse a BVH file (e.g. the CMU BVH conversions) into a :class:`Motion`.

BVH forward kinematics: joint ``J`` with parent ``P``, rest offset ``o_J`` and local rotation
``R_J`` (its rotation channels multiplied left to right in listed order)::

    G_J = G_P @ R_J,    pos_J = pos_P + G_P @ t_J

where the local translation ``t_J`` is the rest offset ``o_J`` with each coordinate that has a
position channel replaced by that channel's value. The root's position channels give its global
position; a non-root joint's position channels (rigs exported with 6 channels per joint) hold its
local translation, which equals the offset in a rigid rig. This is how Blender and bvhio read
them: adding them to the offset would double every bone. End sites are joints without channels
named ``"<parent>_End"``.
"""
from __future__ import annotations

from dataclasses import dataclass, field
from functools import cached_property
from os import PathLike

import numba
import numpy as np

from .channels import ChannelMotion, JointChannels, format_values
from .decimal_text import parse_decimals
from .errors import MocapParseError
from .motion import Motion
from .source import parse_float, parse_floats, read_lines

_CHANNELS = ("Xposition", "Yposition", "Zposition", "Xrotation", "Yrotation", "Zrotation")


@dataclass
class _Joint:
    name: str
    parent: int
    line: int
    offset: np.ndarray = field(default_factory=lambda: np.zeros(3))
    channels: tuple[str, ...] = ()


def read_bvh(path: str | PathLike[str], length_scale: float = 1.0) -> Motion:
    """Read a BVH file and compute its joint positions by forward kinematics.

    Parameters
    ----------
    path : str or path-like
        The ``.bvh`` file (LF or CRLF line endings), one ``ROOT``.
    length_scale : float, optional
        Multiplier from file units to the units of ``Motion.positions`` (default 1: file units;
        the features do not depend on it).

    Returns
    -------
    Motion
        BVH joint names (end sites as ``"<parent>_End"``), ``frame_rate = 1 / Frame Time``.

    Raises
    ------
    MocapParseError
        For malformed input: empty file, bad hierarchy syntax, unknown channel, non-numeric
        value, wrong value count on a frame line, fewer or more frame lines than ``Frames:``.
    """
    rig, values, frame_time, frame_lines = _read(path)
    return rig.motion(values, 1.0 / frame_time, str(path), frame_lines=frame_lines, length_scale=length_scale)


def read_bvh_channels(path: str | PathLike[str]) -> ChannelMotion:
    """Read a BVH file's hierarchy and channel values, to edit them and write a BVH back.

    Parameters
    ----------
    path : str or path-like
        The ``.bvh`` file.

    Returns
    -------
    ChannelMotion
        Its rig is a :class:`BvhRig`; ``values`` are the frame lines' numbers.

    Raises
    ------
    MocapParseError
        As :func:`read_bvh`.
    """
    rig, values, frame_time, frame_lines = _read(path)
    rig.motion(values, 1.0 / frame_time, str(path), frame_lines=frame_lines)  # the checks of read_bvh
    return ChannelMotion(rig, values, 1.0 / frame_time, str(path))


def read_bvh_joint_names(path: str | PathLike[str]) -> tuple[str, ...]:
    """The joint names of a BVH file's hierarchy, read without its frames.

    Parameters
    ----------
    path : str or path-like
        A BVH file.

    Returns
    -------
    tuple of str
        Joint names in file order (end sites as ``<parent>_End``).

    Raises
    ------
    MocapParseError
        If the hierarchy does not parse or there is no MOTION line.
    """
    lines = []
    with open(path, "rb") as handle:
        for raw in handle:
            line = raw.decode("latin-1").rstrip("\r\n")
            lines.append(line)
            if _words(line)[:1] == ["MOTION"]:
                break
    joints, _ = _HierarchyParser(path, lines, _motion_line(lines)).parse()
    return tuple(joint.name for joint in joints)


def _read(path):
    lines = read_lines(path)
    rig, motion_line = _rig_of(path, lines)
    n_channels = sum(len(joint.channels) for joint in rig.joints)
    values, frame_time, frame_lines = _parse_motion(path, lines, motion_line, n_channels)
    return rig, values, frame_time, frame_lines


_RIGS: dict = {}  # the lines up to MOTION -> (BvhRig, motion line); the files of a library share a few
_RIGS_KEPT = 64


def _rig_of(path, lines: list[str]) -> tuple["BvhRig", int]:
    # The parse depends on the lines up to the MOTION line only, so a rig parsed once is reused
    # for every file with the same lines (its offsets are read-only). Failures are not kept.
    motion_line = _motion_line(lines)
    key = tuple(lines[:motion_line]) if motion_line is not None else None
    found = _RIGS.get(key) if key is not None else None
    if found is not None:
        return found
    parser = _HierarchyParser(path, lines, motion_line)
    joints, motion_line = parser.parse()
    for joint in joints:
        joint.offset.flags.writeable = False
    found = BvhRig(tuple(joints), tuple(lines[parser.tokens[0][0] - 1 : motion_line - 1])), motion_line
    if key is not None:
        if len(_RIGS) >= _RIGS_KEPT:
            _RIGS.pop(next(iter(_RIGS)))
        _RIGS[key] = found
    return found


def _motion_line(lines: list[str]) -> int | None:
    # The 1-based line where the hierarchy ends: the first whose first word is MOTION.
    for number, line in enumerate(lines, start=1):
        if "MOTION" in line and _words(line)[:1] == ["MOTION"]:
            return number
    return None


def _words(line: str) -> list[str]:
    # A hierarchy line's tokens; braces are tokens of their own even when written against a word.
    return line.replace("{", " { ").replace("}", " } ").split()


@dataclass(frozen=True, eq=False)
class BvhRig:
    """A BVH hierarchy: its joints, and its ``HIERARCHY`` text to write files of the same rig.

    Attributes
    ----------
    joints : tuple
        Parsed joints in file order (end sites included, without channels).
    header : tuple of str
        The file's lines from ``HIERARCHY`` up to, not including, ``MOTION``.
    """

    joints: tuple
    header: tuple[str, ...]
    format = "bvh"
    suffix = ".bvh"
    length_scale = 1.0

    @cached_property
    def _layout(self) -> tuple:
        # What forward kinematics reads of the hierarchy (see _channel_layout), made once per rig.
        return _channel_layout(list(self.joints))

    @cached_property
    def _rest(self) -> np.ndarray:
        rest = _rest_positions(list(self.joints))
        rest.flags.writeable = False
        return rest

    def signature(self) -> tuple:
        """Joint names, parents and channel names of every joint.

        Returns
        -------
        tuple
        """
        return tuple((joint.name, joint.parent, joint.channels) for joint in self.joints)

    def channel_joints(self) -> tuple[JointChannels, ...]:
        """The joints with channels, in file order (the first is the topmost).

        Returns
        -------
        tuple of JointChannels
        """
        found, column = [], 0
        for joint in self.joints:
            columns = {channel: column + k for k, channel in enumerate(joint.channels)}
            column += len(joint.channels)
            if not joint.channels:
                continue
            rotation = [c for c in joint.channels if c.endswith("rotation")]
            # Listed left to right = applied last to first.
            found.append(JointChannels(
                name=joint.name, position=tuple(columns.get(f"{a}position", -1) for a in "XYZ"),
                rotation=tuple(columns[c] for c in reversed(rotation)),
                axes="".join(c[0].lower() for c in reversed(rotation)), frame=np.eye(3)))
        return tuple(found)

    def global_frames(self, values: np.ndarray) -> tuple[np.ndarray, np.ndarray]:
        """World position and rotation of every joint in every frame.

        Parameters
        ----------
        values : ndarray, shape (n_frames, n_channels)
            Frame values.

        Returns
        -------
        positions : ndarray, shape (n_frames, n_joints, 3)
        rotations : ndarray, shape (n_frames, n_joints, 3, 3)
            The rotation applied to the joint's children's offsets.
        """
        return _forward_kinematics(self._layout, values, keep_rotations=True)

    def motion(self, values: np.ndarray, frame_rate: float, source: str = "", *,
               frame_lines: np.ndarray | None = None, length_scale: float = 1.0) -> Motion:
        """Joint positions of channel values by BVH forward kinematics.

        Parameters
        ----------
        values : ndarray, shape (n_frames, n_channels)
            Frame values in file order.
        frame_rate : float
            Frames per second.
        source : str, optional
            File name for messages.
        frame_lines : ndarray, optional
            1-based line of each frame, for messages.
        length_scale : float, optional
            Multiplier of the positions.

        Returns
        -------
        Motion

        Raises
        ------
        MocapParseError
            If a joint position is not finite.
        """
        joints = list(self.joints)
        positions = _forward_kinematics(self._layout, values) * length_scale
        finite = np.isfinite(positions).all(axis=(1, 2))
        if not finite.all():
            frame = int(np.argmin(finite))
            line = int(frame_lines[frame]) if frame_lines is not None else 1
            raise MocapParseError(source or "<motion>", line, f"non-finite joint position in frame {frame}")
        return Motion(positions=positions, joint_names=tuple(joint.name for joint in joints),
                      parents=np.array([joint.parent for joint in joints], dtype=np.int64),
                      frame_rate=float(frame_rate), rest_positions=self._rest * length_scale,
                      source=source, frame_lines=frame_lines)

    def write(self, path: str | PathLike[str], values: np.ndarray, frame_rate: float) -> None:
        """Write a BVH file: this hierarchy, then one line per frame.

        Parameters
        ----------
        path : str or path-like
            The file.
        values : ndarray, shape (n_frames, n_channels)
            Frame values.
        frame_rate : float
            Frames per second (``Frame Time`` is its inverse).

        Returns
        -------
        None
        """
        lines = [*self.header, "MOTION", f"Frames: {len(values)}", f"Frame Time: {1.0 / frame_rate:.8f}",
                 *format_values(values)]
        with open(path, "w", encoding="latin-1", newline="\n") as handle:
            handle.write("\n".join(lines) + "\n")


class _HierarchyParser:
    """Recursive-descent parser of the HIERARCHY section over (line, token) pairs."""

    def __init__(self, path, lines: list[str], motion_line: int | None) -> None:
        # motion_line: _motion_line(lines), which the caller has already found.
        self.path = path
        self.motion_line = motion_line
        header = lines if self.motion_line is None else lines[: self.motion_line - 1]
        self.tokens: list[tuple[int, str]] = [(number, word) for number, line in enumerate(header, start=1)
                                              for word in _words(line)]
        self.position = 0
        self.joints: list[_Joint] = []

    def error(self, reason: str) -> MocapParseError:
        line = self.tokens[min(self.position, len(self.tokens) - 1)][0] if self.tokens else 1
        return MocapParseError(self.path, line, reason)

    def next(self, what: str) -> str:
        if self.position >= len(self.tokens):
            raise self.error(f"hierarchy ends where {what} was expected")
        token = self.tokens[self.position][1]
        self.position += 1
        return token

    def expect(self, word: str) -> None:
        token = self.next(repr(word))
        if token != word:
            self.position -= 1
            raise self.error(f"expected {word!r}, got {token!r}")

    def parse(self) -> tuple[list[_Joint], int]:
        self.expect("HIERARCHY")
        self.expect("ROOT")
        self.joint(parent=-1)
        if self.position < len(self.tokens):
            raise self.error(f"unexpected {self.tokens[self.position][1]!r} after the root joint "
                             "(one ROOT only)")
        if self.motion_line is None:
            raise MocapParseError(self.path, self.tokens[-1][0], "missing MOTION section")
        return self.joints, self.motion_line

    def joint(self, parent: int) -> None:
        line = self.tokens[self.position][0] if self.position < len(self.tokens) else 1
        name = self.next("a joint name")
        if name in {"{", "}"} or any(joint.name == name for joint in self.joints):
            self.position -= 1
            raise self.error(f"bad or duplicate joint name {name!r}")
        index = len(self.joints)
        self.joints.append(_Joint(name, parent, line))
        self.expect("{")
        while True:
            keyword = self.next("'}'")
            if keyword == "OFFSET":
                self.joints[index].offset = self.numbers(3, "OFFSET")
            elif keyword == "CHANNELS":
                self.joints[index].channels = self.channels()
            elif keyword == "JOINT":
                self.joint(parent=index)
            elif keyword == "End":
                self.expect("Site")
                self.end_site(parent=index)
            elif keyword == "}":
                return
            else:
                self.position -= 1
                raise self.error(f"unexpected {keyword!r} in joint {name!r}")

    def end_site(self, parent: int) -> None:
        line = self.tokens[self.position - 1][0]
        base = f"{self.joints[parent].name}_End"
        taken = {joint.name for joint in self.joints}
        name = base if base not in taken else f"{base}{sum(n.startswith(base) for n in taken)}"
        self.expect("{")
        self.expect("OFFSET")
        self.joints.append(_Joint(name, parent, line, self.numbers(3, "OFFSET")))
        self.expect("}")

    def numbers(self, count: int, what: str) -> np.ndarray:
        line = self.tokens[self.position][0] if self.position < len(self.tokens) else 1
        words = [self.next(f"{count} numbers after {what}") for _ in range(count)]
        return np.array(parse_floats(words, self.path, line, what))

    def channels(self) -> tuple[str, ...]:
        count_word = self.next("a channel count")
        if not count_word.isdigit():
            self.position -= 1
            raise self.error(f"bad channel count {count_word!r}")
        channels = tuple(self.next("a channel name") for _ in range(int(count_word)))
        for channel in channels:
            if channel not in _CHANNELS:
                self.position -= 1
                raise self.error(f"unknown channel {channel!r}")
        if len(set(channels)) != len(channels):
            raise self.error(f"repeated channel in {' '.join(channels)!r}")
        return channels


def _header_value(path, lines: list[str], index: int, label: str) -> float:
    """The number after ``label`` (e.g. ``"Frames:"``) on line ``index`` (0-based)."""
    if index >= len(lines):
        raise MocapParseError(path, len(lines), f"missing {label!r} line")
    line = lines[index].strip()
    if not line.startswith(label):
        raise MocapParseError(path, index + 1, f"expected {label!r}, got {line[:40]!r}")
    words = line[len(label):].split()
    if len(words) != 1:
        raise MocapParseError(path, index + 1, f"expected one number after {label!r}")
    return parse_float(words[0], path, index + 1, label)


def _parse_motion(path, lines: list[str], motion_line: int, n_channels: int):
    """Frame values (n_frames, n_channels), frame time, and each frame's 1-based line."""
    n_frames = _header_value(path, lines, motion_line, "Frames:")
    frame_time = _header_value(path, lines, motion_line + 1, "Frame Time:")
    if n_frames != int(n_frames) or n_frames < 1:
        raise MocapParseError(path, motion_line + 1, f"bad frame count {n_frames:g}")
    if frame_time <= 0:
        raise MocapParseError(path, motion_line + 2, f"bad frame time {frame_time:g}")
    n_frames = int(n_frames)
    first = motion_line + 2  # 0-based index of the first frame line
    data = lines[first:]
    while data and not data[-1].strip():
        data.pop()
    if len(data) < n_frames:
        raise MocapParseError(path, first + len(data),
                              f"file ends after {len(data)} of {n_frames} frames")
    if len(data) > n_frames:
        raise MocapParseError(path, first + n_frames + 1,
                              f"more frame lines than 'Frames: {n_frames}'")
    values = parse_decimals(" ".join(data), n_frames * n_channels)
    if values is None:
        tokens = " ".join(data).split()
        if len(tokens) == n_frames * n_channels:
            try:
                values = np.array(list(map(float, tokens)), dtype=np.float64)
            except ValueError:
                values = None
    if values is None or not np.isfinite(values).all():
        for number, line in enumerate(data, start=first + 1):  # find the offending line
            words = line.split()
            if len(words) != n_channels:
                raise MocapParseError(path, number, f"wrong value count on frame line "
                                                    f"(expected {n_channels}, got {len(words)})")
            parse_floats(words, path, number, "a channel")
    frame_lines = np.arange(first + 1, first + 1 + n_frames, dtype=np.int64)
    return values.reshape(n_frames, n_channels), frame_time, frame_lines


def _forward_kinematics(layout: tuple, values: np.ndarray, keep_rotations: bool = False):
    parents, offsets, positions_at, rotations_at, axes = layout
    n_frames = values.shape[0]
    positions = np.empty((n_frames, len(parents), 3))
    rotations = np.empty((n_frames, len(parents), 3, 3))
    _world_frames(np.ascontiguousarray(values, dtype=np.float64), parents, offsets, positions_at, rotations_at,
                  axes, positions, rotations)
    if keep_rotations:
        return positions, rotations
    return positions


def _channel_layout(joints: list[_Joint]):
    # Per joint: parent, rest offset, the value column of each position channel (-1: none), and
    # the column and axis of each rotation channel in listed order (-1 past the last).
    n = len(joints)
    parents = np.array([joint.parent for joint in joints], dtype=np.int64)
    offsets = np.array([joint.offset for joint in joints], dtype=np.float64).reshape(n, 3)
    positions_at = np.full((n, 3), -1, dtype=np.int64)
    rotations_at = np.full((n, 3), -1, dtype=np.int64)
    axes = np.zeros((n, 3), dtype=np.int64)
    column = 0
    for index, joint in enumerate(joints):
        turns = 0
        for channel in joint.channels:
            axis = "XYZ".index(channel[0])
            if channel.endswith("position"):
                positions_at[index, axis] = column
            else:
                rotations_at[index, turns] = column
                axes[index, turns] = axis
                turns += 1
            column += 1
    return parents, offsets, positions_at, rotations_at, axes


@numba.njit(cache=True, nogil=True)
def _world_frames(values, parents, offsets, positions_at, rotations_at, axes, positions, rotations):
    # G_J = G_P @ R_J and pos_J = pos_P + G_P @ t_J per frame (module docstring). R_J, the product
    # of the channels' axis rotations in listed order, is built from the identity by multiplying
    # each on the left, the last listed channel first; every 3 x 3 product sums its inner index
    # 0, 1, 2 in plain float64 (no BLAS, so no FMA).
    to_radians = np.pi / 180.0
    local = np.empty((3, 3))
    turned = np.empty((3, 3))
    turn = np.empty((3, 3))
    for f in range(values.shape[0]):
        for j in range(parents.shape[0]):
            for a in range(3):
                for b in range(3):
                    local[a, b] = 1.0 if a == b else 0.0
            for r in range(2, -1, -1):
                column = rotations_at[j, r]
                if column < 0:
                    continue
                angle = values[f, column] * to_radians
                _rotate_left(local, axes[j, r], np.cos(angle), np.sin(angle), turn, turned)
                local[:, :] = turned
            t0, t1, t2 = offsets[j, 0], offsets[j, 1], offsets[j, 2]
            if positions_at[j, 0] >= 0:
                t0 = values[f, positions_at[j, 0]]
            if positions_at[j, 1] >= 0:
                t1 = values[f, positions_at[j, 1]]
            if positions_at[j, 2] >= 0:
                t2 = values[f, positions_at[j, 2]]
            p = parents[j]
            if p < 0:
                positions[f, j, 0] = t0
                positions[f, j, 1] = t1
                positions[f, j, 2] = t2
                rotations[f, j] = local
                continue
            for a in range(3):
                g0, g1, g2 = rotations[f, p, a, 0], rotations[f, p, a, 1], rotations[f, p, a, 2]
                positions[f, j, a] = positions[f, p, a] + (g0 * t0 + g1 * t1 + g2 * t2)
                for b in range(3):
                    rotations[f, j, a, b] = g0 * local[0, b] + g1 * local[1, b] + g2 * local[2, b]


@numba.njit(cache=True, nogil=True)
def _rotate_left(matrix, axis, cos, sin, turn, out):
    # out = A @ matrix for the rotation A about one coordinate axis (rotations.axis_rotations),
    # each entry summed over the inner index 0, 1, 2; ``turn`` is scratch space for A.
    turn[:, :] = 0.0
    b = (axis + 1) % 3
    c = (axis + 2) % 3
    turn[axis, axis] = 1.0
    turn[b, b] = cos
    turn[c, c] = cos
    turn[b, c] = -sin
    turn[c, b] = sin
    for i in range(3):
        for k in range(3):
            out[i, k] = turn[i, 0] * matrix[0, k] + turn[i, 1] * matrix[1, k] + turn[i, 2] * matrix[2, k]


def _rest_positions(joints: list[_Joint]) -> np.ndarray:
    rest = np.zeros((len(joints), 3))
    for index, joint in enumerate(joints):
        if joint.parent >= 0:
            rest[index] = rest[joint.parent] + joint.offset
    return rest
