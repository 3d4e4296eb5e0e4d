"""l_eps_join on smooth multi-dimensional sequences against the brute-force reference."""
from __future__ import annotations

import numpy as np
import pytest
from hypothesis import given
from hypothesis import strategies as st

from wtsj_core import l_eps_join

from .naive import naive_l_eps_join
from .smooth import plant, random_walk


def as_rows(connections):
    return [(c.p_start, c.p_end, c.q_start, c.q_end) for c in connections]


@st.composite
def smooth_pairs(draw):
    rng = np.random.default_rng(draw(st.integers(0, 2**32 - 1)))
    dim = draw(st.sampled_from([1, 2, 5, 30]))
    step = draw(st.sampled_from([0.01, 0.03, 0.08]))
    P = random_walk(rng, draw(st.integers(10, 70)), dim, step)
    Q = random_walk(rng, draw(st.integers(10, 70)), dim, step)
    if draw(st.booleans()):
        Q = plant(rng, P, Q, draw(st.integers(5, 40)), draw(st.floats(0.7, 1.3)))
    return P, Q


@given(smooth_pairs(), st.sampled_from([0.05, 0.1, 0.2, 0.3, 0.5]), st.integers(1, 25))
def test_matches_naive_reference(pair, eps, l):
    P, Q = pair
    expected = naive_l_eps_join(P, Q, eps, l)
    for method in ("flood", "skywave"):
        for use_filter in (True, False):
            assert as_rows(l_eps_join(P, Q, eps, l, method=method, use_filter=use_filter)) == expected


def test_planted_warped_segment_is_found():
    rng = np.random.default_rng(5)
    P = random_walk(rng, 400, 30, 0.02)
    Q = plant(rng, P, random_walk(rng, 380, 30, 0.02), 150, 1.2, jitter=0.002)
    result = l_eps_join(P, Q, 0.25, 60)
    assert as_rows(result) == naive_l_eps_join(P, Q, 0.25, 60)
    assert any(c.score >= 100 and 0.9 < c.time_scale < 1.5 for c in result)


def test_float32_input_equals_float64_of_same_values():
    rng = np.random.default_rng(2)
    P = random_walk(rng, 60, 4).astype(np.float32)
    Q = random_walk(rng, 50, 4).astype(np.float32)
    assert l_eps_join(P, Q, 0.2, 5) == l_eps_join(P.astype(np.float64), Q.astype(np.float64), 0.2, 5)


def test_l_longer_than_a_sequence_gives_empty_result():
    P = np.zeros((10, 2))
    assert l_eps_join(P, np.zeros((4, 2)), 1.0, 5) == []
    assert l_eps_join(P, np.zeros((4, 2)), 1.0, 4)[0].score == 4


def test_identical_sequences_join_end_to_end():
    P = random_walk(np.random.default_rng(3), 120, 3)
    result = l_eps_join(P, P, 0.05, 30)
    assert any(c.p_start == 0 and c.p_end == 119 and c.q_start == 0 and c.q_end == 119 for c in result)


@pytest.mark.parametrize(
    "kwargs, message",
    [
        (dict(P=np.zeros((0, 3))), "P is empty"),
        (dict(Q=np.zeros((3, 2))), "differ in dimension"),
        (dict(eps=-1.0), "eps must be"),
        (dict(l=0), "l must be"),
        (dict(method="bfs"), "method"),
    ],
)
def test_bad_arguments_raise(kwargs, message):
    args = dict(P=np.zeros((5, 3)), Q=np.zeros((5, 3)), eps=0.1, l=2) | kwargs
    with pytest.raises(ValueError, match=message):
        l_eps_join(**args)


def test_nan_frame_raises_with_its_index():
    P = np.zeros((5, 3))
    P[4] = np.nan
    with pytest.raises(ValueError, match="P frame 4 contains NaN"):
        l_eps_join(P, np.zeros((5, 3)), 0.1, 2)
