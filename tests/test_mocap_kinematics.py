"""Forward kinematics: rotation conventions, known answers, bone lengths, rest pose, root."""
from __future__ import annotations

import numpy as np
import pytest
from hypothesis import given, settings
from hypothesis import strategies as st
from hypothesis.extra.numpy import arrays

from wtsj_core.mocap import read_amc, read_asf
from wtsj_core.mocap.amc import read_amc_channels
from wtsj_core.mocap.kinematics import forward_kinematics, rest_positions
from wtsj_core.mocap.rotations import axis_rotations, euler_rotations


SCALE = 0.0254 / 0.45
angles_deg = st.floats(-720, 720, allow_nan=False, allow_infinity=False)

TINY_ASF = """\
:version 1.10
:name tiny
:units
  mass 1.0
  length 0.45
  angle deg
:root
   order TX TY TZ RX RY RZ
   axis XYZ
   position 0 0 0
   orientation 0 0 0
:bonedata
  begin
     id 1
     name arm
     direction 0 0 1
     length 2
     axis 0 0 90 XYZ
     dof rx
     limits (-180.0 180.0)
  end
  begin
     id 2
     name hand
     direction 1 0 0
     length 1
     axis 0 0 0 XYZ
  end
:hierarchy
  begin
    root arm
    arm hand
  end
"""
# frame: (root TX TY TZ RX RY RZ, arm rx) -> expected (arm end, hand end) in ASF units
TINY_FRAMES = [
    ((0, 0, 0, 0, 0, 0), 0, (0, 0, 2), (1, 0, 2)),
    # arm's local x axis is global y (axis 0 0 90): rx = 90 turns +Z into +X.
    ((0, 0, 0, 0, 0, 0), 90, (2, 0, 0), (2, 0, -1)),
    ((10, 20, 30, 0, 90, 0), 0, (12, 20, 30), (12, 20, 29)),
    # root RX then RZ (x applied first): +Z -> -Y -> +X.
    ((0, 0, 0, 90, 0, 90), 0, (2, 0, 0), (2, 1, 0)),
]


@pytest.fixture(scope="module")
def tiny(tmp_path_factory):
    folder = tmp_path_factory.mktemp("tiny")
    (folder / "tiny.asf").write_text(TINY_ASF)
    lines = [":FULLY-SPECIFIED", ":DEGREES"]
    for number, (root, arm, _, _) in enumerate(TINY_FRAMES, start=1):
        lines += [str(number), "root " + " ".join(map(str, root)), f"arm {arm}"]
    (folder / "tiny.amc").write_text("\n".join(lines) + "\n")
    skeleton = read_asf(folder / "tiny.asf")
    return skeleton, read_amc(folder / "tiny.amc", skeleton)


def test_axis_rotation_convention():
    quarter = np.array([np.pi / 2])
    np.testing.assert_allclose(axis_rotations(quarter, "z")[0] @ [1, 0, 0], [0, 1, 0], atol=1e-15)
    np.testing.assert_allclose(axis_rotations(quarter, "x")[0] @ [0, 1, 0], [0, 0, 1], atol=1e-15)
    np.testing.assert_allclose(axis_rotations(quarter, "y")[0] @ [0, 0, 1], [1, 0, 0], atol=1e-15)


def test_euler_first_axis_applied_first():
    rotation = euler_rotations(np.radians([[90.0, 0.0, 90.0]]), "xyz")[0]
    expected = axis_rotations(np.array([np.pi / 2]), "z")[0] @ axis_rotations(
        np.array([np.pi / 2]), "x")[0]
    np.testing.assert_allclose(rotation, expected, atol=1e-15)
    np.testing.assert_allclose(rotation @ [0, 0, 1], [1, 0, 0], atol=1e-15)


@given(arrays(np.float64, (5, 3), elements=angles_deg), st.sampled_from(["xyz", "zyx", "yxz"]))
def test_euler_rotations_are_proper_rotations(degrees, axes):
    rotations = euler_rotations(np.radians(degrees), axes)
    identity = np.broadcast_to(np.eye(3), rotations.shape)
    np.testing.assert_allclose(rotations @ np.swapaxes(rotations, 1, 2), identity, atol=1e-12)
    np.testing.assert_allclose(np.linalg.det(rotations), 1.0, atol=1e-12)


def test_tiny_skeleton_known_positions(tiny):
    skeleton, motion = tiny
    assert motion.joint_names == ("root", "arm", "hand")
    for frame, (root, _, arm_end, hand_end) in enumerate(TINY_FRAMES):
        np.testing.assert_allclose(motion.positions[frame, 0], np.array(root[:3]) * SCALE)
        np.testing.assert_allclose(motion.positions[frame, 1], np.array(arm_end) * SCALE,
                                   atol=1e-12)
        np.testing.assert_allclose(motion.positions[frame, 2], np.array(hand_end) * SCALE,
                                   atol=1e-12)


def test_bone_lengths_constant_over_all_frames(subject02):
    skeleton = read_asf(subject02 / "02.asf")
    motion = read_amc(subject02 / "02_05.amc", skeleton)
    expected = np.array([bone.length for bone in skeleton.bones]) * skeleton.meters_per_unit
    lengths = np.linalg.norm(motion.positions[:, 1:] - motion.positions[:, motion.parents[1:]],
                             axis=2)
    np.testing.assert_allclose(lengths, np.broadcast_to(expected, lengths.shape), rtol=1e-6)


def test_root_position_is_amc_translation_times_scale(subject02):
    skeleton = read_asf(subject02 / "02.asf")
    channels = read_amc_channels(subject02 / "02_04.amc", skeleton)
    motion = read_amc(subject02 / "02_04.amc", skeleton)
    np.testing.assert_allclose(motion.positions[:, 0], channels.values["root"][:, :3] * SCALE,
                               rtol=1e-15)


def test_zero_pose_reproduces_rest_directions(cmu_dir):
    for subject in ("01", "02"):
        skeleton = read_asf(cmu_dir / "subjects" / subject / f"{subject}.asf")
        zeros = {name: np.zeros((1, count)) for name, count in skeleton.channel_counts().items()
                 if count or name == "root"}
        positions = forward_kinematics(skeleton, zeros)[0]
        np.testing.assert_allclose(positions, rest_positions(skeleton), atol=1e-12)
        for k, bone in enumerate(skeleton.bones):
            vector = positions[k + 1] - positions[skeleton.parents[k + 1]]
            np.testing.assert_allclose(vector, bone.direction * bone.length * SCALE, atol=1e-12)
    # and the ASF text itself: lfemur of subject 02 points along (0.34202, -0.939693, 0)
    skeleton = read_asf(cmu_dir / "subjects" / "02" / "02.asf")
    knee = rest_positions(skeleton)[skeleton.joint_names.index("lfemur")]
    hip = rest_positions(skeleton)[skeleton.joint_names.index("lhipjoint")]
    np.testing.assert_allclose((knee - hip) / (7.59371 * SCALE), [0.34202, -0.939693, 0],
                               atol=1e-6)


@pytest.fixture(scope="module")
def skeleton01(cmu_dir):
    return read_asf(cmu_dir / "subjects" / "01" / "01.asf")


@settings(max_examples=40)
@given(st.data())
def test_random_rotations_keep_bone_lengths(skeleton01, data):
    n_frames = data.draw(st.integers(1, 4))
    channels = {
        name: data.draw(arrays(np.float64, (n_frames, count), elements=angles_deg))
        for name, count in skeleton01.channel_counts().items() if count
    }
    channels["root"][:, :3] = data.draw(arrays(np.float64, (n_frames, 3),
                                               elements=st.floats(-1e4, 1e4)))
    positions = forward_kinematics(skeleton01, channels)
    lengths = np.linalg.norm(positions[:, 1:] - positions[:, skeleton01.parents[1:]], axis=2)
    expected = np.array([bone.length for bone in skeleton01.bones]) * SCALE
    np.testing.assert_allclose(lengths, np.broadcast_to(expected, lengths.shape), rtol=1e-9)
    np.testing.assert_allclose(positions[:, 0], channels["root"][:, :3] * SCALE)
