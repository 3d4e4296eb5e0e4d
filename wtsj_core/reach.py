"""Forward reach bounds: for every node, the largest row and column any of its successors reaches.

A node v can lie on an l-connection that starts at open node a only if
``max_row[v] >= a.i + l - 1`` and ``max_col[v] >= a.j + l - 1``; refinement uses this to drop
floods (and sky-list entries) that can no longer reach score l. Dropping is safe: whatever a
dropped open node dominates fails the same test.
"""
from __future__ import annotations

import numba
import numpy as np


@numba.njit(cache=True, nogil=True)
def reach_bounds(A):
    """Reach bounds of every node of ``A``: ``(max_row, max_col)``, ``(h, w)`` int32, -1 off the nodes."""
    h, w = A.shape
    max_row = np.full((h, w), -1, dtype=np.int32)
    max_col = np.full((h, w), -1, dtype=np.int32)
    for i in range(h - 1, -1, -1):
        for j in range(w - 1, -1, -1):
            if not A[i, j]:
                continue
            best_i = i
            best_j = j
            if i + 1 < h and A[i + 1, j]:
                best_i = max(best_i, max_row[i + 1, j])
                best_j = max(best_j, max_col[i + 1, j])
            if j + 1 < w and A[i, j + 1]:
                best_i = max(best_i, max_row[i, j + 1])
                best_j = max(best_j, max_col[i, j + 1])
            if i + 1 < h and j + 1 < w and A[i + 1, j + 1]:
                best_i = max(best_i, max_row[i + 1, j + 1])
                best_j = max(best_j, max_col[i + 1, j + 1])
            max_row[i, j] = best_i
            max_col[i, j] = best_j
    return max_row, max_col


@numba.njit(cache=True, nogil=True)
def reach_and_opens(A, l):
    """One backward pass: reach bounds, startable open nodes and the node count of a region.

    Parameters
    ----------
    A : numpy.ndarray
        C-contiguous uint8 0/1 matching matrix of the region.
    l : int
        Minimum score, ``>= 1``.

    Returns
    -------
    tuple
        ``(max_row, max_col, opens, nodes)``: ``(h + 1, w + 1)`` int32 bounds (-1 off the nodes
        and on the padding row and column), ``(k, 2)`` int64 open nodes that can start an
        l-connection sorted by ``(i + j, i)``, and the number of nodes.
    """
    h, w = A.shape
    max_row = np.empty((h + 1, w + 1), dtype=np.int32)
    max_col = np.empty((h + 1, w + 1), dtype=np.int32)
    max_row[h, :] = -1
    max_col[h, :] = -1
    # An open node has no left neighbour, so a row holds at most (w + 1) // 2 of them; the buffer
    # is only virtual memory until written.
    found = np.empty((max(0, h - l + 1) * ((max(0, w - l + 1) + 1) // 2), 2), dtype=np.int64)
    count = 0
    nodes = 0
    for i in range(h - 1, -1, -1):
        # Branch-free: off-node entries are -1, so a node's bound is the max over all three
        # successors; the right neighbour's bound is carried in a local, not re-read from memory.
        max_row[i, w] = -1
        max_col[i, w] = -1
        row_i = np.int32(i)
        right_r = np.int32(-1)
        right_c = np.int32(-1)
        diag_r = max_row[i + 1, w]
        diag_c = max_col[i + 1, w]
        for j in range(w - 1, -1, -1):
            down_r = max_row[i + 1, j]
            down_c = max_col[i + 1, j]
            best_i = max(max(row_i, down_r), max(diag_r, right_r))
            best_j = max(max(np.int32(j), down_c), max(diag_c, right_c))
            on = A[i, j] != 0
            nodes += on
            right_r = best_i if on else np.int32(-1)
            right_c = best_j if on else np.int32(-1)
            max_row[i, j] = right_r
            max_col[i, j] = right_c
            diag_r = down_r
            diag_c = down_c
        if i <= h - l:
            reach_row = i + l - 1
            for j in range(w - l + 1):
                if max_row[i, j] >= reach_row and max_col[i, j] >= j + l - 1 and _is_open(A, i, j):
                    found[count, 0] = i
                    found[count, 1] = j
                    count += 1
    keys = np.empty(count, dtype=np.int64)
    for k in range(count):
        keys[k] = (found[k, 0] + found[k, 1]) * h + found[k, 0]
    order = np.argsort(keys)
    opens = np.empty((count, 2), dtype=np.int64)
    for k in range(count):
        opens[k, 0] = found[order[k], 0]
        opens[k, 1] = found[order[k], 1]
    return max_row, max_col, opens, nodes


@numba.njit(cache=True, nogil=True)
def _is_closed(A, i, j):
    h, w = A.shape
    if i + 1 < h and A[i + 1, j]:
        return False
    if j + 1 < w and A[i, j + 1]:
        return False
    if i + 1 < h and j + 1 < w and A[i + 1, j + 1]:
        return False
    return True


@numba.njit(cache=True, nogil=True)
def _is_open(A, i, j):
    if i > 0 and A[i - 1, j]:
        return False
    if j > 0 and A[i, j - 1]:
        return False
    if i > 0 and j > 0 and A[i - 1, j - 1]:
        return False
    return True
