"""Reading a text motion file into lines, and checked number conversion with file/line context."""
from __future__ import annotations

from os import PathLike
from pathlib import Path

import numpy as np

from .errors import MocapParseError


def read_lines(path: str | PathLike[str]) -> list[str]:
    """Read a motion file as a list of lines without terminators (LF or CRLF).

    Parameters
    ----------
    path : str or path-like
        The file.

    Returns
    -------
    list of str
        Line ``k`` of the file (1-based) is element ``k - 1``.

    Raises
    ------
    MocapParseError
        If the file is empty or holds only whitespace.
    """
    data = Path(path).read_bytes()
    if not data.strip():
        raise MocapParseError(path, 1, "empty file")
    # The formats are ASCII; latin-1 maps every byte, so stray bytes surface as bad tokens.
    return data.decode("latin-1").replace("\r\n", "\n").split("\n")


def parse_float(token: str, path: str | PathLike[str], line: int, what: str) -> float:
    """Convert one token to a finite float.

    Parameters
    ----------
    token : str
        The text to convert.
    path : str or path-like
        File, for the error message.
    line : int
        1-based line number, for the error message.
    what : str
        What the number is (e.g. ``"bone 'lfemur'"``), for the error message.

    Returns
    -------
    float

    Raises
    ------
    MocapParseError
        If the token is not a number, or is NaN or infinite.
    """
    try:
        value = float(token)
    except ValueError:
        raise MocapParseError(path, line, f"non-numeric value {token!r} for {what}") from None
    if not np.isfinite(value):
        raise MocapParseError(path, line, f"non-finite value {token!r} for {what}")
    return value


def parse_floats(tokens: list[str], path: str | PathLike[str], line: int, what: str) -> list[float]:
    """Convert tokens to finite floats (see :func:`parse_float`).

    Parameters
    ----------
    tokens : list of str
        The texts to convert.
    path, line, what
        Context for the error message, as in :func:`parse_float`.

    Returns
    -------
    list of float
    """
    return [parse_float(token, path, line, what) for token in tokens]
