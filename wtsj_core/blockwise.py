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
from .matching import FLOAT32_SAFE_MAGNITUDE, _squared_distance
from .screened_distance import (Screen, _gathered_distances32, _padded32, screen_thresholds,
                                sure_below, unsure_above)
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


_WIDE = 32  # padded features of the product's 30: the width the four-row kernel is written for


@numba.njit(cache=True, nogil=True, fastmath=True)
def _four_rows_matches32(P32, i0, i1, i2, i3, Q32, cols, n_cols, col0, o0, o1, o2, o3, sure, unsure):
    # o_u[cols[t] - col0] = 1 where the float32 squared distance of frame (i0, i1, i2, i3)[u] of P
    # to frame cols[t] of Q is at most sure, else 0, for frames _WIDE floats wide; returns how
    # many of these distances lie in the rounding band (sure, unsure]. Each Q frame is loaded
    # once for four rows, and with the width a constant the compiler keeps the four sums in vector
    # registers; deciding in the same loop saves a second pass over the distances.
    p0 = P32[i0]
    p1 = P32[i1]
    p2 = P32[i2]
    p3 = P32[i3]
    band = 0
    for t in range(n_cols):
        c = cols[t]
        q = Q32[c]
        s0 = np.float32(0.0)
        s1 = np.float32(0.0)
        s2 = np.float32(0.0)
        s3 = np.float32(0.0)
        for k in range(_WIDE):
            x = q[k]
            d0 = p0[k] - x
            d1 = p1[k] - x
            d2 = p2[k] - x
            d3 = p3[k] - x
            s0 += d0 * d0
            s1 += d1 * d1
            s2 += d2 * d2
            s3 += d3 * d3
        at = c - col0
        o0[at] = np.uint8(s0 <= sure)
        o1[at] = np.uint8(s1 <= sure)
        o2[at] = np.uint8(s2 <= sure)
        o3[at] = np.uint8(s3 <= sure)
        band += (((s0 > sure) & (s0 <= unsure)) | ((s1 > sure) & (s1 <= unsure))
                 | ((s2 > sure) & (s2 <= unsure)) | ((s3 > sure) & (s3 <= unsure)))
    return band


@numba.njit(cache=True, nogil=True)
def _row_matches32(values, cols, n_cols, col0, o, sure, unsure):
    # o[cols[t] - col0] = 1 where values[t] <= sure, else 0; returns the values in (sure, unsure].
    band = 0
    for t in range(n_cols):
        value = values[t]
        o[cols[t] - col0] = np.uint8(value <= sure)
        band += (value > sure) & (value <= unsure)
    return band


@numba.njit(cache=True, nogil=True)
def _fill_region_screened(P, Q, P32, Q32, p_start, p_end, p_ref, q_start, q_end, B, a0, a1, b0, b1, eps, eps2,
                          sure, unsure, far_p, shift, gamma, tiny, out):
    # As _fill_region, through the float32 screen, one block of P at a time: the frames of Q in its
    # matching blocks, less those far from its reference (they match none of its frames), against
    # each of its frames, four frames at a time (one at a time at another padded width). Blocks
    # hold a few frames, so one long column list per block of P keeps the vector loop busy where a
    # list per block pair would not. Rows with a distance in the rounding band are decided again
    # with the exact rule. Any summation order is within the screen's bound. Returns the frame
    # distances computed, screening distances included.
    #
    # With the distances D of the columns to the block's reference at hand, a group of rows whose
    # own distances to it are at most r needs no distance where the triangle inequality decides:
    # D <= eps - r matches every row of the group, D > eps + r none. The rows go in groups in
    # order of r, so each group's r is as small as it can be.
    row0 = p_start[a0]
    col0 = q_start[b0]
    computed = 0
    screen_cols = far_p < np.inf
    values = np.empty(Q32.shape[0], dtype=np.float32)
    cols = np.empty(Q32.shape[0], dtype=np.int64)
    group_cols = np.empty(Q32.shape[0], dtype=np.int64)
    row_values = np.empty(Q32.shape[0], dtype=np.float32)
    radii = np.empty(P.shape[0])
    rows = np.empty(P.shape[0], dtype=np.int64)
    wide = P32.shape[1] == _WIDE
    per_group = 4 if wide else 1
    for a in range(a0, a1 + 1):
        n_cols = 0
        for b in range(b0, b1 + 1):
            if B[a, b]:
                for j in range(q_start[b], q_end[b] + 1):
                    cols[n_cols] = j
                    n_cols += 1
        if n_cols == 0:
            continue
        i0 = p_start[a]
        i1 = p_end[a]
        n_rows = i1 - i0 + 1
        if screen_cols:
            computed += n_cols
            _gathered_distances32(P32, p_ref[a], Q32, cols, n_cols, values)
            kept = 0
            for t in range(n_cols):
                if values[t] <= far_p:
                    cols[kept] = cols[t]
                    values[kept] = values[t]
                    kept += 1
            n_cols = kept
            if n_cols == 0:
                continue
            _rows_by_radius(P, p_ref[a], i0, n_rows, rows, radii)
            computed += n_rows
        else:
            for r in range(n_rows):
                rows[r] = i0 + r
        g = 0
        while g < n_rows:
            taken = min(per_group, n_rows - g)
            r0, r1 = rows[g], rows[g + min(1, taken - 1)]
            r2, r3 = rows[g + min(2, taken - 1)], rows[g + taken - 1]
            group = cols
            n_group = n_cols
            if screen_cols:
                # The group's largest radius, widened past float64 rounding; eps moved inwards
                # and outwards by 1e-6 keeps a margin for the exact rule's own rounding.
                reach = radii[g + taken - 1] * (1.0 + 1e-12) + 1e-150
                inside = sure_below(eps * (1.0 - 1e-6) - reach, shift, gamma, tiny)
                outside = unsure_above(eps * (1.0 + 1e-6) + reach, shift, gamma, tiny)
                group = group_cols
                n_group = 0
                o0, o1, o2, o3 = out[r0 - row0], out[r1 - row0], out[r2 - row0], out[r3 - row0]
                for t in range(n_cols):  # branch-free: the three cases mix at random
                    value = values[t]
                    c = cols[t]
                    at = c - col0
                    match = np.uint8(value <= inside)
                    o0[at] = match
                    o1[at] = match
                    o2[at] = match
                    o3[at] = match
                    group_cols[n_group] = c
                    n_group += (value > inside) & (value <= outside)
            if n_group:
                computed += taken * n_group
                if taken > 1:
                    # Two or three rows still go four at a time (the last one repeated): that
                    # costs less than one row at a time.
                    band = _four_rows_matches32(P32, r0, r1, r2, r3, Q32, group, n_group, col0, out[r0 - row0],
                                                out[r1 - row0], out[r2 - row0], out[r3 - row0], sure, unsure)
                else:
                    _gathered_distances32(P32, r0, Q32, group, n_group, row_values)
                    band = _row_matches32(row_values, group, n_group, col0, out[r0 - row0], sure, unsure)
                if band:
                    for u in range(g, g + taken):
                        r = rows[u]
                        for t in range(n_group):
                            out[r - row0, group[t] - col0] = np.uint8(_squared_distance(P, r, Q, group[t]) <= eps2)
            g += taken
    return computed


@numba.njit(cache=True, nogil=True)
def _rows_by_radius(P, ref, i0, n_rows, rows, radii):
    # rows[:n_rows] = frames i0 .. i0 + n_rows - 1 in order of their distance to frame ref,
    # radii[:n_rows] those distances (float64, as the exact rule sums them); an insertion sort,
    # since a block holds a few frames.
    for r in range(n_rows):
        i = i0 + r
        radius = np.sqrt(_squared_distance(P, i, P, ref))
        k = r
        while k > 0 and radii[k - 1] > radius:
            radii[k] = radii[k - 1]
            rows[k] = rows[k - 1]
            k -= 1
        radii[k] = radius
        rows[k] = i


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
        computed in float32 and only a rounding band in float64, and frames of Q far from a block
        reference of P skip that block, with the same answer.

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
                                         sQ.end, B, a0, a1, b0, b1, float(eps), eps * eps, screen.sure,
                                         screen.unsure, screen.far_from_p_block, screen.shift, screen.gamma,
                                         screen.tiny, out)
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

    The references are also projected on their leading principal axes, and each summary keeps the
    bounding box of its projected references. A projection never lengthens a distance, so a block
    farther from the other summary's box than the threshold (widened by
    :data:`wtsj_core.block_pairs.SLACK`, as the grid's cells are) matches none of its blocks, and
    a block pair whose projections lie farther apart matches neither; neither costs a full
    distance. Every other block pair gets the full distance of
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
        self.box_low, self.box_high = _projected_boxes(self.projected, self.first, self.count)
        # Float32 copies screen both distance tests; a rounding band is decided in float64.
        self.refs32, largest, self._norm = _padded32(self.refs)
        with np.errstate(over="ignore"):  # beyond float32's range the screens stand aside
            self.projected32_t = np.ascontiguousarray(self.projected.T, dtype=np.float32)
        self._float32_safe = largest <= FLOAT32_SAFE_MAGNITUDE

    def _thresholds(self, limit: float, far: float) -> tuple[float, float, float]:
        # (sure, unsure) of the full float32 distance against limit, and the float32 projected
        # distance above which a block pair is outside far (inf when float32 could overflow).
        if not self._float32_safe:
            return -1.0, np.inf, np.inf
        sure, unsure = screen_thresholds(self.refs.shape[1], self._norm, self._norm, limit)
        projected_far = screen_thresholds(self.projected.shape[1], self._norm, self._norm, far)[1]
        return sure, unsure, projected_far

    def candidates(self, a: np.ndarray, b: np.ndarray, eps: float, l: int) -> list[BlockCandidates | None]:
        """:func:`block_candidates` of the pairs ``(a[k], b[k])`` of bank indices, screened in one call.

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
        list of BlockCandidates or None
            Per pair, equal to ``block_candidates(summaries[a[k]], summaries[b[k]], eps, l)``: None
            where no connection can exist, else the block matrix and regions the join starts from.
        """
        a = np.ascontiguousarray(a, dtype=np.int64)
        b = np.ascontiguousarray(b, dtype=np.int64)
        found: list[BlockCandidates | None] = [None] * len(a)
        if len(self.deltas) and not np.all(self.deltas == self.deltas[0]):
            # Block radii differ, so the threshold differs per pair: one pair at a time.
            for k, (i, j) in enumerate(zip(a, b)):
                found[k] = block_candidates(self._summaries[i], self._summaries[j], eps, l)
            return found
        delta = float(self.deltas[0]) if len(self.deltas) else 0.0
        limit = block_threshold(eps, delta, delta)
        sure, unsure, projected_far = self._thresholds(limit, limit * (1.0 + SLACK))
        widest = int(self.count.max()) if len(self.count) else 1
        offsets = np.full(len(a), -1, dtype=np.int64)
        start = 0
        while start < len(a):
            # A fresh buffer holds the block matrices of the pairs that pass the screen (the
            # candidates keep views of it); when it is full, the kernel stops there.
            matrices = np.empty(max(widest * widest, _SCREEN_BUFFER), dtype=np.uint8)
            stop = _screen_pairs(self.refs, self.refs32, self.projected, self.projected32_t, self.box_low,
                                 self.box_high, self.first, self.count, self.frames, self.lengths, a, b, start,
                                 limit * limit, (limit * (1.0 + SLACK)) ** 2, sure, unsure, projected_far,
                                 int(l), matrices, offsets)
            for k in np.flatnonzero(offsets[start:stop] >= 0) + start:
                i, j = a[k], b[k]
                m, n = self.count[i], self.count[j]
                B = matrices[offsets[k]: offsets[k] + m * n].reshape(m, n)
                regions = _candidate_regions(B, l, self.lengths[self.first[i]: self.first[i] + m],
                                             self.lengths[self.first[j]: self.first[j] + n])
                if len(regions):
                    found[k] = BlockCandidates(B, _sorted_regions(regions))
            start = stop
        return found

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
        return np.array([c is not None for c in self.candidates(a, b, eps, l)], dtype=bool)


_SCREEN_BUFFER = 1 << 22  # bytes of block matrices kept per screening call


@numba.njit(cache=True, nogil=True)
def _projected_boxes(projected, first, count):
    # Per summary the bounding box of its projected references (empty summaries: an empty box).
    n, k = count.shape[0], projected.shape[1]
    low = np.full((n, k), np.inf)
    high = np.full((n, k), -np.inf)
    for s in range(n):
        for r in range(first[s], first[s] + count[s]):
            for c in range(k):
                low[s, c] = min(low[s, c], projected[r, c])
                high[s, c] = max(high[s, c], projected[r, c])
    return low, high


@numba.njit(cache=True, nogil=True)
def _near_box(projected, first, m, low, high, s, far2, out):
    # out[a] = 1 if block a's projection lies within far2 of summary s's box. The distance to the
    # box is, coordinate by coordinate, at most the distance to any projection inside it, and
    # rounding is monotone, so it never exceeds the computed distance to any of them.
    for a in range(m):
        total = 0.0
        for c in range(projected.shape[1]):
            x = projected[first + a, c]
            gap = max(low[s, c] - x, x - high[s, c], 0.0)
            total += gap * gap
        out[a] = total <= far2


@numba.njit(cache=True, nogil=True)
def _run_reaches(flags, weights, l):
    # True if flags holds a run of set entries whose weights sum to at least l.
    run = 0
    for k in range(flags.shape[0]):
        if flags[k]:
            run += weights[k]
            if run >= l:
                return True
        else:
            run = 0
    return False


@numba.njit(cache=True, nogil=True)
def _screen_pairs(refs, refs32, projected, projected32_t, low, high, first, count, frames, lengths, pa, pb, start,
                  limit2, far2, sure, unsure, projected_far, l, matrices, offsets):
    # From pair `start` on, the block matrix of each pair exactly as pair_matrix builds it (a
    # float64 sum in feature order within limit2), in three rising costs, each keeping a superset
    # of the next: blocks near the other summary's box (within far2), then block pairs whose
    # float32 projected distance is not above projected_far, then the full distance: float32,
    # with the band between sure and unsure summed again exactly. The filter's first split needs
    # a run of non-empty rows and one of non-empty columns, each weighing >= l; a pair whose
    # superset has none is out. Pairs that keep both get their matrix written at offsets[p].
    # Returns the pair after the last one screened: the buffer has room for every pair before it.
    widest = 1
    for k in range(count.shape[0]):
        widest = max(widest, count[k])
    acc = np.empty(widest, dtype=np.float32)
    x = np.empty(projected.shape[1], dtype=np.float32)
    row_any = np.empty(widest, dtype=np.uint8)
    col_any = np.empty(widest, dtype=np.uint8)
    cols = np.empty(widest, dtype=np.int64)
    values = np.empty(widest, dtype=np.float32)
    used = 0
    for p in range(start, pa.shape[0]):
        i = pa[p]
        j = pb[p]
        if l > frames[i] or l > frames[j]:
            continue
        m = count[i]
        n = count[j]
        if used + m * n > matrices.shape[0]:
            return p
        fi = first[i]
        lo = first[j]
        row_w = lengths[fi: fi + m]
        col_w = lengths[lo: lo + n]
        _near_box(projected, fi, m, low, high, j, far2, row_any)
        if not _run_reaches(row_any[:m], row_w, l):
            continue
        _near_box(projected, lo, n, low, high, i, far2, col_any)
        if not _run_reaches(col_any[:n], col_w, l):
            continue
        B = matrices[used: used + m * n].reshape((m, n))
        col_any[:n] = 0
        for a in range(m):
            if not row_any[a]:
                B[a, :] = 0
                continue
            for c in range(x.shape[0]):
                x[c] = projected32_t[c, fi + a]
            _squared_distances(x, projected32_t, lo, lo + n, acc)  # float32, vectorised over t
            seen = 0
            for t in range(n):
                near = not acc[t] > projected_far  # NaN (overflow) stays in
                B[a, t] = near
                seen |= near
                col_any[t] |= near
            row_any[a] = seen
        if not (_run_reaches(row_any[:m], row_w, l) and _run_reaches(col_any[:n], col_w, l)):
            continue
        col_any[:n] = 0
        for a in range(m):
            if not row_any[a]:
                continue
            # The columns still in, listed branch-free, then their distances in one vectorised call.
            n_cols = 0
            for t in range(n):
                cols[n_cols] = lo + t
                n_cols += B[a, t]
            _gathered_distances32(refs32, fi + a, refs32, cols, n_cols, values)
            B[a, :] = 0
            seen = 0
            for s in range(n_cols):
                value = values[s]
                t = cols[s] - lo
                within = value <= sure
                if not within and not value > unsure:  # the band, and NaN (float32 overflow)
                    within = _squared_distance(refs, fi + a, refs, cols[s]) <= limit2
                B[a, t] = within
                seen |= within
                col_any[t] |= within
            row_any[a] = seen
        if not (_run_reaches(row_any[:m], row_w, l) and _run_reaches(col_any[:n], col_w, l)):
            continue
        offsets[p] = used
        used += m * n
    return pa.shape[0]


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
