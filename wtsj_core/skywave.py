"""Skywave refinement (paper Alg. 3): one bottom-up pass keeping each node's sky list.

A node's sky list is the skyline (minimal elements) of the open nodes that reach it, stored sorted
by row ascending (so column descending). It is merged from the left and lower neighbours; the
diagonal predecessor is used only when neither of them is a node (its list is contained in theirs).
Entries that can no longer reach score l (forward reach bounds) are dropped; since lists are
sorted, the dropped entries are a prefix and a suffix, so a list inherited from the left neighbour
without change is shared, not copied. Lists live in one pool per row; two pools alternate.
"""
from __future__ import annotations

import numba
import numpy as np

from .growable import _append_row4, _ensure_capacity
from .reach import _is_closed, reach_bounds


@numba.njit(cache=True, nogil=True)
def _trimmed(pool_i, pool_j, start, length, limit_i, limit_j):
    # Sub-segment of a sorted sky list whose entries satisfy i <= limit_i and j <= limit_j.
    first = start
    end = start + length
    while first < end and pool_j[first] > limit_j:  # j descends along the list
        first += 1
    while end > first and pool_i[end - 1] > limit_i:  # i ascends along the list
        end -= 1
    return first, end - first


@numba.njit(cache=True, nogil=True)
def skywave_region(A, l):
    """Skywave refinement (Alg. 3) of one region; the unchecked kernel of ``join_matrix``.

    Parameters
    ----------
    A : numpy.ndarray
        C-contiguous uint8 0/1 matching matrix of the region (not checked).
    l : int
        Minimum score, ``>= 1``.

    Returns
    -------
    numpy.ndarray
        ``(k, 4)`` int64 closed l-connections in region coordinates, as :func:`flood_region`.
    """
    h, w = A.shape
    max_row, max_col = reach_bounds(A)
    out = np.empty((16, 4), dtype=np.int64)
    n_out = 0
    prev_start = np.zeros(w, dtype=np.int64)
    prev_len = np.zeros(w, dtype=np.int64)
    cur_start = np.zeros(w, dtype=np.int64)
    cur_len = np.zeros(w, dtype=np.int64)
    prev_i = np.empty(4 * w + 16, dtype=np.int32)
    prev_j = np.empty(4 * w + 16, dtype=np.int32)
    cur_i = np.empty(4 * w + 16, dtype=np.int32)
    cur_j = np.empty(4 * w + 16, dtype=np.int32)
    for i in range(h):
        size = 0
        for c in range(w):
            if not A[i, c]:
                continue
            limit_i = max_row[i, c] - l + 1
            limit_j = max_col[i, c] - l + 1
            has_left = c > 0 and A[i, c - 1] != 0
            has_down = i > 0 and A[i - 1, c] != 0
            if has_left and not has_down:
                s, n = _trimmed(cur_i, cur_j, cur_start[c - 1], cur_len[c - 1], limit_i, limit_j)
                cur_start[c] = s  # shared with the left neighbour's list
                cur_len[c] = n
            else:
                start = size
                if has_down and has_left:
                    a, na = _trimmed(cur_i, cur_j, cur_start[c - 1], cur_len[c - 1], limit_i, limit_j)
                    b, nb = _trimmed(prev_i, prev_j, prev_start[c], prev_len[c], limit_i, limit_j)
                    cur_i = _ensure_capacity(cur_i, size + na + nb)
                    cur_j = _ensure_capacity(cur_j, size + na + nb)
                    ea = a + na
                    eb = b + nb
                    min_j = w
                    while a < ea or b < eb:
                        take_a = b >= eb or (
                            a < ea and (cur_i[a] < prev_i[b] or (cur_i[a] == prev_i[b] and cur_j[a] <= prev_j[b]))
                        )
                        if take_a:
                            ni = cur_i[a]
                            nj = cur_j[a]
                            a += 1
                        else:
                            ni = prev_i[b]
                            nj = prev_j[b]
                            b += 1
                        if nj < min_j:
                            min_j = nj
                            cur_i[size] = ni
                            cur_j[size] = nj
                            size += 1
                elif has_down or (i > 0 and c > 0 and A[i - 1, c - 1]):
                    src = c if has_down else c - 1
                    b, nb = _trimmed(prev_i, prev_j, prev_start[src], prev_len[src], limit_i, limit_j)
                    cur_i = _ensure_capacity(cur_i, size + nb)
                    cur_j = _ensure_capacity(cur_j, size + nb)
                    for t in range(nb):
                        cur_i[size] = prev_i[b + t]
                        cur_j[size] = prev_j[b + t]
                        size += 1
                elif i <= limit_i and c <= limit_j:  # open node able to start an l-connection
                    cur_i = _ensure_capacity(cur_i, size + 1)
                    cur_j = _ensure_capacity(cur_j, size + 1)
                    cur_i[size] = i
                    cur_j[size] = c
                    size += 1
                cur_start[c] = start
                cur_len[c] = size - start
            if cur_len[c] > 0 and _is_closed(A, i, c):
                for t in range(cur_start[c], cur_start[c] + cur_len[c]):
                    ai = cur_i[t]
                    aj = cur_j[t]
                    if min(i - ai, c - aj) + 1 >= l:
                        out = _append_row4(out, n_out, ai, i, aj, c)
                        n_out += 1
        prev_i, cur_i = cur_i, prev_i
        prev_j, cur_j = cur_j, prev_j
        prev_start, cur_start = cur_start, prev_start
        prev_len, cur_len = cur_len, prev_len
    return out[:n_out].copy()
