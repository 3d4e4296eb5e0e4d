"""The epsilon-matching matrix: ``M[i, j] = 1`` iff ``||P[i] - Q[j]||_2 <= eps``.

The exact test is the squared distance summed in float64 in feature order, compared with
``eps**2``. The fast path computes ``|p|^2 + |q|^2 - 2 p.q`` with a float32 BLAS product (float64 for
huge values) and
re-checks exactly every entry whose value lies within a rounding-error band of the threshold, so
its answer is the exact one.
"""
from __future__ import annotations

import numba
import numpy as np

from .validation import check_eps, check_pair

# |computed - exact| of |p|^2 + |q|^2 - 2 p.q stays below about (d + 2) * unit * (|p|^2 + |q|^2) plus
# an underflow term; the band is 4x that, so every entry outside it is decided right by BLAS. Values
# too large for float32 products use float64 BLAS; a non-finite product is always re-checked.
_ROW_CHUNK = 512
# Largest |value| whose float32 products cannot overflow in a 30-dim dot product.
FLOAT32_SAFE_MAGNITUDE = 1e15


def _product_precision(P: np.ndarray, Q: np.ndarray):
    """Return (dtype, relative band, absolute band) for the BLAS product of P and Q."""
    dim = P.shape[1]
    if max(np.abs(P).max(), np.abs(Q).max()) <= FLOAT32_SAFE_MAGNITUDE:
        return np.float32, 4.0 * (dim + 4) * 2.0**-24, 4.0 * (dim + 4) * 2.0**-126
    return np.float64, 4.0 * (dim + 4) * 2.0**-53, 4.0 * (dim + 4) * 2.0**-1000


@numba.njit(cache=True, nogil=True)
def _squared_distance(P, i, Q, j):
    total = 0.0
    for k in range(P.shape[1]):
        diff = P[i, k] - Q[j, k]
        total += diff * diff
    return total


@numba.njit(cache=True, nogil=True)
def _threshold_chunk(G, p_norms, q_norms, P, Q, row0, eps2, rel_band, abs_band, out):
    # G holds p.q for rows row0 .. row0 + G.shape[0] - 1.
    rows, cols = G.shape
    for r in range(rows):
        i = row0 + r
        pn = p_norms[i]
        g = G[r]
        o = out[i]
        for j in range(cols):  # branch-free: 2 = match, 0 = no match, 1 = too close to call
            scale = pn + q_norms[j]
            d2 = scale - 2.0 * g[j]
            band = rel_band * scale + abs_band
            finite = np.uint8(abs(d2) < np.inf)  # NaN/inf products (overflow) are re-checked
            code = np.uint8(d2 <= eps2 + band) + np.uint8(d2 <= eps2 - band)
            o[j] = finite * code + (np.uint8(1) - finite)
        for j in range(cols):
            v = o[j]
            if v == 1:
                o[j] = 1 if _squared_distance(P, i, Q, j) <= eps2 else 0
            else:
                o[j] = v >> 1


def matching_matrix(P, Q, eps) -> np.ndarray:
    """Compute the epsilon-matching matrix of two sequences.

    Parameters
    ----------
    P : array_like
        ``(m, d)`` frames (rows of the matrix); 1-D means ``d = 1``.
    Q : array_like
        ``(n, d)`` frames (columns of the matrix).
    eps : float
        Matching threshold, ``>= 0``.

    Returns
    -------
    numpy.ndarray
        ``(m, n)`` uint8 array of 0/1 (one byte per entry: 25 MB for 5,000 x 5,000).
    """
    P, Q = check_pair(P, Q)
    eps = check_eps(eps)
    return matching_matrix_trusted(P, Q, eps)


def matching_matrix_trusted(P: np.ndarray, Q: np.ndarray, eps: float) -> np.ndarray:
    """Compute the epsilon-matching matrix of inputs that are already checked (no checks here).

    The kernel behind :func:`matching_matrix`, for callers that validated their inputs once and
    join them many times (the Spark join stage, the grid join, the online index).

    Parameters
    ----------
    P : numpy.ndarray
        ``(m, d)`` C-contiguous float64 frames, all finite, ``m >= 1``.
    Q : numpy.ndarray
        ``(n, d)`` C-contiguous float64 frames, all finite, ``n >= 1``, same ``d``.
    eps : float
        Matching threshold, finite and ``>= 0``.

    Returns
    -------
    numpy.ndarray
        ``(m, n)`` uint8 array of 0/1, exactly as :func:`matching_matrix`.
    """
    m, n = P.shape[0], Q.shape[0]
    out = np.empty((m, n), dtype=np.uint8)
    p_norms = np.einsum("ij,ij->i", P, P)
    q_norms = np.einsum("ij,ij->i", Q, Q)
    dtype, rel_band, abs_band = _product_precision(P, Q)
    P_blas = P.astype(dtype, copy=False)
    QT_blas = np.ascontiguousarray(Q.T, dtype=dtype)
    with np.errstate(over="ignore", invalid="ignore", under="ignore"):
        for row0 in range(0, m, _ROW_CHUNK):
            G = P_blas[row0 : row0 + _ROW_CHUNK] @ QT_blas
            _threshold_chunk(G, p_norms, q_norms, P, Q, row0, eps * eps, rel_band, abs_band, out)
    return out
