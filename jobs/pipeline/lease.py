"""The results folder's lease: at most one run works on a folder at a time.

A run holds ``OUT/_lease.json`` (created atomically: written aside, then hard-linked into place;
it names the run, host and process) and renews it by touching it every ``timeout / 5`` seconds from a background thread.
A lease whose last renewal is older than ``timeout`` belongs to a dead (or frozen) run: the next
run breaks it (an atomic rename, so one of several racing runs wins), rolls the dead run back and
goes on. A run that lost its lease (another run broke it) stops at its next checkpoint, before it
commits anything more; whatever it had written is never visible to readers (its run has no
``done`` row, or an ``aborted`` one), and is rolled back by the next run.
"""
from __future__ import annotations

import json
import os
import socket
import threading
import time
import uuid
from dataclasses import dataclass
from datetime import datetime, timezone
from pathlib import Path

from jobs.storage import local_folder

LEASE_FILE = "_lease.json"


class LeaseBusy(RuntimeError):
    """Another live run holds the results folder's lease."""


class LeaseLost(RuntimeError):
    """This run's lease was broken by another run (this run was taken for dead)."""


@dataclass(frozen=True)
class Holder:
    """Who holds a lease, and how long ago it was renewed."""

    run_id: str
    host: str
    pid: int
    age: float

    def describe(self) -> str:
        """One phrase: ``run R (pid P on H, renewed S s ago)``."""
        return f"run {self.run_id} (pid {self.pid} on {self.host}, renewed {self.age:.0f} s ago)"


def read_holder(out) -> Holder | None:
    """Return the holder of ``out``'s lease, or None if nobody holds it.

    Parameters
    ----------
    out : str or Path
        Results folder.

    Returns
    -------
    Holder or None
    """
    path = local_folder(out) / LEASE_FILE
    try:
        age = max(time.time() - path.stat().st_mtime, 0.0)
    except FileNotFoundError:
        return None
    try:
        info = json.loads(path.read_text(encoding="utf-8"))
        return Holder(str(info["run_id"]), str(info.get("host")), int(info.get("pid", -1)), age)
    except FileNotFoundError:
        return None
    except (OSError, ValueError, KeyError, TypeError):
        return Holder("unknown", "unknown", -1, age)  # unreadable: judged by its age alone


class Lease:
    """A held lease on a results folder; renew it with :meth:`start_renewing`, end it with :meth:`release`.

    Use :func:`acquire` to get one.
    """

    def __init__(self, out, run_id: str, timeout: float, broke: Holder | None):
        self.path = local_folder(out) / LEASE_FILE
        self.run_id = run_id
        self.timeout = float(timeout)
        self.broke = broke  # the dead run's lease this one replaced, if any
        self._lost = threading.Event()
        self._stop = threading.Event()
        self._thread = None

    def _owned(self) -> bool:
        try:
            return json.loads(self.path.read_text(encoding="utf-8")).get("run_id") == self.run_id
        except (OSError, ValueError):
            return False

    def renew(self) -> None:
        """Touch the lease (renewal); mark it lost if another run broke it."""
        if self._lost.is_set():
            return
        if not self._owned():
            self._lost.set()
            return
        try:
            os.utime(self.path)
        except FileNotFoundError:
            self._lost.set()

    def start_renewing(self) -> "Lease":
        """Renew every ``timeout / 5`` seconds from a daemon thread until :meth:`release`."""
        interval = max(0.05, self.timeout / 5.0)

        def loop():
            while not self._stop.wait(interval):
                self.renew()

        self._thread = threading.Thread(target=loop, name=f"lease-{self.run_id}", daemon=True)
        self._thread.start()
        return self

    def check(self) -> None:
        """Raise :class:`LeaseLost` if another run broke this lease."""
        if self._lost.is_set() or not self._owned():
            self._lost.set()
            raise LeaseLost(
                f"run {self.run_id} lost the lease on {self.path.parent}: another run took it for dead "
                f"(no renewal for {self.timeout:g} s); it stopped before committing more, and the next run "
                f"rolls it back")

    def release(self) -> None:
        """Stop renewing and give the lease up (only if this run still holds it)."""
        self._stop.set()
        if self._thread is not None:
            self._thread.join(timeout=5)
        if self._owned():
            try:
                self.path.unlink()
            except FileNotFoundError:
                pass

    def __enter__(self) -> "Lease":
        return self

    def __exit__(self, *exc_info) -> None:
        self.release()


def acquire(out, run_id: str, timeout: float, wait: float = 0.0, poll: float = 1.0) -> Lease:
    """Take the lease of a results folder, breaking it if its holder stopped renewing it.

    Parameters
    ----------
    out : str or Path
        Existing results folder.
    run_id : str
        The run taking the lease.
    timeout : float
        Seconds without renewal after which a holder counts as dead.
    wait : float
        Seconds to wait for a live holder to finish (0: do not wait).
    poll : float
        Seconds between attempts while waiting.

    Returns
    -------
    Lease
        Held (not yet renewing: call :meth:`Lease.start_renewing`).

    Raises
    ------
    LeaseBusy
        A live run holds the lease (still, after ``wait`` seconds).
    """
    path = local_folder(out) / LEASE_FILE
    deadline = time.monotonic() + max(0.0, wait)
    broke = None
    while True:
        if _create(path, run_id):
            return Lease(out, run_id, timeout, broke)
        holder = read_holder(out)
        if holder is None:
            continue  # released between the two calls
        if holder.age > timeout:
            broke = _break(path, timeout) or broke
            continue
        if time.monotonic() >= deadline:
            raise LeaseBusy(f"{out} is busy: {holder.describe()} holds its lease")
        time.sleep(max(0.01, min(poll, deadline - time.monotonic())))


def _create(path: Path, run_id: str) -> bool:
    # Write the lease aside, then hard-link it into place: atomic, and never visible half-written.
    tmp = path.with_name(f".{LEASE_FILE}.{uuid.uuid4().hex}")
    tmp.write_text(json.dumps({"run_id": run_id, "host": socket.gethostname(), "pid": os.getpid(),
                               "since": datetime.now(timezone.utc).isoformat()}), encoding="utf-8")
    try:
        os.link(tmp, path)
        return True
    except FileExistsError:
        return False
    finally:
        tmp.unlink(missing_ok=True)


def _break(path: Path, timeout: float) -> Holder | None:
    # Move the stale lease aside (atomic: of racing runs, one rename wins). If what was moved turns
    # out to be live (another run replaced the stale lease just before), link it back unless a
    # newer lease took its place; its holder then finds it lost and stops.
    aside = path.with_name(f"{LEASE_FILE}.broken-{uuid.uuid4().hex}")
    try:
        os.rename(path, aside)
    except FileNotFoundError:
        return None
    try:
        age = time.time() - aside.stat().st_mtime
        info = json.loads(aside.read_text(encoding="utf-8"))
        moved = Holder(str(info.get("run_id")), str(info.get("host")), int(info.get("pid", -1)), max(age, 0.0))
    except (OSError, ValueError):
        moved = Holder("unknown", "unknown", -1, 0.0)
    if moved.age <= timeout:
        try:
            os.link(aside, path)
        except FileExistsError:
            pass
        aside.unlink(missing_ok=True)
        return None
    aside.unlink(missing_ok=True)
    return moved
