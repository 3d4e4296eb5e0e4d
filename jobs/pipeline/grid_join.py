"""Stage 3: grid-bucketed spatial self-join of block references -> candidate sequence pairs.

References are projected onto k orthonormal axes (the leading principal axes of a sample of the
references); projections never increase distances, so two references within ``t = eps + 2 delta``
fall in the same or adjacent cells of side ``t``. Each sequence occupies a few cells; two
sequences are a candidate pair when one occupies a cell equal or adjacent to a cell of the other.
The join works on cell *occupancy*, not on block pairs: each sequence becomes two bit sets over
the occupied cells (its cells, and their neighbourhood), and tasks test their share of the
sequence pairs with a compiled AND of bit sets. It emits each candidate pair once, never a block
pair; the exact block tests and the block-level filter run per pair in the join stage.
"""
from __future__ import annotations

from collections.abc import Iterator

import numba
import numpy as np
import pandas as pd

from wtsj_core.grid import PROJECTION_SAMPLE, cell_keys, cell_side, fit_projection, neighbour_cell_pairs

CANDIDATES = "seq_a string, seq_b string"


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


def sequence_cells(blocks_df, eps: float, delta: float, projection: np.ndarray) -> pd.DataFrame:
    """The grid cells each sequence's block references occupy (a map, then a distinct).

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
    pandas.DataFrame
        ``seq_id``, ``cell`` (comma-joined integer cell coordinates), one row per occupied cell.
    """
    side = cell_side(eps, delta)

    def with_cells(batches: Iterator[pd.DataFrame]) -> Iterator[pd.DataFrame]:
        for b in batches:
            if len(b):
                keys = cell_keys(np.stack(b["ref"].to_numpy()), projection, side)
                yield pd.DataFrame({"seq_id": b["seq_id"].to_numpy(), "cell": [_key(k) for k in keys]})

    cells = blocks_df.select("seq_id", "ref").mapInPandas(with_cells, "seq_id string, cell string").distinct()
    return cells.toPandas()


def _key(cell) -> str:
    return ",".join(str(int(c)) for c in cell)


def occupancy_bits(cells: pd.DataFrame) -> tuple[list[str], np.ndarray, np.ndarray]:
    """Bit sets of the occupancy join: each sequence's cells, and the cells next to them.

    Parameters
    ----------
    cells : pandas.DataFrame
        ``seq_id``, ``cell`` rows from :func:`sequence_cells`.

    Returns
    -------
    tuple
        ``(seq_ids, own, near)``: sequence ids sorted; ``own[s]`` and ``near[s]`` are uint64 words
        of bit sets over the occupied cells: the cells of ``seq_ids[s]``, and every occupied cell
        equal or adjacent (Chebyshev distance <= 1) to one of them.
    """
    seq_ids = sorted(set(cells.seq_id))
    names = sorted(set(cells.cell))
    index = {name: k for k, name in enumerate(names)}
    words = max(1, (len(names) + 63) // 64)
    neighbours: list[list[int]] = [[k] for k in range(len(names))]
    coords = [tuple(int(v) for v in name.split(",")) for name in names]
    for a, b in neighbour_cell_pairs(coords):
        ia, ib = index[_key(a)], index[_key(b)]
        if ia != ib:
            neighbours[ia].append(ib)
            neighbours[ib].append(ia)
    position = {seq_id: k for k, seq_id in enumerate(seq_ids)}
    own = np.zeros((len(seq_ids), words), dtype=np.uint64)
    near = np.zeros((len(seq_ids), words), dtype=np.uint64)
    for seq_id, name in zip(cells.seq_id, cells.cell):
        s, c = position[seq_id], index[name]
        own[s, c // 64] |= np.uint64(1) << np.uint64(c % 64)
        for n in neighbours[c]:
            near[s, n // 64] |= np.uint64(1) << np.uint64(n % 64)
    return seq_ids, own, near


@numba.njit(cache=True)
def _candidate(own, near, is_new, only_new, a, b):
    # Sequence b occupies a cell next to one of a's (and one of them is new, if asked).
    if only_new and not (is_new[a] or is_new[b]):
        return False
    for w in range(own.shape[1]):
        if near[a, w] & own[b, w]:
            return True
    return False


@numba.njit(cache=True)
def _pairs_of_rows(own, near, is_new, first, last, only_new):
    # Pairs (a, b), first <= a < last, a < b. Two passes (count, then fill): no growable output.
    n = own.shape[0]
    count = 0
    for a in range(first, last):
        for b in range(a + 1, n):
            count += _candidate(own, near, is_new, only_new, a, b)
    out = np.empty((count, 2), dtype=np.int64)
    k = 0
    for a in range(first, last):
        for b in range(a + 1, n):
            if _candidate(own, near, is_new, only_new, a, b):
                out[k, 0] = a
                out[k, 1] = b
                k += 1
    return out


def occupancy_pairs(own: np.ndarray, near: np.ndarray, is_new: np.ndarray | None = None,
                    rows: tuple[int, int] | None = None) -> np.ndarray:
    """Index pairs ``(a, b)``, ``a < b``, of sequences in equal or adjacent cells.

    Parameters
    ----------
    own, near : numpy.ndarray
        Bit sets from :func:`occupancy_bits`.
    is_new : numpy.ndarray of bool, optional
        Keep only pairs with at least one new sequence (incremental runs).
    rows : (int, int), optional
        Only ``a`` in ``[first, last)`` (one task's share).

    Returns
    -------
    numpy.ndarray
        ``(k, 2)`` int64, sorted.
    """
    n = own.shape[0]
    first, last = rows if rows is not None else (0, n)
    flags = np.ones(n, dtype=np.bool_) if is_new is None else np.asarray(is_new, dtype=np.bool_)
    return _pairs_of_rows(own, near, flags, int(first), int(last), is_new is not None)


def row_shares(n: int, parts: int) -> list[tuple[int, int]]:
    """Split rows ``0..n-1`` of the upper triangle into ``parts`` runs of about equal pair counts."""
    work = np.arange(n - 1, -1, -1, dtype=np.float64)  # pairs (a, b > a) of row a
    cumulative = np.concatenate([[0.0], np.cumsum(work)])
    bounds = np.searchsorted(cumulative, np.linspace(0, cumulative[-1], parts + 1), side="left")
    bounds[0], bounds[-1] = 0, n
    bounds = np.unique(bounds)
    return [(int(a), int(b)) for a, b in zip(bounds[:-1], bounds[1:]) if b > a]


def grid_candidate_pairs(spark, blocks_df, eps: float, delta: float, projection: np.ndarray, new_ids=None, *,
                         partitions: int = 8):
    """Candidate sequence pairs: those with block references in equal or adjacent grid cells.

    Every pair with two block references within ``eps + 2 delta`` is among them (projections
    never increase distances), so no pair that can hold an l-connection is lost.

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
        Tasks that test the pairs.

    Returns
    -------
    pyspark.sql.DataFrame
        ``(seq_a, seq_b)`` with ``seq_a < seq_b``, each candidate pair once.
    """
    cells = sequence_cells(blocks_df, eps, delta, projection)
    if cells.empty:
        return spark.createDataFrame([], CANDIDATES)
    seq_ids, own, near = occupancy_bits(cells)
    is_new = None if new_ids is None else np.isin(np.array(seq_ids, dtype=object), sorted(set(new_ids)))
    ids = np.array(seq_ids, dtype=object)
    shares = row_shares(len(seq_ids), max(1, partitions))

    def pairs_of_shares(batches: Iterator[pd.DataFrame]) -> Iterator[pd.DataFrame]:
        for batch in batches:
            for first, last in zip(batch["first"], batch["last"]):
                found = occupancy_pairs(own, near, is_new, (first, last))
                yield pd.DataFrame({"seq_a": ids[found[:, 0]], "seq_b": ids[found[:, 1]]})

    return share_tasks(spark, shares).mapInPandas(pairs_of_shares, CANDIDATES)


def share_tasks(spark, shares: list[tuple[int, int]]):
    """One partition per share of rows, so each task tests one share's pairs.

    Parameters
    ----------
    spark : pyspark.sql.SparkSession
    shares : list of (int, int)
        From :func:`row_shares`.

    Returns
    -------
    pyspark.sql.DataFrame
        ``first``, ``last``: one row in each of ``len(shares)`` partitions (a repartition of a
        small frame would deal them out round-robin from its input partitions, unevenly).
    """
    rdd = spark.sparkContext.parallelize([(int(a), int(b)) for a, b in shares], max(1, len(shares)))
    return spark.createDataFrame(rdd, "first int, last int")
