"""Flooding refinement (paper Alg. 2), bit-parallel: 64 floods share one sweep.

Each startable open node gets one bit of a 64-bit label; a batch of 64 open nodes floods the
matrix together row by row, each row scanned only between the first and the last column a label can
enter (a node's label is the OR of the labels of its reached direct predecessors, the paper's
labelling matrix E generalised to a bit set). At a
closed node the set bits are the open nodes that reach it; they become closed l-connections.

Pruning that keeps the answer exact (bounding the paper's O(r*m*n) re-expansion):
- an open node is flooded only if it can start an l-connection (``i <= h - l``, ``j <= w - l`` and
  its forward reach bounds allow score l); a flood bit is dropped at a node whose reach bounds no
  longer allow score l from that open node;
- batches run in order of ``i + j`` and each node remembers one open node of an earlier batch that
  reached it; a later flood bit whose open node that one dominates is dropped there, because every
  connection it could still find is dominated by one of the earlier open node's connections.

Within a batch, bit k is the k-th open node in row-major order, and two tables per batch give the
bits of the open nodes whose row (column) exceeds any threshold, so each pruning test is a lookup
and a mask, and the open nodes reaching a closed node come out of the label in row-major order.
"""
from __future__ import annotations

import numba
import numpy as np
from numba.cpython.unsafe.numbers import trailing_zeros

from .reach import first_node_from, reach_and_opens

_BATCH = 64  # bits per label word: the most floods one sweep can carry
_ZERO = np.uint64(0)


@numba.njit(cache=True, nogil=True)
def _above_table(values, size, out):
    # out[t + 1] = bits k with values[k] > t, for t = -1 .. size - 1.
    nb = values.shape[0]
    order = np.argsort(values)
    mask = _ZERO
    ptr = nb
    for t in range(size - 1, -2, -1):
        while ptr > 0 and values[order[ptr - 1]] > t:
            ptr -= 1
            mask |= np.uint64(1) << np.uint64(order[ptr])
        out[t + 1] = mask


@numba.njit(cache=True, nogil=True)
def _flood_into(A, l, batch, bounds, opens, out):
    # The sweeps; returns the rows written to out, or -1 if out is too small. No array variable is
    # reassigned in here: numba then keeps the loops tight.
    h, w = A.shape
    n_open = opens.shape[0]
    capacity = out.shape[0]
    n_out = 0
    several = n_open > batch  # a node's earlier-batch open node only matters with several batches
    rep = np.full((h, w) if several else (1, 1), -1, dtype=np.int32)
    lab = np.zeros((2, w + 2), dtype=np.uint64)  # labels of the previous and current row (column c at c + 1)
    seed_lab = np.zeros(w + 2, dtype=np.uint64)
    rows_above = np.empty(h + 1, dtype=np.uint64)
    cols_above = np.empty(w + 1, dtype=np.uint64)
    bi = np.empty(batch, dtype=np.int64)
    bj = np.empty(batch, dtype=np.int64)
    member_keys = np.empty(batch, dtype=np.int64)
    for b0 in range(0, n_open, batch):
        nb = min(batch, n_open - b0)
        # Bit k = k-th open node of the batch in row-major order.
        for k in range(nb):
            member_keys[k] = opens[b0 + k, 0] * w + opens[b0 + k, 1]
        order = np.argsort(member_keys[:nb])
        for k in range(nb):
            bi[k] = opens[b0 + order[k], 0]
            bj[k] = opens[b0 + order[k], 1]
        _above_table(bi[:nb], h, rows_above)
        _above_table(bj[:nb], w, cols_above)
        seed_ptr = 0
        lo = w
        hi = -1
        prev = 0
        row = bi[0]
        while row < h:
            cur = 1 - prev
            # Seeds of this row.
            seed_first = seed_ptr
            while seed_ptr < nb and bi[seed_ptr] == row:
                seed_lab[bj[seed_ptr] + 1] |= np.uint64(1) << np.uint64(seed_ptr)
                seed_ptr += 1
            first = lo
            bound = hi + 1
            if seed_ptr > seed_first:
                first = min(first, bj[seed_first])
                bound = max(bound, bj[seed_ptr - 1])
            # Scan the row from the first column any label can enter to where the last chain ends.
            new_lo = w
            new_hi = -1
            left = _ZERO
            c = first
            last = min(bound, w - 1)  # where a gap's skip stops: past it, only a chain goes on
            a_row = A[row]
            b_row = bounds[row]
            lab_prev = lab[prev]
            lab_cur = lab[cur]
            rep_row = rep[row if several else 0]
            while c < w and (c <= bound or left != _ZERO):
                # Unsigned indices: numba then adds no negative-index wraparound to each access.
                u = np.uint64(c)
                u1 = np.uint64(c + 1)
                if a_row[u] == 0:
                    # A gap between runs: no label enters it, and lab_cur is already clear there
                    # (each row's labels are cleared once the next row is done).
                    left = _ZERO
                    c = first_node_from(a_row, c + 1, last)
                    continue
                x = lab_prev[u1] | lab_prev[u] | left | seed_lab[u1]
                if x != _ZERO:
                    # Drop floods whose open node this node cannot carry to score l.
                    max_row = b_row[u, 0]
                    max_col = b_row[u, 1]
                    x &= ~(rows_above[np.uint64(max(max_row - l + 1, -1) + 1)]
                           | cols_above[np.uint64(max(max_col - l + 1, -1) + 1)])
                    if several and x != _ZERO:
                        r = rep_row[u]
                        if r >= 0:
                            ur = np.uint64(r)
                            x &= ~(rows_above[np.uint64(opens[ur, 0])] & cols_above[np.uint64(opens[ur, 1])])
                        else:
                            rep_row[u] = b0 + order[trailing_zeros(x)]
                    if x != _ZERO:
                        if new_lo == w:
                            new_lo = c
                        new_hi = c
                        if max_row == row and max_col == c:
                            # A closed node: the surviving floods all reach score l here (the reach
                            # test above); their open nodes in row-major order, skyline kept.
                            min_j = w
                            y = x
                            while y != _ZERO:
                                k = trailing_zeros(y)
                                y &= y - np.uint64(1)
                                if bj[k] < min_j:
                                    min_j = bj[k]
                                    if n_out == capacity:
                                        return -1
                                    out[n_out, 0] = bi[k]
                                    out[n_out, 1] = row
                                    out[n_out, 2] = bj[k]
                                    out[n_out, 3] = c
                                    n_out += 1
                lab_cur[u1] = x
                left = x
                c += 1
            if hi >= lo:
                lab_prev[lo + 1:hi + 2] = _ZERO  # a slice: the compiler makes it a block store
            for t in range(seed_first, seed_ptr):
                seed_lab[bj[t] + 1] = _ZERO
            prev = cur
            lo = new_lo
            hi = new_hi
            row += 1
            if hi < 0:
                if seed_ptr == nb:
                    break
                row = bi[seed_ptr]
        if hi >= lo:
            lab[prev, lo + 1:hi + 2] = _ZERO
    return n_out


@numba.njit(cache=True, nogil=True)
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
    return flood_region_counted(A, l, batch)[0]


@numba.njit(cache=True, nogil=True)
def flood_region_counted(A, l, batch=_BATCH):
    """:func:`flood_region`, also returning the region's node count: ``(rows, nodes)``."""
    bounds, opens, nodes = reach_and_opens(A, l)
    capacity = 4096 + 16 * opens.shape[0]  # rarely exceeded: a retry re-runs the sweeps
    while True:
        out = np.empty((capacity, 4), dtype=np.int64)
        n_out = _flood_into(A, l, batch, bounds, opens, out)
        if n_out >= 0:
            return out[:n_out].copy(), nodes
        capacity *= 4
