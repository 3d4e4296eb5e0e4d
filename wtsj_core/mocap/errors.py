"""``MocapParseError``: the one exception raised for every malformed motion-capture input."""
from __future__ import annotations

from os import PathLike
from pathlib import Path


class MocapParseError(ValueError):
    """A motion-capture file (ASF, AMC or BVH) that cannot be turned into a valid sequence.

    Parameters
    ----------
    path : str or path-like
        The offending file.
    line : int
        1-based line number the problem was found at (for problems found after parsing,
        such as non-finite features, the line where the offending frame starts).
    reason : str
        What is wrong, in a few words.

    Notes
    -----
    ``str(err)`` is one line, ``"<file name>:<line>: <reason>"``, e.g.
    ``"02_07.amc:123: wrong value count for bone 'lfemur' (expected 3, got 2)"``.
    The full path stays available as ``err.path``.
    """

    def __init__(self, path: str | PathLike[str], line: int, reason: str) -> None:
        self.path = str(path)
        self.line = int(line)
        self.reason = reason
        super().__init__(self.path, self.line, self.reason)

    def __str__(self) -> str:
        return f"{Path(self.path).name}:{self.line}: {self.reason}"

    def __reduce__(self):
        # Picklable with the three-argument constructor (Spark ships exceptions between processes).
        return (type(self), (self.path, self.line, self.reason))
