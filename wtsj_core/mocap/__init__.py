"""Motion-capture ingest: CMU ASF/AMC and BVH of common rigs -> joint positions -> 30 features.

Typical use::

    from wtsj_core.mocap import iter_library, load_features
    for seq_id, path in iter_library("data/sample"):
        features = load_features(path, frame_rate=120)   # (n_frames, 30) float32 in [0, 1]
"""
from .amc import CMU_FRAME_RATE, read_amc
from .asf import read_asf
from .body import body_unit
from .bvh import read_bvh, read_bvh_joint_names
from .errors import MocapParseError
from .features import FEATURE_DIM, FEATURE_NAMES, FEATURES, Feature, geometric_features, raw_features
from .frame_rate import check_frame_rate, resample_motion, resampled_frame_count, source_frames
from .channels import ChannelMotion, JointChannels
from .library import (MOTION_SUFFIXES, Recording, find_skeleton, id_matches, iter_library, load_features, load_recording,
                      read_channel_motion, read_motion, sequence_ids)
from .motion import Motion
from .orientation import UP_AXES, detect_up_axis
from .rigs import BODY_POINTS, RIGS, RigError, normalize_joint_name, resolve_body_points
from .skeleton import Bone, Root, Skeleton, Units
from .splice import SpliceError, check_same_rig, splice

__all__ = [
    "BODY_POINTS", "Bone", "CMU_FRAME_RATE", "ChannelMotion", "JointChannels", "SpliceError", "check_same_rig",
    "id_matches", "MOTION_SUFFIXES",
    "read_channel_motion", "splice", "FEATURES", "FEATURE_DIM", "FEATURE_NAMES", "Feature",
    "MocapParseError", "Motion", "RIGS", "Recording", "RigError", "Root", "Skeleton", "UP_AXES", "Units", "body_unit",
    "check_frame_rate", "detect_up_axis", "find_skeleton", "geometric_features", "iter_library",
    "load_features", "load_recording", "normalize_joint_name", "raw_features", "read_amc", "read_asf", "read_bvh", "read_bvh_joint_names",
    "read_motion", "resample_motion", "resampled_frame_count", "resolve_body_points", "sequence_ids",
    "source_frames",
]
