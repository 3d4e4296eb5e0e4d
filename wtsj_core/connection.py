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
        return min(self.p_end - self.p_start + 1, self.q_end - self.q_start + 1)

    @property
    def time_scale(self) -> float:
        """Length of the Q subsequence divided by the length of the P subsequence."""
        return (self.q_end - self.q_start + 1) / (self.p_end - self.p_start + 1)

    def dominates(self, other: "Connection") -> bool:
        """Return True if both intervals of ``self`` contain those of ``other``."""
        return (
            self.p_start <= other.p_start
            and self.p_end >= other.p_end
            and self.q_start <= other.q_start
            and self.q_end >= other.q_end
        )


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
