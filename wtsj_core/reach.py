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
def last_node_at_or_before(a_row, j):
    """Return the largest column ``<= j`` where the uint8 row ``a_row`` is nonzero, or -1 (``j < len(a_row)``).

    Gaps between runs are skipped eight cells at a time (the compiler reads them as one word).
    """
    while j >= 7:
        word = np.uint8(0)
        for k in range(8):
            word |= a_row[np.uint64(j - k)]
        if word != 0:
            break
        j -= 8
    while j >= 0 and a_row[np.uint64(j)] == 0:
        j -= 1
    return j


@numba.njit(cache=True, nogil=True)
def first_node_from(a_row, j, last):
    """Return the smallest column in ``j .. last`` where the uint8 row ``a_row`` is nonzero, else ``max(j, last + 1)``.

    ``j >= 0`` and ``last`` a column of the row; gaps are skipped eight cells at a time.
    """
    while j + 7 <= last:
        word = np.uint8(0)
        for k in range(8):
            word |= a_row[np.uint64(j + k)]
        if word != 0:
            break
        j += 8
    while j <= last and a_row[np.uint64(j)] == 0:
        j += 1
    return j


@numba.njit(cache=True, nogil=True)
def reach_and_opens(A, l):
    """One backward pass over the runs of nodes: reach bounds, startable open nodes, node count.

    Parameters
    ----------
    A : numpy.ndarray
        C-contiguous uint8 0/1 matching matrix of the region.
    l : int
        Minimum score, ``>= 1``.

    Returns
    -------
    tuple
        ``(bounds, opens, nodes)``: ``(h, w, 2)`` int32 bounds, ``bounds[i, j] = (max_row,
        max_col)`` of node ``(i, j)``, defined on the nodes only (off the nodes they are not
        written: readers look at nodes), ``(k, 2)`` int64 open nodes that can start an
        l-connection sorted by ``(i + j, i)``, and the number of nodes.
    """
    h, w = A.shape
    bounds = np.empty((h, w, 2), dtype=np.int32)  # a node's two bounds side by side: one cache line
    # An open node has no left neighbour, so a row holds at most (w + 1) // 2 of them; the buffer
    # is only virtual memory until written.
    found = np.empty((max(0, h - l + 1) * ((max(0, w - l + 1) + 1) // 2), 2), dtype=np.int64)
    count = 0
    nodes = 0
    minus = np.int32(-1)
    no_row = np.zeros(w, dtype=np.uint8)  # below the last row: no nodes
    for i in range(h - 1, -1, -1):
        # Only the nodes are visited, run by run from the right: a node's successors are its right
        # neighbour in the run (its bound carried in a local) and the nodes below it, which the
        # row below (already done) holds; off-node cells are never read.
        a_row = A[i]
        b_row = bounds[i]
        below = i + 1 < h
        a_next = A[i + 1] if below else no_row
        b_next = bounds[i + 1] if below else b_row  # never read where a_next is 0
        row_i = np.int32(i)
        j = w - 1
        while j >= 0:
            if a_row[np.uint64(j)] == 0:
                j = last_node_at_or_before(a_row, j - 1)
                continue
            # A run of nodes ends at column j.
            right_r = minus
            right_c = minus
            if j + 1 < w and a_next[np.uint64(j + 1)]:
                diag_r = b_next[np.uint64(j + 1), 0]
                diag_c = b_next[np.uint64(j + 1), 1]
            else:
                diag_r = minus
                diag_c = minus
            e = j
            while j >= 0 and a_row[np.uint64(j)] != 0:
                j -= 1
            # The run is columns s..e; s is the only node of it without a left neighbour.
            s = j + 1
            nodes += e - s + 1
            for t in range(e, s - 1, -1):
                u = np.uint64(t)  # unsigned: numba adds no negative-index wraparound
                below_on = a_next[u] != 0
                down_r = b_next[u, 0] if below_on else minus
                down_c = b_next[u, 1] if below_on else minus
                right_r = max(max(row_i, down_r), max(diag_r, right_r))
                right_c = max(max(np.int32(t), down_c), max(diag_c, right_c))
                b_row[u, 0] = right_r
                b_row[u, 1] = right_c
                diag_r = down_r
                diag_c = down_c
            if (i <= h - l and s <= w - l and b_row[s, 0] >= i + l - 1 and b_row[s, 1] >= s + l - 1
                    and _is_open(A, i, s)):
                found[count, 0] = i
                found[count, 1] = s
                count += 1
    keys = np.empty(count, dtype=np.int64)
    for k in range(count):
        keys[k] = (found[k, 0] + found[k, 1]) * h + found[k, 0]
    order = np.argsort(keys)
    opens = np.empty((count, 2), dtype=np.int64)
    for k in range(count):
        opens[k, 0] = found[order[k], 0]
        opens[k, 1] = found[order[k], 1]
    return bounds, opens, nodes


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
