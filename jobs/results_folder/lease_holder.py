"""Who holds a results folder's lease, and when a holder counts as dead: shared by both lease kinds.

The lease on a file system (:mod:`.lease`) and on an object store (:mod:`.object_lease`) record the
same facts (run, host, boot, pid namespace, process, the holder's own timeout) and judge a holder
by the same rules.
"""
from __future__ import annotations

import json
import os
import socket
import threading
from dataclasses import dataclass
from pathlib import Path

LEASE_FILE = "_lease.json"
SEEN_FOLDER = "_lease.seen"


class LeaseBusy(RuntimeError):
    """Another live run holds the results folder's lease."""


class LeaseLost(RuntimeError):
    """This run's lease was broken by another run (this run was taken for dead)."""


def boot_id() -> str:
    """This machine's boot id ("unknown" where the kernel does not say)."""
    try:
        return Path("/proc/sys/kernel/random/boot_id").read_text().strip()
    except OSError:
        return "unknown"


def _pid_namespace() -> str:
    try:
        return os.readlink("/proc/self/ns/pid")
    except OSError:
        return "unknown"


def _process_start(pid: int) -> str | None:
    """The start time of process ``pid`` in clock ticks since boot, or None if there is no such process."""
    try:
        stat = Path(f"/proc/{pid}/stat").read_text()
    except FileNotFoundError:
        return None
    except OSError:
        return "unknown"
    return stat.rsplit(")", 1)[1].split()[19]  # field 22, counted after the command name


def this_process() -> dict:
    """Who this process is, as a lease records it: host, boot, pid namespace, pid and its start time."""
    return {"host": socket.gethostname(), "boot_id": boot_id(), "pid_ns": _pid_namespace(),
            "pid": os.getpid(), "pid_start": _process_start(os.getpid())}


@dataclass(frozen=True)
class Holder:
    """Who holds a lease, and what this host has seen of it.

    Attributes
    ----------
    run_id, host : str
        The holder (``"unknown"`` for an unreadable lease).
    pid : int
        Its process id (-1 if unknown).
    timeout : float or None
        The holder's own timeout (None for an unreadable lease).
    unchanged : float
        Seconds this host has seen the lease unchanged.
    dead : bool
        Whether the lease may be broken now.
    reason : str
        Why it counts as dead, or what it waits for.
    """

    run_id: str
    host: str
    pid: int
    timeout: float | None
    unchanged: float
    dead: bool
    reason: str

    def describe(self) -> str:
        """One phrase: ``run R (pid P on H, unchanged for S s as seen from here; ...)``."""
        return (f"run {self.run_id} (pid {self.pid} on {self.host}, unchanged for {self.unchanged:.0f} s "
                f"as seen from here; {self.reason})")


def parse_info(text: str) -> dict | None:
    """A lease's JSON as a dict with ``run_id``, ``timeout`` (float or None) and ``pid``; None if unreadable."""
    try:
        info = json.loads(text)
        if not isinstance(info, dict) or not isinstance(info.get("run_id"), str):
            return None
        info["timeout"] = float(info["timeout"]) if info.get("timeout") is not None else None
        info["pid"] = int(info.get("pid", -1))
        return info
    except (ValueError, TypeError):
        return None


def holder_process_gone(info: dict) -> bool:
    """True if the lease's holder ran on this host, boot and pid namespace and its process is gone."""
    me = this_process()
    if any(info.get(key) != me[key] for key in ("host", "boot_id", "pid_ns")) or "unknown" in (
            me["boot_id"], me["pid_ns"]):
        return False  # another host, boot or namespace: its processes are not visible from here
    start = _process_start(info["pid"])
    return start is None or (start != "unknown" and info.get("pid_start") not in (None, start))


class HeldLease:
    """What a held lease of either kind does the same way: renewing from a thread, the check, the end.

    A kind supplies :meth:`renew` (one renewal, setting ``_lost`` when another run took the lease),
    :meth:`_owned` (whether the stored lease still names this run) and :meth:`_give_up` (ending
    it, called once renewing has stopped).

    Attributes
    ----------
    where : str or Path
        The results folder.
    run_id : str
    timeout : float
        This run's timeout, recorded in the lease.
    broke : Holder or None
        The dead run's lease this one replaced, if any.
    """

    def __init__(self, where, run_id: str, timeout: float, broke: Holder | None):
        self.where = where
        self.run_id = run_id
        self.timeout = float(timeout)
        self.broke = broke
        self._lost = threading.Event()
        self._stop = threading.Event()
        self._thread = None

    def renew(self) -> None:
        """One renewal; marks the lease lost if another run took it."""
        raise NotImplementedError

    def _owned(self) -> bool:
        raise NotImplementedError

    def _give_up(self) -> None:
        raise NotImplementedError

    def start_renewing(self) -> "HeldLease":
        """Renew every ``timeout / 5`` seconds from a daemon thread until :meth:`release`."""
        interval = max(0.05, self.timeout / 5.0)

        def loop():
            while not self._stop.wait(interval):
                self.renew()

        self._thread = threading.Thread(target=loop, name=f"lease-{self.run_id}", daemon=True)
        self._thread.start()
        return self

    def check(self) -> None:
        """Raise :class:`LeaseLost` if another run took this lease for dead."""
        if self._lost.is_set() or not self._owned():
            self._lost.set()
            raise LeaseLost(
                f"run {self.run_id} lost the lease on {self.where}: another run took it for dead "
                f"(no renewal seen for {self.timeout:g} s); it stopped before committing more, and the next "
                f"run rolls it back")

    def release(self) -> None:
        """Stop renewing and give the lease up (only if this run still holds it)."""
        self._stop.set()
        if self._thread is not None:
            self._thread.join(timeout=5)
        self._give_up()

    def __enter__(self) -> "HeldLease":
        return self

    def __exit__(self, *exc_info) -> None:
        self.release()
