"""``read_asf``: parse an Acclaim/CMU ASF skeleton file into a :class:`Skeleton`."""
from __future__ import annotations

from os import PathLike

import numpy as np

from .errors import MocapParseError
from .skeleton import Bone, Root, Skeleton, Units
from .source import parse_float, parse_floats, read_lines

_ROOT_CHANNELS = ("TX", "TY", "TZ", "RX", "RY", "RZ")
_BONE_DOFS = ("rx", "ry", "rz")
_ANGLE_UNITS = {"deg": "deg", "degree": "deg", "degrees": "deg",
                "rad": "rad", "radian": "rad", "radians": "rad"}
_IGNORED_BONE_ATTRIBUTES = ("bodymass", "cofmass")  # optional in the Acclaim spec, unused here

Entry = tuple[int, list[str]]  # (1-based line number, tokens)


def read_asf(path: str | PathLike[str]) -> Skeleton:
    """Read an ASF skeleton file.

    Parameters
    ----------
    path : str or path-like
        The ``.asf`` file (LF or CRLF line endings).

    Returns
    -------
    Skeleton
        Units, root, bones (direction, length, axis, dof, limits) in topological order, and the
        hierarchy.

    Raises
    ------
    MocapParseError
        For any malformed content, e.g. a missing ``:bonedata`` section, a non-numeric value,
        an unknown bone in ``:hierarchy`` or a bone not connected to the root.
    """
    return _AsfParser(path, read_lines(path)).parse()


def _is_axis_order(token: str) -> bool:
    return len(token) == 3 and sorted(token.upper()) == ["X", "Y", "Z"]


class _AsfParser:
    def __init__(self, path: str | PathLike[str], lines: list[str]) -> None:
        self.path = path
        self.last_line = len(lines) - (1 if lines[-1] == "" else 0)
        self.entries: list[Entry] = [
            (number, line.split())
            for number, line in enumerate(lines, start=1)
            if line.strip() and not line.lstrip().startswith("#")
        ]

    def error(self, line: int, reason: str) -> MocapParseError:
        return MocapParseError(self.path, line, reason)

    # -- sections ---------------------------------------------------------------------------
    def parse(self) -> Skeleton:
        sections = self.split_sections()
        for required in (":root", ":bonedata", ":hierarchy"):
            if required not in sections:
                raise self.error(self.last_line, f"missing {required} section")
        _, name_body = sections.get(":name", (0, []))
        name = " ".join(name_body[0][1]) if name_body else ""
        units = self.parse_units(*sections[":units"]) if ":units" in sections else Units()
        root = self.parse_root(*sections[":root"])
        bones = self.parse_bones(*sections[":bonedata"])
        hierarchy, order = self.parse_hierarchy(*sections[":hierarchy"], bones)
        by_name = {bone.name: bone for bone in bones}
        return Skeleton(name=name, units=units, root=root,
                        bones=tuple(by_name[n] for n in order), hierarchy=hierarchy)

    def split_sections(self) -> dict[str, tuple[int, list[Entry]]]:
        """Group entries under their ``:keyword`` line; inline arguments become the first entry."""
        sections: dict[str, tuple[int, list[Entry]]] = {}
        current: list[Entry] | None = None
        for number, tokens in self.entries:
            if tokens[0].startswith(":"):
                key = tokens[0].lower()
                if key in sections:
                    raise self.error(number, f"duplicate {key} section")
                current = [(number, tokens[1:])] if len(tokens) > 1 else []
                sections[key] = (number, current)
            elif current is None:
                raise self.error(number, f"unexpected {tokens[0]!r} before the first :section")
            else:
                current.append((number, tokens))
        return sections

    def parse_units(self, line: int, body: list[Entry]) -> Units:
        values: dict[str, float | str] = {}
        for number, tokens in body:
            key = tokens[0].lower()
            if key not in ("mass", "length", "angle") or len(tokens) != 2:
                raise self.error(number, f"bad :units entry {' '.join(tokens)!r}")
            if key == "angle":
                if tokens[1].lower() not in _ANGLE_UNITS:
                    raise self.error(number, f"unknown angle unit {tokens[1]!r}")
                values[key] = _ANGLE_UNITS[tokens[1].lower()]
            else:
                values[key] = parse_float(tokens[1], self.path, number, f"units {key}")
                if values[key] <= 0:
                    raise self.error(number, f"units {key} must be positive, got {tokens[1]}")
        return Units(**values)

    def parse_root(self, line: int, body: list[Entry]) -> Root:
        fields: dict[str, object] = {"axis": "XYZ", "position": np.zeros(3),
                                     "orientation": np.zeros(3)}
        for number, tokens in body:
            key, args = tokens[0].lower(), tokens[1:]
            if key == "order":
                order = tuple(arg.upper() for arg in args)
                bad = [arg for arg in order if arg not in _ROOT_CHANNELS]
                if bad or len(set(order)) != len(order):
                    raise self.error(number, f"bad root order {' '.join(args)!r}")
                fields["order"] = order
            elif key == "axis":
                if len(args) != 1 or not _is_axis_order(args[0]):
                    raise self.error(number, f"bad root axis {' '.join(args)!r}")
                fields["axis"] = args[0].upper()
            elif key in ("position", "orientation"):
                fields[key] = self.vector3(number, args, f"root {key}")
            else:
                raise self.error(number, f"unknown :root entry {tokens[0]!r}")
        if "order" not in fields:
            raise self.error(line, "missing 'order' in :root")
        return Root(**fields)

    # -- bones ------------------------------------------------------------------------------
    def parse_bones(self, line: int, body: list[Entry]) -> list[Bone]:
        bones: list[Bone] = []
        k = 0
        while k < len(body):
            number, tokens = body[k]
            if tokens != ["begin"]:
                raise self.error(number, f"expected 'begin' in :bonedata, got {tokens[0]!r}")
            end = next((j for j in range(k + 1, len(body)) if body[j][1] == ["end"]), None)
            nested = next((j for j in range(k + 1, end or len(body)) if body[j][1] == ["begin"]),
                          None)
            if end is None or nested is not None:
                raise self.error(number, "bone block not closed with 'end'")
            bone = self.parse_bone(number, body[k + 1:end])
            if any(other.name == bone.name for other in bones):
                raise self.error(number, f"duplicate bone name {bone.name!r}")
            bones.append(bone)
            k = end + 1
        if not bones:
            raise self.error(line, "no bones in :bonedata")
        return bones

    def parse_bone(self, begin_line: int, body: list[Entry]) -> Bone:
        fields: dict[str, object] = {"id": None}
        limit_tokens: list[str] | None = None
        limits_line = begin_line
        for number, tokens in body:
            key, args = tokens[0].lower(), tokens[1:]
            if key == "limits" or (key.startswith("(") and limit_tokens is not None):
                if key == "limits":
                    limit_tokens, limits_line = [], number
                limit_tokens.extend(args if key == "limits" else tokens)
            elif key == "id":
                if len(args) != 1 or not args[0].isdigit():
                    raise self.error(number, f"bad bone id {' '.join(args)!r}")
                fields["id"] = int(args[0])
            elif key == "name":
                if len(args) != 1 or args[0] == "root":
                    raise self.error(number, f"bad bone name {' '.join(args)!r}")
                fields["name"] = args[0]
            elif key == "direction":
                direction = self.vector3(number, args, "bone direction")
                norm = float(np.linalg.norm(direction))
                if norm == 0.0:
                    raise self.error(number, "zero bone direction")
                fields["direction"] = direction / norm
            elif key == "length":
                if len(args) != 1:
                    raise self.error(number, "bad bone length")
                fields["length"] = parse_float(args[0], self.path, number, "bone length")
                if fields["length"] < 0:
                    raise self.error(number, f"negative bone length {args[0]}")
            elif key == "axis":
                if len(args) != 4 or not _is_axis_order(args[3]):
                    raise self.error(number, f"bad bone axis {' '.join(args)!r}")
                fields["axis"] = self.vector3(number, args[:3], "bone axis")
                fields["axis_order"] = args[3].upper()
            elif key == "dof":
                dof = tuple(arg.lower() for arg in args)
                unsupported = [arg for arg in dof if arg not in _BONE_DOFS]
                if unsupported:
                    raise self.error(number, f"unsupported dof {unsupported[0]!r} "
                                             "(only rotations rx, ry, rz)")
                if len(set(dof)) != len(dof):
                    raise self.error(number, f"repeated dof in {' '.join(args)!r}")
                fields["dof"] = dof
            elif key not in _IGNORED_BONE_ATTRIBUTES:
                raise self.error(number, f"unknown bone attribute {tokens[0]!r}")
        for required in ("name", "direction", "length", "axis"):
            if required not in fields:
                raise self.error(begin_line, f"bone has no {required}")
        dof = fields.get("dof", ())
        fields["limits"] = self.limits(limits_line, limit_tokens, len(dof), fields["name"])
        return Bone(**fields)

    def limits(self, line: int, tokens: list[str] | None, n_dof: int,
               name: str) -> tuple[tuple[float, float], ...]:
        if tokens is None:
            return ((-np.inf, np.inf),) * n_dof
        numbers = " ".join(tokens).replace("(", " ").replace(")", " ").split()
        values = []
        for token in numbers:  # limits may be infinite ("(-inf inf)"), never NaN
            try:
                value = float(token)
            except ValueError:
                raise self.error(line, f"non-numeric limit {token!r} for bone {name!r}") from None
            if np.isnan(value):
                raise self.error(line, f"NaN limit for bone {name!r}")
            values.append(value)
        if len(values) != 2 * n_dof:
            raise self.error(line, f"wrong limit count for bone {name!r} "
                                   f"(expected {n_dof} pairs for its dof, got {len(values) / 2:g})")
        return tuple((values[2 * k], values[2 * k + 1]) for k in range(n_dof))

    # -- hierarchy --------------------------------------------------------------------------
    def parse_hierarchy(self, line: int, body: list[Entry],
                        bones: list[Bone]) -> tuple[dict[str, tuple[str, ...]], list[str]]:
        known = {bone.name for bone in bones}
        if not body or body[0][1] != ["begin"]:
            raise self.error(body[0][0] if body else line, "expected 'begin' in :hierarchy")
        if body[-1][1] != ["end"]:
            raise self.error(body[-1][0], "hierarchy not closed with 'end'")
        children: dict[str, list[str]] = {}
        parent_of: dict[str, str] = {}
        for number, tokens in body[1:-1]:
            parent, kids = tokens[0], tokens[1:]
            if parent != "root" and parent not in known:
                raise self.error(number, f"unknown bone {parent!r} in :hierarchy")
            for kid in kids:
                if kid not in known:
                    raise self.error(number, f"unknown bone {kid!r} in :hierarchy")
                if kid in parent_of:
                    raise self.error(number, f"bone {kid!r} has two parents in :hierarchy")
                parent_of[kid] = parent
                children.setdefault(parent, []).append(kid)
        order: list[str] = []
        stack = list(reversed(children.get("root", [])))
        while stack:  # depth-first, children in file order
            name = stack.pop()
            order.append(name)
            stack.extend(reversed(children.get(name, [])))
        unreached = [bone.name for bone in bones if bone.name not in set(order)]
        if unreached:
            raise self.error(line, f"bone {unreached[0]!r} is not connected to the root "
                                   "in :hierarchy")
        return {parent: tuple(kids) for parent, kids in children.items()}, order

    # -- helpers ----------------------------------------------------------------------------
    def vector3(self, line: int, args: list[str], what: str) -> np.ndarray:
        if len(args) != 3:
            raise self.error(line, f"wrong value count for {what} (expected 3, got {len(args)})")
        return np.array(parse_floats(args, self.path, line, what))
