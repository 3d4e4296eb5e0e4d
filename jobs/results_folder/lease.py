"""The results folder's lease: at most one run works on a folder at a time.

On a file system (below); on S3, by conditional writes (:mod:`.object_lease`), with the same
rules for who counts as dead. A run holds ``OUT/_lease.json``. It is written aside, fsynced, then hard-linked into place (atomic,
never visible half-written) and names the run, its host, boot and process, and the holder's own
``timeout``. The holder renews it every ``timeout / 5`` seconds by touching it.

Whether a holder is dead is decided without comparing two machines' clocks:

- **Same host.** A lease written on this host (same host name, boot and process namespace) whose
  process is gone (or whose pid now belongs to a process started at another time) is dead at once.
- **Unchanged for the holder's timeout.** Otherwise a lease is dead once its file stayed unchanged
  (inode, mtime, ctime, size) for the ``timeout`` *its holder* recorded, as measured by this host's
  monotonic clock. What a host has seen is kept in ``OUT/_lease.seen/HOST-BOOT.json``, so short
  runs of a schedule add up: a dead lease is taken over by the first run that has watched it,
  itself or through earlier runs on its host, for that long.
- **Unreadable.** A lease that cannot be parsed (left by a crash, or by something else) names no
  holder and no timeout: it counts as dead once the folder's own clock (a probe file's mtime minus
  the lease's) or this host's observation puts it older than the breaker's own timeout.

A run that finds a dead lease breaks it with an atomic rename (one of several racing runs wins),
rolls the dead run back and goes on. A run that lost its lease stops at its next checkpoint,
before it commits anything more; whatever it wrote is never visible to readers.
"""
from __future__ import annotations

import json
import os
import socket
import time
import uuid
from datetime import datetime, timezone
from pathlib import Path

from jobs.runtime.storage import is_object_store, local_folder

from .lease_holder import (LEASE_FILE, SEEN_FOLDER, HeldLease, Holder, LeaseBusy, LeaseLost, boot_id,
                           holder_process_gone, parse_info, this_process)

__all__ = ["LEASE_FILE", "Holder", "Lease", "LeaseBusy", "LeaseLost", "acquire", "judge", "read_holder"]



def _token(st: os.stat_result) -> list:
    return [st.st_ino, st.st_mtime_ns, st.st_ctime_ns, st.st_size]


def _same_file(st: os.stat_result, token: list) -> bool:
    # A rename changes ctime, so a file moved aside is compared without it.
    return [st.st_ino, st.st_mtime_ns, st.st_size] == [token[0], token[1], token[3]]


def read_info(path: Path) -> dict | None:
    """A lease file's content, or None if it is unreadable (see :func:`parse_info`)."""
    try:
        return parse_info(path.read_text(encoding="utf-8"))
    except (OSError, UnicodeDecodeError):
        return None


def _folder_age(folder: Path, st: os.stat_result) -> float | None:
    """Age of a file by the folder's own clock (a probe written now), or None if it is in the future."""
    probe = folder / f".probe.{uuid.uuid4().hex}"
    try:
        probe.write_bytes(b"")
        now = probe.stat().st_mtime_ns
    except OSError:
        return None
    finally:
        probe.unlink(missing_ok=True)
    age = (now - st.st_mtime_ns) / 1e9
    return age if age >= 0 else None


def _seen_for(folder: Path, token: list) -> float:
    """Seconds this host has seen a lease with ``token`` unchanged (0 on first sight; recorded)."""
    seen_dir = folder / SEEN_FOLDER
    path = seen_dir / f"{socket.gethostname()}-{boot_id()}.json"
    now = time.monotonic()
    try:
        seen = json.loads(path.read_text(encoding="utf-8"))
        if seen.get("token") == token:
            return max(0.0, now - float(seen["since"]))
    except (OSError, ValueError, TypeError, KeyError):
        pass
    try:
        seen_dir.mkdir(exist_ok=True)
        tmp = seen_dir / f".{uuid.uuid4().hex}.tmp"
        tmp.write_text(json.dumps({"token": token, "since": now}), encoding="utf-8")
        os.replace(tmp, path)
    except OSError:
        pass  # without a record, this host simply starts watching again next time
    return 0.0


def judge(out, own_timeout: float) -> tuple[Holder, list] | None:
    """Look at ``out``'s lease and decide whether its holder is dead.

    Parameters
    ----------
    out : str or Path
        Results folder.
    own_timeout : float
        The caller's timeout, used for an unreadable lease (which records none).

    Returns
    -------
    (Holder, token) or None
        None if nobody holds the lease; otherwise the holder and the file's token (pass it to
        the break, which only moves the very file judged).
    """
    if is_object_store(out):
        from .object_lease import judge as judge_object

        return judge_object(out, own_timeout)
    folder = local_folder(out)
    path = folder / LEASE_FILE
    try:
        st = path.stat()
    except FileNotFoundError:
        return None
    token = _token(st)
    info = read_info(path)
    unchanged = _seen_for(folder, token)
    if info is None:
        age = _folder_age(folder, st)
        dead = unchanged > own_timeout or (age is not None and age > own_timeout)
        shown = max(unchanged, age or 0.0)
        reason = (f"unreadable, and older than {own_timeout:g} s" if dead else
                  f"unreadable; counts as dead once older than {own_timeout:g} s")
        return Holder("unknown", "unknown", -1, None, shown, dead, reason), token
    timeout = info["timeout"] if info["timeout"] is not None else own_timeout
    if holder_process_gone(info):
        dead, reason = True, "its process is gone"
    elif unchanged > timeout:
        dead, reason = True, f"not renewed for its timeout of {timeout:g} s"
    else:
        dead, reason = False, f"counts as dead after {timeout:g} s unchanged"
    return Holder(info["run_id"], str(info.get("host")), info["pid"], timeout, unchanged, dead, reason), token


def read_holder(out, own_timeout: float = float("inf")) -> Holder | None:
    """The holder of ``out``'s lease, or None if nobody holds it.

    Parameters
    ----------
    out : str or Path
        Results folder.
    own_timeout : float, optional
        The caller's timeout, for an unreadable lease.

    Returns
    -------
    Holder or None
    """
    judged = judge(out, own_timeout)
    return None if judged is None else judged[0]


class Lease(HeldLease):
    """A held lease on a results folder; renew it with :meth:`start_renewing`, end it with :meth:`release`.

    Use :func:`acquire` to get one.
    """

    def __init__(self, out, run_id: str, timeout: float, broke: Holder | None):
        self.path = local_folder(out) / LEASE_FILE
        super().__init__(self.path.parent, run_id, timeout, broke)

    def _owned(self) -> bool:
        info = read_info(self.path)
        return info is not None and info["run_id"] == self.run_id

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

    def _give_up(self) -> None:
        if self._owned():
            try:
                self.path.unlink()
            except FileNotFoundError:
                pass


def acquire(out, run_id: str, timeout: float, wait: float = 0.0, poll: float = 1.0) -> Lease:
    """Take the lease of a results folder, breaking it if its holder is dead.

    Parameters
    ----------
    out : str or Path
        Existing results folder.
    run_id : str
        The run taking the lease.
    timeout : float
        This run's timeout: it renews every ``timeout / 5`` s, and others judge it dead after
        ``timeout`` s without a renewal (the value is recorded in the lease).
    wait : float
        Seconds to wait for a live holder to finish or to be seen dead (0: do not wait). The
        deadline always holds, whatever the lease holds.
    poll : float
        Seconds between attempts while waiting.

    Returns
    -------
    Lease or jobs.results_folder.object_lease.ObjectLease
        Held (not yet renewing: call :meth:`Lease.start_renewing`). On S3, the lease is taken by
        conditional writes (:mod:`.object_lease`).

    Raises
    ------
    LeaseBusy
        A live run holds the lease (still, after ``wait`` seconds).
    """
    if is_object_store(out):
        from .object_lease import acquire as acquire_object

        return acquire_object(out, run_id, timeout, wait, poll)
    folder = local_folder(out)
    path = folder / LEASE_FILE
    deadline = time.monotonic() + max(0.0, wait)
    broke = None
    while True:
        if _create(path, run_id, timeout):
            return Lease(out, run_id, timeout, broke)
        judged = judge(out, timeout)
        if judged is not None:
            holder, token = judged
            if holder.dead:
                broke = _break(path, token, holder) or broke
                continue
        now = time.monotonic()
        if now >= deadline:
            if judged is None:
                continue  # released between the two looks: try to take it once more
            raise LeaseBusy(f"{out} is busy: {judged[0].describe()} holds its lease")
        time.sleep(max(0.01, min(poll, deadline - now)))


def _fsync_folder(folder: Path) -> None:
    try:
        fd = os.open(folder, os.O_RDONLY)
    except OSError:
        return
    try:
        os.fsync(fd)
    except OSError:
        pass
    finally:
        os.close(fd)


def _create(path: Path, run_id: str, timeout: float) -> bool:
    # Written aside and fsynced, then hard-linked into place: atomic, and never seen half-written
    # even after a crash of the machine.
    tmp = path.with_name(f".{LEASE_FILE}.{uuid.uuid4().hex}")
    info = {"run_id": run_id, **this_process(), "timeout": float(timeout),
            "since": datetime.now(timezone.utc).isoformat()}
    with open(tmp, "w", encoding="utf-8") as handle:
        json.dump(info, handle)
        handle.flush()
        os.fsync(handle.fileno())
    try:
        os.link(tmp, path)
        _fsync_folder(path.parent)
        return True
    except FileExistsError:
        return False
    finally:
        tmp.unlink(missing_ok=True)


def _break(path: Path, token: list, holder: Holder) -> Holder | None:
    # Move the dead lease aside (atomic: of racing runs, one rename wins). If what was moved is not
    # the file judged (renewed, or replaced by a new holder just before), link it back unless a
    # newer lease took its place; its holder then finds it lost and stops.
    aside = path.with_name(f"{LEASE_FILE}.broken-{uuid.uuid4().hex}")
    try:
        if _token(path.stat()) != token:
            return None  # renewed or replaced since it was judged
        os.rename(path, aside)
    except FileNotFoundError:
        return None
    try:
        moved = aside.stat()
    except FileNotFoundError:
        return None
    if not _same_file(moved, token):
        try:
            os.link(aside, path)
        except FileExistsError:
            pass
        aside.unlink(missing_ok=True)
        return None
    aside.unlink(missing_ok=True)
    _fsync_folder(path.parent)
    return holder
