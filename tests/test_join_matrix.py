"""join_matrix (filtering + Flooding/Skywave + maximal extraction) against the brute force."""
from __future__ import annotations

import numpy as np
import pytest
from hypothesis import given
from hypothesis import strategies as st

from wtsj_core import Connection, join_matrix
from wtsj_core.flooding import flood_region
from wtsj_core.skywave import skywave_region

from .matrices import band, fed_block, random_matrices, staircase, structured_matrices
from .naive import naive_join_matrix

VARIANTS = [(m, f) for m in ("flood", "skywave") for f in (True, False)]


def as_rows(connections):
    return [(c.p_start, c.p_end, c.q_start, c.q_end) for c in connections]


def assert_all_variants_match_naive(M, l):
    expected = naive_join_matrix(M, l)
    for method, use_filter in VARIANTS:
        got = as_rows(join_matrix(M, l, method=method, use_filter=use_filter))
        assert got == expected, (method, use_filter, M.astype(int).tolist(), l)


@given(random_matrices(), st.integers(1, 8))
def test_random_matrices_match_naive(M, l):
    assert_all_variants_match_naive(M, l)


@given(structured_matrices(), st.integers(1, 10))
def test_structured_matrices_match_naive(M, l):
    assert_all_variants_match_naive(M, l)


@given(random_matrices(max_side=40), st.integers(1, 3))
def test_small_l_on_larger_matrices(M, l):
    assert_all_variants_match_naive(M, l)


@pytest.mark.parametrize(
    "M",
    [
        band(40, 35, 2),
        band(30, 45, 3, holes=0.25, seed=3),
        staircase(30, 30, 5),
        fed_block(36, 36, 14, 9, seed=1),
        np.ones((25, 31), dtype=bool),
        np.eye(20, dtype=bool),
        np.fliplr(np.eye(20, dtype=bool)),
    ],
    ids=["band", "holey-band", "staircase", "fed-block", "ones", "diagonal", "anti-diagonal"],
)
@pytest.mark.parametrize("l", [1, 4, 12])
def test_named_structures(M, l):
    assert_all_variants_match_naive(M, l)


def test_figure5_example(figure5):
    M, l, expected = figure5
    for method, use_filter in VARIANTS:
        assert join_matrix(M, l, method=method, use_filter=use_filter) == expected


def test_figure5_connection_fields(figure5):
    M, l, _ = figure5
    (c,) = join_matrix(M, l)
    assert (c.score, c.time_scale) == (5, 6 / 5)


def test_results_are_sorted_and_mutually_non_dominating():
    M = np.random.default_rng(7).random((60, 60)) < 0.7
    result = join_matrix(M, 3)
    keys = [(c.p_start, c.q_start, c.p_end, c.q_end) for c in result]
    assert len(result) > 1 and keys == sorted(keys)
    assert not any(a != b and a.dominates(b) for a in result for b in result)


def test_l_larger_than_matrix_gives_empty_result():
    assert join_matrix(np.ones((5, 9), dtype=bool), 6) == []
    assert join_matrix(np.ones((5, 9), dtype=bool), 5) == [Connection(0, 4, 0, 8)]


def test_zero_one_integer_matrix_is_accepted():
    assert join_matrix(np.ones((4, 4), dtype=np.int64), 4) == [Connection(0, 3, 0, 3)]


@pytest.mark.parametrize(
    "M, message",
    [
        (np.zeros((0, 4), dtype=bool), "empty"),
        (np.ones(5, dtype=bool), "2-D"),
        (np.full((3, 3), 2), "other than 0 and 1"),
        (np.full((3, 3), 0.5), "other than 0 and 1"),
        (np.array([["a", "b"]]), "boolean"),
    ],
)
def test_bad_matrices_raise(M, message):
    with pytest.raises(ValueError, match=message):
        join_matrix(M, 2)


@pytest.mark.parametrize("l", [0, -3, 2.5, True, "5"])
def test_bad_l_raises(l):
    with pytest.raises(ValueError, match="l must be"):
        join_matrix(np.ones((3, 3), dtype=bool), l)


def test_bad_method_raises():
    with pytest.raises(ValueError, match="method"):
        join_matrix(np.ones((3, 3), dtype=bool), 2, method="dfs")


@given(structured_matrices(), st.integers(1, 6))
def test_kernels_emit_only_true_closed_l_connections(M, l):
    # Before maximal extraction both kernels may emit dominated rows, but never a false one.
    from .naive import naive_closed_connections

    closed = naive_closed_connections(M)
    A = np.ascontiguousarray(M, dtype=np.uint8)
    for kernel in (flood_region, skywave_region):
        for row in map(tuple, kernel(A, l)):
            assert row in closed and min(row[1] - row[0], row[3] - row[2]) + 1 >= l


@given(random_matrices(max_side=26), st.integers(1, 4), st.integers(1, 5))
def test_flood_with_narrow_batches_matches_naive(M, l, batch):
    # Narrow batches force many sweeps, so cross-batch dominance pruning is exercised hard.
    from wtsj_core.maximal import maximal_connections

    rows = maximal_connections(flood_region(np.ascontiguousarray(M, dtype=np.uint8), l, batch))
    assert list(map(tuple, rows.tolist())) == naive_join_matrix(M, l)


@given(structured_matrices(), st.integers(1, 6), st.integers(1, 3))
def test_flood_with_narrow_batches_on_structures(M, l, batch):
    from wtsj_core.maximal import maximal_connections

    rows = maximal_connections(flood_region(np.ascontiguousarray(M, dtype=np.uint8), l, batch))
    assert list(map(tuple, rows.tolist())) == naive_join_matrix(M, l)
