"""Slow, obviously correct reference implementations that the fast paths are tested against."""
from __future__ import annotations

from collections import deque

import numpy as np


def naive_matching_matrix(P, Q, eps):
    """Matching matrix by the definition: squared distance summed in float64, feature by feature."""
    P = np.asarray(P, dtype=np.float64).reshape(len(P), -1)
    Q = np.asarray(Q, dtype=np.float64).reshape(len(Q), -1)
    M = np.zeros((len(P), len(Q)), dtype=bool)
    eps2 = float(eps) * float(eps)
    for i in range(len(P)):
        for j in range(len(Q)):
            total = 0.0
            for k in range(P.shape[1]):
                diff = float(P[i, k]) - float(Q[j, k])
                total += diff * diff
            M[i, j] = total <= eps2
    return M


def _successors(M, i, j):
    m, n = M.shape
    for di, dj in ((1, 0), (0, 1), (1, 1)):
        a, b = i + di, j + dj
        if a < m and b < n and M[a, b]:
            yield a, b


def _has_predecessor(M, i, j):
    for di, dj in ((1, 0), (0, 1), (1, 1)):
        a, b = i - di, j - dj
        if a >= 0 and b >= 0 and M[a, b]:
            return True
    return False


def naive_closed_connections(M):
    """All closed connections (open node -> closed node it reaches) by BFS from every open node."""
    M = np.asarray(M, dtype=bool)
    found = set()
    for i, j in zip(*np.nonzero(M)):
        if _has_predecessor(M, i, j):
            continue
        seen = {(i, j)}
        queue = deque([(i, j)])
        while queue:
            u = queue.popleft()
            succ = list(_successors(M, *u))
            if not succ:
                found.add((int(i), int(u[0]), int(j), int(u[1])))
            for v in succ:
                if v not in seen:
                    seen.add(v)
                    queue.append(v)
    return found


def dominates(a, b):
    """True if connection ``a`` = (p0, p1, q0, q1) contains ``b`` on both axes."""
    return a[0] <= b[0] and a[1] >= b[1] and a[2] <= b[2] and a[3] >= b[3]


def naive_maximal(rows):
    """Rows not dominated by any other (distinct) row, sorted by (p0, q0, p1, q1)."""
    rows = sorted(set(map(tuple, rows)))
    keep = [r for r in rows if not any(o != r and dominates(o, r) for o in rows)]
    return sorted(keep, key=lambda r: (r[0], r[2], r[1], r[3]))


def naive_join_matrix(M, l):
    """Maximal l-connections: closed connections with score >= l, dominated ones dropped."""
    closed = [c for c in naive_closed_connections(M) if min(c[1] - c[0], c[3] - c[2]) + 1 >= l]
    return naive_maximal(closed)


def naive_l_eps_join(P, Q, eps, l):
    """Reference l-epsilon-join of two sequences."""
    return naive_join_matrix(naive_matching_matrix(P, Q, eps), l)


def naive_summarize(P, delta):
    """Paper Alg. 5 transcribed literally (1-based indices), returning (start, end, ref) 0-based."""
    P = np.asarray(P, dtype=np.float64).reshape(len(P), -1)
    m = len(P)

    def d(a, b):  # 1-based frame indices; squared distance by the definition
        return naive_squared_distance(P, P, a - 1, b - 1)

    d2 = float(delta) * float(delta)
    blocks = []
    i = 1
    while i <= m:
        s = i
        i += 1
        done = False
        while i <= m:
            j = s
            while j < i and d(j, i) <= d2:
                j += 1
            if j == i:
                i += 1
            else:
                c = i - 1
                j = c + 1
                while j <= m and d(j, c) <= d2:
                    j += 1
                blocks.append((s - 1, j - 2, c - 1))
                i = j
                done = True
                break
        if i > m and not done:
            blocks.append((s - 1, m - 1, m - 1))
    return blocks


def naive_close_pairs(A, B, threshold):
    """Every ``(i, j)`` with ``||A[i] - B[j]|| <= threshold``, by the definition.

    The squared distance is summed in float64 feature by feature (the definition's order),
    vectorized over ``B`` only; no BLAS product and no rounding band are involved.
    """
    A = np.asarray(A, dtype=np.float64).reshape(len(A), -1)
    B = np.asarray(B, dtype=np.float64).reshape(len(B), -1)
    t2 = float(threshold) * float(threshold)
    found = []
    for i in range(len(A)):
        total = np.zeros(len(B))
        for k in range(A.shape[1]):
            diff = A[i, k] - B[:, k]
            total += diff * diff
        found += [(i, int(j)) for j in np.flatnonzero(total <= t2)]
    return found


def naive_block_pairs_to_keep(P, Q, blocks_p, blocks_q, eps):
    """Block pairs that hold an eps-matching frame pair, by the definition: the pairs no pruning may drop.

    Parameters
    ----------
    P, Q : array_like
        Frames of the two sequences.
    blocks_p, blocks_q : sequence of (int, int)
        ``(first, last)`` frames of each block (inclusive).
    eps : float
        Frame matching threshold.

    Returns
    -------
    set of (int, int)
        ``(a, b)`` such that some frame of block ``a`` of P matches some frame of block ``b`` of Q
        (:func:`naive_matching_matrix`, one distance at a time).
    """
    M = naive_matching_matrix(P, Q, eps)
    keep = set()
    for a, (p0, p1) in enumerate(blocks_p):
        for b, (q0, q1) in enumerate(blocks_q):
            if any(M[i, j] for i in range(p0, p1 + 1) for j in range(q0, q1 + 1)):
                keep.add((a, b))
    return keep


def naive_families(rows, tolerance=30, every_frame=False):
    """Family ids by the definition: link every two connections whose P intervals overlap, whose Q
    intervals overlap, and whose straight lines (first frame pair to last) stay within
    ``tolerance`` frames of each other, in Q over the common P range and in P over the common Q
    range, in exact fractions; components numbered by first member.

    The gap between two straight lines is linear along the range, so its largest value is at an
    end of it: the lines are compared there, or at every frame of the ranges with
    ``every_frame`` (slow; it checks that shortcut)."""
    from fractions import Fraction

    rows = [tuple(int(v) for v in r) for r in rows]

    def at(x0, x1, y0, y1, x):
        return y0 + Fraction((x - x0) * (y1 - y0), max(x1 - x0, 1))

    def points(lo, hi):
        return range(lo, hi + 1) if every_frame else (lo, hi)

    def linked(a, b):
        p0, p1 = max(a[0], b[0]), min(a[1], b[1])
        q0, q1 = max(a[2], b[2]), min(a[3], b[3])
        if p0 > p1 or q0 > q1:
            return False
        return (all(abs(at(a[0], a[1], a[2], a[3], p) - at(b[0], b[1], b[2], b[3], p)) <= tolerance
                    for p in points(p0, p1))
                and all(abs(at(a[2], a[3], a[0], a[1], q) - at(b[2], b[3], b[0], b[1], q)) <= tolerance
                        for q in points(q0, q1)))

    links = {i: set() for i in range(len(rows))}
    for i, a in enumerate(rows):
        for j, b in enumerate(rows):
            if i != j and linked(a, b):
                links[i].add(j)
    family = [-1] * len(rows)
    next_id = 0
    for start in range(len(rows)):
        if family[start] >= 0:
            continue
        stack = [start]
        while stack:
            x = stack.pop()
            if family[x] < 0:
                family[x] = next_id
                stack.extend(links[x])
        next_id += 1
    return family


def naive_best_path_cost(P, Q, connection, eps):
    """Smallest sum of frame distances over every monotone path of matching pairs, by enumeration."""
    P = np.asarray(P, dtype=np.float64)
    Q = np.asarray(Q, dtype=np.float64)
    p0, p1, q0, q1 = connection
    M = naive_matching_matrix(P, Q, eps)

    def dist(i, j):
        return naive_frame_distance(P, Q, i, j)

    best = float("inf")

    def walk(i, j, total):
        nonlocal best
        total += dist(i, j)
        if (i, j) == (p1, q1):
            best = min(best, total)
            return
        for di, dj in ((1, 0), (0, 1), (1, 1)):
            a, b = i + di, j + dj
            if a <= p1 and b <= q1 and M[a, b]:
                walk(a, b, total)

    if M[p0, q0]:
        walk(p0, q0, 0.0)
    return best


def naive_quaternion(R):
    """The unit quaternion ``(w, x, y, z)``, ``w >= 0``, of one rotation matrix.

    Bar-Itzhack's method: the eigenvector of the largest eigenvalue of a symmetric 4 x 4 matrix
    built from ``R`` (no case analysis, unlike the fast path).
    """
    R = np.asarray(R, dtype=np.float64)
    K = np.array([
        [R[0, 0] - R[1, 1] - R[2, 2], R[1, 0] + R[0, 1], R[2, 0] + R[0, 2], R[2, 1] - R[1, 2]],
        [R[1, 0] + R[0, 1], R[1, 1] - R[0, 0] - R[2, 2], R[2, 1] + R[1, 2], R[0, 2] - R[2, 0]],
        [R[2, 0] + R[0, 2], R[2, 1] + R[1, 2], R[2, 2] - R[0, 0] - R[1, 1], R[1, 0] - R[0, 1]],
        [R[2, 1] - R[1, 2], R[0, 2] - R[2, 0], R[1, 0] - R[0, 1], R[0, 0] + R[1, 1] + R[2, 2]],
    ]) / 3.0
    values, vectors = np.linalg.eigh(K)
    x, y, z, w = vectors[:, np.argmax(values)]
    q = np.array([w, x, y, z])
    return -q if w < 0 else q


def naive_axis_rotation(axis, angle):
    """Rodrigues' formula: the rotation by ``angle`` radians about the unit vector ``axis``."""
    axis = np.asarray(axis, dtype=np.float64)
    K = np.array([[0, -axis[2], axis[1]], [axis[2], 0, -axis[0]], [-axis[1], axis[0], 0]])
    return np.eye(3) + np.sin(angle) * K + (1 - np.cos(angle)) * K @ K


def naive_bvh_world(parents, offsets, channels, values):
    """BVH forward kinematics frame by frame and joint by joint (the definition, no batching).

    ``parents[j]`` is the parent of joint ``j`` (-1 for the root), ``offsets[j]`` its rest offset
    and ``channels[j]`` its channel names in file order; ``values`` holds ``(n_frames,
    n_channels)`` numbers in file order. A joint's local rotation is the product of its rotation
    channels' axis rotations in listed order; a position channel replaces that coordinate of the
    offset. Returns ``(positions (n, J, 3), rotations (n, J, 3, 3))``.
    """
    n, J = len(values), len(parents)
    positions, rotations = np.zeros((n, J, 3)), np.zeros((n, J, 3, 3))
    axes = {"X": (1, 0, 0), "Y": (0, 1, 0), "Z": (0, 0, 1)}
    for f in range(n):
        column = 0
        for j in range(J):
            local, t = np.eye(3), np.array(offsets[j], dtype=np.float64)
            for name in channels[j]:
                value = float(values[f, column])
                column += 1
                if name.endswith("rotation"):
                    local = local @ naive_axis_rotation(axes[name[0]], np.radians(value))
                else:
                    t["XYZ".index(name[0])] = value
            if parents[j] < 0:
                positions[f, j], rotations[f, j] = t, local
            else:
                G = rotations[f, parents[j]]
                positions[f, j] = positions[f, parents[j]] + G @ t
                rotations[f, j] = G @ local
    return positions, rotations


def naive_slerp_matrix(R0, R1, t):
    """The rotation a fraction ``t`` of the way from ``R0`` to ``R1`` along the shorter arc.

    ``R0 @ exp(t log(R0^T R1))``, with the relative rotation's axis and angle read from its
    matrix (trace and skew part).
    """
    relative = np.asarray(R0).T @ np.asarray(R1)
    angle = np.arccos(np.clip((np.trace(relative) - 1) / 2, -1.0, 1.0))
    if angle < 1e-9:
        return np.asarray(R0, dtype=np.float64).copy()
    axis = np.array([relative[2, 1] - relative[1, 2], relative[0, 2] - relative[2, 0],
                     relative[1, 0] - relative[0, 1]]) / (2 * np.sin(angle))
    return np.asarray(R0) @ naive_axis_rotation(axis, t * angle)


# -- transitions: families, representatives, best path, cut (docs/transitions.md) ----------------
def naive_transition_families(rows, tolerance=30):
    """Family ids of one pair's connections, numbered the way the ``connections`` table stores them.

    Parameters
    ----------
    rows : sequence of (int, int, int, int)
        ``(a_start, a_end, b_start, b_end)`` of one pair's connections, in any order.

    Returns
    -------
    list of int
        The family of each row (input order). Linked rows and components follow
        :func:`naive_families` (the link rule); families are numbered 0, 1, ... in the order of
        their first member when the rows are sorted by ``(a_start, b_start, a_end, b_end)``.
    """
    rows = [tuple(int(v) for v in r) for r in rows]
    order = sorted(range(len(rows)), key=lambda k: (rows[k][0], rows[k][2], rows[k][1], rows[k][3]))
    ids = naive_families([rows[k] for k in order], tolerance)
    family = [0] * len(rows)
    for rank, k in enumerate(order):
        family[k] = ids[rank]
    return family


def naive_representatives(rows, families, mean_cost):
    """One representative per family by the definition: longest, then smallest mean path distance.

    Parameters
    ----------
    rows : sequence of (int, int, int, int)
        ``(a_start, a_end, b_start, b_end)``.
    families : sequence of int
        Family id of each row.
    mean_cost : callable
        ``mean_cost(k)``: mean frame distance along row ``k``'s best path. Called only for rows
        tied for the longest of their family (the only ones where it decides).

    Returns
    -------
    list of bool
        True for the chosen row of each family: the highest score ``min(a_len, b_len)``, then the
        most frames ``a_len + b_len``, then the smallest mean cost, then the first row.
    """
    rows = [tuple(int(v) for v in r) for r in rows]
    families = [int(f) for f in families]
    chosen = [False] * len(rows)
    for family in sorted(set(families)):
        members = [k for k in range(len(rows)) if families[k] == family]

        def length(k):
            a_len, b_len = rows[k][1] - rows[k][0] + 1, rows[k][3] - rows[k][2] + 1
            return min(a_len, b_len), a_len + b_len

        longest = max(length(k) for k in members)
        tied = [k for k in members if length(k) == longest]
        if len(tied) > 1:
            costs = {k: mean_cost(k) for k in tied}
            tied = [k for k in tied if costs[k] == min(costs.values())]
        chosen[tied[0]] = True
    return chosen


def naive_squared_distance(P, Q, i, j):
    """Squared distance of ``P[i]`` and ``Q[j]``, squares summed in float64 feature by feature."""
    total = 0.0
    for a, b in zip(P[i], Q[j]):
        diff = float(a) - float(b)
        total += diff * diff
    return total


def naive_frame_distance(P, Q, i, j):
    """Euclidean distance of ``P[i]`` and ``Q[j]``, squares summed in float64 feature by feature."""
    return float(np.sqrt(naive_squared_distance(P, Q, i, j)))


def naive_best_path(P, Q, connection, eps):
    """The best warping path through a connection's region, by plain dynamic programming.

    Parameters
    ----------
    P, Q : array_like
        ``(m, d)`` and ``(n, d)`` frames (P gives the rows).
    connection : sequence of 4 ints
        ``(p_start, p_end, q_start, q_end)``, 0-based inclusive.
    eps : float
        Matching threshold: a frame pair is usable iff its squared distance is <= ``eps**2``.

    Returns
    -------
    tuple
        ``(path, cost)``: the list of ``(p, q)`` pairs from ``(p_start, q_start)`` to
        ``(p_end, q_end)`` with steps ``(1, 0)``, ``(0, 1)``, ``(1, 1)`` through usable pairs
        with the smallest sum of frame distances, and that sum. Ties go to the predecessor
        ``(p - 1, q)``, then ``(p, q - 1)``, then ``(p - 1, q - 1)`` (strictly smaller wins).
        ``([], inf)`` if no such path exists.
    """
    P = np.asarray(P, dtype=np.float64).reshape(len(P), -1)
    Q = np.asarray(Q, dtype=np.float64).reshape(len(Q), -1)
    p0, p1, q0, q1 = (int(v) for v in connection)
    eps2 = float(eps) * float(eps)
    # Squared distances of the region, summed feature by feature (the definition's order).
    d2 = np.zeros((p1 - p0 + 1, q1 - q0 + 1))
    for k in range(P.shape[1]):
        d2 += (P[p0 : p1 + 1, k][:, None] - Q[q0 : q1 + 1, k][None, :]) ** 2
    inf = float("inf")
    cost, came_from = {}, {}
    for i in range(p0, p1 + 1):
        for j in range(q0, q1 + 1):
            if d2[i - p0, j - q0] > eps2:
                continue
            d = float(np.sqrt(d2[i - p0, j - q0]))
            if (i, j) == (p0, q0):
                cost[i, j] = d
                continue
            best, via = inf, None
            for before in ((i - 1, j), (i, j - 1), (i - 1, j - 1)):
                if cost.get(before, inf) < best:
                    best, via = cost[before], before
            if via is not None:
                cost[i, j] = best + d
                came_from[i, j] = via
    if (p1, q1) not in cost:
        return [], inf
    path = [(p1, q1)]
    while path[-1] != (p0, q0):
        path.append(came_from[path[-1]])
    return path[::-1], cost[p1, q1]


def naive_best_cut(P, Q, path):
    """The first pair of ``path`` whose two frames are closest (:func:`naive_frame_distance`)."""
    distances = [naive_frame_distance(P, Q, i, j) for i, j in path]
    return tuple(int(v) for v in path[distances.index(min(distances))])


def naive_splice_cut(P, Q, connection, eps, room=0):
    """Where a splice of ``P`` into ``Q`` cuts a connection, by the definition.

    Parameters
    ----------
    P, Q : array_like
        The two sequences' frames (A, then B).
    connection : sequence of 4 ints
        ``(a_start, a_end, b_start, b_end)``.
    eps : float
        Matching threshold of the connection.
    room : int
        Frames B must still play after the cut (the blend).

    Returns
    -------
    tuple of int
        The best cut (:func:`naive_best_cut`) among the best path's pairs ``(p, q)`` that leave
        ``len(Q) - 1 - q >= room`` frames of B, or among all its pairs if none does.
    """
    path, _ = naive_best_path(P, Q, connection, eps)
    roomy = [(p, q) for p, q in path if len(Q) - 1 - q >= room]
    return naive_best_cut(P, Q, roomy or path)


# -- the block grid (DESIGN.md, "Grid self-join") -------------------------------------------------
def _sequence_pairs(refs_by_seq, new):
    ids = sorted(refs_by_seq)
    for x, a in enumerate(ids):
        for b in ids[x + 1 :]:
            if new is None or a in new or b in new:
                yield a, b


def naive_close_sequence_pairs(refs_by_seq, threshold, new=None):
    """Sequence pairs holding two block references within ``threshold``, by the definition.

    Parameters
    ----------
    refs_by_seq : dict of str to array_like
        ``(n_blocks, d)`` block references of each sequence.
    threshold : float
        Largest reference distance (:func:`naive_close_pairs`).
    new : collection of str, optional
        Only pairs with at least one of these sequences.

    Returns
    -------
    set of (str, str)
        ``(a, b)`` with ``a < b``.
    """
    return {(a, b) for a, b in _sequence_pairs(refs_by_seq, new)
            if naive_close_pairs(refs_by_seq[a], refs_by_seq[b], threshold)}


def naive_projections(refs, projection):
    """Coordinates of each reference on each projection axis, products summed in float64 in order."""
    refs = np.asarray(refs, dtype=np.float64).reshape(len(refs), -1)
    axes = np.asarray(projection, dtype=np.float64)
    return [[sum(float(r) * float(w) for r, w in zip(ref, axis)) for axis in axes] for ref in refs]


def naive_grid_pairs(refs_by_seq, projection, side, new=None):
    """Sequence pairs with two references in equal or adjacent grid cells, by the definition.

    Parameters
    ----------
    refs_by_seq : dict of str to array_like
        ``(n_blocks, d)`` block references of each sequence.
    projection : array_like
        ``(k, d)`` grid axes.
    side : float
        Cell side: a reference's cell is ``floor(coordinate / side)`` on every axis.
    new : collection of str, optional
        Only pairs with at least one of these sequences.

    Returns
    -------
    set of (str, str)
        ``(a, b)``, ``a < b``, with cells whose coordinates differ by at most 1 on every axis.
    """
    cells = {s: [tuple(int(np.floor(c / side)) for c in coords) for coords in naive_projections(refs, projection)]
             for s, refs in refs_by_seq.items()}
    return {(a, b) for a, b in _sequence_pairs(refs_by_seq, new)
            if any(max(abs(x - y) for x, y in zip(p, q)) <= 1 for p in cells[a] for q in cells[b])}


def naive_projected_near_pairs(refs_by_seq, projection, reach, new=None):
    """Sequence pairs with two references closer than ``reach`` on every projection axis.

    Parameters
    ----------
    refs_by_seq : dict of str to array_like
        ``(n_blocks, d)`` block references of each sequence.
    projection : array_like
        ``(k, d)`` grid axes.
    reach : float
        Bound on the coordinate differences (strict).
    new : collection of str, optional
        Only pairs with at least one of these sequences.

    Returns
    -------
    set of (str, str)
        ``(a, b)``, ``a < b``. A grid with cells of side ``s`` meeting equal and adjacent cells
        emits only pairs of this set for ``reach = 2 s``.
    """
    coords = {s: naive_projections(refs, projection) for s, refs in refs_by_seq.items()}
    return {(a, b) for a, b in _sequence_pairs(refs_by_seq, new)
            if any(max(abs(x - y) for x, y in zip(p, q)) < reach for p in coords[a] for q in coords[b])}


def naive_longest_run(flags):
    """Length of the longest run of consecutive true values."""
    best = run = 0
    for flag in flags:
        run = run + 1 if flag else 0
        best = max(best, run)
    return best


def naive_decimals(text):
    """Every whitespace-separated token of ``text`` through ``float()``; None if one is refused."""
    try:
        return np.array([float(token) for token in text.split()], dtype=np.float64)
    except ValueError:
        return None


def naive_tile_order(frames, groups, group, new_ids=None):
    """Tiles by the sum of frame products over their pairs, largest first (ties by tile id).

    Every pair ``a < b`` of ids is visited: it lies in tile ``group(a) * groups + group(b)``;
    with ``new_ids``, only pairs holding a new id count.
    """
    cost = [0] * (groups * groups)
    ids = sorted(frames)
    for x, a in enumerate(ids):
        for b in ids[x + 1:]:
            if new_ids is not None and a not in new_ids and b not in new_ids:
                continue
            cost[group(a) * groups + group(b)] += frames[a] * frames[b]
    return sorted(range(groups * groups), key=lambda t: (-cost[t], t))


def naive_blocks_belong(P, start, end, ref, delta):
    """Whether blocks tile ``P`` in order and every frame lies within ``delta`` of its reference.

    Distances are squared and summed in float64 feature by feature (:func:`naive_squared_distance`),
    frame by frame.
    """
    if len(start) == 0 or not (len(start) == len(end) == len(ref)):
        return False
    expected_start = 0
    for s, e, r in zip(start, end, ref):
        if s != expected_start or not s <= r <= e:
            return False
        expected_start = e + 1
    if expected_start != len(P):
        return False
    return all(naive_squared_distance(P, P, i, r) <= delta * delta
               for s, e, r in zip(start, end, ref) for i in range(s, e + 1))
