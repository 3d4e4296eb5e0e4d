"""The grid-bucketed self-join: no sequence pair that may connect is lost, far pairs are pruned.

The properties, against the brute-force references of :mod:`tests.naive`:

- no loss: every sequence pair with two block references within the block threshold ``t``
  (:func:`wtsj_core.blockwise.block_threshold`) is a candidate (projections never increase
  distances, and cells of side ``t`` put such references in equal or adjacent cells);
- pruning: a candidate pair has two references less than two cells of side ``t`` (plus a hair)
  apart on every grid axis, so a grid that emits everything, or meets cells two apart, fails;
- the occupancy join emits exactly the pairs with references in equal or adjacent cells.

Adversarial clouds put references on cell boundaries (just below, on, just above), partners at
exactly ``t`` (the largest float32 offset within it), just beyond ``t``, across cell corners, on
an axis the grid does not see, and two to three cells away.
"""
from __future__ import annotations

import numpy as np
import pandas as pd
import pytest
from hypothesis import given, settings
from hypothesis import strategies as st

from jobs.pipeline.grid_join import fit_block_projection, grid_candidate_pairs, tile_candidates
from jobs.pipeline.tiles import group_of, sequence_group, tile_groups, tile_order, tile_sequences
from wtsj_core.grid import cell_side, neighbour_cell_pairs
from jobs.results_folder.schemas import BLOCKS, column_names
from wtsj_core import summarize
from wtsj_core.blockwise import block_threshold

from .naive import (naive_close_pairs, naive_close_sequence_pairs, naive_grid_pairs, naive_projected_near_pairs,
                    naive_tile_order)
from .smooth import random_walk

EPS, DELTA = 0.25, 0.1
# Largest reference distance of two blocks that may hold matching frames.
T = block_threshold(EPS, DELTA, DELTA)
# Equal or adjacent cells of side t (widened by less than 1e-5) are less than two sides apart.
REACH = 2 * T * (1 + 1e-5)
HIDDEN = 29  # an axis none of the grids below projects on


def blocks_frame(refs_by_seq: dict[str, np.ndarray]) -> pd.DataFrame:
    rows = []
    for seq_id, refs in refs_by_seq.items():
        for k, ref in enumerate(refs):
            rows.append((seq_id, 1, DELTA, k, 2 * k, 2 * k + 1, 2 * k, ref.astype(np.float32).tolist(), "r0"))
    return pd.DataFrame(rows, columns=column_names(BLOCKS))


def as_stored(refs_by_seq) -> dict[str, np.ndarray]:
    """References as the blocks table stores them (float32)."""
    return {s: np.asarray(r).astype(np.float32) for s, r in refs_by_seq.items()}


def grid_pairs(spark, refs_by_seq, projection, new=None, partitions=3) -> list:
    df = spark.createDataFrame(blocks_frame(refs_by_seq), BLOCKS)
    rows = grid_candidate_pairs(spark, df, EPS, DELTA, projection, new, partitions=partitions).collect()
    return [(r.seq_a, r.seq_b) for r in rows]


def check_grid(got, refs, projection, new=None) -> tuple[set, set]:
    """Assert the grid's properties on ``got``; return the close pairs and the pairs it must prune."""
    assert len(got) == len(set(got)) and all(a < b for a, b in got)
    got = set(got)
    close = naive_close_sequence_pairs(refs, T, new)
    near = naive_projected_near_pairs(refs, projection, REACH, new)
    assert close <= got, f"close pairs lost: {sorted(close - got)}"
    assert got <= near, f"pairs more than two cells apart emitted: {sorted(got - near)}"
    assert got == naive_grid_pairs(refs, projection, cell_side(EPS, DELTA), new)
    ids = sorted(refs)
    every = {(a, b) for x, a in enumerate(ids) for b in ids[x + 1 :] if new is None or a in new or b in new}
    return close, every - near


@pytest.fixture(scope="module")
def walk_refs():
    rng = np.random.default_rng(8)
    base = random_walk(rng, 900, 30, 0.015)
    refs = {}
    for k in range(5):  # overlapping pieces of one walk: many close blocks across sequences
        piece = base[k * 150 : k * 150 + 300] + rng.normal(0, 0.01, (300, 30))
        refs[f"s{k}"] = summarize(np.clip(piece, 0, 1), DELTA).refs
    return as_stored(refs)


@pytest.mark.parametrize("dims", [1, 3])
def test_grid_join_on_walks_keeps_every_close_pair(spark, walk_refs, dims):
    df = spark.createDataFrame(blocks_frame(walk_refs), BLOCKS)
    projection = fit_block_projection(df, dims, seed=dims)
    close, _ = check_grid(grid_pairs(spark, walk_refs, projection), walk_refs, projection)
    assert close


def test_incremental_grid_join_keeps_only_pairs_with_a_new_sequence(spark, walk_refs):
    projection = np.eye(30)[:2]
    new = {"s1", "s4"}
    got = grid_pairs(spark, walk_refs, projection, new=sorted(new))
    assert all(a in new or b in new for a, b in got)
    check_grid(got, walk_refs, projection, new)


@given(seed=st.integers(0, 2**32 - 1), n_seqs=st.integers(2, 9), parts=st.integers(1, 7))
@settings(max_examples=15)
def test_grid_join_on_random_clouds_and_rotated_grids(spark, seed, n_seqs, parts):
    # Scattered references in a few dimensions, some far apart: pairs both in and out.
    rng = np.random.default_rng(seed)
    refs = as_stored({f"q{k}": np.clip(rng.normal(rng.uniform(0, 1, 30), 0.3, (int(rng.integers(1, 6)), 30)), 0, 1)
                      for k in range(n_seqs)})
    projection = np.linalg.qr(rng.normal(size=(30, 2)))[0].T
    check_grid(grid_pairs(spark, refs, projection, partitions=parts), refs, projection)


def test_cell_side_is_the_block_threshold_widened_by_a_hair():
    for eps, delta in ((0.25, 0.1), (0.1, 0.0), (1.5, 0.3)):
        t = block_threshold(eps, delta, delta)
        assert eps + 2 * delta <= t <= cell_side(eps, delta) <= t * (1 + 1e-5)


# -- adversarial clouds on the cell boundaries ----------------------------------------------------
def within_t(a, b) -> bool:
    """The reference's decision: are two float32 references within ``T``?"""
    return bool(naive_close_pairs(a[None, :], b[None, :], T))


def boundary(cell: int, kind: str, side: float) -> np.float32:
    """A float32 coordinate at the boundary ``cell * side``: just below it, nearest to it, or just above."""
    x = np.float32(cell * side)
    while kind == "below" and float(x) >= cell * side:
        x = np.nextafter(x, np.float32(-np.inf))
    while kind == "above" and float(x) <= cell * side:
        x = np.nextafter(x, np.float32(np.inf))
    return x


def moved(base, axes, offset, close: bool) -> np.ndarray:
    """``base`` moved by ``offset`` along each of ``axes``, at the threshold ``T`` from it.

    ``close``: the last axis's coordinate is the farthest float32 still within ``T`` of ``base``;
    otherwise the nearest one beyond it.
    """
    p = base.copy()
    for axis in axes:
        p[axis] = np.float32(float(base[axis]) + offset)
    last, away = axes[-1], np.float32(np.inf if offset > 0 else -np.inf)
    while not within_t(base, p):
        p[last] = np.nextafter(p[last], base[last])
    beyond = p.copy()
    while within_t(base, beyond):
        p = beyond.copy()
        beyond[last] = np.nextafter(beyond[last], away)
    return p if close else beyond


def placed(base, role: str, i: int, j: int, sign: float) -> np.ndarray:
    """A reference in ``role`` relative to a site's ``base`` (grid axes ``i``, ``j``)."""
    if role == "base":
        return base.copy()
    if role in ("at_t", "over_t"):
        return moved(base, [i], sign * T, role == "at_t")
    if role == "diagonal":
        return moved(base, [i, j] if i != j else [i], sign * T / (np.sqrt(2) if i != j else 1), True)
    if role in ("hidden_t", "hidden_over"):  # same cell, T away on an axis the grid does not see
        return moved(base, [HIDDEN], sign * T, role == "hidden_t")
    p = base.copy()
    p[i] = np.float32(float(base[i]) + sign * {"mid": 1.5, "far_2": 2 * (1 + 1e-4), "far_2.5": 2.5, "far_3": 3.0}[role] * T)
    return p


def site(cells, kinds, side) -> np.ndarray:
    base = np.zeros(30, dtype=np.float32)
    for axis, (cell, kind) in enumerate(zip(cells, kinds)):
        base[axis] = boundary(cell, kind, side)
    return base


def signed_grid(signs) -> np.ndarray:
    """Grid axes ``signs[i] * e_i``: projections are exact, and distances keep their rounding."""
    projection = np.zeros((len(signs), 30))
    projection[np.arange(len(signs)), np.arange(len(signs))] = signs
    return projection


def to_refs(points_by_seq, signs) -> dict[str, np.ndarray]:
    """Points given in grid coordinates, as references of the signed grid (sign flips are exact)."""
    flip = np.ones(30, dtype=np.float32)
    flip[: len(signs)] = signs
    return {s: np.array([p * flip for p in points], dtype=np.float32) for s, points in points_by_seq.items()}


def test_pairs_on_cell_boundaries_and_at_exactly_the_threshold(spark):
    side = cell_side(EPS, DELTA)  # the adversary aims at the grid's own boundaries
    signs = (1.0, -1.0, 1.0)
    origin = site((0, 0, 0), ("below", "below", "below"), side)  # just below a corner of 8 cells
    corner = site((8, 1, 0), ("above", "above", "on"), side)
    far = site((-8, 0, 0), ("on", "below", "above"), side)
    points = {
        "a": [origin, corner],
        "b": [placed(origin, "at_t", 0, 0, 1.0)],  # across two boundaries for any cell side < t
        "c": [placed(origin, "over_t", 1, 1, 1.0)],  # just beyond t
        "d": [placed(corner, "diagonal", 0, 1, -1.0)],  # across a corner: a diagonal neighbour
        "e": [placed(corner, "far_2.5", 0, 0, 1.0)],  # two cells away from a's corner block
        "f": [far, placed(far, "hidden_over", 0, 0, 1.0)],
        "g": [placed(far, "hidden_t", 0, 0, -1.0)],  # within t on an axis the grid does not see
        "h": [placed(far, "far_2", 2, 2, -1.0)],
    }
    refs, projection = to_refs(points, signs), signed_grid(signs)
    close, pruned = check_grid(grid_pairs(spark, refs, projection), refs, projection)
    # The construction holds what it is meant to: pairs at exactly t, across a corner, hidden.
    assert {("a", "b"), ("a", "d"), ("f", "g")} <= close and ("a", "c") not in close
    assert {("a", "e"), ("f", "h"), ("a", "f")} <= pruned


ROLES = ("base", "at_t", "over_t", "diagonal", "hidden_t", "hidden_over", "mid", "far_2", "far_2.5", "far_3")


@st.composite
def boundary_clouds(draw):
    k = draw(st.integers(1, 3))
    signs = draw(st.lists(st.sampled_from([1.0, -1.0]), min_size=k, max_size=k))
    cells = st.lists(st.sampled_from([-8, -1, 0, 1, 8]), min_size=k, max_size=k)
    kinds = st.lists(st.sampled_from(["below", "on", "above"]), min_size=k, max_size=k)
    sites = draw(st.lists(st.tuples(cells, kinds), min_size=1, max_size=3))
    block = st.tuples(st.integers(0, len(sites) - 1), st.sampled_from(ROLES), st.integers(0, k - 1),
                      st.integers(0, k - 1), st.sampled_from([1.0, -1.0]))
    seqs = draw(st.lists(st.lists(block, min_size=1, max_size=4), min_size=2, max_size=7))
    return signs, sites, seqs, draw(st.integers(1, 5))


@given(boundary_clouds())
@settings(max_examples=20)
def test_grid_join_on_adversarial_boundary_clouds(spark, case):
    signs, sites, seqs, parts = case
    side = cell_side(EPS, DELTA)
    bases = [site(cells, kinds, side) for cells, kinds in sites]
    points = {f"x{n}": [placed(bases[s], role, i, j, sign) for s, role, i, j, sign in blocks]
              for n, blocks in enumerate(seqs)}
    refs, projection = to_refs(points, signs), signed_grid(signs)
    check_grid(grid_pairs(spark, refs, projection, partitions=parts), refs, projection)


def naive_cell_pairs(cells_by_seq: dict, new=None) -> set:
    """Pairs with a cell of one equal or adjacent (Chebyshev distance <= 1) to a cell of the other."""
    def near(x, y):
        return max(abs(int(u) - int(v)) for u, v in zip(x.split(","), y.split(","))) <= 1

    ids = sorted(cells_by_seq)
    return {(a, b) for k, a in enumerate(ids) for b in ids[k + 1:]
            if (new is None or a in new or b in new)
            and any(near(x, y) for x in cells_by_seq[a] for y in cells_by_seq[b])}


@given(seed=st.integers(0, 2**32 - 1), n=st.integers(1, 40), groups=st.integers(1, 4),
       chunk=st.sampled_from([1, 3, 50, 1 << 18]), incremental=st.booleans())
@settings(max_examples=60)
def test_tiles_enumerate_every_candidate_pair_exactly_once(seed, n, groups, chunk, incremental):
    # Every tile task's rows as tile_sequences deals them (group by hash, here at random), in a
    # shuffled order: the union of the tiles' chunks is the naive cell-neighbour pairs, each once.
    rng = np.random.default_rng(seed)
    k = int(rng.integers(1, 4))
    cells = {f"s{x:03d}": sorted({",".join(map(str, rng.integers(-2, 3, k))) for _ in range(int(rng.integers(1, 4)))})
             for x in range(n)}
    grp = {s: int(rng.integers(0, groups)) for s in cells}
    new = {s for s in cells if rng.random() < 0.3} if incremental else None
    got = []
    for tile in range(groups * groups):
        first, second = divmod(tile, groups)
        mine = [s for s in cells if grp[s] in (first, second)]
        rows = pd.DataFrame({"seq_id": mine, "cells": [cells[s] for s in mine], "grp": [grp[s] for s in mine],
                             "tile": tile, "is_new": [new is not None and s in new for s in mine]})
        rows, chunks = tile_candidates([rows.sample(frac=1, random_state=seed % 1000)], groups, incremental, chunk)
        for found in chunks:
            assert len(found) and (found[:, 0] < found[:, 1]).all()
            got += [(rows.seq_id.iloc[a], rows.seq_id.iloc[b]) for a, b in found]
    assert len(got) == len(set(got))
    assert set(got) == naive_cell_pairs(cells, new)


@pytest.mark.parametrize("n, partitions, shuffled", [(40, 9, False), (40, 9, True), (12, 4, True), (5, 1, False)])
def test_each_tile_task_holds_exactly_its_tile(spark, n, partitions, shuffled):
    from pyspark.sql import functions as F

    g = tile_groups(partitions)
    order = list(np.random.default_rng(n).permutation(g * g)) if shuffled else list(range(g * g))
    rows = spark.createDataFrame([(f"s{x:02d}",) for x in range(n)], "seq_id string")
    tiled = tile_sequences(rows, g, order if shuffled else None).withColumn("task", F.spark_partition_id()).toPandas()
    # Partition p holds tile order[p] and nothing else.
    assert tiled.groupby("task").tile.unique().map(list).to_dict() == {p: [order[p]] for p in sorted(tiled.task.unique())}
    assert tiled.tile.max() < g * g
    for seq_id, mine in tiled.groupby("seq_id"):
        r = int(mine.grp.iloc[0])  # in tiles r * g + c and c * g + r, once each
        assert r == group_of(seq_id, g)
        assert sorted(mine.tile) == sorted({r * g + c for c in range(g)} | {c * g + r for c in range(g)})


def test_an_order_that_misses_a_tile_is_refused(spark):
    rows = spark.createDataFrame([("s0",)], "seq_id string")
    with pytest.raises(ValueError, match="every tile"):
        tile_sequences(rows, 2, [0, 1, 2, 2])


def test_the_driver_groups_ids_as_spark_does(spark):
    # Ids of every kind the library may hold: ASCII paths, non-ASCII letters, the empty string.
    rng = np.random.default_rng(11)
    alphabet = list("abcXYZ09_-/. ") + ["é", "ß", "日", "本", "😀", "Ω"]
    ids = ["", "dataset-2_run_exhausted_024", "subjects/01/01_01"]
    ids += ["".join(rng.choice(alphabet, int(rng.integers(1, 30)))) for _ in range(400)]
    rows = spark.createDataFrame([(s,) for s in ids], "seq_id string")
    for g in (1, 2, 3, 4, 7):
        got = {r.seq_id: r.grp for r in rows.select("seq_id", sequence_group(g).alias("grp")).collect()}
        assert got == {s: group_of(s, g) for s in ids}
    assert len({group_of(s, 4) for s in ids}) == 4


@given(seed=st.integers(0, 2**32 - 1), n=st.integers(0, 30), groups=st.integers(1, 4), incremental=st.booleans())
@settings(max_examples=80, deadline=None)
def test_tile_order_ranks_tiles_by_their_pairs_frame_products(seed, n, groups, incremental):
    # Lengths drawn from a few values, so that tiles tie and the tie-break shows.
    rng = np.random.default_rng(seed)
    frames = {f"s{int(x)}": int(rng.choice([1, 2, 60, 500])) for x in rng.choice(10**6, n, replace=False)}
    new = {s for s in frames if rng.random() < 0.3} if incremental else None
    got = tile_order(frames, groups, new)
    assert got == naive_tile_order(frames, groups, lambda s: group_of(s, groups), new)


def test_a_run_joining_few_pairs_wants_fewer_tiles_but_two_per_core():
    from jobs.pipeline.tiles import tiles_for_share

    assert tiles_for_share(16, 1.0, 2) == 16 and tiles_for_share(16, 0.5, 2) == 8
    assert tiles_for_share(16, 0.02, 2) == 4 and tiles_for_share(16, 0.0, 2) == 4
    assert tiles_for_share(16, 0.3, 8) == 16 and tiles_for_share(4, 0.0, 8) == 4
    assert tiles_for_share(64, 0.26, 2) == 17 and tile_groups(tiles_for_share(16, 0.02, 2), 968) == 2


def test_tile_groups_bound_the_group_size():
    assert tile_groups(8) == 2 and tile_groups(1) == 1 and tile_groups(9) == 3
    assert tile_groups(4, sequences=80_000, max_group=2000) == 40
    assert tile_groups(4, sequences=2001, max_group=2000) == 2
    # A small library gets fewer, fuller tiles than the parallelism asks for; a large one does not.
    assert tile_groups(16, sequences=3) == 1 and tile_groups(16, sequences=24) == 3
    assert tile_groups(16, sequences=968) == 4 and tile_groups(16, sequences=968, min_group=0) == 4
    assert tile_groups(16, sequences=20, min_group=0) == 4


def test_neighbour_cell_pairs_are_unordered_and_complete():
    cells = [(0, 0), (1, 1), (3, 0), (0, 1)]
    pairs = neighbour_cell_pairs(cells)
    assert pairs == sorted(set(pairs))
    assert ((0, 0), (1, 1)) in pairs and ((0, 0), (0, 0)) in pairs
    assert not any((3, 0) in p and p != ((3, 0), (3, 0)) for p in pairs)
    brute = {(min(a, b), max(a, b)) for a in cells for b in cells
             if max(abs(x - y) for x, y in zip(a, b)) <= 1}
    assert set(pairs) == brute


def test_cells_read_in_the_tasks_equal_the_definition_and_the_spark_read(spark, tmp_path, walk_refs):
    # A blocks table with rows that must not count: other versions, another delta, a run that
    # does not count. The tasks' delta-rs read keeps exactly the current blocks of the runs given.
    from jobs.pipeline.grid_join import sequence_cells, stored_sequence_cells
    from jobs.pipeline.tables import append, spark_table

    from .naive import naive_projections

    rng = np.random.default_rng(21)
    current = {f"s{k}": 1 + k % 2 for k in range(5)}
    rows = []
    for seq_id, refs in walk_refs.items():
        version = current[seq_id]
        shuffled = refs[rng.permutation(len(refs))]
        for k, ref in enumerate(refs):
            rows.append((seq_id, version, DELTA, k, 2 * k, 2 * k + 1, 2 * k, ref.tolist(), "r0"))
            rows.append((seq_id, 3 - version, DELTA, k, 0, 1, 0, (ref + 1).tolist(), "r0"))  # an old version
            rows.append((seq_id, version, 0.2, k, 0, 1, 0, shuffled[k].tolist(), "r0"))  # another delta
            rows.append((seq_id, version, DELTA, k, 0, 1, 0, (1 - ref).tolist(), "dead"))  # a run that does not count
    out = tmp_path / "out"
    append(spark.createDataFrame(pd.DataFrame(rows, columns=column_names(BLOCKS)), BLOCKS), str(out), "blocks")
    projection = fit_block_projection(spark.createDataFrame(blocks_frame(walk_refs), BLOCKS), 3)
    side = cell_side(EPS, DELTA)

    got = {r.seq_id: (r.version, list(r.cells))
           for r in stored_sequence_cells(spark, out, current, {"r0", "live"}, EPS, DELTA, projection).collect()}
    expected = {s: (current[s], sorted({",".join(str(int(np.floor(c / side))) for c in coords)
                                        for coords in naive_projections(refs, projection)}))
                for s, refs in walk_refs.items()}
    assert got == expected and sum(len(cells) for _, cells in got.values()) > 2 * len(got)
    blocks = spark_table(spark, out, "blocks", BLOCKS)
    blocks = blocks.where((blocks.delta == DELTA) & (blocks.run_id == "r0")).join(
        spark.createDataFrame(list(current.items()), "seq_id string, version int"), ["seq_id", "version"])
    spark_cells = {r.seq_id: (r.version, list(r.cells)) for r in sequence_cells(blocks, EPS, DELTA, projection).collect()}
    assert spark_cells == got
    # A sequence without blocks of the delta gets no row; nothing is asked, nothing is read.
    assert stored_sequence_cells(spark, out, {"s0": 1, "s9": 1}, {"r0"}, EPS, DELTA, projection).count() == 1


def test_the_projection_fitted_in_the_tasks_is_that_of_the_current_blocks_whatever_the_files(spark, tmp_path,
                                                                                           walk_refs):
    # The same current blocks, in one file or spread over three appends among rows that must not
    # count, give the same projection. With every block in the sample (few blocks) it is the fit
    # of exactly the current blocks, sorted by sequence and block; with a stride it is the fit of
    # a sample no larger than PROJECTION_SAMPLE.
    from jobs.pipeline.grid_join import stored_projection
    from jobs.pipeline.tables import append
    from wtsj_core.grid import PROJECTION_SAMPLE, fit_projection

    current = {f"s{k}": 1 + k % 2 for k in range(5)}
    good, noise = [], []
    for seq_id, refs in walk_refs.items():
        for k, ref in enumerate(refs):
            good.append((seq_id, current[seq_id], DELTA, k, 2 * k, 2 * k + 1, 2 * k, ref.tolist(), "r0"))
            noise.append((seq_id, 3 - current[seq_id], DELTA, k, 0, 1, 0, (ref + 1).tolist(), "r0"))
            noise.append((seq_id, current[seq_id], DELTA, k, 0, 1, 0, (1 - ref).tolist(), "dead"))
    one, three = str(tmp_path / "one"), str(tmp_path / "three")
    append(spark.createDataFrame(good, BLOCKS), one, "blocks")
    for part in (good[1::2] + noise[::2], noise[1::2], good[::2]):
        append(spark.createDataFrame(part, BLOCKS), three, "blocks")
    fits = [stored_projection(spark, out, current, {"r0"}, DELTA, 3, seed=4) for out in (one, three)]
    by_definition = fit_projection(np.asarray([r[7] for r in sorted(good, key=lambda r: (r[0], r[3]))]), 3, 4)
    assert np.array_equal(fits[0], fits[1]) and np.allclose(fits[0], by_definition, rtol=0, atol=1e-12)
    sampled = [stored_projection(spark, out, current, {"r0"}, DELTA, 3, seed=4, expected_rows=len(good) * 3000)
               for out in (one, three)]
    assert np.array_equal(sampled[0], sampled[1]) and sampled[0].shape == (3, fits[0].shape[1])
    assert len(good) <= PROJECTION_SAMPLE  # so the first fit took them all
