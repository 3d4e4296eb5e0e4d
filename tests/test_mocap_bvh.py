"""read_bvh: a tiny hand-written file with known positions, an AMC exported to BVH, bad input."""
from __future__ import annotations

import numpy as np
import pytest
from hypothesis import given, settings
from hypothesis import strategies as st

from wtsj_core.mocap import MocapParseError, geometric_features, load_features, read_amc, read_asf
from wtsj_core.mocap import read_bvh
from wtsj_core.mocap.amc import read_amc_channels

from .mocap_helpers import ASF_TO_BVH, write_bvh_from_amc

TINY_BVH = """\
HIERARCHY
ROOT Hips
{
  OFFSET 0 0 0
  CHANNELS 6 Xposition Yposition Zposition Zrotation Yrotation Xrotation
  JOINT Arm
  {
    OFFSET 0 1 0
    CHANNELS 3 Zrotation Yrotation Xrotation
    End Site
    {
      OFFSET 0 0 2
    }
  }
}
MOTION
Frames: 3
Frame Time: 0.0083333333
0 0 0 0 0 0 0 0 0
1 2 3 0 0 0 0 90 0
0 0 0 90 0 90 0 0 0
"""
# Hips, Arm, Arm_End per frame. Frame 3: root Zrotation 90 and Xrotation 90, R = Rz @ Rx.
TINY_POSITIONS = [
    [(0, 0, 0), (0, 1, 0), (0, 1, 2)],
    [(1, 2, 3), (1, 3, 3), (3, 3, 3)],
    [(0, 0, 0), (0, 0, 1), (2, 0, 1)],
]
FIRST_FRAME_LINE = TINY_BVH.splitlines().index("0 0 0 0 0 0 0 0 0") + 1


def _write(tmp_path, text, name="tiny.bvh", newline="\n"):
    path = tmp_path / name
    path.write_bytes(text.replace("\n", newline).encode())
    return path


@pytest.mark.parametrize("newline", ["\n", "\r\n"])
def test_tiny_bvh_known_positions(tmp_path, newline):
    motion = read_bvh(_write(tmp_path, TINY_BVH, newline=newline))
    assert motion.joint_names == ("Hips", "Arm", "Arm_End")
    np.testing.assert_array_equal(motion.parents, [-1, 0, 1])
    assert motion.frame_rate == pytest.approx(120.0)
    np.testing.assert_allclose(motion.positions, np.array(TINY_POSITIONS, dtype=float),
                               atol=1e-12)
    np.testing.assert_allclose(motion.rest_positions, [(0, 0, 0), (0, 1, 0), (0, 1, 2)])
    np.testing.assert_array_equal(motion.frame_lines, FIRST_FRAME_LINE + np.arange(3))


def test_length_scale(tmp_path):
    motion = read_bvh(_write(tmp_path, TINY_BVH), length_scale=0.5)
    np.testing.assert_allclose(motion.positions, 0.5 * np.array(TINY_POSITIONS, dtype=float),
                               atol=1e-12)


@pytest.fixture(scope="module")
def exported(subject02, tmp_path_factory):
    """02_03 read from AMC, and written as a CMU-style BVH through our forward kinematics."""
    skeleton = read_asf(subject02 / "02.asf")
    channels = read_amc_channels(subject02 / "02_03.amc", skeleton)
    path = write_bvh_from_amc(tmp_path_factory.mktemp("bvh") / "02_03.bvh", skeleton,
                              channels.values)
    return skeleton, read_amc(subject02 / "02_03.amc", skeleton), path


def test_exported_bvh_reproduces_amc_positions(exported):
    skeleton, amc_motion, path = exported
    bvh_motion = read_bvh(path, length_scale=skeleton.meters_per_unit)
    assert bvh_motion.n_frames == amc_motion.n_frames == 173
    assert bvh_motion.frame_rate == pytest.approx(120.0)
    for k, bone in enumerate(skeleton.bones):  # a BVH joint sits where its ASF bone starts
        start = amc_motion.positions[:, skeleton.parents[k + 1]]
        np.testing.assert_allclose(bvh_motion.positions[:, bvh_motion.joint_index(
            ASF_TO_BVH[bone.name])], start, atol=1e-7)


def test_exported_bvh_gives_equal_features(exported):
    _, amc_motion, path = exported
    from_amc = geometric_features(amc_motion)
    from_bvh = load_features(path)  # file units (ASF inches/0.45): features are scale-free
    assert from_bvh.shape == (173, 30) and from_bvh.dtype == np.float32
    np.testing.assert_allclose(from_bvh, from_amc, atol=1e-5)


# -- malformed files -----------------------------------------------------------------------------
def _error(tmp_path, text) -> MocapParseError:
    path = _write(tmp_path, text, name="bad.bvh", newline="\r\n")
    with pytest.raises(MocapParseError) as info:
        read_bvh(path)
    assert str(info.value) == f"bad.bvh:{info.value.line}: {info.value.reason}"
    return info.value


def test_empty_file(tmp_path):
    assert _error(tmp_path, "").reason == "empty file"


def test_truncated_frames(tmp_path):
    error = _error(tmp_path, TINY_BVH.rsplit("0 0 0 90", 1)[0])
    assert error.reason == "file ends after 2 of 3 frames"


def test_partial_last_frame_line(tmp_path):
    error = _error(tmp_path, TINY_BVH.replace("0 0 0 90 0 90 0 0 0", "0 0 0 90 0"))
    assert (error.line, error.reason) == (
        FIRST_FRAME_LINE + 2, "wrong value count on frame line (expected 9, got 5)")


def test_non_numeric_value(tmp_path):
    error = _error(tmp_path, TINY_BVH.replace("1 2 3 0 0 0 0 90 0", "1 2 3 0 0 0 0 ninety 0"))
    assert (error.line, error.reason) == (FIRST_FRAME_LINE + 1,
                                          "non-numeric value 'ninety' for a channel")


def test_unknown_channel(tmp_path):
    error = _error(tmp_path, TINY_BVH.replace("3 Zrotation Yrotation", "3 Wrotation Yrotation"))
    assert (error.line, error.reason) == (9, "unknown channel 'Wrotation'")


def test_missing_motion_section(tmp_path):
    error = _error(tmp_path, TINY_BVH.split("MOTION")[0])
    assert error.reason == "missing MOTION section"


def test_unbalanced_braces(tmp_path):
    error = _error(tmp_path, TINY_BVH.replace("  }\n}\nMOTION", "  }\nMOTION"))
    assert error.reason == "hierarchy ends where '}' was expected"


def test_more_frame_lines_than_declared(tmp_path):
    error = _error(tmp_path, TINY_BVH + "0 0 0 0 0 0 0 0 0\n")
    assert (error.line, error.reason) == (FIRST_FRAME_LINE + 3,
                                          "more frame lines than 'Frames: 3'")


def test_missing_body_point_names_the_points_and_the_joints(tmp_path):
    motion = read_bvh(_write(tmp_path, TINY_BVH))
    with pytest.raises(MocapParseError, match=r"no joint for body points lhip \(LeftUpLeg\), ") as info:
        geometric_features(motion)
    assert "Joints in the file: Hips, Arm, Arm_End." in info.value.reason
    assert "[skeleton.joints] or --joint-map" in info.value.reason


@st.composite
def _bvh_rigs(draw):
    # A random hierarchy in file order (every parent comes before its children, as BVH nests them):
    # (name, parent, offset, channels) per joint, end sites as leaves without channels.
    n_joints = draw(st.integers(1, 6))
    coordinate = st.floats(-50, 50, allow_nan=False)
    joints, path = [], []
    for k in range(n_joints):
        depth = 0 if k == 0 else draw(st.integers(1, len(path)))
        path = path[:depth]
        parent = path[-1] if path else -1
        rotations = draw(st.permutations(["Xrotation", "Yrotation", "Zrotation"]))
        if k == 0 or draw(st.booleans()):
            channels = draw(st.permutations([*rotations, "Xposition", "Yposition", "Zposition"]))
        else:
            channels = rotations[:draw(st.integers(1, 3))]
        joints.append((f"J{k}", parent, tuple(draw(coordinate) for _ in range(3)), tuple(channels)))
        path.append(len(joints) - 1)
        if draw(st.booleans()):
            joints.append((f"J{k}_End", len(joints) - 1, tuple(draw(coordinate) for _ in range(3)), ()))
    return joints


def _bvh_text(joints, values) -> str:
    lines, depth_of = ["HIERARCHY"], {}
    for index, (name, parent, offset, channels) in enumerate(joints):
        depth = 0 if parent < 0 else depth_of[parent] + 1
        depth_of[index] = depth
        pad = "  " * depth
        head = f"{'ROOT' if parent < 0 else 'JOINT'} {name}" if channels else "End Site"
        lines += [f"{pad}{head}", f"{pad}{{",
                  f"{pad}  OFFSET {' '.join(repr(v) for v in offset)}"]
        if channels:
            lines.append(f"{pad}  CHANNELS {len(channels)} {' '.join(channels)}")
        following = joints[index + 1][1] if index + 1 < len(joints) else -1
        closing = depth - (depth_of[following] + 1 if following >= 0 else 0) + 1
        for level in range(closing):
            lines.append("  " * (depth - level) + "}")
    lines += ["MOTION", f"Frames: {len(values)}", "Frame Time: 0.0083333333"]
    lines += [" ".join(repr(float(v)) for v in row) for row in values]
    return "\n".join(lines) + "\n"


@settings(max_examples=60)
@given(_bvh_rigs(), st.integers(1, 4), st.integers(0, 2**32 - 1))
def test_world_frames_equal_the_frame_by_frame_definition(tmp_path_factory, joints, n_frames, seed):
    from wtsj_core.mocap.bvh import read_bvh_channels

    from .naive import naive_bvh_world

    n_channels = sum(len(channels) for *_, channels in joints)
    rng = np.random.default_rng(seed)
    values = np.round(rng.uniform(-720, 720, (n_frames, n_channels)), 3)
    path = tmp_path_factory.mktemp("rig") / "rig.bvh"
    path.write_text(_bvh_text(joints, values))
    motion = read_bvh_channels(path)
    assert [joint.name for joint in motion.rig.joints] == [
        name if channels else f"{joints[parent][0]}_End" for name, parent, _, channels in joints]
    positions, rotations = motion.rig.global_frames(motion.values)
    expected_positions, expected_rotations = naive_bvh_world(
        [parent for _, parent, _, _ in joints], [offset for _, _, offset, _ in joints],
        [channels for *_, channels in joints], motion.values)
    np.testing.assert_allclose(rotations, expected_rotations, rtol=0, atol=1e-12)
    np.testing.assert_allclose(positions, expected_positions, rtol=0, atol=1e-9)
    assert np.array_equal(read_bvh(path).positions, positions)


def test_files_of_one_hierarchy_share_its_parse_and_keep_their_own_motion(tmp_path):
    # The hierarchy is parsed once per distinct text up to MOTION: a second file with the same
    # text reuses it (its frames read on their own), one OFFSET changed is a rig of its own, and
    # a reused hierarchy still has its file's errors reported.
    from wtsj_core.mocap.bvh import read_bvh_channels

    first = read_bvh(_write(tmp_path, TINY_BVH, "a.bvh"))
    moved = TINY_BVH.replace("0 0 0 90 0 90 0 0 0", "0 0 0 0 0 0 0 90 0")
    second = read_bvh(_write(tmp_path, moved, "b.bvh"))
    np.testing.assert_allclose(second.positions[2], np.array(TINY_POSITIONS[1]) - (1, 2, 3), atol=1e-12)
    np.testing.assert_allclose(first.positions, np.array(TINY_POSITIONS, dtype=float), atol=1e-12)
    assert read_bvh_channels(tmp_path / "a.bvh").rig is read_bvh_channels(tmp_path / "b.bvh").rig
    longer = read_bvh(_write(tmp_path, TINY_BVH.replace("OFFSET 0 1 0", "OFFSET 0 3 0"), "c.bvh"))
    np.testing.assert_allclose(longer.positions[0], [(0, 0, 0), (0, 3, 0), (0, 3, 2)], atol=1e-12)
    np.testing.assert_allclose(longer.rest_positions[1], (0, 3, 0))
    rig = read_bvh_channels(tmp_path / "a.bvh").rig
    with pytest.raises(ValueError):
        rig.joints[1].offset[1] = 5.0  # shared: read-only
    error = _error(tmp_path, TINY_BVH.replace("1 2 3 0 0 0 0 90 0", "1 2 3 0 0 0 0 90"))
    assert "wrong value count" in str(error)
