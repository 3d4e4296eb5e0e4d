"""The current answer as plain Parquet (``OUT/current/``): what ``jobs.results`` answers, switched whole.

Read as a plain Parquet reader would: DuckDB ``read_parquet``, ``pandas.read_parquet`` and Spark's
``read.parquet``, each compared with :func:`jobs.results.library_connections`, which reads the
Delta tables through their log and the runs table.
"""
from __future__ import annotations

import json
import os
import signal
import subprocess
import sys
import time
from pathlib import Path

import duckdb
import pandas as pd
import pytest

from jobs.pipeline.current import KEEP, is_current, read_pointer
from jobs.pipeline.run import run_all_pairs
from jobs.results import library_connections, library_state, read_table, resolve_run

from .spark_helpers import growing_library, job_config

REPO = Path(__file__).resolve().parents[1]
KEY = ["eps", "l", "delta", "seq_a", "seq_b", "a_start", "a_end", "b_start", "b_end"]


def _expected(out) -> tuple[pd.DataFrame, pd.DataFrame]:
    """Every parameter set's connections and the sequences, from the Delta tables."""
    frames = []
    runs = read_table(out, "runs", columns=["eps", "l", "delta", "status"])
    for row in runs[runs.status == "done"].drop_duplicates(["eps", "l", "delta"]).itertuples():
        params = resolve_run(out, row.eps, row.l, row.delta)
        frames.append(library_connections(out, params).assign(eps=params.eps, l=params.l, delta=params.delta))
    conns = pd.concat(frames, ignore_index=True)
    state = library_state(out).current.reset_index()
    return _sorted(conns), state.sort_values("seq_id", ignore_index=True)


def _sorted(conns: pd.DataFrame) -> pd.DataFrame:
    return conns[KEY + ["score", "time_scale", "family", "representative"]].sort_values(KEY, ignore_index=True)


def _duckdb(out) -> tuple[pd.DataFrame, pd.DataFrame]:
    conns = duckdb.sql(f"select * from read_parquet('{out}/current/connections/*.parquet')").df()
    seqs = duckdb.sql(f"select * from read_parquet('{out}/current/sequences/*.parquet') order by seq_id").df()
    return _sorted(conns), seqs


def _same(got: pd.DataFrame, want: pd.DataFrame) -> None:
    pd.testing.assert_frame_equal(got.reset_index(drop=True), want.reset_index(drop=True), check_dtype=False)


def test_plain_parquet_readers_see_exactly_the_answer_of_the_results_readers(spark, tmp_path):
    full, grow, add_rest = growing_library(tmp_path, 5, seed=11, first=3)
    out = tmp_path / "out"
    assert run_all_pairs(spark, job_config(grow, out)).status == "done"
    want_conns, want_seqs = _expected(out)
    assert len(want_conns) > 0
    got_conns, got_seqs = _duckdb(out)
    _same(got_conns, want_conns)
    _same(got_seqs[want_seqs.columns], want_seqs)
    _same(_sorted(pd.read_parquet(out / "current" / "connections")), want_conns)
    spark_rows = spark.read.parquet(str(out / "current" / "connections")).toPandas()
    _same(_sorted(spark_rows), want_conns)
    # A second parameter set in the same folder: the answer holds both.
    assert run_all_pairs(spark, job_config(grow, out, l=50)).status == "done"
    want_conns, _ = _expected(out)
    assert set(want_conns.l) == {50, 60}
    _same(_duckdb(out)[0], want_conns)
    # A second run changes the answer: the readers follow, and old versions are pruned.
    add_rest()
    (grow / "walk_00.npy").unlink()
    assert run_all_pairs(spark, job_config(grow, out)).status == "done"
    want_conns, want_seqs = _expected(out)
    got_conns, got_seqs = _duckdb(out)
    _same(got_conns, want_conns)
    _same(got_seqs[want_seqs.columns], want_seqs)
    assert "removed" in set(got_seqs.status)
    assert len(list((out / "_current").iterdir())) == KEEP
    assert read_pointer(out)["rows"] == {"connections": len(want_conns), "sequences": len(want_seqs)}


def test_a_reader_polling_during_a_run_sees_the_before_or_the_after(spark, tmp_path):
    full, grow, add_rest = growing_library(tmp_path, 6, seed=12, first=3)
    out = tmp_path / "out"
    assert run_all_pairs(spark, job_config(grow, out)).status == "done"
    before = len(_duckdb(out)[0])
    log = tmp_path / "seen.jsonl"
    poller = subprocess.Popen([sys.executable, "-c", _POLLER, str(out), str(log)], cwd=REPO)
    try:
        add_rest()
        assert run_all_pairs(spark, job_config(grow, out)).status == "done"
        time.sleep(1.0)
    finally:
        poller.send_signal(signal.SIGTERM)
        poller.wait(timeout=30)
    after = len(_duckdb(out)[0])
    seen = [json.loads(line) for line in log.read_text().splitlines()]
    assert after > before and len(seen) > 5
    assert {s["rows"] for s in seen} <= {before, after}, f"a reader saw a mix or an error: {seen[:3]}"
    assert seen[0]["rows"] == before and seen[-1]["rows"] == after


# Reads the current answer with DuckDB as fast as it can, one JSON line per read.
_POLLER = r"""
import json, signal, sys, duckdb
out, log = sys.argv[1], sys.argv[2]
signal.signal(signal.SIGTERM, lambda *a: sys.exit(0))
with open(log, "a") as sink:
    while True:
        try:
            rows = duckdb.sql(f"select count(*) from read_parquet('{out}/current/connections/*.parquet')").fetchall()[0][0]
            seqs = duckdb.sql(f"select count(*) from read_parquet('{out}/current/sequences/*.parquet')").fetchall()[0][0]
        except duckdb.Error as exc:
            sink.write(json.dumps({"rows": -1, "error": str(exc)[:200]}) + "\n")
            continue
        sink.write(json.dumps({"rows": int(rows), "sequences": int(seqs)}) + "\n")
        sink.flush()
"""


@pytest.mark.processes
def test_a_run_killed_before_it_published_is_published_by_the_next_run(spark, tmp_path):
    full, grow, add_rest = growing_library(tmp_path, 4, seed=13, first=2)
    out = tmp_path / "out"
    assert run_all_pairs(spark, job_config(grow, out)).status == "done"
    add_rest()
    marker = tmp_path / "paused"
    killed = subprocess.Popen([sys.executable, "-m", "tests.fault_runner", "--point", "before-publish", "--marker",
                               str(marker), "--library", str(grow), "--out", str(out)], cwd=REPO,
                              start_new_session=True)
    try:
        deadline = time.monotonic() + 300
        while not marker.exists():
            assert killed.poll() is None and time.monotonic() < deadline
            time.sleep(0.2)
    finally:
        os.killpg(killed.pid, signal.SIGKILL)
        killed.wait()
    assert not is_current(out)  # its done row is committed, its answer not yet published
    summary = run_all_pairs(spark, job_config(grow, out))
    assert summary.status == "nothing new"
    assert is_current(out)
    want_conns, _ = _expected(out)
    _same(_duckdb(out)[0], want_conns)


@pytest.mark.processes
def test_exit_statuses_survive_an_abort_at_interpreter_exit(sample_results, tmp_path):
    # An exit handler that aborts stands for a native library that aborts at exit: the status the
    # command decided must still be the process's.
    script = ("import atexit, os, sys; atexit.register(os.abort); from jobs.cli import run; "
              "sys.argv = ['wtsj'] + sys.argv[1:]; run()")
    cases = [(["runs", "--out", sample_results], 0), (["query", "02_01", "--out", sample_results, "--format", "json"], 0),
             (["query", "no_such_sequence", "--out", sample_results], 1), (["query", "--no-such-option"], 2),
             (["runs", "--out", tmp_path / "missing"], 1)]
    for argv, status in cases:
        done = subprocess.run([sys.executable, "-c", script, *map(str, argv)], cwd=REPO, capture_output=True,
                              text=True, timeout=300)
        assert done.returncode == status, (argv, done.returncode, done.stderr[-500:])
        if status == 0:
            assert done.stdout.strip(), argv
        else:
            assert "Traceback" not in done.stderr
