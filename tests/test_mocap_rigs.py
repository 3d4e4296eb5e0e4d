"""Real BVH libraries of several rigs: body points, forward kinematics, up axis, frame rate.

The files are the shared recordings (Bandai-Namco, cgspeed CMU, Xia); forward kinematics is
checked against bvhio, an independent BVH reader from PyPI.
"""
from __future__ import annotations

import tarfile
from pathlib import Path

import numpy as np
import pytest
from hypothesis import given
from hypothesis import strategies as st

from wtsj_core import l_eps_join
from wtsj_core.mocap import (BODY_POINTS, RIGS, MocapParseError, RigError, iter_library, load_features,
                             normalize_joint_name, read_bvh, read_motion, resolve_body_points)

from .bvh_edit import every_kth_frame, renamed_joints, z_up_scaled
from .conftest import SHARED
from .mocap_helpers import check_against_bvhio

BVH = SHARED / "data" / "bvh"
RIG_OF_FOLDER = {"bandai1": "unity-bandai", "cmu-cgspeed": "cmu-cgspeed", "xia": "motionbuilder"}


def _files(folder: str) -> list[Path]:
    files = sorted((BVH / folder).glob("*.bvh"))
    if not files:
        pytest.fail(f"no BVH files in {BVH / folder} (expected ../shared beside the repo)")
    return files


@pytest.fixture(scope="module")
def bandai2_file(tmp_path_factory) -> Path:
    """The first trial of the packed Bandai ds2 subset, extracted alone."""
    folder = tmp_path_factory.mktemp("bandai2")
    with tarfile.open(BVH / "bandai2.tar.xz", "r:xz") as archive:
        member = next(m for m in archive if m.name.endswith(".bvh"))
        archive.extract(member, folder, filter="data")
    return folder / member.name


@pytest.mark.parametrize("folder", sorted(RIG_OF_FOLDER))
def test_world_positions_agree_with_bvhio(folder):
    for path in _files(folder)[:2]:
        check_against_bvhio(path)


def test_bandai2_world_positions_agree_with_bvhio(bandai2_file):
    check_against_bvhio(bandai2_file)


def test_six_channel_joints_take_their_position_channels_as_the_bone():
    """Bandai joints carry 6 channels; the position channels hold the bone, not a second one."""
    path = _files("bandai1")[0]
    motion = read_bvh(path)
    hips, spine = motion.joint_index("Hips"), motion.joint_index("Spine")
    bone = np.linalg.norm(motion.positions[:, spine] - motion.positions[:, hips], axis=1)
    rest = np.linalg.norm(motion.rest_positions[spine] - motion.rest_positions[hips])
    np.testing.assert_allclose(bone, rest, rtol=1e-4)


@pytest.mark.parametrize("folder", sorted(RIG_OF_FOLDER))
def test_every_shared_file_ingests_with_its_rig(folder):
    for path in _files(folder):
        motion = read_motion(path)
        assert resolve_body_points(motion.joint_names)[0] == RIG_OF_FOLDER[folder], path.name
        features = load_features(path, frame_rate=120)
        assert features.dtype == np.float32 and features.shape[1] == 30
        assert np.isfinite(features).all() and features.min() >= 0.0 and features.max() <= 1.0


def _frames(paths) -> np.ndarray:
    return np.concatenate([load_features(path, frame_rate=120) for path in paths])


def _distance_sample(frames: np.ndarray, seed: int = 0, n: int = 20000) -> np.ndarray:
    rng = np.random.default_rng(seed)
    i, j = rng.integers(0, len(frames), n), rng.integers(0, len(frames), n)
    return np.linalg.norm(frames[i] - frames[j], axis=1)


def test_per_rig_distance_statistics_are_close_to_cmu(cmu_dir):
    cmu = _frames(path for _, path in iter_library(cmu_dir))
    cmu_median = np.median(_distance_sample(cmu))
    # The diverse sets: Bandai ds1 (17 contents x 15 styles) and the Xia style clips. The three
    # cgspeed trials are one subject walking and hopping with the hands near the hips, which
    # moves the hand features away from any library average; they are checked above by bvhio.
    for folder in ("bandai1", "xia"):
        frames = _frames(_files(folder))
        ratio = np.median(_distance_sample(frames)) / cmu_median
        # Same features, same body proportions: a rig that resolved a wrong point (a clavicle for
        # a shoulder, the floor for the pelvis) shifts whole features and these statistics.
        assert 0.7 <= ratio <= 1.3, (folder, ratio)
        assert np.abs(frames.mean(axis=0) - cmu.mean(axis=0)).max() <= 0.2, folder


@pytest.mark.parametrize("folder", sorted(RIG_OF_FOLDER))
def test_z_up_in_metres_gives_the_same_features(folder, tmp_path):
    source = _files(folder)[0]
    turned = z_up_scaled(source, tmp_path / source.name, scale=0.01)
    assert np.abs(read_bvh(turned).positions[..., 2]).max() > 0  # it really moved
    expected = load_features(source)
    np.testing.assert_allclose(load_features(turned), expected, rtol=0, atol=1e-5)
    np.testing.assert_array_equal(load_features(turned, up="z"), load_features(turned))
    assert not np.allclose(load_features(turned, up="y"), expected, atol=1e-2)


def test_bad_up_axis_is_a_clear_error():
    with pytest.raises(ValueError, match="up axis must be one of auto, y, z"):
        load_features(_files("xia")[0], up="x")


def test_a_30_fps_copy_ingested_at_120_connects_with_the_original(tmp_path):
    source = _files("cmu-cgspeed")[0]
    original = load_features(source, frame_rate=120)
    slow = every_kth_frame(source, tmp_path / "30fps.bvh", 4)
    assert read_motion(slow).frame_rate == pytest.approx(30.0, rel=1e-4)
    resampled = load_features(slow, frame_rate=120)
    assert abs(len(resampled) - len(original)) <= 4
    connections = l_eps_join(original, resampled, eps=0.25, l=60)
    longest = max(min(c.p_end - c.p_start, c.q_end - c.q_start) + 1 for c in connections)
    assert longest >= 0.9 * len(original)


def test_joint_map_resolves_a_rig_no_table_knows(tmp_path):
    source = _files("xia")[0]
    motion = read_motion(source)
    names = {name: f"bone{k:02d}" for k, name in enumerate(motion.joint_names) if not name.endswith("_End")}
    renamed = renamed_joints(source, tmp_path / "renamed.bvh", names)
    with pytest.raises(MocapParseError, match="no joint for body points") as info:
        load_features(renamed)
    assert "bone00" in info.value.reason
    joint_map = {point: names[RIGS["motionbuilder"][point]] for point in BODY_POINTS}
    np.testing.assert_array_equal(load_features(renamed, joint_map=joint_map), load_features(source))


def test_joint_map_of_unknown_points_is_refused():
    with pytest.raises(RigError, match="unknown body points elbow"):
        resolve_body_points(("Hips",), {"elbow": "Hips"})


# -- name resolution over every rig table ------------------------------------------------------
_PREFIXES = ("", "mixamorig:", "Character1_", "rig|", "Bip01 ")


def _mangled(name: str, prefix: str, upper: bool, separator: str) -> str:
    name = name.upper() if upper else name
    return prefix + name.replace("_", separator)


@given(rig=st.sampled_from(sorted(RIGS)), prefix=st.sampled_from(_PREFIXES), upper=st.booleans(),
       separator=st.sampled_from(["_", "-", " ", "."]), seed=st.integers(0, 2**32 - 1))
def test_each_rig_resolves_through_case_separators_prefixes_and_order(rig, prefix, upper, separator, seed):
    points = list(BODY_POINTS)
    extras = ["Spine", "Spine1", "LeftToeBase", "End"]
    names = [_mangled(RIGS[rig][point], prefix, upper, separator) for point in points] + extras
    order = np.random.default_rng(seed).permutation(len(names))
    shuffled = [names[k] for k in order]
    resolved_rig, indices = resolve_body_points(shuffled)
    assert {point: shuffled[index] for point, index in indices.items()} == dict(zip(points, names))
    # A name several rigs share resolves to the same joints whichever rig claims it first.
    assert resolved_rig == rig or all(
        normalize_joint_name(RIGS[resolved_rig][p]) == normalize_joint_name(RIGS[rig][p]) for p in points)


def test_conflicting_conventions_resolve_by_rig():
    """cgspeed's LeftShoulder is the shoulder; MotionBuilder's is the clavicle next to LeftArm."""
    cgspeed = read_motion(_files("cmu-cgspeed")[0])
    rig, indices = resolve_body_points(cgspeed.joint_names)
    assert rig == "cmu-cgspeed" and cgspeed.joint_names[indices["lshoulder"]] == "LeftShoulder"
    assert cgspeed.joint_names[indices["neck"]] == "lowerneck"
    xia = read_motion(_files("xia")[0])
    rig, indices = resolve_body_points(xia.joint_names)
    assert rig == "motionbuilder" and xia.joint_names[indices["lshoulder"]] == "LeftArm"
    bandai = read_motion(_files("bandai1")[0])
    rig, indices = resolve_body_points(bandai.joint_names)
    assert rig == "unity-bandai" and bandai.joint_names[indices["root"]] == "Hips"


def test_normalized_names():
    assert normalize_joint_name("mixamorig:LeftUpLeg") == "leftupleg"
    assert normalize_joint_name("CC_Base_L_Thigh") == "ccbaselthigh"
    assert normalize_joint_name("rig|Spine-01 ") == "spine01"


def test_the_rig_table_in_docs_is_the_code_table():
    from .conftest import REPO

    lines = (REPO / "docs" / "features.md").read_text(encoding="utf-8").splitlines()
    header = next(k for k, line in enumerate(lines) if line.startswith("| point | `cmu-asf`"))
    rigs = [cell.strip().strip("`") for cell in lines[header].strip("|").split("|")[1:]]
    assert rigs == list(RIGS)
    rows = {}
    for line in lines[header + 2:header + 2 + len(BODY_POINTS)]:
        cells = [cell.strip().strip("`") for cell in line.strip("|").split("|")]
        rows[cells[0]] = cells[1:]
    assert rows == {point: [RIGS[rig][point] for rig in rigs] for point in BODY_POINTS}


def test_a_kept_answer_is_a_fresh_copy_and_the_joint_map_is_part_of_its_key():
    names = list(RIGS["motionbuilder"][point] for point in BODY_POINTS) + ["Spine"]
    rig, first = resolve_body_points(names)
    first["root"] = 99
    assert resolve_body_points(names) == (rig, {point: k for k, point in enumerate(BODY_POINTS)})
    # The same names with a map that moves the root to the extra joint: another answer.
    moved = resolve_body_points(names, {"root": "Spine"})[1]
    assert moved["root"] == len(BODY_POINTS) and resolve_body_points(names)[1]["root"] == 0
    with pytest.raises(RigError, match="no joint for body points"):
        resolve_body_points(names[1:])
    with pytest.raises(RigError, match="no joint for body points"):
        resolve_body_points(names[1:])  # a failure is not kept as an answer
