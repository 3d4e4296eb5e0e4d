"""Block-wise epsilon-matching (paper Sec. V-B): element distances only inside matching blocks.

Two blocks can hold a matching frame pair only if their references are within the block threshold
(:func:`wtsj_core.block_pairs.block_threshold`). The block matrix is filtered with the frames each
block covers as weights; inside each surviving block region the frame-level matrix is filled
exactly, but only for matching block pairs (every other entry is provably 0), and then joined as
usual.
"""
from __future__ import annotations

from typing import NamedTuple

import numba
import numpy as np

from .block_pairs import SLACK, _squared_distances, block_threshold, pair_matrix
from .filtering import _candidate_regions, _sorted_regions
from .grid import fit_projection, sample_rows
from .matching import _squared_distance
from .screened_distance import Screen, _gathered_distances32, screened_match, _squared_distance32
from .summary import Summary

_BANK_AXES = 8  # projected dimensions of the batched pre-test's first, cheap test


def block_matching_matrix(sP: Summary, sQ: Summary, eps: float) -> np.ndarray:
    """Return the ``(blocks of P, blocks of Q)`` uint8 matrix of block pairs that may match."""
    return pair_matrix(sP.refs, sQ.refs, block_threshold(eps, sP.delta, sQ.delta))


def block_regions(B: np.ndarray, sP: Summary, sQ: Summary, l: int, use_filter: bool = True) -> np.ndarray:
    """Filter the block matrix with block lengths as weights; return block regions (inclusive).

    Parameters
    ----------
    B : numpy.ndarray
        Block matching matrix from :func:`block_matching_matrix`.
    sP, sQ : Summary
        The summaries whose blocks index B's rows and columns.
    l : int
        Minimum score in frames.
    use_filter : bool
        False returns the whole block matrix as one region.

    Returns
    -------
    numpy.ndarray
        ``(k, 4)`` int64 ``(block_row_first, block_row_last, block_col_first, block_col_last)``.
    """
    if not use_filter:
        return np.array([[0, B.shape[0] - 1, 0, B.shape[1] - 1]], dtype=np.int64)
    return _sorted_regions(_candidate_regions(B, l, sP.lengths, sQ.lengths))


@numba.njit(cache=True, nogil=True)
def _fill_region(P, Q, p_start, p_end, q_start, q_end, B, a0, a1, b0, b1, eps2, out):
    # out covers frames p_start[a0]..p_end[a1] x q_start[b0]..q_end[b1]; returns distances computed.
    row0 = p_start[a0]
    col0 = q_start[b0]
    computed = 0
    for a in range(a0, a1 + 1):
        for b in range(b0, b1 + 1):
            if not B[a, b]:
                continue
            for i in range(p_start[a], p_end[a] + 1):
                for j in range(q_start[b], q_end[b] + 1):
                    out[i - row0, j - col0] = 1 if _squared_distance(P, i, Q, j) <= eps2 else 0
            computed += (p_end[a] - p_start[a] + 1) * (q_end[b] - q_start[b] + 1)
    return computed


@numba.njit(cache=True, nogil=True)
def _fill_region_screened(P, Q, P32, Q32, p_start, p_end, p_ref, q_start, q_end, q_ref, B, a0, a1, b0, b1, eps2,
                          sure, unsure, far_q, far_p, out):
    # As _fill_region, through the float32 screen. Per matching block pair: the frames of P far
    # from Q's block reference and the frames of Q far from P's are skipped (they match nothing
    # there); the rest one frame of P against the kept frames of Q at a time, then the rare entries
    # in the rounding band decided again exactly. Returns the frame distances computed, screening
    # distances included.
    row0 = p_start[a0]
    col0 = q_start[b0]
    computed = 0
    screen_rows = far_q < np.inf
    screen_cols = far_p < np.inf
    values = np.empty(Q32.shape[0], dtype=np.float32)
    cols = np.empty(Q32.shape[0], dtype=np.int64)
    for a in range(a0, a1 + 1):
        for b in range(b0, b1 + 1):
            if not B[a, b]:
                continue
            j0 = q_start[b]
            j1 = q_end[b]
            n_cols = 0
            for j in range(j0, j1 + 1):
                if screen_cols and _squared_distance32(P32, p_ref[a], Q32, j) > far_p:
                    continue
                cols[n_cols] = j
                n_cols += 1
            computed += (j1 - j0 + 1) * screen_cols
            if n_cols == 0:
                continue
            in_band = 0
            for i in range(p_start[a], p_end[a] + 1):
                computed += screen_rows
                if screen_rows and _squared_distance32(P32, i, Q32, q_ref[b]) > far_q:
                    continue
                _gathered_distances32(P32, i, Q32, cols, n_cols, values)
                computed += n_cols
                for t in range(n_cols):
                    value = values[t]
                    out[i - row0, cols[t] - col0] = np.uint8(value <= sure)
                    in_band += (value > sure) & (value <= unsure)
            if in_band:
                for i in range(p_start[a], p_end[a] + 1):
                    for t in range(n_cols):
                        j = cols[t]
                        out[i - row0, j - col0] = screened_match(P, Q, P32, Q32, i, j, eps2, sure, unsure)
    return computed


def region_matrix(P, Q, sP: Summary, sQ: Summary, B, region, eps: float,
                  screen: Screen | None = None) -> tuple[np.ndarray, int]:
    """Build the exact frame-level matching matrix of one block region.

    Parameters
    ----------
    P, Q : numpy.ndarray
        Checked float64 frames.
    sP, sQ : Summary
        Their summaries.
    B : numpy.ndarray
        Block matching matrix.
    region : sequence of 4 ints
        Block region ``(a0, a1, b0, b1)``.
    eps : float
        Frame matching threshold.
    screen : Screen, optional
        :func:`wtsj_core.screened_distance.screen_pair` of ``P`` and ``Q``: distances are then
        computed in float32 and only a rounding band in float64, and frames far from a block's
        reference skip the block, with the same answer.

    Returns
    -------
    tuple
        ``(M_region, distances_computed)``; ``M_region`` is uint8 over the region's frames.
    """
    a0, a1, b0, b1 = (int(v) for v in region)
    shape = (sP.end[a1] - sP.start[a0] + 1, sQ.end[b1] - sQ.start[b0] + 1)
    out = np.zeros(shape, dtype=np.uint8)
    if screen is None:
        computed = _fill_region(P, Q, sP.start, sP.end, sQ.start, sQ.end, B, a0, a1, b0, b1, eps * eps, out)
    else:
        computed = _fill_region_screened(P, Q, screen.P32, screen.Q32, sP.start, sP.end, sP.ref_index, sQ.start,
                                         sQ.end, sQ.ref_index, B, a0, a1, b0, b1, eps * eps, screen.sure,
                                         screen.unsure, screen.far_from_q_block, screen.far_from_p_block, out)
    return out, int(computed)


class BlockCandidates(NamedTuple):
    """The block matrix of a pair and its block regions (what the join starts from)."""

    matrix: np.ndarray
    regions: np.ndarray


def block_candidates(sP: Summary, sQ: Summary, eps: float, l: int) -> BlockCandidates | None:
    """The pre-test that keeps its work: the block matrix and regions, or None if no connection can exist.

    Parameters
    ----------
    sP, sQ : Summary
        Summaries of the two sequences.
    eps : float
        Frame matching threshold.
    l : int
        Minimum score in frames.

    Returns
    -------
    BlockCandidates or None
        None exactly when :func:`blocks_may_connect` is False; else what
        :func:`wtsj_core.join_trusted` accepts as ``blocks`` to skip building them again.
    """
    if l > sP.n_frames or l > sQ.n_frames:
        return None
    B = block_matching_matrix(sP, sQ, eps)
    regions = block_regions(B, sP, sQ, l)
    return BlockCandidates(B, regions) if len(regions) else None


class BlockBank:
    """The block references and lengths of many summaries in flat arrays, for batched pre-tests.

    The references are also projected on their leading principal axes: a projection never
    lengthens a distance, so a block pair whose projections lie farther apart than the threshold
    (widened by :data:`wtsj_core.block_pairs.SLACK`, as the grid's cells are) is outside it
    without computing its full distance. Every other pair gets the full distance of
    :func:`wtsj_core.block_pairs.pair_matrix`, so the block matrix is the same.

    Parameters
    ----------
    summaries : sequence of Summary
        All with the same feature count.
    dims : int
        Principal axes of the projection.
    """

    def __init__(self, summaries, dims: int = _BANK_AXES):
        summaries = list(summaries)
        self._summaries = summaries
        counts = np.array([s.n_blocks for s in summaries], dtype=np.int64)
        self.first = np.concatenate([[0], np.cumsum(counts)[:-1]]).astype(np.int64)
        self.count = counts
        self.frames = np.array([s.n_frames for s in summaries], dtype=np.int64)
        dim = summaries[0].refs.shape[1] if summaries else 0
        refs = np.concatenate([s.refs for s in summaries]) if summaries else np.empty((0, dim))
        self.refs = np.ascontiguousarray(refs, dtype=np.float64)
        self.lengths = np.concatenate([s.lengths for s in summaries]) if summaries else np.empty(0, np.int64)
        self.deltas = np.array([s.delta for s in summaries], dtype=np.float64)
        if len(self.refs):
            axes = fit_projection(sample_rows(self.refs), min(dims, self.refs.shape[1]))
        else:
            axes = np.zeros((0, dim))
        self.projected = np.ascontiguousarray(self.refs @ axes.T)
        self.projected_t = np.ascontiguousarray(self.projected.T)

    def may_connect(self, a: np.ndarray, b: np.ndarray, eps: float, l: int) -> np.ndarray:
        """The pre-test of :func:`blocks_may_connect` for pairs ``(a[k], b[k])`` of bank indices, in one call.

        Parameters
        ----------
        a, b : numpy.ndarray
            int64 indices into the summaries the bank was built from.
        eps : float
            Frame matching threshold.
        l : int
            Minimum score in frames.

        Returns
        -------
        numpy.ndarray
            bool per pair, equal to ``blocks_may_connect(summaries[a[k]], summaries[b[k]], eps, l)``.
        """
        a = np.ascontiguousarray(a, dtype=np.int64)
        b = np.ascontiguousarray(b, dtype=np.int64)
        if len(self.deltas) and not np.all(self.deltas == self.deltas[0]):
            # Block radii differ, so the threshold differs per pair: one pair at a time.
            return np.array([blocks_may_connect(self._summaries[i], self._summaries[j], eps, l)
                             for i, j in zip(a, b)], dtype=bool)
        delta = float(self.deltas[0]) if len(self.deltas) else 0.0
        limit2 = block_threshold(eps, delta, delta) ** 2
        out = np.zeros(len(a), dtype=np.bool_)
        _batch_may_connect(self.refs, self.projected, self.projected_t, self.first, self.count, self.frames,
                           self.lengths, a, b, limit2, limit2 * (1.0 + SLACK) ** 2, int(l), out)
        return out


@numba.njit(cache=True, nogil=True)
def _batch_may_connect(refs, projected, projected_t, first, count, frames, lengths, pa, pb, limit2, far2, l, out):
    # Per pair the block matrix exactly as pair_matrix builds it (same kernel, same sums) for the
    # block pairs whose projections are within far2, 0 for the others (provably outside), then
    # the block-level filter on it, as blocks_may_connect.
    widest = 1
    for k in range(count.shape[0]):
        widest = max(widest, count[k])
    scratch = np.empty(widest * widest, dtype=np.uint8)
    acc = np.empty(widest)
    for p in range(pa.shape[0]):
        i = pa[p]
        j = pb[p]
        if l > frames[i] or l > frames[j]:
            continue
        m = count[i]
        n = count[j]
        B = scratch[: m * n].reshape((m, n))
        lo = first[j]
        for a in range(m):
            row = first[i] + a
            _squared_distances(projected[row], projected_t, lo, lo + n, acc)  # vectorised over t
            for t in range(n):
                B[a, t] = acc[t] <= far2
            _squared_distances_where(refs, row, lo, n, B[a], acc)
            for t in range(n):
                if B[a, t]:
                    B[a, t] = acc[t] <= limit2
        row_w = lengths[first[i]: first[i] + m]
        col_w = lengths[lo: lo + n]
        # The filter's first split, without allocating: most pairs fail it.
        if _has_weighted_run(B, row_w, col_w, l):
            out[p] = _candidate_regions(B, l, row_w, col_w).shape[0] > 0


@numba.njit(cache=True, nogil=True)
def _has_weighted_run(B, row_w, col_w, l):
    # True if B has a run of non-empty rows and a run of non-empty columns, each weighing >= l.
    m, n = B.shape
    best = 0
    run = 0
    for a in range(m):
        seen = 0
        for b in range(n):
            seen |= B[a, b]
        run = run + row_w[a] if seen else 0
        best = max(best, run)
    if best < l:
        return False
    best = 0
    run = 0
    for b in range(n):
        seen = 0
        for a in range(m):
            seen |= B[a, b]
        run = run + col_w[b] if seen else 0
        best = max(best, run)
    return best >= l


@numba.njit(cache=True, nogil=True)
def _squared_distances_where(refs, row, lo, n, wanted, acc):
    # acc[t] = |refs[row] - refs[lo + t]|^2 for the wanted t only, summed in feature order as
    # block_pairs._squared_distances sums it (the same value, bit for bit).
    for t in range(n):
        if wanted[t]:
            total = 0.0
            for k in range(refs.shape[1]):
                diff = refs[row, k] - refs[lo + t, k]
                total += diff * diff
            acc[t] = total


def blocks_may_connect(sP: Summary, sQ: Summary, eps: float, l: int) -> bool:
    """Cheap pre-test of a pair: the block-level filter (Lemma 4.1) on block references alone.

    It builds the same block matrix as :func:`wtsj_core.join_trusted` (:func:`block_matching_matrix`)
    and runs the same filter on it, so it says False exactly when the join finds no block region:
    the join of the pair would return nothing, and the caller may skip it. No frames touched.

    Parameters
    ----------
    sP, sQ : Summary
        Summaries of the two sequences.
    eps : float
        Frame matching threshold.
    l : int
        Minimum score in frames.

    Returns
    -------
    bool
        False if no l-connection can exist.
    """
    return block_candidates(sP, sQ, eps, l) is not None


def matched_blocks_may_connect(blk_a, blk_b, len_a, len_b, l: int) -> bool:
    """Block-level filter (Lemma 4.1 with block lengths) on a sparse set of matched block pairs.

    Parameters
    ----------
    blk_a, blk_b : array_like of int
        Block indices of each matched pair in the two sequences.
    len_a, len_b : array_like of int
        Frames covered by those blocks (only matched blocks' lengths can count in a run).
    l : int
        Minimum score in frames.

    Returns
    -------
    bool
        False if no l-connection can exist (the pair can be skipped); the join of the pair would
        then return nothing, because it runs the same filter on the same block matrix.
    """
    blk_a = np.asarray(blk_a, dtype=np.int64)
    blk_b = np.asarray(blk_b, dtype=np.int64)
    if blk_a.size == 0:
        return False
    rows, cols = int(blk_a.max()) + 1, int(blk_b.max()) + 1
    B = np.zeros((rows, cols), dtype=np.uint8)
    B[blk_a, blk_b] = 1
    row_w = np.ones(rows, dtype=np.int64)
    col_w = np.ones(cols, dtype=np.int64)
    row_w[blk_a] = np.asarray(len_a, dtype=np.int64)
    col_w[blk_b] = np.asarray(len_b, dtype=np.int64)
    return _candidate_regions(B, l, row_w, col_w).shape[0] > 0
