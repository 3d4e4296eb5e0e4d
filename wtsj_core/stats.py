"""``JoinStats``: what one join did (sizes, pruning, distances computed, time per stage)."""
from __future__ import annotations

from dataclasses import asdict, dataclass, field


@dataclass
class JoinStats:
    """Work done by one l-epsilon-join.

    Attributes
    ----------
    m, n : int
        Sequence lengths.
    blocks_p, blocks_q : int
        Blocks per summary (0 for the pair-wise join).
    block_pairs_matched : int
        Block pairs whose references are within ``eps + delta_P + delta_Q``.
    block_regions : int
        Block regions surviving the block-level filter.
    distances_computed : int
        Frame-pair distances actually computed (``m * n`` for the pair-wise join).
    nodes : int
        Matching frame pairs inside the searched frame regions.
    regions : int
        Frame-level candidate regions refined.
    connections : int
        Maximal l-connections found.
    seconds : dict
        Wall time per stage: ``matrix``, ``filter``, ``refine``.
    """

    m: int = 0
    n: int = 0
    blocks_p: int = 0
    blocks_q: int = 0
    block_pairs_matched: int = 0
    block_regions: int = 0
    distances_computed: int = 0
    nodes: int = 0
    regions: int = 0
    connections: int = 0
    seconds: dict = field(default_factory=lambda: {"matrix": 0.0, "filter": 0.0, "refine": 0.0})

    @property
    def distance_fraction(self) -> float:
        """Fraction of the ``m * n`` frame distances that were computed."""
        return self.distances_computed / (self.m * self.n) if self.m and self.n else 0.0

    def as_dict(self) -> dict:
        """Return the statistics as a plain dict (for printing or JSON)."""
        return asdict(self) | {"distance_fraction": self.distance_fraction}
