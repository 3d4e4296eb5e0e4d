"""read_amc on real CMU trials, both AMC parsers, and MocapParseError for malformed AMC files."""
from __future__ import annotations

import pickle
import random

import numpy as np
import pytest

from wtsj_core.mocap import CMU_FRAME_RATE, MocapParseError, load_features, read_amc, read_asf
from wtsj_core.mocap.amc import read_amc_channels

from .mocap_helpers import SHARED_CMU, crlf_lines, line_number, write_crlf

SUBJECT02_FRAMES = {"02_01": 343, "02_02": 298, "02_03": 173, "02_04": 483, "02_05": 1854,
                    "02_06": 2235, "02_07": 2251, "02_08": 1500, "02_09": 1033, "02_10": 2645}
LINES_PER_FRAME = 30  # frame number + root + 28 bones with dof (hip joints have none)
FIRST_FRAME_LINE = 4  # after #!OML:ASF, :FULLY-SPECIFIED, :DEGREES
SUBJECT02_ASF = SHARED_CMU / "subjects" / "02" / "02.asf"


@pytest.fixture(scope="module")
def skeleton02(subject02):
    return read_asf(SUBJECT02_ASF)


def test_subject02_frame_counts_and_layout(subject02, skeleton02):
    for seq_id, n_frames in SUBJECT02_FRAMES.items():
        channels = read_amc_channels(subject02 / f"{seq_id}.amc", skeleton02)
        np.testing.assert_array_equal(channels.frame_numbers, np.arange(1, n_frames + 1))
        np.testing.assert_array_equal(channels.frame_lines,
                                      FIRST_FRAME_LINE + LINES_PER_FRAME * np.arange(n_frames))
        assert channels.angle_unit == "deg"
        assert set(channels.values) == {"root"} | {b.name for b in skeleton02.bones if b.dof}


def test_first_frame_values_as_written(subject02, skeleton02):
    channels = read_amc_channels(subject02 / "02_01.amc", skeleton02)
    np.testing.assert_array_equal(channels.values["root"][0],
                                  [10.4194, 16.7048, -30.1003, -2.48972, -9.82194, -3.00914])
    np.testing.assert_array_equal(channels.values["lfemur"][0], [-28.0191, -1.02078, -20.1783])
    np.testing.assert_array_equal(channels.values["rclavicle"][0], [-1.6201e-014, -1.43125e-014])
    assert channels.values["ltoes"].shape == (343, 1)


def test_motion_record(subject02, skeleton02):
    motion = read_amc(subject02 / "02_03.amc", skeleton02)
    assert motion.positions.shape == (173, 31, 3) and motion.positions.dtype == np.float64
    assert motion.joint_names == skeleton02.joint_names
    np.testing.assert_array_equal(motion.parents, skeleton02.parents)
    assert motion.frame_rate == CMU_FRAME_RATE == 120.0
    assert motion.source == str(subject02 / "02_03.amc")
    assert np.isfinite(motion.positions).all()


@pytest.mark.parametrize("seq_id", ["02_01", "02_03", "02_09"])
def test_fast_and_line_parsers_agree(subject02, skeleton02, seq_id):
    fast = read_amc_channels(subject02 / f"{seq_id}.amc", skeleton02)
    slow = read_amc_channels(subject02 / f"{seq_id}.amc", skeleton02, fast=False)
    assert fast.values.keys() == slow.values.keys()
    for name in fast.values:
        np.testing.assert_array_equal(fast.values[name], slow.values[name])
    np.testing.assert_array_equal(fast.frame_lines, slow.frame_lines)


def test_lf_line_endings_and_shuffled_bone_order_read_the_same(tmp_path, subject02, skeleton02):
    lines = crlf_lines(subject02 / "02_03.amc")
    reference = read_amc_channels(subject02 / "02_03.amc", skeleton02)
    lf = tmp_path / "lf.amc"
    lf.write_bytes(b"\n".join(lines))
    shuffled = list(lines)
    rng = random.Random(7)
    for start in range(FIRST_FRAME_LINE, len(lines) - 1, LINES_PER_FRAME):  # bones within a frame
        block = shuffled[start:start + LINES_PER_FRAME - 1]
        rng.shuffle(block)
        shuffled[start:start + LINES_PER_FRAME - 1] = block
    shuffled_path = write_crlf(tmp_path / "shuffled.amc", shuffled)
    for path in (lf, shuffled_path):
        channels = read_amc_channels(path, skeleton02)
        for name, values in reference.values.items():
            np.testing.assert_array_equal(channels.values[name], values)


# -- malformed files -----------------------------------------------------------------------------
@pytest.fixture()
def amc_lines(subject02):
    return crlf_lines(subject02 / "02_01.amc")


def _error(tmp_path, lines, skeleton, name="02_01.amc") -> MocapParseError:
    """The error of reading the edited file; load_features must fail the same way."""
    path = write_crlf(tmp_path / name, lines)
    with pytest.raises(MocapParseError) as info:
        read_amc(path, skeleton)
    with pytest.raises(MocapParseError) as again:  # never a partial feature sequence
        load_features(path, SUBJECT02_ASF)
    assert str(again.value) == str(info.value)
    assert info.value.path == str(path)
    assert str(info.value) == f"{name}:{info.value.line}: {info.value.reason}"
    return info.value


def frame_line(frame: int) -> int:
    """1-based line of frame ``frame``'s number line in a CMU AMC file."""
    return FIRST_FRAME_LINE + LINES_PER_FRAME * (frame - 1)


def bone_line(lines, frame: int, bone: bytes) -> int:
    return line_number(lines, lambda l: l.split(b" ", 1)[0] == bone, frame_line(frame))


def test_wrong_value_count(tmp_path, subject02, skeleton02):
    lines = crlf_lines(subject02 / "02_07.amc")
    k = bone_line(lines, 200, b"lfemur")
    lines[k - 1] = b" ".join(lines[k - 1].split(b" ")[:3])  # drop the last of three values
    error = _error(tmp_path, lines, skeleton02, name="02_07.amc")
    assert str(error) == f"02_07.amc:{k}: wrong value count for bone 'lfemur' (expected 3, got 2)"


def test_truncated_file_ends_mid_frame(tmp_path, amc_lines, skeleton02):
    cut = frame_line(343) + 10  # frame 343's number line, root and 9 bones
    error = _error(tmp_path, amc_lines[:cut], skeleton02)
    assert error.line == frame_line(343)
    assert error.reason.startswith("frame 343 is missing bone(s) ")
    assert error.reason.endswith("(file ends mid-frame)") and "'ltoes'" in error.reason


def test_frame_missing_a_bone(tmp_path, amc_lines, skeleton02):
    del amc_lines[bone_line(amc_lines, 5, b"rtibia") - 1]
    error = _error(tmp_path, amc_lines, skeleton02)
    assert error.line == frame_line(5)
    assert error.reason == "frame 5 is missing bone(s) 'rtibia'"


def test_unknown_bone_name(tmp_path, amc_lines, skeleton02):
    k = bone_line(amc_lines, 3, b"ltibia")
    amc_lines[k - 1] = amc_lines[k - 1].replace(b"ltibia", b"lshin")
    error = _error(tmp_path, amc_lines, skeleton02)
    assert (error.line, error.reason) == (k, "unknown bone 'lshin'")


def test_non_numeric_token(tmp_path, amc_lines, skeleton02):
    k = bone_line(amc_lines, 100, b"rhumerus")
    name, first, *rest = amc_lines[k - 1].split(b" ")
    amc_lines[k - 1] = b" ".join([name, first, b"1.2.3", *rest[1:]])
    error = _error(tmp_path, amc_lines, skeleton02)
    assert (error.line, error.reason) == (k, "non-numeric value '1.2.3' for bone 'rhumerus'")


def test_nan_token(tmp_path, amc_lines, skeleton02):
    k = bone_line(amc_lines, 2, b"root")
    amc_lines[k - 1] = b"root nan 16.684 -29.9168 -2.69729 -10.0082 -2.83243"
    error = _error(tmp_path, amc_lines, skeleton02)
    assert (error.line, error.reason) == (k, "non-finite value 'nan' for bone 'root'")


def test_bone_given_twice(tmp_path, amc_lines, skeleton02):
    k = bone_line(amc_lines, 9, b"head")
    amc_lines.insert(k, amc_lines[k - 1])
    error = _error(tmp_path, amc_lines, skeleton02)
    assert (error.line, error.reason) == (k + 1, "bone 'head' given twice in frame 9")


def test_frame_number_out_of_sequence(tmp_path, amc_lines, skeleton02):
    amc_lines[frame_line(6) - 1] = b"7"
    error = _error(tmp_path, amc_lines, skeleton02)
    assert (error.line, error.reason) == (frame_line(6),
                                          "frame number 7 out of sequence (expected 6)")


def test_empty_file(tmp_path, skeleton02):
    error = _error(tmp_path, [b""], skeleton02)
    assert (error.line, error.reason) == (1, "empty file")


def test_header_without_frames(tmp_path, amc_lines, skeleton02):
    error = _error(tmp_path, amc_lines[:FIRST_FRAME_LINE - 1] + [b""], skeleton02)
    assert error.reason == "no frames"


def test_garbage_before_first_frame(tmp_path, amc_lines, skeleton02):
    amc_lines.insert(1, b"this is not an AMC file")
    error = _error(tmp_path, amc_lines, skeleton02)
    assert error.line == 2 and error.reason.startswith("expected a frame number")


def test_error_is_a_picklable_value_error(tmp_path, amc_lines, skeleton02):
    error = _error(tmp_path, amc_lines[:FIRST_FRAME_LINE + 3], skeleton02)
    copy = pickle.loads(pickle.dumps(error))
    assert isinstance(copy, ValueError) and isinstance(copy, MocapParseError)
    assert (copy.path, copy.line, copy.reason, str(copy)) == (
        error.path, error.line, error.reason, str(error))
