"""The driver JVM's start: the class-data-sharing archive (made once, mapped later, harmless when stale) and its compilers."""
from __future__ import annotations

import os
import subprocess
import sys
from dataclasses import replace

import numpy as np
import pytest

from jobs.pipeline.dump_classes import make_archive
from jobs.runtime import class_archive
from jobs.runtime.class_archive import sharing_options
from jobs.runtime.session import driver_class_archive

from .conftest import REPO

# A session in a fresh process: the options its JVM got, and whether the JVM maps an archive.
SESSION = (
    "from jobs.runtime.session import build_session\n"
    "import sys\n"
    "spark = build_session('local[1]', conf={'spark.driver.extraJavaOptions': sys.argv[1]} if sys.argv[1] else None,\n"
    "                      quick_jit=sys.argv[2] == 'quick')\n"
    "jvm = spark.sparkContext._jvm\n"
    "args = jvm.java.lang.management.ManagementFactory.getRuntimeMXBean().getInputArguments()\n"
    "print('ARGS', ' '.join(str(a) for a in args))\n"
    "print('ROWS', spark.range(5).count())\n"
)


def _session(archive_dir, options: str = "", jit: str = "full") -> subprocess.CompletedProcess:
    env = {**os.environ, class_archive.DIR_VARIABLE: str(archive_dir)}
    return subprocess.run([sys.executable, "-c", SESSION, options, jit], cwd=REPO, env=env, capture_output=True,
                          text=True, timeout=300)


def test_no_archive_means_no_options(tmp_path, monkeypatch):
    monkeypatch.setenv(class_archive.DIR_VARIABLE, str(tmp_path))
    path = driver_class_archive()
    assert path.parent == tmp_path and not path.exists()
    assert sharing_options(path) == []
    path.write_bytes(b"x")
    assert sharing_options(path)[0] == f"-XX:SharedArchiveFile={path}"


def test_archive_name_follows_the_java_build(tmp_path, monkeypatch):
    monkeypatch.setenv(class_archive.DIR_VARIABLE, str(tmp_path))
    from jobs.runtime import session

    first = driver_class_archive()
    assert first.parent == tmp_path and first.name.startswith(class_archive.PREFIX)
    monkeypatch.setattr(session, "java_version_text", lambda: 'openjdk version "17.0.99"')
    assert driver_class_archive() != first


@pytest.mark.processes
def test_made_archive_is_mapped_by_later_sessions_and_a_broken_one_is_ignored(tmp_path):
    os.environ[class_archive.DIR_VARIABLE] = str(tmp_path)
    try:
        stale = tmp_path / f"{class_archive.PREFIX}0000000000000000{class_archive.SUFFIX}"
        stale.write_bytes(b"an archive of another install")
        made = make_archive()
        assert made == driver_class_archive() and made.stat().st_size > 1_000_000
        assert sorted(p.name for p in tmp_path.iterdir()) == [made.name]  # no partial file, no stale archive
    finally:
        del os.environ[class_archive.DIR_VARIABLE]

    # -Xshare:on (the user's options come last and win) makes a JVM that cannot map it fail to start.
    mapped = _session(tmp_path, "-Xshare:on", jit="quick")
    assert mapped.returncode == 0, mapped.stderr[-2000:]
    assert f"-XX:SharedArchiveFile={made}" in mapped.stdout and "-Xshare:on" in mapped.stdout
    assert "-XX:TieredStopAtLevel=1" in mapped.stdout
    assert "ROWS 5" in mapped.stdout

    made.write_bytes(b"not an archive")
    refused = _session(tmp_path, "-Xshare:on")
    assert refused.returncode != 0
    ignored = _session(tmp_path)  # the default: a broken archive is skipped, silently
    assert ignored.returncode == 0, ignored.stderr[-2000:]
    assert "ROWS 5" in ignored.stdout and "TieredStopAtLevel" not in ignored.stdout
    assert "cds" not in ignored.stderr.lower() and "shared archive" not in ignored.stderr.lower()


def test_auto_compiles_a_small_run_with_c1_only_and_a_large_or_unknown_one_with_c2(tmp_path):
    from jobs.cli.all_pairs import QUICK_RUN_PAIRS, quick_jit
    from jobs.pipeline.run import planned_pairs

    from .mocap_helpers import SAMPLE
    from .spark_helpers import job_config

    given = job_config(SAMPLE, tmp_path / "out")
    config = replace(given, spark=replace(given.spark, jit="auto"))
    assert planned_pairs(config) == 3  # 3 new trials, no results yet
    assert quick_jit(config) and 3 <= QUICK_RUN_PAIRS
    assert quick_jit(replace(config, spark=replace(config.spark, jit="quick")))
    assert not quick_jit(replace(config, spark=replace(config.spark, jit="full")))
    library = tmp_path / "many"
    library.mkdir()
    features = np.zeros((2, 30), np.float32)
    for k in range(320):  # 320 x 319 / 2 = 51,040 pairs
        np.save(library / f"s{k:03d}.npy", features)
    assert planned_pairs(replace(config, library=library)) == 51_040 > QUICK_RUN_PAIRS
    assert not quick_jit(replace(config, library=library))
    assert not quick_jit(replace(config, library=tmp_path / "missing"))  # the run itself will say why


def test_planned_pairs_of_a_joined_library_count_only_what_is_new(sample_results):
    from jobs.pipeline.run import planned_pairs

    from .mocap_helpers import SAMPLE
    from .spark_helpers import job_config

    assert planned_pairs(job_config(SAMPLE, sample_results)) == 0
