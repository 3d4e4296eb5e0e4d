"""The library map: one cell per connectable pair, in an order that puts similar motions together.

The order is the leaf order of an average-linkage clustering of the sequences, where two
sequences are close when they connect to the same sequences about as often (cosine distance
between rows of ``log(1 + connections)``, the pair's own count included). A sequence that connects
to nothing sits at the end.
"""
from __future__ import annotations

import numpy as np

from wtsj_core import score_and_time_scale

# Above this many sequences the clustering's dense distance matrix is not built: id order.
MAX_CLUSTERED = 6000


def pair_starts(connections: dict) -> np.ndarray:
    """The first row of each pair's connections.

    Parameters
    ----------
    connections : dict of str to ndarray
        :attr:`jobs.report.catalog.Catalog.connections` (sorted by pair).

    Returns
    -------
    ndarray of int64
        Increasing row numbers, one per pair; a pair's rows end where the next pair's start.
    """
    a, b = connections["a"], connections["b"]
    if not len(a):
        return np.zeros(0, dtype=np.int64)
    return np.flatnonzero(np.r_[True, (a[1:] != a[:-1]) | (b[1:] != b[:-1])])


def pair_summary(connections: dict) -> dict[str, np.ndarray]:
    """One row per connectable pair: its connection and family counts and its longest connection.

    Parameters
    ----------
    connections : dict of str to ndarray
        :attr:`jobs.report.catalog.Catalog.connections` (sorted by pair).

    Returns
    -------
    dict of str to ndarray
        ``a``, ``b`` (sequence numbers, ``a < b``), ``connections``, ``families`` and ``score``
        (the longest connection's score: frames on its shorter side), int64, sorted by pair.
    """
    a, b = connections["a"], connections["b"]
    if not len(a):
        return {k: np.zeros(0, dtype=np.int64) for k in ("a", "b", "connections", "families", "score")}
    starts = pair_starts(connections)
    score, _ = score_and_time_scale(connections["a_start"], connections["a_end"], connections["b_start"],
                                    connections["b_end"])
    return {"a": a[starts], "b": b[starts], "connections": np.diff(np.r_[starts, len(a)]),
            "families": np.maximum.reduceat(connections["family"], starts) + 1,
            "score": np.maximum.reduceat(score, starts)}


def similarity_order(n: int, pairs: dict) -> np.ndarray:
    """The order of the sequences on the map's axes.

    Parameters
    ----------
    n : int
        Number of sequences.
    pairs : dict of str to ndarray
        :func:`pair_summary`.

    Returns
    -------
    ndarray of int64
        A permutation of ``range(n)``: position -> sequence number.
    """
    if n <= 2 or n > MAX_CLUSTERED or not len(pairs["a"]):
        return np.arange(n, dtype=np.int64)
    from scipy.cluster.hierarchy import leaves_list, linkage
    from scipy.spatial.distance import squareform

    weights = np.zeros((n, n))
    weights[pairs["a"], pairs["b"]] = np.log1p(pairs["connections"])
    weights += weights.T
    linked = np.flatnonzero(weights.any(axis=1))
    if len(linked) <= 2:
        return np.r_[linked, np.setdiff1d(np.arange(n), linked)].astype(np.int64)
    rows = weights[np.ix_(linked, linked)]
    rows[np.diag_indices_from(rows)] = rows.max(axis=1)  # a sequence is like itself
    unit = rows / np.linalg.norm(rows, axis=1, keepdims=True)
    distance = np.clip(1.0 - unit @ unit.T, 0.0, 2.0)
    distance = (distance + distance.T) / 2
    np.fill_diagonal(distance, 0.0)
    leaves = linked[leaves_list(linkage(squareform(distance, checks=False), method="average"))]
    return np.r_[leaves, np.setdiff1d(np.arange(n), linked)].astype(np.int64)
