"""Stage 4: the block-level filter, the block-wise l-epsilon-join of each candidate pair, and the
connections it finds, in one pass (``mapInArrow`` into the ``connections`` append).

One task per tile of the all-pairs square (:mod:`jobs.pipeline.tiles`): it receives the cell rows
of two sequence groups, enumerates their grid candidates itself
(:func:`jobs.pipeline.grid_join.tile_candidates`), and needs the features of those two groups
only. It reads them from the ``sequences`` Delta table (through delta-rs, the table's current
files only, see :func:`jobs.results.read_arrow`), checks and summarizes each, and keeps them for
all its pairs; the Python worker keeps them for its next tiles too
(:mod:`jobs.pipeline.prepared`), so a group is read once per worker, not once per tile. The
candidates meet the block-level pre-test in one compiled call per chunk
(:meth:`wtsj_core.blockwise.BlockBank.candidates`, on block references alone); the pairs that
pass are joined by the unchecked engine :func:`wtsj_core.join_trusted`, from the block matrix and
regions the pre-test kept.

A task writes its connections itself, as one Parquet file of the ``connections`` table built
column by column (the sequence ids by position, then one ``take``), and yields only that file's
Delta fields; the driver commits every task's file in one append
(:mod:`jobs.pipeline.task_files`). The rows never cross into the JVM, and no copy of 2.6 M rows
sits between the join and the write. How many pairs each step kept goes back through
:class:`TileCounts`, keyed by the task, so a retried task replaces its own counts.
"""
from __future__ import annotations

from collections.abc import Iterator

import numpy as np
import pyarrow as pa

from wtsj_core import pair_transitions, score_and_time_scale

from jobs.results_folder.schemas import CONNECTIONS

from .grid_join import tile_candidates
from .task_files import TASK_FILES, arrow_schema, write_task_file

COUNTS = ("grid", "passed", "refined", "connectable", "connections")


def _features_of(out: str, seq_ids, versions: dict, runs) -> dict[str, np.ndarray]:
    from jobs.results import read_features

    wanted = set(seq_ids)
    features = read_features(out, wanted, versions=versions, runs=runs)
    missing = wanted - set(features)
    if missing:
        raise RuntimeError(f"sequences missing from {out}/sequences: {sorted(missing)[:5]}")
    return features


class _ByTask:
    """Accumulator parameter of :class:`TileCounts`: dicts merged by key, a later entry replacing an
    earlier one (``pyspark.accumulators.AccumulatorParam``'s two methods)."""

    def zero(self, value):
        return {}

    def addInPlace(self, value, other):
        value.update(other)
        return value


class TileCounts:
    """The join stage's pair counts, gathered from its tasks through a Spark accumulator.

    Each task adds its counts (:data:`COUNTS`: grid candidates, pairs that passed the block-level
    pre-test, pairs refined, connectable pairs, connections) under its partition index. A task
    that runs again (a retry, a recomputed stage) replaces its own entry, so every tile counts once.

    Parameters
    ----------
    spark_context : pyspark.SparkContext
    """

    def __init__(self, spark_context):
        self._accumulator = spark_context.accumulator({}, _ByTask())

    def add(self, counts: dict) -> None:
        """Record this task's counts (called inside a task)."""
        from pyspark import TaskContext

        self._accumulator.add({TaskContext.get().partitionId(): {k: int(counts[k]) for k in COUNTS}})

    def per_task(self) -> dict[int, dict]:
        """``partition index -> counts`` of every task that finished so far (on the driver)."""
        return dict(self._accumulator.value)

    def totals(self) -> dict[str, int]:
        """Each of :data:`COUNTS` summed over the finished tasks (on the driver)."""
        tasks = self._accumulator.value.values()
        return {k: sum(task[k] for task in tasks) for k in COUNTS}


def join_tiles(cells_df, out: str, eps: float, l: int, delta: float, method: str, groups: int, runs,
               run_id: str, only_new: bool = False, family_tolerance: int = 30, order=None):
    """Enumerate, pre-test and join every grid candidate pair, one task per tile.

    Parameters
    ----------
    cells_df : pyspark.sql.DataFrame
        One row per current sequence: ``seq_id``, ``version``, ``cells`` (as
        :func:`jobs.pipeline.grid_join.sequence_cells` gives them) and, when ``only_new``,
        ``is_new``.
    out : str
        Results folder holding the ``sequences`` Delta table.
    eps, l, delta, method
        Join parameters.
    groups : int
        Sequence groups per side: ``groups * groups`` tile tasks
        (:func:`jobs.pipeline.tiles.tile_groups`).
    runs : collection of str
        Runs whose ``sequences`` rows count (the done runs and this one).
    run_id : str
        This run, recorded on every connection.
    only_new : bool
        Join only pairs with at least one new sequence (incremental runs).
    family_tolerance : int
        Frames two connections' lines may be apart in one family
        (:func:`wtsj_core.family_tolerance` of the library frame rate).
    order : sequence of int, optional
        The tiles in the order their tasks should start (:func:`jobs.pipeline.tiles.tile_order`).

    Returns
    -------
    (pyspark.sql.DataFrame, TileCounts)
        :data:`jobs.pipeline.task_files.TASK_FILES` rows: the data file of ``connections`` each
        task with connections wrote (rows of the ``connections`` schema, one per maximal
        l-connection, ``seq_a < seq_b``), for :func:`jobs.pipeline.task_files.commit_task_files`;
        and the counts, which fill in as an action runs the frame's tasks.
    """
    from wtsj_core import join_trusted
    from wtsj_core.blockwise import BlockBank

    from .prepared import worker_prepared
    from .tiles import tile_sequences

    from jobs.runtime.storage import current_settings, delta_location, is_object_store, use_settings

    from .tables import stats_columns

    runs = sorted(runs)
    target = delta_location(out, "connections")[0]
    constants = {"eps": float(eps), "l": int(l), "delta": float(delta), "run_id": str(run_id)}
    statistics = stats_columns("connections")
    storage = current_settings() if is_object_store(out) else None  # the driver's, for the tasks' reads
    counts = TileCounts(cells_df.sparkSession.sparkContext)

    def join_tile(batches: Iterator) -> Iterator:
        if storage is not None:
            use_settings(storage)
        rows, chunks = tile_candidates((batch.to_pandas() for batch in batches), groups, only_new)
        chunks = list(chunks)  # bounded by a tile's pairs; tells which features the task needs
        found = _TileConnections(family_tolerance)
        grid_pairs = sum(len(pairs) for pairs in chunks)
        if grid_pairs:
            ids = rows.seq_id.to_numpy(dtype=object)
            needed = np.unique(np.concatenate(chunks).ravel())
            names, name_versions = ids[needed], rows.version.to_numpy(dtype=np.int32)[needed]
            versions = {str(name): int(version) for name, version in zip(names, name_versions)}
            # Shared by all the task's pairs, and kept by the worker for its next tiles.
            made = worker_prepared(out, runs, delta, versions,
                                   lambda wanted: _features_of(out, wanted, wanted, runs))
            prepared = [made[str(name)] for name in names]
            position = np.full(len(rows), -1, dtype=np.int64)
            position[needed] = np.arange(len(needed))
            bank = BlockBank([summary for _, summary, _ in prepared])
            for pairs in chunks:
                a, b = position[pairs[:, 0]], position[pairs[:, 1]]
                for x, y, blocks in zip(a, b, bank.candidates(a, b, eps, l)):
                    if blocks is None:
                        continue
                    (P, sP, P32), (Q, sQ, Q32) = prepared[x], prepared[y]
                    found_rows, stats = join_trusted(P, Q, sP, sQ, eps, l, method=method, blocks=blocks,
                                                     frames32=(P32, Q32))
                    found.add(x, y, stats.regions > 0, P, Q, found_rows, eps)
            table = found.table(names, name_versions, constants)
            if table is not None:
                row = write_task_file(target, table, statistics, storage)
                yield pa.RecordBatch.from_pylist([dict(zip(_FILE_COLUMNS, row))], schema=_FILE_SCHEMA)
        counts.add({"grid": grid_pairs, **found.counts()})

    return tile_sequences(cells_df, groups, order).mapInArrow(join_tile, TASK_FILES), counts


CONNECTIONS_SCHEMA = arrow_schema(CONNECTIONS)
_FILE_SCHEMA = arrow_schema(TASK_FILES)
_FILE_COLUMNS = _FILE_SCHEMA.names


class _TileConnections:
    """The connections of one task, kept as column arrays until the task ends, and its pair counts."""

    def __init__(self, tolerance: int):
        self.tolerance = tolerance  # the family tolerance in frames
        self.passed = self.refined = 0
        self._pairs: list[tuple] = []  # (a, b, connections) of each connectable pair
        self._rows: list[np.ndarray] = []
        self._extra: list[np.ndarray] = []  # score, family, representative as int32 columns
        self._scales: list[np.ndarray] = []

    def add(self, a: int, b: int, refined: bool, P, Q, rows: np.ndarray, eps: float) -> None:
        """Add one pair (positions ``a``, ``b`` in the task's names) that passed the pre-test, with
        its maximal connections (possibly none)."""
        self.passed += 1
        self.refined += bool(refined)
        if len(rows):
            families, representative = pair_transitions(P, Q, rows, eps, self.tolerance)
            score, time_scale = score_and_time_scale(rows[:, 0], rows[:, 1], rows[:, 2], rows[:, 3])
            self._pairs.append((a, b, len(rows)))
            self._rows.append(np.asarray(rows, dtype=np.int32))
            self._extra.append(np.stack([score, families, representative], axis=1).astype(np.int32))
            self._scales.append(np.asarray(time_scale, dtype=np.float64))

    def counts(self) -> dict[str, int]:
        """Pairs that passed, were refined and connect, and connections, added so far."""
        return {"passed": self.passed, "refined": self.refined, "connectable": len(self._pairs),
                "connections": int(sum(n for _, _, n in self._pairs))}

    def table(self, names: np.ndarray, versions: np.ndarray, constants: dict) -> pa.Table | None:
        """The connections added so far as rows of the ``connections`` schema (None if there are none).

        ``names`` and ``versions`` give each task position's sequence id and version;
        ``constants`` the parameter set and run recorded on every row (``eps``, ``l``,
        ``delta``, ``run_id``).
        """
        if not self._pairs:
            return None
        pairs = np.array(self._pairs, dtype=np.int64)
        a, b = np.repeat(pairs[:, 0], pairs[:, 2]), np.repeat(pairs[:, 1], pairs[:, 2])
        rows, extra = np.concatenate(self._rows), np.concatenate(self._extra)
        # Ids by position, then one take: much cheaper than converting a Python string per row.
        id_array = pa.array(names, type=pa.string())
        columns = [id_array.take(pa.array(a)), pa.array(versions[a]), id_array.take(pa.array(b)),
                   pa.array(versions[b]), *(pa.array(rows[:, c]) for c in range(4)), pa.array(extra[:, 0]),
                   pa.array(np.concatenate(self._scales)), pa.array(extra[:, 1]),
                   pa.array(extra[:, 2].astype(bool))]
        n = len(a)
        columns += [pa.repeat(pa.scalar(constants[name], CONNECTIONS_SCHEMA.field(name).type), n)
                    for name in ("eps", "l", "delta", "run_id")]
        return pa.Table.from_arrays(columns, schema=CONNECTIONS_SCHEMA)

