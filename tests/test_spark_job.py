"""The Spark all-pairs job, run for real in local mode, against the core looped over all pairs."""
from __future__ import annotations

import shutil

import numpy as np
import pyarrow as pa

from jobs.pipeline.run import run_all_pairs
from jobs.results import read_table

from .mocap_helpers import SAMPLE
from .naive import naive_summarize
from .spark_helpers import (
    delta_versions, expected_connections, growing_library, job_config, job_connections, library_features,
    write_walk_library,
)



def test_job_equals_core_on_the_shared_cmu_library(spark, cmu_results, cmu_features):
    out, summary = cmu_results
    got = job_connections(spark, out)
    expected = expected_connections(cmu_features, 0.25, 60)
    assert len(got) == len(set(got)), "duplicate connection rows"
    assert set(got) == expected and len(expected) > 0
    assert summary.status == "done" and summary.sequences_total == 24 and summary.pairs_considered == 276
    assert summary.connectable_pairs <= summary.pairs_refined <= summary.pairs_after_filter
    assert summary.pairs_after_filter <= summary.pairs_after_grid <= summary.pairs_considered
    assert summary.connectable_pairs == len({(a, b) for a, b, *_ in expected})
    assert summary.connections == len(expected)
    # The done row of the runs table holds the same counts and every stage's measurements.
    runs = read_table(out, "runs")
    done = runs[runs.status == "done"].iloc[0]
    assert (done.pairs_refined, done.connections) == (summary.pairs_refined, summary.connections)
    stages = {s["stage"]: s for s in done.stages}
    assert list(stages) == ["plan", "ingest", "summarize", "grid", "filter + join + write", "mark joined"]
    assert stages["ingest"]["rows_out"] == 24 and stages["grid"]["rows_out"] == 24  # sequences with cells
    assert stages["filter + join + write"]["rows_in"] == summary.pairs_after_grid
    assert stages["filter + join + write"]["rows_out"] == summary.connections
    assert stages["mark joined"]["rows_out"] == 24
    assert 0 < sum(s["seconds"] for s in done.stages) <= done.seconds <= summary.seconds
    # The connections keep file statistics of the columns readers skip files by, and only those.
    from deltalake import DeltaTable

    added = DeltaTable(str(out / "connections")).get_add_actions(flatten=True)
    added = pa.table(added).to_pydict()
    stats = {c.split(".", 1)[1] for c in added if c.startswith("min.")}
    assert stats == {"eps", "l", "delta", "run_id"} and set(added["min.run_id"]) == {done.run_id}


def test_job_families_and_representatives_equal_the_references_per_pair(cmu_results, cmu_features):
    from jobs.results import library_connections, resolve_run

    from .naive import naive_best_path, naive_representatives, naive_transition_families

    out, _ = cmu_results
    conns = library_connections(out, resolve_run(out))
    features = cmu_features
    assert len(conns) and conns.representative.any()
    for (a, b), group in conns.groupby(["seq_a", "seq_b"]):
        rows = group[["a_start", "a_end", "b_start", "b_end"]].to_numpy().tolist()
        families = naive_transition_families(rows)

        def mean_cost(k, a=a, b=b, rows=rows):
            path, cost = naive_best_path(features[a], features[b], rows[k], 0.25)
            return cost / len(path)

        assert group.family.tolist() == families, (a, b)
        assert group.representative.tolist() == naive_representatives(rows, families, mean_cost), (a, b)


def test_synthetic_library_incremental_equals_full_recompute(spark, tmp_path):
    full_lib, grow_lib, add_rest = growing_library(tmp_path, 7, seed=1, first=4)
    out = tmp_path / "inc"
    first = run_all_pairs(spark, job_config(grow_lib, out))
    add_rest()
    second = run_all_pairs(spark, job_config(grow_lib, out))
    assert (first.sequences_new, second.sequences_new) == (4, 3)
    assert second.pairs_considered == 21 - 6
    inc_rows = job_connections(spark, out)
    assert len(inc_rows) == len(set(inc_rows))
    # The full recompute of the grown library is the core looped over all 21 pairs (the CMU test
    # shows the job equals that loop on a fresh output folder).
    expected = expected_connections(library_features(full_lib), 0.25, 60)
    assert set(inc_rows) == expected
    assert len({(a, b) for a, b, *_ in expected}) >= 6  # the planted chain connects neighbours

    before = delta_versions(out)
    again = run_all_pairs(spark, job_config(grow_lib, out))
    assert again.status == "nothing new" and delta_versions(out) == before


def test_other_parameters_are_kept_apart(spark, tmp_path):
    lib = write_walk_library(tmp_path / "lib", 4, seed=2)
    out = tmp_path / "out"
    run_all_pairs(spark, job_config(lib, out))
    default_rows = set(job_connections(spark, out))
    other = run_all_pairs(spark, job_config(lib, out, eps=0.3, l=40))
    assert other.status == "done" and other.sequences_new == 4
    assert set(job_connections(spark, out)) == default_rows
    feats = library_features(lib)
    assert set(job_connections(spark, out, eps=0.3, l=40)) == expected_connections(feats, 0.3, 40)


def test_a_new_delta_summarizes_stored_versions_from_the_table_and_new_files_while_ingesting(spark, tmp_path):
    # Under delta 0.2 the four stored versions have no blocks yet (made from the sequences table)
    # while the two new files get theirs from ingest: both kinds equal Alg. 5, and the answer the core's.
    full_lib, lib, add_rest = growing_library(tmp_path, 6, seed=3, first=4)
    out = tmp_path / "out"
    run_all_pairs(spark, job_config(lib, out))
    add_rest()
    second = run_all_pairs(spark, job_config(lib, out, delta=0.2))
    assert second.status == "done" and second.sequences_new == 6
    feats = library_features(full_lib)
    assert set(job_connections(spark, out, delta=0.2)) == expected_connections(feats, 0.25, 60)
    blocks = read_table(out, "blocks", filters=[("delta", "=", 0.2)])
    assert set(blocks.run_id) == {second.run_id} and sorted(set(blocks.seq_id)) == sorted(feats)
    for seq_id, group in blocks.groupby("seq_id"):
        group = group.sort_values("block_idx")
        expected = naive_summarize(np.asarray(feats[seq_id], dtype=np.float32), 0.2)
        assert list(zip(group.start, group.end, group.ref_index)) == expected


def test_a_file_rewritten_during_the_run_is_joined_as_the_run_stored_it(spark, tmp_path):
    # The run parses each file once: a file rewritten after ingest changes neither its blocks nor
    # the grid nor the join of this run (all follow the stored features); the next run takes it anew.
    from jobs.results import read_features

    lib = write_walk_library(tmp_path / "lib", 5, seed=4)
    victim = sorted(lib.glob("*.npy"))[2]
    before = np.load(victim)

    def rewrite(point):
        if point == "after-ingest":
            np.save(victim, np.ascontiguousarray(before[::-1]) * np.float32(0.5))

    out = tmp_path / "out"
    first = run_all_pairs(spark, job_config(lib, out), checkpoint=rewrite, log=lambda line: None)
    assert first.status == "done"
    stored = read_features(out)
    np.testing.assert_array_equal(stored[victim.stem], before)
    assert set(job_connections(spark, out)) == expected_connections(stored, 0.25, 60)
    blocks = read_table(out, "blocks").sort_values("block_idx")
    mine = blocks[blocks.seq_id == victim.stem]
    assert list(zip(mine.start, mine.end, mine.ref_index)) == naive_summarize(before, 0.1)
    second = run_all_pairs(spark, job_config(lib, out), log=lambda line: None)
    assert second.status == "done" and second.sequences_new >= 1
    assert set(job_connections(spark, out)) == expected_connections(library_features(lib), 0.25, 60)


def test_malformed_files_become_error_rows_and_the_job_goes_on(spark, tmp_path):
    lib = tmp_path / "lib" / "subjects" / "02"
    lib.mkdir(parents=True)
    source = SAMPLE / "subjects" / "02"
    for name in ("02.asf", "02_01.amc", "02_02.amc"):
        shutil.copy(source / name, lib / name)
    text = (source / "02_03.amc").read_bytes()
    (lib / "02_09.amc").write_bytes(text[: len(text) // 2])  # truncated mid-frame
    bad = np.zeros((100, 30), dtype=np.float32)
    bad[7, 3] = np.nan
    np.save(lib / "nan_frames.npy", bad)
    np.save(lib / "wrong_dim.npy", np.zeros((100, 12), dtype=np.float32))
    summary = run_all_pairs(spark, job_config(tmp_path / "lib", tmp_path / "out"))
    assert summary.status == "done" and summary.sequences_total == 2 and summary.sequences_error == 3
    errors = "\n".join(summary.errors)
    assert "02_09" in errors and "nan_frames: nan_frames.npy: frame 7 is not finite" in errors
    assert "12 features per frame" in errors
    rows = spark.read.format("delta").load(str(tmp_path / "out" / "sequences")).where("status = 'error'")
    assert {r.seq_id for r in rows.collect()} == {f"subjects/02/{name}" for name in ("02_09", "nan_frames", "wrong_dim")}
    feats = library_features(tmp_path / "lib")
    assert set(job_connections(spark, tmp_path / "out")) == expected_connections(feats, 0.25, 60)
