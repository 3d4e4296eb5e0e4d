"""The l-epsilon-join facade: matching matrix -> filtering -> refinement -> maximal connections."""
from __future__ import annotations

import numpy as np

from .connection import Connection, connections_from_array
from .filtering import _candidate_regions, _sorted_regions, whole_matrix_region
from .flooding import _flood_region
from .matching import _matching_matrix_checked
from .maximal import maximal_connections
from .skywave import _skywave_region
from .validation import check_eps, check_l, check_matrix, check_pair

METHODS = {"flood": _flood_region, "skywave": _skywave_region}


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
        ``(k, 4)`` int64 rows ``(p_start, p_end, q_start, q_end)``, sorted.
    """
    kernel = _check_method(method)
    found = []
    for r0, r1, c0, c1 in regions:
        if r1 - r0 + 1 < l or c1 - c0 + 1 < l:
            continue
        sub = np.ascontiguousarray(M[r0 : r1 + 1, c0 : c1 + 1])
        rows = kernel(sub, l)
        if rows.shape[0]:
            rows = maximal_connections(rows)
            rows += np.array([r0, r0, c0, c0], dtype=np.int64)
            found.append(rows)
    if not found:
        return np.empty((0, 4), dtype=np.int64)
    rows = np.concatenate(found)
    return rows[np.lexsort((rows[:, 1], rows[:, 3], rows[:, 2], rows[:, 0]))] if len(found) > 1 else rows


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
    return connections_from_array(_join_checked(M, l, method, use_filter))


def _join_checked(M: np.ndarray, l: int, method: str, use_filter: bool) -> np.ndarray:
    if l > M.shape[0] or l > M.shape[1]:
        return np.empty((0, 4), dtype=np.int64)
    return refine_regions(M, find_regions(M, l, use_filter), l, method)


def l_eps_join(P, Q, eps, l, *, method: str = "flood", use_filter: bool = True) -> list[Connection]:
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
    method : {"flood", "skywave"}
        Refinement algorithm; both return the same connections.
    use_filter : bool
        Run the filtering step (default True).

    Returns
    -------
    list of Connection
        Sorted by ``(p_start, q_start, p_end, q_end)``.
    """
    P, Q = check_pair(P, Q)
    eps = check_eps(eps)
    l = check_l(l)
    _check_method(method)
    if l > P.shape[0] or l > Q.shape[0]:
        return []
    M = _matching_matrix_checked(P, Q, eps)
    return connections_from_array(_join_checked(M, l, method, use_filter))
