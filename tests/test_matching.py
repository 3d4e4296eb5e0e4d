"""matching_matrix against the definition, including entries exactly at the threshold."""
from __future__ import annotations

import numpy as np
import pytest
from hypothesis import given
from hypothesis import strategies as st
from hypothesis.extra.numpy import arrays

from wtsj_core import matching_matrix

from .naive import naive_matching_matrix

finite = st.floats(-4, 4, allow_nan=False, allow_infinity=False, width=32)


@st.composite
def sequence_pairs(draw):
    d = draw(st.integers(1, 6))
    P = draw(arrays(np.float32, (draw(st.integers(1, 12)), d), elements=finite))
    Q = draw(arrays(np.float32, (draw(st.integers(1, 12)), d), elements=finite))
    return P, Q


@given(sequence_pairs(), st.floats(0, 6, allow_nan=False))
def test_matches_definition(pair, eps):
    P, Q = pair
    assert (matching_matrix(P, Q, eps) == naive_matching_matrix(P, Q, eps)).all()


@given(sequence_pairs(), st.data())
def test_threshold_equal_to_an_exact_distance(pair, data):
    # eps set to one of the actual distances: the boundary case the BLAS shortcut could miss.
    P, Q = pair
    i = data.draw(st.integers(0, len(P) - 1))
    j = data.draw(st.integers(0, len(Q) - 1))
    eps = float(np.sqrt(np.sum((P[i].astype(np.float64) - Q[j].astype(np.float64)) ** 2)))
    got = matching_matrix(P, Q, eps)
    assert (got == naive_matching_matrix(P, Q, eps)).all()


def test_large_offsets_do_not_break_exactness():
    # Big norms make |p|^2 + |q|^2 - 2pq cancel badly; the exact re-check must still decide.
    rng = np.random.default_rng(0)
    P = 1e4 + rng.random((40, 30)) * 0.05
    Q = 1e4 + rng.random((35, 30)) * 0.05
    eps = float(np.median(np.linalg.norm(P[:, None] - Q[None], axis=2)))
    assert (matching_matrix(P, Q, eps) == naive_matching_matrix(P, Q, eps)).all()


def test_one_dimensional_input_is_one_feature():
    assert matching_matrix([0.0, 1.0], [0.1, 2.0], 0.2).tolist() == [[1, 0], [0, 0]]


def test_chunked_rows_cover_the_whole_matrix():
    rng = np.random.default_rng(1)
    P, Q = rng.random((1100, 3)), rng.random((7, 3))
    assert (matching_matrix(P, Q, 0.3) == naive_matching_matrix(P, Q, 0.3)).all()


@pytest.mark.parametrize(
    "P, Q, eps, message",
    [
        (np.zeros((0, 3)), np.zeros((2, 3)), 0.1, "P is empty"),
        (np.zeros((2, 3)), np.zeros((0, 3)), 0.1, "Q is empty"),
        (np.zeros((2, 3)), np.zeros((2, 4)), 0.1, "differ in dimension"),
        (np.zeros((2, 2, 2)), np.zeros((2, 4)), 0.1, "1-D or 2-D"),
        (np.zeros((2, 3)), np.zeros((2, 3)), -0.1, "eps must be"),
        (np.zeros((2, 3)), np.zeros((2, 3)), float("nan"), "eps must be"),
        (np.zeros((2, 3)), np.zeros((2, 3)), "0.1", "eps must be"),
        (np.array([["x"]]), np.zeros((2, 1)), 0.1, "numbers"),
    ],
)
def test_bad_input_raises(P, Q, eps, message):
    with pytest.raises(ValueError, match=message):
        matching_matrix(P, Q, eps)


def test_nan_frame_is_named():
    Q = np.zeros((5, 3))
    Q[3, 1] = np.nan
    with pytest.raises(ValueError, match="Q frame 3 contains NaN"):
        matching_matrix(np.zeros((2, 3)), Q, 0.1)


def test_inf_frame_is_named():
    P = np.zeros((4, 2))
    P[2, 0] = np.inf
    with pytest.raises(ValueError, match="P frame 2 contains inf"):
        matching_matrix(P, np.zeros((2, 2)), 0.1)


@pytest.mark.parametrize("scale", [1e-38, 1e-30, 1e-160, 1e18, 1e60])
def test_tiny_and_huge_magnitudes_stay_exact(scale):
    # float32 products underflow or overflow at these scales; the re-check must still decide.
    rng = np.random.default_rng(4)
    P = rng.random((9, 5)) * scale
    Q = np.vstack([P[:3], rng.random((6, 5)) * scale])
    for eps in (0.0, float(np.linalg.norm(P[0] - Q[4])), 0.5 * scale):
        assert (matching_matrix(P, Q, eps) == naive_matching_matrix(P, Q, eps)).all()
