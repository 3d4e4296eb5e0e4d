"""Block pairs within the threshold: every consumer keeps the same pairs, and never one too few.

* Exactness of the test: the block matrix, the pre-test, the online lookup and the grid's cells
  agree with the brute force test (:func:`tests.naive.naive_close_pairs`) on references placed
  exactly at the threshold, one ulp inside and one ulp outside it.
* Safety of the threshold: every block pair holding an eps-matching frame pair
  (:func:`tests.naive.naive_block_pairs_to_keep`) is kept, also when the frames lie on a line at
  exactly eps and delta, where only rounding decides; and the join then equals the BFS reference.
"""
from __future__ import annotations

import numpy as np
from hypothesis import given
from hypothesis import strategies as st

from jobs.serving.online import BlockIndex
from wtsj_core import join_sequences
from wtsj_core.block_pairs import SLACK, block_threshold, cell_side, pair_matrix
from wtsj_core.blockwise import block_matching_matrix, blocks_may_connect
from wtsj_core.grid import cell_keys, fit_projection
from wtsj_core.summary import Summary

from .naive import (
    naive_block_pairs_to_keep, naive_close_pairs, naive_l_eps_join, naive_squared_distance,
)


def singleton_blocks(P, delta) -> Summary:
    """A summary in which every frame is its own block (its own reference)."""
    idx = np.arange(len(P))
    return Summary.from_columns({"start": idx, "end": idx, "ref_index": idx}, np.asarray(P, dtype=np.float64), delta)


def as_matrix(pairs, m, n) -> np.ndarray:
    M = np.zeros((m, n), dtype=np.uint8)
    for i, j in pairs:
        M[i, j] = 1
    return M


def lookup_pairs(query, library, eps, delta, projection) -> tuple[set, BlockIndex]:
    """The online index's pairs (query frame, library row), every frame its own block."""
    chunks = np.array_split(np.asarray(library), min(3, len(library)))
    features = {f"s{k}": c for k, c in enumerate(chunks)}
    params = BlockIndex.from_features({"x": chunks[0]}, eps, 1, delta, dims=1).params
    index = BlockIndex(features, {s: singleton_blocks(f, delta) for s, f in features.items()}, projection, params)
    q, lib = index.lookup(singleton_blocks(query, delta))
    return set(zip(q.tolist(), lib.tolist())), index


def chebyshev(a, b) -> int:
    return int(np.abs(np.asarray(a) - np.asarray(b)).max())


@st.composite
def references_at_the_threshold(draw):
    """Two reference sets B near A: along one axis at exactly the threshold T and one ulp around
    it (the other coordinates equal, so the computed squared distance is exactly fl(s * s)), along
    random directions at T times 1 -/+ 1e-12, or anywhere."""
    rng = np.random.default_rng(draw(st.integers(0, 2**32 - 1)))
    dim = draw(st.sampled_from([1, 2, 3, 30]))
    eps = draw(st.sampled_from([0.0, 0.05, 0.25]) | st.floats(0.0, 1.0))
    delta = draw(st.sampled_from([0.01, 0.1]) | st.floats(1e-3, 0.5))
    scale = draw(st.sampled_from([0.5, 1.0, 30.0]))
    T = block_threshold(eps, delta, delta)
    A = rng.uniform(-scale, scale, (draw(st.integers(1, 8)), dim))
    plan = [(int(rng.integers(len(A))), int(rng.integers(dim)),
             draw(st.sampled_from(["at", "below", "above", "near", "any"])), float(rng.choice([-1.0, 1.0])))
            for _ in range(draw(st.integers(1, 12)))]
    for i, k, kind, _ in plan:
        if kind in ("at", "below", "above"):
            A[i, k] = 0.0
    B = []
    for i, k, kind, sign in plan:
        b = A[i].copy()
        if kind in ("at", "below", "above"):
            b[k] = sign * {"at": T, "below": np.nextafter(T, 0.0), "above": np.nextafter(T, np.inf)}[kind]
        elif kind == "near":
            u = rng.normal(size=dim)
            b += u / np.linalg.norm(u) * T * (1.0 + sign * 1e-12)
        else:
            b = rng.uniform(-scale, scale, dim)
        B.append(b)
    return A, np.array(B), eps, delta, [kind for _, _, kind, _ in plan]


@given(references_at_the_threshold(), st.integers(1, 3), st.booleans(), st.integers(0, 3))
def test_every_consumer_keeps_exactly_the_pairs_within_the_threshold(case, dims, axis_aligned, seed):
    A, B, eps, delta, kinds = case
    T = block_threshold(eps, delta, delta)
    expected = as_matrix(naive_close_pairs(A, B, T), len(A), len(B))
    # The placed pairs sit where they were meant to: at and one ulp inside T are within, one ulp outside is not.
    for b, kind in enumerate(kinds):
        if kind in ("at", "below"):
            assert expected[:, b].any()
    got = pair_matrix(A, B, T)
    assert np.array_equal(got, expected)
    sA, sB = singleton_blocks(A, delta), singleton_blocks(B, delta)
    assert np.array_equal(block_matching_matrix(sA, sB, eps), expected)
    assert blocks_may_connect(sA, sB, eps, 1) == bool(expected.any())

    dim = A.shape[1]
    dims = min(dims, dim)
    projection = np.eye(dim)[:dims] if axis_aligned else fit_projection(np.vstack([A, B]), dims, seed)
    found, index = lookup_pairs(A, B, eps, delta, projection)
    assert found == set(naive_close_pairs(A, index._refs, T))
    # The grid's cells: every pair within T is in equal or adjacent cells.
    side = cell_side(eps, delta)
    ka, kb = cell_keys(A, projection, side), cell_keys(B, projection, side)
    for i, j in zip(*np.nonzero(expected)):
        assert chebyshev(ka[i], kb[j]) <= 1


@st.composite
def pairs_on_cell_borders(draw):
    """References just below a cell border of the first projected axis, partners at T along it."""
    rng = np.random.default_rng(draw(st.integers(0, 2**32 - 1)))
    dim = draw(st.sampled_from([2, 3, 30]))
    eps = draw(st.floats(0.01, 1.0))
    delta = draw(st.floats(1e-3, 0.5))
    projection = fit_projection(rng.normal(size=(dim + 1, dim)), draw(st.integers(1, min(3, dim))), 0)
    side, T = cell_side(eps, delta), block_threshold(eps, delta, delta)
    u = projection[0]
    A, B = [], []
    for _ in range(draw(st.integers(1, 10))):
        c = int(rng.integers(-50, 50))
        ulps = draw(st.integers(0, 4))
        x = float(c * side)
        for _ in range(ulps):
            x = np.nextafter(x, -np.inf)
        other = rng.normal(size=dim) * draw(st.sampled_from([0.0, 0.1, 1.0]))
        other -= projection.T @ (projection @ other)  # orthogonal to the projected axes
        a = x * u + other
        A.append(a)
        B.append(a + u * T * draw(st.sampled_from([1.0 - 1e-15, 1.0, 1.0 + 1e-15])))
    return np.array(A), np.array(B), eps, delta, projection


@given(pairs_on_cell_borders())
def test_pairs_within_the_threshold_never_straddle_two_cells(case):
    A, B, eps, delta, projection = case
    T = block_threshold(eps, delta, delta)
    side = cell_side(eps, delta)
    ka, kb = cell_keys(A, projection, side), cell_keys(B, projection, side)
    within = naive_close_pairs(A, B, T)
    for i, j in within:
        assert chebyshev(ka[i], kb[j]) <= 1
    found, index = lookup_pairs(A, B, eps, delta, projection)
    assert found == set(naive_close_pairs(A, index._refs, T))


def smallest_radius(d2: float) -> float:
    """The smallest float r with r * r >= d2 (the computed test ``d2 <= r * r`` just passes)."""
    r = float(np.sqrt(d2))
    while r * r < d2:
        r = float(np.nextafter(r, np.inf))
    while r > 0 and (lower := float(np.nextafter(r, 0.0))) * lower >= d2:
        r = lower
    return r


@st.composite
def frames_on_a_line(draw):
    """Blocks of two frames whose worst frame pair lies on a line: reference of P, its frame at
    delta_P, the matching frame of Q at eps, Q's reference at delta_Q. eps and the deltas are the
    smallest floats the computed tests accept, so the references are as far apart as any pair
    that holds a match can be: only the slack keeps the pair."""
    rng = np.random.default_rng(draw(st.integers(0, 2**32 - 1)))
    dim = draw(st.sampled_from([1, 2, 3, 30]))
    eps0 = draw(st.floats(0.001, 0.5))
    dp0, dq0 = draw(st.floats(0.001, 0.3)), draw(st.floats(0.001, 0.3))
    n = draw(st.integers(1, 4))
    scale = draw(st.sampled_from([1.0, 10.0]))
    P, Q = [], []
    for _ in range(n):
        u = rng.normal(size=dim)
        u /= np.linalg.norm(u)
        r_p = rng.uniform(-scale, scale, dim)
        p = r_p + dp0 * u
        q = p + eps0 * u
        P += [r_p, p]
        Q += [q, q + dq0 * u]
    order = rng.permutation(n)  # partners in another block order
    Q = [Q[2 * k + h] for k in order for h in (0, 1)]
    P, Q = np.array(P), np.array(Q)
    delta_p = smallest_radius(max(naive_squared_distance(P, P, 2 * k, 2 * k + 1) for k in range(n)))
    delta_q = smallest_radius(max(naive_squared_distance(Q, Q, 2 * k, 2 * k + 1) for k in range(n)))
    eps = smallest_radius(max(
        naive_squared_distance(P, Q, 2 * k + 1, 2 * j) for k, j in enumerate(np.argsort(order))
    ))
    return P, Q, eps, delta_p, delta_q


def two_frame_blocks(P, delta, ref_first: bool) -> Summary:
    start = np.arange(0, len(P), 2)
    ref = start if ref_first else start + 1
    return Summary.from_columns({"start": start, "end": start + 1, "ref_index": ref}, P, delta)


@given(frames_on_a_line(), st.integers(1, 3))
def test_every_block_pair_holding_a_match_is_kept(case, dims):
    P, Q, eps, delta_p, delta_q = case
    sP, sQ = two_frame_blocks(P, delta_p, True), two_frame_blocks(Q, delta_q, False)
    blocks = [(int(s), int(s) + 1) for s in sP.start]
    keep = naive_block_pairs_to_keep(P, Q, blocks, blocks, eps)
    assert len(keep) >= len(blocks)  # every partner pair matches, at exactly eps
    B = block_matching_matrix(sP, sQ, eps)
    assert all(B[a, b] for a, b in keep)
    assert blocks_may_connect(sP, sQ, eps, 1)
    rows, _ = join_sequences(P, Q, eps, 1, summaries=(sP, sQ))
    assert sorted(map(tuple, rows.tolist())) == sorted(naive_l_eps_join(P, Q, eps, 1))

    # The online index and the grid, with one radius for both sides (the index's rule).
    delta = max(delta_p, delta_q)
    projection = fit_projection(np.vstack([sP.refs, sQ.refs]), min(dims, P.shape[1]), 0)
    found, index = lookup_pairs(sP.refs, sQ.refs, eps, delta, projection)
    row_of = {tuple(r): k for k, r in enumerate(index._refs.tolist())}
    assert all((a, row_of[tuple(sQ.refs[b].tolist())]) in found for a, b in keep)
    side = cell_side(eps, delta)
    kp, kq = cell_keys(sP.refs, projection, side), cell_keys(sQ.refs, projection, side)
    assert all(chebyshev(kp[a], kq[b]) <= 1 for a, b in keep)


def test_the_slack_is_small_and_the_cells_wider_than_the_threshold():
    t = block_threshold(0.25, 0.1, 0.1)
    assert 0.45 < t <= 0.45 * (1 + 2 * SLACK)
    assert t < cell_side(0.25, 0.1) <= t * (1 + 2 * SLACK)
    assert block_threshold(0.0, 1e-300, 1e-300) ** 2 > 0  # no underflow to a zero threshold
