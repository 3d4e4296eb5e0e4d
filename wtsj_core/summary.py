"""Block summarization (paper Alg. 5): runs of frames that all lie within delta of a reference frame."""
from __future__ import annotations

from dataclasses import dataclass

import numba
import numpy as np

from .matching import _squared_distance
from .validation import check_delta, check_frames, check_sequence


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
    same order, so the same bits), from float64 or float32 frames (each value widened first), in
    numpy: checking stored blocks starts no compiler, which keeps an index load cheap.

    Parameters
    ----------
    P : numpy.ndarray
        ``(m, d)`` float64 or float32 frames.
    starts, ends, refs : numpy.ndarray
        Each block's first and last frame and its reference frame (blocks tiling ``P``).

    Returns
    -------
    float
        0.0 for an empty sequence.
    """
    if not len(P):
        return 0.0
    ends, starts = np.asarray(ends, dtype=np.int64), np.asarray(starts, dtype=np.int64)
    return float(_reference_distances(P, np.repeat(np.asarray(refs, dtype=np.int64), ends - starts + 1)).max())


_CHUNK_FRAMES = 1 << 12  # frames per pass: a float64 buffer that stays in cache


def _reference_distances(X, ref_of_frame) -> np.ndarray:
    # Squared float64 distance of every frame X[i] to X[ref_of_frame[i]], summed feature by
    # feature in order (the matching rule's bits), a chunk of frames at a time.
    out = np.empty(len(X))
    buffer = np.empty((X.shape[1], min(len(X), _CHUNK_FRAMES)))
    for lo in range(0, len(X), _CHUNK_FRAMES):
        hi = min(lo + _CHUNK_FRAMES, len(X))
        diff = buffer[:, : hi - lo]  # (d, c): one feature's differences per contiguous row
        np.subtract(X[lo:hi].T, X[ref_of_frame[lo:hi]].T, out=diff, dtype=np.float64)
        np.multiply(diff, diff, out=diff)
        total = out[lo:hi]
        total[:] = diff[0]
        for k in range(1, len(diff)):
            total += diff[k]
    return out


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
            The sequence the blocks were computed from (float32 frames are checked as they are).
        delta : float
            The radius they were computed with.

        Returns
        -------
        Summary
            Validated as by :func:`check_summary`.
        """
        columns = {k: columns[k] for k in ("start", "end", "ref_index")}
        return summaries_from_columns(columns, np.array([0, len(columns["start"])]), [P], delta)[0]


def summaries_from_columns(columns: dict, bounds, frames, delta: float, names=None) -> list[Summary]:
    """Rebuild the summaries of many sequences from their blocks' columns, checking each belongs.

    The checks of :func:`check_summary` (blocks tile the sequence, every frame within ``delta`` of
    its block's reference, summed as the matching rule sums), made for all sequences at once:
    a library's index loads without a pass of Python per sequence.

    Parameters
    ----------
    columns : dict
        ``start``, ``end``, ``ref_index``: the blocks of every sequence, one sequence after the
        other, each in block order (the ``ref`` column is not read: references are re-read from
        the frames exactly).
    bounds : array_like
        ``(n + 1,)`` rows of sequence ``k`` are ``bounds[k]:bounds[k + 1]``.
    frames : sequence of array_like
        The ``n`` sequences' frames (float32 frames are checked as they are).
    delta : float
        The radius the blocks were computed with.
    names : sequence of str, optional
        The sequences' names for messages (default ``"P"``).

    Returns
    -------
    list of Summary
        One per sequence; its columns are views of shared arrays.

    Raises
    ------
    ValueError
        Naming the first sequence whose blocks do not belong to its frames, or bad frames.
    """
    delta = check_delta(delta)
    names = ["P"] * len(frames) if names is None else list(names)
    frames = [check_frames(P, name) for P, name in zip(frames, names)]
    bounds = np.asarray(bounds, dtype=np.int64)
    start, end, ref = (np.asarray(columns[k], dtype=np.int64).reshape(-1) for k in ("start", "end", "ref_index"))
    counts = np.diff(bounds)
    if not (len(bounds) == len(frames) + 1 and bounds[0] == 0 and bounds[-1] == len(start) == len(end) == len(ref)
            and (counts >= 0).all()):
        raise ValueError(f"block bounds {bounds.tolist()[:4]} do not split {len(start)} blocks "
                         f"into {len(frames)} sequences")
    if not frames:
        return []
    n_frames = np.array([len(P) for P in frames], dtype=np.int64)
    first_frame = np.r_[0, np.cumsum(n_frames)]
    seq_of_row = np.repeat(np.arange(len(frames)), np.maximum(counts, 0))
    first_row = np.zeros(len(start), dtype=bool)
    first_row[bounds[:-1][counts > 0]] = True
    follows = np.r_[False, start[1:] == end[:-1] + 1]
    row_ok = (start <= ref) & (ref <= end) & np.where(first_row, start == 0, follows)
    last_ok = np.ones(len(frames), dtype=bool)
    last_ok[counts > 0] = end[bounds[1:][counts > 0] - 1] == n_frames[counts > 0] - 1
    seq_ok = (counts > 0) & last_ok
    np.logical_and.at(seq_ok, seq_of_row, row_ok)
    if not seq_ok.all():
        k = int(np.flatnonzero(~seq_ok)[0])
        raise ValueError(f"summary of {names[k]}: blocks do not tile {names[k]}'s {n_frames[k]} frames")
    if len({P.shape[1] for P in frames}) > 1:  # one pass needs one width: a sequence at a time
        return [summaries_from_columns({"start": start[a:b], "end": end[a:b], "ref_index": ref[a:b]}, [0, b - a],
                                       [P], delta, [name])[0]
                for a, b, P, name in zip(bounds[:-1], bounds[1:], frames, names)]
    X = np.concatenate(frames) if len(frames) > 1 else frames[0]
    global_ref = ref + first_frame[seq_of_row]
    refs = X[global_ref].astype(np.float64)
    far = np.flatnonzero(_reference_distances(X, np.repeat(global_ref, end - start + 1)) > delta * delta)
    if len(far):
        k = int(np.searchsorted(first_frame, far[0], side="right") - 1)
        raise ValueError(f"summary of {names[k]}: a frame lies farther than delta from its block reference")
    return [Summary(start[a:b], end[a:b], ref[a:b], refs[a:b], delta, int(m))
            for a, b, m in zip(bounds[:-1], bounds[1:], n_frames)]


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
    """Check that ``summary`` describes the sequence ``P``; raise ``ValueError`` if not.

    Parameters
    ----------
    summary : Summary
        Blocks claimed to belong to ``P``.
    P : numpy.ndarray
        Checked frames, float64 or float32 (see :func:`wtsj_core.validation.check_frames`).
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
