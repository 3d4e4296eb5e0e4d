"""The append-only ``runs`` log: what one run did, its rows, and the roll-back of runs that died."""
from __future__ import annotations

from dataclasses import dataclass, field
from datetime import datetime, timezone

from . import tables
from .schemas import RUNS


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


def sql_string(value: str) -> str:
    """Quote ``value`` as a Spark SQL string literal."""
    return "'" + str(value).replace("'", "''") + "'"


def params_condition(join) -> str:
    """SQL condition selecting the rows of one parameter set (``join.eps``, ``join.l``, ``join.delta``)."""
    return f"eps = {join.eps!r} AND l = {join.l} AND delta = {join.delta!r}"


def run_row(spark, config, summary: RunSummary, projection=None):
    """One row of the ``runs`` log: 'started' (no finish time), then 'done' or another end state.

    Parameters
    ----------
    spark : pyspark.sql.SparkSession
    config : jobs.config.Config
        The run's parameters and paths.
    summary : RunSummary
        Its counts and status.
    projection : numpy.ndarray, optional
        The grid projection used (stored with a 'done' row).

    Returns
    -------
    pyspark.sql.DataFrame
        One row of the ``runs`` schema.
    """
    j = config.join
    finished = datetime.now(timezone.utc) if summary.status != "started" else None
    counts = (
        summary.sequences_total, summary.sequences_new, summary.sequences_error, summary.pairs_considered,
        summary.pairs_after_grid, summary.pairs_after_filter, summary.connectable_pairs, summary.connections,
        summary.seconds,
    )
    proj = None if projection is None else [float(v) for v in projection.ravel()]
    row = (summary.run_id, summary.status, summary.started_at, finished, str(config.library), j.eps, j.l,
           j.delta, j.method, config.grid.dims, *counts, proj)
    return spark.createDataFrame([row], RUNS)


def recover_incomplete_runs(spark, out) -> list[str]:
    """Roll back runs that started but never finished: delete their rows, log them as aborted.

    The ``runs`` table is an append-only log; a run whose only row is 'started' died part-way.

    Parameters
    ----------
    spark : pyspark.sql.SparkSession
    out : str
        Results folder.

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
        ids = ", ".join(sql_string(r) for r in stale)
        tables.delete_where(spark, out, "connections", f"run_id IN ({ids})")
        tables.delete_where(spark, out, "joined", f"run_id IN ({ids})")
        aborted = runs.where(F.col("run_id").isin(stale) & (F.col("status") == "started"))
        tables.append(aborted.withColumn("status", F.lit("aborted")).withColumn("finished_at", F.current_timestamp()),
                      out, "runs")
    return stale
