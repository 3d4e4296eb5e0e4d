"""Splicing real recordings: quaternions, channel files written back, alignment, seam, refusals.

The cuts come from the core (the longest maximal connection of a real pair, its best path and
cut). Written files are read back with the project's readers and, for BVH, with bvhio.
"""
from __future__ import annotations

import itertools
from pathlib import Path

import numpy as np
import pytest
from hypothesis import given, settings
from hypothesis import strategies as st

from wtsj_core import best_cut, best_path, l_eps_join
from wtsj_core.mocap import (SpliceError, load_features, read_amc, read_asf, read_bvh, read_channel_motion,
                             resample_motion, splice)
from wtsj_core.mocap.body import body_point_indices
from wtsj_core.mocap.channel_resample import resample_channels
from wtsj_core.mocap.quaternions import euler_angles, matrices_from_quaternions, quaternions_from_matrices, slerp
from wtsj_core.mocap.rotations import euler_rotations
from wtsj_core.mocap.splice import fade_blend_frames, joint_speed, smoothstep_weights

from .bvh_edit import every_kth_frame, z_up_scaled
from .conftest import SHARED
from .mocap_helpers import SAMPLE, bvhio_world_positions, check_against_bvhio
from .naive import naive_quaternion, naive_slerp_matrix

BVH = SHARED / "data" / "bvh"
BANDAI = BVH / "bandai1"
SAMPLE_02 = SAMPLE / "subjects" / "02"
# Real pairs that connect: (A, B, l at the files' own rate).
PAIRS = {
    "bandai-bvh-30fps": (BANDAI / "dataset-1_walk_sad_001.bvh", BANDAI / "dataset-1_walk_sad_002.bvh", 15),
    "xia-bvh-120fps": (BVH / "xia" / "sexy_01_000.bvh", BVH / "xia" / "sexy_01_001.bvh", 60),
    "cmu-amc-120fps": (SAMPLE_02 / "02_01.amc", SAMPLE_02 / "02_02.amc", 60),
}
AXES = ["".join(p) for p in itertools.permutations("xyz")]


# -- rotations ----------------------------------------------------------------------------------
angles = st.tuples(st.floats(-np.pi, np.pi), st.floats(-np.pi / 2, np.pi / 2), st.floats(-np.pi, np.pi))


@settings(max_examples=200, deadline=None)
@given(st.sampled_from(AXES), angles, st.booleans())
def test_euler_angles_rebuild_every_rotation_including_gimbal_lock(axes, a, locked):
    a = np.array([a])
    if locked:
        a[0, 1] = np.copysign(np.pi / 2, a[0, 1])
    R = euler_rotations(a, axes)
    back = euler_angles(R, axes)
    np.testing.assert_allclose(euler_rotations(back, axes), R, atol=1e-9)
    assert np.abs(back[:, 1]).max() <= np.pi / 2 + 1e-12


@settings(max_examples=200, deadline=None)
@given(st.sampled_from(AXES), angles)
def test_quaternions_equal_the_eigenvector_method(axes, a):
    R = euler_rotations(np.array([a]), axes)[0]
    q = quaternions_from_matrices(R)
    expected = naive_quaternion(R)
    if abs(q[0]) < 1e-9:  # w = 0: q and -q are both canonical
        expected = expected if np.dot(q, expected) >= 0 else -expected
    np.testing.assert_allclose(q, expected, atol=1e-9)
    np.testing.assert_allclose(matrices_from_quaternions(q), R, atol=1e-12)


@settings(max_examples=200, deadline=None)
@given(st.sampled_from(AXES), angles, angles, st.floats(0, 1))
def test_slerp_equals_the_axis_angle_reference(axes, a0, a1, t):
    R0, R1 = euler_rotations(np.array([a0, a1]), axes)
    relative = np.arccos(np.clip((np.trace(R0.T @ R1) - 1) / 2, -1, 1))
    if relative > np.deg2rad(175):  # the reference's axis is ill-defined near half a turn
        return
    q = slerp(quaternions_from_matrices(R0), quaternions_from_matrices(R1), t)
    np.testing.assert_allclose(matrices_from_quaternions(q), naive_slerp_matrix(R0, R1, t), atol=1e-9)


def test_smoothstep_weights_fall_from_one_to_zero():
    w = smoothstep_weights(9)
    assert len(w) == 9 and (np.diff(w) < 0).all() and 0 < w[-1] < w[0] < 1
    np.testing.assert_allclose(w + w[::-1], 1.0)  # symmetric about the middle
    assert len(smoothstep_weights(0)) == 0


# -- channel files written back -----------------------------------------------------------------
@pytest.mark.parametrize("path", [BANDAI / "dataset-1_walk_sad_001.bvh", BVH / "xia" / "neutral_01_000.bvh",
                                  BVH / "cmu-cgspeed" / "131_03.bvh"], ids=lambda p: p.parent.name)
def test_bvh_channels_written_back_give_the_same_motion_to_bvhio_too(path, tmp_path):
    motion = read_channel_motion(path)
    written = tmp_path / "copy.bvh"
    motion.write(written)
    original, copy = read_bvh(path), read_bvh(written)
    assert copy.n_frames == original.n_frames and copy.joint_names == original.joint_names
    assert copy.frame_rate == pytest.approx(original.frame_rate, rel=1e-7)
    extent = float(np.abs(original.positions).max())
    np.testing.assert_allclose(copy.positions, original.positions, rtol=0, atol=1e-5 * extent)
    check_against_bvhio(written)


def test_amc_channels_written_back_give_the_same_motion(tmp_path):
    skeleton = read_asf(SAMPLE_02 / "02.asf")
    motion = read_channel_motion(SAMPLE_02 / "02_01.amc")
    written = tmp_path / "copy.amc"
    motion.write(written)
    np.testing.assert_allclose(read_amc(written, skeleton).positions,
                               read_amc(SAMPLE_02 / "02_01.amc", skeleton).positions, rtol=0, atol=1e-6)
    assert written.read_text().splitlines()[2:4] == [":FULLY-SPECIFIED", ":DEGREES"]


# -- splicing real pairs ------------------------------------------------------------------------
def core_cut(a: Path, b: Path, l: int) -> tuple[int, int]:
    """The best cut of the longest maximal connection of two files, by the core."""
    P, Q = load_features(a), load_features(b)
    connections = l_eps_join(P, Q, 0.25, l)
    assert connections, f"{a.name} x {b.name} should connect at l {l}"
    c = max(connections, key=lambda c: (c.score, -c.p_start))
    path, _ = best_path(P, Q, (c.p_start, c.p_end, c.q_start, c.q_end), 0.25)
    return best_cut(P, Q, path)


def branch(parents: np.ndarray, top: int) -> list[int]:
    """``top`` and every joint below it."""
    inside = [top]
    for j in range(len(parents)):
        if parents[j] in inside:
            inside.append(j)
    return inside


def rigid_fit(X: np.ndarray, Y: np.ndarray) -> tuple[np.ndarray, np.ndarray, float]:
    """Kabsch: the rotation R and shift t with Y ~ X R^T + t, and the largest residual."""
    cx, cy = X.mean(axis=0), Y.mean(axis=0)
    U, _, Vt = np.linalg.svd((X - cx).T @ (Y - cy))
    d = np.sign(np.linalg.det(Vt.T @ U.T))
    R = Vt.T @ np.diag([1, 1, d]) @ U.T
    t = cy - cx @ R.T
    return R, t, float(np.linalg.norm(X @ R.T + t - Y, axis=1).max())


def joint_speeds(positions: np.ndarray) -> np.ndarray:
    """Per-frame displacement of every joint, flattened."""
    return np.linalg.norm(np.diff(positions, axis=0), axis=2).ravel()


def spliced(a: Path, b: Path, cut, blend: int, up: int = 1):
    A, B = read_channel_motion(a), read_channel_motion(b)
    anchors = body_point_indices(A.positions())
    return A, B, splice(A, B, int(cut[0]), int(cut[1]), anchors=anchors, up=up, blend_frames=blend), anchors


@pytest.fixture(scope="module")
def cuts():
    return {name: core_cut(a, b, l) for name, (a, b, l) in PAIRS.items()}


@pytest.mark.parametrize("name", sorted(PAIRS))
def test_a_splice_plays_a_then_b_moved_rigidly_onto_a(name, cuts):
    a, b, _ = PAIRS[name]
    (p, q), blend = cuts[name], 8
    A, B, out, anchors = spliced(a, b, (p, q), blend)
    assert out.n_frames == p + 1 + (B.n_frames - q - 1)
    np.testing.assert_array_equal(out.values[: p + 1], A.values[: p + 1])
    pos, pos_b = out.positions(), A.with_values(B.values).positions()  # B played on A's skeleton
    joints = branch(pos.parents, anchors["root"])
    after = np.arange(p + 1 + blend, out.n_frames)  # past the blend: B itself, moved
    source = after - p + q
    R, t, residual = rigid_fit(pos_b.positions[source][:, joints].reshape(-1, 3),
                               pos.positions[after][:, joints].reshape(-1, 3))
    extent = float(np.ptp(pos_b.positions[:, joints], axis=(0, 1)).max())
    assert residual <= 1e-5 * extent
    np.testing.assert_allclose(R[1], [0, 1, 0], atol=1e-7)  # a turn about the up axis only
    # The move puts B's pelvis at its cut onto A's on the floor, and turns B's hips to A's heading.
    moved = pos_b.positions[q] @ R.T + t
    here = pos.positions[p]
    np.testing.assert_allclose(moved[anchors["root"]][[0, 2]], here[anchors["root"]][[0, 2]], atol=1e-6 * extent)
    lateral = lambda x: (x[anchors["lhip"]] - x[anchors["rhip"]])[[0, 2]]  # noqa: E731
    cos = np.dot(lateral(moved), lateral(here)) / np.linalg.norm(lateral(moved)) / np.linalg.norm(lateral(here))
    assert cos == pytest.approx(1.0, abs=1e-9)


@pytest.mark.parametrize("name", sorted(PAIRS))
def test_the_seam_is_as_smooth_as_the_recordings(name, cuts, tmp_path):
    a, b, _ = PAIRS[name]
    (p, q), blend = cuts[name], 8
    A, B, out, _ = spliced(a, b, (p, q), blend)
    written = tmp_path / f"spliced{A.rig.suffix}"
    out.write(written)
    if A.rig.suffix == ".bvh":
        ours = read_bvh(written)
        positions = ours.positions
        frames = sorted({0, p, p + 1, p + blend, out.n_frames - 1})  # bvhio agrees across the seam
        for joint, expected in bvhio_world_positions(written, frames).items():
            np.testing.assert_allclose(ours.positions[frames, ours.joint_index(joint)], expected, rtol=0,
                                       atol=1e-5 * max(1.0, float(np.abs(ours.positions).max())))
    else:
        positions = read_amc(written, read_asf(SAMPLE_02 / "02.asf")).positions
    assert len(positions) == p + 1 + B.n_frames - q - 1
    p99 = np.percentile(np.concatenate([joint_speeds(A.positions().positions), joint_speeds(B.positions().positions)]), 99)
    jumps = np.linalg.norm(np.diff(positions, axis=0), axis=2).max(axis=1)
    seam = jumps[p : p + blend + 2]  # the step over the seam and through the blend
    assert seam.max() <= 2 * p99, f"largest joint jump {seam.max():.4g} against 2 x p99 speed {2 * p99:.4g}"


def test_blending_smooths_a_hard_cut(cuts):
    a, b, _ = PAIRS["bandai-bvh-30fps"]
    p, q = cuts["bandai-bvh-30fps"]
    jump = {}
    for blend in (0, 8):
        _, _, out, _ = spliced(a, b, (p, q), blend)
        jump[blend] = np.linalg.norm(np.diff(out.positions().positions[p : p + 2], axis=0), axis=2).max()
    assert jump[8] < jump[0]


def test_a_z_up_pair_splices_into_the_same_motion_turned(cuts, tmp_path):
    a, b, _ = PAIRS["bandai-bvh-30fps"]
    p, q = cuts["bandai-bvh-30fps"]
    za, zb = z_up_scaled(a, tmp_path / "a.bvh", 0.01), z_up_scaled(b, tmp_path / "b.bvh", 0.01)
    _, _, y_up, _ = spliced(a, b, (p, q), 8, up=1)
    _, _, z_up, _ = spliced(za, zb, (p, q), 8, up=2)
    expected = y_up.positions().positions[..., [0, 2, 1]] * np.array([1.0, -1.0, 1.0]) * 0.01  # (x, -z, y)
    got = z_up.positions().positions
    np.testing.assert_allclose(got, expected, rtol=0, atol=1e-6 * float(np.abs(expected).max()))


@pytest.fixture(scope="module")
def xia_pair():
    a, b, _ = PAIRS["xia-bvh-120fps"]
    return read_channel_motion(a), read_channel_motion(b)


@settings(max_examples=12, deadline=None)
@given(i=st.integers(0, 10_000), j=st.integers(0, 10_000), blend=st.integers(0, 40))
def test_any_cut_keeps_a_before_it_and_the_frame_count(xia_pair, i, j, blend):
    A, B = xia_pair
    p, q = i % A.n_frames, j % B.n_frames
    out = splice(A, B, p, q, anchors=body_point_indices(A.positions()), up=1, blend_frames=blend)
    assert out.n_frames == p + B.n_frames - q
    np.testing.assert_array_equal(out.values[: p + 1], A.values[: p + 1])
    assert np.isfinite(out.values).all()


# -- refusals -----------------------------------------------------------------------------------
def _refusal(a, b, **kwargs) -> str:
    A, B = read_channel_motion(a), read_channel_motion(b)
    options = {"anchors": body_point_indices(A.positions()), "up": 1, "blend_frames": 4} | kwargs
    cut = options.pop("cut", (0, 0))
    with pytest.raises(SpliceError) as error:
        splice(A, B, *cut, **options)
    message = str(error.value)
    assert "\n" not in message
    return message


def test_recordings_of_different_rigs_or_rates_are_refused(tmp_path):
    bandai = BANDAI / "dataset-1_walk_sad_001.bvh"
    assert "A is BVH and B is ASF/AMC" in _refusal(bandai, SAMPLE_02 / "02_01.amc")
    assert "different rigs" in _refusal(bandai, BVH / "xia" / "sexy_01_000.bvh")
    slow = every_kth_frame(BANDAI / "dataset-1_walk_sad_002.bvh", tmp_path / "slow.bvh", 2)
    assert "frames per second" in _refusal(bandai, slow)


def test_a_feature_file_has_no_channels_to_splice(tmp_path):
    features = tmp_path / "take.npy"
    np.save(features, np.zeros((10, 30), dtype=np.float32))
    with pytest.raises(ValueError, match="not a motion file"):
        read_channel_motion(features)


def test_bad_cuts_and_blends_are_refused():
    bandai = BANDAI / "dataset-1_walk_sad_001.bvh"
    other = BANDAI / "dataset-1_walk_sad_002.bvh"
    assert "outside the recordings" in _refusal(bandai, other, cut=(10_000, 0))
    assert "outside the recordings" in _refusal(bandai, other, cut=(0, -1))
    assert "blend frames" in _refusal(bandai, other, blend_frames=-1)


def test_a_still_ground_root_stays_put_and_a_moving_one_carries_the_move(cuts):
    # walk_sad: joint_Root stays at the origin in both takes, so it stays there in the splice.
    a, b, _ = PAIRS["bandai-bvh-30fps"]
    _, _, out, _ = spliced(a, b, cuts["bandai-bvh-30fps"], 8)
    motion = out.positions()
    root = motion.joint_index("joint_Root")
    assert np.abs(motion.positions[:, root]).max() == 0.0
    # walk_normal_002 has root motion baked into joint_Root: it carries the move, every joint follows.
    a, b = BANDAI / "dataset-1_walk_masculinity_002.bvh", BANDAI / "dataset-1_walk_normal_002.bvh"
    A, B = read_channel_motion(a), read_channel_motion(b)
    on_a = A.with_values(B.values).positions()  # the output plays B's values on A's skeleton
    root = on_a.joint_index("joint_Root")
    assert np.ptp(on_a.positions[:, root], axis=0).max() > 1.0
    p, q = core_cut(a, b, 15)
    _, _, out, _ = spliced(a, b, (p, q), 8)
    after = np.arange(p + 1 + 8, out.n_frames)
    if len(after) >= 2:
        X = on_a.positions[after - p + q].reshape(-1, 3)
        _, _, residual = rigid_fit(X, out.positions().positions[after].reshape(-1, 3))
        assert residual <= 1e-5 * float(np.ptp(X, axis=0).max())
    assert out.n_frames == p + B.n_frames - q


def test_a_large_offset_at_the_cut_lengthens_the_blend_until_the_seam_is_smooth():
    # A real pair whose poses differ a lot at the best cut (a "feminine" bow into a "proud" one).
    a, b = BANDAI / "dataset-1_bow_feminine_001.bvh", BANDAI / "dataset-1_bow_proud_001.bvh"
    p, q = core_cut(a, b, 15)
    A, B = read_channel_motion(a), read_channel_motion(b)
    anchors = body_point_indices(A.positions())
    speed = joint_speed(A.positions().positions, B.positions().positions)
    assert speed == pytest.approx(np.percentile(np.concatenate(
        [joint_speeds(A.positions().positions), joint_speeds(B.positions().positions)]), 99))
    longer = fade_blend_frames(A, B, p, q, anchors=anchors, up=1, blend_frames=8, max_speed=speed)
    assert longer > 8
    assert fade_blend_frames(A, B, p, q, anchors=anchors, up=1, blend_frames=8, max_speed=0.0) == 8
    assert fade_blend_frames(A, B, p, q, anchors=anchors, up=1, blend_frames=longer + 5, max_speed=speed) == longer + 5
    ratio = {}
    for blend in (8, longer):
        out = splice(A, B, p, q, anchors=anchors, up=1, blend_frames=blend)
        jumps = np.linalg.norm(np.diff(out.positions().positions, axis=0), axis=2).max(axis=1)
        ratio[blend] = jumps[p : p + blend + 2].max() / speed
    assert ratio[8] > 2 >= ratio[longer]


@pytest.mark.parametrize("path", [BVH / "xia" / "sexy_01_000.bvh", SAMPLE_02 / "02_01.amc",
                                  BANDAI / "dataset-1_walk_sad_001.bvh"], ids=lambda p: p.suffix + p.parent.name)
@pytest.mark.parametrize("rate", [24.0, 45.0, 60.0, 100.0])
def test_resampled_channels_move_as_the_resampled_positions(path, rate):
    motion = read_channel_motion(path)
    resampled = resample_channels(motion, rate)
    expected = resample_motion(motion.positions(), rate).positions  # positions interpolated linearly
    got = resampled.positions().positions
    assert resampled.frame_rate == rate and got.shape == expected.shape
    extent = float(np.abs(expected).max())
    # Where an output frame falls on a source frame the values are the source's, exactly.
    at = np.arange(len(got)) * motion.frame_rate / rate
    on_frame = np.abs(at - np.rint(at)) < 1e-9
    np.testing.assert_array_equal(resampled.values[on_frame], motion.values[np.rint(at[on_frame]).astype(int)])
    # In between, slerped rotations move joints along arcs: within 0.1 % of the extent of the chords.
    np.testing.assert_allclose(got, expected, rtol=0, atol=1e-3 * extent)
    assert resample_channels(motion, motion.frame_rate) is motion
