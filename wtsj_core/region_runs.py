"""Before a block region's frames are filled: can the region hold a connection at all?

A connection of score ``l`` covers at least ``l`` consecutive frames of P, each matching some frame
of Q inside the region, and likewise ``l`` consecutive frames of Q. The frame-level filter's first
split (:func:`wtsj_core.filtering.candidate_regions`) keeps a region exactly when its matrix has
such a run of rows and such a run of columns. :func:`region_may_connect` answers the same question
without filling the matrix:

- a row is *marked* when some frame of it matches: its distances stop at the first match, so a
  marked row usually costs a few distances;
- the rows are probed ``l`` apart. A run of ``l`` marked rows that starts after an unmarked row
  ``u`` must contain row ``u + l``, so an unmarked probe rules out every run up to it, and only a
  marked probe is widened backwards and forwards to its run's ends.

The distances are decided through the float32 screen exactly as the fill decides them
(:mod:`wtsj_core.screened_distance`), frames far from a block's reference skip that block, and
cells outside matching block pairs are 0 as in the fill. So the answer is the filter's on the
filled matrix, and a region it rejects is one the join would have filled and then dropped.
"""
from __future__ import annotations

import numba
import numpy as np

from .matching import _squared_distance
from .screened_distance import Screen, _squared_distance32
from .summary import Summary


@numba.njit(cache=True, nogil=True)
def _marked(X, Y, X32, Y32, i, x_start, a0, a1, y_start, y_end, y_ref, B, b0, b1, eps2, sure, unsure, far,
            count):
    # Whether frame i of X matches a frame of Y in the region's matching blocks; count[0] += distances.
    a = a0 + np.searchsorted(x_start[a0:a1 + 1], i, side="right") - 1
    screen_blocks = far < np.inf
    for b in range(b0, b1 + 1):
        if not B[a, b]:
            continue
        if screen_blocks:
            count[0] += 1
            if _squared_distance32(X32, i, Y32, y_ref[b]) > far:
                continue
        for j in range(y_start[b], y_end[b] + 1):
            count[0] += 1
            value = _squared_distance32(X32, i, Y32, j)
            if value <= sure:
                return True
            if value <= unsure and _squared_distance(X, i, Y, j) <= eps2:
                return True
    return False


@numba.njit(cache=True, nogil=True)
def _has_marked_run(X, Y, X32, Y32, x_start, x_end, a0, a1, y_start, y_end, y_ref, B, b0, b1, eps2, sure, unsure,
                    far, l, count):
    # Whether frames x_start[a0]..x_end[a1] of X hold l consecutive marked frames (module docstring).
    r0, r1 = x_start[a0], x_end[a1]
    last = r0 - 1  # every run of l marked rows starts after row `last` (unmarked, or before the region)
    pos = last + l
    while pos <= r1:
        if not _marked(X, Y, X32, Y32, pos, x_start, a0, a1, y_start, y_end, y_ref, B, b0, b1, eps2, sure, unsure,
                       far, count):
            last = pos
            pos = last + l
            continue
        start = pos
        while start - 1 > last and _marked(X, Y, X32, Y32, start - 1, x_start, a0, a1, y_start, y_end, y_ref, B,
                                           b0, b1, eps2, sure, unsure, far, count):
            start -= 1
        end = pos
        while end - start + 1 < l:
            if end + 1 > r1 or not _marked(X, Y, X32, Y32, end + 1, x_start, a0, a1, y_start, y_end, y_ref, B, b0,
                                           b1, eps2, sure, unsure, far, count):
                break
            end += 1
        if end - start + 1 >= l:
            return True
        last = end + 1  # unmarked, or past the region
        pos = last + l
    return False


def region_may_connect(P, Q, sP: Summary, sQ: Summary, B, BT, region, eps: float, l: int,
                       screen: Screen) -> tuple[bool, int]:
    """Whether a block region's frame matrix has ``l`` consecutive marked rows and ``l`` columns.

    Parameters
    ----------
    P, Q : numpy.ndarray
        Checked float64 frames.
    sP, sQ : Summary
        Their summaries.
    B, BT : numpy.ndarray
        The block matching matrix and its C-contiguous transpose.
    region : sequence of 4 ints
        Block region ``(a0, a1, b0, b1)``.
    eps : float
        Frame matching threshold.
    l : int
        Minimum score in frames (``>= 1``).
    screen : Screen
        :func:`wtsj_core.screened_distance.screen_pair` of ``P`` and ``Q``.

    Returns
    -------
    tuple
        ``(may_connect, distances_computed)``. ``may_connect`` is False exactly when the
        first split of the frame-level filter keeps nothing of
        :func:`wtsj_core.blockwise.region_matrix`'s matrix of the region, so the filter
        (and the join) would find nothing there either.
    """
    a0, a1, b0, b1 = (int(v) for v in region)
    eps2 = eps * eps
    count = np.zeros(1, dtype=np.int64)
    rows = _has_marked_run(P, Q, screen.P32, screen.Q32, sP.start, sP.end, a0, a1, sQ.start, sQ.end, sQ.ref_index, B,
                           b0, b1, eps2, screen.sure, screen.unsure, screen.far_from_q_block, l, count)
    if not rows:
        return False, int(count[0])
    cols = _has_marked_run(Q, P, screen.Q32, screen.P32, sQ.start, sQ.end, b0, b1, sP.start, sP.end, sP.ref_index,
                           BT, a0, a1, eps2, screen.sure, screen.unsure, screen.far_from_p_block, l, count)
    return bool(cols), int(count[0])
