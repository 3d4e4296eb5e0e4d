"""Text edits of real BVH files for the tests: turn Y-up into Z-up, rescale, drop frames, rename.

Each edit rewrites the file as an exporter would (offsets, channel names and frame rows), so
the reader sees a genuinely different file, not a patched ``Motion``.
"""
from __future__ import annotations

from pathlib import Path

# Turning Y-up into Z-up by A: (x, y, z) -> (x, -z, y). A local rotation R becomes A R A^T:
# a rotation about X stays one, about Y becomes one about Z, about Z one about Y by -angle.
# Positions: x stays, the new z is the old y, the new y is minus the old z.
_Z_UP_CHANNELS = {"Xposition": ("Xposition", 1.0), "Yposition": ("Zposition", 1.0),
                  "Zposition": ("Yposition", -1.0), "Xrotation": ("Xrotation", 1.0),
                  "Yrotation": ("Zrotation", 1.0), "Zrotation": ("Yrotation", -1.0)}


def _split(path: Path) -> tuple[list[str], list[str], str]:
    text = path.read_bytes().decode("latin-1")
    newline = "\r\n" if "\r\n" in text else "\n"
    lines = text.replace("\r\n", "\n").split("\n")
    motion = next(k for k, line in enumerate(lines) if line.strip() == "MOTION")
    return lines[:motion], lines[motion:], newline


def _number(value: float) -> str:
    return repr(float(value))


def z_up_scaled(source: Path, target: Path, scale: float) -> Path:
    """Write ``source`` turned from Y-up to Z-up, with lengths multiplied by ``scale``."""
    hierarchy, motion, newline = _split(source)
    out, column_maps = [], []
    for line in hierarchy:
        words = line.split()
        indent = line[:len(line) - len(line.lstrip())]
        if words[:1] == ["OFFSET"]:
            x, y, z = (float(w) * scale for w in words[1:4])
            line = f"{indent}OFFSET {_number(x)} {_number(-z)} {_number(y)}"
        elif words[:1] == ["CHANNELS"]:
            renamed = [_Z_UP_CHANNELS[name] for name in words[2:]]
            column_maps += [(sign * (scale if name.endswith("position") else 1.0))
                            for name, sign in renamed]
            line = f"{indent}CHANNELS {words[1]} " + " ".join(name for name, _ in renamed)
        out.append(line)
    out += motion[:3]
    for row in motion[3:]:
        if row.strip():
            values = [float(w) * factor for w, factor in zip(row.split(), column_maps, strict=True)]
            out.append(" ".join(map(_number, values)))
    target.write_bytes((newline.join(out) + newline).encode("latin-1"))
    return target


def every_kth_frame(source: Path, target: Path, k: int) -> Path:
    """Write ``source`` keeping frames 0, k, 2k, ... with the frame time multiplied by ``k``."""
    hierarchy, motion, newline = _split(source)
    rows = [row for row in motion[3:] if row.strip()][::k]
    frame_time = float(motion[2].split(":")[1]) * k
    out = hierarchy + ["MOTION", f"Frames: {len(rows)}", f"Frame Time: {frame_time!r}"] + rows
    target.write_bytes((newline.join(out) + newline).encode("latin-1"))
    return target


def renamed_joints(source: Path, target: Path, names: dict[str, str]) -> Path:
    """Write ``source`` with its ``ROOT``/``JOINT`` names replaced through ``names``."""
    hierarchy, motion, newline = _split(source)
    out = []
    for line in hierarchy:
        words = line.split()
        if words[:1] in (["ROOT"], ["JOINT"]) and words[1] in names:
            line = line.replace(words[1], names[words[1]])
        out.append(line)
    target.write_bytes((newline.join(out + motion)).encode("latin-1"))
    return target
