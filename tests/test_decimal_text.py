"""parse_decimals: bit for bit float()'s values, never a number float() refuses, and plain decimals never refused."""
from __future__ import annotations

import numpy as np
import pytest
from hypothesis import given, settings
from hypothesis import strategies as st

from wtsj_core.mocap import MocapParseError, read_bvh
from wtsj_core.mocap.bvh import read_bvh_channels
from wtsj_core.mocap.decimal_text import parse_decimals

from .naive import naive_decimals

SEPARATORS = st.sampled_from([" ", "  ", "\t", "\n", "\r\n", " \r", "\x0b", "\x0c"])
DIGITS = st.text("0123456789", max_size=25)
# Numbers as exporters write them, then near-numbers and tokens float() reads in its own way.
FORMATTED = st.builds(lambda v, f: f % v, st.floats(allow_nan=False, allow_infinity=False, width=64),
                      st.sampled_from(["%r", "%.6f", "%.3f", "%.15g", "%.16g", "%.17g", "%e", "%.2E", "%g"]))
GRAMMAR_LIKE = st.builds(lambda sign, whole, dot, frac, e, esign, exp: sign + whole + dot + frac + (e + esign + exp if e else ""),
                         st.sampled_from(["", "+", "-", "--", "+-"]), DIGITS, st.sampled_from(["", ".", ".."]), DIGITS,
                         st.sampled_from(["", "e", "E"]), st.sampled_from(["", "+", "-"]), st.text("0123456789", max_size=5))
ODD = st.sampled_from(["nan", "-inf", "Infinity", "1_000", "0x1p3", "1\xa02", "1\x1c2", "\x85", "1,5", "½", "1e", ".", "-"])
TOKENS = st.one_of(FORMATTED, GRAMMAR_LIKE, ODD, st.text(max_size=4))


def _bits(values):
    return np.asarray(values, dtype=np.float64).view(np.int64)


@settings(max_examples=1000, deadline=None)
@given(st.lists(TOKENS, min_size=1, max_size=8), SEPARATORS, st.booleans())
def test_values_are_floats_own_bit_for_bit(tokens, separator, padded):
    text = separator.join(tokens) + (separator if padded else "")
    expected = naive_decimals(text)
    got = parse_decimals(text, len(text.split()))
    if got is None:
        # Refused: fine only where float() refuses a token or the text is not plain ASCII decimals
        # (then the caller's float() path decides); a plain decimal text is never refused.
        plain = all(c in "0123456789+-.eE \t\n\r\x0b\x0c" for c in text)
        assert expected is None or not plain
    else:
        assert expected is not None
        assert np.array_equal(_bits(got), _bits(expected))


@settings(max_examples=300, deadline=None)
@given(st.lists(st.floats(allow_nan=False, allow_infinity=False, width=64), min_size=1, max_size=50),
       st.sampled_from(["%r", "%.6f", "%.17g", "%e"]))
def test_exporter_numbers_take_the_compiled_path_exactly(values, fmt):
    text = " ".join(fmt % v for v in values)
    got = parse_decimals(text, len(values))
    assert got is not None
    assert np.array_equal(_bits(got), _bits(naive_decimals(text)))


@pytest.mark.parametrize("text, token", [
    ("1.5 2.5", "2.5"),
    ("-0.0 0.000000000000000000001 123456789012345678901234567890e-5", "123456789012345678901234567890e-5"),
    ("1e22 1e23 1e-22 1e-23 9007199254740993", "9007199254740993"),
    # 16 and 17 digits: rounding the mantissa to a double first, then dividing, is off by one bit.
    ("947555609.8201197 0.038662975185513458", "947555609.8201197"),
    ("4.9406564584124654e-324 2.2250738585072011e-308 1.7976931348623157e308", "4.9406564584124654e-324"),
])
def test_edges_of_the_fast_path(text, token):
    got = parse_decimals(text, len(text.split()))
    assert np.array_equal(_bits(got), _bits(naive_decimals(text)))
    assert token in text.split()


@pytest.mark.parametrize("text, count", [("1 2 3", 2), ("1 2 3", 4), ("", 1), ("1 nan 3", 3), ("1 2\xa03", 3)])
def test_a_wrong_count_or_an_odd_token_is_left_to_float(text, count):
    assert parse_decimals(text, count) is None


def _bvh(frame_lines: list[str]) -> str:
    return "\n".join(["HIERARCHY", "ROOT Hips", "{", "  OFFSET 0 0 0",
                      "  CHANNELS 3 Xposition Yposition Zposition", "  End Site", "  {", "    OFFSET 0 1 0",
                      "  }", "}", "MOTION", f"Frames: {len(frame_lines)}", "Frame Time: 0.01", *frame_lines, ""])


@pytest.mark.parametrize("lines, message", [
    (["0 0 0", "1 nan 0"], "non-finite value 'nan'"),
    (["0 0 0", "1 1e999 0"], "non-finite value '1e999'"),
    (["0 0 0", "1 1,5 0"], "non-numeric value '1,5'"),
    (["0 0 0", "1 2"], "wrong value count"),
])
def test_bvh_frames_that_float_refuses_keep_their_line_and_reason(tmp_path, lines, message):
    path = tmp_path / "bad.bvh"
    path.write_text(_bvh(lines))
    with pytest.raises(MocapParseError, match=message) as caught:
        read_bvh(path)
    assert caught.value.line == 15


def test_bvh_frames_with_float_only_tokens_read_as_before(tmp_path):
    path = tmp_path / "odd.bvh"
    path.write_text(_bvh(["0 0 0", "1_000 +2.5E+1 -.5", "0.1000000000000000055511151231257827 1e-400 7"]))
    values = read_bvh_channels(path).values
    assert np.array_equal(_bits(values.ravel()), _bits([0, 0, 0, 1000.0, 25.0, -0.5, 0.1, 0.0, 7.0]))
