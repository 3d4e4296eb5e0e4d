"""The ``Connection`` record: one maximal l-connection between two sequences."""
from __future__ import annotations

from dataclasses import dataclass

import numpy as np


@dataclass(frozen=True, slots=True)
class Connection:
    """A match of ``P[p_start..p_end]`` with ``Q[q_start..q_end]`` (0-based, inclusive).

    Attributes
    ----------
    p_start, p_end : int
        First and last row (frame of P) of the connection.
    q_start, q_end : int
        First and last column (frame of Q) of the connection.
    """

    p_start: int
    p_end: int
    q_start: int
    q_end: int

    @property
    def score(self) -> int:
        """Matching score: the shorter of the two subsequence lengths."""
        return int(score_and_time_scale(self.p_start, self.p_end, self.q_start, self.q_end)[0])

    @property
    def time_scale(self) -> float:
        """Length of the Q subsequence divided by the length of the P subsequence."""
        return float(score_and_time_scale(self.p_start, self.p_end, self.q_start, self.q_end)[1])

    def dominates(self, other: "Connection") -> bool:
        """Return True if both intervals of ``self`` contain those of ``other``."""
        return (
            self.p_start <= other.p_start
            and self.p_end >= other.p_end
            and self.q_start <= other.q_start
            and self.q_end >= other.q_end
        )


def score_and_time_scale(p_start, p_end, q_start, q_end):
    """Score and time scale of connections given by their inclusive intervals.

    Parameters
    ----------
    p_start, p_end, q_start, q_end : int or array_like of int
        First and last frame of each connection in P (rows) and in Q (columns), 0-based inclusive.

    Returns
    -------
    tuple
        ``(score, time_scale)``: ``min(p_len, q_len)`` as int64 and ``q_len / p_len`` as float64
        (numpy scalars for scalar input, arrays for array input).
    """
    p_len = np.asarray(p_end, dtype=np.int64) - np.asarray(p_start, dtype=np.int64) + 1
    q_len = np.asarray(q_end, dtype=np.int64) - np.asarray(q_start, dtype=np.int64) + 1
    return np.minimum(p_len, q_len), q_len / p_len


def connections_from_array(rows: np.ndarray) -> list[Connection]:
    """Turn a ``(k, 4)`` integer array of ``(p_start, p_end, q_start, q_end)`` into records.

    Parameters
    ----------
    rows : numpy.ndarray
        Integer array with one connection per row.

    Returns
    -------
    list of Connection
        Sorted by ``(p_start, q_start, p_end, q_end)``.
    """
    rows = np.asarray(rows, dtype=np.int64).reshape(-1, 4)
    order = np.lexsort((rows[:, 3], rows[:, 1], rows[:, 2], rows[:, 0]))
    return [Connection(int(a), int(b), int(c), int(d)) for a, b, c, d in rows[order]]
