"""The append-only ``runs`` log: what one run did, its rows, and the roll-back of runs that died or failed."""
from __future__ import annotations

from dataclasses import dataclass, field
from datetime import datetime, timezone

from jobs.results_folder.schemas import RUN_ABORTED, RUNS, column_names

from . import tables
from .local_rows import local_arrow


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
    pairs_after_filter: int = 0  # passed the block-level filter
    pairs_refined: int = 0  # the frame-level filter left a region to refine
    connectable_pairs: int = 0
    connections: int = 0
    seconds: float = 0.0
    publish_seconds: float = 0.0  # writing the current answer as plain Parquet, after the done row
    stages: list = field(default_factory=list)  # jobs.pipeline.metrics.StageMetrics, in run order

    def lines(self) -> list[str]:
        """Human-readable summary lines."""
        pruned_grid = self.pairs_considered - self.pairs_after_grid
        pruned_filter = self.pairs_after_grid - self.pairs_after_filter
        out = [
            f"run {self.run_id}: {self.status}",
            f"  sequences: {self.sequences_total} ok, {self.sequences_new} new, {self.sequences_error} with errors",
            f"  pairs considered: {self.pairs_considered}",
            f"  pruned by the grid join: {pruned_grid}; by the block filter: {pruned_filter}; "
            f"refined: {self.pairs_refined}",
            f"  connectable pairs: {self.connectable_pairs}; connections: {self.connections}",
            f"  time: {self.seconds:.1f} s" + (f" ({', '.join(s.brief() for s in self.stages)})" if self.stages else ""),
        ]
        out += [f"  error: {e}" for e in self.errors]
        return out


def sql_string(value: str) -> str:
    """Quote ``value`` as a Spark SQL string literal."""
    return "'" + str(value).replace("'", "''") + "'"


def run_row(config, summary: RunSummary, projection=None):
    """One row of the ``runs`` log: 'started' (no finish time), then 'done' or another end state.

    Parameters
    ----------
    config : jobs.runtime.config.Config
        The run's parameters and paths.
    summary : RunSummary
        Its counts and status.
    projection : numpy.ndarray, optional
        The grid projection used (stored with a 'done' row).

    Returns
    -------
    pyarrow.Table
        One row of the ``runs`` schema, for :func:`jobs.pipeline.tables.append_rows`.
    """
    j = config.join
    finished = datetime.now(timezone.utc) if summary.status != "started" else None
    counts = (
        summary.sequences_total, summary.sequences_new, summary.sequences_error, summary.pairs_considered,
        summary.pairs_after_grid, summary.pairs_after_filter, summary.connectable_pairs, summary.connections,
        summary.seconds,
    )
    proj = None if projection is None else [float(v) for v in projection.ravel()]
    stages = [stage.row() for stage in summary.stages] if summary.status != "started" else None
    row = (summary.run_id, summary.status, summary.started_at, finished, str(config.library), j.eps, j.l,
           j.delta, j.method, config.grid.dims, *counts, proj, float(config.ingest.frame_rate),
           summary.pairs_refined, stages)
    return local_arrow([row], RUNS)


def read_run_log(out):
    """The ``run_id``/``status`` columns of the ``runs`` log as pandas (empty if there is none)."""
    return tables.read_metadata(out, "runs", ["run_id", "status"])


def mark_aborted(out, run_ids, append=None) -> None:
    """Append an ``aborted`` row for each run: from that commit on, readers ignore the runs' rows.

    This is the whole roll-back as far as readers go: a row counts only if its run is done and not
    aborted, so even a late ``done`` row of a run that was only frozen changes nothing. The rows
    themselves are deleted later by :func:`purge_aborted_rows` (hygiene, invisible to readers).

    Parameters
    ----------
    out : str
        Results folder.
    run_ids : collection of str
        Runs to abort.
    append : callable, optional
        ``append(rows, table)`` to write the Arrow rows with (default
        :func:`jobs.pipeline.tables.append_rows`).
    """
    ids = sorted(set(run_ids))
    if not ids:
        return
    append = append or (lambda rows, table: tables.append_rows(rows, out, table))
    now = datetime.now(timezone.utc)
    rows = [(r, RUN_ABORTED, None, now, *([None] * (len(column_names(RUNS)) - 4))) for r in ids]
    append(local_arrow(rows, RUNS), "runs")


def purge_aborted_rows(spark, out) -> list[str]:
    """Delete the rows that aborted runs left in the tables (one Delta transaction per table).

    Readers never see these rows, so deleting them, or a crash half-way through, changes nothing
    anybody reads; it only keeps the tables from growing with failed runs.

    Parameters
    ----------
    spark : pyspark.sql.SparkSession
    out : str
        Results folder.

    Returns
    -------
    list of str
        The tables that held such rows.
    """
    log = read_run_log(out)
    ids = sorted(set(log.run_id[log.status == RUN_ABORTED]))
    purged = []
    if not ids:
        return purged
    condition = f"run_id IN ({', '.join(sql_string(r) for r in ids)})"
    for table in ("sequences", "blocks", "connections", "joined"):
        if len(tables.read_metadata(out, table, ["run_id"], filters=[("run_id", "in", ids)])):
            tables.delete_where(spark, out, table, condition)
            purged.append(table)
    return purged
