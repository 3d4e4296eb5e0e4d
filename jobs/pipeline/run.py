"""One run of the all-pairs job: the stages in order, each a step of its own.

Runs are incremental and idempotent: only sequences not yet joined under the run's (eps, l, delta)
are joined against all others; every table change is one Delta transaction, and a run that died
part-way is rolled back (its connections and markers deleted) before the next run starts.

``checkpoint`` (optional) is called with the name of each stage boundary as the run passes it
(:data:`CHECKPOINTS`); it costs nothing when not given.
"""
from __future__ import annotations

import time
import uuid
from collections.abc import Callable
from dataclasses import dataclass
from datetime import datetime, timezone
from pathlib import Path

from . import tables
from .caching import CacheScope
from .runs import RunSummary, params_condition, recover_incomplete_runs, run_row
from .schemas import BLOCKS, JOINED, SEQUENCES

CHECKPOINTS = ("after-ingest", "after-summarize", "after-grid", "after-filter", "after-connections", "after-joined")


@dataclass
class _Library:
    """What the ingest step learned: every listed id, the ok ones, the new ones, their frames."""

    ok_ids: list
    new_ids: list
    frames: dict


def new_run_id() -> str:
    """Return a fresh run id: UTC time stamp plus 8 random hex digits."""
    return datetime.now(timezone.utc).strftime("%Y%m%dT%H%M%S") + "-" + uuid.uuid4().hex[:8]


def run_all_pairs(spark, config, *, partitions: int | None = None, log=print,
                  checkpoint: Callable[[str], None] | None = None) -> RunSummary:
    """Run the job once over ``config.library`` into ``config.out``.

    Parameters
    ----------
    spark : pyspark.sql.SparkSession
    config : jobs.config.Config
        Parameters and paths.
    partitions : int, optional
        Tasks for the join stage (default: 4 x default parallelism).
    log : callable
        Receives progress lines.
    checkpoint : callable, optional
        Called with each stage boundary's name (:data:`CHECKPOINTS`) as the run passes it.

    Returns
    -------
    RunSummary
    """
    started = time.perf_counter()
    passed = checkpoint or (lambda point: None)
    out = str(config.out)
    Path(out).mkdir(parents=True, exist_ok=True)
    rolled_back = recover_incomplete_runs(spark, out)
    if rolled_back:
        log(f"rolled back unfinished runs: {', '.join(rolled_back)}")
    summary = RunSummary(new_run_id())
    partitions = partitions or 4 * spark.sparkContext.defaultParallelism

    library = _ingest_step(spark, config, summary)
    passed("after-ingest")
    if not library.new_ids:
        summary.status = "nothing new"
        summary.seconds = time.perf_counter() - started
        return summary
    tables.append(run_row(spark, config, summary), out, "runs")
    with CacheScope() as cache:
        blocks = _summarize_step(spark, config, library)
        passed("after-summarize")
        projection, pairs = _grid_step(spark, config, library, blocks, summary, cache)
        passed("after-grid")
        survivors = _filter_step(config, pairs, summary, cache)
        passed("after-filter")
        _join_step(spark, config, survivors, summary, partitions, cache)
        passed("after-connections")
        _mark_joined_step(spark, config, library, summary)
        passed("after-joined")
    summary.status = "done"
    summary.seconds = time.perf_counter() - started
    tables.append(run_row(spark, config, summary, projection), out, "runs")
    return summary


def _statuses(spark, out) -> dict[str, tuple]:
    """``seq_id -> (status, error, n_frames)`` of every ingested file."""
    rows = tables.read_table(spark, out, "sequences", SEQUENCES).select("seq_id", "status", "error", "n_frames")
    return {r.seq_id: (r.status, r.error, r.n_frames) for r in rows.collect()}


def _ingest_step(spark, config, summary: RunSummary) -> _Library:
    # Ingest the files the sequences table does not know yet (set logic on the driver: the
    # library listing and the ids/statuses are small).
    from pyspark.sql import functions as F

    from .ingest import ingest, list_library

    out = str(config.out)
    files = list_library(spark, config.library)
    listed = {r.seq_id for r in files.select("seq_id").collect()}
    known = _statuses(spark, out)
    fresh = sorted(listed - set(known))
    if fresh:
        tables.append(ingest(files.where(F.col("seq_id").isin(fresh)), summary.run_id), out, "sequences")
        known = _statuses(spark, out)
    ok_ids = sorted(s for s in listed if known[s][0] == "ok")
    summary.errors = [f"{s}: {known[s][1]}" for s in sorted(listed) if known[s][0] == "error"]
    summary.sequences_error = len(summary.errors)
    summary.sequences_total = len(ok_ids)
    joined = tables.read_table(spark, out, "joined", JOINED).where(params_condition(config.join))
    done = {r.seq_id for r in joined.select("seq_id").collect()}
    new_ids = [s for s in ok_ids if s not in done]
    summary.sequences_new = len(new_ids)
    old = len(ok_ids) - len(new_ids)
    summary.pairs_considered = len(ok_ids) * (len(ok_ids) - 1) // 2 - old * (old - 1) // 2
    return _Library(ok_ids, new_ids, {s: known[s][2] for s in ok_ids})


def _summarize_step(spark, config, library: _Library):
    # Blocks of every ok sequence, computed once per sequence and delta.
    from pyspark.sql import functions as F

    from .summarize import summarize_sequences

    out, delta = str(config.out), config.join.delta
    blocks = tables.read_table(spark, out, "blocks", BLOCKS).where(F.col("delta") == delta)
    have = {r.seq_id for r in blocks.select("seq_id").distinct().collect()}
    missing = [s for s in library.ok_ids if s not in have]
    if missing:
        seqs = tables.read_table(spark, out, "sequences", SEQUENCES).where(F.col("status") == "ok")
        tables.append(summarize_sequences(seqs.where(F.col("seq_id").isin(missing)), delta), out, "blocks")
        blocks = tables.read_table(spark, out, "blocks", BLOCKS).where(F.col("delta") == delta)
    return blocks.where(F.col("seq_id").isin(library.ok_ids))


def _grid_step(spark, config, library: _Library, blocks, summary: RunSummary, cache: CacheScope):
    # Grid-bucketed spatial self-join of block references.
    from .grid_join import fit_block_projection, grid_block_pairs

    j = config.join
    total_frames = sum(library.frames.values())
    projection = fit_block_projection(blocks, config.grid.dims, config.grid.seed, expected_rows=total_frames // 8)
    incremental = len(library.new_ids) < len(library.ok_ids)
    pairs = grid_block_pairs(spark, blocks, j.eps, j.delta, projection,
                             library.new_ids if incremental else None, cache=cache)
    pairs = cache.persist(pairs)
    summary.pairs_after_grid = pairs.select("seq_a", "seq_b").distinct().count()
    return projection, pairs


def _filter_step(config, pairs, summary: RunSummary, cache: CacheScope):
    # The block-level filter per sequence pair.
    from .pair_filter import filter_pairs

    survivors = cache.persist(filter_pairs(pairs, config.join.l))
    summary.pairs_after_filter = survivors.count()
    return survivors


def _join_step(spark, config, survivors, summary: RunSummary, partitions: int, cache: CacheScope) -> None:
    # The join itself, appended in one transaction.
    from pyspark.sql import functions as F

    from .join_pairs import join_candidate_pairs

    j, out = config.join, str(config.out)
    connections = cache.persist(
        join_candidate_pairs(survivors, out, j.eps, j.l, j.delta, j.method, summary.run_id, partitions)
    )
    counts = connections.agg(F.count("*").alias("n"), F.countDistinct("seq_a", "seq_b").alias("pairs")).first()
    summary.connections, summary.connectable_pairs = int(counts.n), int(counts.pairs)
    tables.append(connections, out, "connections")


def _mark_joined_step(spark, config, library: _Library, summary: RunSummary) -> None:
    # The new sequences are joined under these parameters (one transaction).
    j = config.join
    marks = spark.createDataFrame([(s, j.eps, j.l, j.delta, summary.run_id) for s in library.new_ids], JOINED)
    tables.append(marks, str(config.out), "joined")
