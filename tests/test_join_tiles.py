"""The join stage runs one task per tile: each task holds the pairs of two sequence groups only."""
from __future__ import annotations

import itertools

import numpy as np
import pytest
import pyarrow.parquet as pq
from hypothesis import given, settings
from hypothesis import strategies as st

from pyspark.sql import Row

from jobs.pipeline.grid_join import SEQUENCE_CELLS
from jobs.pipeline.join_pairs import join_tiles
from jobs.pipeline.tiles import group_of, partition_keys, spark_hash_long, tile_groups
from jobs.results_folder.schemas import SEQUENCES, column_names
from jobs.pipeline.tables import append

from .smooth import random_walk


def sequences_rows(features: dict) -> list[tuple]:
    """``sequences`` rows (status ok, version 1, run r0) holding the features as float32."""
    rows = []
    for seq_id, f in features.items():
        f = np.asarray(f, dtype=np.float32)
        values = {"seq_id": seq_id, "version": 1, "subject": "w", "source": f"{seq_id}.npy",
                  "source_frame_rate": 120.0, "source_frames": len(f), "n_frames": len(f), "dim": f.shape[1],
                  "features": f.reshape(-1).tolist(), "status": "ok", "run_id": "r0"}
        rows.append(tuple(values.get(c) for c in column_names(SEQUENCES)))
    return rows


@settings(max_examples=20, deadline=None)
@given(st.lists(st.integers(-2**63, 2**63 - 1), min_size=1, max_size=200))
def test_the_long_hash_is_sparks(spark, values):
    from pyspark.sql import functions as F

    values += [0, -1, 1, 2**31 - 1, -2**31, 2**32, 2**63 - 1, -2**63]
    rows = spark.createDataFrame([(v,) for v in values], "v long").select("v", F.hash("v").alias("h")).collect()
    assert [(r.v, r.h) for r in rows] == [(v, spark_hash_long(v)) for v in values]


@pytest.mark.parametrize("n", [1, 2, 9, 16, 25, 49])
def test_each_partition_key_lands_in_its_partition(spark, n):
    from pyspark.sql import functions as F

    keys = partition_keys(n)
    assert len(set(keys)) == n
    df = spark.createDataFrame([(t, key) for t, key in enumerate(keys)], "t int, key long").repartition(n, "key")
    landed = {r.t: r.p for r in df.select("t", F.spark_partition_id().alias("p")).collect()}
    assert landed == {t: t for t in range(n)}


@pytest.mark.parametrize("reorder", [False, True])
def test_each_join_task_gets_exactly_one_tile(spark, tmp_path, reorder):
    from pyspark.sql import functions as F

    # 12 jittered copies of one walk in one grid cell: every pair is a candidate, passes the
    # pre-test and connects, so every pair has connection rows, in the task of its tile
    # (mapInArrow is narrow), and each task counts the pairs of its own tile.
    rng = np.random.default_rng(3)
    walk = random_walk(rng, 40, 30, 0.02)
    features = {f"s{k:02d}": walk + rng.normal(scale=0.002, size=walk.shape) for k in range(12)}
    out = tmp_path / "out"
    append(spark.createDataFrame(sequences_rows(features), SEQUENCES), str(out), "sequences")
    pairs = list(itertools.combinations(sorted(features), 2))
    g = tile_groups(4)
    cells = spark.createDataFrame([(s, 1, ["0,0"]) for s in features], SEQUENCE_CELLS)
    order = list(range(g * g))[::-1] if reorder else None  # partition p holds tile order[p]
    found, counts = join_tiles(cells, str(out), 0.25, 20, 0.1, "flood", g, {"r0"}, "r1", order=order)
    # Tile of each pair, and the task that holds it.
    group = {s: group_of(s, g) for s in features}
    task_of = {t: (order.index(t) if reorder else t) for t in range(g * g)}
    # Each task's connections are in the file it wrote (not committed here: read as plain Parquet).
    written = found.select(F.spark_partition_id().alias("task"), "path", "rows").collect()
    rows = []
    for file in written:
        table = pq.read_table(out / "connections" / file.path, columns=["seq_a", "seq_b", "run_id"])
        assert table.num_rows == file.rows and set(table.column("run_id").to_pylist()) == {"r1"}
        rows += [Row(task=file.task, seq_a=a, seq_b=b)
                 for a, b in zip(table.column("seq_a").to_pylist(), table.column("seq_b").to_pylist())]
    assert found.rdd.getNumPartitions() == g * g
    assert sorted({(r.seq_a, r.seq_b) for r in rows}) == pairs
    assert all(r.task == task_of[group[r.seq_a] * g + group[r.seq_b]] for r in rows)
    # Each task counts the candidates and pairs of its own tile, once, even when it runs again.
    tile_pairs = {t: sum(1 for a, b in pairs if group[a] * g + group[b] == t) for t in range(g * g)}
    tile_rows = {t: sum(1 for r in rows if r.task == task_of[t]) for t in range(g * g)}
    expected = {task_of[t]: {"grid": n, "passed": n, "refined": n, "connectable": n, "connections": tile_rows[t]}
                for t, n in tile_pairs.items()}
    assert counts.per_task() == expected
    assert found.count() == len(written) and counts.per_task() == expected  # the tasks ran again
    assert counts.totals() == {"grid": len(pairs), "passed": len(pairs), "refined": len(pairs),
                               "connectable": len(pairs), "connections": len(rows)}
