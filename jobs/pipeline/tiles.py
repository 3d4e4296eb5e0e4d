"""Tiles of the all-pairs square: one task per pair of sequence groups, nothing gathered on the driver.

Each sequence falls in group ``pmod(hash(seq_id), g)``. The pair ``(a, b)``, ``a < b``, belongs to
tile ``group(a) * g + group(b)``, so every pair lies in exactly one of the ``g * g`` tiles. A tile
task receives the rows of its two groups (:func:`tile_sequences` sends each sequence to the
``2 g - 1`` tiles it takes part in) and enumerates its pairs itself (:func:`tile_sides`), so no
list of pairs ever exists outside the task that tests them.
"""
from __future__ import annotations

import math

import numpy as np
import pandas as pd

# Sequences per group at most: a tile task holds two groups' features.
MAX_GROUP_SEQUENCES = 2000
# Sequences per group at least, where parallelism asks for more groups: a tile task costs a
# feature read and a worker round trip before its first pair.
MIN_GROUP_SEQUENCES = 8


def tile_groups(partitions: int, sequences: int = 0, max_group: int = MAX_GROUP_SEQUENCES,
                min_group: int = MIN_GROUP_SEQUENCES) -> int:
    """Sequence groups g per side of the tiling.

    Parameters
    ----------
    partitions : int
        About this many tiles (``g * g``) for parallelism.
    sequences : int
        Sequences in the library; groups hold at most ``max_group`` of them on average.
    max_group : int
        Largest average group.
    min_group : int
        Smallest average group worth a task of its own, where ``partitions`` asks for more
        groups than that (a small library gets fewer, fuller tiles). 0 leaves it out.

    Returns
    -------
    int
        ``max(min(isqrt(partitions), ceil(sequences / min_group)), ceil(sequences / max_group))``,
        at least 1.
    """
    wanted = math.isqrt(max(1, partitions))
    if min_group > 0 and sequences > 0:
        wanted = min(wanted, -(-int(sequences) // int(min_group)))
    return max(1, wanted, -(-int(sequences) // max(1, int(max_group))))


def tiles_for_share(partitions: int, share: float, cores: int) -> int:
    """About how many tiles a run wants when it joins only ``share`` of all pairs.

    An incremental run joins the new sequences against the library: a small share of the pairs,
    yet every tile holding a new sequence reads and prepares both of its groups before its first
    pair. Fewer, larger tiles then cost less, as long as each core still gets two.

    Parameters
    ----------
    partitions : int
        Tiles wanted for a run that joins every pair.
    share : float
        Share of all pairs this run joins, in ``[0, 1]``.
    cores : int
        Tasks that run at once.

    Returns
    -------
    int
        ``max(ceil(partitions * share), 2 * cores)``, never more than ``partitions``.
    """
    wanted = max(math.ceil(partitions * min(1.0, max(0.0, share))), 2 * max(1, cores))
    return max(1, min(partitions, wanted))


def sequence_group(groups: int):
    """The group of a row's ``seq_id`` as a column: ``pmod(hash(seq_id), g)``."""
    from pyspark.sql import functions as F

    return F.pmod(F.hash("seq_id"), F.lit(groups))


def partition_keys(spark, n: int) -> list[int]:
    """For each partition t < n, a long key that ``repartition(n, key)`` sends to partition t.

    Parameters
    ----------
    spark : pyspark.sql.SparkSession
    n : int
        Partitions.

    Returns
    -------
    list of int
        ``keys[t]`` hashes to partition t.
    """
    from pyspark.sql import functions as F

    # Spark's hash partitioning sends a row to pmod(hash(key), n), hash being F.hash (Murmur3,
    # seed 42); ask Spark for the hash of the first few thousand longs rather than copy it.
    keys: dict[int, int] = {}
    start, stop = 0, 64 * n
    while len(keys) < n:
        for r in spark.range(start, stop).select("id", F.pmod(F.hash("id"), F.lit(n)).alias("p")).collect():
            keys.setdefault(r.p, r.id)
        start, stop = stop, 2 * stop
    return [keys[t] for t in range(n)]


def tile_sequences(seq_df, groups: int):
    """Send each sequence row to every tile it takes part in, partition ``t`` holding tile ``t``.

    Repartitioning by the tile id itself would hash it once more, so several tiles could share a
    task while others stay empty; each tile is instead given a key that Spark's hash sends to the
    tile's own partition.

    Parameters
    ----------
    seq_df : pyspark.sql.DataFrame
        One row per sequence, with a ``seq_id`` column.
    groups : int
        Sequence groups g per side (:func:`tile_groups`).

    Returns
    -------
    pyspark.sql.DataFrame
        The rows with ``grp`` (the sequence's group) and ``tile`` added, in ``g * g`` partitions:
        a sequence of group r is in tiles ``r * g + c`` and ``c * g + r`` for every c.
    """
    from pyspark.sql import functions as F

    g = int(groups)
    grp = sequence_group(g)
    others = F.sequence(F.lit(0), F.lit(g - 1))
    tiles = F.array_distinct(F.concat(F.transform(others, lambda c: (grp * g + c).cast("int")),
                                      F.transform(others, lambda c: (c * g + grp).cast("int"))))
    keys = F.array(*[F.lit(k) for k in partition_keys(seq_df.sparkSession, g * g)])
    exploded = seq_df.withColumn("grp", grp.cast("int")).withColumn("tile", F.explode(tiles))
    return exploded.repartition(g * g, F.element_at(keys, F.col("tile") + 1).cast("long"))


def tile_sides(rows: pd.DataFrame, groups: int) -> tuple[pd.DataFrame, np.ndarray, np.ndarray]:
    """The rows of one tile task, sorted by ``seq_id``, and which of them are on each side.

    Parameters
    ----------
    rows : pandas.DataFrame
        Rows of :func:`tile_sequences` from one partition (one tile).
    groups : int
        Sequence groups g per side.

    Returns
    -------
    tuple
        ``(rows, left, right)``: the rows sorted by ``seq_id`` with a fresh index; ``left`` and
        ``right`` are the int64 positions of the rows of the tile's first and second group. The
        tile's pairs are ``(left[x], right[y])`` with ``left[x] < right[y]``.
    """
    rows = rows.sort_values("seq_id", kind="stable").reset_index(drop=True)
    if rows.empty:
        return rows, np.empty(0, np.int64), np.empty(0, np.int64)
    tiles = rows.tile.unique()
    if len(tiles) != 1:
        raise RuntimeError(f"a tile task received rows of tiles {sorted(tiles)[:4]}")
    first, second = divmod(int(tiles[0]), groups)
    grp = rows.grp.to_numpy()
    return rows, np.flatnonzero(grp == first).astype(np.int64), np.flatnonzero(grp == second).astype(np.int64)
