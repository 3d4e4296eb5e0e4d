"""The 30 geometric relational features (after Mueller, Roeder & Clausen, SIGGRAPH 2005).

Every feature is a row of ``FEATURES``: a raw pose measure from a few body points, mapped
linearly from the fixed range ``[low, high]`` to ``[0, 1]`` and clipped. Raw distances and plane
offsets are in body units (``body_unit``: mean rest length of the upper/lower arm and leg
segments), so the features do not depend on the subject's size or the file's length unit; angles
are in degrees. The ranges are constants (never per-sequence statistics); docs/features.md
explains them and the statistics they were checked against.

Families (``points`` are ``BODY_POINTS`` names or the derived points below):

- ``distance`` (a, b): ``|a - b|``.
- ``angle`` (a0, a1, b0, b1): angle between segments a0->a1 and b0->b1, 0..180 degrees.
- ``plane`` (p, o): signed offset of point p from the plane through o whose normal is the body
  direction ``normal``: ``up`` (world +Y; Z-up motions are turned first), ``forward`` (horizontal, perpendicular to the hip
  axis), ``left`` / ``right`` (horizontal hip axis).

Derived points: ``ankle_mid`` (midpoint of the ankles), ``ankle_low`` (the lower ankle in each
frame), ``above_root`` (root + world up, to measure angles against the vertical).
"""
from __future__ import annotations

from collections.abc import Mapping
from dataclasses import dataclass

import numpy as np

from .body import body_point_indices, body_unit
from .errors import MocapParseError
from .motion import Motion
from .orientation import to_y_up

UP = np.array([0.0, 1.0, 0.0])  # the features' frame: Z-up motions are turned into it first


@dataclass(frozen=True)
class Feature:
    """One feature: a raw measure of ``points`` mapped from ``[low, high]`` to ``[0, 1]``."""

    name: str
    family: str  # "distance", "angle" or "plane"
    points: tuple[str, ...]
    low: float  # body units (distance, plane) or degrees (angle)
    high: float
    meaning: str
    normal: str = ""  # plane features only


def _distance(name, a, b, low, high, meaning):
    return Feature(name, "distance", (a, b), low, high, meaning)


def _angle(name, a0, a1, b0, b1, low, high, meaning):
    return Feature(name, "angle", (a0, a1, b0, b1), low, high, meaning)


def _plane(name, point, origin, normal, low, high, meaning):
    return Feature(name, "plane", (point, origin), low, high, meaning, normal)


# The table. Column order of geometric_features() is row order.
FEATURES: tuple[Feature, ...] = (
    # -- 10 distances (body units) -------------------------------------------------------------
    _distance("hands_apart", "lwrist", "rwrist", 0.0, 4.0, "wrist to wrist"),
    _distance("feet_apart", "lankle", "rankle", 0.0, 3.0, "ankle to ankle"),
    _distance("knees_apart", "lknee", "rknee", 0.0, 2.5, "knee to knee"),
    _distance("lhand_head", "lwrist", "head", 0.0, 3.0, "left wrist to head"),
    _distance("rhand_head", "rwrist", "head", 0.0, 3.0, "right wrist to head"),
    _distance("lhand_root", "lwrist", "root", 0.0, 3.5, "left wrist to pelvis"),
    _distance("rhand_root", "rwrist", "root", 0.0, 3.5, "right wrist to pelvis"),
    _distance("lhand_lfoot", "lwrist", "lankle", 0.0, 6.0, "left wrist to left ankle"),
    _distance("rhand_rfoot", "rwrist", "rankle", 0.0, 6.0, "right wrist to right ankle"),
    _distance("head_feet", "head", "ankle_mid", 1.0, 4.5, "head to the ankles' midpoint"),
    # -- 9 angles (degrees) --------------------------------------------------------------------
    _angle("lelbow_bend", "lshoulder", "lelbow", "lelbow", "lwrist", 0.0, 180.0,
           "left upper arm vs. forearm (0 = straight)"),
    _angle("relbow_bend", "rshoulder", "relbow", "relbow", "rwrist", 0.0, 180.0,
           "right upper arm vs. forearm (0 = straight)"),
    _angle("lknee_bend", "lhip", "lknee", "lknee", "lankle", 0.0, 180.0,
           "left femur vs. tibia (0 = straight)"),
    _angle("rknee_bend", "rhip", "rknee", "rknee", "rankle", 0.0, 180.0,
           "right femur vs. tibia (0 = straight)"),
    _angle("lshoulder_raise", "neck", "root", "lshoulder", "lelbow", 0.0, 180.0,
           "left upper arm vs. trunk-down (0 = arm hanging, 180 = arm up)"),
    _angle("rshoulder_raise", "neck", "root", "rshoulder", "relbow", 0.0, 180.0,
           "right upper arm vs. trunk-down (0 = arm hanging, 180 = arm up)"),
    _angle("lhip_flex", "neck", "root", "lhip", "lknee", 0.0, 180.0,
           "left femur vs. trunk-down (0 = standing, 90 = sitting)"),
    _angle("rhip_flex", "neck", "root", "rhip", "rknee", 0.0, 180.0,
           "right femur vs. trunk-down (0 = standing, 90 = sitting)"),
    _angle("trunk_tilt", "root", "neck", "root", "above_root", 0.0, 180.0,
           "trunk vs. vertical (0 = upright, 90 = horizontal)"),
    # -- 11 planes (body units) ----------------------------------------------------------------
    _plane("lhand_front", "lwrist", "root", "forward", -2.0, 3.0,
           "left wrist in front of the body's frontal plane through the pelvis"),
    _plane("rhand_front", "rwrist", "root", "forward", -2.0, 3.0,
           "right wrist in front of the body's frontal plane through the pelvis"),
    _plane("lhand_high", "lwrist", "head", "up", -3.0, 2.0,
           "left wrist above the horizontal plane through the head"),
    _plane("rhand_high", "rwrist", "head", "up", -3.0, 2.0,
           "right wrist above the horizontal plane through the head"),
    _plane("lhand_out", "lwrist", "lshoulder", "left", -1.5, 2.0,
           "left wrist out to the left of the sagittal plane through the left shoulder"),
    _plane("rhand_out", "rwrist", "rshoulder", "right", -1.5, 2.0,
           "right wrist out to the right of the sagittal plane through the right shoulder"),
    _plane("lfoot_ahead", "lankle", "rankle", "forward", -2.5, 2.5,
           "left ankle in front of the frontal plane through the right ankle"),
    _plane("lfoot_higher", "lankle", "rankle", "up", -2.5, 2.5,
           "left ankle above the horizontal plane through the right ankle"),
    _plane("lfoot_left", "lankle", "rankle", "left", -1.5, 2.5,
           "left ankle to the left of the right ankle (negative: legs crossed)"),
    _plane("shoulders_turn", "lshoulder", "rshoulder", "forward", -1.25, 1.25,
           "left shoulder in front of the right one, against the hips (trunk twist)"),
    _plane("pelvis_height", "root", "ankle_low", "up", 0.0, 3.0,
           "pelvis above the horizontal plane through the lower ankle"),
)

FEATURE_NAMES: tuple[str, ...] = tuple(feature.name for feature in FEATURES)
FEATURE_DIM: int = len(FEATURE_NAMES)  # features per frame of every library sequence

# The body points the features read, and per family: its columns, the positions in _POINT_NAMES of
# each of its features' points (one list per point slot), and its features' plane normals.
_POINT_NAMES: tuple[str, ...] = tuple(dict.fromkeys(name for feature in FEATURES for name in feature.points))
_FAMILIES = tuple(
    (family, [k for k, f in enumerate(FEATURES) if f.family == family],
     [[_POINT_NAMES.index(f.points[slot]) for f in FEATURES if f.family == family]
      for slot in range(len(next(f for f in FEATURES if f.family == family).points))],
     [f.normal for f in FEATURES if f.family == family])
    for family in dict.fromkeys(feature.family for feature in FEATURES))


def _unit_vectors(vectors: np.ndarray) -> np.ndarray:
    norms = np.linalg.norm(vectors, axis=-1, keepdims=True)
    # A degenerate direction (e.g. hips exactly above each other) becomes 0, never NaN.
    return np.divide(vectors, norms, out=np.zeros_like(vectors), where=norms > 1e-12)


def _dots(u: np.ndarray, v: np.ndarray) -> np.ndarray:
    # Dot products over the last axis, by einsum (as the features were always summed).
    return np.einsum("...j,...j->...", u, v)


def _angles_deg(u: np.ndarray, v: np.ndarray) -> np.ndarray:
    # atan2 form: accurate near 0 and 180 degrees, and 0 (not NaN) for a zero-length segment.
    cross = np.linalg.norm(np.cross(u, v), axis=-1)
    return np.degrees(np.arctan2(cross, _dots(u, v)))


def _body_points(motion: Motion, indices: dict[str, int]) -> dict[str, np.ndarray]:
    points = {name: motion.positions[:, index] for name, index in indices.items()}
    lower_left = points["lankle"][:, 1:2] <= points["rankle"][:, 1:2]
    points["ankle_mid"] = 0.5 * (points["lankle"] + points["rankle"])
    points["ankle_low"] = np.where(lower_left, points["lankle"], points["rankle"])
    points["above_root"] = points["root"] + UP
    return points


def _body_directions(points: dict[str, np.ndarray]) -> dict[str, np.ndarray]:
    hip_axis = points["lhip"] - points["rhip"]
    left = _unit_vectors(hip_axis - np.outer(hip_axis @ UP, UP))  # horizontal part
    forward = np.cross(left, UP)  # CMU: +X left, +Y up -> +Z forward
    return {"up": np.broadcast_to(UP, left.shape), "left": left, "right": -left,
            "forward": forward}


def raw_features(motion: Motion, *, joint_map: Mapping[str, str] | None = None,
                 up: str = "auto") -> np.ndarray:
    """The 30 raw measures before normalization.

    Parameters
    ----------
    motion : Motion
        Joint positions of any known rig (:mod:`wtsj_core.mocap.rigs`).
    joint_map : mapping of str to str, optional
        Body point -> joint name, for rigs the tables do not know.
    up : {"auto", "y", "z"}, optional
        The motion's up axis; ``"auto"`` reads it from the rest pose, or the motion
        where that cannot tell (:func:`wtsj_core.mocap.detect_up_axis`).

    Returns
    -------
    ndarray, shape (n_frames, 30), float64
        Column ``k`` is ``FEATURES[k]`` in body units or degrees.

    Raises
    ------
    MocapParseError
        If the skeleton lacks a body point.
    """
    indices = body_point_indices(motion, joint_map)
    motion = to_y_up(motion, up, indices["root"], indices["head"])
    points = _body_points(motion, indices)
    directions = _body_directions(points)
    unit = body_unit(motion, indices)
    out = np.empty((motion.n_frames, len(FEATURES)))
    # Each family in one vectorised pass over all its features: every value is the same
    # expression of the same operands as feature by feature, so the bits are the same.
    stacked = np.stack([points[name] for name in _POINT_NAMES], axis=1)  # (n_frames, points, 3)
    for family, columns, slots, normals in _FAMILIES:
        p = [stacked[:, slot] for slot in slots]
        if family == "distance":
            out[:, columns] = np.linalg.norm(p[0] - p[1], axis=-1) / unit
        elif family == "angle":
            out[:, columns] = _angles_deg(p[1] - p[0], p[3] - p[2])
        else:
            normal = np.stack([directions[name] for name in normals], axis=1)  # each (n_frames, 3)
            out[:, columns] = _dots(p[0] - p[1], normal) / unit
    return out


def normalize_features(raw: np.ndarray) -> np.ndarray:
    """Map raw measures to ``[0, 1]`` with the fixed ranges of ``FEATURES``, clipping.

    Parameters
    ----------
    raw : ndarray, shape (n_frames, 30)
        Output of :func:`raw_features`.

    Returns
    -------
    ndarray, shape (n_frames, 30), float32
    """
    low = np.array([feature.low for feature in FEATURES])
    high = np.array([feature.high for feature in FEATURES])
    return np.clip((raw - low) / (high - low), 0.0, 1.0).astype(np.float32)


def geometric_features(motion: Motion, *, joint_map: Mapping[str, str] | None = None,
                       up: str = "auto") -> np.ndarray:
    """The 30 normalized geometric features of every frame.

    Parameters
    ----------
    motion : Motion
        Joint positions of any known rig (:func:`read_amc`, :func:`read_bvh`).
    joint_map : mapping of str to str, optional
        Body point -> joint name, for rigs the tables do not know.
    up : {"auto", "y", "z"}, optional
        The motion's up axis; ``"auto"`` reads it from the rest pose, or the motion
        where that cannot tell (:func:`wtsj_core.mocap.detect_up_axis`).

    Returns
    -------
    ndarray, shape (n_frames, 30), float32
        Every value in ``[0, 1]``; columns in ``FEATURE_NAMES`` order.

    Raises
    ------
    MocapParseError
        If a feature is not finite (degenerate or overflowing input), naming the frame's line;
        or if the skeleton lacks a body point.
    """
    with np.errstate(over="ignore", invalid="ignore"):  # reported below, with the frame's line
        raw = raw_features(motion, joint_map=joint_map, up=up)
    finite = np.isfinite(raw)
    if not finite.all():
        frame, column = (int(k) for k in np.argwhere(~finite)[0])
        raise MocapParseError(motion.source or "<motion>", motion.frame_line(frame),
                              f"non-finite feature {FEATURE_NAMES[column]!r} in frame {frame}")
    return normalize_features(raw)
