"""Online query: join a new recording with a library through an in-memory index of block references.

:class:`BlockIndex` holds the library's features, block summaries and the job's grid (the run's
stored projection, cells of side :func:`wtsj_core.block_pairs.cell_side`, the grid the Spark join
used). A query

1. summarizes the recording with the run's delta (:func:`wtsj_core.summarize`);
2. looks its block references up in the grid: a query block meets the library blocks of its 3^k
   neighbour cells (Chebyshev distance <= 1 between cell keys). The library's references are
   stored sorted by cell, so the blocks of neighbouring cells are a few contiguous slices; one
   compiled pass (:func:`wtsj_core.block_pairs.grid_pairs`) tests each pair in them with the
   exact test of the join's block matrix, against :func:`wtsj_core.block_pairs.block_threshold`.
   Projections never increase distances, so no pair that may hold matching frames is missed;
3. keeps the library sequences whose matched blocks pass the block-level filter
   (:func:`wtsj_core.blockwise.matched_blocks_may_connect`, Lemma 4.1);
4. joins the recording block-wise (:func:`wtsj_core.join_trusted`) with those sequences only, on
   every core.

The answer equals joining the recording with every library sequence: a sequence skipped in step 2
or 3 has a block matrix on which the join's own block filter finds no region.

Typical use::

    index = BlockIndex.load("out")                  # parameters of the latest finished run
    rows = index.query(load_features("new.amc"))    # DataFrame, columns jobs.results.ROW_COLUMNS
"""
from __future__ import annotations

import os
from concurrent.futures import ThreadPoolExecutor
from dataclasses import dataclass, field
from pathlib import Path
from time import perf_counter

import numpy as np
import pandas as pd

from jobs.results import (ROW_COLUMNS, QueryError, RunParams, finish_rows, library_versions, read_features,
                          read_table, resolve_run)
from wtsj_core import Summary, join_trusted, summarize
from wtsj_core.summary import summaries_from_columns
from wtsj_core.block_pairs import block_threshold, cell_side, grid_pairs, grid_rows
from wtsj_core.blockwise import matched_blocks_may_connect
from wtsj_core.grid import cell_keys, fit_projection, sample_rows
from wtsj_core.screened_distance import frames32
from wtsj_core.validation import check_frames, check_sequence

_THREADS = os.cpu_count() or 1


@dataclass
class QueryStats:
    """What one online query did.

    Attributes
    ----------
    query_blocks : int
        Blocks of the recording.
    block_tests : int
        Reference pairs in neighbouring cells (query block x library block), each tested exactly.
    block_pairs_matched : int
        Block pairs within the block threshold (``eps + 2 delta``, see
        :func:`wtsj_core.block_pairs.block_threshold`).
    sequences_matched, sequences_joined, sequences_connectable : int
        Library sequences with a matched block pair / passing the block filter / connected.
    connections : int
        Maximal l-connections found.
    seconds : dict
        ``summarize``, ``lookup``, ``filter``, ``join`` wall times.
    """

    query_blocks: int = 0
    block_tests: int = 0
    block_pairs_matched: int = 0
    sequences_matched: int = 0
    sequences_joined: int = 0
    sequences_connectable: int = 0
    connections: int = 0
    seconds: dict = field(default_factory=lambda: dict.fromkeys(("summarize", "lookup", "filter", "join"), 0.0))


class BlockIndex:
    """An in-memory grid index of a library's block references, answering online queries.

    Parameters
    ----------
    features : dict
        ``seq_id -> (n_frames, d)`` feature matrices of the library.
    summaries : dict
        ``seq_id -> Summary`` of each sequence with radius ``delta``.
    projection : numpy.ndarray
        ``(k, d)`` orthonormal rows: the grid's projection.
    params : RunParams
        Join parameters (``eps``, ``l``, ``delta``, ``method``).
    """

    def __init__(self, features: dict, summaries: dict, projection: np.ndarray, params: RunParams):
        self.params = params
        self.seq_ids = sorted(features)
        if set(summaries) != set(self.seq_ids):
            raise ValueError("features and summaries must cover the same sequences")
        # Checked once, here; stored float32 features stay float32 until a query joins them.
        self._features = {s: check_frames(features[s], s) for s in self.seq_ids}
        self._summaries = {s: summaries[s] for s in self.seq_ids}
        self._frames: dict = {}  # seq_id -> (float64 frames, frames32), made on first use
        projection = np.ascontiguousarray(projection, dtype=np.float64)
        dims = {f.shape[1] for f in self._features.values()}
        if len(dims) > 1:
            raise ValueError(f"library sequences have different feature counts: {sorted(dims)}")
        self.dim = dims.pop() if dims else projection.shape[1]
        if projection.ndim != 2 or projection.shape[1] != self.dim:
            raise ValueError(f"projection must be (k, {self.dim}), got {projection.shape}")
        for s in self.seq_ids:
            if summaries[s].delta != params.delta:
                raise ValueError(f"summary of {s} has delta {summaries[s].delta}, the index uses {params.delta}")
        self.projection = projection
        self.threshold = block_threshold(params.eps, params.delta, params.delta)
        self.side = cell_side(params.eps, params.delta)
        self._build_grid()

    # -- construction ------------------------------------------------------------------------
    @classmethod
    def load(cls, out, eps=None, l=None, delta=None) -> "BlockIndex":
        """Load the index of a results folder: sequences, blocks and the run's grid projection.

        Parameters
        ----------
        out : str or Path
            Results folder written by the all-pairs job.
        eps, l, delta : optional
            Parameter set (default: the latest finished run's, see :func:`jobs.results.resolve_run`).

        Returns
        -------
        BlockIndex
            Over the sequences joined under these parameters.
        """
        params = resolve_run(out, eps, l, delta)
        if params.projection is None:
            raise QueryError(f"run {params.run_id} in {out} stored no grid projection")
        versions = library_versions(out, params)
        runs = params.state.done_runs
        with ThreadPoolExecutor(max_workers=1) as pool:  # the two reads release the GIL: both at once
            blocks = pool.submit(_read_blocks, out, versions, runs, params.delta)
            features = read_features(out, versions=versions, runs=runs)
            blocks = blocks.result()
        features = {s: check_frames(f, s) for s, f in features.items()}  # a bad frame named as such
        missing = sorted(set(versions) - set(features))
        if missing:
            raise QueryError(f"{out}: sequences table lacks joined sequences {missing[:3]}")
        summaries = _summaries_of(out, blocks, features, params.delta)
        return cls(features, summaries, params.projection, params)

    @classmethod
    def from_features(cls, features: dict, eps: float, l: int, delta: float, *, method: str = "flood",
                      dims: int = 2, seed: int = 0) -> "BlockIndex":
        """Build an index straight from feature matrices (no results folder).

        Parameters
        ----------
        features : dict
            ``seq_id -> (n_frames, d)`` library sequences.
        eps, l, delta, method
            Join parameters.
        dims : int
            Grid dimensions k; the projection is the references' k leading principal axes
            (:func:`wtsj_core.grid.fit_projection`, as in the Spark job).
        seed : int
            Seed of the reference sample the axes are fitted on.

        Returns
        -------
        BlockIndex
        """
        summaries = {s: summarize(f, delta) for s, f in features.items()}
        refs = np.concatenate([summaries[s].refs for s in sorted(summaries)])
        axes = fit_projection(sample_rows(refs, seed), dims, seed)
        params = RunParams("in-memory", ("in-memory",), float(eps), int(l), float(delta), method, axes)
        return cls(features, summaries, axes, params)

    def _build_grid(self) -> None:
        refs = [self._summaries[s].refs for s in self.seq_ids]
        empty = np.zeros(0, np.int64)
        unsorted = np.concatenate(refs) if refs else np.zeros((0, self.dim))
        seq_of = np.concatenate([np.full(len(r), k, dtype=np.int64) for k, r in enumerate(refs)] or [empty])
        blk = np.concatenate([np.arange(len(r), dtype=np.int64) for r in refs] or [empty])
        lengths = np.concatenate([self._summaries[s].lengths for s in self.seq_ids] or [empty])
        cells = cell_keys(unsorted, self.projection, self.side)
        sort = np.lexsort(cells.T[::-1]) if len(cells) else empty
        # References in grid order, stored transposed for the lookup kernel; _refs is its (n, d) view.
        self._refs_t = np.ascontiguousarray(unsorted[sort].T)
        self._refs = self._refs_t.T
        self._seq_of, self._blk, self._len = seq_of[sort], blk[sort], lengths[sort]
        self._rows = grid_rows(cells[sort])

    @property
    def n_blocks(self) -> int:
        """Library blocks in the index."""
        return int(self._refs.shape[0])

    # -- querying ----------------------------------------------------------------------------
    def lookup(self, summary: Summary, stats: QueryStats | None = None) -> tuple[np.ndarray, np.ndarray]:
        """Find every (query block, library block) pair whose references are within the block threshold.

        Only blocks in neighbouring grid cells (Chebyshev distance <= 1 between cell keys) are
        compared, each with the exact test (:func:`wtsj_core.block_pairs.grid_pairs`).

        Parameters
        ----------
        summary : Summary
            Blocks of the query (radius ``delta``).
        stats : QueryStats, optional
            Receives the number of reference pairs in neighbouring cells and of matches.

        Returns
        -------
        tuple of numpy.ndarray
            ``(query_block, library_row)`` int64 arrays; ``library_row`` indexes the grid order.
        """
        keys = cell_keys(summary.refs, self.projection, self.side)
        q, lib, tested = grid_pairs(summary.refs, keys, self._refs_t, self._rows, self.threshold)
        if stats is not None:
            stats.block_tests += tested
            stats.block_pairs_matched += len(q)
        return q, lib

    def candidates(self, summary: Summary, stats: QueryStats | None = None) -> list[str]:
        """Library sequences whose matched blocks pass the block-level filter (may connect).

        Parameters
        ----------
        summary : Summary
            Blocks of the query.
        stats : QueryStats, optional
            Receives lookup and filter counts and times.

        Returns
        -------
        list of str
            Sorted sequence ids; every other library sequence provably has no l-connection.
        """
        stats = stats if stats is not None else QueryStats()
        t0 = perf_counter()
        q, lib = self.lookup(summary, stats)
        t1 = perf_counter()
        seq = self._seq_of[lib]
        order = np.argsort(seq, kind="stable")
        q, lib, seq = q[order], lib[order], seq[order]
        starts = np.flatnonzero(np.r_[True, seq[1:] != seq[:-1]]) if len(seq) else np.zeros(0, np.int64)
        bounds = np.r_[starts, len(seq)]
        survivors = []
        lengths = summary.lengths
        for a, b in zip(bounds[:-1], bounds[1:]):
            sel_q, sel_lib = q[a:b], lib[a:b]
            if matched_blocks_may_connect(sel_q, self._blk[sel_lib], lengths[sel_q], self._len[sel_lib], self.params.l):
                survivors.append(self.seq_ids[int(seq[a])])
        stats.sequences_matched += len(starts)
        stats.sequences_joined += len(survivors)
        stats.seconds["lookup"] += t1 - t0
        stats.seconds["filter"] += perf_counter() - t1
        return survivors

    def _joined_frames(self, seq_id: str):
        # float64 frames (exactly the stored float32 values) and their frames32, made on a
        # sequence's first join and kept (a lost race only makes them twice).
        made = self._frames.get(seq_id)
        if made is None:
            frames = np.ascontiguousarray(self._features[seq_id], dtype=np.float64)
            made = self._frames[seq_id] = (frames, frames32(frames))
        return made

    def query_with_stats(self, features) -> tuple[pd.DataFrame, QueryStats]:
        """Join a recording with the library; also report the work done.

        Parameters
        ----------
        features : array_like
            ``(n_frames, d)`` feature matrix of the recording (``d`` as in the library).

        Returns
        -------
        tuple
            ``(rows, stats)``: rows with columns :data:`jobs.results.ROW_COLUMNS` (the recording is
            the query: ``time_scale = query length / sequence length``), and a :class:`QueryStats`.
        """
        P = check_sequence(features, "query")
        if P.shape[1] != self.dim:
            raise ValueError(f"query has {P.shape[1]} features per frame, the library has {self.dim}")
        stats = QueryStats()
        t0 = perf_counter()
        sP = summarize(P, self.params.delta)
        stats.query_blocks = sP.n_blocks
        stats.seconds["summarize"] += perf_counter() - t0
        found = []
        survivors = self.candidates(sP, stats)
        t1 = perf_counter()

        p32 = frames32(P)

        def join(seq_id):
            Q, q32 = self._joined_frames(seq_id)
            return join_trusted(P, Q, sP, self._summaries[seq_id], self.params.eps, self.params.l,
                                method=self.params.method, frames32=(p32, q32))[0]

        # The core's kernels release the GIL, so candidates join on every core.
        with ThreadPoolExecutor(max_workers=min(_THREADS, max(1, len(survivors)))) as pool:
            joined = list(pool.map(join, survivors))
        for seq_id, rows in zip(survivors, joined):
            if len(rows):
                found.append(pd.DataFrame({"seq": seq_id, "query_start": rows[:, 0], "query_end": rows[:, 1],
                                           "seq_start": rows[:, 2], "seq_end": rows[:, 3]}))
        stats.seconds["join"] += perf_counter() - t1
        stats.sequences_connectable = len(found)
        empty = pd.DataFrame({c: pd.Series(dtype=np.int64) for c in ROW_COLUMNS[1:5]}).assign(seq=pd.Series(dtype=object))
        result = finish_rows(pd.concat(found, ignore_index=True) if found else empty)
        stats.connections = len(result)
        return result, stats

    def query(self, features) -> pd.DataFrame:
        """Join a recording with the library: every maximal l-connection with any library sequence.

        Parameters
        ----------
        features : array_like
            ``(n_frames, d)`` feature matrix of the recording.

        Returns
        -------
        pandas.DataFrame
            Columns :data:`jobs.results.ROW_COLUMNS`, sorted by sequence, then query position.
        """
        return self.query_with_stats(features)[0]


def _read_blocks(out, versions: dict, runs, delta: float) -> pd.DataFrame:
    # The current blocks of the joined sequences, sorted by sequence and block.
    blocks = read_table(out, "blocks", columns=["seq_id", "version", "block_idx", "start", "end", "ref_index"],
                        filters=[("delta", "=", delta), ("run_id", "in", sorted(runs))])
    blocks = blocks[blocks.version.to_numpy() == blocks.seq_id.map(versions).to_numpy()]
    return blocks.drop_duplicates(["seq_id", "block_idx"]).sort_values(["seq_id", "block_idx"], kind="stable")


def _summaries_of(out, blocks: pd.DataFrame, features: dict, delta: float) -> dict:
    # Every sequence's Summary from its sorted blocks, checked against its features at once.
    # One slice of the sorted columns per sequence (grouping in pandas costs more than the rest).
    seq = blocks.seq_id.to_numpy(dtype=object)
    first = np.flatnonzero(np.r_[True, seq[1:] != seq[:-1]]) if len(seq) else np.zeros(0, dtype=np.int64)
    bounds = np.r_[first, len(seq)]
    block_idx = blocks.block_idx.to_numpy()
    ids = [seq[a] for a in bounds[:-1]]
    numbered = block_idx == np.arange(len(block_idx)) - np.repeat(bounds[:-1], np.diff(bounds))
    if not numbered.all():
        bad = ids[int(np.searchsorted(bounds, np.flatnonzero(~numbered)[0], side="right") - 1)]
        raise QueryError(f"{out}: blocks of {bad} (delta {delta:g}) are not numbered 0, 1, ...")
    columns = {name: blocks[name].to_numpy() for name in ("start", "end", "ref_index")}
    try:
        made = summaries_from_columns(columns, bounds, [features[s] for s in ids], delta, ids)
    except ValueError as exc:
        raise QueryError(f"{out}: blocks do not fit their features: {exc}") from None
    summaries = dict(zip(ids, made))
    missing = sorted(set(features) - set(summaries))
    if missing:
        raise QueryError(f"{out}: blocks table lacks sequences {missing[:3]} for delta {delta:g}")
    return summaries


def read_query_features(path, asf=None, npy: bool = False, *, frame_rate: float | None = None,
                        joint_map=None) -> tuple[np.ndarray, float | None, int]:
    """Read the features of a recording to query with: a motion file or a ``.npy`` matrix.

    Parameters
    ----------
    path : str or Path
        AMC or BVH file, or ``.npy`` features if ``npy``.
    asf : str or Path, optional
        Skeleton of an AMC file (default: the one :func:`wtsj_core.mocap.find_skeleton` finds).
    npy : bool
        Read ``path`` as an ``(n_frames, 30)`` feature matrix (taken to be at the library rate).
    frame_rate : float, optional
        The library frame rate to resample a motion file to (``RunParams.frame_rate``).
    joint_map : mapping of str to str, optional
        Body point -> joint name, for a rig the tables do not know.

    Returns
    -------
    tuple
        ``(features, source_rate, source_frames)``: ``(n_frames, d)`` float32 features at
        ``frame_rate``, and the recording's own frame rate (None for ``.npy``) and frame count.

    Raises
    ------
    ValueError
        Malformed file (:class:`wtsj_core.mocap.MocapParseError` for motion files), or one too
        long to join (:func:`wtsj_core.transitions.check_frame_count`).
    OSError
        Missing file.
    """
    from wtsj_core.transitions import check_frame_count

    path = Path(path)
    if not path.is_file():
        raise FileNotFoundError(f"no such file: {path}")
    if npy:
        from wtsj_core.feature_file import read_feature_file

        features = read_feature_file(path)
        check_frame_count(len(features), path.name)
        return features, None, len(features)
    from wtsj_core.mocap import load_recording

    features, source_rate, source_frames = load_recording(path, asf, frame_rate=frame_rate, joint_map=joint_map)
    check_frame_count(len(features), path.name)
    return features, source_rate, source_frames
