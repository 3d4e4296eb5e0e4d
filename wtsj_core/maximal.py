"""Maximal extraction (the role of paper Alg. 4): drop connections dominated by another one.

Connections are rows ``(p_start, p_end, q_start, q_end)``. Sorted by ``(p_start, q_start,
-p_end, -q_end)`` (duplicates removed), every dominator of a row comes before it, so one sweep with
a 2-D Fenwick tree over ``(q_start, -p_end)`` holding the largest ``q_end`` answers "is there an
earlier row with ``q_start' <= q_start``, ``p_end' >= p_end`` and ``q_end' >= q_end``" in
``O(log^2)``. O(k log k + nx * ny) memory/time, with a pairwise fallback for huge coordinate sets.
:func:`maximal_sweep` does it all compiled, first dropping the rows dominated by a row of their
own start (a flood's closed rows share few starts); :func:`maximal_connections` is the same rule
in numpy, sorted, for any coordinates.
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


_KEY_SIDE = 1 << 15  # coordinates below this pack into one int64 sort key (4 x 15 bits)


@numba.njit(cache=True, nogil=True)
def _dense_ranks(values, side):
    # Each value's rank among the distinct values (all in 0 .. side - 1), and how many there are.
    rank = np.zeros(side, dtype=np.int64)
    for t in range(values.shape[0]):
        rank[values[t]] = 1
    count = 0
    for v in range(side):
        if rank[v]:
            rank[v] = count
            count += 1
    out = np.empty(values.shape[0], dtype=np.int64)
    for t in range(values.shape[0]):
        out[t] = rank[values[t]]
    return out, count


@numba.njit(cache=True, nogil=True)
def maximal_sweep(rows, cell_limit):
    """Maximal distinct rows by one sort and a Fenwick sweep, compiled (the engine of :func:`maximal_rows`).

    Parameters
    ----------
    rows : numpy.ndarray
        ``(k, 4)`` int64 ``(p_start, p_end, q_start, q_end)``, non-negative; duplicates allowed.
    cell_limit : int
        Largest Fenwick grid (distinct ``q_start`` x distinct ``p_end``); above it the sorted
        rows are compared pairwise.

    Returns
    -------
    tuple
        ``(kept, True)`` with the maximal distinct rows sorted by ``(p_start, q_start, -p_end,
        -q_end)``, or ``(anything, False)`` when a coordinate is negative or ``>= 2**15`` (no
        packed key).
    """
    k = rows.shape[0]
    top = 0
    low = 0
    for t in range(k):
        for c in range(4):
            top = max(top, rows[t, c])
            low = min(low, rows[t, c])
    if top >= _KEY_SIDE or low < 0:
        return rows[:0].copy(), False
    side = top + 1
    key = np.empty(k, dtype=np.int64)
    for t in range(k):
        key[t] = ((rows[t, 0] * side + rows[t, 2]) * side + (top - rows[t, 1])) * side + (top - rows[t, 3])
    order = np.argsort(key)
    # Sorted, without duplicates, and without the rows another row of the same start dominates:
    # within a start, rows come by p_end descending, so a row whose q_end is no larger than an
    # earlier one's is dominated by it. Dropping a dominated row changes nothing else, since
    # whatever it dominates its dominator dominates too.
    kept = np.empty((k, 4), dtype=np.int64)
    n = 0
    for s in range(k):
        t = order[s]
        if s > 0 and key[t] == key[order[s - 1]]:
            continue
        if n > 0 and kept[n - 1, 0] == rows[t, 0] and kept[n - 1, 2] == rows[t, 2] and rows[t, 3] <= kept[n - 1, 3]:
            continue  # the last kept row has this start and the largest q_end of it so far
        kept[n, 0], kept[n, 1], kept[n, 2], kept[n, 3] = rows[t, 0], rows[t, 1], rows[t, 2], rows[t, 3]
        n += 1
    kept = kept[:n]
    # Ranks of q_start ascending and of p_end descending, for the Fenwick grid.
    q_rank, nx = _dense_ranks(kept[:, 2], side)
    p_rank, ny = _dense_ranks(top - kept[:, 1], side)
    if nx * ny <= cell_limit:
        keep = _maximal_fenwick(kept, q_rank, p_rank, nx, ny)
    else:
        keep = maximal_pairwise(kept)
    m = 0
    for t in range(n):
        if keep[t]:
            kept[m] = kept[t]
            m += 1
    return kept[:m].copy(), True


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
    if rows.shape[0]:
        kept, done = maximal_sweep(np.ascontiguousarray(rows, dtype=np.int64), _FENWICK_CELL_LIMIT)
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
