"""Block pairs within the threshold (paper Sec. V-B): the one test behind every block-level pruning.

Every frame of a block lies within delta of its reference frame, so frames ``P[i]`` and ``Q[j]``
within ``eps`` of each other have references within ``eps + delta_P + delta_Q`` (triangle
inequality; the lower bound of the frame distance is ``max(d - 2 delta, 0)``, the paper prints
``min``). A block pair whose references lie farther apart holds no matching frame pair.

This module owns that threshold, its single floating-point slack and the compiled kernels that
decide which block pairs are within it. The block matrix of the join, the join stage's pre-test,
the grid's cell side and the online index all use them, so they keep exactly the same block pairs.
"""
from __future__ import annotations

import numba
import numpy as np

# The one slack, relative. Every test it protects is computed in float64 (squared differences
# summed in feature order): frames within eps, frames within delta of their reference, references
# within the threshold. Each computed squared distance is within a relative (d + 2) * 2**-53 of
# the exact one (about 4e-15 for d = 30), so a frame pair that passes the computed eps test has
# references whose computed distance exceeds eps + delta_P + delta_Q by a relative 1e-14 at
# most; SLACK is 1e8 times that. The grid's cells are widened by SLACK once more, for the
# projection of the references: its rounding is at most (d + 2) * 2**-53 * |ref|, within
# SLACK * threshold for |ref| below about 1e8 times the threshold (features are a few units).
# Too wide only keeps more block pairs, never loses one: pruning may only skip pairs that cannot match.
SLACK = 1e-6
# Squared distances below float64's normal range round in absolute terms: sqrt(tiny) covers it for
# thresholds too small for the relative slack (eps and delta below 1e-150).
_UNDERFLOW = float(np.sqrt(np.finfo(np.float64).tiny))


def block_threshold(eps: float, delta_p: float, delta_q: float) -> float:
    """Return the reference distance up to which two blocks may hold matching frames.

    Parameters
    ----------
    eps : float
        Frame matching threshold.
    delta_p, delta_q : float
        Block radii of the two summaries.

    Returns
    -------
    float
        ``eps + delta_p + delta_q``, widened by :data:`SLACK` against rounding.
    """
    return (eps + delta_p + delta_q) * (1.0 + SLACK) + _UNDERFLOW


def cell_side(eps: float, delta: float) -> float:
    """Return the grid cell side: the block threshold widened by :data:`SLACK` for the projection.

    Parameters
    ----------
    eps : float
        Frame matching threshold.
    delta : float
        Block radius of both sides.

    Returns
    -------
    float
        ``block_threshold(eps, delta, delta) * (1 + SLACK)``: two references within the threshold
        project into the same or adjacent cells.
    """
    return block_threshold(eps, delta, delta) * (1.0 + SLACK)


@numba.njit(cache=True, nogil=True)
def _squared_distances(x, YT, lo, hi, acc):
    # acc[t] = |x - Y[lo + t]|^2 with Y = YT.T, summed in feature order like
    # matching._squared_distance (same value, bit for bit); the inner loop runs over contiguous
    # rows of YT, so it vectorizes without reordering any sum. The slices are indexed from 0:
    # with an index like lo + t numba checks for a negative index on every load, and the loop
    # stays scalar (4x slower).
    n = hi - lo
    out = acc[:n]
    out[:] = 0.0
    for k in range(x.shape[0]):
        xk = x[k]
        row = YT[k, lo:hi]
        for t in range(n):
            diff = xk - row[t]
            out[t] += diff * diff


@numba.njit(cache=True, nogil=True)
def _pair_matrix(A, BT, limit2):
    m, n = A.shape[0], BT.shape[1]
    out = np.empty((m, n), dtype=np.uint8)
    acc = np.empty(n)
    for a in range(m):
        _squared_distances(A[a], BT, 0, n, acc)
        for b in range(n):
            out[a, b] = acc[b] <= limit2
    return out


def pair_matrix(refs_p: np.ndarray, refs_q: np.ndarray, threshold: float) -> np.ndarray:
    """Return the ``(blocks of P, blocks of Q)`` uint8 matrix of reference pairs within ``threshold``.

    Parameters
    ----------
    refs_p, refs_q : numpy.ndarray
        ``(m, d)`` and ``(n, d)`` float64 block references.
    threshold : float
        From :func:`block_threshold`.

    Returns
    -------
    numpy.ndarray
        ``M[a, b] = 1`` iff the squared distance, summed in float64 in feature order, is
        ``<= threshold ** 2``.
    """
    A = np.ascontiguousarray(refs_p, dtype=np.float64)
    BT = np.ascontiguousarray(np.asarray(refs_q, dtype=np.float64).T)
    return _pair_matrix(A, BT, threshold * threshold)


@numba.njit(cache=True, nogil=True)
def _neighbour_ranges(q_keys, lib_last, row_prefix, row_range, out):
    # Per query block, the library slices in cells within Chebyshev distance 1: rows of cells whose
    # first k-1 coordinates are within 1, and inside each (sorted by the last coordinate) the run
    # whose last coordinate is within 1. Counts them; also writes them when out has room.
    nq, k = q_keys.shape
    count = 0
    for j in range(nq):
        last = q_keys[j, k - 1]
        for r in range(row_prefix.shape[0]):
            near = True
            for c in range(k - 1):
                if abs(row_prefix[r, c] - q_keys[j, c]) > 1:
                    near = False
                    break
            if not near:
                continue
            start, end = row_range[r, 0], row_range[r, 1]
            lo = start + np.searchsorted(lib_last[start:end], last - 1, side="left")
            hi = start + np.searchsorted(lib_last[start:end], last + 1, side="right")
            if hi > lo:
                if count < out.shape[0]:
                    out[count, 0] = j
                    out[count, 1] = lo
                    out[count, 2] = hi
                count += 1
    return count


@numba.njit(cache=True, nogil=True)
def _grid_pairs(q_refs, q_keys, lib_refs_t, lib_last, row_prefix, row_range, limit2):
    # Two passes over the cells (count, then fill) and over the distances: no growable output.
    ranges = np.empty((0, 3), dtype=np.int64)
    ranges = np.empty((_neighbour_ranges(q_keys, lib_last, row_prefix, row_range, ranges), 3), dtype=np.int64)
    _neighbour_ranges(q_keys, lib_last, row_prefix, row_range, ranges)
    widest = 0
    tested = 0
    for r in range(ranges.shape[0]):
        widest = max(widest, ranges[r, 2] - ranges[r, 1])
        tested += ranges[r, 2] - ranges[r, 1]
    acc = np.empty(widest)
    within = np.empty(tested, dtype=np.uint8)
    pos = 0
    found = 0
    for r in range(ranges.shape[0]):
        lo, hi = ranges[r, 1], ranges[r, 2]
        _squared_distances(q_refs[ranges[r, 0]], lib_refs_t, lo, hi, acc)
        for t in range(hi - lo):
            hit = acc[t] <= limit2
            within[pos + t] = hit
            found += hit
        pos += hi - lo
    q_idx = np.empty(found, dtype=np.int64)
    lib_idx = np.empty(found, dtype=np.int64)
    pos = 0
    found = 0
    for r in range(ranges.shape[0]):
        lo, hi = ranges[r, 1], ranges[r, 2]
        for t in range(hi - lo):
            if within[pos + t]:
                q_idx[found] = ranges[r, 0]
                lib_idx[found] = lo + t
                found += 1
        pos += hi - lo
    return q_idx, lib_idx, tested


def grid_rows(keys: np.ndarray) -> tuple[np.ndarray, np.ndarray, np.ndarray]:
    """Describe lexicographically sorted grid cells as rows of cells, for :func:`grid_pairs`.

    Parameters
    ----------
    keys : numpy.ndarray
        ``(n, k)`` int64 cells, sorted lexicographically (``np.lexsort(keys.T[::-1])``).

    Returns
    -------
    tuple of numpy.ndarray
        ``(last, prefix, bounds)``: the last coordinate of every cell; the first ``k - 1``
        coordinates of each row of cells (cells sharing them are contiguous); and each row's
        ``[first, end)`` positions.
    """
    keys = np.asarray(keys, dtype=np.int64).reshape(len(keys), -1)
    prefix = keys[:, :-1]
    new_row = np.r_[True, (prefix[1:] != prefix[:-1]).any(axis=1)] if len(keys) else np.zeros(0, bool)
    starts = np.flatnonzero(new_row)
    bounds = np.c_[starts, np.r_[starts[1:], len(keys)]].astype(np.int64).reshape(-1, 2)
    return np.ascontiguousarray(keys[:, -1]), np.ascontiguousarray(prefix[starts]), np.ascontiguousarray(bounds)


def grid_pairs(q_refs, q_keys, lib_refs_t, rows, threshold: float) -> tuple[np.ndarray, np.ndarray, int]:
    """Every (query block, library block) pair within ``threshold``, testing neighbouring cells only.

    Parameters
    ----------
    q_refs : numpy.ndarray
        ``(nq, d)`` float64 query references.
    q_keys : numpy.ndarray
        ``(nq, k)`` int64 grid cells of the query references.
    lib_refs_t : numpy.ndarray
        ``(d, n)`` float64 library references, transposed, in the sorted order of their cells.
    rows : tuple
        :func:`grid_rows` of the library's sorted cells.
    threshold : float
        From :func:`block_threshold`; cells of side :func:`cell_side` (or wider) lose no pair.

    Returns
    -------
    tuple
        ``(query_block, library_row, tested)``: int64 index arrays of the pairs within the
        threshold (the test of :func:`pair_matrix`), and how many pairs in neighbouring cells
        (Chebyshev distance <= 1) were tested, each exactly.
    """
    last, prefix, bounds = rows
    q_keys = np.ascontiguousarray(q_keys, dtype=np.int64).reshape(len(q_keys), -1)
    if len(last) == 0 or len(q_keys) == 0:
        return np.zeros(0, dtype=np.int64), np.zeros(0, dtype=np.int64), 0
    q, lib, tested = _grid_pairs(np.ascontiguousarray(q_refs, dtype=np.float64), q_keys,
                                 np.ascontiguousarray(lib_refs_t, dtype=np.float64), last, prefix, bounds,
                                 threshold * threshold)
    return q, lib, int(tested)
