"""From maximal connections to transitions: families of near-duplicates, the best path, the cut.

A pair of real takes has many maximal l-connections that are near-copies of each other (shifted
by a few frames), lying in a few bundles that a picture of the matching matrix shows apart (one
gait cycle apart, say). :func:`connection_families` groups them by a fixed rule:

    a connection's *line* is the straight line from its first frame pair to its last. Two
    connections are *linked* when their P intervals overlap, their Q intervals overlap, and their
    lines stay within ``tolerance`` frames of each other: in Q over the common P range and in P
    over the common Q range (lines are straight, so it suffices to compare them at the ends of
    the common ranges). A *family* is a connected component of the linked relation. Families are
    numbered 0, 1, ... in the order of their first member in the input.

The default tolerance is :data:`FAMILY_TOLERANCE_SECONDS` (a quarter of a second, a small part of
a gait cycle) at the library frame rate. The rule only reads the intervals and is decided in
integers, so it is deterministic and independent of the input order up to the numbering. :func:`family_representatives` picks one connection per family: the longest
(the highest score, then the most frames in both), then the one whose best path has the smallest
mean frame distance, then the first.

:func:`best_path` is the transition path through a connection: the monotone path (steps
``(1, 0)``, ``(0, 1)``, ``(1, 1)``, as connections are defined) from its first to its last frame
pair through epsilon-matching pairs only, with the smallest sum of frame distances (dynamic time
warping restricted to matching nodes). :func:`best_cut` is the pair of that path where the two
poses are closest: where a splice should switch from P to Q.
"""
from __future__ import annotations

import math
import numbers

import numba
import numpy as np

from .matching import _squared_distance
from .validation import check_eps, check_pair


@numba.njit(cache=True, nogil=True)
def _find(parent, x):
    while parent[x] != x:
        parent[x] = parent[parent[x]]
        x = parent[x]
    return x


FAMILY_TOLERANCE_SECONDS = 0.25  # how far apart two connections' lines may be and still be one family


def family_tolerance(frame_rate: float) -> int:
    """The family tolerance in frames at ``frame_rate``: :data:`FAMILY_TOLERANCE_SECONDS`, at least 1.

    Parameters
    ----------
    frame_rate : float
        Frames per second of the library.

    Returns
    -------
    int
    """
    return max(1, int(round(FAMILY_TOLERANCE_SECONDS * float(frame_rate))))


@numba.njit(cache=True, nogil=True)
def _line_gap_within(r0, r1, r2, r3, s0, s1, s2, s3, at, tolerance):
    # |line_r(at) - line_s(at)| <= tolerance for lines x -> y through (r0, r2)..(r1, r3), in
    # integers: y(x) * d = y0 * d + (x - x0) * (y1 - y0), d = max(x1 - x0, 1).
    dr, ds = max(r1 - r0, 1), max(s1 - s0, 1)
    nr = r2 * dr + (at - r0) * (r3 - r2)
    ns = s2 * ds + (at - s0) * (s3 - s2)
    return abs(nr * ds - ns * dr) <= tolerance * dr * ds


@numba.njit(cache=True, nogil=True)
def _linked(r0, r1, r2, r3, s0, s1, s2, s3, tolerance):
    p0, p1 = max(r0, s0), min(r1, s1)
    q0, q1 = max(r2, s2), min(r3, s3)
    if p0 > p1 or q0 > q1:
        return False
    # Q along the common P range, then P along the common Q range, at both ends of each.
    return (_line_gap_within(r0, r1, r2, r3, s0, s1, s2, s3, p0, tolerance)
            and _line_gap_within(r0, r1, r2, r3, s0, s1, s2, s3, p1, tolerance)
            and _line_gap_within(r2, r3, r0, r1, s2, s3, s0, s1, q0, tolerance)
            and _line_gap_within(r2, r3, r0, r1, s2, s3, s0, s1, q1, tolerance))


@numba.njit(cache=True, nogil=True)
def _family_roots(rows, tolerance):
    # Union-find over every linked pair, each root the smallest index of its component.
    #
    # Rows are swept in p_start order; row s is tested only against later rows t that can be
    # linked to it. Linked rows overlap in P, so p_start[t] lies in s's P interval, and at
    # x = p_start[t] (the common P range's first frame) the lines are at most `tolerance` apart:
    # q_start[t] is within `tolerance` of s's line there. So the rows are bucketed in columns of
    # p_start, each column sorted by q_start, and for each column under s's P interval only the
    # rows whose q_start is within `tolerance` of s's line over that column are tested. Every
    # pair this skips fails the first of the four line tests, so the components are the same.
    k = rows.shape[0]
    order = np.argsort(rows[:, 0], kind="mergesort")
    p0, p1 = np.empty(k, dtype=np.int64), np.empty(k, dtype=np.int64)
    q0, q1 = np.empty(k, dtype=np.int64), np.empty(k, dtype=np.int64)
    for s in range(k):
        i = order[s]
        p0[s], p1[s], q0[s], q1[s] = rows[i, 0], rows[i, 1], rows[i, 2], rows[i, 3]
    width = max(tolerance, 16)
    first_column = p0[0] // width if k else 0
    n_columns = (p0[k - 1] // width - first_column + 1) if k else 0
    column_start = np.zeros(n_columns + 1, dtype=np.int64)
    for s in range(k):
        column_start[p0[s] // width - first_column + 1] += 1
    for c in range(n_columns):
        column_start[c + 1] += column_start[c]
    by_q = np.empty(k, dtype=np.int64)  # positions, each column's sorted by q_start
    q_of = np.empty(k, dtype=np.int64)
    p0_of = np.empty(k, dtype=np.int64)  # p_start, p_end, q_end of the rows in by_q order: read in sequence
    p1_of = np.empty(k, dtype=np.int64)
    q1_of = np.empty(k, dtype=np.int64)
    for c in range(n_columns):
        lo, hi = column_start[c], column_start[c + 1]
        inner = np.argsort(q0[lo:hi], kind="mergesort")
        for m in range(hi - lo):
            t = lo + inner[m]
            by_q[lo + m] = t
            q_of[lo + m], p0_of[lo + m], p1_of[lo + m], q1_of[lo + m] = q0[t], p0[t], p1[t], q1[t]
    parent = np.arange(k)
    # jump[m] > m: every position from m up to jump[m] - 1 of a column's q_start order holds a row
    # of one component (unions only merge, so this stays true). A row of s's own component needs
    # no test, and near-copies of a connection fill whole runs of a column, so runs are skipped.
    jump = np.arange(1, k + 1)
    # Neighbours in a column's q_start order are mostly near-copies: linking them first makes the
    # sweep below find most candidates in s's own component already (the components do not
    # depend on the order in which linked pairs are found).
    for c in range(n_columns):
        for m in range(column_start[c], column_start[c + 1] - 1):
            u, v = by_q[m], by_q[m + 1]
            a, b = _find(parent, u), _find(parent, v)
            if a != b and _linked(p0[u], p1[u], q0[u], q1[u], p0[v], p1[v], q0[v], q1[v], tolerance):
                if a < b:
                    parent[b] = a
                else:
                    parent[a] = b
    for s in range(k):
        r0, r1, r2, r3 = p0[s], p1[s], q0[s], q1[s]
        dr = max(r1 - r0, 1)
        a = _find(parent, s)
        last = min(r1 // width - first_column, n_columns - 1)
        for c in range(r0 // width - first_column, last + 1):
            x_lo = max(r0, (c + first_column) * width)
            x_hi = min(r1, (c + first_column) * width + width - 1)
            # s's line at x is (r2 * dr + (x - r0) * (r3 - r2)) / dr: its floor and ceiling at both ends.
            n_lo = r2 * dr + (x_lo - r0) * (r3 - r2)
            n_hi = r2 * dr + (x_hi - r0) * (r3 - r2)
            low = min(n_lo // dr, n_hi // dr) - tolerance
            high = max(-(-n_lo // dr), -(-n_hi // dr)) + tolerance  # ceilings
            lo, hi = column_start[c], column_start[c + 1]
            m = lo + np.searchsorted(q_of[lo:hi], low)
            while m < hi and q_of[m] <= high:
                t = by_q[m]
                t0, t1, t2, t3 = p0_of[m], p1_of[m], q_of[m], q1_of[m]
                # The first line test, at p_start[t] (the common P range's first frame), comes
                # before the component lookup: most candidates fail it.
                if t <= s or t0 > r1 or not _line_gap_within(r0, r1, r2, r3, t0, t1, t2, t3, t0, tolerance):
                    m += 1
                    continue
                b = _find(parent, t)
                if b == a:
                    after = jump[m]
                    while after < hi and _find(parent, by_q[after]) == a:
                        after = jump[after]
                    jump[m] = after
                    m = after
                    continue
                m += 1
                if _linked(r0, r1, r2, r3, t0, t1, t2, t3, tolerance):
                    if a < b:
                        parent[b] = a
                    else:
                        parent[a] = b
                        a = b  # the root of s's component now
    smallest = np.full(k, k, dtype=np.int64)  # per component (by its root): its smallest row index
    for s in range(k):
        root = _find(parent, s)
        smallest[root] = min(smallest[root], order[s])
    roots = np.empty(k, dtype=np.int64)
    for s in range(k):
        roots[order[s]] = smallest[_find(parent, s)]
    return roots


def connection_families(rows, tolerance: int | None = None) -> np.ndarray:
    """Family id of every connection of one pair (the rule in the module docstring).

    Parameters
    ----------
    rows : array_like
        ``(k, 4)`` ``(p_start, p_end, q_start, q_end)``, 0-based inclusive: whole numbers with
        ``0 <= start <= end <`` :data:`FRAME_LIMIT`.
    tolerance : int, optional
        Frames two linked connections' lines may be apart (default: :func:`family_tolerance` at
        120 fps, 30 frames).

    Returns
    -------
    numpy.ndarray
        ``(k,)`` int64 family ids, 0 for the family of ``rows[0]``, then in order of first member.

    Raises
    ------
    ValueError
        Rows that are not such connections, or a tolerance that is not a whole number >= 0.
    """
    return _numbered(_family_roots(_checked_rows(rows), _checked_tolerance(tolerance)))


FRAME_LIMIT = 2**20  # connections' frames lie below it: the line tests' integer products then fit in int64


def check_frame_count(n_frames: int, name: str) -> None:
    """Refuse a sequence too long for its connections' families: ``FRAME_LIMIT`` frames or more.

    Parameters
    ----------
    n_frames : int
        The sequence's frames at the library rate.
    name : str
        Named in the error.

    Raises
    ------
    ValueError
        If ``n_frames >= FRAME_LIMIT`` (2.4 hours at 120 fps).
    """
    if n_frames >= FRAME_LIMIT:
        raise ValueError(f"{name}: {n_frames:,} frames, more than the {FRAME_LIMIT - 1:,} a sequence may have")


def _checked_rows(rows) -> np.ndarray:
    # (k, 4) C-contiguous int64 connections, or a ValueError: whole numbers, start <= end, every
    # frame in 0 .. FRAME_LIMIT - 1.
    given = np.asarray(rows)
    if given.size and given.dtype.kind not in "iu":
        if given.dtype.kind != "f" or not np.all(np.isfinite(given)) or not np.all(given == np.round(given)):
            raise ValueError("connections must be whole frame numbers (p_start, p_end, q_start, q_end)")
    if not (given.size == 0 or (given.ndim == 2 and given.shape[1] == 4) or given.shape == (4,)):
        raise ValueError(f"connections must be (k, 4) rows (p_start, p_end, q_start, q_end), got shape {given.shape}")
    checked = np.ascontiguousarray(given.reshape(-1, 4), dtype=np.int64)
    if not _rows_within(checked, FRAME_LIMIT):
        raise ValueError(f"every connection needs 0 <= start <= end < {FRAME_LIMIT} in both sequences")
    return checked


@numba.njit(cache=True, nogil=True)
def _rows_within(rows, limit):
    for t in range(rows.shape[0]):
        if not (0 <= rows[t, 0] <= rows[t, 1] < limit and 0 <= rows[t, 2] <= rows[t, 3] < limit):
            return False
    return True


def _checked_tolerance(tolerance) -> int:
    # Lines of connections below FRAME_LIMIT are never more than FRAME_LIMIT apart, so a larger
    # tolerance links the same rows as FRAME_LIMIT does.
    if tolerance is None:
        return family_tolerance(120.0)
    if (isinstance(tolerance, bool) or not isinstance(tolerance, numbers.Real) or not math.isfinite(tolerance)
            or tolerance != int(tolerance) or tolerance < 0):
        raise ValueError(f"tolerance must be a whole number of frames >= 0, got {tolerance!r}")
    return min(int(tolerance), FRAME_LIMIT)


@numba.njit(cache=True, nogil=True)
def _numbered(roots):
    # Component ids 0, 1, ... in the order of each component's first member.
    k = roots.shape[0]
    label = np.full(k, -1, dtype=np.int64)
    out = np.empty(k, dtype=np.int64)
    count = 0
    for i in range(k):
        root = roots[i]
        if label[root] < 0:
            label[root] = count
            count += 1
        out[i] = label[root]
    return out


@numba.njit(cache=True, nogil=True)
def _longest_members(rows, families, n_families):
    # Per connection: does it have its family's longest key (score, then frames), and does it
    # share that key with another member (then the best path decides between them)?
    k = rows.shape[0]
    score = np.empty(k, dtype=np.int64)
    frames = np.empty(k, dtype=np.int64)
    best_score = np.full(n_families, -1, dtype=np.int64)
    best_frames = np.full(n_families, -1, dtype=np.int64)
    for i in range(k):
        p_len, q_len = rows[i, 1] - rows[i, 0] + 1, rows[i, 3] - rows[i, 2] + 1
        score[i], frames[i] = min(p_len, q_len), p_len + q_len
        f = families[i]
        if score[i] > best_score[f] or (score[i] == best_score[f] and frames[i] > best_frames[f]):
            best_score[f], best_frames[f] = score[i], frames[i]
    top = np.zeros(k, dtype=np.bool_)
    holders = np.zeros(n_families, dtype=np.int64)
    for i in range(k):
        f = families[i]
        top[i] = score[i] == best_score[f] and frames[i] == best_frames[f]
        holders[f] += top[i]
    tied = np.zeros(k, dtype=np.bool_)
    for i in range(k):
        tied[i] = top[i] and holders[families[i]] > 1
    return top, tied


@numba.njit(cache=True, nogil=True)
def _chosen(families, n_families, top, mean_costs):
    # Among each family's longest members, the smallest mean cost, then the first.
    pick = np.full(n_families, -1, dtype=np.int64)
    for i in range(families.shape[0]):
        if top[i]:
            f = families[i]
            if pick[f] < 0 or mean_costs[i] < mean_costs[pick[f]]:
                pick[f] = i
    chosen = np.zeros(families.shape[0], dtype=np.bool_)
    for f in range(n_families):
        chosen[pick[f]] = True
    return chosen


def pair_transitions(P, Q, rows, eps: float, tolerance: int | None = None) -> tuple[np.ndarray, np.ndarray]:
    """Transition families of one pair's connections and each family's representative.

    Parameters
    ----------
    P, Q : numpy.ndarray
        The pair's frames (rows = P).
    rows : array_like
        ``(k, 4)`` its maximal connections, inside the sequences (as in
        :func:`connection_families`).
    eps : float
        The matching threshold they were found with.
    tolerance : int, optional
        The family tolerance in frames (see :func:`connection_families`).

    Returns
    -------
    tuple of numpy.ndarray
        ``(family, representative)``, exactly as :func:`connection_families` and
        :func:`family_representatives` (with every best path's mean cost) give them. The best
        path is computed only for the members that tie for their family's longest, so it costs
        nothing where a family has one longest member.

    Raises
    ------
    ValueError
        Rows or a tolerance :func:`connection_families` refuses, bad frames or ``eps``, or a
        tied connection outside the sequences.
    """
    rows = _checked_rows(rows)
    families = _numbered(_family_roots(rows, _checked_tolerance(tolerance)))
    n_families = int(families.max()) + 1 if len(families) else 0
    top, tied = _longest_members(rows, families, n_families)
    mean_costs = np.zeros(len(rows))
    members = np.flatnonzero(tied)
    if len(members):
        P, Q = check_pair(P, Q)
        eps = check_eps(eps)
        if not _inside(rows[members], len(P), len(Q)).all():
            raise ValueError(f"a connection is outside the sequences ({len(P)} x {len(Q)} frames)")
        _mean_path_costs(P, Q, rows, members, eps * eps, mean_costs)
    return families, _chosen(families, n_families, top, mean_costs)


def _inside(rows: np.ndarray, m: int, n: int) -> np.ndarray:
    # Whether each (k, 4) connection lies inside sequences of m and n frames, start <= end.
    return ((0 <= rows[:, 0]) & (rows[:, 0] <= rows[:, 1]) & (rows[:, 1] < m)
            & (0 <= rows[:, 2]) & (rows[:, 2] <= rows[:, 3]) & (rows[:, 3] < n))


@numba.njit(cache=True, nogil=True)
def _mean_path_costs(P, Q, rows, members, eps2, out):
    # out[k] = best path cost / path length of rows[k] for k in members (best_path's, in one call);
    # inf where no matching path joins the corners (rows that are not connections).
    for k in members:
        path, cost = _best_path(P, Q, rows[k, 0], rows[k, 1], rows[k, 2], rows[k, 3], eps2)
        out[k] = cost / path.shape[0] if path.shape[0] else np.inf


@numba.njit(cache=True, nogil=True)
def _best_path(P, Q, p0, p1, q0, q1, eps2):
    # The row-major recurrence over the box, on the cells a path from the first corner can reach
    # only: row i's reachable cells start at row i - 1's first one and end where, past row i - 1's
    # last one, the chain of matching cells from the left breaks. Unreachable cells never hold a
    # finite cost, so they need no distance. Costs live in two rows; the steps in the whole box.
    h, w = p1 - p0 + 1, q1 - q0 + 1
    inf = np.inf
    prev = np.full(w, inf)
    cur = np.full(w, inf)
    columns = np.ascontiguousarray(Q[q0:q1 + 1].T)  # (d, w): a row's distances vectorise over j
    row_d2 = np.empty(w)
    step = np.zeros((h, w), dtype=np.int8)  # 1: from (i-1, j), 2: from (i, j-1), 3: from (i-1, j-1)
    lo_prev, hi_prev = 0, -1
    final = inf
    for i in range(h):
        if i > 0 and hi_prev < lo_prev:
            break  # nothing reachable in the row above: nothing below either
        lo, hi = w, -1
        j = 0 if i == 0 else lo_prev
        known = hi_prev if i > 0 else -1  # the cells up to the row above's last are computed at once
        if known >= j:
            _row_squared_distances(P, p0 + i, columns, j, known, row_d2)
        while j < w:
            best, how = inf, 0
            if i > 0 and prev[j] < best:
                best, how = prev[j], 1
            if j > 0 and cur[j - 1] < best:
                best, how = cur[j - 1], 2
            if i > 0 and j > 0 and prev[j - 1] < best:
                best, how = prev[j - 1], 3
            if how == 0 and not (i == 0 and j == 0):
                if i == 0 or j > hi_prev:
                    break  # no reachable neighbour here, nor further right
                j += 1
                continue
            d2 = row_d2[j] if j <= known else _squared_distance(P, p0 + i, Q, q0 + j)
            if d2 <= eps2:
                cur[j] = np.sqrt(d2) if how == 0 else best + np.sqrt(d2)
                step[i, j] = how
                lo, hi = min(lo, j), j
            j += 1
        if i == h - 1:
            final = cur[w - 1]
        for k in range(lo_prev, hi_prev + 1):
            prev[k] = inf
        prev, cur = cur, prev
        lo_prev, hi_prev = lo, hi
    if final == inf:
        return np.zeros((0, 2), dtype=np.int64), inf
    path = np.empty((h + w, 2), dtype=np.int64)
    n = 0
    i, j = h - 1, w - 1
    while True:
        path[n, 0] = p0 + i
        path[n, 1] = q0 + j
        n += 1
        if i == 0 and j == 0:
            break
        how = step[i, j]
        if how == 1:
            i -= 1
        elif how == 2:
            j -= 1
        else:
            i -= 1
            j -= 1
    return path[:n][::-1].copy(), final


@numba.njit(cache=True, nogil=True)
def _row_squared_distances(P, i, columns, j0, j1, out):
    # out[j] = _squared_distance(P, i, Q, q0 + j) for j0 <= j <= j1, with columns = Q[q0:].T:
    # every cell's sum is taken in the same order over the features, so the bits are the same.
    row = out[j0:j1 + 1]
    row[:] = 0.0
    for k in range(columns.shape[0]):
        pk = P[i, k]
        column = columns[k, j0:j1 + 1]
        for t in range(row.shape[0]):  # from 0: no negative-index wraparound, so it vectorises
            diff = pk - column[t]
            row[t] += diff * diff


def best_path(P, Q, connection, eps: float) -> tuple[np.ndarray, float]:
    """The minimum-cost monotone path through the epsilon-matching frame pairs of a connection.

    Parameters
    ----------
    P, Q : array_like
        ``(m, d)`` and ``(n, d)`` frames (P gives the rows).
    connection : sequence of 4 ints
        ``(p_start, p_end, q_start, q_end)``, 0-based inclusive, inside the sequences.
    eps : float
        The matching threshold the connection was found with.

    Returns
    -------
    tuple
        ``(path, cost)``: ``(k, 2)`` int64 frame pairs ``(p, q)`` from ``(p_start, q_start)`` to
        ``(p_end, q_end)``, each step ``(1, 0)``, ``(0, 1)`` or ``(1, 1)``, every pair matching;
        ``cost`` is the sum of their Euclidean frame distances. Among paths of equal cost the
        one found first by the row-major recurrence (up, then left, then diagonal) is returned.
        An empty path and ``inf`` if no matching path joins the two corners.

    Raises
    ------
    ValueError
        Bad frames, ``eps``, or a connection outside the sequences.
    """
    P, Q = check_pair(P, Q)
    eps = check_eps(eps)
    p0, p1, q0, q1 = (int(v) for v in connection)
    if not _inside(np.array([[p0, p1, q0, q1]]), len(P), len(Q))[0]:
        raise ValueError(f"connection {tuple(connection)} is outside the sequences ({len(P)} x {len(Q)} frames)")
    path, cost = _best_path(P, Q, p0, p1, q0, q1, eps * eps)
    return path, float(cost)


def best_cut(P, Q, path) -> tuple[int, int]:
    """The frame pair of a path where the two poses are closest: where to switch from P to Q.

    Parameters
    ----------
    P, Q : array_like
        The two sequences.
    path : array_like
        ``(k, 2)`` frame pairs, e.g. from :func:`best_path` (``k >= 1``).

    Returns
    -------
    tuple of int
        ``(p, q)``: the first pair of smallest Euclidean distance.
    """
    P, Q = check_pair(P, Q)
    path = np.asarray(path, dtype=np.int64).reshape(-1, 2)
    if not len(path):
        raise ValueError("the path is empty")
    distances = np.linalg.norm(P[path[:, 0]] - Q[path[:, 1]], axis=1)
    k = int(np.argmin(distances))
    return int(path[k, 0]), int(path[k, 1])


def family_representatives(rows, families, mean_costs) -> np.ndarray:
    """One connection per family: the longest, then the smallest mean path distance, then the first.

    Parameters
    ----------
    rows : array_like
        ``(k, 4)`` connections.
    families : array_like
        ``(k,)`` ids from :func:`connection_families`.
    mean_costs : array_like
        ``(k,)`` mean frame distance along each connection's best path (``cost / len(path)``).

    Returns
    -------
    numpy.ndarray
        ``(k,)`` bool, True for the one representative of each family.
    """
    rows = np.asarray(rows, dtype=np.int64).reshape(-1, 4)
    families = np.asarray(families, dtype=np.int64)
    mean_costs = np.asarray(mean_costs, dtype=np.float64)
    p_len, q_len = rows[:, 1] - rows[:, 0] + 1, rows[:, 3] - rows[:, 2] + 1
    score = np.minimum(p_len, q_len)
    # lexsort: the last key is the primary one.
    order = np.lexsort((np.arange(len(rows)), mean_costs, -(p_len + q_len), -score, families))
    chosen = np.zeros(len(rows), dtype=bool)
    first_of_family = np.r_[True, families[order][1:] != families[order][:-1]] if len(rows) else np.zeros(0, bool)
    chosen[order[first_of_family]] = True
    return chosen
