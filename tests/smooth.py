"""Smooth random multi-dimensional sequences with planted time-warped matches, for tests."""
from __future__ import annotations

import numpy as np

from wtsj_core import resample_frames


def random_walk(rng, length, dim, step=0.02):
    """A smooth walk in [0, 1]^dim: cumulative Gaussian steps reflected at the walls."""
    x = 0.5 + np.cumsum(rng.normal(0.0, step, size=(length, dim)), axis=0)
    x = np.abs(x) % 2.0
    return np.where(x > 1.0, 2.0 - x, x)


def plant(rng, P, Q, length, scale, jitter=0.005):
    """Copy a random segment of P into Q, resampled by ``scale`` (time warp) with jitter."""
    m, n = len(P), len(Q)
    length = min(length, m - 1)
    a = int(rng.integers(0, m - length))
    warped = int(round(length * scale))
    warped = min(warped, n - 1)
    b = int(rng.integers(0, n - warped))
    src = np.linspace(a, a + length - 1, warped)
    segment = resample_frames(P, src)
    Q = Q.copy()
    Q[b : b + warped] = np.clip(segment + rng.normal(0.0, jitter, segment.shape), 0.0, 1.0)
    return Q
