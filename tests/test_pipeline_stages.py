"""Each Spark stage of the pipeline, alone, on a small DataFrame, against an independent computation.

* ingest:      the rows equal ``np.load`` / ``load_features`` of each file, bad files become error rows;
* summarize:   the blocks equal the literal Alg. 5 of :func:`tests.naive.naive_summarize`, whether
               made from the table or by ingest's tasks while they parse (whose files, committed,
               also hold the rows Spark's own parse gives);
* join_pairs:  the connections read back from a Delta ``sequences`` table equal the BFS reference
               :func:`tests.naive.naive_l_eps_join` on every pair, and every connectable pair
               passed the block-level pre-test and was refined.

The grid join (stage 3) is covered by ``tests/test_grid_join.py``, the block-level pre-test by
``tests/test_blockwise.py``.
"""
from __future__ import annotations

import hashlib
import itertools
import shutil
from pathlib import Path

import numpy as np
import pytest

from jobs.pipeline.ingest import ingest, ingest_files
from jobs.pipeline.local_rows import local_arrow
from jobs.pipeline.grid_join import SEQUENCE_CELLS
from jobs.pipeline.join_pairs import CONNECTIONS_SCHEMA, join_tiles
from jobs.pipeline.task_files import commit_task_files
from jobs.results_folder.schemas import BLOCKS, CONNECTIONS, SEQUENCES
from jobs.pipeline.summarize import summarize_sequences
from jobs.pipeline.tables import append
from wtsj_core.mocap import load_features

from .mocap_helpers import SAMPLE, SAMPLE_FRAMES, trial_id
from .naive import naive_l_eps_join, naive_summarize
from .smooth import plant, random_walk


def sequence_row(seq_id: str, features: np.ndarray, run_id: str = "r0", version: int = 1) -> tuple:
    """A ``sequences`` row (status ok) holding ``features`` flattened as float32."""
    f = np.asarray(features, dtype=np.float32)
    return (seq_id, version, seq_id.split("_", 1)[0], f"/nowhere/{seq_id}.npy", 0, 0, None, [], None, 120.0,
            int(f.shape[0]), int(f.shape[0]), int(f.shape[1]), f.reshape(-1).tolist(), "ok", None, run_id)


# -- stage 1: ingest ------------------------------------------------------------------------------
def test_ingest_parses_good_files_exactly_and_turns_bad_files_into_error_rows(spark, tmp_path):
    """One row per file; ok rows hold exactly the file's features, bad files an error naming the problem."""
    rng = np.random.default_rng(1)
    good = {}
    for seq_id, n in (("walk_a", 57), ("walk_b", 83)):
        feats = random_walk(rng, n, 30, 0.02).astype(np.float32)
        np.save(tmp_path / f"{seq_id}.npy", feats)
        good[seq_id] = feats
    nan = random_walk(rng, 20, 30, 0.02).astype(np.float32)
    nan[7, 4] = np.nan
    np.save(tmp_path / "walk_nan.npy", nan)
    trunc_dir = tmp_path / "subjects" / "02"
    trunc_dir.mkdir(parents=True)
    shutil.copy(SAMPLE / "subjects/02/02.asf", trunc_dir / "02.asf")
    amc = (SAMPLE / "subjects/02/02_01.amc").read_bytes()
    (trunc_dir / "02_09.amc").write_bytes(amc[: len(amc) // 2 + 37])  # ends in the middle of a frame

    files = [
        ("walk_a", "walk", str(tmp_path / "walk_a.npy")),
        ("walk_b", "walk", str(tmp_path / "walk_b.npy")),
        ("02_01", "02", str(SAMPLE / "subjects/02/02_01.amc")),
        ("walk_nan", "walk", str(tmp_path / "walk_nan.npy")),
        ("02_09", "02", str(trunc_dir / "02_09.amc")),
    ]
    files_df = spark.createDataFrame([(s, 3, subject, src) for s, subject, src in files],
                                     "seq_id string, version int, subject string, source string")
    rows = {r.seq_id: r for r in ingest(files_df, "run-7").collect()}

    assert sorted(rows) == sorted(f[0] for f in files) and len(rows) == len(files)
    expected = good | {"02_01": load_features(SAMPLE / "subjects/02/02_01.amc")}
    assert expected["02_01"].shape == (SAMPLE_FRAMES[trial_id("02_01")], 30)
    for seq_id, subject, source in files:
        r = rows[seq_id]
        assert (r.subject, r.source, r.run_id, r.version) == (subject, source, "run-7", 3)
        data = Path(source).read_bytes()
        assert (r.size, r.mtime_ns) == (len(data), Path(source).stat().st_mtime_ns)
        assert r.sha256 == hashlib.sha256(data).hexdigest()
        if seq_id in expected:
            f = expected[seq_id]
            assert (r.status, r.error, r.n_frames, r.dim) == ("ok", None, f.shape[0], 30)
            got = np.asarray(r.features, dtype=np.float32)
            assert got.shape == (f.size,) and np.array_equal(got, f.reshape(-1))
        else:
            assert (r.status, r.features, r.n_frames, r.dim) == ("error", None, 0, 0)
    assert rows["walk_nan"].error == "walk_nan.npy: frame 7 is not finite"
    assert "02_09.amc" in rows["02_09"].error and "file ends mid-frame" in rows["02_09"].error


def test_a_sequence_too_long_to_join_becomes_an_error_row_and_a_refused_query(tmp_path):
    """At FRAME_LIMIT frames (2.4 h at 120 fps) ingest quarantines the file and a query refuses it;
    one frame fewer passes that check (and meets the next: one feature instead of 30)."""
    from jobs.pipeline.ingest import load_sequence
    from jobs.serving.online import read_query_features
    from wtsj_core.transitions import FRAME_LIMIT

    for n in (FRAME_LIMIT, FRAME_LIMIT - 1):
        np.save(tmp_path / f"long_{n}.npy", np.zeros((n, 1), dtype=np.float32))
    row = load_sequence("long", 1, "long", str(tmp_path / f"long_{FRAME_LIMIT}.npy"), "r1")
    assert (row["status"], row["features"], row["n_frames"]) == ("error", None, 0)
    assert row["error"] == (f"long_{FRAME_LIMIT}.npy: {FRAME_LIMIT:,} frames, "
                            f"more than the {FRAME_LIMIT - 1:,} a sequence may have")
    shorter = load_sequence("long", 1, "long", str(tmp_path / f"long_{FRAME_LIMIT - 1}.npy"), "r1")
    assert shorter["status"] == "error" and "1 features per frame" in shorter["error"]
    with pytest.raises(ValueError, match="more than the"):
        read_query_features(tmp_path / f"long_{FRAME_LIMIT}.npy", npy=True)
    assert len(read_query_features(tmp_path / f"long_{FRAME_LIMIT - 1}.npy", npy=True)[0]) == FRAME_LIMIT - 1


def test_ingest_tasks_write_the_rows_spark_parses_and_the_blocks_of_the_stored_features(spark, tmp_path):
    """The files ingest's tasks write hold, once committed, the rows of the Spark parse (read back
    through Spark's Delta reader) and the blocks of Alg. 5 on the features stored; errors have none."""
    rng = np.random.default_rng(5)
    walks = {f"walk_{k}": random_walk(rng, n, 30, 0.02).astype(np.float32) for k, n in enumerate((64, 150, 99))}
    for seq_id, feats in walks.items():
        np.save(tmp_path / f"{seq_id}.npy", feats)
    (tmp_path / "broken.npy").write_bytes(b"not an npy file")
    files = [(s, 2, "walk", str(tmp_path / f"{s}.npy")) for s in [*walks, "broken"]]
    files += [("02_01", 2, "02", str(SAMPLE / "subjects/02/02_01.amc"))]
    files_df = spark.createDataFrame(files, "seq_id string, version int, subject string, source string")
    out = str(tmp_path / "out")
    written = {"sequences": [], "blocks": []}
    for table, *row in ingest_files(files_df, out, "run-8", delta=0.1).collect():
        written[table].append(tuple(row))
    assert commit_task_files(out, "sequences", written["sequences"], local_arrow([], SEQUENCES).schema) == len(files)
    assert commit_task_files(out, "blocks", written["blocks"], local_arrow([], BLOCKS).schema) > len(walks)
    stored = spark.read.format("delta").load(f"{out}/sequences")
    assert sorted(map(repr, stored.collect())) == sorted(map(repr, ingest(files_df, "run-8").collect()))
    assert stored.schema == spark.createDataFrame([], SEQUENCES).schema
    rows = {r.seq_id: r for r in stored.collect()}
    assert rows["broken"].status == "error"
    got = {}
    for r in spark.read.format("delta").load(f"{out}/blocks").collect():
        assert (r.version, r.delta, r.run_id) == (2, 0.1, "run-8")
        got.setdefault(r.seq_id, []).append(r)
    assert sorted(got) == sorted([*walks, "02_01"])
    for seq_id, blocks in got.items():
        features = np.asarray(rows[seq_id].features, dtype=np.float32).reshape(-1, 30)
        blocks.sort(key=lambda r: r.block_idx)
        expected = naive_summarize(features, 0.1)
        assert len(expected) > 1
        assert [r.block_idx for r in blocks] == list(range(len(expected)))
        assert [(r.start, r.end, r.ref_index) for r in blocks] == expected
        for r in blocks:
            assert np.array_equal(np.asarray(r.ref, dtype=np.float32), features[r.ref_index])


# -- stage 2: summarize ---------------------------------------------------------------------------
def test_summarize_equals_literal_alg5_per_sequence(spark):
    """Blocks (start, end, ref_index, ref) per sequence equal the literal Alg. 5, numbered 0..k-1."""
    rng = np.random.default_rng(2)
    seqs = {f"s{k}": random_walk(rng, n, 30, 0.02).astype(np.float32) for k, n in enumerate((70, 120, 95))}
    df = spark.createDataFrame([sequence_row(s, f) for s, f in seqs.items()], SEQUENCES)
    got = {}
    for r in summarize_sequences(df, 0.1, "r9").collect():
        assert (r.version, r.run_id) == (1, "r9")
        got.setdefault(r.seq_id, []).append(r)

    assert sorted(got) == sorted(seqs)
    for seq_id, P in seqs.items():
        blocks = sorted(got[seq_id], key=lambda r: r.block_idx)
        expected = naive_summarize(P, 0.1)
        assert len(expected) > 3  # several blocks, not one trivial block
        assert [r.block_idx for r in blocks] == list(range(len(expected)))
        assert [(r.start, r.end, r.ref_index) for r in blocks] == expected
        for r in blocks:
            assert r.delta == 0.1
            assert np.array_equal(np.asarray(r.ref, dtype=np.float32), P[r.ref_index])


# -- stage 4: join_pairs --------------------------------------------------------------------------
def test_join_tiles_equals_naive_join_over_every_pair(spark, tmp_path):
    """Connections read via the Delta sequences table equal the BFS reference on every pair, exactly."""
    eps, l, delta = 0.25, 20, 0.1
    rng = np.random.default_rng(5)
    seqs = [random_walk(rng, int(n), 30, 0.02) for n in (130, 170, 150, 190)]
    seqs[1] = plant(rng, seqs[0], seqs[1], 50, 1.2, jitter=0.003)
    seqs[2] = plant(rng, seqs[1], seqs[2], 45, 0.8, jitter=0.003)
    seqs[3] = plant(rng, seqs[0], seqs[3], 60, 1.0, jitter=0.003)
    feats = {f"w_{k}": s.astype(np.float32) for k, s in enumerate(seqs)}
    out = tmp_path / "out"
    # Version 1 of each sequence holds other frames, and a row of another run shadows w_0: the stage
    # must read exactly the versions and runs it is given.
    decoys = [sequence_row(s, np.flip(f, axis=0), version=1) for s, f in feats.items()]
    decoys.append(sequence_row("w_0", feats["w_1"], run_id="zombie", version=2))
    rows = [sequence_row(s, f, version=2) for s, f in feats.items()] + decoys
    append(spark.createDataFrame(rows, SEQUENCES), str(out), "sequences")

    pairs = list(itertools.combinations(sorted(feats), 2))
    # Every sequence in one grid cell: each pair is a candidate.
    cells = spark.createDataFrame([(s, 2, ["0,0,0"]) for s in feats], SEQUENCE_CELLS)
    files, counts = join_tiles(cells, str(out), eps, l, delta, "flood", 2, {"r0"}, "r1")
    files = files.collect()
    assert commit_task_files(str(out), "connections", files, CONNECTIONS_SCHEMA) == sum(f.rows for f in files)
    # The tasks' files, as Spark's own Delta reader sees the commit.
    got_rows = spark.read.format("delta").load(str(out / "connections")).collect()
    totals = counts.totals()
    assert totals["grid"] == len(pairs) and totals["connections"] == len(got_rows)
    assert totals["connectable"] <= totals["refined"] <= totals["passed"] <= len(pairs)

    expected = set()
    for a, b in pairs:
        for p0, p1, q0, q1 in naive_l_eps_join(feats[a], feats[b], eps, l):
            expected.add((a, b, p0, p1, q0, q1))
    assert len({(a, b) for a, b, *_ in expected}) >= 2, "fewer than two pairs connect: test is vacuous"

    assert got_rows and list(got_rows[0].asDict()) == [c.split()[0] for c in CONNECTIONS.split(", ")]
    got = [(r.seq_a, r.seq_b, r.a_start, r.a_end, r.b_start, r.b_end) for r in got_rows]
    assert len(got) == len(set(got)), "duplicate connection rows"
    assert set(got) == expected
    assert totals["connectable"] == len({(a, b) for a, b, *_ in expected})
    # The tasks' counts equal the pre-test and the join run pair by pair, outside Spark.
    from wtsj_core import join_sequences, summarize
    from wtsj_core.blockwise import block_candidates

    summaries = {s: summarize(f.astype(np.float64), delta) for s, f in feats.items()}
    passing = [(a, b) for a, b in pairs if block_candidates(summaries[a], summaries[b], eps, l) is not None]
    refined = [(a, b) for a, b in passing
               if join_sequences(feats[a].astype(np.float64), feats[b].astype(np.float64), eps, l, delta=delta)[1].regions]
    assert (totals["passed"], totals["refined"]) == (len(passing), len(refined)) and len(refined) < len(pairs)
    for r in got_rows:
        a_len, b_len = r.a_end - r.a_start + 1, r.b_end - r.b_start + 1
        assert r.score == min(a_len, b_len) and r.score >= l
        assert r.time_scale == b_len / a_len
        assert (r.eps, r.l, r.delta, r.run_id, r.ver_a, r.ver_b) == (eps, l, delta, "r1", 2, 2)
