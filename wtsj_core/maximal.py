"""Maximal extraction (the role of paper Alg. 4): drop connections dominated by another one.

Connections are rows ``(p_start, p_end, q_start, q_end)``. Sorted by ``(p_start, q_start,
-p_end, -q_end)`` (duplicates removed), every dominator of a row comes before it, so one sweep with
a 2-D Fenwick tree over ``(q_start, -p_end)`` holding the largest ``q_end`` answers "is there an
earlier row with ``q_start' <= q_start``, ``p_end' >= p_end`` and ``q_end' >= q_end``" in
``O(log^2)``. O(k log k + nx * ny) memory/time, with a pairwise fallback for huge coordinate sets.
"""
from __future__ import annotations

import numba
import numpy as np

_FENWICK_CELL_LIMIT = 1 << 23


@numba.njit(cache=True)
def _maximal_fenwick(rows, q_rank, p_rank, nx, ny):
    k = rows.shape[0]
    tree = np.full((nx + 1, ny + 1), -1, dtype=np.int64)
    keep = np.zeros(k, dtype=np.bool_)
    for t in range(k):
        best = -1
        x = q_rank[t] + 1
        while x > 0:
            y = p_rank[t] + 1
            while y > 0:
                if tree[x, y] > best:
                    best = tree[x, y]
                y -= y & (-y)
            x -= x & (-x)
        keep[t] = best < rows[t, 3]
        x = q_rank[t] + 1
        while x <= nx:
            y = p_rank[t] + 1
            while y <= ny:
                if tree[x, y] < rows[t, 3]:
                    tree[x, y] = rows[t, 3]
                y += y & (-y)
            x += x & (-x)
    return keep


@numba.njit(cache=True)
def maximal_pairwise(rows):
    """Mark the maximal rows of sorted connections by pairwise comparison (the O(k^2) fallback).

    Parameters
    ----------
    rows : numpy.ndarray
        ``(k, 4)`` int64 ``(p_start, p_end, q_start, q_end)`` in the order
        :func:`maximal_connections` sorts them (a dominating row comes before the rows it dominates).

    Returns
    -------
    numpy.ndarray
        ``(k,)`` bool: True for rows no earlier kept row dominates.
    """
    # Compare each row with the maximal rows found so far (they come earlier).
    k = rows.shape[0]
    keep = np.zeros(k, dtype=np.bool_)
    kept = np.empty(k, dtype=np.int64)
    n_kept = 0
    for t in range(k):
        dominated = False
        for s in range(n_kept):
            u = kept[s]
            if rows[u, 2] <= rows[t, 2] and rows[u, 1] >= rows[t, 1] and rows[u, 3] >= rows[t, 3]:
                dominated = True
                break
        if not dominated:
            keep[t] = True
            kept[n_kept] = t
            n_kept += 1
    return keep


def maximal_connections(rows) -> np.ndarray:
    """Keep the connections that no other connection dominates.

    Parameters
    ----------
    rows : array_like
        ``(k, 4)`` integers ``(p_start, p_end, q_start, q_end)``; duplicates allowed.

    Returns
    -------
    numpy.ndarray
        ``(r, 4)`` int64, the maximal rows without duplicates, sorted by
        ``(p_start, q_start, p_end, q_end)``.
    """
    rows = np.asarray(rows, dtype=np.int64).reshape(-1, 4)
    if rows.shape[0] == 0:
        return rows.copy()
    order = np.lexsort((-rows[:, 3], -rows[:, 1], rows[:, 2], rows[:, 0]))
    rows = rows[order]
    distinct = np.ones(rows.shape[0], dtype=bool)
    distinct[1:] = (rows[1:] != rows[:-1]).any(axis=1)
    rows = np.ascontiguousarray(rows[distinct])
    q_values, q_rank = np.unique(rows[:, 2], return_inverse=True)
    p_values, p_rank = np.unique(-rows[:, 1], return_inverse=True)
    nx, ny = len(q_values), len(p_values)
    if nx * ny <= _FENWICK_CELL_LIMIT:
        keep = _maximal_fenwick(rows, q_rank.astype(np.int64), p_rank.astype(np.int64), nx, ny)
    else:
        keep = maximal_pairwise(rows)
    kept = rows[keep]
    final = np.lexsort((kept[:, 3], kept[:, 1], kept[:, 2], kept[:, 0]))
    return kept[final]
