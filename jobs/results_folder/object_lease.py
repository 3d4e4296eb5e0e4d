"""The run lease on an object store, by conditional writes: at most one run works on a folder.

The lease is the object ``OUT/_lease.json``, with the same content as on a file system (run, host,
boot, process, the holder's own ``timeout``) plus a renewal count. Every change is one
conditional PUT, so of racing runs exactly one succeeds:

- **take** a free folder with ``If-None-Match: *`` (no lease object yet), or with
  ``If-Match: <ETag>`` of a released lease (``{"released": true}``) or of a dead holder's lease;
- **renew** every ``timeout / 5`` seconds with ``If-Match: <own ETag>``, which fails once another
  run has taken the lease (the holder then stops at its next checkpoint);
- **release** by writing the released form with ``If-Match: <own ETag>``.

A holder is dead, as on a file system, when this host sees that its process is gone (same host,
boot and pid namespace), or when its ETag stayed the same for the ``timeout`` the holder recorded,
as measured by this host's monotonic clock (kept in ``OUT/_lease.seen/HOST-BOOT.json``, so short
runs of a schedule add up). An unreadable lease counts as dead once the store's own clock (the
``Date`` of a HEAD answer against the object's ``Last-Modified``) puts it older than the taker's
timeout. The store must offer conditional PUT (``If-None-Match``, ``If-Match``): Amazon S3,
MinIO, GCS's XML API and Cloudflare R2 do.
"""
from __future__ import annotations

import json
import socket
import threading
import time
from datetime import datetime, timezone

from jobs.runtime import s3
from jobs.runtime.storage import bucket_and_key, current_settings

from .lease_holder import (LEASE_FILE, SEEN_FOLDER, HeldLease, Holder, LeaseBusy, boot_id, holder_process_gone,
                           parse_info, this_process)

_RELEASED = "released"


def _look(out) -> tuple[str, str | None] | None:
    """``(ETag, text)`` of the lease object (text None if not UTF-8), or None if there is none."""
    bucket, key = bucket_and_key(out, LEASE_FILE)
    found = s3.get(current_settings(), bucket, key)
    if found is None:
        return None
    data, etag = found
    try:
        return etag, data.decode("utf-8")
    except UnicodeDecodeError:
        return etag, None


def _is_released(text: str | None) -> bool:
    try:
        return bool(json.loads(text or "").get(_RELEASED))
    except (ValueError, AttributeError):
        return False


def _seen_for(out, etag: str) -> float:
    """Seconds this host has seen the lease with ``etag`` unchanged (0 on first sight; recorded)."""
    settings = current_settings()
    bucket, key = bucket_and_key(out, SEEN_FOLDER, f"{socket.gethostname()}-{boot_id()}.json")
    now = time.monotonic()
    try:
        found = s3.get(settings, bucket, key)
        if found is not None:
            seen = json.loads(found[0])
            if seen.get("token") == etag:
                return max(0.0, now - float(seen["since"]))
    except (ValueError, TypeError, KeyError, s3.StoreError):
        pass
    try:
        s3.put(settings, bucket, key, json.dumps({"token": etag, "since": now}).encode())
    except s3.StoreError:
        pass  # without a record, this host simply starts watching again next time
    return 0.0


def _store_age(out) -> float | None:
    bucket, key = bucket_and_key(out, LEASE_FILE)
    answer = s3.head(current_settings(), bucket, key)
    if answer is None:
        return None
    info, now = answer
    age = (now - info.last_modified).total_seconds()
    return age if age >= 0 else None


def judge(out, own_timeout: float) -> tuple[Holder, str] | None:
    """Look at ``out``'s lease object and decide whether its holder is dead.

    Parameters
    ----------
    out : str
        Results folder on S3.
    own_timeout : float
        The caller's timeout, used for an unreadable lease.

    Returns
    -------
    (Holder, str) or None
        None if nobody holds the lease (no object, or a released one); otherwise the holder and
        the ETag judged (the take-over writes only over that very version).
    """
    looked = _look(out)
    if looked is None or _is_released(looked[1]):
        return None
    etag, text = looked
    info = parse_info(text) if text is not None else None
    unchanged = _seen_for(out, etag)
    if info is None:
        age = _store_age(out)
        dead = unchanged > own_timeout or (age is not None and age > own_timeout)
        shown = max(unchanged, age or 0.0)
        reason = (f"unreadable, and older than {own_timeout:g} s" if dead else
                  f"unreadable; counts as dead once older than {own_timeout:g} s")
        return Holder("unknown", "unknown", -1, None, shown, dead, reason), etag
    timeout = info["timeout"] if info["timeout"] is not None else own_timeout
    if holder_process_gone(info):
        dead, reason = True, "its process is gone"
    elif unchanged > timeout:
        dead, reason = True, f"not renewed for its timeout of {timeout:g} s"
    else:
        dead, reason = False, f"counts as dead after {timeout:g} s unchanged"
    return Holder(info["run_id"], str(info.get("host")), info["pid"], timeout, unchanged, dead, reason), etag


class ObjectLease(HeldLease):
    """A held lease on an S3 results folder; the same interface as :class:`jobs.results_folder.lease.Lease`."""

    def __init__(self, out, run_id: str, timeout: float, broke: Holder | None, etag: str, info: dict):
        super().__init__(out, run_id, timeout, broke)
        self._etag = etag
        self._info = info
        self._guard = threading.Lock()

    def _write(self, body: dict) -> str | None:
        bucket, key = bucket_and_key(self.where, LEASE_FILE)
        return s3.put(current_settings(), bucket, key, json.dumps(body).encode(), if_match=self._etag)

    def renew(self) -> None:
        """Rewrite the lease over its own ETag (renewal); mark it lost if another run took it."""
        with self._guard:
            if self._lost.is_set() or self._stop.is_set():
                return
            self._info["renewals"] = int(self._info.get("renewals", 0)) + 1
            try:
                etag = self._write(self._info)
            except s3.StoreError:
                return  # a failed request is not a lost lease: the next renewal tries again
            if etag is None:
                self._lost.set()
            else:
                self._etag = etag

    def _owned(self) -> bool:
        looked = _look(self.where)
        if looked is None or _is_released(looked[1]):
            return False
        info = parse_info(looked[1]) if looked[1] is not None else None
        return info is not None and info["run_id"] == self.run_id

    def _give_up(self) -> None:
        with self._guard:
            if not self._lost.is_set():
                try:
                    self._write({_RELEASED: True, "run_id": self.run_id})
                except s3.StoreError:
                    pass  # the lease then ends as a dead one does: after its timeout


def acquire(out, run_id: str, timeout: float, wait: float = 0.0, poll: float = 1.0) -> ObjectLease:
    """Take the lease of an S3 results folder, taking it over if its holder is dead.

    Parameters
    ----------
    out : str
        Results folder on S3.
    run_id : str
    timeout : float
        This run's timeout (recorded in the lease).
    wait : float
        Seconds to wait for a live holder (0: do not wait).
    poll : float
        Seconds between attempts while waiting.

    Returns
    -------
    ObjectLease
        Held (not yet renewing).

    Raises
    ------
    jobs.results_folder.lease.LeaseBusy
        A live run holds the lease (still, after ``wait`` seconds).
    """
    settings = current_settings()
    bucket, key = bucket_and_key(out, LEASE_FILE)
    deadline = time.monotonic() + max(0.0, wait)
    info = {"run_id": run_id, **this_process(), "timeout": float(timeout),
            "since": datetime.now(timezone.utc).isoformat(), "renewals": 0}
    body = json.dumps(info).encode()
    broke = None
    while True:
        looked = _look(out)
        judged = None
        if looked is None:
            etag = s3.put(settings, bucket, key, body, if_none_match=True)
        elif _is_released(looked[1]):
            etag = s3.put(settings, bucket, key, body, if_match=looked[0])
        else:
            judged = judge(out, timeout)
            etag = None
            if judged is not None and judged[0].dead:
                etag = s3.put(settings, bucket, key, body, if_match=judged[1])
                if etag is not None:
                    broke = judged[0]
            elif judged is None:
                continue  # released between the two looks
        if etag is not None:
            return ObjectLease(out, run_id, timeout, broke, etag, info)
        now = time.monotonic()
        if judged is not None and not judged[0].dead and now >= deadline:
            raise LeaseBusy(f"{out} is busy: {judged[0].describe()} holds its lease")
        if judged is not None and not judged[0].dead:
            time.sleep(max(0.01, min(poll, deadline - now)))
