"""benchmarks.synthetic: the synthetic library generator (files, ranges, determinism, planted truth)."""
from __future__ import annotations

import itertools

import numpy as np
import pandas as pd
import pytest

from benchmarks.synthetic import CubeSymmetry, PLANTED_COLUMNS, load_sources, main, make_library, measure_library, read_library
from jobs.pipeline.ingest import library_files
from wtsj_core import l_eps_join
from wtsj_core.feature_file import read_feature_file

N, MIN_LEN, MAX_LEN = 10, 450, 800
EPS, L, DELTA = 0.25, 60, 0.1


@pytest.fixture(scope="module")
def sources(subject02):
    """Subject 02 of the shared CMU library: 10 trials, 14,815 frames (few frames: much reuse)."""
    src = load_sources(subject02)
    assert len(src) == 10
    return src


@pytest.fixture(scope="module")
def library(sources, tmp_path_factory):
    out = tmp_path_factory.mktemp("syn")
    planted = make_library(sources, N, out, min_len=MIN_LEN, max_len=MAX_LEN, seed=7, isolate=True)
    features, planted_csv = read_library(out)
    return out, planted, features, planted_csv


@pytest.fixture(scope="module")
def measured(library):
    _, _, features, planted = library
    return measure_library(features, planted, eps=EPS, l=L, delta=DELTA, sample=10_000)


def test_files_written(library):
    out, planted, features, planted_csv = library
    assert sorted(p.name for p in out.glob("*.npy")) == [f"syn_{i:04d}.npy" for i in range(N)]
    assert (out / "planted.csv").is_file() and (out / "segments.csv").is_file()
    assert list(planted_csv.columns) == PLANTED_COLUMNS
    pd.testing.assert_frame_equal(planted_csv, planted, check_dtype=False)
    # the job's ingest lists and reads them: seq_id = file stem
    assert [seq_id for seq_id, _ in library_files(out)] == sorted(features)
    np.testing.assert_array_equal(read_feature_file(out / "syn_0003.npy"), features["syn_0003"])


def test_lengths_dtype_and_range(library):
    _, _, features, _ = library
    assert len(features) == N
    for x in features.values():
        assert x.dtype == np.float32 and x.ndim == 2 and x.shape[1] == 30
        assert MIN_LEN <= len(x) <= MAX_LEN
        assert np.isfinite(x).all() and x.min() >= 0.0 and x.max() <= 1.0


def test_segments_tile_each_sequence_with_warps_in_range(library):
    out, _, features, _ = library
    seg = pd.read_csv(out / "segments.csv")
    for seq_id, g in seg.groupby("seq_id"):
        g = g.sort_values("start")
        assert g.start.iloc[0] == 0 and g.end.iloc[-1] == len(features[seq_id]) - 1
        assert (g.start.to_numpy()[1:] == g.end.to_numpy()[:-1] + 1).all()  # contiguous, no gaps
        shared = g[g.kind == "shared"]
        assert len(shared) >= 1  # every member of a family holds the family's shared segment
        assert shared.warp.between(0.7, 1.3).all()
        assert (shared.src_end - shared.src_start + 1 >= 120).all()
    fillers = seg[seg.kind == "filler"]
    full = fillers[fillers.end - fillers.start + 1 >= 60]  # a short tail may round its factor
    assert full.warp.between(0.69, 1.31).all()


def test_deterministic_for_a_seed(sources, library, tmp_path):
    out, planted, features, _ = library
    again = make_library(sources, N, tmp_path / "again", min_len=MIN_LEN, max_len=MAX_LEN, seed=7, isolate=True)
    pd.testing.assert_frame_equal(again, planted)
    for seq_id, x in features.items():
        assert (tmp_path / "again" / f"{seq_id}.npy").read_bytes() == (out / f"{seq_id}.npy").read_bytes()
    assert (tmp_path / "again" / "segments.csv").read_text() == (out / "segments.csv").read_text()
    other = make_library(sources, N, tmp_path / "other", min_len=MIN_LEN, max_len=MAX_LEN, seed=8, isolate=True)
    assert not other.equals(planted)
    assert not np.array_equal(np.load(tmp_path / "other" / "syn_0000.npy"), features["syn_0000"])


def test_planted_rows_are_consistent(library):
    _, planted, features, _ = library
    assert len(planted) >= N // 2  # every family plants at least one pair
    for r in planted.itertuples():
        assert r.seq_a < r.seq_b
        assert 0 <= r.a_start <= r.a_end < len(features[r.seq_a])
        assert 0 <= r.b_start <= r.b_end < len(features[r.seq_b])
        assert r.src_end - r.src_start + 1 >= 60 and r.family >= 0
        # the intervals hold the same source frames: their ends are close in feature space
        a, b = features[r.seq_a], features[r.seq_b]
        assert np.linalg.norm(a[r.a_start] - b[r.b_start]) < EPS
        assert np.linalg.norm(a[r.a_end] - b[r.b_end]) < EPS
        # each interval is the source overlap time-warped by 0.7-1.3 (+1 frame of rounding)
        n_src = r.src_end - r.src_start + 1
        for n_syn in (r.a_end - r.a_start + 1, r.b_end - r.b_start + 1):
            assert 0.7 * n_src - 2 <= n_syn <= 1.3 * n_src + 2


def test_planted_is_every_same_family_source_overlap(library):
    """Brute force over segments.csv: planted.csv is exactly the overlaps >= 60 within families."""
    out, planted, _, _ = library
    seg = pd.read_csv(out / "segments.csv")
    expected = set()
    for x, y in itertools.combinations(seg.itertuples(), 2):
        if x.seq_id == y.seq_id or x.family != y.family or x.source != y.source:
            continue
        lo, hi = max(x.src_start, y.src_start), min(x.src_end, y.src_end)
        if hi - lo + 1 >= 60:
            a, b = sorted((x.seq_id, y.seq_id))
            expected.add((a, b, x.source, lo, hi))
    got = set(zip(planted.seq_a, planted.seq_b, planted.source, planted.src_start, planted.src_end))
    assert got == expected
    assert (planted.kind == "shared").sum() >= 1


def test_planted_connections_are_found(measured):
    m = measured
    assert m["planted"] > 0 and m["joinable"] > 0
    assert m["joinable_recalled"] == m["joinable"], m["missed"]  # measured: 100 %
    assert m["recalled"] >= 0.95 * m["planted"]


def test_unrelated_pairs_are_mostly_not_connectable(measured):
    m = measured
    assert m["unrelated_sampled"] == m["unrelated_pairs"] >= 20  # all of them joined
    assert m["unrelated_connectable"] <= 0.05 * m["unrelated_sampled"], m["unrelated_connectable_pairs"]


def test_without_isolation_source_reuse_connects_many_pairs(sources, library, tmp_path):
    """The problem the family transforms solve: same library plan, no transforms."""
    _, planted, _, _ = library
    raw = make_library(sources, N, tmp_path, min_len=MIN_LEN, max_len=MAX_LEN, seed=7, isolate=False)
    raw_pairs = set(zip(raw.seq_a, raw.seq_b))
    assert raw_pairs > set(zip(planted.seq_a, planted.seq_b))  # cross-family reuse appears
    features, _ = read_library(tmp_path)
    connectable = sum(bool(l_eps_join(features[a], features[b], EPS, L, delta=DELTA))
                      for a, b in itertools.combinations(sorted(features), 2))
    isolated = len(set(zip(planted.seq_a, planted.seq_b)))
    assert connectable > 2 * isolated


def test_cube_symmetry_is_an_isometry_of_the_unit_cube():
    rng = np.random.default_rng(0)
    x = rng.random((50, 30)).astype(np.float32)
    t = CubeSymmetry.random(rng)
    y = t.apply(x)
    assert y.dtype == np.float32 and y.min() >= 0 and y.max() <= 1
    d = lambda z: np.linalg.norm(z[:, None] - z[None], axis=2)  # noqa: E731
    np.testing.assert_allclose(d(y), d(x), atol=1e-5)
    np.testing.assert_array_equal(CubeSymmetry.identity().apply(x), x)


def test_bad_arguments(sources, tmp_path):
    with pytest.raises(ValueError, match="n must be"):
        make_library(sources, 0, tmp_path)
    with pytest.raises(ValueError, match="min_len"):
        make_library(sources, 4, tmp_path, min_len=200, max_len=300)
    with pytest.raises(ValueError, match="min_len <= max_len"):
        make_library(sources, 4, tmp_path, min_len=900, max_len=800)
    with pytest.raises(ValueError, match="expected an"):
        make_library({"x": np.zeros((10, 3))}, 2, tmp_path)


def test_cli(tmp_path, capsys, subject02):
    status = main(["--source", str(subject02), "--n", "4", "--out", str(tmp_path),
                   "--min-len", "450", "--max-len", "600", "--sample", "3", "--seed", "3", "--isolate"])
    printed = capsys.readouterr().out
    assert status == 0
    assert len(list(tmp_path.glob("syn_*.npy"))) == 4 and (tmp_path / "planted.csv").is_file()
    assert "recalled by l_eps_join" in printed and "connectable" in printed
