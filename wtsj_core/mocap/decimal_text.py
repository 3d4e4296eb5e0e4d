"""Whitespace-separated decimal numbers to float64 in one compiled pass, exactly as ``float()`` reads them.

A motion file's frame block is hundreds of thousands of numbers such as ``-12.345678``. Python's
``float()`` costs about 100 ns a token, plus the list of tokens. :func:`parse_decimals` scans the
text's bytes once instead. Every token of ``[+-]digits[.digits][(e|E)[+-]digits]`` with at most
15 significant digits and a decimal exponent within 22 is converted as ``m * 10**e`` or
``m / 10**-e``: both operands are exact doubles and one IEEE operation rounds correctly, so the
result is the correctly rounded value ``float()`` returns (Clinger's fast path). Other tokens of
that grammar (more digits, larger exponents) go through ``float()`` itself. A token outside the
grammar (``nan``, ``inf``, ``1_000``, a stray byte) or a whitespace byte that only Python counts
as whitespace makes it return None, so the caller's ``float()`` path sees the text and reports
the error, with the same result as before.
"""
from __future__ import annotations

import numba
import numpy as np

_POWERS_OF_TEN = np.array([10.0 ** k for k in range(23)])  # all exact doubles
_MAX_FAST_DIGITS = 15  # 10**15 < 2**53: the mantissa is an exact double
_EXPONENT_CAP = 100_000  # beyond this an exponent's value no longer matters, and int64 stays safe


@numba.njit(cache=True, nogil=True, inline="always")
def _is_space(c):
    # The ASCII bytes str.split() splits on, except 0x1c-0x1f (the scan refuses those).
    return c == 32 or (9 <= c <= 13)


@numba.njit(cache=True, nogil=True, inline="always")
def _is_digit(c):
    return 48 <= c <= 57


@numba.njit(cache=True, nogil=True)
def _scan_decimals(data, powers, out, slow):
    # Tokens of `data` (uint8) into `out` in order; returns (tokens, tokens left to float()), or
    # (-1, 0) at the first token outside the grammar. slow[k] = (index, start, end) of the k-th
    # token the fast path does not convert. Writes stop at len(out); the count goes on.
    n = data.shape[0]
    capacity = out.shape[0]
    i = 0
    count = 0
    n_slow = 0
    while True:
        while i < n and _is_space(data[i]):
            i += 1
        if i >= n:
            break
        start = i
        negative = data[i] == 45
        if data[i] == 43 or data[i] == 45:
            i += 1
        mantissa = 0
        significant = 0  # digits from the first non-zero one on
        any_digit = False
        exponent = 0
        after_point = False
        while i < n:
            # Digits, with at most one decimal point among them. Past the fast digits the token
            # goes to float(), so neither the mantissa nor the exponent matters any more.
            c = data[i]
            if _is_digit(c):
                any_digit = True
                digit = c - 48
                if significant or digit:
                    significant += 1
                    if significant <= _MAX_FAST_DIGITS:
                        mantissa = mantissa * 10 + digit
                        exponent -= after_point
                else:
                    exponent -= after_point  # a leading zero after the point
            elif c == 46 and not after_point:
                after_point = True
            else:
                break
            i += 1
        if not any_digit:
            return -1, 0
        if i < n and (data[i] == 101 or data[i] == 69):
            i += 1
            negative_exponent = i < n and data[i] == 45
            if i < n and (data[i] == 43 or data[i] == 45):
                i += 1
            written = 0
            any_exponent_digit = False
            while i < n and _is_digit(data[i]):
                any_exponent_digit = True
                if written < _EXPONENT_CAP:
                    written = written * 10 + (data[i] - 48)
                i += 1
            if not any_exponent_digit:
                return -1, 0
            exponent += -written if negative_exponent else written
        if i < n and not _is_space(data[i]):
            return -1, 0
        if count < capacity:
            if significant > _MAX_FAST_DIGITS or (mantissa != 0 and (exponent > 22 or exponent < -22)):
                if n_slow < slow.shape[0]:
                    slow[n_slow, 0], slow[n_slow, 1], slow[n_slow, 2] = count, start, i
                n_slow += 1
                out[count] = np.nan
            else:
                if mantissa == 0:
                    value = 0.0
                elif exponent >= 0:
                    value = mantissa * powers[exponent]
                else:
                    value = mantissa / powers[-exponent]
                out[count] = -value if negative else value
        count += 1
    return count, n_slow


def parse_decimals(text: str, count: int) -> np.ndarray | None:
    """The ``count`` whitespace-separated numbers of ``text`` as float64, exactly ``float()``'s values.

    Parameters
    ----------
    text : str
        ASCII text (a latin-1 decoded file is fine) of numbers separated by whitespace.
    count : int
        How many numbers the caller expects.

    Returns
    -------
    numpy.ndarray or None
        ``(count,)`` float64 equal, bit for bit, to ``[float(t) for t in text.split()]``; None if
        the text does not hold exactly ``count`` tokens or a token is not a plain decimal number
        (then ``float()`` on the tokens decides, and reports what is wrong).
    """
    try:
        data = np.frombuffer(text.encode("latin-1"), dtype=np.uint8)
    except UnicodeEncodeError:
        return None
    out = np.empty(count, dtype=np.float64)
    slow = np.empty((count, 3), dtype=np.int64)
    found, n_slow = _scan_decimals(data, _POWERS_OF_TEN, out, slow)
    if found != count:
        return None
    for index, start, end in slow[:n_slow]:
        out[index] = float(text[start:end])
    return out
