"""Frame matching decided by a float32 distance, exactly: a rounding band is re-decided in float64.

The exact rule is the float64 squared distance summed in feature order, compared with ``eps**2``
(:func:`wtsj_core.matching._squared_distance`). The screen computes the squared distance of
float32 copies (features padded with zeros to a multiple of 16 so the compiler vectorises the sum
in any order) and bounds its error:

- converting both frames and subtracting moves the difference vector by at most
  ``E = 2.01 * 2**-24 * (|p| + |q|)`` (plus an underflow term), so the true distance is within
  ``E`` of the distance of the rounded vectors;
- summing ``d`` squares in float32, in any order, errs by at most ``gamma = (d + 1) * 2**-24``
  relative (plus an underflow term).

With the largest frame norms of the two sequences this gives two thresholds: a float32 value at or
below ``sure`` is a match, one above ``unsure`` is not, and only values in between are summed
again exactly. Both thresholds keep a relative margin of 1e-9 from ``eps``, far above float64
rounding, so the screen and the exact rule never disagree.

The same bound screens whole blocks: a frame farther than ``eps + delta`` from a block's reference
(``unsure`` of that threshold) matches none of the block's frames (triangle inequality), so the
block-wise fill skips its row or column there without computing any of its distances.
"""
from __future__ import annotations

import math
from dataclasses import dataclass
from typing import NamedTuple

import numba
import numpy as np

from .block_pairs import SLACK
from .matching import FLOAT32_SAFE_MAGNITUDE, _squared_distance

_UNIT = 2.0**-24
_MARGIN = 1e-9
_LANES = 16


@dataclass(frozen=True)
class Screen:
    """Float32 copies of two sequences and the thresholds that decide their distances exactly.

    Attributes
    ----------
    P32, Q32 : numpy.ndarray
        ``(m, d')`` and ``(n, d')`` float32 frames, features zero-padded to ``d'``.
    sure : float
        Float32 squared distances ``<= sure`` are matches (``-1`` when none is sure).
    unsure : float
        Float32 squared distances ``> unsure`` are not; the rest are re-decided exactly.
    far_from_q_block, far_from_p_block : float
        A frame of P whose float32 squared distance to a block reference of Q exceeds
        ``far_from_q_block`` matches no frame of that block (every frame of a block lies within
        delta of its reference, so all its distances exceed eps); likewise for frames of Q and
        block references of P. ``inf`` where no delta was given.
    shift, gamma, tiny : float
        The pair's error terms (:func:`screen_errors`), for thresholds at other distances than
        eps (:func:`sure_below`, :func:`unsure_above`). ``shift = inf`` makes them decide nothing.
    """

    P32: np.ndarray
    Q32: np.ndarray
    sure: float
    unsure: float
    far_from_q_block: float = np.inf
    far_from_p_block: float = np.inf
    shift: float = np.inf
    gamma: float = 0.0
    tiny: float = 0.0


@numba.njit(cache=True, nogil=True)
def _convert(P, out):
    # Fills out with P as float32; returns (largest |value|, largest frame norm) of P.
    m, d = P.shape
    largest = 0.0
    norm2 = 0.0
    for i in range(m):
        total = 0.0
        for k in range(d):
            v = P[i, k]
            out[i, k] = v
            largest = max(largest, abs(v))
            total += v * v
        norm2 = max(norm2, total)
    return largest, np.sqrt(norm2)


def float32_frames(P: np.ndarray) -> np.ndarray:
    """Return ``P`` as C-contiguous float32 with its features zero-padded to a multiple of 16."""
    return _padded32(P)[0]


class Frames32(NamedTuple):
    """A sequence's float32 copy for the screen, with the magnitudes its thresholds depend on.

    Attributes
    ----------
    frames : numpy.ndarray
        :func:`float32_frames` of the sequence.
    largest : float
        Largest absolute value of a feature.
    norm : float
        Largest Euclidean norm of a frame.
    """

    frames: np.ndarray
    largest: float
    norm: float


def frames32(P: np.ndarray) -> Frames32:
    """Return the :class:`Frames32` of checked float64 frames ``P``, to screen many pairs with it."""
    return Frames32(*_padded32(P))


def _padded32(P: np.ndarray):
    m, d = P.shape
    out = np.zeros((m, -(-d // _LANES) * _LANES), dtype=np.float32)
    largest, norm = _convert(P, out)
    return out, largest, norm


def screen_errors(dim: int, norm_p: float, norm_q: float) -> tuple[float, float, float]:
    """Return ``(shift, gamma, tiny)``, the float32 screen's error terms for frames of ``dim`` features.

    Parameters
    ----------
    dim : int
        Features per frame (zero padding adds nothing to a distance or its error).
    norm_p, norm_q : float
        Largest Euclidean norm of a frame of each sequence.

    Returns
    -------
    tuple of float
        ``shift`` bounds how far rounding both frames to float32 moves their distance, ``gamma``
        the relative error of a float32 sum of squares in any order, ``tiny`` its underflow.
    """
    # Python floats: the same IEEE arithmetic as numpy scalars, at a fraction of the cost per pair.
    shift = 2.01 * _UNIT * (float(norm_p) + float(norm_q)) + math.sqrt(dim) * 2.0**-140
    return shift, 1.01 * (dim + 1) * _UNIT, dim * 2.0**-140


@numba.njit(cache=True, nogil=True)
def sure_below(distance, shift, gamma, tiny):
    """The largest float32 squared distance the screen accepts as at most ``distance``.

    Parameters
    ----------
    distance : float
        The threshold (a distance, not squared).
    shift, gamma, tiny : float
        :func:`screen_errors` of the pair.

    Returns
    -------
    float
        A float32 squared distance ``<= sure_below(...)`` is, exactly, at most
        ``distance * (1 - 1e-9)`` apart in float64; ``-1`` when no value is that sure.
    """
    low = distance * (1.0 - _MARGIN) - shift
    return low * low * (1.0 - gamma) - tiny if low > 0 else -1.0


@numba.njit(cache=True, nogil=True)
def unsure_above(distance, shift, gamma, tiny):
    """The float32 squared distance above which the screen knows the frames are farther than ``distance``.

    Parameters
    ----------
    distance : float
        The threshold (a distance, not squared).
    shift, gamma, tiny : float
        :func:`screen_errors` of the pair.

    Returns
    -------
    float
        A float32 squared distance ``> unsure_above(...)`` is, exactly, more than
        ``distance * (1 + 1e-9)`` apart in float64.
    """
    high = distance * (1.0 + _MARGIN) + shift
    return high * high * (1.0 + gamma) + tiny


def screen_thresholds(dim: int, norm_p: float, norm_q: float, eps: float) -> tuple[float, float]:
    """Return ``(sure, unsure)`` for frames of ``dim`` features with norms up to ``norm_p``, ``norm_q``.

    Parameters
    ----------
    dim : int
        Features per frame (zero padding adds nothing to a distance or its error).
    norm_p, norm_q : float
        Largest Euclidean norm of a frame of each sequence.
    eps : float
        Matching threshold.

    Returns
    -------
    tuple of float
        Float32 squared distances ``<= sure`` match, ``> unsure`` do not.
    """
    errors = screen_errors(dim, norm_p, norm_q)
    return float(sure_below(float(eps), *errors)), float(unsure_above(float(eps), *errors))


def screen_pair(P: np.ndarray, Q: np.ndarray, eps: float, delta_p: float | None = None,
                delta_q: float | None = None, *, p32: Frames32 | None = None,
                q32: Frames32 | None = None) -> Screen | None:
    """Prepare the float32 screen of two checked sequences, or None where float32 could overflow.

    Parameters
    ----------
    P, Q : numpy.ndarray
        ``(m, d)`` and ``(n, d)`` checked float64 frames.
    eps : float
        Matching threshold.
    delta_p, delta_q : float, optional
        Block radii of the summaries of P and Q, for the frame-to-block screen.
    p32, q32 : Frames32, optional
        :func:`frames32` of ``P`` and ``Q``, made once for a sequence joined many times.

    Returns
    -------
    Screen or None
        None when a value exceeds :data:`wtsj_core.matching.FLOAT32_SAFE_MAGNITUDE`; the caller
        then decides every distance in float64.
    """
    P32, largest_p, norm_p = frames32(P) if p32 is None else p32
    Q32, largest_q, norm_q = frames32(Q) if q32 is None else q32
    if max(largest_p, largest_q) > FLOAT32_SAFE_MAGNITUDE:
        return None
    errors = screen_errors(P.shape[1], norm_p, norm_q)
    eps = float(eps)
    sure, unsure = float(sure_below(eps, *errors)), float(unsure_above(eps, *errors))
    # Widened by SLACK as the block threshold is: summarize's delta test is itself a float64 sum.
    far_q = np.inf if delta_q is None else float(unsure_above((eps + delta_q) * (1 + SLACK), *errors))
    far_p = np.inf if delta_p is None else float(unsure_above((eps + delta_p) * (1 + SLACK), *errors))
    return Screen(P32, Q32, sure, unsure, far_q, far_p, *errors)


@numba.njit(cache=True, nogil=True, fastmath=True)
def _squared_distance32(P32, i, Q32, j):
    total = np.float32(0.0)
    for k in range(P32.shape[1]):
        diff = P32[i, k] - Q32[j, k]
        total += diff * diff
    return total


@numba.njit(cache=True, nogil=True, fastmath=True)
def _gathered_distances32(P32, i, Q32, cols, n_cols, out):
    # out[t] = float32 squared distance of frame i of P to frame cols[t] of Q, t < n_cols.
    for t in range(n_cols):
        j = cols[t]
        total = np.float32(0.0)
        for k in range(P32.shape[1]):
            diff = P32[i, k] - Q32[j, k]
            total += diff * diff
        out[t] = total


@numba.njit(cache=True, nogil=True)
def screened_match(P, Q, P32, Q32, i, j, eps2, sure, unsure):
    """Whether frame ``i`` of P and frame ``j`` of Q match, decided through the float32 screen.

    Parameters
    ----------
    P, Q : numpy.ndarray
        Checked float64 frames.
    P32, Q32 : numpy.ndarray
        Their :func:`float32_frames`.
    i, j : int
        Frame indices.
    eps2 : float
        ``eps ** 2``.
    sure, unsure : float
        :func:`screen_thresholds` of the pair.

    Returns
    -------
    numpy.uint8
        1 for a match under the exact float64 rule, else 0.
    """
    value = _squared_distance32(P32, i, Q32, j)
    if value <= sure:
        return np.uint8(1)
    if value > unsure:
        return np.uint8(0)
    return np.uint8(1) if _squared_distance(P, i, Q, j) <= eps2 else np.uint8(0)
