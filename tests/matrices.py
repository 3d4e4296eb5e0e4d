"""Hypothesis strategies and builders for matching matrices: random and adversarial shapes."""
from __future__ import annotations

import numpy as np
from hypothesis import strategies as st


@st.composite
def random_matrices(draw, max_side=22):
    """Random 0/1 matrices of every density, any shape up to ``max_side``."""
    m = draw(st.integers(1, max_side))
    n = draw(st.integers(1, max_side))
    density = draw(st.sampled_from([0.05, 0.2, 0.4, 0.6, 0.75, 0.9, 1.0]))
    seed = draw(st.integers(0, 2**32 - 1))
    rng = np.random.default_rng(seed)
    return rng.random((m, n)) < density


def band(m, n, width, offset=0, holes=0.0, seed=0):
    """Diagonal band ``|i * n/m - j - offset| <= width`` with an optional fraction of holes."""
    i, j = np.indices((m, n))
    M = np.abs(i * (n / m) - j - offset) <= width
    if holes:
        M &= np.random.default_rng(seed).random((m, n)) >= holes
    return M


def staircase(m, n, step):
    """Staircase of horizontal and vertical runs of length ``step``."""
    M = np.zeros((m, n), dtype=bool)
    i = j = 0
    while i < m and j < n:
        M[i, j : min(n, j + step)] = True
        j = min(n - 1, j + step - 1)
        M[i : min(m, i + step), j] = True
        i = min(m - 1, i + step - 1)
        if i == m - 1 or j == n - 1:
            break
        i += 1
        j += 1
    return M


def fed_block(m, n, block, feeders, seed=0):
    """Dense block in the upper-right fed by many open nodes on an anti-diagonal (no dominance).

    Each feeder starts at a distinct open node and runs a diagonal strand into the block, so the
    open nodes are mutually non-dominating and every one of them reaches the whole block.
    """
    M = np.zeros((m, n), dtype=bool)
    r0, c0 = m - block, n - block
    M[r0:, c0:] = True
    rng = np.random.default_rng(seed)
    starts_i = np.linspace(0, r0 - 1, feeders).astype(int)
    for k, si in enumerate(starts_i):
        sj = c0 - 1 - int(k * (c0 - 1) / max(1, feeders - 1)) if feeders > 1 else 0
        i, j = si, sj
        while i < r0 or j < c0:
            M[min(i, m - 1), min(j, n - 1)] = True
            if i < r0 and j < c0:
                step = rng.integers(0, 3)
                i, j = (i + 1, j) if step == 0 else (i, j + 1) if step == 1 else (i + 1, j + 1)
            elif i < r0:
                i += 1
            else:
                j += 1
    return M


@st.composite
def structured_matrices(draw):
    """Bands, staircases, dense blocks, fed blocks, single rows/columns, all ones."""
    kind = draw(st.sampled_from(["band", "holey_band", "stair", "block", "fed", "row", "col", "ones"]))
    m = draw(st.integers(1, 30))
    n = draw(st.integers(1, 30))
    seed = draw(st.integers(0, 1000))
    if kind == "band":
        return band(m, n, draw(st.integers(0, 4)), draw(st.integers(-5, 5)))
    if kind == "holey_band":
        return band(m, n, draw(st.integers(1, 5)), draw(st.integers(-3, 3)), holes=0.3, seed=seed)
    if kind == "stair":
        return staircase(m, n, draw(st.integers(1, 6)))
    if kind == "block":
        M = np.random.default_rng(seed).random((m, n)) < 0.1
        a, b = draw(st.integers(0, m - 1)), draw(st.integers(0, n - 1))
        M[a : a + draw(st.integers(1, 12)), b : b + draw(st.integers(1, 12))] = True
        return M
    if kind == "fed":
        m, n = max(m, 8), max(n, 8)
        return fed_block(m, n, draw(st.integers(2, min(m, n) - 3)), draw(st.integers(1, 6)), seed)
    if kind == "row":
        return np.random.default_rng(seed).random((1, n)) < 0.7
    if kind == "col":
        return np.random.default_rng(seed).random((m, 1)) < 0.7
    return np.ones((m, n), dtype=bool)
