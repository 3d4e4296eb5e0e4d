"""Linear resampling of a sequence of frames at fractional frame positions."""
from __future__ import annotations

import numpy as np


def resample_frames(frames, positions) -> np.ndarray:
    """Interpolate frames linearly at fractional positions.

    Parameters
    ----------
    frames : array_like
        ``(n, d)`` frames (1-D means ``d = 1``), ``n >= 1``.
    positions : array_like of float
        Frame positions in ``[0, n - 1]``; ``2.25`` is a quarter of the way from frame 2 to 3.

    Returns
    -------
    numpy.ndarray
        ``(len(positions), d)`` float64 frames.

    Raises
    ------
    ValueError
        If ``frames`` is empty or a position lies outside ``[0, n - 1]`` or is not finite.
    """
    X = np.asarray(frames, dtype=np.float64)
    if X.ndim == 1:
        X = X.reshape(-1, 1)
    if X.ndim != 2 or X.shape[0] == 0:
        raise ValueError(f"frames must be a non-empty (n, d) array, got shape {X.shape}")
    pos = np.asarray(positions, dtype=np.float64).reshape(-1)
    last = X.shape[0] - 1
    if pos.size and not (np.isfinite(pos).all() and pos.min() >= 0 and pos.max() <= last):
        raise ValueError(f"positions must lie in [0, {last}]")
    lo = np.minimum(np.floor(pos).astype(np.int64), last)
    hi = np.minimum(lo + 1, last)
    frac = (pos - lo)[:, None]
    return X[lo] * (1.0 - frac) + X[hi] * frac
