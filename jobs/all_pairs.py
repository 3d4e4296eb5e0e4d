"""The all-pairs job: library -> sequences -> blocks -> grid join -> pair filter -> connections.

Run it embedded (``wtsj all-pairs --library DIR --out DIR``) or through ``spark-submit``::

    PYSPARK_PYTHON=.venv/bin/python .venv/bin/spark-submit \\
        --packages io.delta:delta-spark_2.13:4.1.0 jobs/all_pairs.py --library DIR --out DIR

Runs are incremental and idempotent: only sequences not yet joined under the run's (eps, l, delta)
are joined against all others; every table change is one Delta transaction, and a run that died
part-way is rolled back (its connections and markers deleted) before the next run starts.
"""
from __future__ import annotations

import argparse
import sys
import time
import uuid
from dataclasses import dataclass, field
from datetime import datetime, timezone
from pathlib import Path

if __package__ in (None, ""):  # launched as a file by spark-submit
    sys.path.insert(0, str(Path(__file__).resolve().parents[1]))

from jobs import tables  # noqa: E402
from jobs.config import Config, ConfigError, load_config  # noqa: E402
from jobs.schemas import BLOCKS, JOINED, RUNS, SEQUENCES  # noqa: E402


@dataclass
class RunSummary:
    """What one run did; printed at the end and stored in the ``runs`` table."""

    run_id: str
    status: str = "started"
    started_at: datetime = field(default_factory=lambda: datetime.now(timezone.utc))
    sequences_total: int = 0
    sequences_new: int = 0
    sequences_error: int = 0
    errors: list = field(default_factory=list)
    pairs_considered: int = 0
    pairs_after_grid: int = 0
    pairs_after_filter: int = 0
    connectable_pairs: int = 0
    connections: int = 0
    seconds: float = 0.0

    def lines(self) -> list[str]:
        """Human-readable summary lines."""
        pruned_grid = self.pairs_considered - self.pairs_after_grid
        pruned_filter = self.pairs_after_grid - self.pairs_after_filter
        out = [
            f"run {self.run_id}: {self.status}",
            f"  sequences: {self.sequences_total} ok, {self.sequences_new} new, {self.sequences_error} with errors",
            f"  pairs considered: {self.pairs_considered}",
            f"  pruned by the grid join: {pruned_grid}; by the block filter: {pruned_filter}; joined: {self.pairs_after_filter}",
            f"  connectable pairs: {self.connectable_pairs}; connections: {self.connections}",
            f"  time: {self.seconds:.1f} s",
        ]
        out += [f"  error: {e}" for e in self.errors]
        return out


def _sql_str(value: str) -> str:
    return "'" + str(value).replace("'", "''") + "'"


def _params_condition(j) -> str:
    return f"eps = {j.eps!r} AND l = {j.l} AND delta = {j.delta!r}"


def _fault_injection_pause(point: str) -> None:
    # Test hook for the crash-recovery test: WTSJ_FAULT_PAUSE=<point> makes the job announce the
    # point in WTSJ_FAULT_MARKER and stop there, so the test can kill it at the worst moment.
    import os

    if os.environ.get("WTSJ_FAULT_PAUSE") == point:
        Path(os.environ["WTSJ_FAULT_MARKER"]).write_text(point)
        time.sleep(3600)


def _statuses(spark, out) -> dict[str, tuple]:
    """``seq_id -> (status, error, n_frames)`` of every ingested file."""
    rows = tables.read_table(spark, out, "sequences", SEQUENCES).select("seq_id", "status", "error", "n_frames")
    return {r.seq_id: (r.status, r.error, r.n_frames) for r in rows.collect()}


def _run_row(spark, run_id: str, config: Config, summary: RunSummary, projection=None):
    """One row of the append-only ``runs`` log (a run has a 'started' row, then 'done' or 'aborted')."""
    j = config.join
    finished = datetime.now(timezone.utc) if summary.status != "started" else None
    counts = (
        summary.sequences_total, summary.sequences_new, summary.sequences_error, summary.pairs_considered,
        summary.pairs_after_grid, summary.pairs_after_filter, summary.connectable_pairs, summary.connections,
        summary.seconds,
    )
    proj = None if projection is None else [float(v) for v in projection.ravel()]
    row = (run_id, summary.status, summary.started_at, finished, str(config.library), j.eps, j.l,
           j.delta, j.method, config.grid.dims, *counts, proj)
    return spark.createDataFrame([row], RUNS)


def recover_incomplete_runs(spark, out) -> list[str]:
    """Roll back runs that started but never finished: delete their rows, log them as aborted.

    The ``runs`` table is an append-only log; a run whose only row is 'started' died part-way.

    Returns
    -------
    list of str
        The run ids rolled back.
    """
    from pyspark.sql import functions as F

    if not tables.is_table(spark, out, "runs"):
        return []
    runs = tables.read_table(spark, out, "runs", RUNS)
    ended = runs.where("status != 'started'").select("run_id")
    stale_rows = runs.where("status = 'started'").join(ended, "run_id", "left_anti").collect()
    stale = sorted(r.run_id for r in stale_rows)
    if stale:
        ids = ", ".join(_sql_str(r) for r in stale)
        tables.delete_where(spark, out, "connections", f"run_id IN ({ids})")
        tables.delete_where(spark, out, "joined", f"run_id IN ({ids})")
        aborted = runs.where(F.col("run_id").isin(stale) & (F.col("status") == "started"))
        tables.append(aborted.withColumn("status", F.lit("aborted")).withColumn("finished_at", F.current_timestamp()),
                      out, "runs")
    return stale


def run_all_pairs(spark, config: Config, *, partitions: int | None = None, log=print) -> RunSummary:
    """Run the job once over ``config.library`` into ``config.out``.

    Parameters
    ----------
    spark : pyspark.sql.SparkSession
    config : Config
        Parameters and paths.
    partitions : int, optional
        Tasks for the join stage (default: 4 x default parallelism).
    log : callable
        Receives progress lines.

    Returns
    -------
    RunSummary
    """
    from pyspark.sql import functions as F

    from jobs.grid_join import fit_projection, grid_block_pairs
    from jobs.ingest import ingest, list_library
    from jobs.join_pairs import join_candidate_pairs
    from jobs.pair_filter import filter_pairs
    from jobs.summarize import summarize_sequences

    started = time.perf_counter()
    j, out = config.join, str(config.out)
    Path(out).mkdir(parents=True, exist_ok=True)
    rolled_back = recover_incomplete_runs(spark, out)
    if rolled_back:
        log(f"rolled back unfinished runs: {', '.join(rolled_back)}")
    run_id = datetime.now(timezone.utc).strftime("%Y%m%dT%H%M%S") + "-" + uuid.uuid4().hex[:8]
    summary = RunSummary(run_id)
    partitions = partitions or 4 * spark.sparkContext.defaultParallelism

    # Stage 1: ingest the files the sequences table does not know yet (set logic on the driver:
    # the library listing and the ids/statuses are small).
    files = list_library(spark, config.library)
    listed = {r.seq_id for r in files.select("seq_id").collect()}
    known = _statuses(spark, out)
    fresh = sorted(listed - set(known))
    if fresh:
        tables.append(ingest(files.where(F.col("seq_id").isin(fresh)), run_id), out, "sequences")
        known = _statuses(spark, out)
    ok_ids = sorted(s for s in listed if known[s][0] == "ok")
    summary.errors = [f"{s}: {known[s][1]}" for s in sorted(listed) if known[s][0] == "error"]
    summary.sequences_error = len(summary.errors)
    summary.sequences_total = len(ok_ids)
    joined = tables.read_table(spark, out, "joined", JOINED).where(_params_condition(j))
    done = {r.seq_id for r in joined.select("seq_id").collect()}
    new_ids = [s for s in ok_ids if s not in done]
    summary.sequences_new = len(new_ids)
    old = len(ok_ids) - len(new_ids)
    summary.pairs_considered = len(ok_ids) * (len(ok_ids) - 1) // 2 - old * (old - 1) // 2
    if not new_ids:
        summary.status = "nothing new"
        summary.seconds = time.perf_counter() - started
        return summary

    tables.append(_run_row(spark, run_id, config, summary), out, "runs")

    # Stage 2: blocks of every ok sequence (computed once per sequence and delta).
    blocks = tables.read_table(spark, out, "blocks", BLOCKS).where(F.col("delta") == j.delta)
    have = {r.seq_id for r in blocks.select("seq_id").distinct().collect()}
    missing = [s for s in ok_ids if s not in have]
    if missing:
        seqs = tables.read_table(spark, out, "sequences", SEQUENCES).where(F.col("status") == "ok")
        seqs = seqs.where(F.col("seq_id").isin(missing))
        tables.append(summarize_sequences(seqs, j.delta), out, "blocks")
        blocks = tables.read_table(spark, out, "blocks", BLOCKS).where(F.col("delta") == j.delta)
    blocks = blocks.where(F.col("seq_id").isin(ok_ids))

    # Stage 3: grid-bucketed spatial self-join of block references.
    total_frames = sum(known[s][2] for s in ok_ids)
    projection = fit_projection(blocks, config.grid.dims, config.grid.seed, expected_rows=total_frames // 8)
    incremental = len(new_ids) < len(ok_ids)
    pairs = grid_block_pairs(spark, blocks, j.eps, j.delta, projection, new_ids if incremental else None).cache()
    summary.pairs_after_grid = pairs.select("seq_a", "seq_b").distinct().count()

    # Stage 4: block-level filter per sequence pair.
    survivors = filter_pairs(pairs, j.l).cache()
    summary.pairs_after_filter = survivors.count()

    # Stage 5: the join itself, appended in one transaction.
    connections = join_candidate_pairs(survivors, out, j.eps, j.l, j.delta, j.method, run_id, partitions).cache()
    counts = connections.agg(F.count("*").alias("n"), F.countDistinct("seq_a", "seq_b").alias("pairs")).first()
    summary.connections, summary.connectable_pairs = int(counts.n), int(counts.pairs)
    tables.append(connections, out, "connections")
    _fault_injection_pause("after-connections")
    marks = spark.createDataFrame([(s, j.eps, j.l, j.delta, run_id) for s in new_ids], JOINED)
    tables.append(marks, out, "joined")
    for df in (pairs, survivors, connections):
        df.unpersist()

    summary.status = "done"
    summary.seconds = time.perf_counter() - started
    tables.append(_run_row(spark, run_id, config, summary, projection), out, "runs")
    return summary


def build_parser() -> argparse.ArgumentParser:
    """Argument parser shared by ``spark-submit jobs/all_pairs.py`` and ``wtsj all-pairs``."""
    parser = argparse.ArgumentParser(
        prog="all_pairs.py", description="Join every pair of a mocap library; write connections to Delta."
    )
    add_arguments(parser)
    return parser


def add_arguments(parser: argparse.ArgumentParser) -> None:
    """Add the all-pairs options to ``parser``."""
    parser.add_argument("--library", type=Path, help="mocap library folder (config paths.library)")
    parser.add_argument("--out", type=Path, help="results folder (config paths.out)")
    parser.add_argument("--config", type=Path, help="TOML config (default: conf/default.toml)")
    parser.add_argument("--master", help="Spark master URL (config spark.master; ignored under spark-submit)")
    parser.add_argument("--eps", type=float, help="matching threshold (config join.eps)")
    parser.add_argument("-l", "--min-length", dest="l", type=int, help="minimum score (config join.l)")
    parser.add_argument("--delta", type=float, help="block radius (config join.delta)")
    parser.add_argument("--method", choices=["flood", "skywave"], help="refinement (config join.method)")
    parser.add_argument("--partitions", type=int, help="tasks of the join stage (config spark.partitions)")


def print_connections(spark, config: Config, limit_per_pair: int = 3) -> None:
    """Print, per connectable pair, its longest connections under the config's parameters."""
    from pyspark.sql import Window
    from pyspark.sql import functions as F

    from jobs.schemas import CONNECTIONS

    conns = tables.read_table(spark, str(config.out), "connections", CONNECTIONS).where(_params_condition(config.join))
    ranked = conns.withColumn(
        "rank", F.row_number().over(Window.partitionBy("seq_a", "seq_b").orderBy(F.desc("score"), "a_start"))
    )
    counts = {(r.seq_a, r.seq_b): r["count"] for r in conns.groupBy("seq_a", "seq_b").count().collect()}
    rows = ranked.where(F.col("rank") <= limit_per_pair).orderBy("seq_a", "seq_b", "rank").collect()
    last = None
    for r in rows:
        if (r.seq_a, r.seq_b) != last:
            last = (r.seq_a, r.seq_b)
            print(f"{r.seq_a} x {r.seq_b}: {counts[last]} maximal connection(s); longest:")
        print(f"  {r.seq_a}[{r.a_start}:{r.a_end}] ~ {r.seq_b}[{r.b_start}:{r.b_end}]  "
              f"score {r.score}  time scale {r.time_scale:.3f}")


def run_from_args(args, show_connections: bool = False) -> int:
    """Load the config from parsed arguments, run the job, print the summary; return exit status."""
    import os

    from jobs.session import EnvironmentProblem, build_session

    try:
        config = load_config(
            args.config, eps=args.eps, l=args.l, delta=args.delta, method=args.method,
            library=args.library.resolve() if args.library else None,
            out=args.out.resolve() if args.out else None,
            master=args.master, partitions=args.partitions,
        )
        if not Path(config.library).is_dir():
            raise ConfigError(f"library folder not found: {config.library}")
        under_submit = "PYSPARK_GATEWAY_PORT" in os.environ and not args.master
        spark = build_session(None if under_submit else config.spark.master, conf=config.spark.conf)
    except (ConfigError, EnvironmentProblem, ValueError) as exc:
        print(f"wtsj: {exc}", file=sys.stderr)
        return 1
    print(f"library {config.library} -> {config.out}; eps {config.join.eps}, l {config.join.l}, "
          f"delta {config.join.delta}, method {config.join.method}")
    summary = run_all_pairs(spark, config, partitions=config.spark.partitions or None)
    print("\n".join(summary.lines()))
    if show_connections:
        print_connections(spark, config)
    return 0


def main(argv: list[str] | None = None) -> int:
    """Entry point for ``spark-submit jobs/all_pairs.py``."""
    return run_from_args(build_parser().parse_args(argv))


if __name__ == "__main__":
    sys.exit(main())
