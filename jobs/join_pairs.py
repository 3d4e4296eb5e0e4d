"""Stage 5: the block-wise l-epsilon-join of each surviving pair, in a pandas UDF.

Pairs are partitioned by ``seq_a``; each task reads the features of the sequences it needs from
the ``sequences`` Delta table once (through delta-rs, the table's current files only, see
:func:`jobs.query.read_arrow`) and keeps them, with their block summaries, for all of its pairs.
"""
from __future__ import annotations

from collections.abc import Iterator

import numpy as np
import pandas as pd

from .schemas import CONNECTIONS


def _features_of(out: str, seq_ids) -> dict[str, np.ndarray]:
    from jobs.query import load_features

    wanted = set(seq_ids)
    features = load_features(out, wanted)
    missing = wanted - set(features)
    if missing:
        raise RuntimeError(f"sequences missing from {out}/sequences: {sorted(missing)[:5]}")
    return features


def join_candidate_pairs(pairs_df, out: str, eps: float, l: int, delta: float, method: str, run_id: str, partitions: int):
    """Run the block-wise join on every candidate pair and return ``connections`` rows.

    Parameters
    ----------
    pairs_df : pyspark.sql.DataFrame
        ``(seq_a, seq_b, ...)`` pairs to join.
    out : str
        Results folder holding the ``sequences`` Delta table.
    eps, l, delta, method
        Join parameters.
    run_id : str
        Recorded on every row.
    partitions : int
        Number of tasks (pairs are hash-partitioned by ``seq_a``).

    Returns
    -------
    pyspark.sql.DataFrame
        Rows of the ``connections`` schema.
    """
    from wtsj_core import join_sequences, summarize

    def join_batches(batches: Iterator[pd.DataFrame]) -> Iterator[pd.DataFrame]:
        batches = list(batches)
        if not batches:
            return
        pairs = pd.concat(batches, ignore_index=True)
        if pairs.empty:
            return
        features = _features_of(out, set(pairs.seq_a) | set(pairs.seq_b))
        summaries = {}

        def summary(seq_id):
            if seq_id not in summaries:
                summaries[seq_id] = summarize(features[seq_id], delta)
            return summaries[seq_id]

        frames = []
        for a, b in zip(pairs.seq_a, pairs.seq_b):
            rows, _ = join_sequences(features[a], features[b], eps, l, summaries=(summary(a), summary(b)), method=method)
            if len(rows):
                frames.append(_rows_frame(a, b, rows, eps, l, delta, run_id))
        if frames:
            yield pd.concat(frames, ignore_index=True)

    return pairs_df.select("seq_a", "seq_b").repartition(partitions, "seq_a").mapInPandas(join_batches, CONNECTIONS)


def _rows_frame(a, b, rows: np.ndarray, eps, l, delta, run_id) -> pd.DataFrame:
    p_len = rows[:, 1] - rows[:, 0] + 1
    q_len = rows[:, 3] - rows[:, 2] + 1
    return pd.DataFrame({
        "seq_a": a, "seq_b": b,
        "a_start": rows[:, 0].astype(np.int32), "a_end": rows[:, 1].astype(np.int32),
        "b_start": rows[:, 2].astype(np.int32), "b_end": rows[:, 3].astype(np.int32),
        "score": np.minimum(p_len, q_len).astype(np.int32), "time_scale": q_len / p_len,
        "eps": eps, "l": np.int32(l), "delta": delta, "run_id": run_id,
    })
