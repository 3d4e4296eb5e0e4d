"""Filtering regions (Lemma 4.1) and maximal extraction, checked against brute force."""
from __future__ import annotations

import numpy as np
import pytest
from hypothesis import given
from hypothesis import strategies as st

from wtsj_core import candidate_regions, maximal_connections
from wtsj_core.maximal import maximal_pairwise

from .matrices import random_matrices, structured_matrices
from .naive import naive_closed_connections, naive_maximal


def _inside(row, region):
    return region[0] <= row[0] and row[1] <= region[1] and region[2] <= row[2] and row[3] <= region[3]


@given(st.one_of(random_matrices(), structured_matrices()), st.integers(1, 8))
def test_regions_hold_every_l_connection_and_have_no_empty_line(M, l):
    regions = candidate_regions(M, l)
    for r0, r1, c0, c1 in regions:
        sub = M[r0 : r1 + 1, c0 : c1 + 1]
        assert sub.any(axis=1).all() and sub.any(axis=0).all()
        assert r1 - r0 + 1 >= l and c1 - c0 + 1 >= l
    for a in range(len(regions)):
        for b in range(a + 1, len(regions)):
            ra, rb = regions[a], regions[b]
            assert ra[1] < rb[0] or rb[1] < ra[0] or ra[3] < rb[2] or rb[3] < ra[2]
    for row in naive_closed_connections(M):
        if min(row[1] - row[0], row[3] - row[2]) + 1 >= l:
            assert sum(_inside(row, reg) for reg in regions) == 1


def test_run_of_exactly_l_rows_is_a_candidate():
    # The paper's listing tests t - s > l and would drop this run of exactly l.
    M = np.eye(6, dtype=bool)
    assert candidate_regions(M, 6).tolist() == [[0, 5, 0, 5]]
    assert candidate_regions(M, 7).tolist() == []


def test_late_starting_run_is_found():
    # The listing stops scanning at n - l and would miss a run that starts late.
    M = np.zeros((10, 10), dtype=bool)
    M[6:, 6:] = True
    assert candidate_regions(M, 4).tolist() == [[6, 9, 6, 9]]


def test_recursion_splits_until_no_empty_line():
    M = np.zeros((9, 9), dtype=bool)
    M[0:4, 0:4] = True
    M[5:9, 5:9] = True
    M[0, 8] = True  # keeps row 0 and column 8 non-empty at the first level
    assert candidate_regions(M, 3).tolist() == [[0, 3, 0, 3], [5, 8, 5, 8]]


@given(random_matrices(max_side=15), st.integers(1, 12), st.data())
def test_weighted_runs_count_the_weights(M, l, data):
    rw = np.array(data.draw(st.lists(st.integers(1, 4), min_size=M.shape[0], max_size=M.shape[0])))
    cw = np.array(data.draw(st.lists(st.integers(1, 4), min_size=M.shape[1], max_size=M.shape[1])))
    for r0, r1, c0, c1 in candidate_regions(M, l, row_weights=rw, col_weights=cw):
        sub = M[r0 : r1 + 1, c0 : c1 + 1]
        assert sub.any(axis=1).all() and sub.any(axis=0).all()
        assert rw[r0 : r1 + 1].sum() >= l and cw[c0 : c1 + 1].sum() >= l


def test_bad_weights_raise():
    with pytest.raises(ValueError, match="row_weights"):
        candidate_regions(np.ones((3, 3), dtype=bool), 2, row_weights=[1, 0, 1])


rectangles = st.lists(
    st.tuples(st.integers(0, 12), st.integers(0, 6), st.integers(0, 12), st.integers(0, 6)).map(
        lambda t: (t[0], t[0] + t[1], t[2], t[2] + t[3])
    ),
    max_size=60,
)


@given(rectangles)
def test_maximal_connections_match_pairwise_definition(rows):
    got = maximal_connections(np.array(rows, dtype=np.int64).reshape(-1, 4))
    assert list(map(tuple, got.tolist())) == naive_maximal(rows)


@given(rectangles)
def test_pairwise_fallback_agrees(rows):
    arr = np.array(sorted(set(rows), key=lambda r: (r[0], r[2], -r[1], -r[3])), dtype=np.int64).reshape(-1, 4)
    kept = arr[maximal_pairwise(arr)]
    expected = naive_maximal(rows)
    assert sorted(map(tuple, kept.tolist())) == sorted(expected)
