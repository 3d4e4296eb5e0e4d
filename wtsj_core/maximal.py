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


@numba.njit(cache=True, nogil=True)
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


@numba.njit(cache=True, nogil=True)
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


@numba.njit(cache=True, nogil=True)
def maximal_by_size(rows, budget):
    """Maximal rows by size order, giving up after ``budget`` comparisons (the fast path of :func:`maximal_rows`).

    Parameters
    ----------
    rows : numpy.ndarray
        ``(k, 4)`` int64 ``(p_start, p_end, q_start, q_end)``, non-negative; duplicates allowed.
    budget : int
        Most row comparisons to spend.

    Returns
    -------
    tuple
        ``(kept, True)`` with the maximal distinct rows in no particular order, or
        ``(anything, False)`` once the budget ran out.
    """
    # Rows taken by size (p_end - p_start + q_end - q_start) descending, a counting sort: a dominator
    # is at least as large, so it comes first and each row need only be compared with the kept rows
    # before it (a duplicate of a kept row counts as dominated by it). The kept row that last
    # dominated something is tried first (neighbouring rows tend to share a dominator).
    k = rows.shape[0]
    largest = 0
    for t in range(k):
        largest = max(largest, rows[t, 1] - rows[t, 0] + rows[t, 3] - rows[t, 2])
    first = np.zeros(largest + 2, dtype=np.int64)
    for t in range(k):
        first[largest - (rows[t, 1] - rows[t, 0] + rows[t, 3] - rows[t, 2]) + 1] += 1
    for s in range(1, largest + 2):
        first[s] += first[s - 1]
    order = np.empty(k, dtype=np.int64)
    for t in range(k):
        slot = largest - (rows[t, 1] - rows[t, 0] + rows[t, 3] - rows[t, 2])
        order[first[slot]] = t
        first[slot] += 1
    kept = np.empty((k, 4), dtype=np.int64)
    n_kept = 0
    last_hit = 0
    spent = 0
    for t in range(k):
        r = order[t]
        p_start, p_end, q_start, q_end = rows[r, 0], rows[r, 1], rows[r, 2], rows[r, 3]
        dominated = False
        for step in range(n_kept):
            s = last_hit + step
            if s >= n_kept:
                s -= n_kept
            if (kept[s, 0] <= p_start and kept[s, 2] <= q_start
                    and kept[s, 1] >= p_end and kept[s, 3] >= q_end):
                dominated = True
                last_hit = s
                spent += step + 1
                break
        if not dominated:
            spent += n_kept
            kept[n_kept, 0] = p_start
            kept[n_kept, 1] = p_end
            kept[n_kept, 2] = q_start
            kept[n_kept, 3] = q_end
            n_kept += 1
        if spent > budget:
            return kept[:0].copy(), False
    return kept[:n_kept].copy(), True


def maximal_rows(rows: np.ndarray) -> np.ndarray:
    """Keep the connections no other one dominates, in no particular order (the join's fast path).

    Parameters
    ----------
    rows : numpy.ndarray
        ``(k, 4)`` int64 ``(p_start, p_end, q_start, q_end)``, non-negative; duplicates allowed.

    Returns
    -------
    numpy.ndarray
        ``(r, 4)`` int64, the same rows as :func:`maximal_connections`, possibly in another order.
    """
    if rows.shape[0] and rows.min() >= 0:
        kept, done = maximal_by_size(np.ascontiguousarray(rows, dtype=np.int64), 64 * rows.shape[0] + (1 << 16))
        if done:
            return kept
    return maximal_connections(rows)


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
