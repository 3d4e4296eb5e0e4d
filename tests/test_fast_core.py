"""The fast exact core paths against the slow references of tests/naive.py.

Covered: the compiled maximal extraction (and its fallback), the one-pass reach bounds and open
nodes, bit-parallel flooding on adversarial run structures and with many batches, the float32
screened distance on frames at the threshold at every scale, the screened fill of multi-frame
blocks, and the block-wise join on real CMU and Bandai pairs.
"""
from __future__ import annotations

from collections import deque
from functools import lru_cache

import numpy as np
import pytest
from hypothesis import given, settings
from hypothesis import strategies as st

from wtsj_core import join_matrix, join_sequences, join_trusted, summarize
from wtsj_core.blockwise import block_matching_matrix, region_matrix
from wtsj_core.flooding import flood_region
from wtsj_core.maximal import maximal_connections, maximal_rows, maximal_sweep
from wtsj_core.mocap import iter_library, load_features
from wtsj_core.reach import first_node_from, last_node_at_or_before, reach_and_opens, reach_bounds
from wtsj_core.screened_distance import screen_pair, screen_thresholds, screened_match
from wtsj_core.validation import check_pair

from .matrices import fed_block, random_matrices, structured_matrices
from .mocap_helpers import SHARED_CMU
from .naive import (
    naive_close_pairs,
    naive_closed_connections,
    naive_join_matrix,
    naive_l_eps_join,
    naive_matching_matrix,
    naive_maximal,
)


def examples(n):
    return settings(deadline=None, max_examples=n)


def as_rows(connections):
    return [(c.p_start, c.p_end, c.q_start, c.q_end) for c in connections]


def score(row):
    return min(row[1] - row[0], row[3] - row[2]) + 1


def maximal_by_definition(rows):
    """naive_maximal vectorized with numpy (the same definition), for thousands of rows."""
    R = np.unique(np.asarray(rows, dtype=np.int64).reshape(-1, 4), axis=0)
    keep = np.ones(len(R), dtype=bool)
    for s in range(0, len(R), 256):
        C = R[s : s + 256]
        dominated = ((R[None, :, 0] <= C[:, None, 0]) & (R[None, :, 1] >= C[:, None, 1])
                     & (R[None, :, 2] <= C[:, None, 2]) & (R[None, :, 3] >= C[:, None, 3]))
        dominated[np.arange(len(C)), np.arange(s, s + len(C))] = False  # rows are distinct
        keep[s : s + len(C)] = ~dominated.any(axis=1)
    return sorted(map(tuple, R[keep].tolist()), key=lambda r: (r[0], r[2], r[1], r[3]))


# -- maximal extraction -------------------------------------------------------------------------
@st.composite
def connection_rows(draw, limit=None):
    """(k, 4) int64 rows: random, with duplicates, nested chains, equal sizes, at and past 4096."""
    kind = draw(st.sampled_from(["random", "duplicates", "chains", "same_size", "large", "flood",
                                    "shared_starts"]))
    rng = np.random.default_rng(draw(st.integers(0, 2**32 - 1)))
    k = draw(st.integers(0, 120))
    span = draw(st.sampled_from([6, 30, 300, 4000]))
    if kind == "flood":  # what the kernels hand over: closed connections, many dominated
        M = rng.random((draw(st.integers(1, 40)), draw(st.integers(1, 40)))) < rng.choice([0.4, 0.7, 0.9])
        rows = flood_region(np.ascontiguousarray(M, dtype=np.uint8), int(rng.integers(1, 4)))
    elif kind == "chains":  # each row nested in the one before it, plus unrelated siblings
        rows = []
        while len(rows) < k:
            p0, q0 = rng.integers(0, span, 2)
            p1, q1 = p0 + rng.integers(0, span), q0 + rng.integers(0, span)
            for _ in range(int(rng.integers(1, 12))):
                rows.append((p0, p1, q0, q1))
                p0, q0 = p0 + rng.integers(0, 3), q0 + rng.integers(0, 3)
                p1, q1 = max(p0, p1 - rng.integers(0, 3)), max(q0, q1 - rng.integers(0, 3))
        rows = np.array(rows[:k], dtype=np.int64).reshape(-1, 4)
    elif kind == "shared_starts":  # a few starts with many ends each, as a large flood emits them
        starts = rng.integers(0, span, (int(rng.integers(1, 6)), 2))
        pick = starts[rng.integers(0, len(starts), k)]
        p_len, q_len = rng.integers(0, max(2, span // 3), (2, k))
        rows = np.stack([pick[:, 0], pick[:, 0] + p_len, pick[:, 1], pick[:, 1] + q_len], axis=1)
    elif kind == "same_size":  # ties of the size order, mostly mutually non-dominating
        size = int(rng.integers(0, 2 * span))
        a = rng.integers(0, span, k)
        pl = rng.integers(0, size + 1, k)
        b = rng.integers(0, span, k)
        rows = np.stack([a, a + pl, b, b + size - pl], axis=1)
    else:
        p0, q0 = rng.integers(0, span, k), rng.integers(0, span, k)
        p1, q1 = p0 + rng.integers(0, max(2, span // 3), k), q0 + rng.integers(0, max(2, span // 3), k)
        rows = np.stack([p0, p1, q0, q1], axis=1)
        if kind == "duplicates" and k:
            rows = rows[rng.integers(0, max(1, k // 4), k)]
        if kind == "large" and k:  # coordinates at and past the packed-key limit (the fallback)
            rows = rows + rng.choice([4095 - span, 4096, 5000, 1 << 20], (k, 1))
    rows = np.asarray(rows, dtype=np.int64).reshape(-1, 4)
    if limit is not None:
        rows = rows[rows.max(axis=1, initial=0) < limit] if len(rows) else rows
    return np.ascontiguousarray(rows)


@examples(400)
@given(connection_rows())
def test_maximal_rows_equal_naive(rows):
    got = maximal_rows(rows)
    assert got.dtype == np.int64 and got.shape[1:] == (4,)
    assert sorted(map(tuple, got.tolist())) == sorted(naive_maximal(rows.tolist())), rows.tolist()


@examples(200)
@given(connection_rows(limit=1 << 15), st.sampled_from([0, 1, 4, 1 << 23]))
def test_maximal_sweep_equals_naive_sorted_and_at_every_grid_limit(rows, cell_limit):
    # A small cell limit sends the sorted rows to the pairwise comparison instead of the Fenwick grid.
    kept, done = maximal_sweep(rows, cell_limit)
    assert done
    want = naive_maximal(rows.tolist())
    assert sorted(map(tuple, kept.tolist())) == sorted(want)
    assert list(map(tuple, kept.tolist())) == sorted(want, key=lambda r: (r[0], r[2], -r[1], -r[3]))


def test_maximal_sweep_declines_coordinates_past_its_packed_key():
    rows = np.array([[0, 5, 0, 5], [1, 4, 1, (1 << 15) - 1]], dtype=np.int64)
    assert maximal_sweep(rows, 1 << 23)[1]
    assert not maximal_sweep(rows + np.array([0, 0, 0, 1]), 1 << 23)[1]
    past = rows + np.array([0, 0, 0, 1])
    assert sorted(map(tuple, maximal_rows(past).tolist())) == sorted(naive_maximal(past.tolist()))
    # Negative coordinates have no packed key either; maximal_rows then takes the general path.
    below = np.array([[-3, 5, 0, 5], [-2, 4, 1, 4], [0, 9, -1, 9]], dtype=np.int64)
    assert not maximal_sweep(below, 1 << 23)[1]
    assert sorted(map(tuple, maximal_rows(below).tolist())) == sorted(naive_maximal(below.tolist()))


def test_maximal_rows_of_many_ends_per_start_equal_the_definition():
    # Thousands of rows on a few starts, most dominated within their start, some only by another
    # start's row: the same-start pass and the sweep after it must together give the definition.
    rng = np.random.default_rng(7)
    starts = np.array([[0, 0], [3, 1], [1, 4], [40, 40]])
    pick = starts[rng.integers(0, len(starts), 6000)]
    ends = rng.integers(60, 400, (6000, 2))
    rows = np.ascontiguousarray(np.stack([pick[:, 0], pick[:, 0] + ends[:, 0], pick[:, 1],
                                          pick[:, 1] + ends[:, 1]], axis=1))
    assert sorted(map(tuple, maximal_rows(rows).tolist())) == sorted(maximal_by_definition(rows))


@examples(60)
@given(connection_rows())
def test_vectorized_definition_equals_naive_maximal(rows):
    # The helper the large flooding cases use is the same definition as naive_maximal.
    assert maximal_by_definition(rows) == naive_maximal(rows.tolist())


# -- reach bounds and startable open nodes ------------------------------------------------------
def brute_reach(M):
    """Largest row and column of a node reachable from each node (itself included), by BFS."""
    h, w = M.shape
    max_row = np.full((h, w), -1, dtype=np.int64)
    max_col = np.full((h, w), -1, dtype=np.int64)
    for i, j in zip(*np.nonzero(M)):
        seen = {(i, j)}
        queue = deque([(i, j)])
        while queue:
            a, b = queue.popleft()
            for c, d in ((a + 1, b), (a, b + 1), (a + 1, b + 1)):
                if c < h and d < w and M[c, d] and (c, d) not in seen:
                    seen.add((c, d))
                    queue.append((c, d))
        max_row[i, j] = max(v[0] for v in seen)
        max_col[i, j] = max(v[1] for v in seen)
    return max_row, max_col


def brute_startable_opens(M, l, max_row, max_col):
    """Open nodes (no node among the three predecessors) whose reach allows score l, by (i + j, i)."""
    h, w = M.shape
    found = []
    for i, j in zip(*np.nonzero(M)):
        i, j = int(i), int(j)
        if any(a >= 0 and b >= 0 and M[a, b] for a, b in ((i - 1, j), (i, j - 1), (i - 1, j - 1))):
            continue
        if max_row[i, j] >= i + l - 1 and max_col[i, j] >= j + l - 1:
            found.append((i, j))
    return sorted(found, key=lambda v: (v[0] + v[1], v[0]))


def diagonal_startable_opens(A, l, max_row, max_col):
    """Startable open nodes found by walking the anti-diagonals ``i + j = s`` in order, ``i`` rising."""
    h, w = A.shape
    found = []
    for s in range(h + w - 1):
        for i in range(max(0, s - w + 1), min(h, s + 1)):
            j = s - i
            if i > h - l or j > w - l or not A[i, j]:
                continue
            if (i > 0 and A[i - 1, j]) or (j > 0 and A[i, j - 1]) or (i > 0 and j > 0 and A[i - 1, j - 1]):
                continue
            if max_row[i, j] >= i + l - 1 and max_col[i, j] >= j + l - 1:
                found.append((i, j))
    return np.array(found, dtype=np.int64).reshape(-1, 2)


@st.composite
def small_structures(draw):
    M = draw(st.one_of(random_matrices(max_side=16), structured_matrices()))
    return M[:16, :16]


def checkreach_and_opens(M, l):
    A = np.ascontiguousarray(M, dtype=np.uint8)
    h, w = A.shape
    bounds, opens, nodes = reach_and_opens(A, l)
    assert nodes == int(A.sum())
    assert bounds.shape == (h, w, 2)
    assert bounds.dtype == np.int32 and opens.dtype == np.int64
    max_row, max_col = bounds[:, :, 0], bounds[:, :, 1]
    on = A != 0  # the bounds are defined on the nodes only
    ref_row, ref_col = brute_reach(M)
    np.testing.assert_array_equal(max_row[on], ref_row[on])
    np.testing.assert_array_equal(max_col[on], ref_col[on])
    assert [tuple(v) for v in opens.tolist()] == brute_startable_opens(M, l, ref_row, ref_col)
    # And exactly what the dense bounds and the diagonal-order scan (the flood's former inputs) give.
    old_row, old_col = reach_bounds(A)
    np.testing.assert_array_equal(max_row[on], old_row[on])
    np.testing.assert_array_equal(max_col[on], old_col[on])
    old_opens = diagonal_startable_opens(A, l, old_row, old_col)
    assert old_opens.dtype == opens.dtype and np.array_equal(opens, old_opens)


@examples(300)
@given(small_structures(), st.integers(1, 18))
def test_reach_and_opens_equal_brute_force_and_the_old_pair(M, l):
    checkreach_and_opens(M, l)


@pytest.mark.parametrize("shape", [(1, 1), (1, 9), (9, 1), (16, 16), (5, 13)])
def test_reach_and_opens_on_full_and_empty_matrices(shape):
    for M in (np.ones(shape, dtype=bool), np.zeros(shape, dtype=bool)):
        for l in range(1, max(shape) + 2):
            checkreach_and_opens(M, l)



@st.composite
def gap_rows(draw):
    # A row with long gaps (the word-wide skips) and short ones, and a start and a stop inside it.
    w = draw(st.integers(1, 90))
    row = np.zeros(w, dtype=np.uint8)
    for at in draw(st.lists(st.integers(0, w - 1), max_size=6)):
        row[at:at + draw(st.integers(1, 4))] = 1
    j = draw(st.integers(-1, w - 1))
    last = draw(st.integers(0, w - 1))
    return row, j, last


@examples(400)
@given(gap_rows())
def test_gap_skips_find_the_nearest_node_of_the_definition(case):
    row, j, last = case
    before = [c for c in range(j, -1, -1) if row[c]]
    assert last_node_at_or_before(row, j) == (before[0] if before else -1)
    after = [c for c in range(max(j, 0), last + 1) if row[c]]
    if j >= 0:
        assert first_node_from(row, j, last) == (after[0] if after else max(j, last + 1))

# -- flooding on adversarial run structures -----------------------------------------------------
def bands(m, n, thick, gap, links, seed):
    """Full-width horizontal bands of ``thick`` rows, ``gap`` empty rows apart, a few cells linking them."""
    i = np.arange(m)[:, None]
    M = np.broadcast_to((i % (thick + gap)) < thick, (m, n)).copy()
    rng = np.random.default_rng(seed)
    M[rng.integers(0, m, links), rng.integers(0, n, links)] = True
    return M


def stairs(m, n, run_h, run_v, thick):
    """Horizontal runs of ``run_h`` cells and vertical runs of ``run_v`` cells, ``thick`` wide."""
    M = np.zeros((m, n), dtype=bool)
    i = j = 0
    while i < m and j < n:
        M[i : i + thick, j : j + run_h] = True
        j = min(n - 1, j + run_h - 1)
        M[i : i + run_v, j : j + thick] = True
        i = min(m - 1, i + run_v - 1)
        if i == m - 1 and j == n - 1:
            break
        i, j = i + 1, j + 1
    return M


def holey_block(m, n, holes, shape, seed):
    """All ones with holes: single cells, L-shaped triples (which make open nodes) or cut lines."""
    M = np.ones((m, n), dtype=bool)
    rng = np.random.default_rng(seed)
    for _ in range(holes):
        a, b = int(rng.integers(0, m)), int(rng.integers(0, n))
        if shape == "cell":
            M[a, b] = False
        elif shape == "ell":
            M[a, b] = False
            M[min(a + 1, m - 1), b] = False
            M[a, min(b + 1, n - 1)] = False
        else:
            M[a, : int(rng.integers(1, n + 1))] = False
    return M


def gapped_diagonals(m, n, spacing, gaps, seed):
    """Diagonals ``i - j = 0 (mod spacing)`` with single-cell gaps."""
    i, j = np.indices((m, n))
    M = (i - j) % spacing == 0
    rng = np.random.default_rng(seed)
    on = np.argwhere(M)
    for a, b in on[rng.choice(len(on), min(gaps, len(on)), replace=False)]:
        M[a, b] = False
    return M


def checkerboard(m, n, cell):
    i, j = np.indices((m, n))
    return (i // cell + j // cell) % 2 == 0


@st.composite
def run_structures(draw, max_side=40):
    """Long bands, staircases, holes in a full block, gapped diagonals, checkerboards, mixtures."""
    kind = draw(st.sampled_from(["hbands", "vbands", "stairs", "holes", "diagonals", "checker", "mix"]))
    side = st.one_of(st.integers(1, 12), st.integers(12, max_side))
    m, n = draw(side), draw(side)
    seed = draw(st.integers(0, 10**6))
    small = st.integers(1, 5)
    if kind in ("hbands", "vbands"):
        a, b = (m, n) if kind == "hbands" else (n, m)
        M = bands(a, b, draw(small), draw(st.integers(1, 4)), draw(st.integers(0, 6)), seed)
        M = M if kind == "hbands" else M.T
    elif kind == "stairs":
        M = stairs(m, n, draw(st.integers(1, 12)), draw(st.integers(1, 12)), draw(st.integers(1, 3)))
    elif kind == "holes":
        M = holey_block(m, n, draw(st.integers(1, 12)), draw(st.sampled_from(["cell", "ell", "line"])), seed)
    elif kind == "diagonals":
        M = gapped_diagonals(m, n, draw(st.integers(1, 4)), draw(st.integers(1, 10)), seed)
    elif kind == "checker":
        M = checkerboard(m, n, draw(small))
    else:
        M = checkerboard(m, n, draw(small)) | bands(m, n, 1, draw(st.integers(2, 8)), 0, seed)
        M ^= np.random.default_rng(seed).random((m, n)) < 0.03
    return np.ascontiguousarray(M, dtype=bool)


@st.composite
def lengths_for(draw, M):
    side = min(M.shape)
    return draw(st.sampled_from(sorted({1, 2, 3, max(1, side // 2), max(1, side - 2), max(1, side - 1), side})))


def check_flood(M, l, batch, expected, closed):
    A = np.ascontiguousarray(M, dtype=np.uint8)
    raw = flood_region(A, l, batch)
    bad = [r for r in map(tuple, raw.tolist()) if r not in closed or score(r) < l]
    assert not bad, ("not closed l-connections", bad[:5], l, batch)
    got = list(map(tuple, maximal_connections(raw).tolist()))
    assert got == expected, (l, batch, M.astype(int).tolist() if M.size <= 1024 else M.shape)


@examples(600)
@given(run_structures(), st.data(), st.integers(1, 64))
def test_flood_on_run_structures_equals_naive(M, data, batch):
    l = data.draw(lengths_for(M))
    expected = naive_join_matrix(M, l)
    check_flood(M, l, batch, expected, naive_closed_connections(M))
    for method in ("flood", "skywave"):
        for use_filter in (True, False):
            assert as_rows(join_matrix(M, l, method=method, use_filter=use_filter)) == expected


def comb(opens, teeth):
    """Non-dominating open nodes on an anti-diagonal, each dropping a strand onto a bar with
    ``teeth`` one-cell teeth: every open node reaches every tooth (many more rows than opens)."""
    bar = 2 * opens
    M = np.zeros((bar + 2, bar + 2 * teeth + 1), dtype=bool)
    for k in range(opens):
        M[k:bar, 2 * (opens - 1 - k)] = True
    M[bar, :] = True
    M[bar + 1, bar + 1 :: 2] = True
    return M


def diagonals_into_block(size, block, gaps, seed):
    """Gapped diagonals every other cell, all running into a dense block at the far corner."""
    M = gapped_diagonals(size, size, 2, gaps, seed)
    M[size - block :, size - block :] = True
    return M


def sparse(size, density, seed):
    return np.random.default_rng(seed).random((size, size)) < density


MANY_OPENS = {
    "fed-block": lambda: fed_block(170, 170, 20, 150, seed=2),
    "diagonals-into-block": lambda: diagonals_into_block(150, 30, 40, seed=5),
    "sparse": lambda: sparse(70, 0.3, seed=11),
    "percolating": lambda: sparse(80, 0.5, seed=11),
    "holes": lambda: holey_block(70, 70, 320, "ell", seed=4),
    "comb": lambda: comb(130, 60),
}


# Their answers: naive_closed_connections, then maximal_by_definition (naive_maximal itself is
# quadratic in Python, and the comb alone has about 8,000 closed connections).
@lru_cache(maxsize=None)
def many_opens_case(name):
    M = MANY_OPENS[name]()
    return M, frozenset(naive_closed_connections(M))


@lru_cache(maxsize=None)
def many_opens_expected(name, l):
    M, closed = many_opens_case(name)
    return maximal_by_definition([c for c in closed if score(c) >= l] or np.empty((0, 4)))


MANY_OPENS_L = {"fed-block": (1, 5, 20), "diagonals-into-block": (1, 3, 20), "sparse": (1, 2),
                "percolating": (1, 4, 8), "holes": (1, 8, 15), "comb": (1, 60)}


@pytest.mark.parametrize("name", sorted(MANY_OPENS))
def test_many_opens_cases_are_not_vacuous(name):
    # More than two batches of 64 startable open nodes at every l used below.
    M, _ = many_opens_case(name)
    for l in MANY_OPENS_L[name]:
        assert len(reach_and_opens(np.ascontiguousarray(M, dtype=np.uint8), l)[1]) > 128, (name, l)
        assert many_opens_expected(name, l)


def test_comb_overflows_the_first_output_buffer():
    # Every open node reaches every tooth: more raw rows than flood_region first allocates.
    M, _ = many_opens_case("comb")
    A = np.ascontiguousarray(M, dtype=np.uint8)
    n_open = len(reach_and_opens(A, 1)[1])
    assert len(flood_region(A, 1)) > 4096 + 16 * n_open


@examples(120)
@given(st.sampled_from(sorted(MANY_OPENS)), st.data(), st.integers(1, 64))
def test_flood_with_many_open_nodes_equals_naive(name, data, batch):
    # Several batches, so the cross-batch dominance pruning runs, at every batch width.
    l = data.draw(st.sampled_from(MANY_OPENS_L[name]))
    M, closed = many_opens_case(name)
    check_flood(M, l, batch, many_opens_expected(name, l), closed)


# -- float32 screened distance ------------------------------------------------------------------
def exact_d2(p, q):
    """The rule: float64 squared differences summed in feature order."""
    total = 0.0
    for a, b in zip(p.tolist(), q.tolist()):
        diff = a - b
        total += diff * diff
    return total


def boundary(p, q, k, eps2):
    """``(q_in, q_out)``: ``q`` with ``q[k]`` at the last float64 value (going away from ``p[k]``)
    whose exact squared distance to ``p`` is ``<= eps2``, and at the next float64 value; or None."""
    sign = 1.0 if q[k] >= p[k] else -1.0
    trial = q.copy()
    trial[k] = p[k]
    if exact_d2(p, trial) > eps2:
        return None
    step = max(abs(q[k] - p[k]), abs(p[k]) * 2.0**-52, 2.0**-1074)
    while True:  # the squared distance is monotone in q[k] on this side of p[k]
        trial[k] = p[k] + sign * step
        if exact_d2(p, trial) > eps2:
            break
        step *= 2
    inside, outside = p[k], trial[k]
    while True:
        mid = inside + (outside - inside) / 2
        if mid in (inside, outside):
            break
        trial[k] = mid
        inside, outside = (mid, outside) if exact_d2(p, trial) <= eps2 else (inside, mid)
    while np.nextafter(inside, outside) != outside:
        trial[k] = np.nextafter(inside, outside)
        inside, outside = (trial[k], outside) if exact_d2(p, trial) <= eps2 else (inside, trial[k])
    q_in, q_out = q.copy(), q.copy()
    q_in[k], q_out[k] = inside, outside
    assert exact_d2(p, q_in) <= eps2 < exact_d2(p, q_out)
    return q_in, q_out


PYTHAGOREAN = [((5,), 5), ((3, 4), 5), ((1, 2, 2), 3), ((2, 3, 6), 7), ((1, 4, 8), 9), ((2, 6, 9), 11)]


def near_frames(p, eps, rng):
    """Frames at the threshold of ``p``: one float64 ulp inside and outside it along a random direction."""
    direction = rng.normal(size=len(p))
    q = p + direction * (eps / np.linalg.norm(direction))
    pair = boundary(p, q, int(np.argmax(np.abs(direction))), eps * eps)
    return list(pair) if pair else []


def radial_frames(p, eps, rng):
    """Frames at relative distances 1 +- 1e-10 .. 1e-3 of ``eps`` from ``p``, and well inside it."""
    direction = rng.normal(size=len(p))
    direction /= np.linalg.norm(direction)
    factors = [1 + s * r for s in (-1, 1) for r in (1e-10, 1e-8, 1e-6, 1e-3)] + [rng.uniform(0, 0.9)]
    return [p + direction * (eps * f) for f in factors]


def exact_frames(dim, scale, rng):
    """``(p, [q...], eps)`` with ``|p - q|**2 == eps**2`` exactly in float64, and q one ulp off it."""
    s = 2.0 ** round(np.log2(scale))
    options = [t for t in PYTHAGOREAN if len(t[0]) <= dim]
    legs, root = options[int(rng.integers(0, len(options)))]
    p = rng.integers(-64, 65, dim) * s
    diff = np.zeros(dim)
    idx = rng.choice(dim, len(legs), replace=False)
    diff[idx] = np.array(legs) * rng.choice([-1.0, 1.0], len(legs))
    q = p + diff * s
    eps = root * s
    assert exact_d2(p, q) == eps * eps
    k = idx[0]
    out, inside = q.copy(), q.copy()
    out[k] = np.nextafter(q[k], q[k] + (q[k] - p[k]))
    inside[k] = np.nextafter(q[k], p[k])
    return p, [q, out, inside], eps


SCALES = [1.0, 0.1, 1e6, 1e12, 6e14, 3e15, 1e-30, 1e-40, 1e-46, 1e-160, 2.0**-520]
DIMS = [1, 3, 30, 31, 33]


def aligned_frames(dim, exponent, eps, sign, rng):
    """A frame ``p`` and frames at its threshold whose float32 roundings all push the pair apart
    (``sign`` 1) or together (-1): the float32 distance errs by about half the screen's bound,
    the most two frames of one sign can reach (their float32 difference is exact)."""
    unit = 2.0 ** (exponent - 23)  # float32 spacing on [2**exponent, 2**(exponent + 1))
    s = rng.choice([-1.0, 1.0], dim)
    u = s * rng.uniform(0.8, 1.0, dim)
    u /= np.linalg.norm(u)
    grid = (2.0**exponent * (1 + rng.uniform(0.06, 0.2, dim))).astype(np.float32).astype(np.float64)
    t = 1 / 64  # q sits (1/2 -+ t) ulp above a float32 value, p (1/2 +- t) ulp: both round away
    push = s * sign
    q = grid + np.where(push > 0, 0.5 - t, 0.5 + t) * unit
    steps = eps * u / unit
    p = q + (np.where(u > 0, np.floor(steps), np.ceil(steps)) + 2 * t * push) * unit
    pair = boundary(p, q, int(np.argmax(np.abs(u))), eps * eps)
    return p, list(pair) if pair else []


@st.composite
def near_threshold_sequences(draw, max_base=6):
    """``(P, Q, eps)``: Q holds frames at the threshold of P's frames (both sides, one ulp apart)."""
    dim = draw(st.sampled_from(DIMS))
    scale = draw(st.sampled_from(SCALES))
    rng = np.random.default_rng(draw(st.integers(0, 2**32 - 1)))
    kind = draw(st.sampled_from(["exact", "near", "aligned", "opposite"]))
    exponent = int(np.floor(np.log2(scale)))
    if kind == "aligned" and -100 <= exponent <= 48:
        eps = draw(st.sampled_from([0.05, 1e-3, 1e-5])) * 2.0**exponent
        P, Q = [], []
        for _ in range(draw(st.integers(1, max_base))):
            p, qs = aligned_frames(dim, exponent, eps, draw(st.sampled_from([1, -1])), rng)
            P.append(p)
            Q.extend(qs)
    elif kind == "opposite":  # p and q of opposite signs: |p| + |q| is about eps, the tightest screen
        eps = draw(st.sampled_from([0.25, 1.0])) * scale
        x = rng.normal(size=(draw(st.integers(1, max_base)), dim))
        P = list(x * (eps / 2 / np.linalg.norm(x, axis=1, keepdims=True)))
        Q = [q for p in P for q in (boundary(p, -p, int(np.argmax(np.abs(p))), eps * eps) or ())]
    elif kind == "exact":
        P, Q, eps = [], [], None
        for _ in range(draw(st.integers(1, 3))):
            p, qs, e = exact_frames(dim, scale, rng)
            if eps is None or e == eps:
                eps = e
                P.append(p)
                Q.extend(qs)
    else:
        eps = draw(st.sampled_from([0.0, 1e-7, 1e-3, 0.25, 1.0])) * scale
        offset = draw(st.sampled_from([0.0, 1.0 / 3.0, 30.0]))
        P = list((rng.uniform(-1, 1, (draw(st.integers(1, max_base)), dim)) + offset) * scale)
        Q = [q for p in P for q in near_frames(p, eps, rng)]
        Q += [q for p in P[: int(rng.integers(0, 3))] for q in radial_frames(p, eps, rng)]
    Q += list((rng.uniform(-1, 1, (int(rng.integers(0, 3)), dim))) * scale)
    if not Q:
        Q = [P[0].copy()]
    rng.shuffle(Q)
    return np.array(P, dtype=np.float64), np.array(Q, dtype=np.float64), float(eps)


def block_masks_and_regions(sP, sQ, eps, rng):
    """Block matrices (all ones, the real one, a random one) and regions (the whole, a random one)."""
    ones = np.ones((sP.n_blocks, sQ.n_blocks), dtype=np.uint8)
    masks = [ones, block_matching_matrix(sP, sQ, eps), (rng.random(ones.shape) < 0.6).astype(np.uint8)]
    a0, b0 = int(rng.integers(0, sP.n_blocks)), int(rng.integers(0, sQ.n_blocks))
    regions = [(0, sP.n_blocks - 1, 0, sQ.n_blocks - 1),
               (a0, int(rng.integers(a0, sP.n_blocks)), b0, int(rng.integers(b0, sQ.n_blocks)))]
    return masks, regions


def restricted(M, sP, sQ, B, region):
    """naive matrix of a block region, with zeros outside its matching block pairs."""
    a0, a1, b0, b1 = region
    out = np.zeros_like(M, dtype=np.uint8)
    for a in range(a0, a1 + 1):
        for b in range(b0, b1 + 1):
            if B[a, b]:
                rows, cols = slice(sP.start[a], sP.end[a] + 1), slice(sQ.start[b], sQ.end[b] + 1)
                out[rows, cols] = M[rows, cols]
    return out[sP.start[a0] : sP.end[a1] + 1, sQ.start[b0] : sQ.end[b1] + 1]


@examples(500)
@given(near_threshold_sequences(), st.sampled_from([0.05, 0.5, 3.0]), st.integers(0, 2**32 - 1))
def test_screened_region_matrix_equals_plain_and_naive(PQ, delta_rel, seed):
    P, Q, eps = PQ
    M = naive_matching_matrix(P, Q, eps)
    screen = screen_pair(P, Q, eps)
    assert (screen is None) == (max(np.abs(P).max(), np.abs(Q).max()) > 1e15)
    if screen is not None:
        eps2 = eps * eps
        got = [[screened_match(P, Q, screen.P32, screen.Q32, i, j, eps2, screen.sure, screen.unsure)
                for j in range(len(Q))] for i in range(len(P))]
        np.testing.assert_array_equal(np.array(got, dtype=bool), M)
    scale = max(np.abs(P).max(), np.abs(Q).max(), 1e-300)
    sP, sQ = summarize(P, delta_rel * scale), summarize(Q, delta_rel * scale)
    masks, regions = block_masks_and_regions(sP, sQ, eps, np.random.default_rng(seed))
    for B in masks:
        for region in regions:
            expected = restricted(M, sP, sQ, B, region)
            plain, computed = region_matrix(P, Q, sP, sQ, B, region, eps)
            np.testing.assert_array_equal(plain, expected)
            if screen is not None:
                fast, computed32 = region_matrix(P, Q, sP, sQ, B, region, eps, screen)
                np.testing.assert_array_equal(fast, expected)
                assert computed32 == computed
                # With the deltas, frames far from a block's reference skip it: same matrix.
                skipping = screen_pair(P, Q, eps, sP.delta, sQ.delta)
                np.testing.assert_array_equal(region_matrix(P, Q, sP, sQ, B, region, eps, skipping)[0], expected)


@st.composite
def motion_like_pairs(draw):
    """``(P, Q, eps, delta)``: slow random walks of 17 to 32 features (padded to 32 floats, the width
    the fill's four-row kernel is written for), so that blocks hold several frames, and a run of Q
    frames one float64 ulp either side of the threshold of some frames of P."""
    dim = draw(st.sampled_from([17, 30, 31, 32]))
    scale = draw(st.sampled_from([1.0, 1e-3, 1e6]))
    rng = np.random.default_rng(draw(st.integers(0, 2**32 - 1)))
    step = draw(st.sampled_from([0.02, 0.1, 0.5]))
    m, n = draw(st.integers(1, 40)), draw(st.integers(0, 40))
    P = np.cumsum(rng.normal(scale=step, size=(m, dim)), axis=0) * scale
    walk = np.cumsum(rng.normal(scale=step, size=(n, dim)), axis=0) * scale + P[0]
    eps = draw(st.sampled_from([0.1, 0.3, 1.0])) * scale
    targets = P[rng.permutation(m)[: draw(st.integers(0, 8))]]
    near = [q for p in targets for q in near_frames(p, eps, rng)]
    cut = int(rng.integers(0, n + 1))
    Q = np.array([*walk[:cut], *near, *walk[cut:]] or [P[0]], dtype=np.float64)
    delta = draw(st.sampled_from([0.05, 0.2, 0.6])) * scale
    return P, Q, float(eps), float(delta)


@given(motion_like_pairs(), st.integers(0, 2**32 - 1))
def test_screened_fill_of_multi_frame_blocks_equals_naive(PQ, seed):
    # Blocks of several frames at the product's padded width go through the four-row kernel
    # (rows in fours, a remainder of two or three padded to four, a last single row alone).
    P, Q, eps, delta = PQ
    M = naive_matching_matrix(P, Q, eps)
    sP, sQ = summarize(P, delta), summarize(Q, delta)
    masks, regions = block_masks_and_regions(sP, sQ, eps, np.random.default_rng(seed))
    for screen in (screen_pair(P, Q, eps), screen_pair(P, Q, eps, sP.delta, sQ.delta)):
        for B in masks:
            for region in regions:
                got, _ = region_matrix(P, Q, sP, sQ, B, region, eps, screen)
                np.testing.assert_array_equal(got, restricted(M, sP, sQ, B, region))


def largest_norm(X):
    return float(np.sqrt(max(exact_d2(x, np.zeros_like(x)) for x in X)))


@examples(200)
@given(near_threshold_sequences())
def test_screen_thresholds_are_sound_in_any_summation_order(PQ):
    # A float32 sum at or below `sure` must be a match and one above `unsure` must not, whatever
    # the order the squares are added in (the compiled kernel may reorder them).
    P, Q, eps = PQ
    if max(np.abs(P).max(), np.abs(Q).max()) > 1e15:
        return
    sure, unsure = screen_thresholds(P.shape[1], largest_norm(P), largest_norm(Q), eps)
    assert sure <= eps * eps <= unsure
    P32, Q32 = P.astype(np.float32), Q.astype(np.float32)
    for i in range(len(P)):
        for j in range(len(Q)):
            match = exact_d2(P[i], Q[j]) <= eps * eps
            squares = (P32[i] - Q32[j]) * (P32[i] - Q32[j])
            padded = np.concatenate([squares, np.zeros(-len(squares) % 16, dtype=np.float32)])
            for value in (np.add.accumulate(squares)[-1], np.add.accumulate(squares[::-1])[-1],
                          padded.reshape(-1, 16).sum(axis=0, dtype=np.float32).sum(dtype=np.float32)):
                if value <= sure:
                    assert match, (i, j, float(value), sure)
                if value > unsure:
                    assert not match, (i, j, float(value), unsure)


def test_near_threshold_frames_do_flip_float32_decisions():
    # The adversarial frames are not vacuous: float32 alone decides some of them wrongly, and the
    # screen still gets every one right.
    rng = np.random.default_rng(3)
    P = (rng.uniform(-1, 1, (40, 30)) + 1 / 3) * 1e6
    eps = 0.25e6
    Q = np.array([q for p in P for q in near_frames(p, eps, rng)])
    M = naive_matching_matrix(P, Q, eps)
    squares = (P.astype(np.float32)[:, None, :] - Q.astype(np.float32)[None, :, :]) ** 2
    float32_only = np.add.accumulate(squares, axis=2)[:, :, -1] <= np.float32(eps * eps)
    assert (float32_only != M).sum() >= 5
    sP, sQ = summarize(P, 0.1 * eps), summarize(Q, 0.1 * eps)
    B = np.ones((sP.n_blocks, sQ.n_blocks), dtype=np.uint8)
    full = (0, sP.n_blocks - 1, 0, sQ.n_blocks - 1)
    fast, _ = region_matrix(P, Q, sP, sQ, B, full, eps, screen_pair(P, Q, eps))
    np.testing.assert_array_equal(fast, M)


@st.composite
def near_threshold_walks(draw):
    """``(P, Q, eps)``: Q follows P along a random warping path, each frame at P's threshold
    (one ulp inside or outside), with a few unrelated frames; P is a random walk."""
    dim = draw(st.sampled_from(DIMS))
    scale = draw(st.sampled_from([1.0, 1e6, 1e12, 1e-30, 1e-160]))
    rng = np.random.default_rng(draw(st.integers(0, 2**32 - 1)))
    m, n = draw(st.integers(4, 30)), draw(st.integers(4, 30))
    eps = 0.25 * scale
    steps = rng.normal(size=(m, dim))
    steps *= (eps * rng.uniform(0.2, 1.6, (m, 1))) / np.linalg.norm(steps, axis=1, keepdims=True)
    P = rng.uniform(0, 1, dim) * scale + np.cumsum(steps, axis=0)
    path = np.minimum(np.cumsum(rng.integers(0, 3, n)), m - 1)
    Q = []
    for t in path:
        pair = near_frames(P[t], eps, rng)
        if pair and rng.random() < 0.9:
            Q.append(pair[0] if rng.random() < 0.8 else pair[1])
        else:
            Q.append(rng.uniform(0, 1, dim) * scale)
    return P, np.array(Q), eps


@examples(250)
@given(near_threshold_walks(), st.integers(1, 6), st.sampled_from([0.3, 1.0, 4.0]))
def test_blockwise_join_equals_naive_on_near_threshold_walks(PQ, l, delta_rel):
    P, Q, eps = PQ
    expected = sorted(naive_l_eps_join(P, Q, eps, l))
    for kwargs in ({"delta": delta_rel * eps}, {"delta": delta_rel * eps, "method": "skywave"}, {}):
        rows, _ = join_sequences(P, Q, eps, l, **kwargs)
        assert sorted(map(tuple, rows.tolist())) == expected, kwargs


# -- real data ----------------------------------------------------------------------------------
BANDAI = SHARED_CMU.parent / "bvh" / "bandai1"
# Connectable at eps 0.25, l 60, delta 0.1; from 300 x 300 to 360 x 930 frames at 120 fps.
REAL_PAIRS = [
    ("cmu", "02_01", "02_02"),
    ("bandai1", "dataset-1_bow_childish_001", "dataset-1_guide_old_001"),
    ("bandai1", "dataset-1_bow_chimpira_001", "dataset-1_bow_masculinity_001"),
    ("bandai1", "dataset-1_bow_angry_001", "dataset-1_byebye_sad_001"),
]


def test_join_trusted_equals_naive_on_real_connectable_pairs(cmu_dir):
    # The reference is entirely naive (per-entry float64 matrix, BFS join): about 12 s for these
    # pairs; a 870 x 1200 pair would take 20 s on its own, so the sample stays at this size.
    cmu = {path.stem: path for _, path in iter_library(cmu_dir)}
    eps, l, delta = 0.25, 60, 0.1
    connected = 0
    for library, a, b in REAL_PAIRS:
        path = (lambda s: cmu[s]) if library == "cmu" else (lambda s: BANDAI / f"{s}.bvh")
        P, Q = check_pair(load_features(path(a), frame_rate=120), load_features(path(b), frame_rate=120))
        rows, _ = join_trusted(P, Q, summarize(P, delta), summarize(Q, delta), eps, l)
        expected = naive_l_eps_join(P, Q, eps, l)
        assert sorted(map(tuple, rows.tolist())) == sorted(expected), (a, b)
        connected += bool(expected)
    assert connected == len(REAL_PAIRS)


@settings(max_examples=150, deadline=None)
@given(st.integers(0, 2**32 - 1), st.integers(5, 40), st.integers(5, 40), st.integers(1, 12))
def test_join_from_the_pre_tests_blocks_equals_the_join(seed, m, n, l):
    # The job joins from the pre-test's block matrix and regions; that must change nothing.
    from wtsj_core.blockwise import block_candidates

    rng = np.random.default_rng(seed)
    P = np.cumsum(rng.normal(0, 0.05, (m, 3)), axis=0)
    Q = np.cumsum(rng.normal(0, 0.05, (n, 3)), axis=0) + rng.normal(0, 0.1, 3)
    sP, sQ = summarize(P, 0.05), summarize(Q, 0.05)
    rows, _ = join_trusted(P, Q, sP, sQ, 0.15, l)
    blocks = block_candidates(sP, sQ, 0.15, l)
    if blocks is None:
        assert len(rows) == 0
    else:
        assert join_trusted(P, Q, sP, sQ, 0.15, l, blocks=blocks)[0].tolist() == rows.tolist()
    assert sorted(map(tuple, rows.tolist())) == sorted(naive_l_eps_join(P, Q, 0.15, l))


@settings(max_examples=60, deadline=None)
@given(st.integers(0, 2**32 - 1), st.integers(2, 7), st.integers(1, 40), st.sampled_from([0.05, 0.1, 0.3]))
def test_batched_pre_test_equals_the_pre_test_of_each_pair(seed, n_seqs, l, eps):
    # Random walks, some shifted copies of others (so pairs pass), blocks of two radii.
    from wtsj_core.blockwise import BlockBank, blocks_may_connect

    rng = np.random.default_rng(seed)
    walks = [np.cumsum(rng.normal(0, 0.04, (int(rng.integers(1, 90)), 4)), axis=0) for _ in range(n_seqs)]
    walks += [w[int(rng.integers(0, max(1, len(w) // 2))):] + rng.normal(0, 0.01, 4) for w in walks[:2]]
    for deltas in ([0.05] * len(walks), [[0.02, 0.08][k % 2] for k in range(len(walks))]):
        summaries = [summarize(w, d) for w, d in zip(walks, deltas)]
        a, b = np.meshgrid(np.arange(len(walks)), np.arange(len(walks)))
        a, b = a.ravel(), b.ravel()
        got = BlockBank(summaries, dims=int(rng.integers(1, 5))).may_connect(a, b, eps, l)
        expected = [blocks_may_connect(summaries[i], summaries[j], eps, l) for i, j in zip(a, b)]
        assert got.tolist() == expected


def test_batched_pre_test_on_real_pairs(cmu_dir):
    # Every real CMU trial: every pair, in both orders, as the join stage's tasks test them.
    from wtsj_core.blockwise import BlockBank, blocks_may_connect

    paths = sorted(p for _, p in iter_library(cmu_dir))
    summaries = [summarize(load_features(p), 0.1) for p in paths]
    a, b = np.meshgrid(np.arange(len(paths)), np.arange(len(paths)))
    got = BlockBank(summaries).may_connect(a.ravel(), b.ravel(), 0.25, 60)
    expected = [blocks_may_connect(summaries[i], summaries[j], 0.25, 60) for i, j in zip(a.ravel(), b.ravel())]
    assert got.tolist() == expected and 0 < sum(expected) < len(expected)


def _bank_candidates_match(summaries, a, b, eps, l, dims):
    # The bank's candidates against block_candidates pair by pair, and its matrix against the
    # naive block pairs within the threshold (the definition, summed feature by feature).
    from wtsj_core.block_pairs import block_threshold
    from wtsj_core.blockwise import BlockBank, block_candidates

    got = BlockBank(summaries, dims=dims).candidates(a, b, eps, l)
    for k, (i, j) in enumerate(zip(a, b)):
        expected = block_candidates(summaries[i], summaries[j], eps, l)
        assert (got[k] is None) == (expected is None), (i, j)
        if expected is not None:
            assert got[k].matrix.tolist() == expected.matrix.tolist()
            assert got[k].regions.tolist() == expected.regions.tolist()
            sP, sQ = summaries[i], summaries[j]
            close = naive_close_pairs(sP.refs, sQ.refs, block_threshold(eps, sP.delta, sQ.delta))
            assert sorted(zip(*np.nonzero(got[k].matrix))) == sorted(close)
    return sum(c is not None for c in got)


@settings(max_examples=60, deadline=None)
@given(st.integers(0, 2**32 - 1), st.integers(2, 6), st.integers(1, 30),
       st.sampled_from([1e-200, 1e-30, 1.0, 1e12, 1e17, 1e30, 1e39]))
def test_bank_candidates_equal_block_candidates_at_any_scale(seed, n_seqs, l, scale):
    # Scales beyond float32's range (1e17, 1e30: the float32 screens must stand aside; 1e39: the
    # float32 copies overflow, and a block's distance to its own copy is NaN) and below
    # its normal range (1e-30, 1e-200), with pairs placed one rounding step either side of the
    # block threshold: copies shifted by exactly the threshold, and by it times (1 +- 2**-52).
    from wtsj_core.block_pairs import block_threshold

    rng = np.random.default_rng(seed)
    eps, delta = 0.2 * scale, 0.05 * scale
    walks = [np.cumsum(rng.normal(0, 0.04 * scale, (int(rng.integers(1, 70)), 3)), axis=0) for _ in range(n_seqs)]
    summaries = [summarize(w, delta) for w in walks]
    limit = block_threshold(eps, delta, delta)
    direction = rng.normal(size=3)
    direction /= np.linalg.norm(direction)
    for factor in (1.0, 1.0 - 2.0**-52, 1.0 + 2.0**-52):
        base = summaries[0]
        shifted = summarize(walks[0] + direction * limit * factor, delta)
        summaries.append(shifted if shifted.n_blocks == base.n_blocks else base)
    n = len(summaries)
    a, b = np.meshgrid(np.arange(n), np.arange(n))
    _bank_candidates_match(summaries, a.ravel(), b.ravel(), eps, l, dims=int(rng.integers(1, 4)))


def test_bank_candidates_on_real_pairs(cmu_dir):
    # Every pair of the real CMU trials in both orders, and 300 random pairs of the Bandai
    # sample: matrices and regions equal block_candidates and the naive block pairs.
    paths = sorted(p for _, p in iter_library(cmu_dir))
    summaries = [summarize(load_features(p), 0.1) for p in paths]
    a, b = np.meshgrid(np.arange(len(paths)), np.arange(len(paths)))
    kept = _bank_candidates_match(summaries, a.ravel(), b.ravel(), 0.25, 60, dims=8)
    assert 0 < kept < a.size
    bandai = sorted(BANDAI.glob("*.bvh"))[:40]
    summaries = [summarize(load_features(p, frame_rate=120), 0.1) for p in bandai]
    rng = np.random.default_rng(5)
    a, b = rng.integers(0, len(bandai), 300), rng.integers(0, len(bandai), 300)
    assert 0 < _bank_candidates_match(summaries, a, b, 0.25, 60, dims=8) < 300
