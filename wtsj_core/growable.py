"""Tiny helpers for growable int arrays inside numba kernels (capacity doubling)."""
from __future__ import annotations

import numba
import numpy as np


@numba.njit(cache=True, nogil=True)
def _append_row4(out, count, a, b, c, d):
    # Returns the (possibly reallocated) array; the caller keeps the count.
    if count == out.shape[0]:
        bigger = np.empty((2 * out.shape[0] + 16, 4), dtype=out.dtype)
        bigger[:count] = out[:count]
        out = bigger
    out[count, 0] = a
    out[count, 1] = b
    out[count, 2] = c
    out[count, 3] = d
    return out


@numba.njit(cache=True, nogil=True)
def _ensure_capacity(arr, needed):
    if needed <= arr.shape[0]:
        return arr
    size = arr.shape[0]
    while size < needed:
        size = 2 * size + 16
    bigger = np.empty(size, dtype=arr.dtype)
    bigger[: arr.shape[0]] = arr
    return bigger
