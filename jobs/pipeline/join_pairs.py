"""Stage 5: the block-wise l-epsilon-join of each surviving pair, in a pandas UDF.

Pairs are partitioned by ``seq_a``; each task reads the features of the sequences it needs from
the ``sequences`` Delta table once (through delta-rs, the table's current files only, see
:func:`jobs.results.read_arrow`), checks each once and keeps it, with its block summary, for all
of its pairs, which are joined by the unchecked engine :func:`wtsj_core.join_trusted`.
"""
from __future__ import annotations

from collections.abc import Iterator

import numpy as np
import pandas as pd

from wtsj_core import score_and_time_scale

from .schemas import CONNECTIONS


def _features_of(out: str, seq_ids, versions: dict, runs) -> dict[str, np.ndarray]:
    from jobs.results import load_features

    wanted = set(seq_ids)
    features = load_features(out, wanted, versions=versions, runs=runs)
    missing = wanted - set(features)
    if missing:
        raise RuntimeError(f"sequences missing from {out}/sequences: {sorted(missing)[:5]}")
    return features


def join_candidate_pairs(pairs_df, out: str, eps: float, l: int, delta: float, method: str, run_id: str,
                         partitions: int, versions: dict, runs):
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
    versions : dict
        ``seq_id -> version`` of every sequence a pair may name (recorded as ``ver_a``/``ver_b``).
    runs : collection of str
        Runs whose ``sequences`` rows count (the done runs and this one).

    Returns
    -------
    pyspark.sql.DataFrame
        Rows of the ``connections`` schema.
    """
    from wtsj_core import join_trusted, summarize
    from wtsj_core.validation import check_sequence

    versions = {str(k): int(v) for k, v in versions.items()}
    runs = sorted(runs)

    def join_batches(batches: Iterator[pd.DataFrame]) -> Iterator[pd.DataFrame]:
        batches = list(batches)
        if not batches:
            return
        pairs = pd.concat(batches, ignore_index=True)
        if pairs.empty:
            return
        features = _features_of(out, set(pairs.seq_a) | set(pairs.seq_b), versions, runs)
        prepared = {}

        def prepare(seq_id):
            # Checked once per task: float64 frames and their summary, shared by all its pairs.
            if seq_id not in prepared:
                checked = check_sequence(features[seq_id], seq_id)
                prepared[seq_id] = (checked, summarize(checked, delta))
            return prepared[seq_id]

        found = []
        for a, b in zip(pairs.seq_a, pairs.seq_b):
            (P, sP), (Q, sQ) = prepare(a), prepare(b)
            rows, _ = join_trusted(P, Q, sP, sQ, eps, l, method=method)
            if len(rows):
                found.append(_rows_frame(a, versions[a], b, versions[b], rows, eps, l, delta, run_id))
        if found:
            yield pd.concat(found, ignore_index=True)

    return pairs_df.select("seq_a", "seq_b").repartition(partitions, "seq_a").mapInPandas(join_batches, CONNECTIONS)


def _rows_frame(a, ver_a, b, ver_b, rows: np.ndarray, eps, l, delta, run_id) -> pd.DataFrame:
    score, time_scale = score_and_time_scale(rows[:, 0], rows[:, 1], rows[:, 2], rows[:, 3])
    return pd.DataFrame({
        "seq_a": a, "ver_a": np.int32(ver_a), "seq_b": b, "ver_b": np.int32(ver_b),
        "a_start": rows[:, 0].astype(np.int32), "a_end": rows[:, 1].astype(np.int32),
        "b_start": rows[:, 2].astype(np.int32), "b_end": rows[:, 3].astype(np.int32),
        "score": score.astype(np.int32), "time_scale": time_scale,
        "eps": eps, "l": np.int32(l), "delta": delta, "run_id": run_id,
    })
