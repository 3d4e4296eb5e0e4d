"""Stage 2, summarize (map): ``sequences`` -> ``blocks`` (one row per block, Alg. 5)."""
from __future__ import annotations

from collections.abc import Iterator

import numpy as np
import pandas as pd

from jobs.results_folder.schemas import BLOCKS



def features_of(row) -> np.ndarray:
    """Return the ``(n_frames, dim)`` float32 feature matrix of a ``sequences`` row."""
    return np.asarray(row.features, dtype=np.float32).reshape(int(row.n_frames), int(row.dim))


def summarize_sequences(sequences_df, delta: float, run_id: str):
    """Summarize every ok sequence into blocks of radius ``delta``.

    Parameters
    ----------
    sequences_df : pyspark.sql.DataFrame
        Rows of the ``sequences`` schema with status ``ok``.
    delta : float
        Block radius.
    run_id : str
        The run writing the blocks (recorded on every row).

    Returns
    -------
    pyspark.sql.DataFrame
        Rows of the ``blocks`` schema.
    """
    from wtsj_core import summarize

    def blocks(batches: Iterator[pd.DataFrame]) -> Iterator[pd.DataFrame]:
        for batch in batches:
            parts = []
            for row in batch.itertuples():
                s = summarize(features_of(row), delta)
                cols = s.to_columns()
                parts.append(pd.DataFrame({
                    "seq_id": row.seq_id, "version": np.int32(row.version), "delta": delta,
                    "block_idx": cols["block_idx"].astype(np.int32),
                    "start": cols["start"].astype(np.int32), "end": cols["end"].astype(np.int32),
                    "ref_index": cols["ref_index"].astype(np.int32), "ref": list(cols["ref"]),
                    "run_id": run_id,
                }))
            if parts:
                yield pd.concat(parts, ignore_index=True)

    return sequences_df.select("seq_id", "version", "n_frames", "dim", "features").mapInPandas(blocks, BLOCKS)
