"""Flooding refinement (paper Alg. 2), bit-parallel: 64 floods share one sweep.

Each startable open node gets one bit of a 64-bit label; a batch of 64 open nodes floods the
matrix together row by row, touching only reached nodes (a node's label is the OR of the labels of
its reached direct predecessors, the paper's labelling matrix E generalised to a bit set). At a
closed node the set bits are the open nodes that reach it; they become closed l-connections.

Pruning that keeps the answer exact (bounding the paper's O(r*m*n) re-expansion):
- an open node is flooded only if it can start an l-connection (``i <= h - l``, ``j <= w - l`` and
  its forward reach bounds allow score l); a flood bit is dropped at a node whose reach bounds no
  longer allow score l from that open node;
- batches run in order of ``i + j`` and each node remembers one open node of an earlier batch that
  reached it; a later flood bit whose open node that one dominates is dropped there, because every
  connection it could still find is dominated by one of the earlier open node's connections.
"""
from __future__ import annotations

import numba
import numpy as np

from .growable import _append_row4
from .reach import _is_closed, _reach_bounds, _startable_open_nodes

_BATCH = 64  # bits per label word: the most floods one sweep can carry
_ONE = np.uint64(1)
_ZERO = np.uint64(0)


@numba.njit(cache=True)
def _suffix_masks(values, order):
    # masks[k] = bits of members at sorted positions >= k (members sorted by ``values`` via order).
    nb = order.shape[0]
    masks = np.zeros(nb + 1, dtype=np.uint64)
    for k in range(nb - 1, -1, -1):
        masks[k] = masks[k + 1] | (np.uint64(1) << np.uint64(order[k]))
    return masks


@numba.njit(cache=True)
def _members_above(sorted_values, masks, threshold):
    # Bits of members whose value > threshold (binary search for the first such position).
    lo = 0
    hi = sorted_values.shape[0]
    while lo < hi:
        mid = (lo + hi) // 2
        if sorted_values[mid] > threshold:
            hi = mid
        else:
            lo = mid + 1
    return masks[lo]


@numba.njit(cache=True)
def _lowest_bit(x):
    k = 0
    while not (x >> np.uint64(k)) & np.uint64(1):
        k += 1
    return k


@numba.njit(cache=True)
def flood_region(A, l, batch=_BATCH):
    """Flooding refinement (bit-parallel Alg. 2) of one region; the unchecked kernel of ``join_matrix``.

    Parameters
    ----------
    A : numpy.ndarray
        C-contiguous uint8 0/1 matching matrix of the region (not checked).
    l : int
        Minimum score, ``>= 1``.
    batch : int
        Open nodes flooded together (at most 64, one bit each).

    Returns
    -------
    numpy.ndarray
        ``(k, 4)`` int64 closed l-connections ``(p_start, p_end, q_start, q_end)`` in region
        coordinates, a superset of the maximal ones (see :func:`wtsj_core.maximal_connections`).
    """
    h, w = A.shape
    max_row, max_col = _reach_bounds(A)
    opens = _startable_open_nodes(A, l, max_row, max_col)
    n_open = opens.shape[0]
    rep = np.full((h, w), -1, dtype=np.int32)
    out = np.empty((16, 4), dtype=np.int64)
    n_out = 0
    prev_lab = np.zeros(w + 1, dtype=np.uint64)
    cur_lab = np.zeros(w + 1, dtype=np.uint64)
    seed_lab = np.zeros(w + 1, dtype=np.uint64)
    prev_cols = np.empty(w, dtype=np.int64)
    cur_cols = np.empty(w, dtype=np.int64)
    cand = np.empty(2 * w + batch + 2, dtype=np.int64)
    for b0 in range(0, n_open, batch):
        nb = min(batch, n_open - b0)
        bi = opens[b0 : b0 + nb, 0].copy()
        bj = opens[b0 : b0 + nb, 1].copy()
        by_i = np.argsort(bi)
        by_j = np.argsort(bj)
        sorted_i = bi[by_i]
        sorted_j = bj[by_j]
        above_i = _suffix_masks(bi, by_i)
        above_j = _suffix_masks(bj, by_j)
        max_bi = sorted_i[nb - 1]
        max_bj = sorted_j[nb - 1]
        by_rc = np.argsort(bi * w + bj)  # seeds row by row, and skyline order at closed nodes
        seed_ptr = 0
        n_prev = 0
        row = bi[by_rc[0]]
        while row < h:
            # Seeds of this row, in column order.
            n_seed = 0
            seed_first = seed_ptr
            while seed_ptr < nb and bi[by_rc[seed_ptr]] == row:
                k = by_rc[seed_ptr]
                seed_lab[bj[k]] |= np.uint64(1) << np.uint64(k)
                seed_ptr += 1
                n_seed += 1
            # Candidate columns: up / up-right successors of the previous row, and seeds; sorted.
            n_cand = 0
            p = 0
            s = seed_first
            while p < 2 * n_prev or s < seed_ptr:
                from_prev = prev_cols[p // 2] + (p % 2) if p < 2 * n_prev else w + 1
                from_seed = bj[by_rc[s]] if s < seed_ptr else w + 1
                if from_prev <= from_seed:
                    cand[n_cand] = from_prev
                    p += 1
                else:
                    cand[n_cand] = from_seed
                    s += 1
                n_cand += 1
            # Walk the row left to right, following horizontal chains from labelled nodes.
            n_cur = 0
            ptr = 0
            c = -1
            left = _ZERO
            while True:
                if left != _ZERO and c + 1 < w and A[row, c + 1]:
                    c = c + 1
                else:
                    left = _ZERO
                    while ptr < n_cand and cand[ptr] <= c:
                        ptr += 1
                    if ptr == n_cand:
                        break
                    c = cand[ptr]
                    if c >= w or not A[row, c]:
                        continue
                x = left | prev_lab[c] | seed_lab[c]
                if c > 0:
                    x |= prev_lab[c - 1]
                if x != _ZERO:
                    reach_i = max_row[row, c] - l + 1
                    reach_j = max_col[row, c] - l + 1
                    if reach_i < max_bi:
                        x &= ~_members_above(sorted_i, above_i, reach_i)
                    if reach_j < max_bj:
                        x &= ~_members_above(sorted_j, above_j, reach_j)
                    r = rep[row, c]
                    if r >= 0 and x != _ZERO:
                        ri = opens[r, 0]
                        rj = opens[r, 1]
                        if ri <= max_bi and rj <= max_bj:
                            x &= ~(_members_above(sorted_i, above_i, ri - 1) & _members_above(sorted_j, above_j, rj - 1))
                if x != _ZERO:
                    cur_lab[c] = x
                    cur_cols[n_cur] = c
                    n_cur += 1
                    if rep[row, c] < 0:
                        rep[row, c] = b0 + _lowest_bit(x)
                    if _is_closed(A, row, c):
                        min_j = w
                        for t in range(nb):
                            k = by_rc[t]
                            if (x >> np.uint64(k)) & _ONE and bj[k] < min_j:
                                min_j = bj[k]
                                if min(row - bi[k], c - bj[k]) + 1 >= l:
                                    out = _append_row4(out, n_out, bi[k], row, bj[k], c)
                                    n_out += 1
                left = x
            for t in range(n_prev):
                prev_lab[prev_cols[t]] = _ZERO
            for t in range(seed_first, seed_ptr):
                seed_lab[bj[by_rc[t]]] = _ZERO
            prev_lab, cur_lab = cur_lab, prev_lab
            prev_cols, cur_cols = cur_cols, prev_cols
            n_prev = n_cur
            row += 1
            if n_prev == 0:
                if seed_ptr == nb:
                    break
                row = bi[by_rc[seed_ptr]]
        for t in range(n_prev):
            prev_lab[prev_cols[t]] = _ZERO
    return out[:n_out].copy()
