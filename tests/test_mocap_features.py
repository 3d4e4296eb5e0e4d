"""The feature table, known answers per feature family, invariances, and real-data sanity."""
from __future__ import annotations

import dataclasses
import re

import numpy as np
import pytest
from hypothesis import given, settings
from hypothesis import strategies as st

from wtsj_core.mocap import (BODY_POINTS, FEATURE_NAMES, FEATURES, MocapParseError, Units,
                             geometric_features, raw_features, read_amc, read_asf)
from wtsj_core.mocap.rotations import axis_rotations

from .mocap_helpers import REPO, STANDING, pose_motion

INDEX = {name: k for k, name in enumerate(FEATURE_NAMES)}
LOW = np.array([feature.low for feature in FEATURES])
HIGH = np.array([feature.high for feature in FEATURES])

# Every raw measure of the STANDING pose (body unit 1), worked out by hand.
STANDING_RAW = {
    "hands_apart": 1.6, "feet_apart": 1.0, "knees_apart": 1.0,
    "lhand_head": np.hypot(0.8, 2.5), "rhand_head": np.hypot(0.8, 2.5),
    "lhand_root": np.hypot(0.8, 0.5), "rhand_root": np.hypot(0.8, 0.5),
    "lhand_lfoot": np.hypot(0.3, 1.5), "rhand_rfoot": np.hypot(0.3, 1.5), "head_feet": 4.0,
    "lelbow_bend": 0.0, "relbow_bend": 0.0, "lknee_bend": 0.0, "rknee_bend": 0.0,
    "lshoulder_raise": 0.0, "rshoulder_raise": 0.0, "lhip_flex": 0.0, "rhip_flex": 0.0,
    "trunk_tilt": 0.0,
    "lhand_front": 0.0, "rhand_front": 0.0, "lhand_high": -2.5, "rhand_high": -2.5,
    "lhand_out": 0.0, "rhand_out": 0.0, "lfoot_ahead": 0.0, "lfoot_higher": 0.0,
    "lfoot_left": 1.0, "shoulders_turn": 0.0, "pelvis_height": 2.0,
}


def normalized(name: str, raw: float) -> float:
    k = INDEX[name]
    return float(np.clip((raw - LOW[k]) / (HIGH[k] - LOW[k]), 0.0, 1.0))


def features_of(**pose) -> dict[str, float]:
    values = geometric_features(pose_motion(pose))[0]
    return dict(zip(FEATURE_NAMES, values.tolist()))


# -- the table -------------------------------------------------------------------------------------
def test_table_shape():
    assert len(FEATURES) == 30 and len(set(FEATURE_NAMES)) == 30
    assert FEATURE_NAMES == tuple(feature.name for feature in FEATURES)
    families = [feature.family for feature in FEATURES]
    assert (families.count("distance"), families.count("angle"), families.count("plane")) == (
        10, 9, 11)
    points = set(BODY_POINTS) | {"ankle_mid", "ankle_low", "above_root"}
    for feature in FEATURES:
        assert feature.low < feature.high
        assert len(feature.points) == {"distance": 2, "angle": 4, "plane": 2}[feature.family]
        assert set(feature.points) <= points
        assert (feature.normal in {"up", "forward", "left", "right"}) == (feature.family == "plane")


def test_docs_table_matches_code():
    text = (REPO / "docs" / "features.md").read_text(encoding="utf-8")
    rows = re.findall(r"^\| (\d+) \| `(\w+)` \| (\w+) \| .+? \| (-?[\d.]+) \| (-?[\d.]+) \|", text,
                      flags=re.MULTILINE)
    documented = [(int(k), name, family, float(low), float(high))
                  for k, name, family, low, high in rows]
    assert documented == [(k, f.name, f.family, f.low, f.high) for k, f in enumerate(FEATURES)]


# -- known answers ---------------------------------------------------------------------------------
def test_standing_pose_every_feature():
    motion = pose_motion({})
    raw = raw_features(motion)[0]
    np.testing.assert_allclose(raw, [STANDING_RAW[name] for name in FEATURE_NAMES], atol=1e-12)
    values = geometric_features(motion)[0]
    assert values.dtype == np.float32
    np.testing.assert_allclose(values, [normalized(n, STANDING_RAW[n]) for n in FEATURE_NAMES],
                               atol=1e-7)


def test_distance_family():
    touching = features_of(lwrist=STANDING["head"])
    assert touching["lhand_head"] == 0.0
    assert touching["hands_apart"] == pytest.approx(normalized("hands_apart", np.hypot(0.8, 2.5)))
    apart = features_of(lankle=(1.5, 0.0, 0.0), rankle=(-1.0, 0.0, 0.0))
    assert apart["feet_apart"] == pytest.approx(normalized("feet_apart", 2.5))
    assert apart["head_feet"] == pytest.approx(normalized("head_feet", np.hypot(0.25, 4.0)))


def test_angle_family():
    elbow = features_of(lwrist=(0.8, 2.5, 1.0))  # forearm forward: 90 degrees
    assert elbow["lelbow_bend"] == pytest.approx(0.5)
    assert elbow["relbow_bend"] == 0.0
    sideways = features_of(lelbow=(1.8, 3.5, 0.0), lwrist=(2.8, 3.5, 0.0))
    assert sideways["lshoulder_raise"] == pytest.approx(0.5)
    assert sideways["lhand_out"] == pytest.approx(normalized("lhand_out", 2.0))
    overhead = features_of(relbow=(-0.8, 4.5, 0.0), rwrist=(-0.8, 5.5, 0.0))
    assert overhead["rshoulder_raise"] == pytest.approx(1.0)
    assert overhead["rhand_high"] == pytest.approx(normalized("rhand_high", 1.5))
    sitting = features_of(lknee=(0.5, 2.0, 1.0), lankle=(0.5, 1.0, 1.0))
    assert sitting["lhip_flex"] == pytest.approx(0.5)
    assert sitting["lknee_bend"] == pytest.approx(0.5)
    leaning = features_of(neck=(0.0, 2.0 + 1.5 * np.cos(np.pi / 4), 1.5 * np.sin(np.pi / 4)))
    assert leaning["trunk_tilt"] == pytest.approx(0.25)


def test_plane_family():
    reach = features_of(lwrist=(0.8, 1.5, 1.2))
    assert reach["lhand_front"] == pytest.approx(normalized("lhand_front", 1.2))
    assert reach["rhand_front"] == pytest.approx(normalized("rhand_front", 0.0))
    step = features_of(lankle=(0.5, 0.5, 0.8))
    assert step["lfoot_ahead"] == pytest.approx(normalized("lfoot_ahead", 0.8))
    assert step["lfoot_higher"] == pytest.approx(normalized("lfoot_higher", 0.5))
    assert step["pelvis_height"] == pytest.approx(normalized("pelvis_height", 2.0))  # rankle lower
    crossed = features_of(lankle=(-0.7, 0.0, 0.0))  # 0.2 to the right of the right ankle
    assert crossed["lfoot_left"] == pytest.approx(normalized("lfoot_left", -0.2))
    twist = features_of(lshoulder=(0.8, 3.5, 0.3), rshoulder=(-0.8, 3.5, -0.3))
    assert twist["shoulders_turn"] == pytest.approx(normalized("shoulders_turn", 0.6))


def test_values_beyond_the_range_are_clipped():
    extreme = features_of(lwrist=(40.0, 1.5, 0.0), root=(0.0, -1.0, 0.0))
    assert extreme["hands_apart"] == 1.0 and extreme["lhand_out"] == 1.0
    assert extreme["pelvis_height"] == 0.0


def test_degenerate_pose_gives_finite_features():
    collapsed = {point: (0.0, 0.0, 0.0) for point in STANDING}
    values = geometric_features(pose_motion(collapsed))
    assert np.isfinite(values).all() and values.min() >= 0.0 and values.max() <= 1.0


def test_non_finite_feature_raises_with_the_frame_line():
    motion = dataclasses.replace(pose_motion({}, {"lwrist": (1e200, 1.5, 0.0)}),
                                 source="x.amc", frame_lines=np.array([4, 34]))
    with pytest.raises(MocapParseError) as info:
        geometric_features(motion)
    assert (info.value.line, info.value.path) == (34, "x.amc")
    assert "non-finite feature" in info.value.reason and "frame 1" in info.value.reason


# -- invariances ------------------------------------------------------------------------------------
@pytest.fixture(scope="module")
def walk(subject02):
    skeleton = read_asf(subject02 / "02.asf")
    return skeleton, read_amc(subject02 / "02_01.amc", skeleton)


@settings(max_examples=30)
@given(yaw=st.floats(-np.pi, np.pi), shift=st.tuples(*[st.floats(-50, 50)] * 3))
def test_invariant_to_facing_direction_and_position(walk, yaw, shift):
    _, motion = walk
    rotation = axis_rotations(np.array([yaw]), "y")[0]
    moved = dataclasses.replace(motion, positions=motion.positions @ rotation.T + np.array(shift))
    np.testing.assert_allclose(geometric_features(moved), geometric_features(motion), atol=2e-5)


def test_invariant_to_body_size(walk, subject02):
    skeleton, motion = walk
    bigger = dataclasses.replace(skeleton, units=Units(mass=1.0, length=0.3, angle="deg"))
    scaled = read_amc(subject02 / "02_01.amc", bigger)
    np.testing.assert_allclose(scaled.positions, motion.positions * 1.5, rtol=1e-12)
    np.testing.assert_allclose(geometric_features(scaled), geometric_features(motion), atol=1e-6)
    for scale in (0.01, 250.0):
        np.testing.assert_allclose(geometric_features(pose_motion({}, scale=scale)),
                                   geometric_features(pose_motion({})), atol=1e-6)


# -- real data ------------------------------------------------------------------------------------
def test_walk_features_are_smooth_and_show_the_gait(walk):
    _, motion = walk
    features = geometric_features(motion)
    assert features.shape == (343, 30) and features.dtype == np.float32
    assert np.isfinite(features).all() and features.min() >= 0.0 and features.max() <= 1.0
    means = [np.linalg.norm(np.diff(features[::s], axis=0), axis=1).mean() for s in (1, 5, 20)]
    assert means[0] < 0.05 and means[0] < means[1] < means[2]
    ahead = features[:, INDEX["lfoot_ahead"]] - 0.5  # left foot alternately in front and behind
    assert np.count_nonzero(np.diff(np.sign(ahead))) >= 4
