"""Stage 4: the block-level filter and the block-wise l-epsilon-join of each candidate pair, in a pandas UDF.

Pairs are grouped into tiles of sequence groups (``hash(seq_a) mod g``, ``hash(seq_b) mod g``), one
task per tile (:func:`tile_pairs`), so each task needs the features of two groups only; it reads
them from the ``sequences`` Delta table once (through delta-rs, the table's current files only,
see :func:`jobs.results.read_arrow`), checks and summarizes each once, and keeps them for all its
pairs. All its pairs first meet the block-level pre-test in one compiled call
(:meth:`wtsj_core.blockwise.BlockBank.may_connect`, on block references alone); the pairs that
pass are joined by the unchecked engine :func:`wtsj_core.join_trusted`, from their block matrix and
regions (:func:`wtsj_core.blockwise.block_candidates`). One result row per pair that
passed says whether the frame-level filter left anything to refine and holds its connections.
"""
from __future__ import annotations

import math
from collections.abc import Iterator

import numpy as np
import pandas as pd

from wtsj_core import score_and_time_scale

PAIR_RESULTS = ("seq_a string, ver_a int, seq_b string, ver_b int, pair_row boolean, refined boolean, "
                "a_start int, a_end int, b_start int, b_end int, score int, time_scale double, family int, "
                "representative boolean")
_CONNECTION_COLUMNS = ("a_start", "a_end", "b_start", "b_end", "score", "time_scale", "family", "representative")


def _features_of(out: str, seq_ids, versions: dict, runs) -> dict[str, np.ndarray]:
    from jobs.results import read_features

    wanted = set(seq_ids)
    features = read_features(out, wanted, versions=versions, runs=runs)
    missing = wanted - set(features)
    if missing:
        raise RuntimeError(f"sequences missing from {out}/sequences: {sorted(missing)[:5]}")
    return features


def tile_groups(partitions: int) -> int:
    """Sequence groups g per side of the tiling: about ``partitions`` tiles (g * g)."""
    return max(1, math.isqrt(max(1, partitions)))


def pair_tile(groups: int):
    """The tile of a pair as a column: ``(hash(seq_a) mod g) * g + hash(seq_b) mod g``."""
    from pyspark.sql import functions as F

    return F.pmod(F.hash("seq_a"), F.lit(groups)) * groups + F.pmod(F.hash("seq_b"), F.lit(groups))


def _partition_keys(spark, n: int) -> list[int]:
    """For each partition t < n, a long key that ``repartition(n, key)`` sends to partition t."""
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


def tile_pairs(pairs_df, groups: int):
    """Spread pairs over ``g * g`` partitions, partition ``t`` holding exactly the pairs of tile ``t``.

    Repartitioning by the tile id itself would hash it once more, so several tiles could share a
    task while others stay empty; each tile is instead given a key that Spark's hash sends to the
    tile's own partition.

    Parameters
    ----------
    pairs_df : pyspark.sql.DataFrame
        ``(seq_a, seq_b, ...)`` pairs.
    groups : int
        Sequence groups g per side (:func:`tile_groups`).

    Returns
    -------
    pyspark.sql.DataFrame
        ``(seq_a, seq_b)`` in ``g * g`` partitions, one tile each.
    """
    from pyspark.sql import functions as F

    tiles = groups * groups
    keys = F.array(*[F.lit(k) for k in _partition_keys(pairs_df.sparkSession, tiles)])
    key = F.element_at(keys, pair_tile(groups) + 1).cast("long")
    return pairs_df.select("seq_a", "seq_b").repartition(tiles, key)


def join_candidate_pairs(pairs_df, out: str, eps: float, l: int, delta: float, method: str,
                         partitions: int, versions: dict, runs):
    """Pre-test and join every candidate pair; one result row per pair that passed the pre-test.

    Parameters
    ----------
    pairs_df : pyspark.sql.DataFrame
        ``(seq_a, seq_b, ...)`` candidate pairs.
    out : str
        Results folder holding the ``sequences`` Delta table.
    eps, l, delta, method
        Join parameters.
    partitions : int
        About this many tasks: ``g * g`` tiles of sequence groups, ``g = isqrt(partitions)``.
    versions : dict
        ``seq_id -> version`` of every sequence a pair may name (recorded as ``ver_a``/``ver_b``).
    runs : collection of str
        Runs whose ``sequences`` rows count (the done runs and this one).

    Returns
    -------
    pyspark.sql.DataFrame
        :data:`PAIR_RESULTS` rows: one per maximal l-connection, and one with null connection
        columns per pair that passed and found none; ``pair_row`` is True on one row of each pair
        that passed, ``refined`` when the frame-level filter kept a region (the pair was refined).
    """
    from wtsj_core import join_trusted, summarize
    from wtsj_core.blockwise import BlockBank, block_candidates
    from wtsj_core.validation import check_sequence

    versions = {str(k): int(v) for k, v in versions.items()}
    runs = sorted(runs)
    groups = tile_groups(partitions)

    def join_batches(batches: Iterator[pd.DataFrame]) -> Iterator[pd.DataFrame]:
        pairs = [b for b in batches if len(b)]
        if not pairs:
            return
        pairs = pd.concat(pairs, ignore_index=True)
        features = _features_of(out, set(pairs.seq_a) | set(pairs.seq_b), versions, runs)
        prepared = {}

        def prepare(seq_id):
            # Checked once per task: float64 frames and their summary, shared by all its pairs.
            if seq_id not in prepared:
                checked = check_sequence(features[seq_id], seq_id)
                prepared[seq_id] = (checked, summarize(checked, delta))
            return prepared[seq_id]

        results = _PairResults()
        names = sorted(set(pairs.seq_a) | set(pairs.seq_b))
        index = {name: k for k, name in enumerate(names)}
        bank = BlockBank([prepare(name)[1] for name in names])
        passed = bank.may_connect(pairs.seq_a.map(index).to_numpy(), pairs.seq_b.map(index).to_numpy(), eps, l)
        for a, b in zip(pairs.seq_a[passed], pairs.seq_b[passed]):
            (P, sP), (Q, sQ) = prepare(a), prepare(b)
            blocks = block_candidates(sP, sQ, eps, l)  # the block matrix again, for the pairs that passed
            found, stats = join_trusted(P, Q, sP, sQ, eps, l, method=method, blocks=blocks)
            results.add(a, versions[a], b, versions[b], stats.regions > 0, P, Q, found, eps)
        if results.pairs:
            yield results.frame()

    return tile_pairs(pairs_df, groups).mapInPandas(join_batches, PAIR_RESULTS)


class _PairResults:
    """The PAIR_RESULTS rows of one task, kept as column arrays until the task ends."""

    def __init__(self):
        self.pairs = 0
        self._keys: list[tuple] = []  # (seq_a, ver_a, seq_b, ver_b, refined, rows of the pair)
        self._rows: list[np.ndarray] = []
        self._extra: list[np.ndarray] = []  # score, family, representative as int64 columns
        self._scales: list[np.ndarray] = []

    def add(self, a, ver_a, b, ver_b, refined: bool, P, Q, rows: np.ndarray, eps: float) -> None:
        """Add one pair that passed the pre-test, with its maximal connections (possibly none)."""
        self.pairs += 1
        if len(rows):
            families, representative = pair_families(P, Q, rows, eps)
            score, time_scale = score_and_time_scale(rows[:, 0], rows[:, 1], rows[:, 2], rows[:, 3])
            self._rows.append(rows)
            self._extra.append(np.stack([score, families, representative], axis=1).astype(np.int64))
            self._scales.append(np.asarray(time_scale, dtype=np.float64))
        self._keys.append((a, ver_a, b, ver_b, refined, max(1, len(rows)), len(rows) > 0))

    def frame(self) -> pd.DataFrame:
        """All rows added so far, one per connection and one per pair without any."""
        keys = self._keys
        counts = np.array([k[5] for k in keys], dtype=np.int64)
        found = np.repeat(np.array([k[6] for k in keys], dtype=bool), counts)
        pair_row = np.zeros(int(counts.sum()), dtype=bool)
        pair_row[np.cumsum(counts) - counts] = True
        rows = np.zeros((len(found), 4), dtype=np.int64)
        extra = np.zeros((len(found), 3), dtype=np.int64)
        scales = np.zeros(len(found))
        if self._rows:
            rows[found] = np.concatenate(self._rows)
            extra[found] = np.concatenate(self._extra)
            scales[found] = np.concatenate(self._scales)
        missing = ~found

        def nullable(values, dtype):
            return pd.arrays.IntegerArray(values.astype(dtype), missing) if dtype != bool else \
                pd.arrays.BooleanArray(values.astype(bool), missing)

        return pd.DataFrame({
            "seq_a": np.repeat(np.array([k[0] for k in keys], dtype=object), counts),
            "ver_a": np.repeat(np.array([k[1] for k in keys], dtype=np.int32), counts),
            "seq_b": np.repeat(np.array([k[2] for k in keys], dtype=object), counts),
            "ver_b": np.repeat(np.array([k[3] for k in keys], dtype=np.int32), counts),
            "pair_row": pair_row,
            "refined": np.repeat(np.array([k[4] for k in keys], dtype=bool), counts),
            **{name: nullable(rows[:, c], np.int32) for c, name in enumerate(_CONNECTION_COLUMNS[:4])},
            "score": nullable(extra[:, 0], np.int32),
            "time_scale": pd.arrays.FloatingArray(scales, missing),
            "family": nullable(extra[:, 1], np.int32),
            "representative": nullable(extra[:, 2], bool),
        })


def pair_families(P, Q, rows: np.ndarray, eps: float) -> tuple[np.ndarray, np.ndarray]:
    """Transition families of one pair's connections and each family's representative.

    Parameters
    ----------
    P, Q : numpy.ndarray
        The pair's checked frames (rows = P).
    rows : numpy.ndarray
        ``(k, 4)`` its maximal connections.
    eps : float
        The matching threshold.

    Returns
    -------
    tuple of numpy.ndarray
        ``(family, representative)`` as :func:`wtsj_core.connection_families` and
        :func:`wtsj_core.family_representatives` give them. The best path (its mean frame
        distance breaks ties) is computed only for the connections tied for the longest in
        their family, so it costs nothing where a family has one longest member.
    """
    from wtsj_core import best_path, connection_families, family_representatives

    families = connection_families(rows)
    p_len, q_len = rows[:, 1] - rows[:, 0] + 1, rows[:, 3] - rows[:, 2] + 1
    key = np.stack([np.minimum(p_len, q_len), p_len + q_len], axis=1)
    mean_costs = np.zeros(len(rows))
    for family in np.unique(families):
        members = np.flatnonzero(families == family)
        longest = key[members[np.lexsort((-key[members, 1], -key[members, 0]))[0]]]  # score, then frames
        top = [k for k in members if (key[k] == longest).all()]
        if len(top) > 1:
            for k in top:
                path, cost = best_path(P, Q, rows[k], eps)
                mean_costs[k] = cost / len(path)
    return families, family_representatives(rows, families, mean_costs)


def connection_rows(pair_results_df, eps: float, l: int, delta: float, run_id: str):
    """The ``connections`` rows of the pair results: one per maximal l-connection found.

    Parameters
    ----------
    pair_results_df : pyspark.sql.DataFrame
        :data:`PAIR_RESULTS` rows from :func:`join_candidate_pairs`.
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
