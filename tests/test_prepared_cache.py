"""The worker's cache of prepared sequences: exact per scope and version, bounded by its budget."""
from __future__ import annotations

import numpy as np
import pytest

from jobs.pipeline.prepared import PreparedCache, prepare
from wtsj_core import summarize
from wtsj_core.screened_distance import frames32
from wtsj_core.validation import check_sequence


def stored(seed: int, n: int = 80) -> np.ndarray:
    # A smooth walk in feature space, as a recording's frames are.
    rng = np.random.default_rng(seed)
    return np.cumsum(rng.normal(scale=0.02, size=(n, 30)), axis=0).astype(np.float32)


class Store:
    """The ``sequences`` rows the cache reads: ``(seq_id, version) -> features``; counts every read."""

    def __init__(self):
        self.rows = {(f"s{k}", 1): stored(k) for k in range(6)}
        self.reads: list[dict] = []

    def read(self, wanted: dict) -> dict:
        self.reads.append(dict(wanted))
        return {seq_id: self.rows[seq_id, version] for seq_id, version in wanted.items()}


def assert_prepared(made, features, delta):
    P = check_sequence(features, "x")
    np.testing.assert_array_equal(made.frames, P)
    expected = summarize(P, delta)
    for name in ("start", "end", "ref_index", "refs"):
        np.testing.assert_array_equal(getattr(made.summary, name), getattr(expected, name))
    np.testing.assert_array_equal(made.frames32.frames, frames32(P).frames)


def test_a_second_call_reads_nothing_and_returns_the_same_preparations():
    store, cache = Store(), PreparedCache()
    wanted = {"s0": 1, "s1": 1, "s2": 1}
    first = cache.get("out", ["r1", "r0"], 0.1, wanted, store.read)
    assert store.reads == [wanted]
    for seq_id, made in first.items():
        assert_prepared(made, store.rows[seq_id, 1], 0.1)
    again = cache.get("out", ["r0", "r1"], 0.1, {"s1": 1, "s3": 1}, store.read)
    assert store.reads[1:] == [{"s3": 1}]  # only the one not kept; the run order does not matter
    assert again["s1"] is first["s1"]
    assert (cache.hits, cache.misses) == (1, 4)


def test_another_version_is_read_again():
    store, cache = Store(), PreparedCache()
    cache.get("out", ["r0"], 0.1, {"s0": 1, "s1": 1}, store.read)
    store.rows["s0", 2] = stored(99)
    made = cache.get("out", ["r0"], 0.1, {"s0": 2, "s1": 1}, store.read)
    assert store.reads[1:] == [{"s0": 2}]
    assert_prepared(made["s0"], store.rows["s0", 2], 0.1)


@pytest.mark.parametrize("change", ["out", "runs", "delta"])
def test_another_folder_run_set_or_delta_starts_empty(change):
    store, cache = Store(), PreparedCache()
    wanted = {"s0": 1, "s1": 1}
    cache.get("out", ["r0"], 0.1, wanted, store.read)
    scope = {"out": ("other", ["r0"], 0.1), "runs": ("out", ["r0", "r9"], 0.1),
             "delta": ("out", ["r0"], 0.2)}[change]
    made = cache.get(*scope, wanted, store.read)
    assert store.reads[1:] == [wanted]
    for seq_id in wanted:
        assert_prepared(made[seq_id], store.rows[seq_id, 1], scope[2])


def test_the_budget_drops_the_least_recently_used_but_every_call_is_answered_whole():
    store = Store()
    one = prepare("s0", store.rows["s0", 1], 0.1)
    size = one.frames.nbytes + one.frames32.frames.nbytes + sum(
        getattr(one.summary, name).nbytes for name in ("start", "end", "ref_index", "refs"))
    cache = PreparedCache(budget_bytes=int(2.5 * size))  # about two sequences
    everything = {f"s{k}": 1 for k in range(6)}
    made = cache.get("out", ["r0"], 0.1, everything, store.read)
    assert set(made) == set(everything)
    assert len(cache) == 2 and cache.kept_bytes <= cache.budget_bytes
    cache.get("out", ["r0"], 0.1, {"s5": 1}, store.read)  # the most recent one is kept
    assert len(store.reads) == 1
    cache.get("out", ["r0"], 0.1, {"s0": 1}, store.read)  # the oldest is gone
    assert store.reads[-1] == {"s0": 1}


def test_a_bad_stored_sequence_is_named():
    store, cache = Store(), PreparedCache()
    bad = store.rows["s0", 1].copy()
    bad[3, 4] = np.nan
    store.rows["s0", 1] = bad
    with pytest.raises(ValueError, match="s0"):
        cache.get("out", ["r0"], 0.1, {"s0": 1}, store.read)
