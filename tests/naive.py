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
        return sum((float(x) - float(y)) ** 2 for x, y in zip(P[a - 1], P[b - 1]))

    d2 = float(delta) ** 2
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


def naive_families(rows):
    """Family ids by the definition: link every two connections whose P and Q intervals both
    overlap by at least half the shorter interval; components numbered by first member."""
    rows = [tuple(int(v) for v in r) for r in rows]

    def half_overlap(a0, a1, b0, b1):
        common = min(a1, b1) - max(a0, b0) + 1
        return 2 * common >= min(a1 - a0 + 1, b1 - b0 + 1)

    links = {i: set() for i in range(len(rows))}
    for i, a in enumerate(rows):
        for j, b in enumerate(rows):
            if i != j and half_overlap(a[0], a[1], b[0], b[1]) and half_overlap(a[2], a[3], b[2], b[3]):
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
        return float(np.sqrt(sum((float(a) - float(b)) ** 2 for a, b in zip(P[i], Q[j]))))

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
