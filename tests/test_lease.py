"""The results folder's lease, with real processes: one holder, busy, stale takeover, lost lease."""
from __future__ import annotations

import json
import multiprocessing
import os
import time

import pytest

from jobs.pipeline.lease import LEASE_FILE, LeaseBusy, LeaseLost, acquire, read_holder


def _age(path, seconds):
    past = time.time() - seconds
    os.utime(path, (past, past))


def test_one_holder_then_busy_then_free_again(tmp_path):
    lease = acquire(tmp_path, "run-a", timeout=60)
    holder = read_holder(tmp_path)
    assert (holder.run_id, holder.pid) == ("run-a", os.getpid()) and holder.age < 5
    with pytest.raises(LeaseBusy, match="run run-a .* holds its lease"):
        acquire(tmp_path, "run-b", timeout=60)
    lease.release()
    assert read_holder(tmp_path) is None and not (tmp_path / LEASE_FILE).exists()
    acquire(tmp_path, "run-b", timeout=60).release()


def test_a_lease_older_than_the_timeout_is_taken_over_and_its_holder_stops(tmp_path):
    dead = acquire(tmp_path, "run-dead", timeout=60)
    _age(tmp_path / LEASE_FILE, 120)
    new = acquire(tmp_path, "run-new", timeout=60)
    assert new.broke is not None and new.broke.run_id == "run-dead" and new.broke.age >= 119
    assert read_holder(tmp_path).run_id == "run-new"
    with pytest.raises(LeaseLost, match="run-dead lost the lease"):
        dead.check()  # the frozen run wakes up: it must stop before committing more
    dead.release()  # does not remove the new holder's lease
    assert read_holder(tmp_path).run_id == "run-new"
    new.release()


def test_renewal_keeps_a_working_run_alive(tmp_path):
    lease = acquire(tmp_path, "run-a", timeout=0.5).start_renewing()
    try:
        time.sleep(1.5)  # three timeouts: renewed every 0.1 s, so never stale
        assert read_holder(tmp_path).age < 0.5
        with pytest.raises(LeaseBusy):
            acquire(tmp_path, "run-b", timeout=0.5)
        lease.check()
    finally:
        lease.release()


def test_waiting_for_a_live_holder(tmp_path):
    lease = acquire(tmp_path, "run-a", timeout=60)
    started = time.monotonic()
    with pytest.raises(LeaseBusy):
        acquire(tmp_path, "run-b", timeout=60, wait=0.6, poll=0.1)
    assert time.monotonic() - started >= 0.6
    lease.release()
    acquire(tmp_path, "run-b", timeout=60, wait=0.6, poll=0.1).release()


def _race(folder, run_id, start_at, results):
    while time.time() < start_at:
        pass
    try:
        lease = acquire(folder, run_id, timeout=60)
        results.put(run_id)
        time.sleep(1.0)  # hold it while the others try
        lease.release()
    except LeaseBusy:
        results.put(None)


@pytest.mark.parametrize("stale", [False, True])
def test_racing_processes_get_exactly_one_lease(tmp_path, stale):
    if stale:  # all of them find a dead holder's lease and try to break it at the same moment
        (tmp_path / LEASE_FILE).write_text(json.dumps({"run_id": "dead", "host": "h", "pid": 1}))
        _age(tmp_path / LEASE_FILE, 600)
    ctx = multiprocessing.get_context("spawn")
    results = ctx.Queue()
    start_at = time.time() + 2.0
    procs = [ctx.Process(target=_race, args=(tmp_path, f"run-{k}", start_at, results)) for k in range(6)]
    for p in procs:
        p.start()
    outcomes = [results.get(timeout=60) for _ in procs]
    for p in procs:
        p.join(timeout=30)
    winners = [o for o in outcomes if o is not None]
    assert len(winners) == 1, outcomes
