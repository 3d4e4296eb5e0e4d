"""The l-epsilon-join facade: matching matrix -> filtering -> refinement -> maximal connections.

Pair-wise: the whole frame matrix is computed. Block-wise (``delta`` or ``summaries`` given): the
block matrix is computed and filtered first, and frame distances only inside matching block pairs
of surviving block regions. Both return exactly the same connections.
"""
from __future__ import annotations

from time import perf_counter

import numba
import numpy as np

from .blockwise import BlockCandidates, block_matching_matrix, block_regions, region_matrix
from .connection import Connection, connections_from_array
from .filtering import _candidate_regions, _sorted_regions, whole_matrix_region
from .flooding import flood_region, flood_region_counted
from .matching import matching_matrix_trusted
from .maximal import maximal_rows
from .region_runs import region_may_connect
from .screened_distance import Frames32, screen_pair
from .skywave import skywave_region
from .stats import JoinStats
from .summary import Summary, check_summary, summarize
from .validation import check_delta, check_eps, check_l, check_matrix, check_pair

METHODS = {"flood": flood_region, "skywave": skywave_region}
_EMPTY = np.empty((0, 4), dtype=np.int64)


def _check_method(method: str):
    try:
        return METHODS[method]
    except (KeyError, TypeError):
        raise ValueError(f"method must be one of {sorted(METHODS)}, got {method!r}") from None


def find_regions(M: np.ndarray, l: int, use_filter: bool = True) -> np.ndarray:
    """Return the regions the refinement must search: the filter's candidates, or all of ``M``.

    Parameters
    ----------
    M : numpy.ndarray
        Checked uint8 matching matrix.
    l : int
        Minimum score.
    use_filter : bool
        False searches the whole matrix (for comparisons and benchmarks).

    Returns
    -------
    numpy.ndarray
        ``(k, 4)`` int64 inclusive regions ``(row_first, row_last, col_first, col_last)``.
    """
    if not use_filter:
        return whole_matrix_region(M)
    ones_r = np.ones(M.shape[0], dtype=np.int64)
    ones_c = np.ones(M.shape[1], dtype=np.int64)
    return _sorted_regions(_candidate_regions(M, l, ones_r, ones_c))


def refine_regions(M: np.ndarray, regions: np.ndarray, l: int, method: str = "flood") -> np.ndarray:
    """Find the maximal l-connections inside each region and return them in matrix coordinates.

    Parameters
    ----------
    M : numpy.ndarray
        Checked uint8 matching matrix.
    regions : numpy.ndarray
        Pairwise disjoint regions from :func:`find_regions`.
    l : int
        Minimum score.
    method : {"flood", "skywave"}
        Refinement algorithm.

    Returns
    -------
    numpy.ndarray
        ``(k, 4)`` int64 rows ``(p_start, p_end, q_start, q_end)`` (not sorted across regions).
    """
    return _refine_counted(M, regions, l, method)[0]


def _refine_counted(M: np.ndarray, regions: np.ndarray, l: int, method: str) -> tuple[np.ndarray, int]:
    # refine_regions, plus the nodes of all regions (the flood counts them in its reach pass).
    kernel = _check_method(method)
    found = [_EMPTY]
    nodes = 0
    for region in regions:
        r0, r1, c0, c1 = region
        if r1 - r0 + 1 < l or c1 - c0 + 1 < l:
            nodes += _count_nodes(M, region[None, :])
            continue
        A = np.ascontiguousarray(M[r0 : r1 + 1, c0 : c1 + 1])
        if kernel is flood_region:
            rows, region_nodes = flood_region_counted(A, l)
        else:
            rows, region_nodes = kernel(A, l), _count_nodes(A, np.array([[0, r1 - r0, 0, c1 - c0]]))
        nodes += region_nodes
        if rows.shape[0]:
            found.append(maximal_rows(rows) + np.array([r0, r0, c0, c0], dtype=np.int64))
    return np.concatenate(found), nodes


@numba.njit(cache=True, nogil=True)
def _count_nodes(M, regions):
    total = 0
    for k in range(regions.shape[0]):
        for i in range(regions[k, 0], regions[k, 1] + 1):
            for j in range(regions[k, 2], regions[k, 3] + 1):
                total += M[i, j]
    return total


def _join_frames(M, l, method, use_filter, stats, offset=(0, 0)) -> np.ndarray:
    t0 = perf_counter()
    regions = find_regions(M, l, use_filter)
    t1 = perf_counter()
    rows, nodes = _refine_counted(M, regions, l, method)
    t2 = perf_counter()
    stats.seconds["filter"] += t1 - t0
    stats.seconds["refine"] += t2 - t1
    stats.regions += len(regions)
    stats.nodes += nodes
    return rows + np.array([offset[0], offset[0], offset[1], offset[1]], dtype=np.int64)


def join_matrix(M, l, *, method: str = "flood", use_filter: bool = True) -> list[Connection]:
    """Find every maximal l-connection of an epsilon-matching matrix.

    Parameters
    ----------
    M : array_like
        2-D boolean matrix, rows = P and columns = Q (0/1 numbers are accepted too).
    l : int
        Minimum score ``min(p_len, q_len)`` of a connection, ``>= 1``.
    method : {"flood", "skywave"}
        Refinement algorithm; both return the same connections.
    use_filter : bool
        Run the filtering step first (default); False refines the whole matrix.

    Returns
    -------
    list of Connection
        Sorted by ``(p_start, q_start, p_end, q_end)``; empty if ``l`` exceeds either side.
    """
    M = check_matrix(M)
    l = check_l(l)
    _check_method(method)
    if l > M.shape[0] or l > M.shape[1]:
        return []
    return connections_from_array(_join_frames(M, l, method, use_filter, JoinStats(*M.shape)))


def _resolve_summaries(P, Q, delta, summaries):
    if summaries is None:
        delta = check_delta(delta)
        return summarize(P, delta), summarize(Q, delta)
    try:
        sP, sQ = summaries
    except (TypeError, ValueError):
        raise ValueError("summaries must be a pair (summary of P, summary of Q)") from None
    check_summary(sP, P, "P")
    check_summary(sQ, Q, "Q")
    if delta is not None and (check_delta(delta) != sP.delta or delta != sQ.delta):
        raise ValueError(f"delta {delta} differs from the summaries' ({sP.delta}, {sQ.delta})")
    return sP, sQ


def join_sequences(
    P, Q, eps, l, *, delta=None, summaries=None, method: str = "flood", use_filter: bool = True
) -> tuple[np.ndarray, JoinStats]:
    """Join two sequences and report the work done; the engine behind :func:`l_eps_join`.

    Parameters
    ----------
    P, Q, eps, l, delta, summaries, method, use_filter
        As for :func:`l_eps_join`.

    Returns
    -------
    tuple
        ``(rows, stats)``: ``(k, 4)`` int64 ``(p_start, p_end, q_start, q_end)`` sorted like the
        connections, and a :class:`JoinStats`.
    """
    P, Q = check_pair(P, Q)
    eps = check_eps(eps)
    l = check_l(l)
    _check_method(method)
    if delta is None and summaries is None:
        return _join_pairwise(P, Q, eps, l, method, use_filter)
    sP, sQ = _resolve_summaries(P, Q, delta, summaries)
    return join_trusted(P, Q, sP, sQ, eps, l, method=method, use_filter=use_filter)


def _join_pairwise(P, Q, eps, l, method, use_filter) -> tuple[np.ndarray, JoinStats]:
    stats = JoinStats(len(P), len(Q))
    if l > len(P) or l > len(Q):
        return _EMPTY.copy(), stats
    t0 = perf_counter()
    M = matching_matrix_trusted(P, Q, eps)
    stats.seconds["matrix"] += perf_counter() - t0
    stats.distances_computed = len(P) * len(Q)
    return _finish(_join_frames(M, l, method, use_filter, stats), stats)


def join_trusted(
    P: np.ndarray, Q: np.ndarray, sP: Summary, sQ: Summary, eps: float, l: int, *,
    method: str = "flood", use_filter: bool = True, blocks: BlockCandidates | None = None,
    frames32: tuple[Frames32, Frames32] | None = None,
) -> tuple[np.ndarray, JoinStats]:
    """Join two checked sequences block-wise with their summaries; nothing is re-checked.

    The engine of :func:`join_sequences` for callers that validate each sequence once and join it
    many times (the Spark join stage, the online index): it skips the per-call checks of both
    sequences and both summaries.

    Parameters
    ----------
    P, Q : numpy.ndarray
        ``(m, d)`` and ``(n, d)`` C-contiguous float64 finite frames (as from
        :func:`wtsj_core.validation.check_sequence`).
    sP, sQ : Summary
        ``summarize(P, delta_p)`` and ``summarize(Q, delta_q)``.
    eps : float
        Matching threshold, ``>= 0``.
    l : int
        Minimum score, ``>= 1``.
    method : {"flood", "skywave"}
        Refinement algorithm.
    use_filter : bool
        Run the filtering steps (default True).
    blocks : BlockCandidates, optional
        :func:`wtsj_core.blockwise.block_candidates` of these summaries, if the caller's pre-test
        already made it (with ``use_filter``); the block matrix is then not built again.
    frames32 : tuple of Frames32, optional
        :func:`wtsj_core.screened_distance.frames32` of ``P`` and ``Q``, made once per sequence
        by callers that join it many times.

    Returns
    -------
    tuple
        ``(rows, stats)`` exactly as :func:`join_sequences` returns for these inputs.
    """
    stats = JoinStats(len(P), len(Q))
    if l > len(P) or l > len(Q):
        return _EMPTY.copy(), stats
    return _finish(_join_blockwise(P, Q, sP, sQ, eps, l, method, use_filter, stats, blocks, frames32), stats)


def _finish(rows: np.ndarray, stats: JoinStats) -> tuple[np.ndarray, JoinStats]:
    if len(rows) > 1:
        rows = rows[np.lexsort((rows[:, 3], rows[:, 1], rows[:, 2], rows[:, 0]))]
    stats.connections = len(rows)
    return rows, stats


def _join_blockwise(P, Q, sP: Summary, sQ: Summary, eps, l, method, use_filter, stats, blocks=None,
                    frames32=None) -> np.ndarray:
    stats.blocks_p, stats.blocks_q = sP.n_blocks, sQ.n_blocks
    t0 = perf_counter()
    B = block_matching_matrix(sP, sQ, eps) if blocks is None else blocks.matrix
    stats.block_pairs_matched = int(np.count_nonzero(B))
    t1 = perf_counter()
    regions = block_regions(B, sP, sQ, l, use_filter) if blocks is None or not use_filter else blocks.regions
    stats.block_regions = len(regions)
    stats.seconds["matrix"] += t1 - t0
    stats.seconds["filter"] += perf_counter() - t1
    found = [_EMPTY]
    p32, q32 = (None, None) if frames32 is None else frames32
    screen = screen_pair(P, Q, eps, sP.delta, sQ.delta, p32=p32, q32=q32) if len(regions) else None
    # A region the frame-level filter would drop at once is told apart without filling it.
    probe = use_filter and screen is not None
    BT = np.ascontiguousarray(B.T) if probe else None
    for region in regions:
        if probe:
            t2 = perf_counter()
            may_connect, computed = region_may_connect(P, Q, sP, sQ, B, BT, region, eps, l, screen)
            stats.distances_computed += computed
            stats.seconds["filter"] += perf_counter() - t2
            if not may_connect:
                continue
        t2 = perf_counter()
        M, computed = region_matrix(P, Q, sP, sQ, B, region, eps, screen)
        stats.seconds["matrix"] += perf_counter() - t2
        stats.distances_computed += computed
        if computed:
            offset = (sP.start[region[0]], sQ.start[region[2]])
            found.append(_join_frames(M, l, method, use_filter, stats, offset))
    return np.concatenate(found)


def l_eps_join(
    P, Q, eps, l, *, delta=None, summaries=None, method: str = "flood", use_filter: bool = True
) -> list[Connection]:
    """Join two sequences: every maximal l-connection of their epsilon-matching matrix.

    Parameters
    ----------
    P : array_like
        ``(m, d)`` frames (1-D means ``d = 1``); rows of the matching matrix.
    Q : array_like
        ``(n, d)`` frames; columns of the matching matrix.
    eps : float
        Frames match when their Euclidean distance is ``<= eps``.
    l : int
        Minimum score of a connection, ``>= 1``.
    delta : float, optional
        Join block-wise with blocks of this radius (``> 0``); the answer is the same.
    summaries : tuple of Summary, optional
        Precomputed ``(summarize(P, delta), summarize(Q, delta))`` to join block-wise with.
    method : {"flood", "skywave"}
        Refinement algorithm; both return the same connections.
    use_filter : bool
        Run the filtering steps (default True).

    Returns
    -------
    list of Connection
        Sorted by ``(p_start, q_start, p_end, q_end)``.
    """
    rows, _ = join_sequences(
        P, Q, eps, l, delta=delta, summaries=summaries, method=method, use_filter=use_filter
    )
    return connections_from_array(rows)
