"""Shared pytest configuration: hypothesis profiles and paths to the shared data."""
from __future__ import annotations

import os
from pathlib import Path

from hypothesis import HealthCheck, settings

REPO = Path(__file__).resolve().parents[1]
SHARED = REPO.parent / "shared"

settings.register_profile(
    "default", deadline=None, max_examples=150, suppress_health_check=[HealthCheck.too_slow]
)
settings.register_profile(
    "ci", deadline=None, max_examples=150, derandomize=True, suppress_health_check=[HealthCheck.too_slow]
)
settings.load_profile("ci" if os.environ.get("CI") else "default")


import numpy as np  # noqa: E402
import pytest  # noqa: E402


@pytest.fixture
def figure5():
    """The paper's Fig. 5 matrix (DESIGN.md, 0-based), l = 5, and its only answer."""
    from wtsj_core import Connection

    nodes = {2: [2], 3: [3, 6, 7, 8], 4: [4, 5, 6, 8], 5: [4, 6, 7, 8], 6: [3, 7], 7: [3]}
    M = np.zeros((7, 8), dtype=bool)
    for row, cols in nodes.items():
        for col in cols:
            M[row - 1, col - 1] = True
    return M, 5, [Connection(1, 5, 1, 6)]


@pytest.fixture(scope="session")
def spark():
    """A real local Spark session with Delta Lake (2 cores, few shuffle partitions)."""
    from jobs.session import build_session

    session = build_session(
        "local[2]", app_name="wtsj-tests",
        conf={"spark.sql.shuffle.partitions": 4, "spark.default.parallelism": 2, "spark.driver.memory": "3g"},
    )
    yield session
    session.stop()
