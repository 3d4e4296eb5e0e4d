"""Block-wise == pair-wise on real CMU feature sequences (and both methods agree)."""
from __future__ import annotations

import itertools

import numpy as np
import pytest

from wtsj_core import join_sequences, summarize
from wtsj_core.mocap import iter_library, load_features

from .mocap_helpers import cmu_dir  # noqa: F401  (fixture)

TRIALS = ["02_01", "02_02", "02_03", "02_04", "02_08", "02_09"]


@pytest.fixture(scope="module")
def subject02_features(cmu_dir):  # noqa: F811
    paths = dict(iter_library(cmu_dir))
    return {seq_id: load_features(paths[seq_id]) for seq_id in TRIALS}


@pytest.mark.parametrize("eps, l, delta", [(0.25, 60, 0.1), (0.3, 40, 0.05), (0.2, 30, 0.15)])
def test_blockwise_equals_pairwise_on_real_pairs(subject02_features, eps, l, delta):
    feats = subject02_features
    summaries = {k: summarize(v, delta) for k, v in feats.items()}
    connectable = 0
    for a, b in itertools.combinations(TRIALS, 2):
        pair_rows, _ = join_sequences(feats[a], feats[b], eps, l)
        block_rows, stats = join_sequences(feats[a], feats[b], eps, l, summaries=(summaries[a], summaries[b]))
        sky_rows, _ = join_sequences(feats[a], feats[b], eps, l, delta=delta, method="skywave")
        assert block_rows.tolist() == pair_rows.tolist() == sky_rows.tolist(), (a, b)
        assert stats.distances_computed <= len(feats[a]) * len(feats[b])
        connectable += len(pair_rows) > 0
    assert connectable > 0  # the walks 02_01/02_02 connect, so the comparison is not vacuous


def test_real_summaries_compress_and_keep_delta(subject02_features):
    P = subject02_features["02_08"].astype(np.float64)
    s = summarize(P, 0.1)
    assert 2 < len(P) / s.n_blocks < 100
    dist = np.linalg.norm(P - P[np.repeat(s.ref_index, s.lengths)], axis=1)
    assert dist.max() <= 0.1
