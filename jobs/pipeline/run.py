"""One run of the all-pairs job: the stages in order, each a step of its own.

A run takes the results folder's lease (:mod:`jobs.results_folder.lease`), rolls back the runs that died
before it, and then:

1. ingests the files that are new, changed (size or mtime differ, then the SHA-256 differs, of
   any file the recording is read from: an AMC file's ASF too) or fixed, each under the
   sequence's next version, and records files gone from the library as ``removed`` versions;
2. summarizes the current versions that have no blocks yet;
3. and 4. joins every sequence not yet joined at its current version under (eps, l, delta)
   against all others (grid join to candidate pairs; per pair the block-level pre-test, then
   the block-wise join), its tasks streaming the connections into one append;
5. marks those sequences joined and appends its ``done`` row.

Nothing a run writes counts until its ``done`` row is committed (see :mod:`jobs.results`), so a
run that dies anywhere leaves nothing visible; the next run marks it ``aborted`` (which is the whole
roll-back for readers), and the next run that finishes deletes the rows aborted runs left. A run
that fails with an exception rolls itself back the same way before it raises.

``checkpoint`` (optional) is called with the name of each point the run passes
(:data:`CHECKPOINTS`): stage boundaries and both sides of every Delta append. It costs nothing
when not given; the tests use it to kill the job at each point.
"""
from __future__ import annotations

import time
import uuid
from collections.abc import Callable
from contextlib import contextmanager
from dataclasses import dataclass, field
from datetime import datetime, timezone

from jobs.results_folder.folder_format import claim_folder
from jobs.results_folder.lease import Lease, LeaseBusy, acquire
from jobs.results_folder.runs_log import current_versions, dead_runs, done_run_ids
from jobs.runtime.storage import is_object_store
from wtsj_core import family_tolerance
from jobs.results_folder.schemas import BLOCKS, JOINED, SEQUENCES, STATUS_ERROR, STATUS_OK, STATUS_REMOVED

from . import tables
from .caching import CacheScope
from .current import is_current, publish_current
from .local_rows import local_arrow, local_frame, rows_with_keys
from .metrics import measured
from .runs import RunSummary, mark_aborted, purge_aborted_rows, read_run_log, run_row
from .task_files import commit_task_files

# Appended tables in run order (the 'runs' log twice: the 'started' and the 'done' row).
APPENDS = ("runs", "sequences", "blocks", "connections", "joined")
JOIN_STAGE = "filter + join + write"  # the join's tasks stream their connections into the append
CHECKPOINTS = (
    ("after-recovery", "after-ingest", "after-summarize", "after-grid", "after-join")
    + tuple(f"{side}-append:{table}" for table in APPENDS for side in ("before", "after"))
    + ("before-publish",)
)


@dataclass
class _Library:
    """The run's view of the library after ingest: current ok versions, what is new, frame counts."""

    versions: dict  # seq_id -> current version (status ok)
    new_ids: list  # ok sequences not joined at their current version under the run's parameters
    frames: dict  # seq_id -> frames
    valid_runs: set = field(default_factory=set)  # runs whose rows count for this run
    ingested_blocks: list = field(default_factory=list)  # the blocks files ingest wrote, not committed yet
    ingested_ok: set = field(default_factory=set)  # the ok sequences this run ingested


def new_run_id() -> str:
    """Return a fresh run id: UTC time stamp plus 8 random hex digits."""
    return datetime.now(timezone.utc).strftime("%Y%m%dT%H%M%S") + "-" + uuid.uuid4().hex[:8]


class _Run:
    """The state one run carries through its steps: session, config, summary, lease, checkpoints."""

    def __init__(self, spark, config, summary: RunSummary, lease: Lease, checkpoint, cache: CacheScope, log,
                 started: float):
        self.spark, self.config, self.summary, self.lease, self.cache, self.log = (
            spark, config, summary, lease, cache, log)
        self.out = str(config.out)
        self._checkpoint = checkpoint
        self.started = started  # perf_counter() when run_all_pairs began
        self.begun = False  # its 'started' row is committed
        self.finished = False  # its 'done' row is committed

    @property
    def run_id(self) -> str:
        return self.summary.run_id

    def passed(self, point: str) -> None:
        # Every checkpoint first checks the lease: a run taken for dead stops before its next commit.
        self.lease.check()
        self.reached(point)

    def reached(self, point: str) -> None:
        if self._checkpoint is not None:
            self._checkpoint(point)

    def append(self, df, table: str) -> int:
        self.passed(f"before-append:{table}")
        written = tables.append(df, self.out, table)
        self.passed(f"after-append:{table}")
        return written

    def commit_files(self, files, table: str, schema: str) -> int:
        # Data files the tasks (or the driver) wrote, committed as one append. The caller passed
        # 'before-append' before the files were written: writing them is the append's first half.
        written = commit_task_files(self.out, table, files, local_arrow([], schema).schema,
                                    tables.CREATE_PROPERTIES.get(table))
        self.passed(f"after-append:{table}")
        return written

    def append_rows(self, rows, table: str) -> int:
        # The driver's own rows (an Arrow table), through delta-rs, at the same kill points.
        self.passed(f"before-append:{table}")
        written = tables.append_rows(rows, self.out, table)
        self.passed(f"after-append:{table}")
        return written

    @contextmanager
    def stage(self, name: str):
        # Measured, then one progress line, so a long run shows where it is.
        with measured(self.spark, self.summary.stages, name) as metrics:
            yield metrics
        self.log(f"  {metrics.line()}")


def run_all_pairs(spark, config, *, partitions: int | None = None, log=print,
                  checkpoint: Callable[[str], None] | None = None, wait: float | None = None) -> RunSummary:
    """Run the job once over ``config.library`` into ``config.out``.

    Parameters
    ----------
    spark : pyspark.sql.SparkSession
    config : jobs.runtime.config.Config
        Parameters and paths.
    partitions : int, optional
        About this many tasks for the join stage (default: 8 x default parallelism; tile tasks
        vary in cost, so several per core keep the cores busy to the end).
    log : callable
        Receives progress lines.
    checkpoint : callable, optional
        Called with each point's name (:data:`CHECKPOINTS`) as the run passes it.
    wait : float, optional
        Seconds to wait for a live run holding the folder (default ``config.runs.wait``).

    Returns
    -------
    RunSummary

    Raises
    ------
    jobs.results_folder.lease.LeaseBusy
        Another live run holds the results folder.
    jobs.results_folder.folder_format.FolderFormatError
        The results folder belongs to another tool or format version.
    """
    started = time.perf_counter()
    claim_folder(config.out)
    summary = RunSummary(new_run_id())
    wait = config.runs.wait if wait is None else wait
    try:
        lease = acquire(config.out, summary.run_id, config.runs.lease_timeout)
    except LeaseBusy as busy:
        if wait <= 0:
            raise
        log(f"waiting up to {wait:g} s: {busy}")
        lease = acquire(config.out, summary.run_id, config.runs.lease_timeout, wait=wait)
    if lease.broke is not None:
        log(f"took over the lease of {lease.broke.describe()}: it counts as dead")
    partitions = partitions or 8 * spark.sparkContext.defaultParallelism
    with lease.start_renewing(), CacheScope() as cache:
        run = _Run(spark, config, summary, lease, checkpoint, cache, log, started)
        try:
            _run_steps(run, partitions)
            _publish_step(run)
        except Exception:
            # A failure rolls the run back at once. An interrupt or exit (BaseException) leaves it
            # as a kill would: invisible to readers, rolled back by the next run.
            if run.begun and not run.finished:
                _roll_back_self(run)
            raise
    summary.seconds = time.perf_counter() - started
    return summary


def _run_steps(run: _Run, partitions: int) -> None:
    with run.stage("plan") as stage:
        _recovery_step(run)
        run.passed("after-recovery")
        plan = _plan_step(run)
        if plan is None:
            run.summary.status = "nothing new"
            return
        stage.rows_in = len(plan[3]) + len(plan[4])  # files to ingest, sequences removed
        run.begun = True  # from here on a failure rolls the run back (its rows may be committed)
    # The 'started' row commits first: on the driver through delta-rs, it costs milliseconds.
    run.append_rows(run_row(run.config, run.summary), "runs")
    library = _ingest_step(run, *plan)
    run.passed("after-ingest")
    projection = None
    if library.new_ids:
        _summarize_step(run, library)
        run.passed("after-summarize")
        projection, cells = _grid_step(run, library)
        run.passed("after-grid")
        _join_step(run, library, cells, partitions)
        run.passed("after-join")
        with run.stage("mark joined") as stage:
            stage.rows_in = len(library.new_ids)
            stage.rows_out = _mark_joined_step(run, library)
    run.summary.status = "done"
    run.summary.seconds = time.perf_counter() - run.started  # up to its done row, as stored there
    run.passed("before-append:runs")
    tables.append_rows(run_row(run.config, run.summary, projection), run.out, "runs")
    run.finished = True  # committed: the run's rows count from now on
    run.reached("after-append:runs")
    _purge_step(run)


def _publish_step(run: _Run) -> None:
    # The plain Parquet answer, after the done row (or at a run with nothing new, if a killed run
    # left it behind). A failure here loses nothing: the tables hold the answer, and the next run
    # publishes it again.
    if run.summary.status == "nothing new" and is_current(run.out):
        return
    run.passed("before-publish")
    began = time.perf_counter()
    try:
        pointer = publish_current(run.out)
    except Exception as exc:  # noqa: BLE001  (the run itself is done; say so and go on)
        run.log(f"could not write the current answer ({type(exc).__name__}: {str(exc)[:200]}); "
                f"the next run writes it")
        return
    run.summary.publish_seconds = time.perf_counter() - began
    run.log(f"  current answer: {pointer['rows']['connections']} connections, "
            f"{pointer['rows']['sequences']} sequences in {run.summary.publish_seconds:.1f} s")


def _roll_back_self(run: _Run) -> None:
    # Best effort: if this fails too (the disk is full, say), the next run rolls this one back.
    try:
        mark_aborted(run.out, [run.run_id])
        run.summary.status = "aborted"
        purge_aborted_rows(run.spark, run.out)
    except Exception as exc:  # noqa: BLE001  (the original failure is the one to report)
        run.log(f"run {run.run_id} could not roll itself back ({type(exc).__name__}); the next run will")


def _recovery_step(run: _Run) -> None:
    # This run holds the lease, so every other run without an end is dead.
    dead = dead_runs(read_run_log(run.out))
    if dead:
        mark_aborted(run.out, dead, append=run.append_rows)
        run.log(f"rolled back unfinished runs: {', '.join(dead)}")


def _purge_step(run: _Run) -> None:
    # After the done row: delete what aborted runs left (invisible to readers either way).
    purged = purge_aborted_rows(run.spark, run.out)
    if purged:
        run.log(f"deleted the rows of aborted runs from {', '.join(purged)}")


_STATE_COLUMNS = ["seq_id", "version", "status", "error", "source", "size", "mtime_ns", "sha256", "other_files",
                  "ingest_key", "n_frames", "run_id"]


def _sequence_rows(out):
    return tables.read_metadata(out, "sequences", _STATE_COLUMNS)


def _ingest_plan(config):
    # The counting runs, the current versions, the listing, and what to ingest and remove.
    from .ingest import library_listing

    out = str(config.out)
    done = done_run_ids(read_run_log(out))
    rows = _sequence_rows(out)
    current = current_versions(rows, done)
    listed, stats = library_listing(config.library)
    to_ingest, removed = plan_ingest(listed, stats, current, rows, config.ingest.key())
    return done, current, listed, to_ingest, removed


def _plan_step(run: _Run):
    # What this run must do, decided on the driver (the listing and the version rows are small).
    done, current, _, to_ingest, removed = _ingest_plan(run.config)
    marks = _joined_marks(run, done)
    if not to_ingest and not removed:
        ok = current[current.status == STATUS_OK]
        unjoined = [s for s, v in ok.version.items() if (s, int(v)) not in marks]
        if not unjoined:
            errors = current[current.status == STATUS_ERROR]
            run.summary.errors = [f"{s}: {e}" for s, e in zip(errors.index, errors.error)]
            run.summary.sequences_error = len(errors)
            run.summary.sequences_total = len(ok)
            return None
    return done, current, marks, to_ingest, removed


def planned_pairs(config) -> int:
    """Pairs a run of ``config`` would join, estimated from the listing and the results folder.

    Nothing is written and no lease is taken; Spark need not have started. Files that are new or
    changed count as new sequences; a sequence ingested by a run that died before joining it
    does not count. The job uses it only to choose its JVM's compilers.

    Parameters
    ----------
    config : jobs.runtime.config.Config

    Returns
    -------
    int
        ``n (n - 1) / 2 - o (o - 1) / 2`` for ``n`` sequences listed, ``o`` of them unchanged.
    """
    _, _, listed, to_ingest, _ = _ingest_plan(config)
    total, old = len(listed), len(listed) - len(to_ingest)
    return total * (total - 1) // 2 - old * (old - 1) // 2


def _joined_marks(run: _Run, valid_runs) -> set:
    j = run.config.join
    if not valid_runs:
        return set()
    marks = tables.read_metadata(run.out, "joined", ["seq_id", "version"], filters=[
        ("eps", "=", j.eps), ("l", "=", j.l), ("delta", "=", j.delta), ("run_id", "in", sorted(valid_runs))])
    return {(str(s), int(v)) for s, v in zip(marks.seq_id, marks.version)}


def plan_ingest(listed: dict, stats: dict, current, rows, ingest_key: str | None = None) -> tuple[list, list]:
    """Decide which files to ingest and which sequences are gone.

    Parameters
    ----------
    listed : dict
        ``seq_id -> source path`` of the library as listed now.
    stats : dict
        ``seq_id -> (size, mtime_ns)`` of each listed file.
    current : pandas.DataFrame
        Current versions (indexed by ``seq_id``; ``version``, ``status``, ``source``, ``size``,
        ``mtime_ns``, ``sha256``, optionally ``other_files``), from :func:`jobs.results.current_versions`.
    rows : pandas.DataFrame
        Every ``sequences`` row (``seq_id``, ``version``), to number new versions past all of them.
    ingest_key : str, optional
        :meth:`jobs.runtime.config.IngestConfig.key` of this run; a current version made with other
        settings (frame rate, up axis, joint map) is ingested again. None ignores the settings.

    Returns
    -------
    tuple
        ``(to_ingest, removed)``: ``(seq_id, version, subject, source)`` per file to ingest (new,
        changed content of any file it is read from, such as an AMC file's ASF
        (:func:`jobs.results_folder.file_identity.changed_files`), moved, back after removal, or made with other
        settings) and ``(seq_id, version, source)`` per sequence whose file is gone.
    """
    from jobs.results_folder.file_identity import changed_files, recorded_identity, recording_files

    from .ingest import subject_of

    last = rows.groupby("seq_id").version.max().to_dict() if len(rows) else {}
    for seq_id, version in current.version.items():
        last[seq_id] = max(int(version), int(last.get(seq_id, 0)))
    to_ingest, removed = [], []
    for seq_id in sorted(listed):
        source = listed[seq_id]
        if seq_id in current.index:
            row = current.loc[seq_id]
            same_settings = ingest_key is None or row.get("ingest_key") == ingest_key
            if row.status != STATUS_REMOVED and row.source == source and same_settings:
                if not changed_files(recorded_identity(row), recording_files(source), stats[seq_id]):
                    continue  # every file of the recording has its size and mtime, or (touched) its content
        to_ingest.append((seq_id, int(last.get(seq_id, 0)) + 1, subject_of(seq_id), source))
    for seq_id in sorted(set(current.index) - set(listed)):
        row = current.loc[seq_id]
        if row.status != STATUS_REMOVED:
            removed.append((seq_id, int(last.get(seq_id, 0)) + 1, row.source))
    return to_ingest, removed


def _ingest_step(run: _Run, done, current, marks, to_ingest, removed) -> _Library:
    import pandas as pd

    from .ingest import ingest_files, removed_row

    written = {"sequences": [], "blocks": []}
    with run.stage("ingest") as stage:
        stage.rows_in = len(to_ingest) + len(removed)
        if to_ingest or removed:
            run.passed("before-append:sequences")
        if to_ingest:
            # Parsed and summarized once, in the tasks, which write the sequences' rows and their
            # blocks as data files; the driver commits them (the blocks in the next stage). A
            # retried task parses again, and only the files of the attempt that succeeded are
            # committed, each holding what was read.
            files = local_frame(run.spark, to_ingest, "seq_id string, version int, subject string, source string")
            remote = is_object_store(run.config.library) or is_object_store(run.out)
            found = ingest_files(files, run.out, run.run_id, run.config.ingest, delta=run.config.join.delta,
                                 storage=run.config.storage if remote else None).collect()
            for table, *row in found:
                written[table].append(tuple(row))
        if removed:
            gone = [removed_row(s, v, src, run.run_id) for s, v, src in removed]
            written["sequences"].append(tables.write_rows_file(local_arrow(gone, SEQUENCES), run.out, "sequences"))
        in_files = sum(row[-1] for row in written["sequences"])
        if in_files != len(to_ingest) + len(removed):
            raise RuntimeError(f"ingest wrote {in_files} sequences rows for {len(to_ingest) + len(removed)} files")
        if written["sequences"]:
            stage.rows_out = run.commit_files(written["sequences"], "sequences", SEQUENCES)
    valid = set(done) | {run.run_id}
    columns = ["seq_id", "version", "status", "error", "n_frames", "run_id"]
    own = tables.read_metadata(run.out, "sequences", columns, filters=[("run_id", "=", run.run_id)])
    now = current_versions(pd.concat([current.reset_index()[columns], own], ignore_index=True), valid)
    ok = now[now.status == STATUS_OK]
    errors = now[now.status == STATUS_ERROR]
    s = run.summary
    s.errors = [f"{seq}: {err}" for seq, err in zip(errors.index, errors.error)]
    s.sequences_error = len(errors)
    s.sequences_total = len(ok)
    versions = {str(k): int(v) for k, v in ok.version.items()}
    new_ids = sorted(k for k, v in versions.items() if (k, v) not in marks)
    s.sequences_new = len(new_ids)
    old = len(versions) - len(new_ids)
    s.pairs_considered = len(versions) * (len(versions) - 1) // 2 - old * (old - 1) // 2
    ingested_ok = {str(seq) for seq in own.seq_id[own.status == STATUS_OK]}
    return _Library(versions, new_ids, {str(k): int(n) for k, n in ok.n_frames.items()}, valid,
                    written["blocks"], ingested_ok)


def _current_rows(run: _Run, df, library: _Library):
    # Rows of the current versions, written by runs that count (a scheduled library's runs
    # number thousands in time, so neither set goes through Column.isin).
    df = rows_with_keys(df, [(r,) for r in library.valid_runs], "run_id string")
    return rows_with_keys(df, library.versions.items(), "seq_id string, version int")


def _summarize_step(run: _Run, library: _Library) -> None:
    # Blocks of every current ok version, computed once per version and delta: ingest wrote those
    # of the versions it made; other versions lacking blocks for this delta (made by earlier runs
    # with another delta) are summarized from the table.
    from pyspark.sql import functions as F

    from .summarize import summarize_sequences

    delta = run.config.join.delta
    stored = tables.read_metadata(run.out, "blocks", ["seq_id", "version", "run_id"],
                                  filters=[("delta", "=", delta), ("block_idx", "=", 0)])
    have = {s for s, v, r in zip(stored.seq_id, stored.version, stored.run_id)
            if library.versions.get(s) == v and r in library.valid_runs}
    missing = sorted(set(library.versions) - have)
    with run.stage("summarize") as stage:
        stage.rows_in = len(missing)
        stage.rows_out = 0
        if library.ingested_blocks:  # versions this run made, so none has stored blocks yet
            run.passed("before-append:blocks")
            stage.rows_out += run.commit_files(library.ingested_blocks, "blocks", BLOCKS)
        rest = sorted(set(missing) - library.ingested_ok)
        if rest:
            seqs = tables.spark_table(run.spark, run.out, "sequences", SEQUENCES).where(F.col("status") == STATUS_OK)
            seqs = _current_rows(run, rows_with_keys(seqs, [(s,) for s in rest], "seq_id string"), library)
            stage.rows_out += run.append(summarize_sequences(seqs, delta, run.run_id), "blocks")


def _grid_step(run: _Run, library: _Library):
    # Grid cells of each sequence's block references, one row per sequence, kept in the
    # executors: the join stage's tiles enumerate the candidate pairs from them. The tasks read
    # the stored blocks themselves, for the cells and for a projection to fit.
    from .grid_join import stored_projection, stored_sequence_cells, with_new_flags

    j = run.config.join
    with run.stage("grid") as stage:
        total_frames = sum(library.frames.values())
        incremental = len(library.new_ids) < len(library.versions)
        projection = _stored_projection(run, library) if incremental else None
        if projection is not None:
            run.log("  grid: the projection of the latest finished run, reused")
        else:
            projection = stored_projection(run.spark, run.out, library.versions, library.valid_runs, j.delta,
                                           run.config.grid.dims, run.config.grid.seed,
                                           expected_rows=total_frames // 8)
        cells = stored_sequence_cells(run.spark, run.out, library.versions, library.valid_runs, j.eps, j.delta,
                                      projection)
        if incremental:
            cells = with_new_flags(cells, library.new_ids)
        cells = run.cache.persist(cells)
        stage.rows_in = len(library.versions)
        stage.rows_out = cells.count()
    return projection, cells


def _stored_projection(run: _Run, library: _Library):
    # An incremental run reuses the grid projection of the latest finished run with the same delta
    # and grid dimensions: any orthonormal projection keeps the grid exact (projections never
    # lengthen a distance), and fitting one costs a Spark job. None if there is none to reuse.
    import numpy as np

    runs = tables.read_metadata(run.out, "runs", ["run_id", "status", "finished_at", "delta", "grid_dims",
                                                  "projection"], filters=[("status", "=", "done")])
    dims = run.config.grid.dims
    usable = [r for r in runs.sort_values("finished_at", kind="stable").itertuples(index=False)
              if r.run_id in library.valid_runs and r.delta == run.config.join.delta and r.grid_dims == dims
              and r.projection is not None and len(r.projection) > 0]
    if not usable:
        return None
    refs = tables.read_metadata(run.out, "blocks", ["ref"], filters=[
        ("seq_id", "=", library.new_ids[0]), ("version", "=", library.versions[library.new_ids[0]]),
        ("delta", "=", run.config.join.delta), ("block_idx", "=", 0)])
    projection = np.asarray(usable[-1].projection, dtype=np.float64)
    if not len(refs) or projection.size != dims * len(refs.ref.iloc[0]):
        return None  # another feature dimension: fit anew
    return projection.reshape(dims, -1)


def _join_step(run: _Run, library: _Library, cells, partitions: int) -> None:
    # Per tile: the grid candidates, the block-level pre-test, the block-wise join of the
    # survivors; the tasks write the connections' files, which one commit appends, and the counts
    # come back through the tasks' accumulator.
    from .join_pairs import CONNECTIONS_SCHEMA, join_tiles
    from .tiles import tile_groups, tile_order, tiles_for_share

    j = run.config.join
    with run.stage(JOIN_STAGE) as stage:
        incremental = len(library.new_ids) < len(library.versions)
        n = len(library.versions)
        share = run.summary.pairs_considered / max(1, n * (n - 1) // 2)
        tiles = tiles_for_share(partitions, share, run.spark.sparkContext.defaultParallelism)
        groups = tile_groups(tiles, n)
        # The costliest tiles first, so the stage's last tasks are short ones.
        order = tile_order(library.frames, groups, library.new_ids if incremental else None)
        files, counts = join_tiles(cells, run.out, j.eps, j.l, j.delta, j.method, groups, library.valid_runs,
                                   run.run_id, only_new=incremental,
                                   family_tolerance=family_tolerance(run.config.ingest.frame_rate), order=order)
        # The tasks write the connections' data files; one commit makes them the run's append.
        run.passed("before-append:connections")
        files = [tuple(row) for row in files.collect()]
        totals = counts.totals()
        in_files = sum(row[-1] for row in files)
        if in_files != totals["connections"]:
            raise RuntimeError(f"the join's tasks counted {totals['connections']} connections, "
                               f"their files hold {in_files}")
        commit_task_files(run.out, "connections", files, CONNECTIONS_SCHEMA, tables.CREATE_PROPERTIES["connections"])
        run.passed("after-append:connections")
        s = run.summary
        s.pairs_after_grid, s.pairs_after_filter = totals["grid"], totals["passed"]
        s.pairs_refined, s.connectable_pairs, s.connections = (totals["refined"], totals["connectable"],
                                                               totals["connections"])
        stage.rows_in, stage.rows_out = s.pairs_after_grid, s.connections


def _mark_joined_step(run: _Run, library: _Library) -> int:
    # The new sequences are joined at their current versions under these parameters.
    j = run.config.join
    marks = [(s, library.versions[s], j.eps, j.l, j.delta, run.run_id) for s in library.new_ids]
    return run.append_rows(local_arrow(marks, JOINED), "joined")
