"""Argument checks shared by the public functions: clear ``ValueError`` messages, never NaN."""
from __future__ import annotations

import numbers

import numpy as np


def check_sequence(X, name: str) -> np.ndarray:
    """Validate one time series and return it as a C-contiguous float64 ``(length, d)`` array.

    Parameters
    ----------
    X : array_like
        Frames of the sequence, ``(length, d)``; a 1-D array is taken as ``d = 1``.
    name : str
        Name used in error messages (``"P"`` or ``"Q"``).

    Returns
    -------
    numpy.ndarray
        The frames as float64.

    Raises
    ------
    ValueError
        If the sequence is empty, not 1-D/2-D, non-numeric, or has a NaN/inf frame.
    """
    try:
        arr = np.asarray(X)
    except Exception as exc:  # ragged lists and the like
        raise ValueError(f"{name} is not an array of numbers: {exc}") from None
    if arr.dtype == object or not (np.issubdtype(arr.dtype, np.number) or arr.dtype == bool):
        raise ValueError(f"{name} must hold numbers, got dtype {arr.dtype}")
    if arr.ndim == 1:
        arr = arr.reshape(-1, 1)
    if arr.ndim != 2:
        raise ValueError(f"{name} must be 1-D or 2-D (frames x features), got {arr.ndim}-D")
    if arr.shape[0] == 0:
        raise ValueError(f"{name} is empty (0 frames)")
    if arr.shape[1] == 0:
        raise ValueError(f"{name} has frames with 0 features")
    arr = np.ascontiguousarray(arr, dtype=np.float64)
    if not np.isfinite(arr.reshape(-1)).all():  # the common case in one pass; the frames only on failure
        finite = np.isfinite(arr).all(axis=1)
        bad = int(np.flatnonzero(~finite)[0])
        kind = "NaN" if np.isnan(arr[bad]).any() else "inf"
        raise ValueError(f"{name} frame {bad} contains {kind} ({int((~finite).sum())} bad frames in all)")
    return arr


def check_frames(X, name: str) -> np.ndarray:
    """Validate one time series as :func:`check_sequence` does, keeping float32 frames as float32.

    Stored features are float32, and their float64 values are exactly the float32 ones, so a
    reader that only needs to check or index them can skip the conversion (and its memory).

    Parameters
    ----------
    X : array_like
        Frames of the sequence, ``(length, d)``.
    name : str
        Name used in error messages.

    Returns
    -------
    numpy.ndarray
        C-contiguous ``(length, d)`` frames: float32 if ``X`` is float32, else float64.

    Raises
    ------
    ValueError
        As :func:`check_sequence`.
    """
    if isinstance(X, np.ndarray) and X.dtype == np.float32 and X.ndim == 2 and X.shape[0] and X.shape[1]:
        arr = np.ascontiguousarray(X)
        if np.isfinite(arr.reshape(-1)).all():
            return arr
    return check_sequence(X, name)  # float64, or the error that names the first bad frame


def check_pair(P, Q) -> tuple[np.ndarray, np.ndarray]:
    """Validate two sequences and check that their frames have the same dimension.

    Parameters
    ----------
    P, Q : array_like
        The two sequences, ``(m, d)`` and ``(n, d)``.

    Returns
    -------
    tuple of numpy.ndarray
        ``(P, Q)`` as float64 arrays.
    """
    P = check_sequence(P, "P")
    Q = check_sequence(Q, "Q")
    if P.shape[1] != Q.shape[1]:
        raise ValueError(f"P and Q frames differ in dimension: {P.shape[1]} vs {Q.shape[1]}")
    return P, Q


def check_eps(eps) -> float:
    """Return ``eps`` as a float after checking it is a finite number >= 0."""
    if isinstance(eps, bool) or not isinstance(eps, numbers.Real):
        raise ValueError(f"eps must be a real number, got {eps!r}")
    eps = float(eps)
    if not np.isfinite(eps) or eps < 0:
        raise ValueError(f"eps must be finite and >= 0, got {eps}")
    return eps


def check_l(l) -> int:
    """Return ``l`` as an int after checking it is an integer >= 1."""
    if isinstance(l, bool) or not isinstance(l, numbers.Integral):
        raise ValueError(f"l must be an integer, got {l!r}")
    if l < 1:
        raise ValueError(f"l must be >= 1, got {l}")
    return int(l)


def check_delta(delta) -> float:
    """Return the block radius ``delta`` as a float after checking it is a finite number > 0."""
    if isinstance(delta, bool) or not isinstance(delta, numbers.Real):
        raise ValueError(f"delta must be a number > 0, got {delta!r}")
    delta = float(delta)
    if not np.isfinite(delta) or delta <= 0:
        raise ValueError(f"delta must be finite and > 0, got {delta}")
    return delta


def check_matrix(M) -> np.ndarray:
    """Validate an epsilon-matching matrix and return it as C-contiguous uint8 (0/1).

    Parameters
    ----------
    M : array_like
        2-D array, rows = P and columns = Q, of booleans (or numbers that are all 0 or 1).

    Returns
    -------
    numpy.ndarray
        The matrix as uint8.

    Raises
    ------
    ValueError
        If ``M`` is not 2-D, is empty, or holds values other than 0/1/True/False.
    """
    arr = np.asarray(M)
    if arr.ndim != 2:
        raise ValueError(f"M must be 2-D (rows = P, columns = Q), got {arr.ndim}-D")
    if arr.shape[0] == 0 or arr.shape[1] == 0:
        raise ValueError(f"M is empty, shape {arr.shape}")
    if arr.dtype == bool:
        return np.ascontiguousarray(arr, dtype=np.uint8)
    if not np.issubdtype(arr.dtype, np.number) or np.issubdtype(arr.dtype, np.complexfloating):
        raise ValueError(f"M must be boolean, got dtype {arr.dtype}")
    ones = arr == 1
    if not (ones | (arr == 0)).all():
        raise ValueError("M must be boolean: it holds values other than 0 and 1")
    return np.ascontiguousarray(ones, dtype=np.uint8)
