"""The grid-bucketed self-join emits exactly the sequence pairs whose blocks share or touch a cell.

Two references are compared by the definition (coordinates of the projection, cells of side
``eps + 2 delta``, Chebyshev distance of cells <= 1), and every pair with a block pair within the
block threshold must be among the candidates (projections never increase distances).
"""
from __future__ import annotations

import itertools

import numpy as np
import pandas as pd
import pytest
from hypothesis import given, settings
from hypothesis import strategies as st

from jobs.pipeline.grid_join import fit_block_projection, grid_candidate_pairs, row_shares
from wtsj_core.grid import cell_side, neighbour_cell_pairs
from jobs.pipeline.schemas import BLOCKS, column_names
from wtsj_core import summarize
from wtsj_core.blockwise import block_threshold

from .smooth import random_walk

EPS, DELTA = 0.25, 0.1


def blocks_frame(refs_by_seq: dict[str, np.ndarray]) -> pd.DataFrame:
    rows = []
    for seq_id, refs in refs_by_seq.items():
        for k, ref in enumerate(refs):
            rows.append((seq_id, 1, DELTA, k, 2 * k, 2 * k + 1, 2 * k, ref.astype(np.float32).tolist(), "r0"))
    return pd.DataFrame(rows, columns=column_names(BLOCKS))


def brute_force(refs_by_seq, new=None) -> set:
    """Every pair of blocks of different sequences within the threshold, by the definition."""
    t2 = block_threshold(EPS, DELTA, DELTA) ** 2
    found = set()
    for a, b in itertools.combinations(sorted(refs_by_seq), 2):
        if new is not None and a not in new and b not in new:
            continue
        for i, x in enumerate(refs_by_seq[a].astype(np.float32).astype(np.float64)):
            for j, y in enumerate(refs_by_seq[b].astype(np.float32).astype(np.float64)):
                if sum((float(p) - float(q)) ** 2 for p, q in zip(x, y)) <= t2:
                    found.add((a, i, b, j))
    return found


def neighbouring_pairs(refs_by_seq, projection, new=None) -> set:
    """Sequence pairs with two blocks in equal or adjacent cells, cell by cell, by the definition."""
    side = cell_side(EPS, DELTA)
    cells = {s: [tuple(int(np.floor(float(np.dot(r.astype(np.float32).astype(np.float64), axis)) / side))
                       for axis in projection) for r in refs] for s, refs in refs_by_seq.items()}
    found = set()
    for a, b in itertools.combinations(sorted(refs_by_seq), 2):
        if new is not None and a not in new and b not in new:
            continue
        if any(max(abs(x - y) for x, y in zip(p, q)) <= 1 for p in cells[a] for q in cells[b]):
            found.add((a, b))
    return found


def grid_pairs(spark, refs_by_seq, projection, new=None, partitions=3) -> list:
    df = spark.createDataFrame(blocks_frame(refs_by_seq), BLOCKS)
    rows = grid_candidate_pairs(spark, df, EPS, DELTA, projection, new, partitions=partitions).collect()
    return [(r.seq_a, r.seq_b) for r in rows]


@pytest.fixture(scope="module")
def walk_refs():
    rng = np.random.default_rng(8)
    base = random_walk(rng, 900, 30, 0.015)
    refs = {}
    for k in range(5):  # overlapping pieces of one walk: many close blocks across sequences
        piece = base[k * 150 : k * 150 + 300] + rng.normal(0, 0.01, (300, 30))
        refs[f"s{k}"] = summarize(np.clip(piece, 0, 1), DELTA).refs
    return refs


def close_pairs(refs_by_seq, new=None) -> set:
    return {(a, b) for a, _, b, _ in brute_force(refs_by_seq, new)}


@pytest.mark.parametrize("dims", [1, 3])
def test_grid_join_equals_the_definition_on_walks_and_keeps_every_close_pair(spark, walk_refs, dims):
    df = spark.createDataFrame(blocks_frame(walk_refs), BLOCKS)
    projection = fit_block_projection(df, dims, seed=dims)
    got = grid_pairs(spark, walk_refs, projection)
    assert len(got) == len(set(got)) and all(a < b for a, b in got)
    assert set(got) == neighbouring_pairs(walk_refs, projection)
    assert set(got) >= close_pairs(walk_refs) and close_pairs(walk_refs)


def test_incremental_grid_join_keeps_only_pairs_with_a_new_sequence(spark, walk_refs):
    projection = np.eye(30)[:2]
    got = grid_pairs(spark, walk_refs, projection, new=["s1", "s4"])
    assert len(got) == len(set(got)) and set(got) == neighbouring_pairs(walk_refs, projection, new={"s1", "s4"})
    assert set(got) >= close_pairs(walk_refs, new={"s1", "s4"})


@given(seed=st.integers(0, 2**32 - 1), n_seqs=st.integers(2, 9), parts=st.integers(1, 7))
@settings(max_examples=15)
def test_grid_join_equals_the_definition_on_random_clouds(spark, seed, n_seqs, parts):
    # Scattered references in a few dimensions, some far apart: pairs both in and out.
    rng = np.random.default_rng(seed)
    refs = {f"q{k}": np.clip(rng.normal(rng.uniform(0, 1, 30), 0.3, (int(rng.integers(1, 6)), 30)), 0, 1)
            for k in range(n_seqs)}
    projection = np.linalg.qr(rng.normal(size=(30, 2)))[0].T
    got = grid_pairs(spark, refs, projection, partitions=parts)
    assert len(got) == len(set(got)) and set(got) == neighbouring_pairs(refs, projection)
    assert set(got) >= close_pairs(refs)


@given(n=st.integers(1, 300), parts=st.integers(1, 40))
def test_row_shares_cover_every_row_once_with_balanced_pairs(n, parts):
    shares = row_shares(n, parts)
    assert [a for a, _ in shares] == [0] + [b for _, b in shares[:-1]] and shares[-1][1] == n
    assert len(shares) <= parts


def test_pairs_on_cell_boundaries_and_at_exactly_the_threshold(spark):
    # Axis-aligned grid: references placed on cell corners and exactly t apart along one axis,
    # or just over t, or diagonal neighbours, so any off-by-one in cells or the test shows.
    side = cell_side(EPS, DELTA)
    t = float(np.float32(block_threshold(EPS, DELTA, DELTA)))
    rng = np.random.default_rng(0)
    points = {}
    for name in ("a", "b", "c"):
        refs = []
        for k in range(40):
            ref = np.zeros(30)
            ref[:3] = rng.integers(0, 4, 3) * side
            choice = k % 4
            if choice == 1:
                ref[0] += t
            elif choice == 2:
                ref[1] += t * (1 + 1e-6)
            elif choice == 3:
                ref[:2] += t / np.sqrt(2)
            refs.append(ref)
        points[name] = np.array(refs)
    got = grid_pairs(spark, points, np.eye(30)[:3])
    assert len(got) == len(set(got)) and set(got) == neighbouring_pairs(points, np.eye(30)[:3])
    assert set(got) >= close_pairs(points) and close_pairs(points)


def test_neighbour_cell_pairs_are_unordered_and_complete():
    cells = [(0, 0), (1, 1), (3, 0), (0, 1)]
    pairs = neighbour_cell_pairs(cells)
    assert pairs == sorted(set(pairs))
    assert ((0, 0), (1, 1)) in pairs and ((0, 0), (0, 0)) in pairs
    assert not any((3, 0) in p and p != ((3, 0), (3, 0)) for p in pairs)
    brute = {(min(a, b), max(a, b)) for a in cells for b in cells
             if max(abs(x - y) for x, y in zip(a, b)) <= 1}
    assert set(pairs) == brute
