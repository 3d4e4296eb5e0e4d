"""read_asf on the real CMU skeletons, and MocapParseError for malformed ASF files."""
from __future__ import annotations

import numpy as np
import pytest

from wtsj_core.mocap import MocapParseError, read_asf

from .mocap_helpers import SAMPLE, crlf_lines, line_number, write_crlf


def test_subject02_units_root_and_bone_count(subject02):
    skeleton = read_asf(subject02 / "02.asf")
    assert skeleton.name == "VICON"
    assert (skeleton.units.mass, skeleton.units.length, skeleton.units.angle) == (1.0, 0.45, "deg")
    assert skeleton.root.order == ("TX", "TY", "TZ", "RX", "RY", "RZ")
    assert skeleton.root.axis == "XYZ"
    np.testing.assert_array_equal(skeleton.root.position, [0, 0, 0])
    assert len(skeleton.bones) == 30 and len(skeleton.joint_names) == 31
    assert skeleton.meters_per_unit == pytest.approx(0.0254 / 0.45)


def test_subject02_bone_data_as_written(subject02):
    skeleton = read_asf(subject02 / "02.asf")
    femur = skeleton.bone("lfemur")
    assert femur.id == 2
    np.testing.assert_allclose(femur.direction, np.array([0.34202, -0.939693, 0])
                               / np.linalg.norm([0.34202, -0.939693, 0]))
    assert femur.length == 7.59371
    np.testing.assert_array_equal(femur.axis, [0, 0, 20])
    assert femur.axis_order == "XYZ"
    assert femur.dof == ("rx", "ry", "rz")
    assert femur.limits == ((-160.0, 20.0), (-70.0, 70.0), (-60.0, 70.0))
    clavicle = skeleton.bone("rclavicle")
    assert clavicle.dof == ("ry", "rz") and clavicle.limits == ((-10.0, 20.0), (-20.0, 0.0))
    hip = skeleton.bone("lhipjoint")
    assert hip.dof == () and hip.limits == ()
    for bone in skeleton.bones:
        assert np.linalg.norm(bone.direction) == pytest.approx(1.0)


def test_subject02_hierarchy_and_parents(subject02):
    skeleton = read_asf(subject02 / "02.asf")
    assert skeleton.hierarchy["root"] == ("lhipjoint", "rhipjoint", "lowerback")
    assert skeleton.hierarchy["thorax"] == ("lowerneck", "lclavicle", "rclavicle")
    names = skeleton.joint_names
    assert names[0] == "root" and skeleton.parents[0] == -1
    for joint in range(1, len(names)):
        parent = skeleton.parents[joint]
        assert 0 <= parent < joint  # topological order
        assert names[joint] in skeleton.hierarchy[names[parent]]


def test_both_subjects_and_sample_parse_alike(cmu_dir):
    first = read_asf(cmu_dir / "subjects" / "01" / "01.asf")
    second = read_asf(SAMPLE / "subjects" / "02" / "02.asf")
    assert first.joint_names == second.joint_names
    assert first.bone("lfemur").length == 7.1578
    assert second.bone("lfemur").length == 7.59371


# -- malformed files -----------------------------------------------------------------------------
@pytest.fixture()
def asf_lines(subject02):
    return crlf_lines(subject02 / "02.asf")


def _error(tmp_path, lines) -> MocapParseError:
    path = write_crlf(tmp_path / "02.asf", lines)
    with pytest.raises(MocapParseError) as info:
        read_asf(path)
    assert info.value.path == str(path)
    assert str(info.value).startswith(f"02.asf:{info.value.line}: ")
    return info.value


def test_missing_bonedata(tmp_path, asf_lines):
    start = line_number(asf_lines, lambda l: l.startswith(b":bonedata")) - 1
    stop = line_number(asf_lines, lambda l: l.startswith(b":hierarchy")) - 1
    error = _error(tmp_path, asf_lines[:start] + asf_lines[stop:])
    assert error.reason == "missing :bonedata section"


def test_empty_file(tmp_path):
    path = tmp_path / "02.asf"
    path.write_bytes(b"")
    with pytest.raises(MocapParseError, match="empty file") as info:
        read_asf(path)
    assert info.value.line == 1


def test_non_numeric_direction(tmp_path, asf_lines):
    k = line_number(asf_lines, lambda l: b"direction" in l)
    asf_lines[k - 1] = b"     direction 0.655637 -0.71x3449 0.247245 "
    error = _error(tmp_path, asf_lines)
    assert error.line == k and "non-numeric value '-0.71x3449'" in error.reason


def test_wrong_direction_count(tmp_path, asf_lines):
    k = line_number(asf_lines, lambda l: b"direction" in l)
    asf_lines[k - 1] = b"     direction 0.655637 -0.713449"
    error = _error(tmp_path, asf_lines)
    assert error.line == k and "expected 3, got 2" in error.reason


def test_unknown_bone_in_hierarchy(tmp_path, asf_lines):
    k = line_number(asf_lines, lambda l: l.strip() == b"lfemur ltibia")
    asf_lines[k - 1] = b"    lfemur lshin"
    error = _error(tmp_path, asf_lines)
    assert error.line == k and error.reason == "unknown bone 'lshin' in :hierarchy"


def test_bone_not_connected_to_root(tmp_path, asf_lines):
    k = line_number(asf_lines, lambda l: l.strip() == b"lfoot ltoes")
    del asf_lines[k - 1]
    error = _error(tmp_path, asf_lines)
    assert "bone 'ltoes' is not connected to the root" in error.reason


def test_limits_do_not_match_dof(tmp_path, asf_lines):
    k = line_number(asf_lines, lambda l: l.strip() == b"(-70.0 70.0)")  # lfemur's second limit
    del asf_lines[k - 1]
    error = _error(tmp_path, asf_lines)
    assert error.line == k - 1 and "wrong limit count for bone 'lfemur'" in error.reason


def test_translation_dof_is_rejected(tmp_path, asf_lines):
    k = line_number(asf_lines, lambda l: l.strip() == b"dof rx ry rz")
    asf_lines[k - 1] = b"    dof tx ry rz"
    error = _error(tmp_path, asf_lines)
    assert error.line == k and "unsupported dof 'tx'" in error.reason


def test_unclosed_bone_block(tmp_path, asf_lines):
    k = line_number(asf_lines, lambda l: l.strip() == b"end")
    del asf_lines[k - 1]
    error = _error(tmp_path, asf_lines)
    assert error.reason == "bone block not closed with 'end'"
