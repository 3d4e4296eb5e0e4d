"""Stage 4: the block-level filter and the block-wise l-epsilon-join of each candidate pair (``mapInArrow``).

One task per tile of the all-pairs square (:mod:`jobs.pipeline.tiles`): it receives the cell rows
of two sequence groups, enumerates their grid candidates itself
(:func:`jobs.pipeline.grid_join.tile_candidates`), and needs the features of those two groups
only. It reads them from the ``sequences`` Delta table once (through delta-rs, the table's
current files only, see :func:`jobs.results.read_arrow`), checks and summarizes each once, and
keeps them for all its pairs. The candidates meet the block-level pre-test in one compiled call
per chunk (:meth:`wtsj_core.blockwise.BlockBank.candidates`, on block references alone); the pairs
that pass are joined by the unchecked engine :func:`wtsj_core.join_trusted`, from the block matrix
and regions the pre-test kept. One result row per pair that passed says whether the frame-level
filter left anything to refine and holds its connections; one more row per task counts its grid
candidates. The rows go back to Spark as Arrow batches built column by column (the sequence ids by
position, then one ``take``), not through pandas.
"""
from __future__ import annotations

from collections.abc import Iterator

import numpy as np
import pyarrow as pa

from wtsj_core import pair_transitions, score_and_time_scale

from .grid_join import tile_candidates

PAIR_RESULTS = ("seq_a string, ver_a int, seq_b string, ver_b int, pair_row boolean, refined boolean, "
                "a_start int, a_end int, b_start int, b_end int, score int, time_scale double, family int, "
                "representative boolean, grid_pairs long")
_CONNECTION_COLUMNS = ("a_start", "a_end", "b_start", "b_end", "score", "time_scale", "family", "representative")


def _features_of(out: str, seq_ids, versions: dict, runs) -> dict[str, np.ndarray]:
    from jobs.results import read_features

    wanted = set(seq_ids)
    features = read_features(out, wanted, versions=versions, runs=runs)
    missing = wanted - set(features)
    if missing:
        raise RuntimeError(f"sequences missing from {out}/sequences: {sorted(missing)[:5]}")
    return features


def join_tiles(cells_df, out: str, eps: float, l: int, delta: float, method: str, groups: int, runs,
               only_new: bool = False, family_tolerance: int = 30):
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
    only_new : bool
        Join only pairs with at least one new sequence (incremental runs).
    family_tolerance : int
        Frames two connections' lines may be apart in one family
        (:func:`wtsj_core.family_tolerance` of the library frame rate).

    Returns
    -------
    pyspark.sql.DataFrame
        :data:`PAIR_RESULTS` rows: one per maximal l-connection, and one with null connection
        columns per pair that passed and found none; ``pair_row`` is True on one row of each pair
        that passed, ``refined`` when the frame-level filter kept a region (the pair was refined).
        One row per task with null ``seq_a`` holds ``grid_pairs``, its count of grid candidates.
    """
    from wtsj_core import join_trusted, summarize
    from wtsj_core.blockwise import BlockBank
    from wtsj_core.screened_distance import frames32
    from wtsj_core.validation import check_sequence

    from .tiles import tile_sequences

    from jobs.runtime.storage import current_settings, is_object_store, use_settings

    runs = sorted(runs)
    storage = current_settings() if is_object_store(out) else None  # the driver's, for the tasks' reads

    def join_tile(batches: Iterator) -> Iterator:
        if storage is not None:
            use_settings(storage)
        rows, chunks = tile_candidates((batch.to_pandas() for batch in batches), groups, only_new)
        if rows.empty:
            return
        chunks = list(chunks)  # bounded by a tile's pairs; tells which features the task needs
        grid_pairs = sum(len(found) for found in chunks)
        results = _PairResults(family_tolerance)
        names, name_versions = np.zeros(0, dtype=object), np.zeros(0, dtype=np.int32)
        if grid_pairs:
            ids = rows.seq_id.to_numpy(dtype=object)
            needed = np.unique(np.concatenate(chunks).ravel())
            names, name_versions = ids[needed], rows.version.to_numpy(dtype=np.int32)[needed]
            versions = {str(name): int(version) for name, version in zip(names, name_versions)}
            features = _features_of(out, versions, versions, runs)
            position = np.full(len(rows), -1, dtype=np.int64)
            position[needed] = np.arange(len(needed))
            # Made once per task and shared by all its pairs: float64 frames, summary, float32 copy.
            prepared = [(P, summarize(P, delta), frames32(P))
                        for P in (check_sequence(features[name], name) for name in names)]
            bank = BlockBank([summary for _, summary, _ in prepared])
            for found in chunks:
                a, b = position[found[:, 0]], position[found[:, 1]]
                for x, y, blocks in zip(a, b, bank.candidates(a, b, eps, l)):
                    if blocks is None:
                        continue
                    (P, sP, P32), (Q, sQ, Q32) = prepared[x], prepared[y]
                    found_rows, stats = join_trusted(P, Q, sP, sQ, eps, l, method=method, blocks=blocks,
                                                     frames32=(P32, Q32))
                    results.add(x, y, stats.regions > 0, P, Q, found_rows, eps)
        if results.pairs:
            yield from results.batches(names, name_versions)
        yield _tile_row(grid_pairs)

    return tile_sequences(cells_df, groups).mapInArrow(join_tile, PAIR_RESULTS)


_ARROW_TYPES = {"string": pa.string(), "int": pa.int32(), "long": pa.int64(), "boolean": pa.bool_(),
                "double": pa.float64()}
_ARROW_SCHEMA = pa.schema([(name, _ARROW_TYPES[kind]) for name, kind in (c.split() for c in PAIR_RESULTS.split(", "))])
_BATCH_ROWS = 1 << 16  # rows per Arrow batch handed to Spark


def _tile_row(grid_pairs: int) -> pa.RecordBatch:
    # The task's count of grid candidates, on a row with no pair.
    columns = {field.name: pa.nulls(1, field.type) for field in _ARROW_SCHEMA}
    columns |= {"pair_row": pa.array([False]), "refined": pa.array([False]),
                "grid_pairs": pa.array([int(grid_pairs)], pa.int64())}
    return pa.RecordBatch.from_arrays([columns[field.name] for field in _ARROW_SCHEMA], schema=_ARROW_SCHEMA)


class _PairResults:
    """The PAIR_RESULTS rows of one task, kept as column arrays until the task ends."""

    def __init__(self, tolerance: int):
        self.tolerance = tolerance  # the family tolerance in frames
        self.pairs = 0
        self._keys: list[tuple] = []  # (a, b, refined, rows of the pair, found any)
        self._rows: list[np.ndarray] = []
        self._extra: list[np.ndarray] = []  # score, family, representative as int64 columns
        self._scales: list[np.ndarray] = []

    def add(self, a: int, b: int, refined: bool, P, Q, rows: np.ndarray, eps: float) -> None:
        """Add one pair (positions ``a``, ``b`` in the task's names) that passed the pre-test, with
        its maximal connections (possibly none)."""
        self.pairs += 1
        if len(rows):
            families, representative = pair_transitions(P, Q, rows, eps, self.tolerance)
            score, time_scale = score_and_time_scale(rows[:, 0], rows[:, 1], rows[:, 2], rows[:, 3])
            self._rows.append(rows)
            self._extra.append(np.stack([score, families, representative], axis=1).astype(np.int64))
            self._scales.append(np.asarray(time_scale, dtype=np.float64))
        self._keys.append((a, b, refined, max(1, len(rows)), len(rows) > 0))

    def batches(self, names: np.ndarray, versions: np.ndarray) -> list[pa.RecordBatch]:
        """All rows added so far as Arrow batches: one row per connection, one per pair without any.

        ``names`` and ``versions`` give each task position's sequence id and version.
        """
        keys = np.array(self._keys, dtype=np.int64).reshape(-1, 5)
        counts = keys[:, 3]
        found = np.repeat(keys[:, 4].astype(bool), counts)
        pair_row = np.zeros(len(found), dtype=bool)
        pair_row[np.cumsum(counts) - counts] = True
        rows = np.zeros((len(found), 4), dtype=np.int64)
        extra = np.zeros((len(found), 3), dtype=np.int64)
        scales = np.zeros(len(found))
        if self._rows:
            rows[found] = np.concatenate(self._rows)
            extra[found] = np.concatenate(self._extra)
            scales[found] = np.concatenate(self._scales)
        missing = ~found
        a, b = np.repeat(keys[:, 0], counts), np.repeat(keys[:, 1], counts)
        # Ids by position, then one take: much cheaper than converting a Python string per row.
        id_array = pa.array(names, type=pa.string())
        columns = {
            "seq_a": id_array.take(pa.array(a)), "ver_a": pa.array(versions[a]),
            "seq_b": id_array.take(pa.array(b)), "ver_b": pa.array(versions[b]),
            "pair_row": pa.array(pair_row), "refined": pa.array(np.repeat(keys[:, 2].astype(bool), counts)),
            **{name: pa.array(rows[:, c].astype(np.int32), mask=missing)
               for c, name in enumerate(_CONNECTION_COLUMNS[:4])},
            "score": pa.array(extra[:, 0].astype(np.int32), mask=missing),
            "time_scale": pa.array(scales, mask=missing),
            "family": pa.array(extra[:, 1].astype(np.int32), mask=missing),
            "representative": pa.array(extra[:, 2].astype(bool), mask=missing),
            "grid_pairs": pa.nulls(len(found), pa.int64()),
        }
        batch = pa.RecordBatch.from_arrays([columns[field.name] for field in _ARROW_SCHEMA], schema=_ARROW_SCHEMA)
        return [batch.slice(k, _BATCH_ROWS) for k in range(0, len(found), _BATCH_ROWS)]


def connection_rows(pair_results_df, eps: float, l: int, delta: float, run_id: str):
    """The ``connections`` rows of the pair results: one per maximal l-connection found.

    Parameters
    ----------
    pair_results_df : pyspark.sql.DataFrame
        :data:`PAIR_RESULTS` rows from :func:`join_tiles`.
    eps, l, delta : float, int, float
        The parameter set, recorded on every row.
    run_id : str
        Recorded on every row.

    Returns
    -------
    pyspark.sql.DataFrame
        Rows of the ``connections`` schema.
    """
    from pyspark.sql import functions as F

    found = pair_results_df.where(F.col("a_start").isNotNull())
    return found.select(
        "seq_a", "ver_a", "seq_b", "ver_b", *_CONNECTION_COLUMNS, F.lit(float(eps)).alias("eps"), F.lit(int(l)).alias("l"),
        F.lit(float(delta)).alias("delta"), F.lit(run_id).alias("run_id"))
