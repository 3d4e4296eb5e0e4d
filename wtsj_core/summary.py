"""Block summarization (paper Alg. 5): runs of frames that all lie within delta of a reference frame."""
from __future__ import annotations

from dataclasses import dataclass

import numba
import numpy as np

from .matching import _squared_distance
from .validation import check_delta, check_sequence


@numba.njit(cache=True, nogil=True)
def _summarize(P, delta2):
    m = P.shape[0]
    starts = np.empty(m, dtype=np.int64)
    ends = np.empty(m, dtype=np.int64)
    refs = np.empty(m, dtype=np.int64)
    k = 0
    s = 0
    while s < m:
        # Reference: the last frame c such that every frame s..c-1 is within delta of it.
        c = s
        i = s + 1
        while i < m:
            j = s
            while j < i and _squared_distance(P, j, P, i) <= delta2:
                j += 1
            if j < i:
                break
            c = i
            i += 1
        # End: extend past the reference while frames stay within delta of it.
        e = c
        while e + 1 < m and _squared_distance(P, e + 1, P, c) <= delta2:
            e += 1
        starts[k] = s
        ends[k] = e
        refs[k] = c
        k += 1
        s = e + 1
    return starts[:k].copy(), ends[:k].copy(), refs[:k].copy()


def max_block_squared_distance(P, starts, ends, refs) -> float:
    """The largest squared distance of a frame of ``P`` to its block's reference frame.

    Summed feature by feature in float64 as the matching rule sums it (the same additions in the
    same order, so the same bits), in numpy: checking stored blocks starts no compiler, which
    keeps an index load cheap.

    Parameters
    ----------
    P : numpy.ndarray
        ``(m, d)`` float64 frames.
    starts, ends, refs : numpy.ndarray
        Each block's first and last frame and its reference frame (blocks tiling ``P``).

    Returns
    -------
    float
        0.0 for an empty sequence.
    """
    if not len(P):
        return 0.0
    squares = (P - P[np.repeat(refs, ends - starts + 1)]).T.copy()
    squares *= squares
    total = squares[0].copy()
    for k in range(1, len(squares)):
        total += squares[k]
    return float(total.max())


@dataclass(frozen=True, eq=False)
class Summary:
    """Blocks of one sequence, stored column-wise (one array per field, not one object per block).

    Attributes
    ----------
    start, end : numpy.ndarray
        int64 first and last frame of each block (0-based, inclusive); blocks tile the sequence.
    ref_index : numpy.ndarray
        int64 frame index of each block's reference frame (``start <= ref_index <= end``).
    refs : numpy.ndarray
        ``(k, d)`` float64 reference vectors, ``refs[b] == P[ref_index[b]]``.
    delta : float
        Radius: every frame of a block is within ``delta`` of the block's reference.
    n_frames : int
        Length of the summarized sequence.
    """

    start: np.ndarray
    end: np.ndarray
    ref_index: np.ndarray
    refs: np.ndarray
    delta: float
    n_frames: int

    @property
    def n_blocks(self) -> int:
        """Number of blocks."""
        return int(self.start.shape[0])

    @property
    def lengths(self) -> np.ndarray:
        """Frames per block."""
        return self.end - self.start + 1

    def to_columns(self) -> dict[str, np.ndarray]:
        """Return the blocks as flat columns (the ``blocks`` table: block_idx, start, end, ref_index, ref).

        Returns
        -------
        dict of numpy.ndarray
            ``ref`` is ``(k, d)`` float32 reference vectors; the rest are int64 columns.
        """
        return {
            "block_idx": np.arange(self.n_blocks, dtype=np.int64),
            "start": self.start.copy(),
            "end": self.end.copy(),
            "ref_index": self.ref_index.copy(),
            "ref": self.refs.astype(np.float32),
        }

    @classmethod
    def from_columns(cls, columns: dict, P, delta: float) -> "Summary":
        """Rebuild a summary of ``P`` from :meth:`to_columns` output, checking it belongs to ``P``.

        Parameters
        ----------
        columns : dict
            ``start``, ``end``, ``ref_index`` columns (``ref`` is re-read from ``P`` exactly).
        P : array_like
            The sequence the blocks were computed from.
        delta : float
            The radius they were computed with.

        Returns
        -------
        Summary
            Validated as by :func:`check_summary`.
        """
        P = check_sequence(P, "P")
        ref_index = np.asarray(columns["ref_index"], dtype=np.int64)
        if ref_index.size and (ref_index.min() < 0 or ref_index.max() >= len(P)):
            raise ValueError("summary ref_index points outside the sequence")
        summary = cls(
            np.asarray(columns["start"], dtype=np.int64),
            np.asarray(columns["end"], dtype=np.int64),
            ref_index,
            P[ref_index].copy(),
            float(delta),
            len(P),
        )
        return check_summary(summary, P, "P")


def summarize(P, delta) -> Summary:
    """Summarize a sequence into blocks whose frames lie within ``delta`` of a reference frame.

    Parameters
    ----------
    P : array_like
        ``(m, d)`` frames (1-D means ``d = 1``), finite.
    delta : float
        Block radius, ``> 0``.

    Returns
    -------
    Summary
        Blocks tiling ``P`` in order, computed as in the paper's Alg. 5.
    """
    P = check_sequence(P, "P")
    delta = check_delta(delta)
    start, end, ref_index = _summarize(P, delta * delta)
    return Summary(start, end, ref_index, P[ref_index].copy(), delta, len(P))


def check_summary(summary: Summary, P: np.ndarray, name: str) -> Summary:
    """Check that ``summary`` describes the float64 sequence ``P``; raise ``ValueError`` if not.

    Parameters
    ----------
    summary : Summary
        Blocks claimed to belong to ``P``.
    P : numpy.ndarray
        Checked float64 frames.
    name : str
        Name for messages.

    Returns
    -------
    Summary
        The same summary.
    """
    if not isinstance(summary, Summary):
        raise ValueError(f"summary of {name} must be a Summary, got {type(summary).__name__}")
    check_delta(summary.delta)
    if summary.n_frames != len(P):
        raise ValueError(f"summary of {name} is for {summary.n_frames} frames, {name} has {len(P)}")
    s, e, r = summary.start, summary.end, summary.ref_index
    tiles = (
        s.size > 0 and s.shape == e.shape == r.shape and s[0] == 0 and e[-1] == len(P) - 1
        and (s[1:] == e[:-1] + 1).all() and (s <= r).all() and (r <= e).all()
    )
    if not tiles:
        raise ValueError(f"summary of {name}: blocks do not tile {name}'s {len(P)} frames")
    if summary.refs.shape != (s.size, P.shape[1]) or not np.array_equal(summary.refs, P[r]):
        raise ValueError(f"summary of {name} does not belong to {name}: reference frames differ")
    if max_block_squared_distance(P, s, e, r) > summary.delta * summary.delta:
        raise ValueError(f"summary of {name}: a frame lies farther than delta from its block reference")
    return summary
