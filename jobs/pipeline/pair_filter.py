"""Stage 4: per sequence pair, the block-level filter (Lemma 4.1 over matched block runs)."""
from __future__ import annotations

import pandas as pd

from .schemas import CANDIDATE_PAIRS


def filter_pairs(block_pairs_df, l: int):
    """Keep the sequence pairs whose matched blocks can hold an l-connection.

    Parameters
    ----------
    block_pairs_df : pyspark.sql.DataFrame
        ``block_pairs`` rows from :func:`jobs.pipeline.grid_join.grid_block_pairs`.
    l : int
        Minimum score in frames.

    Returns
    -------
    pyspark.sql.DataFrame
        ``(seq_a, seq_b, block_pairs)`` for the surviving pairs.
    """
    from wtsj_core.blockwise import matched_blocks_may_connect

    def survives(group: pd.DataFrame) -> pd.DataFrame:
        ok = matched_blocks_may_connect(group.blk_a, group.blk_b, group.len_a, group.len_b, l)
        keep = slice(0, 1 if ok else 0)
        return pd.DataFrame({
            "seq_a": group.seq_a.iloc[keep], "seq_b": group.seq_b.iloc[keep],
            "block_pairs": pd.Series([len(group)], dtype="int64").iloc[keep],
        }).reset_index(drop=True)

    return block_pairs_df.groupBy("seq_a", "seq_b").applyInPandas(survives, CANDIDATE_PAIRS)
