"""Stage 3: grid-bucketed spatial self-join of block references -> candidate sequence pairs.

References are projected onto k orthonormal axes (the leading principal axes of a sample of the
references); projections never increase distances, so two references within ``t = eps + 2 delta``
fall in the same or adjacent cells of side ``t``. Each sequence occupies a few cells; two
sequences are a candidate pair when one occupies a cell equal or adjacent to a cell of the other.

Everything runs in the executors. A map computes each sequence's cells (:func:`sequence_cells`,
one row per sequence); the tiles of :mod:`jobs.pipeline.tiles` bring two groups of those rows
together, and each tile task turns its rows into bit sets over the cells they occupy
(:func:`occupancy_bits`) and enumerates its candidate pairs with a compiled AND of bit sets, in
chunks (:func:`tile_candidates`). The driver never sees a cell list, a bit set or a pair: the join
stage tests a tile's candidates in the task that enumerates them.
"""
from __future__ import annotations

from collections.abc import Iterator

import numba
import numpy as np
import pandas as pd
import pyarrow as pa

from wtsj_core.grid import PROJECTION_SAMPLE, cell_keys, cell_side, fit_projection, neighbour_cell_pairs

from .local_rows import local_frame
from .tiles import tile_groups, tile_sequences, tile_sides

CANDIDATES = "seq_a string, seq_b string"
SEQUENCE_CELLS = "seq_id string, version int, cells array<string>"
_CELLS_SCHEMA = pa.schema([("seq_id", pa.string()), ("version", pa.int32()), ("cells", pa.list_(pa.string()))])
# Candidate pairs per chunk a tile task enumerates (and then tests) at once.
CHUNK_PAIRS = 1 << 18


def fit_block_projection(blocks_df, dims: int, seed: int = 0, expected_rows: int | None = None) -> np.ndarray:
    """Fit the grid projection (:func:`wtsj_core.grid.fit_projection`) on sampled block references.

    Parameters
    ----------
    blocks_df : pyspark.sql.DataFrame
        Rows of the ``blocks`` schema.
    dims : int
        Number of grid dimensions k.
    seed : int
        Sampling seed.
    expected_rows : int, optional
        Rough number of blocks, to sample about ``PROJECTION_SAMPLE`` of them by hash without
        counting first.

    Returns
    -------
    numpy.ndarray
        ``(k, d)`` orthonormal rows.
    """
    from pyspark.sql import functions as F

    stride = max(1, (expected_rows or 0) // PROJECTION_SAMPLE)
    # The hash picks the same blocks whatever the table's file and partition order; sorted on the
    # driver before the cut, the sample (and so the grid's pruning) is the same in every run.
    picked = blocks_df.where(F.pmod(F.xxhash64("seq_id", "block_idx", F.lit(seed)), F.lit(stride)) == 0)
    rows = picked.select("seq_id", "block_idx", "ref").collect()
    if not rows:
        rows = blocks_df.select("seq_id", "block_idx", "ref").collect()
    rows.sort(key=lambda r: (r.seq_id, r.block_idx))
    refs = [r.ref for r in rows[:PROJECTION_SAMPLE]]
    return fit_projection(np.asarray(refs, dtype=np.float64), dims, seed)


def sequence_cells(blocks_df, eps: float, delta: float, projection: np.ndarray):
    """The grid cells each sequence's block references occupy, one row per sequence (a map, then a group).

    Parameters
    ----------
    blocks_df : pyspark.sql.DataFrame
        Rows of the ``blocks`` schema (one delta).
    eps, delta : float
        Join parameters (cell side ``eps + 2 delta``).
    projection : numpy.ndarray
        ``(k, d)`` orthonormal rows from :func:`fit_block_projection`.

    Returns
    -------
    pyspark.sql.DataFrame
        :data:`SEQUENCE_CELLS`: ``seq_id``, ``version`` and its distinct cells (comma-joined
        integer cell coordinates), sorted.
    """
    from pyspark.sql import functions as F

    side = cell_side(eps, delta)

    def with_cells(batches: Iterator[pd.DataFrame]) -> Iterator[pd.DataFrame]:
        for b in batches:
            if len(b):
                keys = cell_keys(np.stack(b["ref"].to_numpy()), projection, side)
                cells = pd.DataFrame({"seq_id": b["seq_id"].to_numpy(), "version": b["version"].to_numpy(),
                                      "cell": [cell_name(k) for k in keys]})
                yield cells.drop_duplicates()

    cells = blocks_df.select("seq_id", "version", "ref").mapInPandas(with_cells, "seq_id string, version int, cell string")
    return cells.groupBy("seq_id", "version").agg(F.sort_array(F.collect_set("cell")).alias("cells"))


def stored_sequence_cells(spark, out, versions: dict, runs, eps: float, delta: float, projection: np.ndarray):
    """:func:`sequence_cells` of the current blocks stored in ``out/blocks``, read in the tasks.

    A Spark read of the Delta table costs a run seconds of planning before its first row (the
    table's snapshot, file skipping, a semi-join with the current versions). Here each task
    takes a share of the current sequences and reads their blocks itself through delta-rs, as
    the join's tasks read features; one task computes all cells of a sequence, so no shuffle
    groups them.

    Parameters
    ----------
    spark : pyspark.sql.SparkSession
    out : str or Path
        Results folder.
    versions : dict
        ``seq_id -> version`` of every current sequence.
    runs : collection of str
        Runs whose ``blocks`` rows count (the done runs and this one).
    eps, delta : float
        Join parameters (cell side ``eps + 2 delta``; the blocks of this ``delta``).
    projection : numpy.ndarray
        ``(k, d)`` orthonormal rows.

    Returns
    -------
    pyspark.sql.DataFrame
        :data:`SEQUENCE_CELLS`, one row per current sequence with blocks, equal to
        :func:`sequence_cells` of the same blocks.
    """
    out, side, runs = str(out), cell_side(eps, delta), sorted(runs)
    return _per_sequence_share(spark, out, versions, SEQUENCE_CELLS,
                               lambda wanted: _stored_cells(out, wanted, runs, delta, projection, side))


def _per_sequence_share(spark, out, versions: dict, schema: str, read):
    # A frame of the current versions spread over the cores; each task passes its share
    # (seq_id -> version) to ``read``, which returns one Arrow batch of ``schema`` from the
    # table (with the driver's S3 settings when ``out`` is on S3).
    from jobs.runtime.storage import current_settings, is_object_store, use_settings

    storage = current_settings() if is_object_store(out) else None
    keys = local_frame(spark, sorted(versions.items()), "seq_id string, version int")

    def share(batches: Iterator) -> Iterator:
        if storage is not None:
            use_settings(storage)
        wanted = {}
        for batch in batches:
            wanted.update(zip(batch.column("seq_id").to_pylist(), batch.column("version").to_pylist()))
        if wanted:
            yield read(wanted)

    parts = max(1, min(len(versions), spark.sparkContext.defaultParallelism))
    return keys.repartition(parts).mapInArrow(share, schema)


def stored_projection(spark, out, versions: dict, runs, delta: float, dims: int, seed: int = 0,
                      expected_rows: int | None = None) -> np.ndarray:
    """Fit the grid projection on a sample of the current blocks stored in ``out/blocks``.

    As :func:`stored_sequence_cells`, each task reads its share of the sequences' blocks through
    delta-rs; it keeps the blocks a hash of ``(seq_id, block_idx, seed)`` picks, about
    ``PROJECTION_SAMPLE`` of them in all, and only those reach the driver. The same blocks are
    picked whatever the table's files and the tasks' shares, so every run fits the same
    projection on the same blocks.

    Parameters
    ----------
    spark : pyspark.sql.SparkSession
    out : str or Path
        Results folder.
    versions : dict
        ``seq_id -> version`` of every current sequence.
    runs : collection of str
        Runs whose ``blocks`` rows count.
    delta : float
        The blocks' radius.
    dims : int
        Number of grid dimensions k.
    seed : int
        Sampling seed (and the fit's).
    expected_rows : int, optional
        Rough number of blocks, to sample about ``PROJECTION_SAMPLE`` of them without counting.

    Returns
    -------
    numpy.ndarray
        ``(k, d)`` orthonormal rows (:func:`wtsj_core.grid.fit_projection` of the sample, sorted by
        ``(seq_id, block_idx)`` and cut at ``PROJECTION_SAMPLE``).
    """
    out, runs = str(out), sorted(runs)

    def sample_of(wanted: dict, stride: int):
        ids, index, refs = _current_refs(out, wanted, runs, delta)
        picked = np.fromiter((_sample_hash(s, int(b), seed) % stride == 0 for s, b in zip(ids, index)),
                             dtype=bool, count=len(ids))
        return pa.RecordBatch.from_arrays(
            [pa.array(ids[picked], pa.string()), pa.array(index[picked], pa.int32()),
             pa.array(list(refs[picked]), pa.list_(pa.float32()))], schema=_SAMPLE_SCHEMA)

    def sample(stride: int) -> list:
        return _per_sequence_share(spark, out, versions, _SAMPLE, lambda wanted: sample_of(wanted, stride)).collect()

    stride = max(1, (expected_rows or 0) // PROJECTION_SAMPLE)
    rows = sample(stride) or (sample(1) if stride > 1 else [])  # an estimate far too high picks none
    rows.sort(key=lambda r: (r.seq_id, r.block_idx))
    refs = [r.ref for r in rows[:PROJECTION_SAMPLE]]
    return fit_projection(np.asarray(refs, dtype=np.float64).reshape(len(refs), -1), dims, seed)


_SAMPLE = "seq_id string, block_idx int, ref array<float>"
_SAMPLE_SCHEMA = pa.schema([("seq_id", pa.string()), ("block_idx", pa.int32()), ("ref", pa.list_(pa.float32()))])


def _sample_hash(seq_id: str, block_idx: int, seed: int) -> int:
    # A hash of the block that no process's hash seed changes.
    import zlib

    return zlib.crc32(f"{seq_id}\x00{block_idx}\x00{seed}".encode())


def _current_refs(out: str, wanted: dict, runs: list, delta: float):
    # (seq_id, block_idx, (n, d) float32 refs) of the blocks of the sequences ``wanted``
    # (seq_id -> version) at those versions, written by ``runs``.
    from jobs.results import read_arrow

    table = read_arrow(out, "blocks", columns=["seq_id", "version", "block_idx", "ref"], filters=[
        ("delta", "=", float(delta)), ("run_id", "in", runs), ("seq_id", "in", sorted(wanted))])
    ids = np.asarray(table.column("seq_id").to_pylist(), dtype=object)
    version = table.column("version").to_numpy()
    keep = np.fromiter((wanted.get(s) == v for s, v in zip(ids, version)), dtype=bool, count=len(ids))
    if not keep.any():
        return ids[keep], np.zeros(0, dtype=np.int32), np.zeros((0, 0), dtype=np.float32)
    refs = table.column("ref").combine_chunks()
    lengths = refs.value_lengths().to_numpy(zero_copy_only=False)
    if len(lengths) and (lengths != lengths[0]).any():
        raise ValueError(f"{out}/blocks: references of {sorted(set(lengths.tolist()))} dimensions in one delta")
    flat = refs.flatten().to_numpy(zero_copy_only=False).reshape(len(lengths), -1)
    return ids[keep], table.column("block_idx").to_numpy()[keep], flat[keep]


def _stored_cells(out: str, wanted: dict, runs: list, delta: float, projection: np.ndarray, side: float):
    # The SEQUENCE_CELLS batch of the sequences ``wanted`` (seq_id -> version), from their blocks.
    ids, _, refs = _current_refs(out, wanted, runs, delta)
    if not len(ids):
        return pa.RecordBatch.from_pylist([], schema=_CELLS_SCHEMA)
    names = [cell_name(k) for k in cell_keys(refs, projection, side)]
    cells = (pd.DataFrame({"seq_id": ids, "version": [wanted[s] for s in ids], "cell": names})
             .drop_duplicates().sort_values(["seq_id", "version", "cell"], kind="stable"))
    grouped = cells.groupby(["seq_id", "version"], sort=True).cell.agg(list)
    return pa.RecordBatch.from_arrays(
        [pa.array(grouped.index.get_level_values(0), pa.string()),
         pa.array(grouped.index.get_level_values(1), pa.int32()),
         pa.array(grouped.to_list(), pa.list_(pa.string()))], schema=_CELLS_SCHEMA)


def cell_name(cell) -> str:
    """Return the name of a grid cell: its integer coordinates, comma-joined."""
    return ",".join(str(int(c)) for c in cell)


def occupancy_bits(cells_per_sequence) -> tuple[np.ndarray, np.ndarray]:
    """Bit sets of the occupancy join: each sequence's cells, and the cells next to them.

    Parameters
    ----------
    cells_per_sequence : sequence of sequence of str
        Per sequence, its cells as :func:`sequence_cells` names them.

    Returns
    -------
    tuple
        ``(own, near)``: uint64 words of bit sets over the cells any of the sequences occupies;
        ``own[s]`` holds the cells of sequence s, ``near[s]`` every one of those cells equal or
        adjacent (Chebyshev distance <= 1) to one of them.
    """
    lengths = np.array([len(cells) for cells in cells_per_sequence], dtype=np.int64)
    flat = [name for cells in cells_per_sequence for name in cells]
    codes, names = pd.factorize(pd.Series(flat, dtype=object), sort=True)
    words = max(1, (len(names) + 63) // 64)
    index = {name: k for k, name in enumerate(names)}
    pairs = neighbour_cell_pairs([tuple(int(v) for v in name.split(",")) for name in names])
    linked = np.array([(index[cell_name(a)], index[cell_name(b)]) for a, b in pairs], dtype=np.int64).reshape(-1, 2)
    own = np.zeros((len(lengths), words), dtype=np.uint64)
    near = np.zeros((len(lengths), words), dtype=np.uint64)
    _fill_bits(np.repeat(np.arange(len(lengths)), lengths), codes.astype(np.int64), linked, len(names), own, near)
    return own, near


@numba.njit(cache=True, nogil=True)
def _fill_bits(sequence, code, linked, n_cells, own, near):
    # Each cell's neighbourhood (itself and the linked cells) as a bit set, then per sequence the
    # union of its cells' bits (own) and of their neighbourhoods (near).
    hood = np.zeros((n_cells, own.shape[1]), dtype=np.uint64)
    for c in range(n_cells):
        hood[c, c // 64] |= np.uint64(1) << np.uint64(c % 64)
    for k in range(linked.shape[0]):
        a, b = linked[k, 0], linked[k, 1]
        hood[a, b // 64] |= np.uint64(1) << np.uint64(b % 64)
        hood[b, a // 64] |= np.uint64(1) << np.uint64(a % 64)
    for k in range(sequence.shape[0]):
        s, c = sequence[k], code[k]
        own[s, c // 64] |= np.uint64(1) << np.uint64(c % 64)
        for w in range(own.shape[1]):
            near[s, w] |= hood[c, w]


@numba.njit(cache=True, nogil=True)
def _candidate(own, near, is_new, only_new, a, b):
    # Sequence b occupies a cell next to one of a's (and one of them is new, if asked).
    if only_new and not (is_new[a] or is_new[b]):
        return False
    for w in range(own.shape[1]):
        if near[a, w] & own[b, w]:
            return True
    return False


@numba.njit(cache=True, nogil=True)
def _side_pairs(own, near, is_new, left, right, lo, hi, only_new):
    # Pairs (left[x], right[y]), lo <= x < hi, left[x] < right[y]. Two passes (count, then fill):
    # no growable output.
    count = 0
    for x in range(lo, hi):
        for y in range(right.shape[0]):
            if left[x] < right[y]:
                count += _candidate(own, near, is_new, only_new, left[x], right[y])
    out = np.empty((count, 2), dtype=np.int64)
    k = 0
    for x in range(lo, hi):
        for y in range(right.shape[0]):
            if left[x] < right[y] and _candidate(own, near, is_new, only_new, left[x], right[y]):
                out[k, 0] = left[x]
                out[k, 1] = right[y]
                k += 1
    return out


def side_pairs(own: np.ndarray, near: np.ndarray, left: np.ndarray, right: np.ndarray,
               is_new: np.ndarray | None = None, chunk: int = CHUNK_PAIRS) -> Iterator[np.ndarray]:
    """Candidate pairs ``(a, b)``, ``a`` in ``left``, ``b`` in ``right``, ``a < b``, in chunks.

    Parameters
    ----------
    own, near : numpy.ndarray
        Bit sets from :func:`occupancy_bits`.
    left, right : numpy.ndarray
        int64 sorted row positions of the two sides (the same array on a tile of one group).
    is_new : numpy.ndarray of bool, optional
        Keep only pairs with at least one new sequence (incremental runs).
    chunk : int
        About this many pairs tested per chunk.

    Yields
    ------
    numpy.ndarray
        ``(k, 2)`` int64 row positions of sequences in equal or adjacent cells, sorted.
    """
    only_new = is_new is not None
    flags = np.zeros(own.shape[0], dtype=np.bool_) if is_new is None else np.asarray(is_new, dtype=np.bool_)
    left = np.ascontiguousarray(left, dtype=np.int64)
    right = np.ascontiguousarray(right, dtype=np.int64)
    step = max(1, chunk // max(1, len(right)))
    for lo in range(0, len(left), step):
        found = _side_pairs(own, near, flags, left, right, lo, min(len(left), lo + step), only_new)
        if len(found):
            yield found


def tile_candidates(batches, groups: int, only_new: bool, chunk: int = CHUNK_PAIRS):
    """The candidate pairs of one tile task's rows.

    Parameters
    ----------
    batches : iterable of pandas.DataFrame
        The task's rows of :func:`jobs.pipeline.tiles.tile_sequences` over
        :data:`SEQUENCE_CELLS` rows (``seq_id``, ``cells``, ``grp``, ``tile``, and ``is_new``
        when ``only_new``), in batches (pandas frames of the Arrow batches the task receives).
    groups : int
        Sequence groups g per side.
    only_new : bool
        Keep only pairs with at least one new sequence.
    chunk : int
        About this many pairs per chunk.

    Returns
    -------
    tuple
        ``(rows, chunks)``: the rows sorted by ``seq_id`` (empty when the task has none) and an
        iterator over ``(k, 2)`` arrays of row positions, each pair of the tile with a cell of one
        next to a cell of the other once.
    """
    parts = [b for b in batches if len(b)]
    if not parts:
        return pd.DataFrame(), iter(())
    rows, left, right = tile_sides(pd.concat(parts, ignore_index=True), groups)
    if rows.empty or (only_new and not rows.is_new.any()):
        return rows, iter(())
    own, near = occupancy_bits(list(rows.cells))
    is_new = rows.is_new.to_numpy(dtype=bool) if only_new else None
    return rows, side_pairs(own, near, left, right, is_new, chunk)


def with_new_flags(cells_df, new_ids):
    """The :data:`SEQUENCE_CELLS` rows with ``is_new`` (a broadcast join with the new ids)."""
    from pyspark.sql import functions as F

    spark = cells_df.sparkSession
    new = local_frame(spark, [(s,) for s in sorted(set(new_ids))], "seq_id string").withColumn("is_new", F.lit(True))
    return cells_df.join(F.broadcast(new), "seq_id", "left").fillna(False, subset=["is_new"])


def grid_candidate_pairs(spark, blocks_df, eps: float, delta: float, projection: np.ndarray, new_ids=None, *,
                         partitions: int = 8):
    """Candidate sequence pairs: those with block references in equal or adjacent grid cells.

    Every pair with two block references within ``eps + 2 delta`` is among them (projections
    never increase distances), so no pair that can hold an l-connection is lost. The job tests
    the candidates where the tiles enumerate them; this gives them as a table (for inspection
    and tests).

    Parameters
    ----------
    spark : pyspark.sql.SparkSession
    blocks_df : pyspark.sql.DataFrame
        Rows of the ``blocks`` schema (one delta).
    eps, delta : float
        Join parameters.
    projection : numpy.ndarray
        ``(k, d)`` orthonormal rows from :func:`fit_block_projection`.
    new_ids : collection of str, optional
        Only pairs involving at least one of these sequences (incremental runs).
    partitions : int
        About this many tile tasks.

    Returns
    -------
    pyspark.sql.DataFrame
        ``(seq_a, seq_b)`` with ``seq_a < seq_b``, each candidate pair once.
    """
    cells = sequence_cells(blocks_df, eps, delta, projection)
    only_new = new_ids is not None
    if only_new:
        cells = with_new_flags(cells, new_ids)
    groups = tile_groups(partitions)

    def pairs_of_tile(batches: Iterator[pd.DataFrame]) -> Iterator[pd.DataFrame]:
        rows, chunks = tile_candidates(batches, groups, only_new)
        if rows.empty:
            return
        ids = rows.seq_id.to_numpy(dtype=object)
        for found in chunks:
            yield pd.DataFrame({"seq_a": ids[found[:, 0]], "seq_b": ids[found[:, 1]]})

    return tile_sequences(cells, groups).mapInPandas(pairs_of_tile, CANDIDATES)


def count_grid_candidates(cells_df, groups: int, only_new: bool = False):
    """Candidate pairs per tile, counted where they are enumerated (the planning stage alone).

    Parameters
    ----------
    cells_df : pyspark.sql.DataFrame
        :data:`SEQUENCE_CELLS` rows (with ``is_new`` when ``only_new``).
    groups : int
        Sequence groups g per side.
    only_new : bool
        Count only pairs with at least one new sequence.

    Returns
    -------
    pyspark.sql.DataFrame
        ``tile int, sequences long, pairs long``: one row per tile task.
    """

    def count_tile(batches: Iterator[pd.DataFrame]) -> Iterator[pd.DataFrame]:
        rows, chunks = tile_candidates(batches, groups, only_new)
        if rows.empty:
            return
        yield pd.DataFrame({"tile": [int(rows.tile.iloc[0])], "sequences": [len(rows)],
                            "pairs": [sum(len(found) for found in chunks)]})

    return tile_sequences(cells_df, groups).mapInPandas(count_tile, "tile int, sequences long, pairs long")
