"""Tiles of the all-pairs square: one task per pair of sequence groups, nothing gathered on the driver.

Each sequence falls in group ``crc32(seq_id) mod g`` (:func:`group_of`, the standard CRC-32 of
the id's UTF-8 bytes, which the driver computes as Spark does). The pair ``(a, b)``, ``a < b``,
belongs to tile ``group(a) * g + group(b)``, so every pair lies in exactly one of the ``g * g``
tiles. A tile task receives the rows of its two groups (:func:`tile_sequences` sends each sequence
to the ``2 g - 1`` tiles it takes part in) and enumerates its pairs itself (:func:`tile_sides`), so
no list of pairs ever exists outside the task that tests them.

Spark starts a stage's tasks in partition order, and a stage ends with its longest last task. The
tiles can therefore go to the partitions in the order of their estimated cost, largest first
(:func:`tile_order`), so the short tiles fill the end of the stage.
"""
from __future__ import annotations

import math
import zlib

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
    """The group of a row's ``seq_id`` as a column: ``pmod(crc32(seq_id), g)``, as :func:`group_of`."""
    from pyspark.sql import functions as F

    return F.pmod(F.crc32(F.col("seq_id").cast("binary")), F.lit(groups))


def group_of(seq_id: str, groups: int) -> int:
    """The group :func:`sequence_group` gives ``seq_id``, computed without Spark.

    Parameters
    ----------
    seq_id : str
        A sequence id.
    groups : int
        Sequence groups g per side.

    Returns
    -------
    int
        ``crc32(utf-8 bytes of seq_id) mod g``.
    """
    return zlib.crc32(seq_id.encode("utf-8")) % int(groups)


def tile_order(frames: dict, groups: int, new_ids=None) -> list[int]:
    """The tiles by estimated cost, largest first: the order their tasks should start in.

    A pair's join costs about the product of its two lengths, so a tile's cost is estimated as
    the sum of that product over the tile's pairs (those with a new sequence, for an incremental
    run). Over the ids in sorted order, a running sum of frames per group gives each sequence's
    products with the sequences before it, tile by tile: ``n * g`` work, no pair enumerated.

    Parameters
    ----------
    frames : dict
        ``seq_id -> frames`` of every current sequence.
    groups : int
        Sequence groups g per side.
    new_ids : collection of str, optional
        The new sequences of an incremental run (only pairs with one of them are joined).

    Returns
    -------
    list of int
        Every tile ``0 .. g * g - 1`` once, by estimated cost descending, ties by tile id.
    """
    g = int(groups)
    ids = sorted(frames)
    grp = np.array([group_of(seq_id, g) for seq_id in ids], dtype=np.int64)
    n = np.array([float(frames[seq_id]) for seq_id in ids])
    cost = _tile_products(grp, n, g)
    if new_ids is not None:
        new = set(new_ids)
        old = np.array([seq_id not in new for seq_id in ids], dtype=bool)
        cost -= _tile_products(grp[old], n[old], g)  # the pairs of two old sequences are not joined
    flat = cost.ravel()
    return sorted(range(g * g), key=lambda t: (-flat[t], t))


def _tile_products(grp: np.ndarray, n: np.ndarray, g: int) -> np.ndarray:
    # cost[r, c]: the sum of n[a] * n[b] over a < b (positions in id order), grp[a] = r, grp[b] = c.
    weights = np.zeros((len(n), g))
    weights[np.arange(len(n)), grp] = n
    before = np.cumsum(weights, axis=0) - weights  # per group, the frames of the ids before each one
    cost = np.zeros((g, g))
    np.add.at(cost.T, grp, before * n[:, None])
    return cost


_MASK32 = 0xFFFFFFFF


def _rotl32(x: int, r: int) -> int:
    return ((x << r) | (x >> (32 - r))) & _MASK32


def _mix_k1(k1: int) -> int:
    k1 = (k1 * 0xCC9E2D51) & _MASK32
    return (_rotl32(k1, 15) * 0x1B873593) & _MASK32


def _mix_h1(h1: int, k1: int) -> int:
    return (_rotl32(h1 ^ k1, 13) * 5 + 0xE6546B64) & _MASK32


def spark_hash_long(value: int, seed: int = 42) -> int:
    """Spark's hash of a long (``F.hash`` of a ``LongType`` value, and hash partitioning's).

    Murmur3 x86 32-bit over the value's two 32-bit halves, low half first, as Spark's
    ``Murmur3_x86_32.hashLong`` computes it.

    Parameters
    ----------
    value : int
        A 64-bit signed integer.
    seed : int
        Spark's seed for ``hash`` and for partitioning is 42.

    Returns
    -------
    int
        The signed 32-bit hash.
    """
    bits = value & 0xFFFFFFFFFFFFFFFF
    h1 = _mix_h1(seed & _MASK32, _mix_k1(bits & _MASK32))
    h1 = _mix_h1(h1, _mix_k1(bits >> 32)) ^ 8  # fmix, with the input's length in bytes
    h1 ^= h1 >> 16
    h1 = (h1 * 0x85EBCA6B) & _MASK32
    h1 ^= h1 >> 13
    h1 = (h1 * 0xC2B2AE35) & _MASK32
    h1 ^= h1 >> 16
    return h1 - (1 << 32) if h1 >= 1 << 31 else h1


def partition_keys(n: int) -> list[int]:
    """For each partition t < n, a long key that ``repartition(n, key)`` sends to partition t.

    Spark's hash partitioning sends a row to ``pmod(hash(key), n)``, ``hash`` being
    :func:`spark_hash_long` for a long key; the smallest non-negative key of each partition is
    taken.

    Parameters
    ----------
    n : int
        Partitions, ``>= 1``.

    Returns
    -------
    list of int
        ``keys[t]`` hashes to partition t.
    """
    keys: dict[int, int] = {}
    key = 0
    while len(keys) < n:
        keys.setdefault(spark_hash_long(key) % n, key)  # Python's % is Spark's pmod
        key += 1
    return [keys[t] for t in range(n)]


def tile_sequences(seq_df, groups: int, order=None):
    """Send each sequence row to every tile it takes part in, partition ``p`` holding tile ``order[p]``.

    Repartitioning by the tile id itself would hash it once more, so several tiles could share a
    task while others stay empty; each tile is instead given a key that Spark's hash sends to the
    tile's own partition.

    Parameters
    ----------
    seq_df : pyspark.sql.DataFrame
        One row per sequence, with a ``seq_id`` column.
    groups : int
        Sequence groups g per side (:func:`tile_groups`).
    order : sequence of int, optional
        Every tile once, in the order of their partitions (:func:`tile_order`); by default
        partition ``t`` holds tile ``t``.

    Returns
    -------
    pyspark.sql.DataFrame
        The rows with ``grp`` (the sequence's group) and ``tile`` added, in ``g * g`` partitions:
        a sequence of group r is in tiles ``r * g + c`` and ``c * g + r`` for every c.
    """
    from pyspark.sql import functions as F

    g = int(groups)
    order = list(range(g * g)) if order is None else [int(t) for t in order]
    if sorted(order) != list(range(g * g)):
        raise ValueError(f"order must hold every tile 0 .. {g * g - 1} once")
    grp = sequence_group(g)
    others = F.sequence(F.lit(0), F.lit(g - 1))
    tiles = F.array_distinct(F.concat(F.transform(others, lambda c: (grp * g + c).cast("int")),
                                      F.transform(others, lambda c: (c * g + grp).cast("int"))))
    partition_of = {tile: p for p, tile in enumerate(order)}
    by_partition = partition_keys(g * g)
    keys = F.array(*[F.lit(by_partition[partition_of[t]]) for t in range(g * g)])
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
