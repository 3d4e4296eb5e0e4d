"""Precomputed feature matrices stored as ``.npy`` files (e.g. a synthetic library or a query)."""
from __future__ import annotations

from pathlib import Path

import numpy as np

FEATURE_SUFFIX = ".npy"


def read_feature_file(path: str | Path) -> np.ndarray:
    """Load a ``.npy`` feature matrix, checked: 2-D, numeric, finite, at least one frame.

    Parameters
    ----------
    path : str or Path

    Returns
    -------
    numpy.ndarray
        ``(n_frames, d)`` float32.

    Raises
    ------
    ValueError
        With the file name and the reason.
    """
    try:
        arr = np.load(path, allow_pickle=False)
    except (OSError, ValueError) as exc:
        raise ValueError(f"{Path(path).name}: not a readable .npy array ({exc})") from None
    if arr.ndim != 2 or arr.shape[0] == 0 or not np.issubdtype(arr.dtype, np.number):
        raise ValueError(f"{Path(path).name}: expected a non-empty 2-D numeric array, got {arr.dtype} {arr.shape}")
    bad = ~np.isfinite(arr).all(axis=1)
    if bad.any():
        raise ValueError(f"{Path(path).name}: frame {int(np.flatnonzero(bad)[0])} is not finite")
    return arr.astype(np.float32)
