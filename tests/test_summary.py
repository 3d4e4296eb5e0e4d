"""Block summarization: Alg. 5 exactly, the delta guarantee, tiling, serialization, bad input."""
from __future__ import annotations

import numpy as np
import pytest
from hypothesis import given
from hypothesis import strategies as st

from wtsj_core import Summary, summarize
from wtsj_core.summary import check_summary, max_block_squared_distance, summaries_from_columns

from .naive import naive_blocks_belong, naive_squared_distance, naive_summarize
from .smooth import random_walk


@st.composite
def walks(draw, max_len=80):
    rng = np.random.default_rng(draw(st.integers(0, 2**32 - 1)))
    length = draw(st.integers(1, max_len))
    return random_walk(rng, length, draw(st.sampled_from([1, 3, 30])), draw(st.sampled_from([0.005, 0.02, 0.1])))


@given(walks(), st.sampled_from([1e-6, 0.02, 0.05, 0.1, 0.2, 0.5, 3.0]))
def test_equals_paper_algorithm_5(P, delta):
    s = summarize(P, delta)
    assert list(zip(s.start.tolist(), s.end.tolist(), s.ref_index.tolist())) == naive_summarize(P, delta)


@given(walks(max_len=300), st.sampled_from([0.01, 0.05, 0.1, 0.2]))
def test_blocks_tile_and_frames_lie_within_delta(P, delta):
    s = summarize(P, delta)
    assert s.start[0] == 0 and s.end[-1] == len(P) - 1
    assert (s.start[1:] == s.end[:-1] + 1).all()
    assert ((s.start <= s.ref_index) & (s.ref_index <= s.end)).all()
    for b in range(s.n_blocks):
        frames = P[s.start[b] : s.end[b] + 1]
        assert (np.linalg.norm(frames - P[s.ref_index[b]], axis=1) <= delta).all()
    assert np.array_equal(s.refs, P[s.ref_index])


def test_constant_sequence_is_one_block():
    s = summarize(np.full((50, 4), 0.3), 0.1)
    assert (s.n_blocks, s.start.tolist(), s.end.tolist()) == (1, [0], [49])


def test_tiny_delta_gives_one_frame_per_block():
    P = random_walk(np.random.default_rng(1), 40, 5)
    s = summarize(P, 1e-9)
    assert s.n_blocks == 40 and (s.lengths == 1).all()


def test_columns_round_trip():
    P = random_walk(np.random.default_rng(2), 200, 30)
    s = summarize(P, 0.1)
    cols = s.to_columns()
    assert cols["ref"].dtype == np.float32 and cols["ref"].shape == (s.n_blocks, 30)
    back = Summary.from_columns(cols, P, 0.1)
    for name in ("start", "end", "ref_index", "refs"):
        assert np.array_equal(getattr(back, name), getattr(s, name))


@pytest.mark.parametrize("delta", [0, -0.1, float("nan"), float("inf"), "0.1", True])
def test_bad_delta_raises(delta):
    with pytest.raises(ValueError, match="delta"):
        summarize(np.zeros((3, 2)), delta)


def test_nan_frame_raises():
    P = np.zeros((5, 2))
    P[1, 1] = np.nan
    with pytest.raises(ValueError, match="frame 1 contains NaN"):
        summarize(P, 0.1)


def test_summary_of_another_sequence_is_rejected():
    rng = np.random.default_rng(3)
    P, R = random_walk(rng, 100, 3), random_walk(rng, 100, 3)
    s = summarize(P, 0.1)
    with pytest.raises(ValueError, match="does not belong"):
        check_summary(s, R, "P")
    with pytest.raises(ValueError, match="is for 100 frames"):
        check_summary(s, P[:90], "P")


def test_summary_with_a_frame_outside_delta_is_rejected():
    P = random_walk(np.random.default_rng(4), 100, 3)
    s = summarize(P, 0.1)
    loose = Summary(s.start, s.end, s.ref_index, s.refs, 0.01, s.n_frames)
    with pytest.raises(ValueError, match="farther than delta"):
        check_summary(loose, P, "P")


@given(walks(max_len=200), st.sampled_from([1e-6, 0.02, 0.1, 0.5]))
def test_stored_blocks_are_checked_with_the_summing_order_of_summarize(P, delta):
    # Bit for bit the float64 sum feature by feature, so blocks summarize made are never refused,
    # even with a frame exactly at delta (a summary checked at its own largest distance passes).
    s = summarize(P, delta)
    worst = max(naive_squared_distance(P, P, i, s.ref_index[k])
                for k in range(s.n_blocks) for i in range(s.start[k], s.end[k] + 1))
    assert max_block_squared_distance(P, s.start, s.end, s.ref_index) == worst
    tight = Summary(s.start, s.end, s.ref_index, s.refs, float(np.sqrt(worst)) if worst > 0 else 1e-300, s.n_frames)
    if tight.delta * tight.delta >= worst:
        check_summary(tight, P, "P")


_DAMAGE = ["none", "ref outside its block", "gap", "overlap", "short", "long", "delta at the worst frame",
           "delta just below the worst frame", "no blocks"]


@st.composite
def stored_libraries(draw):
    # A few stored sequences (float32 as the tables hold them, or float64), their blocks as the
    # blocks table holds them, and at most one sequence's blocks damaged.
    rng = np.random.default_rng(draw(st.integers(0, 2**32 - 1)))
    n = draw(st.integers(1, 5))
    dim = draw(st.sampled_from([3, 30]))
    dtype = draw(st.sampled_from([np.float32, np.float64]))
    frames = [random_walk(rng, int(rng.integers(1, 120)), dim, 0.03).astype(dtype) for _ in range(n)]
    delta = draw(st.sampled_from([0.02, 0.1]))
    blocks = [[list(c) for c in (s.start, s.end, s.ref_index)]
              for s in (summarize(P.astype(np.float64), delta) for P in frames)]
    damage, victim = draw(st.sampled_from(_DAMAGE)), draw(st.integers(0, n - 1))
    start, end, ref = blocks[victim]
    k = int(rng.integers(0, len(start)))
    if damage == "ref outside its block":  # with every frame near every other: only the rule refuses it
        ref[k] = end[k] + 1 if rng.random() < 0.5 else start[k] - 1
        delta = 1e3
    elif damage == "gap" and len(start) > 1:
        start[-1] += 1
        ref[-1] = max(ref[-1], start[-1])
    elif damage == "overlap" and len(start) > 1:
        start[-1] -= 1
    elif damage == "short":
        end[-1] -= 1
    elif damage == "long":
        end[-1] += 1
    elif damage == "no blocks":
        del start[:], end[:], ref[:]
    elif damage.startswith("delta"):
        worst = max(naive_squared_distance(frames[victim], frames[victim], i, r)
                    for s, e, r in zip(start, end, ref) for i in range(s, e + 1))
        delta = float(np.sqrt(worst)) if worst > 0 else delta
        if damage == "delta just below the worst frame" and worst > 0:
            delta = float(np.nextafter(np.sqrt(worst), 0.0))
    return frames, blocks, delta


@given(stored_libraries())
def test_stored_blocks_of_a_library_are_checked_as_each_sequence_alone(library):
    # The library-wide check accepts exactly what the frame-by-frame reference accepts, names the
    # first sequence it refuses, and rebuilds every summary summarize made.
    frames, blocks, delta = library
    names = [f"s{k}" for k in range(len(frames))]
    columns = {key: np.array([v for b in blocks for v in b[c]], dtype=np.int64)
               for c, key in enumerate(("start", "end", "ref_index"))}
    bounds = np.r_[0, np.cumsum([len(b[0]) for b in blocks])]
    belong = [naive_blocks_belong(P, *b, delta) for P, b in zip(frames, blocks)]
    if not all(belong):
        with pytest.raises(ValueError, match=f"summary of {names[belong.index(False)]}:"):
            summaries_from_columns(columns, bounds, frames, delta, names)
        return
    made = summaries_from_columns(columns, bounds, frames, delta, names)
    for P, (start, end, ref), s in zip(frames, blocks, made):
        assert (s.start.tolist(), s.end.tolist(), s.ref_index.tolist(), s.n_frames) == (start, end, ref, len(P))
        assert s.refs.dtype == np.float64 and np.array_equal(s.refs, P[ref].astype(np.float64))


def test_library_check_reads_frames_of_several_widths_one_sequence_at_a_time():
    rng = np.random.default_rng(9)
    frames = [random_walk(rng, 50, 3, 0.02), random_walk(rng, 70, 5, 0.02).astype(np.float32)]
    made = [summarize(P.astype(np.float64), 0.05) for P in frames]
    columns = {key: np.concatenate([getattr(s, key) for s in made]) for key in ("start", "end", "ref_index")}
    back = summaries_from_columns(columns, [0, made[0].n_blocks, made[0].n_blocks + made[1].n_blocks], frames, 0.05)
    assert [b.refs.shape for b in back] == [(made[0].n_blocks, 3), (made[1].n_blocks, 5)]
    with pytest.raises(ValueError, match="do not split"):
        summaries_from_columns(columns, [0, made[0].n_blocks + 1, 2], frames, 0.05)
    empty = {key: np.zeros(0, dtype=np.int64) for key in ("start", "end", "ref_index")}
    assert summaries_from_columns(empty, [0], [], 0.05) == []
