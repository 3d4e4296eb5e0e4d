"""The grid-bucketed block self-join finds exactly the block pairs a brute-force test finds."""
from __future__ import annotations

import itertools

import numpy as np
import pandas as pd
import pytest

from jobs.pipeline.caching import CacheScope
from jobs.pipeline.grid_join import fit_block_projection, grid_block_pairs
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


def grid_pairs(spark, refs_by_seq, projection, new=None) -> list:
    df = spark.createDataFrame(blocks_frame(refs_by_seq), BLOCKS)
    with CacheScope() as cache:
        rows = grid_block_pairs(spark, df, EPS, DELTA, projection, new, cache=cache).collect()
    for r in rows:
        assert r.len_a == 2 and r.len_b == 2
    return [(r.seq_a, r.blk_a, r.seq_b, r.blk_b) for r in rows]


@pytest.fixture(scope="module")
def walk_refs():
    rng = np.random.default_rng(8)
    base = random_walk(rng, 900, 30, 0.015)
    refs = {}
    for k in range(5):  # overlapping pieces of one walk: many close blocks across sequences
        piece = base[k * 150 : k * 150 + 300] + rng.normal(0, 0.01, (300, 30))
        refs[f"s{k}"] = summarize(np.clip(piece, 0, 1), DELTA).refs
    return refs


@pytest.mark.parametrize("dims", [1, 3])
def test_grid_join_equals_brute_force_on_walks(spark, walk_refs, dims):
    df = spark.createDataFrame(blocks_frame(walk_refs), BLOCKS)
    projection = fit_block_projection(df, dims, seed=dims)
    got = grid_pairs(spark, walk_refs, projection)
    expected = brute_force(walk_refs)
    assert len(got) == len(set(got)) and set(got) == expected and len(expected) > 100


def test_incremental_grid_join_keeps_only_pairs_with_a_new_sequence(spark, walk_refs):
    projection = np.eye(30)[:2]
    got = grid_pairs(spark, walk_refs, projection, new=["s1", "s4"])
    assert len(got) == len(set(got)) and set(got) == brute_force(walk_refs, new={"s1", "s4"})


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
    expected = brute_force(points)
    assert len(got) == len(set(got)) and set(got) == expected and len(expected) > 50


def test_neighbour_cell_pairs_are_unordered_and_complete():
    cells = [(0, 0), (1, 1), (3, 0), (0, 1)]
    pairs = neighbour_cell_pairs(cells)
    assert pairs == sorted(set(pairs))
    assert ((0, 0), (1, 1)) in pairs and ((0, 0), (0, 0)) in pairs
    assert not any((3, 0) in p and p != ((3, 0), (3, 0)) for p in pairs)
    brute = {(min(a, b), max(a, b)) for a in cells for b in cells
             if max(abs(x - y) for x, y in zip(a, b)) <= 1}
    assert set(pairs) == brute
