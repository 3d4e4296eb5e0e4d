"""Stage 3: grid-bucketed spatial self-join of block references -> matching block pairs.

References are projected onto k orthonormal axes (the leading principal axes of a sample of the
references); projections never increase distances, so two references within ``t = eps + 2 delta``
fall in the same or adjacent cells of side ``t``. Cells meet their 3^k neighbours through an
equi-join on cell keys; inside each pair of neighbouring cells the exact 30-dim test keeps the
block pairs within ``t`` (the same exact test the core's block-wise join uses).
"""
from __future__ import annotations

from collections.abc import Iterator

import numpy as np
import pandas as pd

from wtsj_core.blockwise import block_threshold
from wtsj_core.grid import PROJECTION_SAMPLE, cell_keys, cell_side, fit_projection, neighbour_cell_pairs
from wtsj_core.matching import matching_matrix_trusted

from .caching import CacheScope
from .schemas import BLOCK_PAIRS

_CHUNK = 4096  # rows of one cell pair's exact test per matrix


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
    picked = blocks_df.where(F.pmod(F.xxhash64("seq_id", "block_idx", F.lit(seed)), F.lit(stride)) == 0)
    refs = [r.ref for r in picked.select("ref").limit(PROJECTION_SAMPLE).collect()]
    if not refs:
        refs = [r.ref for r in blocks_df.select("ref").limit(PROJECTION_SAMPLE).collect()]
    return fit_projection(np.asarray(refs, dtype=np.float64), dims, seed)


def _key(cell) -> str:
    return ",".join(str(int(c)) for c in cell)


def grid_block_pairs(spark, blocks_df, eps: float, delta: float, projection: np.ndarray, new_ids=None, *,
                     cache: CacheScope):
    """All pairs of blocks of different sequences whose references are within ``eps + 2 delta``.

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
        Only pairs involving at least one of these sequences are produced (incremental runs).
    cache : CacheScope
        Holds the blocks with their cells (read twice) until the caller's scope closes.

    Returns
    -------
    pyspark.sql.DataFrame
        ``block_pairs`` rows oriented ``seq_a < seq_b``, each matching block pair exactly once.
    """
    from pyspark.sql import functions as F

    threshold = block_threshold(eps, delta, delta)
    side = cell_side(eps, delta)
    new = None if new_ids is None else sorted(set(new_ids))

    def with_cells(batches: Iterator[pd.DataFrame]) -> Iterator[pd.DataFrame]:
        for b in batches:
            if len(b) == 0:
                continue
            keys = cell_keys(np.stack(b["ref"].to_numpy()), projection, side)
            b = b.assign(len=(b["end"] - b["start"] + 1).astype(np.int32), cell=[_key(k) for k in keys])
            yield b[["seq_id", "block_idx", "len", "ref", "cell"]]

    celled = cache.persist(blocks_df.mapInPandas(
        with_cells, "seq_id string, block_idx int, len int, ref array<float>, cell string"
    ))
    cells = [tuple(int(v) for v in r.cell.split(",")) for r in celled.select("cell").distinct().collect()]
    pair_rows = [(i, _key(a), _key(b)) for i, (a, b) in enumerate(neighbour_cell_pairs(cells))]
    if not pair_rows:
        return spark.createDataFrame([], BLOCK_PAIRS)
    cell_pairs = spark.createDataFrame(pair_rows, "pair_id long, cell_a string, cell_b string")
    side_a = celled.join(F.broadcast(cell_pairs), celled.cell == cell_pairs.cell_a).withColumn("side", F.lit(0))
    side_b = (
        celled.join(F.broadcast(cell_pairs.where("cell_a != cell_b")), celled.cell == cell_pairs.cell_b)
        .withColumn("side", F.lit(1))
    )
    cols = ["pair_id", "side", "seq_id", "block_idx", "len", "ref"]
    both = side_a.select(*cols).unionByName(side_b.select(*cols))

    def exact_pairs(group: pd.DataFrame) -> pd.DataFrame:
        return _exact_pairs(group, threshold, eps, new)

    result = both.groupBy("pair_id").applyInPandas(exact_pairs, BLOCK_PAIRS)
    return result


def _exact_pairs(group: pd.DataFrame, threshold: float, eps: float, new) -> pd.DataFrame:
    a = group[group.side == 0]
    b = group[group.side == 1]
    same_cell = len(b) == 0
    if same_cell:
        b = a
    seq_x, seq_y = a.seq_id.to_numpy(), b.seq_id.to_numpy()
    refs_x = np.stack(a.ref.to_numpy()).astype(np.float64)
    refs_y = np.stack(b.ref.to_numpy()).astype(np.float64)
    new_x = np.isin(seq_x, new) if new is not None else np.ones(len(a), bool)
    new_y = np.isin(seq_y, new) if new is not None else np.ones(len(b), bool)
    found = []
    for start in range(0, len(a), _CHUNK):
        M = matching_matrix_trusted(refs_x[start : start + _CHUNK], refs_y, threshold)
        xi, yi = np.nonzero(M)
        xi += start
        keep = seq_x[xi] != seq_y[yi]
        keep &= new_x[xi] | new_y[yi]
        if same_cell:
            keep &= seq_x[xi] < seq_y[yi]
        found.append((xi[keep], yi[keep]))
    xi = np.concatenate([f[0] for f in found]) if found else np.zeros(0, int)
    yi = np.concatenate([f[1] for f in found]) if found else np.zeros(0, int)
    swap = seq_x[xi] > seq_y[yi]
    bx, lx = a.block_idx.to_numpy()[xi], a.len.to_numpy()[xi]
    by, ly = b.block_idx.to_numpy()[yi], b.len.to_numpy()[yi]
    return pd.DataFrame({
        "seq_a": np.where(swap, seq_y[yi], seq_x[xi]), "blk_a": np.where(swap, by, bx).astype(np.int32),
        "len_a": np.where(swap, ly, lx).astype(np.int32), "seq_b": np.where(swap, seq_x[xi], seq_y[yi]),
        "blk_b": np.where(swap, bx, by).astype(np.int32), "len_b": np.where(swap, lx, ly).astype(np.int32),
    })
