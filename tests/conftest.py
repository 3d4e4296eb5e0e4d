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

# Fixtures that start Spark (directly, or through a job run or the in-process CLI) or a server.
_SPARK_FIXTURES = {"spark", "sample_results", "sample_expected", "cli", "s3_server", "walk_results", "browser",
                   "cmu_results"}


def pytest_collection_modifyitems(config, items):
    """Mark ``quick`` every test that needs neither Spark nor other processes (``-m quick``)."""
    for item in items:
        if item.get_closest_marker("processes") is None and not _SPARK_FIXTURES & set(item.fixturenames):
            item.add_marker(pytest.mark.quick)


import numpy as np  # noqa: E402
import pytest  # noqa: E402


@pytest.fixture
def figure5():
    """The paper's Fig. 5 matrix (0-based rows = P), l = 5, and its only answer P[1..5] x Q[1..6]."""
    from wtsj_core import Connection

    nodes = {2: [2], 3: [3, 6, 7, 8], 4: [4, 5, 6, 8], 5: [4, 6, 7, 8], 6: [3, 7], 7: [3]}
    M = np.zeros((7, 8), dtype=bool)
    for row, cols in nodes.items():
        for col in cols:
            M[row - 1, col - 1] = True
    return M, 5, [Connection(1, 5, 1, 6)]


@pytest.fixture(scope="session")
def cmu_dir() -> Path:
    """The shared CMU library (subjects 01 and 02); fails loudly if it is not beside the repo."""
    from .mocap_helpers import SHARED_CMU

    if not (SHARED_CMU / "subjects" / "02" / "02.asf").is_file():
        pytest.fail(f"shared CMU data not found at {SHARED_CMU} (expected ../shared beside the repo)")
    return SHARED_CMU


@pytest.fixture(scope="session")
def cmu_features(cmu_dir: Path) -> dict:
    """Features of every shared CMU trial, read once per session the way the job reads them.

    Shared by the tests: treat the arrays as read-only.
    """
    from .spark_helpers import library_features

    return library_features(cmu_dir)


@pytest.fixture(scope="session")
def cmu_results(spark, cmu_dir: Path, tmp_path_factory) -> tuple:
    """The all-pairs job run once per session on the shared CMU library: ``(results folder, RunSummary)``."""
    from jobs.pipeline.run import run_all_pairs

    from .spark_helpers import job_config

    out = tmp_path_factory.mktemp("cmu_results") / "out"
    return out, run_all_pairs(spark, job_config(cmu_dir, out), log=lambda line: None)


@pytest.fixture(scope="session")
def subject02(cmu_dir: Path) -> Path:
    """Subject 02 of the shared CMU library."""
    return cmu_dir / "subjects" / "02"


@pytest.fixture(scope="session")
def sample_expected() -> dict:
    """The bundled sample joined by the core, pair by pair (eps 0.25, l 60): ``(a, b) -> rows``.

    Computed independently of the Spark job (pair-wise ``l_eps_join`` over every pair), so the
    counts the tests expect come from here and are never written down by hand.
    """
    from .mocap_helpers import SAMPLE
    from .spark_helpers import expected_connections, library_features

    rows = expected_connections(library_features(SAMPLE), 0.25, 60)
    by_pair: dict = {}
    for row in sorted(rows):
        by_pair.setdefault(row[:2], []).append(row)
    return by_pair


@pytest.fixture(scope="session")
def sample_results(spark, tmp_path_factory, sample_expected) -> Path:
    """The all-pairs job's results folder for the bundled sample (run once per test session)."""
    from jobs.pipeline.run import run_all_pairs

    from .mocap_helpers import SAMPLE
    from .spark_helpers import job_config

    out = tmp_path_factory.mktemp("sample_results") / "out"
    summary = run_all_pairs(spark, job_config(SAMPLE, out))
    expected = sum(len(rows) for rows in sample_expected.values())
    assert summary.status == "done" and summary.connections == expected > 0
    return out


@pytest.fixture
def cli(capsys):
    """Run the ``wtsj`` command in-process: ``cli(*argv) -> (exit status, stdout, stderr)``."""
    from jobs.cli import main

    def run(*argv) -> tuple[int, str, str]:
        code = main([str(a) for a in argv])
        captured = capsys.readouterr()
        return code, captured.out, captured.err

    return run


@pytest.fixture(scope="session")
def s3_server():
    """A real S3 server (moto, its own process on 127.0.0.1, a free port), stopped after the session."""
    from .s3_server import s3_server as start

    with start() as server:
        yield server


@pytest.fixture(scope="session")
def spark():
    """A real local Spark session with Delta Lake and the default Spark settings (2 cores, few shuffle partitions)."""
    from jobs.runtime.config import load_config
    from jobs.runtime.session import build_session

    session = build_session(
        "local[2]", app_name="wtsj-tests", quick_jit=True,  # as the default spark.jit = "quick" chooses
        conf={**load_config().spark.conf, "spark.sql.shuffle.partitions": 4, "spark.default.parallelism": 2,
              "spark.driver.memory": "3g"},
    )
    yield session
    session.stop()


# Four real Bandai ds2 walks at 30 fps (joined at 120 fps, so file frames differ from library
# frames) that all connect with each other, and a BVH file with text after its frames, which the
# job quarantines.
REPORT_WALKS = ("dataset-2_walk-turn-right_youthful_014.bvh", "dataset-2_walk_youthful_007.bvh",
                "dataset-2_walk_youthful_013.bvh", "dataset-2_walk_youthful_001.bvh")


@pytest.fixture(scope="session")
def walk_results(spark, tmp_path_factory) -> Path:
    """The all-pairs job's results folder for :data:`REPORT_WALKS` and one broken BVH file."""
    import tarfile

    from jobs.pipeline.run import run_all_pairs

    from .spark_helpers import job_config

    root = tmp_path_factory.mktemp("walks")
    library, out = root / "library", root / "out"
    library.mkdir()
    bvh = SHARED / "data" / "bvh"
    found = 0
    with tarfile.open(bvh / "bandai2.tar.xz") as archive:  # only these files, read from the shared archive
        for member in archive:
            name = member.name.rsplit("/", 1)[-1]
            if name in REPORT_WALKS:
                (library / name).write_bytes(archive.extractfile(member).read())
                found += 1
            if found == len(REPORT_WALKS):
                break
    assert found == len(REPORT_WALKS)
    (library / "broken.bvh").write_bytes((bvh / "xia" / "old_13_000.bvh").read_bytes() + b"notes after the frames\n")
    summary = run_all_pairs(spark, job_config(library, out))
    assert summary.status == "done" and summary.connectable_pairs == 6
    return out


@pytest.fixture(scope="session")
def browser():
    """Debian's headless Chromium driven by Selenium through chromedriver (no network of its own)."""
    from .browser import start_browser

    driver = start_browser()
    yield driver
    driver.quit()
