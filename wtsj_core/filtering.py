"""Filtering step (paper Alg. 1, derived from Lemma 4.1): candidate regions of a matching matrix.

Every row and every column of the sub-matrix spanned by a connection holds a node (Lemma 4.1), so
an l-connection lies inside a run of >= l consecutive non-empty rows and a run of >= l consecutive
non-empty columns. Regions are split recursively until one has no empty row or column; the final
regions are pairwise disjoint and every l-connection lies inside exactly one of them.

Rows and columns may carry weights (frames per block, for block-wise matrices): a run qualifies when
its weights sum to at least ``l``.
"""
from __future__ import annotations

import numba
import numpy as np

from .validation import check_l, check_matrix


@numba.njit(cache=True, nogil=True)
def _runs(flags, weights, start, l, out):
    # Writes (first, last) of each run of non-zero flags whose weight sum >= l; returns the count.
    count = 0
    k = 0
    size = flags.shape[0]
    while k < size:
        if flags[k] == 0:
            k += 1
            continue
        first = k
        total = 0
        while k < size and flags[k] != 0:
            total += weights[start + k]
            k += 1
        if total >= l:
            out[count, 0] = start + first
            out[count, 1] = start + k - 1
            count += 1
    return count


@numba.njit(cache=True, nogil=True)
def _candidate_regions(M, l, row_weights, col_weights):
    m, n = M.shape
    stack = [(0, m - 1, 0, n - 1)]
    found = []
    row_runs = np.empty((m, 2), dtype=np.int64)
    col_runs = np.empty((n, 2), dtype=np.int64)
    while len(stack) > 0:
        r0, r1, c0, c1 = stack.pop()
        h = r1 - r0 + 1
        w = c1 - c0 + 1
        row_flags = np.zeros(h, dtype=np.uint8)
        col_flags = np.zeros(w, dtype=np.uint8)
        for i in range(h):
            row = M[r0 + i, c0 : c1 + 1]
            seen = np.uint8(0)
            for j in range(w):  # branch-free so that it vectorizes
                seen |= row[j]
                col_flags[j] |= row[j]
            row_flags[i] = seen
        n_rows = _runs(row_flags, row_weights, r0, l, row_runs)
        n_cols = _runs(col_flags, col_weights, c0, l, col_runs)
        if n_rows == 0 or n_cols == 0:
            continue
        if (
            n_rows == 1 and n_cols == 1
            and row_runs[0, 0] == r0 and row_runs[0, 1] == r1
            and col_runs[0, 0] == c0 and col_runs[0, 1] == c1
        ):
            found.append((r0, r1, c0, c1))
            continue
        for a in range(n_rows):
            for b in range(n_cols):
                stack.append((row_runs[a, 0], row_runs[a, 1], col_runs[b, 0], col_runs[b, 1]))
    result = np.empty((len(found), 4), dtype=np.int64)
    for k in range(len(found)):
        result[k, 0], result[k, 1], result[k, 2], result[k, 3] = found[k]
    return result


def candidate_regions(M, l, *, row_weights=None, col_weights=None) -> np.ndarray:
    """Find the candidate regions of a matching matrix that may hold l-connections.

    Parameters
    ----------
    M : array_like
        2-D boolean matching matrix (rows = P, columns = Q).
    l : int
        Minimum score of a connection, ``>= 1``.
    row_weights, col_weights : array_like of int, optional
        Length each row/column stands for (default 1 each); a run needs a weight sum ``>= l``.

    Returns
    -------
    numpy.ndarray
        ``(k, 4)`` int64 rows ``(row_first, row_last, col_first, col_last)``, inclusive, sorted;
        pairwise disjoint; none has an empty row or column.
    """
    M = check_matrix(M)
    l = check_l(l)
    m, n = M.shape
    rw = np.ones(m, dtype=np.int64) if row_weights is None else _weights(row_weights, m, "row")
    cw = np.ones(n, dtype=np.int64) if col_weights is None else _weights(col_weights, n, "col")
    return _sorted_regions(_candidate_regions(M, l, rw, cw))


def _weights(values, size: int, axis: str) -> np.ndarray:
    arr = np.asarray(values)
    if arr.shape != (size,) or not np.issubdtype(arr.dtype, np.integer) or (arr < 1).any():
        raise ValueError(f"{axis}_weights must be {size} positive integers")
    return np.ascontiguousarray(arr, dtype=np.int64)


def _sorted_regions(regions: np.ndarray) -> np.ndarray:
    order = np.lexsort((regions[:, 2], regions[:, 0]))
    return regions[order]


def whole_matrix_region(M: np.ndarray) -> np.ndarray:
    """Return the single region covering all of ``M`` (the 'no filtering' switch)."""
    m, n = M.shape
    return np.array([[0, m - 1, 0, n - 1]], dtype=np.int64)
