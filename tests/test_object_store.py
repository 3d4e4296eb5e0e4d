"""Results and libraries on S3, against a real S3 server (moto in its own process on 127.0.0.1).

The job runs as the ``wtsj`` program in its own process (Spark with Hadoop's S3A connector); the
readers (delta-rs, boto3, pyarrow) talk HTTP to the same server. Every answer is compared with
the same run into a local folder.
"""
from __future__ import annotations

import json
import os
import signal
import subprocess
import sys
import time
import uuid
from pathlib import Path

import pandas as pd
import pytest

from jobs.results import library_connections, library_state, resolve_run
from jobs.results_folder.lease import LeaseBusy, LeaseLost, acquire, read_holder
from jobs.runtime import s3
from jobs.runtime.config import DEFAULT_CONFIG
from jobs.runtime.storage import bucket_and_key, current_settings, use_settings

from .mocap_helpers import SAMPLE

pytestmark = pytest.mark.processes
REPO = Path(__file__).resolve().parents[1]


@pytest.fixture
def store(s3_server, monkeypatch):
    """This process talks to the test server: its credentials and endpoint in the environment."""
    for key, value in s3_server.environment().items():
        monkeypatch.setenv(key, value)
    use_settings(None)
    yield s3_server
    use_settings(None)


def _prefix(store, name: str) -> str:
    bucket = store.bucket("wtsj-tests")
    return f"s3a://{bucket}/{name}-{uuid.uuid4().hex[:8]}"


def _config(tmp_path, store) -> Path:
    """A config file whose [storage] section names the server (the job reads no AWS_ENDPOINT_URL)."""
    text = DEFAULT_CONFIG.read_text()
    text = text.replace('endpoint = ""', f'endpoint = "{store.endpoint}"').replace("path_style = false",
                                                                                  "path_style = true")
    path = tmp_path / "s3.toml"
    path.write_text(text)
    return path


def _job_env(store) -> dict:
    env = {**os.environ, **store.environment()}
    env.pop("AWS_ENDPOINT_URL")  # the config's [storage] section says where the server is
    return env


def _wtsj(store, *argv, timeout=600) -> subprocess.CompletedProcess:
    return subprocess.run([sys.executable, "-m", "jobs.cli", *map(str, argv)], cwd=REPO, env=_job_env(store),
                          capture_output=True, text=True, timeout=timeout)


def _answer(out) -> tuple[pd.DataFrame, pd.DataFrame]:
    params = resolve_run(out)
    conns = library_connections(out, params).sort_values(["seq_a", "seq_b", "a_start", "b_start", "a_end", "b_end"])
    state = library_state(out).current[["version", "status", "error", "source_frames"]]
    return conns.reset_index(drop=True), state


def _same_answer(s3_out, local_out, versions: bool = True) -> None:
    """The same connections and sequence states (version numbers too, unless a killed run used some)."""
    got, want = _answer(s3_out), _answer(local_out)
    pd.testing.assert_frame_equal(got[0], want[0])
    columns = list(want[1].columns) if versions else [c for c in want[1].columns if c != "version"]
    pd.testing.assert_frame_equal(got[1][columns], want[1][columns])


def test_conditional_puts_refuse_a_second_create_and_a_stale_replace(store):
    settings = current_settings()
    bucket, key = bucket_and_key(_prefix(store, "cond"), "object")
    first = s3.put(settings, bucket, key, b"1", if_none_match=True)
    assert first is not None
    assert s3.put(settings, bucket, key, b"2", if_none_match=True) is None  # 412 PreconditionFailed
    second = s3.put(settings, bucket, key, b"3", if_match=first)
    assert second is not None and second != first
    assert s3.put(settings, bucket, key, b"4", if_match=first) is None  # stale ETag
    assert s3.get(settings, bucket, key) == (b"3", second)


def test_delta_rs_creates_appends_and_reads_a_table_with_the_storage_options(store):
    import pyarrow as pa
    from deltalake import DeltaTable, write_deltalake

    from jobs.runtime.storage import delta_location

    uri, options = delta_location(_prefix(store, "delta"), "t")
    assert uri.startswith("s3://") and options["conditional_put"] == "etag"
    write_deltalake(uri, pa.table({"x": pa.array([1, 2], pa.int64())}), storage_options=options)
    write_deltalake(uri, pa.table({"x": pa.array([3], pa.int64())}), mode="append", storage_options=options)
    table = DeltaTable(uri, storage_options=options)
    assert table.version() == 1
    assert sorted(table.to_pyarrow_table(engine="datafusion").column("x").to_pylist()) == [1, 2, 3]


def test_the_lease_on_s3_is_exclusive_renewed_released_and_taken_from_the_dead(store):
    out = _prefix(store, "lease")
    held = acquire(out, "run-a", timeout=60)
    with pytest.raises(LeaseBusy, match="run-a"):
        acquire(out, "run-b", timeout=60)
    bucket, key = bucket_and_key(out, "_lease.json")
    before = s3.get(current_settings(), bucket, key)[1]
    held.renew()
    assert s3.get(current_settings(), bucket, key)[1] != before  # a renewal is a new version
    held.check()
    held.release()
    assert read_holder(out) is None
    again = acquire(out, "run-c", timeout=60)
    # A holder on this host whose process is gone is dead at once: its lease is taken over.
    dead = subprocess.run([sys.executable, "-c", "import os; print(os.getpid())"], capture_output=True, text=True)
    info = json.loads(s3.get(current_settings(), bucket, key)[0])
    etag = s3.get(current_settings(), bucket, key)[1]
    s3.put(current_settings(), bucket, key, json.dumps({**info, "run_id": "run-dead",
                                                        "pid": int(dead.stdout)}).encode(), if_match=etag)
    with pytest.raises(LeaseLost):
        again.check()  # run-c's lease was replaced: it stops at its next checkpoint
    taker = acquire(out, "run-d", timeout=60)
    assert taker.broke is not None and taker.broke.run_id == "run-dead"
    taker.release()


def test_a_lease_not_renewed_for_its_timeout_is_taken_over(store):
    out = _prefix(store, "stale")
    bucket, key = bucket_and_key(out, "_lease.json")
    other_host = {"run_id": "run-far", "host": "elsewhere", "boot_id": "x", "pid_ns": "y", "pid": 1,
                  "pid_start": "1", "timeout": 1.0}
    s3.put(current_settings(), bucket, key, json.dumps(other_host).encode(), if_none_match=True)
    with pytest.raises(LeaseBusy, match="run-far"):
        acquire(out, "run-near", timeout=60)  # first sight: unchanged for 0 s
    time.sleep(1.3)
    taker = acquire(out, "run-near", timeout=60)
    assert taker.broke.run_id == "run-far" and "not renewed" in taker.broke.reason
    taker.release()


def test_the_job_on_s3_equals_the_local_run_and_the_readers_read_it(store, tmp_path, sample_results, cli):
    out = _prefix(store, "sample")
    config = _config(tmp_path, store)
    run = _wtsj(store, "all-pairs", "--config", config, "--library", SAMPLE, "--out", out)
    assert run.returncode == 0, run.stderr
    assert "done" in run.stdout
    _same_answer(out, sample_results)
    # Credentials never reach the results folder, the runs table or the output.
    secret = store.environment()["AWS_SECRET_ACCESS_KEY"]
    bucket, prefix = bucket_and_key(out)
    for item in s3.list_objects(current_settings(), bucket, prefix + "/"):
        if item.key.endswith((".json", ".log")):
            assert secret not in s3.get(current_settings(), bucket, item.key)[0].decode()
    assert secret not in run.stdout + run.stderr
    # The readers: wtsj runs and wtsj query in their own processes, the online index here.
    listing = _wtsj(store, "runs", "--out", out, "--config", config)
    assert listing.returncode == 0 and " done " in listing.stdout, listing.stderr
    lost = _wtsj(store, "runs", "--out", out)  # no [storage] section, no AWS_ENDPOINT_URL: Amazon's S3, unreachable
    assert lost.returncode == 1 and lost.stderr.startswith("wtsj: S3 ") and "Traceback" not in lost.stderr
    assert len(lost.stderr.strip().splitlines()) == 1
    remote = _wtsj(store, "query", "02_01", "--out", out, "--format", "json", "--config", config)
    code, local, _ = cli("query", "02_01", "--out", sample_results, "--format", "json")
    assert remote.returncode == 0 == code, remote.stderr
    assert json.loads(remote.stdout) == json.loads(local)
    from jobs.serving.online import BlockIndex

    index = BlockIndex.load(out)
    assert index.seq_ids == BlockIndex.load(sample_results).seq_ids
    # The current answer as plain Parquet: the pointer names whole files; pyarrow reads them.
    import pyarrow.fs as pafs
    import pyarrow.parquet as pq

    pointer = json.loads(s3.get(current_settings(), *bucket_and_key(out, "current.json"))[0])
    fs = pafs.S3FileSystem(endpoint_override=store.endpoint, scheme="http", region="us-east-1",
                           access_key=store.environment()["AWS_ACCESS_KEY_ID"], secret_key=secret)
    table = pq.read_table(pointer["connections"].removeprefix("s3://"), filesystem=fs).to_pandas()
    want = library_connections(sample_results, resolve_run(sample_results))
    assert len(table) == len(want) == pointer["rows"]["connections"]
    pd.testing.assert_frame_equal(
        table.drop(columns=["eps", "l", "delta"]).sort_values(list(want.columns)).reset_index(drop=True),
        want.sort_values(list(want.columns)).reset_index(drop=True))


    # The browser report follows the results to S3: the same data as the local folder's report.
    from jobs.report.site import build_report

    remote_site, local_site = tmp_path / "remote-report", tmp_path / "local-report"
    made = _wtsj(store, "report", "--out", out, "-o", remote_site, "--config", config)
    assert made.returncode == 0, made.stderr
    build_report(sample_results, local_site)
    for name in ("data/tiles/0-1.js", "pairs/0-1/family0_02_01_to_02_02.amc"):
        assert (remote_site / name).read_bytes() == (local_site / name).read_bytes(), name
    remote_library, local_library = (_library_js(site) for site in (remote_site, local_site))
    for key in ("sequences", "pairs", "order", "featured", "quarantined"):
        assert remote_library[key] == local_library[key], key


def _library_js(site) -> dict:
    text = (site / "data" / "library.js").read_text()
    return json.loads(text[len("WTSJ.library("):text.rindex(");")])


def test_an_overlapping_run_exits_75_and_a_killed_run_is_rolled_back(store, tmp_path, sample_results):
    out = _prefix(store, "killed")
    config = _config(tmp_path, store)
    marker = tmp_path / "paused"
    first = subprocess.Popen(
        [sys.executable, "-m", "tests.fault_runner", "--point", "after-ingest", "--marker", marker,
         "--library", SAMPLE, "--out", out, "--config", config], cwd=REPO, env=_job_env(store),
        stdout=subprocess.PIPE, stderr=subprocess.STDOUT, start_new_session=True)
    try:
        deadline = time.monotonic() + 400
        while not marker.exists():
            assert first.poll() is None, first.stdout.read().decode()[-2000:]
            assert time.monotonic() < deadline, "the first run never reached its pause"
            time.sleep(0.2)
        second = _wtsj(store, "all-pairs", "--config", config, "--library", SAMPLE, "--out", out)
        assert second.returncode == 75, second.stderr
        assert "busy" in second.stderr
    finally:
        os.killpg(first.pid, signal.SIGKILL)  # kill -9, mid-run: its sequences are committed already
        first.wait()
    rerun = _wtsj(store, "all-pairs", "--config", config, "--library", SAMPLE, "--out", out)
    assert rerun.returncode == 0, rerun.stderr
    assert "rolled back unfinished runs" in rerun.stdout
    _same_answer(out, sample_results, versions=False)  # the killed run's versions stay used


def test_a_library_on_s3_is_joined_as_the_local_one(store, tmp_path, sample_results):
    library = _prefix(store, "library")
    bucket, prefix = bucket_and_key(library)
    assert store.upload_folder(SAMPLE, bucket, prefix) >= 4
    s3.put(current_settings(), bucket, f"{prefix}/.hidden/x.bvh", b"not listed")
    out = tmp_path / "from-s3"
    config = _config(tmp_path, store)
    run = _wtsj(store, "all-pairs", "--config", config, "--library", library, "--out", out)
    assert run.returncode == 0, run.stderr
    _same_answer(out, sample_results)
    # An object rewritten with other content is ingested again and quarantined; the objects whose
    # size and Last-Modified are unchanged are not read again.
    s3.put(current_settings(), bucket, f"{prefix}/subjects/02/02_03.amc", b"#!OML:ASF\n:FULLY-SPECIFIED\nnot amc\n")
    again = _wtsj(store, "all-pairs", "--config", config, "--library", library, "--out", out)
    assert again.returncode == 0, again.stderr
    assert "sequences: 2 ok, 0 new, 1 with errors" in again.stdout, again.stdout
    state = library_state(out).current
    assert state.loc["subjects/02/02_03", "version"] == 2
    assert state.loc["subjects/02/02_03", "status"] == "error"
    assert state.loc["subjects/02/02_03", "error"] == "02_03.amc:3: expected a frame number, got 'not amc'"
    assert (state.drop("subjects/02/02_03").version == 1).all()  # the other objects are unchanged
