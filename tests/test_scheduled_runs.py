"""Runs on a schedule share a results folder: changed, deleted and fixed files; stops anywhere;
deterministic output; foreign and old folders. All on real Spark and real Delta tables.

What a reader sees is read through :mod:`jobs.results` (done runs, current versions), the way
``wtsj query``, the online index and the plots read it.
"""
from __future__ import annotations

import json
import os
import shutil
import signal
import subprocess
import sys
import threading
import time
from pathlib import Path

import numpy as np
import pytest
from deltalake import DeltaTable

from jobs.results_folder.folder_format import FORMAT_NAME, FORMAT_VERSION, MARKER, FolderFormatError
from jobs.pipeline.run import run_all_pairs
from jobs.results import QueryError, has_table, library_ids, read_table, resolve_run
from jobs.serving.online import BlockIndex

from .smooth import plant, random_walk
from .spark_helpers import (delta_versions, expected_connections, job_config, job_connections, library_features,
                            raw_connections)

pytestmark = pytest.mark.processes  # real processes


class HardStop(BaseException):
    """Stops a run where a kill would: no roll-back, nothing cleaned up by the run itself."""


def write_walks(folder, names, seed, length=240):
    """Smooth walks, each with a warped copy of a piece of the previous one (so neighbours connect)."""
    folder.mkdir(parents=True, exist_ok=True)
    rng = np.random.default_rng(seed)
    previous = None
    for name in names:
        walk = random_walk(rng, length + int(rng.integers(0, 60)), 30, 0.012)
        if previous is not None:
            walk = plant(rng, previous, walk, 110, float(rng.uniform(0.85, 1.15)), jitter=0.002)
        np.save(folder / f"{name}.npy", walk.astype(np.float32))
        previous = walk


def visible(spark, out):
    rows = job_connections(spark, out)
    assert len(rows) == len(set(rows)), "a reader sees duplicate connections"
    return set(rows)


def expected(lib):
    return expected_connections(library_features(lib), 0.25, 60)


# -- changed, deleted, fixed files -----------------------------------------------------------
def test_changed_deleted_and_fixed_files_replace_their_connections_at_once(spark, tmp_path):
    lib, out = tmp_path / "lib", tmp_path / "out"
    write_walks(lib, ["w_a", "w_b", "w_c", "w_d"], seed=21)
    bad = np.zeros((80, 30), dtype=np.float32)
    bad[5, 2] = np.nan
    np.save(lib / "w_e.npy", bad)
    first = run_all_pairs(spark, job_config(lib, out))
    assert first.status == "done" and first.sequences_error == 1 and "w_e" in first.errors[0]
    before = visible(spark, out)
    assert before == expected(lib) and {a for a, *_ in before} >= {"w_a", "w_b"}

    # w_b is re-exported with other content, w_c is deleted, w_e is fixed (now a copy of w_d's
    # material, so it connects), w_a is only touched.
    rng = np.random.default_rng(5)
    a = np.load(lib / "w_a.npy").astype(np.float64)
    np.save(lib / "w_b.npy", plant(rng, a, random_walk(rng, 260, 30, 0.012), 120, 1.1, 0.002).astype(np.float32))
    os.unlink(lib / "w_c.npy")
    np.save(lib / "w_e.npy", np.load(lib / "w_d.npy")[20:200])
    os.utime(lib / "w_a.npy", ns=(time.time_ns(), time.time_ns() + 10**9))
    after_expected = expected(lib)
    assert after_expected != before

    seen, stop = [], threading.Event()

    def reader():  # a reader polling while the run works: it must only ever see before or after
        while not stop.is_set():
            try:
                seen.append(frozenset(job_connections(spark, out)))
            except Exception as exc:  # a failed read is not "before" or "after": the assertion below shows it
                seen.append(exc)
            stop.wait(0.05)

    watcher = threading.Thread(target=reader)
    watcher.start()
    try:
        second = run_all_pairs(spark, job_config(lib, out))
    finally:
        stop.set()
        watcher.join()
    after = visible(spark, out)
    assert second.status == "done" and second.sequences_error == 0
    assert second.sequences_new == 2 and second.sequences_total == 4  # w_b and w_e at new versions
    assert after == after_expected
    assert seen and set(seen) <= {frozenset(before), frozenset(after)}, "a reader saw a half-replaced state"

    params = resolve_run(out)
    assert library_ids(out, params) == ["w_a", "w_b", "w_d", "w_e"]
    assert BlockIndex.load(out).seq_ids == ["w_a", "w_b", "w_d", "w_e"]
    with pytest.raises(QueryError, match="'w_c' was removed from the library"):
        from jobs.serving.query import connectable_sequences

        connectable_sequences(out, "w_c")
    versions = read_table(out, "sequences", columns=["seq_id", "version", "status"])
    got = {(r.seq_id, r.version, r.status) for r in versions.itertuples()}
    assert {("w_b", 2, "ok"), ("w_c", 2, "removed"), ("w_e", 2, "ok"), ("w_e", 1, "error")} <= got
    assert not any(s == "w_a" and v == 2 for s, v, _ in got)  # touched, same content: not re-read

    commits = delta_versions(out)
    os.utime(lib / "w_d.npy")  # touched again, same content
    assert run_all_pairs(spark, job_config(lib, out)).status == "nothing new"
    assert delta_versions(out) == commits

    write_walks(tmp_path / "back", ["w_c"], seed=8)
    shutil.copy(tmp_path / "back" / "w_c.npy", lib / "w_c.npy")  # a deleted file comes back
    assert run_all_pairs(spark, job_config(lib, out)).status == "done"
    assert visible(spark, out) == expected(lib)
    assert "w_c" in library_ids(out, resolve_run(out))


# -- stopped anywhere ------------------------------------------------------------------------------
def stop_at(target):
    """A checkpoint callback that stops the run at ``target`` = (point, n): the n-th time it passes
    ``point`` after its recovery step (n = 0 means inside the recovery step)."""
    point, nth = target
    seen = {"recovered": False, "count": 0}

    def checkpoint(name):
        if name == "after-recovery":
            seen["recovered"] = True
        if name != point or (nth == 0) == seen["recovered"]:
            return
        seen["count"] += 1
        if nth == 0 or seen["count"] == nth:
            raise HardStop(f"{point} #{nth}")

    return checkpoint


def test_a_run_passes_its_points_in_order_with_the_started_row_committed_before_any_other_append(spark, tmp_path):
    # The 'started' row commits on its own thread while ingest parses; nothing else may be
    # appended before that commit, so the points a run passes keep the order of a serial run.
    lib, out = tmp_path / "lib", tmp_path / "out"
    write_walks(lib, ["o_a", "o_b", "o_c"], seed=5)
    passed = []

    def record(point):
        if point == "before-append:runs" and point not in passed:
            time.sleep(3)  # a slow first commit: ingest finishes long before it
        passed.append(point)

    assert run_all_pairs(spark, job_config(lib, out), checkpoint=record, log=lambda line: None).status == "done"
    appends = [f"{side}-append:{table}" for table in ("runs", "sequences") for side in ("before", "after")]
    assert passed == ["after-recovery", *appends, "after-ingest", "before-append:blocks", "after-append:blocks",
                      "after-summarize", "after-grid", "before-append:connections", "after-append:connections",
                      "after-join", "before-append:joined", "after-append:joined", "before-append:runs",
                      "after-append:runs", "before-publish"]


# Where a run may stop, one point per state the files can be in: the run's commits are the only
# changes on disk, so stopping anywhere between two commits (e.g. after-append:sequences,
# after-ingest and before-append:blocks) leaves the same files; these points cover every
# pair of neighbouring commits of a run that ingests new, changed and removed files, plus a stop
# inside the recovery step (after the dead run's 'aborted' row).
# Stops in the middle of an append (data files written, no commit) are real kills, below.
RUN_POINTS = [
    ("after-recovery", 1),  # nothing written yet
    ("after-append:runs", 1),  # the 'started' row
    ("after-append:runs", 0),  # recovery of that run: its 'aborted' row (its rows stay until a run finishes)
    ("after-append:sequences", 1), ("after-append:blocks", 1),  # after-summarize, after-grid: same files
    ("after-append:connections", 1), ("after-append:joined", 1),
    ("after-append:runs", 2),  # the 'done' row: from here on the run counts
]


def test_runs_stopped_at_every_point_leave_nothing_visible_and_the_next_run_finishes(spark, tmp_path):
    # One folder, a chain of runs: each dies at the next point (the next one rolls it back first).
    # Readers see the last finished state throughout, and the end equals one clean run, which
    # equals a second clean run (the output is deterministic).
    lib, out = tmp_path / "lib", tmp_path / "out"
    write_walks(lib, ["v_a", "v_b", "v_c"], seed=31)
    assert run_all_pairs(spark, job_config(lib, out)).status == "done"
    settled = visible(spark, out)
    # A new file, a deleted one and a changed one, the new and the changed sharing v_c's motion.
    rng = np.random.default_rng(32)
    c = np.load(lib / "v_c.npy").astype(np.float64)
    for name in ("v_d", "v_b"):
        walk = plant(rng, c, random_walk(rng, 250, 30, 0.012), 120, float(rng.uniform(0.9, 1.1)), 0.002)
        np.save(lib / f"{name}.npy", walk.astype(np.float32))
    os.unlink(lib / "v_a.npy")

    refs = []
    for name in ("clean1", "clean2"):
        assert run_all_pairs(spark, job_config(lib, tmp_path / name)).status == "done"
        table = read_table(tmp_path / name, "connections").drop(columns=["run_id"])
        refs.append(table.sort_values(list(table.columns)).reset_index(drop=True))
    assert refs[0].equals(refs[1]) and len(refs[0]) > 0  # two clean runs: identical connections tables
    final = visible(spark, tmp_path / "clean1")
    assert final == expected(lib) and final != settled

    for target in RUN_POINTS:
        try:
            run_all_pairs(spark, job_config(lib, out), checkpoint=stop_at(target), log=lambda line: None)
            pytest.fail(f"the run never reached {target}")
        except HardStop:
            pass
        now = visible(spark, out)
        finished = target == ("after-append:runs", 2)  # stopped only after its done row
        assert now == (final if finished else settled), target
        if finished:
            break
    last = run_all_pairs(spark, job_config(lib, out))
    assert last.status == "nothing new"
    assert visible(spark, out) == final
    assert final <= set(raw_connections(spark, out))
    log = read_table(out, "runs", columns=["run_id", "status"])
    statuses = log.groupby("run_id").status.apply(lambda s: tuple(sorted(s)))
    done_runs = [r for r, s in statuses.items() if "done" in s and "aborted" not in s]
    assert len(done_runs) == 2  # the first run and the one stopped only after its done row
    dead = [r for r, s in statuses.items() if s == ("started",)]
    assert dead == [], "a run without an end is left in the log"


# -- foreign and old folders --------------------------------------------------------------------
def test_foreign_and_other_version_folders_are_refused_in_one_line(spark, tmp_path, cli):
    lib = tmp_path / "lib"
    write_walks(lib, ["u_a", "u_b"], seed=41)
    foreign = tmp_path / "foreign"
    foreign.mkdir()
    (foreign / "report.csv").write_text("a,b\n")
    with pytest.raises(FolderFormatError, match="not empty and is not a results folder"):
        run_all_pairs(spark, job_config(lib, foreign))
    old = tmp_path / "old"
    old.mkdir()
    (old / MARKER).write_text('{"format": "wtsj-results", "version": 1}')
    for argv in (["all-pairs", "--library", lib, "--out", old], ["query", "u_a", "--out", old]):
        code, out, err = cli(*argv)
        assert code == 1 and len(err.strip().splitlines()) == 1 and "results format version 1" in err, err
    code, out, err = cli("query", "u_a", "--out", foreign)
    assert code == 1 and "not a results folder of wtsj all-pairs" in err and "Traceback" not in err


# -- real processes: kill -9 in the middle of appends, and overlapping runs ---------------------------
REPO = Path(__file__).resolve().parents[1]


def _start(argv, log):
    return subprocess.Popen([sys.executable, *argv], cwd=REPO, stdout=log, stderr=subprocess.STDOUT,
                            start_new_session=True)


def _wait_for(path, procs, seconds=300):
    deadline = time.monotonic() + seconds
    while not path.exists():
        assert time.monotonic() < deadline, f"{path.name} never appeared"
        assert all(p.poll() is None for p in procs) or path.exists(), "a process ended too early"
        time.sleep(0.1)


def _wait_for_text(path, text, procs, seconds=120):
    deadline = time.monotonic() + seconds
    while text not in path.read_text(encoding="utf-8", errors="replace"):
        assert time.monotonic() < deadline, f"{path.name} never said {text!r}"
        assert all(p.poll() is None for p in procs), f"a process ended before {path.name} said {text!r}"
        time.sleep(0.1)


def _kill(proc):
    try:
        os.killpg(proc.pid, signal.SIGKILL)
    except ProcessLookupError:
        pass
    proc.wait()


def test_kill_9_in_the_middle_of_appends_leaves_nothing_visible(spark, tmp_path):
    # Two victims at once (one per folder): each kills its own process group with SIGKILL as soon
    # as the first data file of the append appears, before the append commits.
    lib = tmp_path / "lib"
    write_walks(lib, ["k_a", "k_b", "k_c"], seed=51)
    points = ("sequences", "connections")
    procs, markers = [], []
    for table in points:
        marker = tmp_path / f"killed-{table}"
        with open(tmp_path / f"{table}.log", "w") as log:
            procs.append(_start(["-m", "tests.fault_runner", "--point", f"during-append:{table}", "--marker",
                                 str(marker), "--library", str(lib), "--out", str(tmp_path / table)], log))
        markers.append(marker)
    try:
        for proc in procs:
            proc.wait(timeout=300)
    finally:
        for proc in procs:
            _kill(proc)
    want = expected(lib)
    for table, proc, marker in zip(points, procs, markers):
        out = tmp_path / table
        assert proc.returncode == -signal.SIGKILL and marker.exists(), (table, proc.returncode)
        files = set((out / table).glob("*.parquet"))
        committed = {out / table / f for f in DeltaTable(str(out / table)).files()} if has_table(out, table) else set()
        assert files - committed, f"no uncommitted data file in {table}: the kill came too late"
        assert job_connections(spark, out, finished=False) == []  # nothing finished: readers see nothing
        summary = run_all_pairs(spark, job_config(lib, out, lease_timeout=1, wait=30))
        assert summary.status == "done" and visible(spark, out) == want and want
        log = read_table(out, "runs", columns=["run_id", "status"])
        ends = log.groupby("run_id").status.apply(lambda s: tuple(sorted(s)))
        assert sorted(ends) == [("aborted", "started"), ("done", "started")]


def test_overlapping_runs_on_one_folder_never_hurt_each_other(spark, tmp_path):
    # A works; B starts meanwhile and is refused at once (exit 75, one line); C starts meanwhile
    # with --wait and runs when A is done (nothing new). The end equals one clean run. A is paused
    # (SIGSTOP, so it stays alive and holds its lease) until B and C have met its lease: a fast A
    # would otherwise end before C got to look.
    lib, out = tmp_path / "lib", tmp_path / "out"
    write_walks(lib, ["o_a", "o_b", "o_c", "o_d"], seed=61)
    cmd = ["-m", "jobs.cli", "all-pairs", "--library", str(lib), "--out", str(out), "--master", "local[1]"]
    logs = {name: open(tmp_path / f"{name}.log", "w+") for name in "ABC"}
    a = _start(cmd, logs["A"])
    try:
        _wait_for(out / "_lease.json", [a])
        os.killpg(a.pid, signal.SIGSTOP)
        b = _start(cmd, logs["B"])
        c = _start(cmd + ["--wait", "600"], logs["C"])
        assert b.wait(timeout=120) == 75
        _wait_for_text(tmp_path / "C.log", "waiting", [c])
        assert a.poll() is None, "A ended before B and C met its lease: the overlap was not tested"
        os.killpg(a.pid, signal.SIGCONT)
        assert a.wait(timeout=600) == 0 and c.wait(timeout=600) == 0
    finally:
        for proc in [a] + [p for p in locals().values() if isinstance(p, subprocess.Popen)]:
            _kill(proc)
    text = {}
    for name, log in logs.items():
        log.seek(0)
        text[name] = log.read()
        log.close()
    b_errors = [line for line in text["B"].splitlines() if line.startswith("wtsj:")]
    assert len(b_errors) == 1 and "is busy: run" in b_errors[0] and "exit 75" in b_errors[0], text["B"]
    assert "Traceback" not in text["B"]
    assert "waiting" in text["C"] and "nothing new" in text["C"], text["C"]
    assert visible(spark, out) == expected(lib)
    assert len(raw_connections(spark, out)) == len(expected(lib))  # nothing duplicated, nothing left over
    log = read_table(out, "runs", columns=["run_id", "status"])
    assert sorted(log.status) == ["done", "started"]  # one run did the work; C found nothing new


def test_plan_ingest_decides_by_size_mtime_then_content(tmp_path):
    import pandas as pd

    from jobs.results_folder.file_identity import file_sha256, file_stat
    from jobs.pipeline.run import plan_ingest

    for name, text in (("same", b"a"), ("touched", b"b"), ("changed", b"c"), ("fixed", b"d"), ("new", b"e"),
                       ("back", b"f")):
        (tmp_path / f"{name}.npy").write_bytes(text)
    listed = {p.stem: str(p) for p in tmp_path.glob("*.npy")}
    stats = {s: file_stat(p) for s, p in listed.items()}
    known = {  # seq_id -> (version, status, size, mtime_ns, sha256) as the last done runs saw it
        "same": (1, "ok", *stats["same"], file_sha256(listed["same"])),
        "touched": (2, "ok", stats["touched"][0], stats["touched"][1] - 5, file_sha256(listed["touched"])),
        "changed": (1, "ok", stats["changed"][0], stats["changed"][1] - 5, "0" * 64),
        "fixed": (1, "error", stats["fixed"][0] + 3, stats["fixed"][1] - 5, "1" * 64),
        "back": (3, "removed", -1, -1, None),
        "gone": (1, "ok", 10, 10, "2" * 64),
    }
    current = pd.DataFrame(
        [(s, v, st, listed.get(s, f"/x/{s}.npy"), size, mt, sha) for s, (v, st, size, mt, sha) in known.items()],
        columns=["seq_id", "version", "status", "source", "size", "mtime_ns", "sha256"]).set_index("seq_id")
    rows = pd.DataFrame({"seq_id": ["changed", "changed", "gone"], "version": [1, 4, 1]})  # v4: an aborted run's
    to_ingest, removed = plan_ingest(listed, stats, current, rows)
    assert [(s, v) for s, v, _, _ in to_ingest] == [("back", 4), ("changed", 5), ("fixed", 2), ("new", 1)]
    assert [(s, v) for s, v, _ in removed] == [("gone", 2)]


def test_a_failing_append_rolls_the_run_back_and_ends_in_one_line(spark, tmp_path, cli):
    # The joined table's path is taken by a plain file: that append, the run's last but its done
    # row, fails after the sequences, blocks and connections have been committed.
    lib, out = tmp_path / "lib", tmp_path / "out"
    write_walks(lib, ["f_a", "f_b"], seed=71)
    out.mkdir()
    (out / MARKER).write_text(json.dumps({"format": FORMAT_NAME, "version": FORMAT_VERSION}))
    (out / "joined").write_text("not a table")
    code, stdout, err = cli("all-pairs", "--library", lib, "--out", out)
    lines = err.strip().splitlines()
    assert code == 1 and len(lines) == 1 and lines[0].startswith("wtsj: the run failed: "), err
    assert "nothing it wrote is visible" in lines[0] and "Traceback" not in err
    log = read_table(out, "runs", columns=["run_id", "status"])
    assert sorted(log.status) == ["aborted", "started"] and len(set(log.run_id)) == 1
    assert job_connections(spark, out, finished=False) == [] and not (out / "_lease.json").exists()
    assert read_table(out, "sequences", columns=["run_id"]).empty  # its rows were deleted too
    assert read_table(out, "connections", columns=["run_id"]).empty  # committed, then deleted
