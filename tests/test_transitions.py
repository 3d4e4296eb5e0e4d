"""Transition families, best paths and cut points, against brute force."""
from __future__ import annotations

import numpy as np
import pytest
from hypothesis import given, settings
from hypothesis import strategies as st

from wtsj_core import l_eps_join
from wtsj_core.transitions import (FRAME_LIMIT, best_cut, best_path, connection_families, family_representatives,
                                   pair_transitions)

from .naive import (naive_best_cut, naive_best_path, naive_best_path_cost, naive_families, naive_matching_matrix,
                    naive_representatives)


@st.composite
def small_pair(draw):
    rng = np.random.default_rng(draw(st.integers(0, 2**32 - 1)))
    m, n = draw(st.integers(1, 6)), draw(st.integers(1, 6))
    if draw(st.booleans()):
        P = np.cumsum(rng.normal(0, 0.2, (m, 2)), axis=0)
        Q = np.cumsum(rng.normal(0, 0.2, (n, 2)), axis=0)
    else:  # few distinct frames: many paths of equal cost, so the tie rule decides
        P = rng.integers(0, 2, (m, 2)).astype(np.float64)
        Q = rng.integers(0, 2, (n, 2)).astype(np.float64)
    p0 = draw(st.integers(0, m - 1))
    p1 = draw(st.integers(p0, m - 1))
    q0 = draw(st.integers(0, n - 1))
    q1 = draw(st.integers(q0, n - 1))
    return P, Q, (p0, p1, q0, q1), draw(st.sampled_from([0.2, 0.4, 0.8, 5.0]))


@given(small_pair())
def test_best_path_has_the_smallest_cost_of_every_matching_monotone_path(case):
    P, Q, conn, eps = case
    path, cost = best_path(P, Q, conn, eps)
    expected = naive_best_path_cost(P, Q, conn, eps)
    reference_path, reference_cost = naive_best_path(P, Q, conn, eps)
    assert reference_cost == pytest.approx(expected, rel=1e-12, abs=1e-12)  # the DP reference vs enumeration
    assert [tuple(x) for x in path.tolist()] == reference_path
    if expected == float("inf"):
        assert cost == float("inf") and len(path) == 0
        return
    assert cost == pytest.approx(expected, rel=1e-12, abs=1e-12)
    M = naive_matching_matrix(P, Q, eps)
    assert tuple(path[0]) == (conn[0], conn[2]) and tuple(path[-1]) == (conn[1], conn[3])
    assert all(M[i, j] for i, j in path)
    steps = {tuple(s) for s in np.diff(path, axis=0)}
    assert steps <= {(1, 0), (0, 1), (1, 1)}
    along = sum(float(np.linalg.norm(P[i] - Q[j])) for i, j in path)
    assert along == pytest.approx(cost, rel=1e-12, abs=1e-12)
    p, q = best_cut(P, Q, path)
    assert (p, q) == naive_best_cut(P, Q, reference_path)


@st.composite
def banded_pair(draw):
    """Frames along a curve, Q a warped copy with noise: matching cells form bands, holes and
    islands over a box up to 40 x 40 frames, so paths must go around unreachable regions."""
    rng = np.random.default_rng(draw(st.integers(0, 2**32 - 1)))
    m, n = draw(st.integers(1, 40)), draw(st.integers(1, 40))
    t = np.cumsum(rng.uniform(0.0, 0.3, size=max(m, n)))
    curve = lambda x: np.stack([np.sin(x), np.cos(1.3 * x), 0.5 * x], axis=1)  # noqa: E731
    P = curve(t[:m]) + rng.normal(0, draw(st.sampled_from([0.0, 0.05, 0.2])), size=(m, 3))
    Q = curve(np.sort(t[:n] * rng.uniform(0.7, 1.3))) + rng.normal(0, 0.1, size=(n, 3))
    p0 = draw(st.integers(0, m - 1))
    q0 = draw(st.integers(0, n - 1))
    return P, Q, (p0, draw(st.integers(p0, m - 1)), q0, draw(st.integers(q0, n - 1))), \
        draw(st.sampled_from([0.15, 0.3, 0.6, 1.0]))


@given(banded_pair())
def test_best_path_on_banded_boxes_is_the_reference_recurrence_path(case):
    P, Q, conn, eps = case
    path, cost = best_path(P, Q, conn, eps)
    reference_path, reference_cost = naive_best_path(P, Q, conn, eps)
    assert [tuple(x) for x in path.tolist()] == reference_path
    assert cost == reference_cost or (cost == float("inf") and reference_cost == float("inf"))


@st.composite
def interval_sets(draw):
    k = draw(st.integers(0, 12))
    rows = []
    for _ in range(k):
        p0, q0 = draw(st.integers(0, 60)), draw(st.integers(0, 60))
        rows.append((p0, p0 + draw(st.integers(0, 30)), q0, q0 + draw(st.integers(0, 30))))
    return rows


@given(interval_sets(), st.integers(0, 25))
def test_families_are_the_components_of_the_line_gap_rule(rows, tolerance):
    assert connection_families(rows, tolerance).tolist() == naive_families(rows, tolerance)


@st.composite
def repeated_cycles(draw):
    """Long recordings of a repeated motion: streaks along many diagonals, long and short, steep and flat,
    crossing many columns of the sweep's p_start buckets, with near-misses at the tolerance."""
    rows = []
    period = draw(st.integers(20, 90))
    for _ in range(draw(st.integers(1, 40))):
        p0 = draw(st.integers(0, 400))
        length = draw(st.integers(0, 220))
        q0 = max(0, p0 + draw(st.integers(-3, 3)) * period + draw(st.integers(-35, 35)))
        slope = draw(st.sampled_from([(1, 1), (2, 3), (3, 2), (1, 2), (2, 1), (0, 1)]))
        rows.append((p0, p0 + length, q0, q0 + length * slope[0] // slope[1]))
    return rows


@given(repeated_cycles(), st.integers(0, 40))
def test_families_of_many_long_streaks_are_the_components_of_the_line_gap_rule(rows, tolerance):
    assert connection_families(rows, tolerance).tolist() == naive_families(rows, tolerance)


@st.composite
def near_copy_bundles(draw):
    """What a real pair hands over: bundles of dozens of near-copies of a connection (shifted by
    a few frames), bundles a gait cycle apart or exactly at the tolerance, shuffled together."""
    rows = []
    for _ in range(draw(st.integers(1, 5))):
        p0 = draw(st.integers(0, 200))
        q0 = draw(st.integers(0, 200))
        length = draw(st.integers(20, 160))
        slope = draw(st.sampled_from([(1, 1), (3, 2), (2, 3), (1, 2)]))
        for _ in range(draw(st.integers(1, 50))):
            dp, dq, dl = draw(st.integers(-4, 4)), draw(st.integers(-4, 4)), draw(st.integers(-6, 6))
            p = max(0, p0 + dp)
            q = max(0, q0 + dq)
            span = max(1, length + dl)
            rows.append((p, p + span, q, q + span * slope[0] // slope[1]))
    order = draw(st.permutations(range(len(rows))))
    return [rows[k] for k in order]


@settings(deadline=None, max_examples=60)
@given(near_copy_bundles(), st.sampled_from([0, 2, 5, 30]))
def test_families_of_bundles_of_near_copies_are_the_components_of_the_line_gap_rule(rows, tolerance):
    assert connection_families(rows, tolerance).tolist() == naive_families(rows, tolerance)


@pytest.mark.parametrize("start", [15, 16, 31, 32, 47])
@pytest.mark.parametrize("side", [1, -1])
@pytest.mark.parametrize("extra", [0, 1])
def test_a_steep_streak_starting_on_a_bucket_edge_at_the_tolerance_links_and_one_frame_more_does_not(start, side,
                                                                                                        extra):
    # The sweep buckets rows by p_start in columns of 16 frames at this tolerance: the streak
    # starts on the first or last frame of a column, exactly 16 (then 17) frames off the line.
    tolerance = 16
    steep = (0, 100, 40, 240)  # q = 40 + 2 p
    q0 = 40 + 2 * start + side * (tolerance + extra)
    rows = [steep, (start, 100, q0, q0 + 2 * (100 - start))]
    assert connection_families(rows, tolerance).tolist() == naive_families(rows, tolerance) == [0, extra]


@given(interval_sets(), st.integers(0, 25))
def test_comparing_the_lines_at_the_ends_of_the_common_ranges_is_comparing_them_everywhere(rows, tolerance):
    assert naive_families(rows, tolerance) == naive_families(rows, tolerance, every_frame=True)


@st.composite
def parallel_streaks(draw):
    """Adversarial: near-copies along a few parallel diagonals, some exactly ``gap`` apart."""
    gap = draw(st.integers(1, 12))
    rows = []
    for _ in range(draw(st.integers(1, 10))):
        lane = draw(st.integers(0, 3)) * gap
        p0 = draw(st.integers(0, 20))
        length = draw(st.integers(0, 25))
        rows.append((p0, p0 + length, p0 + lane, p0 + lane + length + draw(st.integers(-2, 2)) * (length > 2)))
    return rows, gap


@given(parallel_streaks(), st.integers(0, 3))
def test_streaks_exactly_the_tolerance_apart_link_and_one_frame_more_do_not(streaks, extra):
    rows, gap = streaks
    tolerance = max(0, gap - 1 + extra)
    assert connection_families(rows, tolerance).tolist() == naive_families(rows, tolerance)


def test_a_tolerance_is_a_whole_number_of_frames():
    for bad in (-1, 1.5, True, float("nan"), float("inf"), "30"):
        with pytest.raises(ValueError, match="tolerance must be a whole number"):
            connection_families([(0, 5, 0, 5)], bad)


@given(interval_sets(), st.integers(0, 2**32 - 1))
def test_one_representative_per_family_chosen_by_length_then_path_cost(rows, seed):
    costs = np.random.default_rng(seed).choice([0.1, 0.2, 0.3], len(rows))
    families = connection_families(rows)
    chosen = family_representatives(rows, families, costs)
    for family in set(families.tolist()):
        members = [k for k in range(len(rows)) if families[k] == family]
        key = lambda k: (-min(rows[k][1] - rows[k][0], rows[k][3] - rows[k][2]),  # noqa: E731
                         -(rows[k][1] - rows[k][0] + rows[k][3] - rows[k][2]), costs[k], k)
        assert [k for k in members if chosen[k]] == [min(members, key=key)]


@st.composite
def tied_interval_sets(draw):
    """Near-copies of a few lengths: members often tie for their family's longest."""
    rows = []
    for _ in range(draw(st.integers(1, 10))):
        p0, q0 = draw(st.integers(0, 12)), draw(st.integers(0, 12))
        rows.append((p0, p0 + draw(st.sampled_from([8, 9])), q0, q0 + draw(st.sampled_from([8, 9]))))
    return rows


@given(st.one_of(interval_sets(), tied_interval_sets()), st.integers(0, 2**32 - 1), st.sampled_from([2, 3, 0]))
def test_pair_transitions_equal_the_references_with_every_path_cost(rows, seed, levels):
    # Few distinct frame values: many members tie for their family's longest and the paths decide.
    # With continuous values (levels 0) the best paths of tied members differ in cost and in
    # length, so only the exact mean cost picks the reference's representative.
    rng = np.random.default_rng(seed)
    P, Q = ((rng.integers(0, levels, (100, 2)) if levels else rng.normal(size=(100, 2))).astype(np.float64)
            for _ in range(2))
    eps = 10.0  # every pair matches, so every connection has a path
    families, chosen = pair_transitions(P, Q, rows, eps)
    want = naive_families(rows)
    assert families.tolist() == want
    reference = [naive_best_path(P, Q, r, eps) for r in rows]
    assert chosen.tolist() == naive_representatives(rows, want, lambda k: reference[k][1] / len(reference[k][0]))


def test_real_pair_bundles_into_few_families_with_the_reference_paths_and_representatives(cmu_dir):
    from wtsj_core.mocap import load_features

    P = load_features(cmu_dir / "subjects" / "02" / "02_01.amc")
    Q = load_features(cmu_dir / "subjects" / "02" / "02_02.amc")
    conns = l_eps_join(P, Q, 0.25, 60)
    rows = np.array([(c.p_start, c.p_end, c.q_start, c.q_end) for c in conns])
    families = connection_families(rows)
    assert families.tolist() == naive_families(rows)
    assert len(rows) > 10 and 1 <= len(set(families.tolist())) < len(rows) / 4
    paths = [best_path(P, Q, r, 0.25) for r in rows]
    reference = [naive_best_path(P, Q, r, 0.25) for r in rows]
    for r, (path, cost), (want_path, want_cost) in zip(rows, paths, reference):
        assert want_path, f"connection {r} has no matching path"
        assert [tuple(x) for x in path.tolist()] == want_path, r
        assert cost == pytest.approx(want_cost, rel=1e-12), r
    means = [cost / len(path) for path, cost in paths]
    chosen = family_representatives(rows, families, means)
    assert chosen.tolist() == naive_representatives(rows, naive_families(rows),
                                                    lambda k: reference[k][1] / len(reference[k][0]))


def test_connection_outside_the_sequences_is_refused():
    P = np.zeros((5, 2))
    with pytest.raises(ValueError, match="outside the sequences"):
        best_path(P, P, (0, 5, 0, 2), 0.1)
    with pytest.raises(ValueError, match="path is empty"):
        best_cut(P, P, np.zeros((0, 2)))


def test_tied_rows_without_a_matching_path_rank_after_those_with_one():
    # Rows that are not connections (no matching path joins their corners) get an infinite mean
    # path cost, as best_path reports them, instead of failing the whole pair.
    P = np.zeros((20, 1))
    Q = np.zeros((20, 1))
    Q[0:10] = 5.0  # frames 0..9 of Q match no frame of P: the first two boxes have no path
    rows = np.array([[0, 9, 0, 9], [1, 10, 1, 10], [0, 9, 10, 19]])
    families, chosen = pair_transitions(P, Q, rows, 0.5, tolerance=30)
    reference = [naive_best_path(P, Q, r, 0.5) for r in rows]
    assert [cost for _, cost in reference] == [np.inf, np.inf, 0.0]
    assert families.tolist() == naive_families(rows, 30) == [0, 0, 0]
    assert chosen.tolist() == naive_representatives(
        rows, families.tolist(), lambda k: reference[k][1] / max(1, len(reference[k][0]))) == [False, False, True]


@st.composite
def far_out_rows(draw):
    """Connections near the frame limit, some spanning almost all of it: the line tests' products
    are then at their largest."""
    top = FRAME_LIMIT - 1
    rows = []
    for _ in range(draw(st.integers(1, 8))):
        p0 = draw(st.one_of(st.integers(0, 64), st.integers(top - 4096, top)))
        q0 = draw(st.one_of(st.integers(0, 64), st.integers(top - 4096, top)))
        rows.append((p0, draw(st.integers(p0, top)), q0, draw(st.integers(q0, top))))
    return rows


@given(far_out_rows(), st.sampled_from([0, 1, 30, 4096, FRAME_LIMIT - 1, FRAME_LIMIT, 2**40, 10**30]))
def test_families_near_the_frame_limit_and_with_huge_tolerances_are_the_exact_rules(rows, tolerance):
    # The reference decides the rule in exact fractions, so an integer overflow in the kernel's
    # line tests would show as another partition.
    assert connection_families(rows, tolerance).tolist() == naive_families(rows, tolerance)


@pytest.mark.parametrize("rows, message", [
    ([[0.5, 9, 0, 9]], "whole frame numbers"),
    ([[np.nan, 9, 0, 9]], "whole frame numbers"),
    ([["0", 9, 0, 9]], "whole frame numbers"),
    ([[-1, 9, 0, 9]], "0 <= start <= end"),
    ([[9, 0, 0, 9]], "0 <= start <= end"),
    ([[0, 9, 0, FRAME_LIMIT]], "0 <= start <= end"),
    ([[0, 9, 0]], "shape"),
    (np.zeros((2, 2, 4)), "shape"),
])
def test_rows_that_are_not_connections_are_refused(rows, message):
    P = np.zeros((20, 2))
    with pytest.raises(ValueError, match=message):
        connection_families(rows)
    with pytest.raises(ValueError, match=message):
        pair_transitions(P, P, rows, 0.1)

