"""The region probe answers as the frame-level filter does on the filled matrix, without filling it."""
from __future__ import annotations

import numpy as np
from hypothesis import given, settings
from hypothesis import strategies as st

from wtsj_core import summarize
from wtsj_core.filtering import candidate_regions
from wtsj_core.region_runs import region_may_connect
from wtsj_core.screened_distance import screen_pair

from .matrices import random_matrices, structured_matrices
from .naive import naive_longest_run, naive_matching_matrix
from .test_fast_core import block_masks_and_regions, near_threshold_sequences, restricted


def realizing(M):
    """``(P, Q, eps)`` whose matching matrix is the pattern ``M``.

    Q's frames are unit basis vectors; row i of P points at its pattern's columns with the length
    that puts every marked column at squared distance ``2 - 2 / sqrt(k_i)`` and every other at 2;
    an empty row lies on an extra axis, at squared distance 3 from everything.
    """
    m, n = M.shape
    Q = np.eye(n, n + 1)
    P = np.zeros((m, n + 1))
    for i in range(m):
        k = int(M[i].sum())
        if k:
            P[i, :n] = M[i] / np.sqrt(k)
        else:
            P[i, n] = np.sqrt(2.0)
    return P, Q, float(np.sqrt(2.0 - 1.0 / np.sqrt(n)))


def expected_may_connect(M, sP, sQ, B, region, l):
    """By the definition: the region's filled matrix has l consecutive marked rows and columns."""
    R = restricted(M, sP, sQ, B, region).astype(bool)
    return naive_longest_run(R.any(axis=1)) >= l and naive_longest_run(R.any(axis=0)) >= l


def check_every_region(P, Q, eps, delta, l, seed):
    M = naive_matching_matrix(P, Q, eps)
    sP, sQ = summarize(P, delta), summarize(Q, delta)
    # Odd seeds also skip blocks whose reference is far from a frame, as the join does.
    screen = screen_pair(P, Q, eps, sP.delta, sQ.delta) if seed % 2 else screen_pair(P, Q, eps)
    if screen is None:
        return M
    masks, regions = block_masks_and_regions(sP, sQ, eps, np.random.default_rng(seed))
    for B in masks:
        BT = np.ascontiguousarray(B.T)
        for region in regions:
            got, computed = region_may_connect(P, Q, sP, sQ, B, BT, region, eps, l, screen)
            assert got == expected_may_connect(M, sP, sQ, B, region, l), (region, l)
            # A rejected region is one the frame-level filter keeps nothing of.
            filled = restricted(M, sP, sQ, B, region)
            assert got or len(candidate_regions(filled, l)) == 0
            # Each row and column is probed at most once: its block references, then its distances.
            h, w = filled.shape
            assert 0 <= computed <= h * (sQ.n_blocks + w) + w * (sP.n_blocks + h)
    return M


@settings(deadline=None, max_examples=400)
@given(st.one_of(structured_matrices(), random_matrices(max_side=30)), st.sampled_from([0.3, 1.0, 1.6]),
       st.integers(1, 32), st.integers(0, 2**32 - 1))
def test_probe_equals_the_definition_on_run_structures(M, delta, l, seed):
    # Bands, staircases, holes and single-cell gaps, with l on both sides of their run lengths.
    P, Q, eps = realizing(np.asarray(M, dtype=bool))
    realized = check_every_region(P, Q, eps, delta, l, seed)
    np.testing.assert_array_equal(realized, M)  # the pattern is what the probe saw


@settings(deadline=None, max_examples=300)
@given(near_threshold_sequences(), st.sampled_from([0.05, 0.5, 3.0]), st.integers(1, 6), st.integers(0, 2**32 - 1))
def test_probe_decides_near_threshold_frames_exactly(PQ, delta_rel, l, seed):
    # Frames one ulp either side of eps, at every scale: the probe's float32 screen decides as float64.
    P, Q, eps = PQ
    scale = max(np.abs(P).max(), np.abs(Q).max(), 1e-300)
    check_every_region(P, Q, eps, delta_rel * scale, l, seed)


def test_runs_of_l_minus_one_are_rejected_and_of_l_kept():
    # Marked rows in runs of 4 split by one unmarked row: l = 4 is kept, l = 5 is not.
    M = np.zeros((14, 6), dtype=bool)
    for i in (0, 1, 2, 3, 5, 6, 7, 8, 10, 11, 12, 13):
        M[i, i % 6] = True
    P, Q, eps = realizing(M)
    sP, sQ = summarize(P, 0.01), summarize(Q, 0.01)
    B = np.ones((sP.n_blocks, sQ.n_blocks), dtype=np.uint8)
    region = (0, sP.n_blocks - 1, 0, sQ.n_blocks - 1)
    screen = screen_pair(P, Q, eps, sP.delta, sQ.delta)
    assert region_may_connect(P, Q, sP, sQ, B, B.T.copy(), region, eps, 4, screen)[0]
    assert not region_may_connect(P, Q, sP, sQ, B, B.T.copy(), region, eps, 5, screen)[0]
