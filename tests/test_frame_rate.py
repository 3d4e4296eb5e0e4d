"""Resampling motions to the library frame rate, and mapping frames back to the source file."""
from __future__ import annotations

import numpy as np
import pytest
from hypothesis import given
from hypothesis import strategies as st

from wtsj_core.mocap import Motion, check_frame_rate, resample_motion, resampled_frame_count, source_frames
from wtsj_core.mocap.frame_rate import same_rate

RATES = st.sampled_from([24.0, 25.0, 29.97, 30.0, 50.0, 60.0, 100.0, 120.0, 240.0])


def _motion(n_frames: int, rate: float, seed: int = 0) -> Motion:
    rng = np.random.default_rng(seed)
    positions = np.cumsum(rng.normal(0, 0.01, (n_frames, 4, 3)), axis=0)
    return Motion(positions=positions, joint_names=("a", "b", "c", "d"), parents=np.array([-1, 0, 1, 2]),
                  frame_rate=rate, rest_positions=np.zeros((4, 3)), source="m.bvh",
                  frame_lines=np.arange(10, 10 + n_frames))


@given(n=st.integers(1, 400), source=RATES, target=RATES)
def test_resampling_equals_interpolating_each_coordinate_in_time(n, source, target):
    motion = _motion(n, source)
    out = resample_motion(motion, target)
    times = np.arange(out.n_frames) / target
    assert out.n_frames == resampled_frame_count(n, source, target)
    if out is motion:  # the same rate
        assert same_rate(source, target)
        return
    # Within the recorded span (to a thousandth of a frame, inclusive: 30 -> 29.97 fps lands on it
    # exactly, so allow float rounding), and no frame short of its end.
    assert times[-1] <= (n - 1) / source + 1e-3 / target + 1e-12
    assert (n - 1) / source - times[-1] < 1 / target + 1e-9
    recorded = np.arange(n) / source
    flat = motion.positions.reshape(n, -1)
    expected = np.stack([np.interp(times, recorded, flat[:, k]) for k in range(flat.shape[1])], axis=1)
    np.testing.assert_allclose(out.positions.reshape(out.n_frames, -1), expected, rtol=0, atol=1e-12)
    assert out.frame_rate == target and out.frame_lines.shape == (out.n_frames,)


def test_same_rate_or_none_returns_the_motion_itself():
    motion = _motion(50, 120.0)
    assert resample_motion(motion, None) is motion and resample_motion(motion, 120.0) is motion
    # A BVH frame time rounded to 6 digits is still the same rate.
    rounded = _motion(50, 1 / 0.008333)
    assert resample_motion(rounded, 120.0) is rounded and resampled_frame_count(50, 1 / 0.008333, 120.0) == 50


def test_a_rounded_30_fps_frame_time_keeps_every_frame():
    # "Frame Time: 0.0333333" is 30.000003 fps: 128 frames are 127 / 30 s, 509 frames at 120 fps.
    assert resampled_frame_count(128, 1 / 0.0333333, 120.0) == 509


@given(n=st.integers(1, 400), source=RATES, target=RATES)
def test_source_frames_map_library_frames_to_the_nearest_file_frame(n, source, target):
    library = np.arange(resampled_frame_count(n, source, target))
    mapped = source_frames(library, source, target, n)
    assert mapped.min() >= 0 and mapped.max() <= n - 1
    # Nearest by time: no other source frame is closer to the library frame's time.
    gap = np.abs(mapped / source - library / target)
    assert (gap <= 0.5 / source + 1e-9).all()
    # Library frames that fall exactly on a source frame map to it.
    if target >= source and float(target / source).is_integer():
        step = int(target / source)
        assert np.array_equal(source_frames(np.arange(n) * step, source, target, n), np.arange(n))


def test_scalar_frames_give_an_int():
    assert source_frames(8, 30.0, 120.0) == 2 and isinstance(source_frames(8, 30.0, 120.0), int)


@pytest.mark.parametrize("bad", [0, -30, float("nan"), float("inf"), "120", True])
def test_bad_frame_rates_are_refused(bad):
    with pytest.raises(ValueError, match="frame rate must be a finite number > 0"):
        check_frame_rate(bad)
    with pytest.raises(ValueError):
        resample_motion(_motion(5, 30.0), bad)


# Frame times as BVH files write them (6 decimals): 23.99981, 30.00030, 59.99880, 120.00480 fps.
ROUNDED_FRAME_TIMES = {24: 0.041667, 30: 0.033333, 60: 0.016667, 120: 0.008333}


@pytest.mark.parametrize("fps", sorted(ROUNDED_FRAME_TIMES))
@pytest.mark.parametrize("library_rate", ["own", 120.0])
def test_source_frames_do_not_drift_at_rounded_frame_times(fps, library_rate):
    """Over 100,000 library frames, each maps to within half a frame of the source position it was made from."""
    source_rate = 1 / ROUNDED_FRAME_TIMES[fps]
    library_rate = float(fps) if library_rate == "own" else library_rate
    n_source = int(np.ceil(100_000 * fps / library_rate)) + 1
    # Independent reference: a motion whose coordinates are its own frame numbers. Resampling
    # interpolates them linearly, so each library frame holds the source position it came from.
    index = np.repeat(np.arange(n_source, dtype=np.float64), 3).reshape(n_source, 1, 3)
    motion = Motion(positions=index, joint_names=("a",), parents=np.array([-1]), frame_rate=source_rate,
                    rest_positions=np.zeros((1, 3)), source="m.bvh")
    made_from = resample_motion(motion, library_rate).positions[:, 0, 0]
    assert len(made_from) >= 100_000
    mapped = source_frames(np.arange(len(made_from)), source_rate, library_rate, n_source)
    assert np.abs(mapped - made_from).max() <= 0.5
    if fps == library_rate:  # not resampled: library frame k is file frame k
        np.testing.assert_array_equal(mapped, np.arange(n_source))
