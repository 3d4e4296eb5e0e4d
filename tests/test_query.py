"""``wtsj query``: Table II queries of library sequences and online queries of new recordings.

Everything runs on the real job output (the bundled sample, joined once per test session by
:func:`sample_results`) and real CMU files; expected answers come from the core joined with every
library sequence.
"""
from __future__ import annotations

import csv
import io
import json
import shutil
from pathlib import Path

import numpy as np
import pytest

from jobs.pipeline.run import run_all_pairs
from jobs.results import FAMILY_COLUMNS, FILE_COLUMNS, ROW_COLUMNS, read_features, read_table
from jobs.serving.online import BlockIndex
from jobs.serving.query import connectable_sequences
from wtsj_core import l_eps_join, resample_frames, summarize
from wtsj_core.blockwise import block_threshold
from wtsj_core.grid import fit_projection, sample_rows
from wtsj_core.mocap import load_features as amc_features

from .mocap_helpers import SAMPLE, SAMPLE_FRAMES, trial_id
from .naive import naive_close_pairs
from .spark_helpers import job_config

SAMPLE_IDS = sorted(SAMPLE_FRAMES)


@pytest.fixture(scope="module")
def results(sample_results) -> Path:
    return sample_results


@pytest.fixture(scope="module")
def sample_features(results) -> dict:
    return read_features(results)


@pytest.fixture(scope="module")
def index(results) -> BlockIndex:
    return BlockIndex.load(results)


def connections_of(sample_expected, seq_id) -> int:
    """Maximal connections of ``seq_id`` with any other sample sequence, by the core."""
    return sum(len(rows) for pair, rows in sample_expected.items() if seq_id in pair)


def expected_rows(query, library: dict, eps=0.25, l=60, exclude=()) -> list[tuple]:
    """Join ``query`` with every library sequence (pair-wise core): the rows an answer must have."""
    rows = []
    for seq_id in sorted(library):
        if seq_id in exclude:
            continue
        for c in l_eps_join(query, library[seq_id], eps, l):
            q_len, s_len = c.p_end - c.p_start + 1, c.q_end - c.q_start + 1
            rows.append((seq_id, c.p_start, c.p_end, c.q_start, c.q_end, min(q_len, s_len), q_len / s_len))
    return sorted(rows)


def as_tuples(rows) -> list[tuple]:
    return [tuple(r) for r in rows[ROW_COLUMNS].itertuples(index=False)]


def warped_slice(features, start, stop, factor, seed) -> np.ndarray:
    """A new 'recording': a slice of a sequence, resampled by ``factor`` and jittered."""
    piece = np.asarray(features[start:stop], dtype=np.float64)
    src = np.linspace(0, len(piece) - 1, int(round(len(piece) * factor)))
    jitter = np.random.default_rng(seed).normal(0, 0.003, (len(src), piece.shape[1]))
    return np.clip(resample_frames(piece, src) + jitter, 0, 1).astype(np.float32)


# -- queries of library sequences (Table II) -------------------------------------------------
@pytest.mark.parametrize("seq_id", SAMPLE_IDS)
def test_json_query_equals_the_core_joined_with_every_other_sequence(results, sample_features, sample_expected, cli,
                                                                    seq_id):
    code, out, err = cli("query", seq_id, "--out", results, "--format", "json")
    assert code == 0 and err == ""
    got = json.loads(out)
    assert all(list(r) == ROW_COLUMNS + FAMILY_COLUMNS + FILE_COLUMNS for r in got)
    expected = expected_rows(sample_features[seq_id], sample_features, exclude={seq_id})
    assert [tuple(r[c] for c in ROW_COLUMNS) for r in got] == expected
    # The CMU files are at the library rate (120 fps): file frames are the library frames.
    assert all(r[f"{side}_file_{end}"] == r[f"{side}_{end}"] for r in got for side in ("query", "seq")
               for end in ("start", "end"))
    assert len(got) == connections_of(sample_expected, seq_id)


def test_time_scale_is_query_length_over_sequence_length_in_both_orientations(results):
    table = read_table(results, "connections")
    for query, other in ((trial_id("02_01"), trial_id("02_02")), (trial_id("02_02"), trial_id("02_01"))):
        rows, _ = connectable_sequences(results, query)
        assert set(rows.seq) == {other}
        q_len = rows.query_end - rows.query_start + 1
        s_len = rows.seq_end - rows.seq_start + 1
        assert np.array_equal(rows.time_scale, q_len / s_len)
    # 02_01 is seq_a of every stored row: its query's time scale is the inverse of the column.
    rows, _ = connectable_sequences(results, trial_id("02_01"))
    stored = table.sort_values(["a_start", "a_end", "b_start", "b_end"]).time_scale.to_numpy()
    assert np.allclose(rows.time_scale.to_numpy(), 1 / stored, rtol=1e-12)


def test_csv_and_table_formats_hold_the_same_rows(results, sample_expected, cli):
    _, as_json, _ = cli("query", "02_02", "--out", results, "--format", "json")
    code, as_csv, _ = cli("query", "02_02", "--out", results, "--format", "csv")
    assert code == 0
    records = list(csv.DictReader(io.StringIO(as_csv)))
    assert list(records[0]) == ROW_COLUMNS + FAMILY_COLUMNS + FILE_COLUMNS
    parsed = [{k: (v if k == "seq" else float(v) if k == "time_scale" else v == "True" if k == "representative"
                   else int(v)) for k, v in r.items()} for r in records]
    assert parsed == json.loads(as_json)

    code, text, _ = cli("query", "02_02", "--out", results)
    lines = text.splitlines()
    assert code == 0
    n = connections_of(sample_expected, trial_id("02_02"))
    assert n > 0 and lines[0] == ("query 02_02 (eps 0.25, l 60, delta 0.1): 1 connectable sequence(s), "
                                  f"{n} maximal connection(s)")
    assert lines[1].split() == ["subseq.", "in", "query", "subseq.", "in", "seq.", "sequence", "time", "scale", "score"]
    first = json.loads(as_json)[0]
    assert lines[2].split() == [
        f"[{first['query_start']:03d}:{first['query_end']:03d}]", f"[{first['seq_start']:03d}:{first['seq_end']:03d}]",
        trial_id("02_01"), f"{first['time_scale']:.3f}", str(first["score"]),
    ]
    assert len(lines) == 2 + n


def test_a_sequence_without_connections_gives_an_empty_answer(results, cli):
    code, out, _ = cli("query", "02_03", "--out", results, "--format", "csv")
    assert code == 0 and out.strip() == ",".join(ROW_COLUMNS + FAMILY_COLUMNS + FILE_COLUMNS)
    code, out, _ = cli("query", "02_03", "--out", results)
    assert code == 0 and "0 connectable sequence(s), 0 maximal connection(s)" in out


# -- parameter sets ----------------------------------------------------------------------------
def test_parameters_default_to_the_latest_done_run_and_missing_sets_are_listed(spark, results, sample_features,
                                                                               sample_expected, tmp_path, cli):
    out = tmp_path / "two_runs"
    shutil.copytree(results, out)
    assert run_all_pairs(spark, job_config(SAMPLE, out, l=40), log=lambda line: None).status == "done"

    later = expected_rows(sample_features[trial_id("02_01")], sample_features, l=40, exclude={trial_id("02_01")})
    code, text, _ = cli("query", "02_01", "--out", out, "--format", "json")
    assert code == 0 and [tuple(r[c] for c in ROW_COLUMNS) for r in json.loads(text)] == later
    assert len(later) > connections_of(sample_expected, trial_id("02_01"))

    earlier = expected_rows(sample_features[trial_id("02_01")], sample_features, l=60, exclude={trial_id("02_01")})
    for flags in (["-l", "60"], ["--eps", "0.25", "-l", "60", "--delta", "0.1"]):
        code, text, _ = cli("query", "02_01", "--out", out, "--format", "json", *flags)
        assert code == 0 and [tuple(r[c] for c in ROW_COLUMNS) for r in json.loads(text)] == earlier

    code, text, err = cli("query", "02_01", "--out", out, "--eps", "0.3")
    assert code == 1 and text == "" and len(err.splitlines()) == 1
    assert err.startswith("wtsj: no finished run with eps 0.3 in ")
    assert err.rstrip().endswith("parameter sets that exist: eps 0.25, l 40, delta 0.1; eps 0.25, l 60, delta 0.1")

    online = BlockIndex.load(out)
    assert (online.params.l, online.params.eps, online.params.delta) == (40, 0.25, 0.1)


# -- errors ------------------------------------------------------------------------------------
def _one_line_failure(cli, *argv) -> str:
    code, out, err = cli(*argv)
    assert code == 1 and out == ""
    assert len(err.splitlines()) == 1 and err.startswith("wtsj: ") and "Traceback" not in err
    return err


def test_unknown_sequence_and_missing_or_foreign_folders_fail_on_one_line(results, tmp_path, cli):
    err = _one_line_failure(cli, "query", "02_99", "--out", results)
    assert "unknown sequence '02_99'" in err and "did you mean" in err
    err = _one_line_failure(cli, "query", "02_01", "--out", tmp_path / "nowhere")
    assert "results folder not found" in err
    (tmp_path / "empty").mkdir()
    err = _one_line_failure(cli, "query", "02_01", "--out", tmp_path / "empty")
    assert "not a results folder of wtsj all-pairs" in err
    err = _one_line_failure(cli, "query", "--npy", tmp_path / "missing.npy", "--out", results)
    assert "no such file" in err


def test_malformed_recordings_fail_on_one_line(results, tmp_path, cli):
    subject = tmp_path / "subjects" / "02"
    subject.mkdir(parents=True)
    shutil.copy(SAMPLE / "subjects" / "02" / "02.asf", subject / "02.asf")
    text = (SAMPLE / "subjects" / "02" / "02_03.amc").read_bytes()
    (subject / "02_77.amc").write_bytes(text[: len(text) // 2])  # truncated mid-frame
    err = _one_line_failure(cli, "query", "--amc", subject / "02_77.amc", "--out", results)
    assert "02_77.amc:" in err
    np.save(tmp_path / "narrow.npy", np.zeros((100, 12), dtype=np.float32))
    err = _one_line_failure(cli, "query", "--npy", tmp_path / "narrow.npy", "--out", results)
    assert "12 features per frame" in err
    (tmp_path / "garbage.npy").write_bytes(b"not an array")
    err = _one_line_failure(cli, "query", "--npy", tmp_path / "garbage.npy", "--out", results)
    assert "garbage.npy: not a readable .npy array" in err


def test_wrong_combinations_of_query_sources_are_usage_errors(results, cli):
    amc = SAMPLE / "subjects" / "02" / "02_01.amc"
    for argv in (["query", "--out", results], ["query", trial_id("02_01"), "--amc", amc, "--out", results],
                 ["query", trial_id("02_01"), "--asf", amc.with_name("02.asf"), "--out", results]):
        code, out, err = cli(*argv)
        assert code == 2 and out == "" and len(err.splitlines()) == 1


# -- online queries of new recordings --------------------------------------------------------
def test_online_query_of_new_cmu_recordings_equals_joining_every_library_sequence(index, sample_features, cmu_dir):
    connected = 0
    for seq_id, path in sorted((p.stem, p) for p in cmu_dir.rglob("*.amc")):
        if trial_id(seq_id) in sample_features:
            continue
        query = amc_features(path)
        rows, stats = index.query_with_stats(query)
        assert as_tuples(rows) == expected_rows(query, sample_features), seq_id
        assert stats.sequences_connectable <= stats.sequences_joined <= stats.sequences_matched <= len(sample_features)
        connected += stats.sequences_connectable > 0
    assert connected >= 3  # several shared trials connect with the sample (the test is not vacuous)


def test_online_query_of_a_library_sequence_is_its_table_query_plus_itself(index, results, sample_features):
    for seq_id in SAMPLE_IDS:
        rows = index.query(sample_features[seq_id])
        itself = rows[rows.seq == seq_id]
        n = SAMPLE_FRAMES[seq_id]
        assert as_tuples(itself) == [(seq_id, 0, n - 1, 0, n - 1, n, 1.0)]  # the full diagonal dominates all
        table, _ = connectable_sequences(results, seq_id)
        assert as_tuples(rows[rows.seq != seq_id]) == as_tuples(table)


def test_cli_online_query_with_amc_asf_and_npy_files(results, index, sample_features, cmu_dir, tmp_path, cli):
    amc = cmu_dir / "subjects" / "01" / "01_07.amc"
    code, out, _ = cli("query", "--amc", amc, "--out", results, "--format", "json")
    assert code == 0
    expected = expected_rows(amc_features(amc), sample_features)
    assert [tuple(r[c] for c in ROW_COLUMNS) for r in json.loads(out)] == expected and expected
    code, again, _ = cli("query", "--amc", amc, "--asf", amc.with_name("01.asf"), "--out", results,
                             "--format", "json")
    assert code == 0 and again == out

    recording = warped_slice(sample_features[trial_id("02_02")], 60, 300, 1.15, seed=4)
    np.save(tmp_path / "take_7.npy", recording)
    code, out, _ = cli("query", "--npy", tmp_path / "take_7.npy", "--out", results)
    lines = out.splitlines()
    expected = expected_rows(recording, sample_features)
    assert code == 0 and {r[0] for r in expected} == {trial_id("02_01"), trial_id("02_02")}
    assert lines[0] == (f"query take_7 (new recording; eps 0.25, l 60, delta 0.1): 2 connectable sequence(s), "
                        f"{len(expected)} maximal connection(s)")
    assert len(lines) == 2 + len(expected)


def test_grid_lookup_finds_exactly_the_block_pairs_within_the_threshold(index, sample_features, cmu_dir):
    threshold = block_threshold(0.25, 0.1, 0.1)
    library_refs = index._refs  # grid order: the rows lookup() returns
    for query in (amc_features(cmu_dir / "subjects" / "01" / "01_02.amc"), sample_features[trial_id("02_03")]):
        summary = summarize(query, 0.1)
        q, lib = index.lookup(summary)
        brute = naive_close_pairs(summary.refs, library_refs, threshold)
        assert sorted(zip(q.tolist(), lib.tolist())) == sorted(brute)
        assert len(brute) > 0


def test_lookup_keeps_pairs_at_the_threshold_exactly():
    # Feature-like frames in [0, 1]^30 lie far apart (> delta), so every frame is its own block and
    # references are frames. Query frame i sits at eps + 2 delta (times 1 -/+ 1e-9) from library
    # frame i: inside for even i, outside for odd i. The float32 prefilter must not lose the former.
    rng = np.random.default_rng(11)
    library = {f"s{k}": rng.uniform(0, 1, (40, 30)) for k in range(6)}
    index = BlockIndex.from_features(library, 0.25, 1, 0.1, dims=2)
    threshold = block_threshold(0.25, 0.1, 0.1)
    frames = np.concatenate([library[s] for s in sorted(library)])
    directions = rng.normal(size=frames.shape)
    directions /= np.linalg.norm(directions, axis=1, keepdims=True)
    inside = np.arange(len(frames)) % 2 == 0
    query = frames + directions * threshold * np.where(inside, 1 - 1e-9, 1 + 1e-9)[:, None]
    summary = summarize(query, 0.1)
    assert summary.n_blocks == len(query) and index.n_blocks == len(frames)
    q, lib = index.lookup(summary)
    found = set(zip(q.tolist(), lib.tolist()))
    assert found == set(naive_close_pairs(summary.refs, index._refs, threshold))
    row_of_frame = {tuple(r): k for k, r in enumerate(index._refs.tolist())}
    own = [(i, row_of_frame[tuple(f)]) in found for i, f in enumerate(frames.tolist())]
    assert own == inside.tolist()


def test_online_index_on_the_shared_cmu_library_prunes_and_stays_exact(cmu_features):
    library = cmu_features
    index = BlockIndex.from_features(library, 0.25, 60, 0.1, dims=2)
    axes = index.projection
    assert np.allclose(axes @ axes.T, np.eye(2), atol=1e-12)
    rng = np.random.default_rng(5)
    pruned = 0
    for seq_id in (trial_id("01_02"), trial_id("02_01"), trial_id("02_07"), trial_id("02_10")):
        source = library[seq_id]
        start = int(rng.integers(0, len(source) - 300))
        query = warped_slice(source, start, start + 300, float(rng.uniform(0.8, 1.25)), seed=start)
        rows, stats = index.query_with_stats(query)
        assert as_tuples(rows) == expected_rows(query, library), seq_id
        assert seq_id in set(rows.seq)
        pruned += stats.sequences_joined < len(library)
    assert pruned >= 2


def test_grid_projection_is_orthonormal_for_any_sample_size():
    rng = np.random.default_rng(0)
    for n in (1, 2, 5, 40000):
        sample = sample_rows(rng.normal(size=(n, 30)) * np.linspace(1, 3, 30), seed=1)
        assert len(sample) == min(n, 20000)
        axes = fit_projection(sample, 3, seed=1)
        assert axes.shape == (3, 30) and np.allclose(axes @ axes.T, np.eye(3), atol=1e-10)
    stretched = rng.normal(size=(500, 30)) * np.r_[10.0, np.ones(29)]
    assert abs(fit_projection(stretched, 1)[0, 0]) > 0.99
    with pytest.raises(ValueError, match="non-empty"):
        fit_projection(np.zeros((0, 30)), 2)


def test_distinct_query_gives_one_row_per_transition_family(results, cli):
    code, everything, _ = cli("query", "02_01", "--out", results, "--format", "json")
    code_d, distinct, _ = cli("query", "02_01", "--out", results, "--format", "json", "--distinct")
    assert code == code_d == 0
    everything, distinct = json.loads(everything), json.loads(distinct)
    families = {(r["seq"], r["family"]) for r in everything}
    assert len(distinct) == len(families) < len(everything)
    assert all(r["representative"] for r in distinct)
    assert [r for r in everything if r["representative"]] == distinct
    for r in distinct:  # the representative is the longest of its family
        members = [x for x in everything if (x["seq"], x["family"]) == (r["seq"], r["family"])]
        assert r["score"] == max(x["score"] for x in members)
    code, _, err = cli("query", "--npy", results / "nope.npy", "--distinct", "--out", results)
    assert code == 2 and "--distinct goes with SEQ_ID" in err
