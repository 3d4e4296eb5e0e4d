"""Motion-capture ingest: CMU ASF/AMC and BVH -> 3-D joint positions -> 30 geometric features.

Typical use::

    from wtsj_core.mocap import iter_library, load_features
    for seq_id, path in iter_library("data/sample"):
        features = load_features(path)        # (n_frames, 30) float32 in [0, 1]
"""
from .amc import CMU_FRAME_RATE, read_amc
from .asf import read_asf
from .body import BODY_POINTS, body_unit
from .bvh import read_bvh
from .errors import MocapParseError
from .features import FEATURE_DIM, FEATURE_NAMES, FEATURES, Feature, geometric_features, raw_features
from .library import find_skeleton, iter_library, load_features, load_motion
from .motion import Motion
from .skeleton import Bone, Root, Skeleton, Units

__all__ = [
    "BODY_POINTS", "Bone", "CMU_FRAME_RATE", "FEATURES", "FEATURE_DIM", "FEATURE_NAMES", "Feature",
    "MocapParseError", "Motion", "Root", "Skeleton", "Units", "body_unit", "find_skeleton",
    "geometric_features", "iter_library", "load_features", "load_motion", "raw_features",
    "read_amc", "read_asf", "read_bvh",
]
