"""Warping time series join of motion capture data: the exact l-epsilon-join core.

Public API: :func:`join_matrix`, :func:`l_eps_join`, :class:`Connection`, plus the building blocks
:func:`matching_matrix`, :func:`candidate_regions` and :func:`maximal_connections`.
"""
from .connection import Connection
from .filtering import candidate_regions
from .join import join_matrix, l_eps_join
from .matching import matching_matrix
from .maximal import maximal_connections

__all__ = [
    "Connection",
    "candidate_regions",
    "join_matrix",
    "l_eps_join",
    "matching_matrix",
    "maximal_connections",
]
