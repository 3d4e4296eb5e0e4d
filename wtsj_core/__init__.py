"""Warping time series join of motion capture data: the exact l-epsilon-join core.

Public API: :func:`join_matrix`, :func:`l_eps_join`, :class:`Connection`, plus the building blocks
:func:`matching_matrix`, :func:`candidate_regions`, :func:`maximal_connections`, block
summaries (:func:`summarize`) and :func:`join_sequences` (connections plus :class:`JoinStats`), its unchecked engine
:func:`join_trusted`, :func:`score_and_time_scale` and :func:`resample_frames`; from connections
to transitions: :func:`connection_families`, :func:`family_representatives`, :func:`pair_transitions`,
:func:`best_path` and :func:`best_cut`.
"""
from .numba_cache import use_project_cache

use_project_cache()  # before any kernel: cached kernels are checked against the whole project's source

from .connection import Connection, score_and_time_scale
from .filtering import candidate_regions
from .join import join_matrix, join_sequences, join_trusted, l_eps_join
from .matching import matching_matrix
from .maximal import maximal_connections
from .resample import resample_frames
from .stats import JoinStats
from .summary import Summary, summarize
from .transitions import (FAMILY_TOLERANCE_SECONDS, best_cut, best_path, connection_families, family_representatives,
                          family_tolerance, pair_transitions)

__all__ = [
    "Connection",
    "best_cut",
    "best_path",
    "connection_families", "FAMILY_TOLERANCE_SECONDS", "family_tolerance",
    "family_representatives",
    "pair_transitions",
    "candidate_regions",
    "JoinStats",
    "Summary",
    "join_matrix",
    "join_sequences",
    "join_trusted",
    "l_eps_join",
    "matching_matrix",
    "maximal_connections",
    "resample_frames",
    "score_and_time_scale",
    "summarize",
]
