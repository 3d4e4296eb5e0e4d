"""Schemas of the job's tables (see the README's table list), as Spark DDL strings."""
from __future__ import annotations

SEQUENCES = (
    "seq_id string, subject string, source string, n_frames int, dim int, "
    "features array<float>, status string, error string, run_id string"
)
BLOCKS = "seq_id string, delta double, block_idx int, start int, end int, ref_index int, ref array<float>"
BLOCK_PAIRS = "seq_a string, blk_a int, len_a int, seq_b string, blk_b int, len_b int"
CANDIDATE_PAIRS = "seq_a string, seq_b string, block_pairs long"
CONNECTIONS = (
    "seq_a string, seq_b string, a_start int, a_end int, b_start int, b_end int, score int, "
    "time_scale double, eps double, l int, delta double, run_id string"
)
JOINED = "seq_id string, eps double, l int, delta double, run_id string"
RUNS = (
    "run_id string, status string, started_at timestamp, finished_at timestamp, library string, "
    "eps double, l int, delta double, method string, grid_dims int, sequences_total long, "
    "sequences_new long, sequences_error long, pairs_considered long, pairs_after_grid long, "
    "pairs_after_filter long, connectable_pairs long, connections long, seconds double, "
    "projection array<double>"
)
