"""Sequences made ready for joining, kept by a Python worker from one join task to the next.

A join task needs, for each sequence of its two groups, the checked float64 frames, the summary
and the float32 copy. Spark reuses a Python worker for the tasks of a stage, and the tiles of one
run share their groups, so a worker keeps what it made (up to a byte budget, least recently used
out first) instead of reading and preparing the same sequences again for every tile.

What a worker keeps is exact for one results folder, one set of counting runs and one delta: a
sequence's version names one row of the ``sequences`` table among those runs. A call with another
folder, run set or delta starts an empty cache, so a later run in the same session never sees an
earlier run's rows.
"""
from __future__ import annotations

from collections import OrderedDict
from collections.abc import Callable
from typing import NamedTuple

import numpy as np

BUDGET_BYTES = 1 << 30  # per Python worker


class Prepared(NamedTuple):
    """One sequence ready to join: checked frames, summary and float32 copy.

    Attributes
    ----------
    frames : numpy.ndarray
        ``(n, d)`` C-contiguous float64 frames (:func:`wtsj_core.validation.check_sequence`).
    summary : wtsj_core.Summary
        Its blocks at the run's delta.
    frames32 : wtsj_core.screened_distance.Frames32
        Its float32 copy for the screen.
    """

    frames: np.ndarray
    summary: object
    frames32: object


def prepare(seq_id: str, features: np.ndarray, delta: float) -> Prepared:
    """Check one sequence's stored features and make its summary and float32 copy.

    Parameters
    ----------
    seq_id : str
        Named in the error of a bad sequence.
    features : numpy.ndarray
        ``(n, d)`` frames as stored.
    delta : float
        Block radius.

    Returns
    -------
    Prepared
    """
    from wtsj_core import summarize
    from wtsj_core.screened_distance import frames32
    from wtsj_core.validation import check_sequence

    P = check_sequence(features, seq_id)
    return Prepared(P, summarize(P, delta), frames32(P))


def _size(prepared: Prepared) -> int:
    s = prepared.summary
    return (prepared.frames.nbytes + prepared.frames32.frames.nbytes + s.refs.nbytes + s.start.nbytes
            + s.end.nbytes + s.ref_index.nbytes)


class PreparedCache:
    """Prepared sequences of one (results folder, counting runs, delta), least recently used out first.

    Parameters
    ----------
    budget_bytes : int
        Most bytes of arrays kept; a call still returns every sequence it asked for.
    """

    def __init__(self, budget_bytes: int = BUDGET_BYTES):
        self.budget_bytes = int(budget_bytes)
        self._scope = None
        self._entries: OrderedDict[str, tuple[int, Prepared, int]] = OrderedDict()
        self._bytes = 0
        self.hits = self.misses = 0

    def get(self, out: str, runs, delta: float, versions: dict[str, int],
            read: Callable[[dict[str, int]], dict[str, np.ndarray]]) -> dict[str, Prepared]:
        """Return every sequence of ``versions`` prepared, reading only those not kept.

        Parameters
        ----------
        out : str
            Results folder.
        runs : collection of str
            Runs whose ``sequences`` rows count.
        delta : float
            Block radius of the summaries.
        versions : dict
            ``seq_id -> version`` wanted.
        read : callable
            Called once with the wanted ``seq_id -> version`` not kept; returns their stored
            features.

        Returns
        -------
        dict
            ``seq_id -> Prepared`` for every key of ``versions``.
        """
        scope = (str(out), tuple(sorted(runs)), float(delta))
        if scope != self._scope:
            self._scope, self._entries, self._bytes = scope, OrderedDict(), 0
        found, missing = {}, {}
        for seq_id, version in versions.items():
            entry = self._entries.get(seq_id)
            if entry is not None and entry[0] == version:
                self._entries.move_to_end(seq_id)
                found[seq_id] = entry[1]
            else:
                missing[seq_id] = version
        self.hits += len(found)
        self.misses += len(missing)
        if missing:
            features = read(missing)
            for seq_id, version in missing.items():
                made = prepare(seq_id, features[seq_id], delta)
                found[seq_id] = made
                self._keep(seq_id, version, made)
        return found

    def _keep(self, seq_id: str, version: int, made: Prepared) -> None:
        old = self._entries.pop(seq_id, None)
        if old is not None:
            self._bytes -= old[2]
        size = _size(made)
        self._entries[seq_id] = (version, made, size)
        self._bytes += size
        while self._bytes > self.budget_bytes and self._entries:
            _, (_, _, dropped) = self._entries.popitem(last=False)
            self._bytes -= dropped

    @property
    def kept_bytes(self) -> int:
        """Bytes of arrays kept now."""
        return self._bytes

    def __len__(self) -> int:
        return len(self._entries)


_WORKER_CACHE = PreparedCache()  # one per Python worker process


def worker_prepared(out: str, runs, delta: float, versions: dict[str, int],
                    read: Callable[[dict[str, int]], dict[str, np.ndarray]]) -> dict[str, Prepared]:
    """:meth:`PreparedCache.get` of this process's cache (the one a Python worker keeps across tasks).

    A task must call this module-level function, not capture a cache object: a captured object
    would be pickled into the task and start empty every time.
    """
    return _WORKER_CACHE.get(out, runs, delta, versions, read)
