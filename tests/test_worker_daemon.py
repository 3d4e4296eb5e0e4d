"""The Python worker daemon of local sessions: PySpark's installed copy, and imports done before fork."""
import sys
import zipfile

from jobs.runtime.session import DAEMON_SETTING, worker_daemon_module
from jobs.runtime.worker_daemon import MODULE, installed_pyspark_path


def _package(root, version: bytes):
    (root / "pyspark").mkdir(parents=True)
    (root / "pyspark" / "__init__.py").write_text("")
    (root / "pyspark" / "version.py").write_bytes(version)
    return str(root)


def _zip(path, version: bytes | None):
    with zipfile.ZipFile(path, "w") as archive:
        archive.writestr("pyspark/__init__.py", "")
        if version is not None:
            archive.writestr("pyspark/version.py", version)
    return str(path)


def test_the_zip_gives_way_to_the_installed_package_of_the_same_release(tmp_path):
    release = b"__version__: str = '4.1.1'\n"
    site = _package(tmp_path / "site", release)
    same = _zip(tmp_path / "pyspark.zip", release)
    py4j = str(tmp_path / "py4j-src.zip")
    assert installed_pyspark_path([same, py4j, site]) == [py4j, site]


def test_the_zip_stays_for_another_release_a_broken_zip_or_no_installed_package(tmp_path):
    site = _package(tmp_path / "site", b"__version__: str = '4.1.1'\n")
    (tmp_path / "a").mkdir()
    other = _zip(tmp_path / "a" / "pyspark.zip", b"__version__: str = '4.0.0'\n")
    assert installed_pyspark_path([other, site]) == [other, site]
    (tmp_path / "b").mkdir()
    without = _zip(tmp_path / "b" / "pyspark.zip", None)
    assert installed_pyspark_path([without, site]) == [without, site]
    (tmp_path / "c").mkdir()
    broken = tmp_path / "c" / "pyspark.zip"
    broken.write_bytes(b"not a zip")
    assert installed_pyspark_path([str(broken), site]) == [str(broken), site]
    empty = str(tmp_path / "empty")
    assert installed_pyspark_path([other, empty]) == [other, empty]


def test_only_local_sessions_of_this_interpreter_without_a_daemon_of_their_own_get_it():
    assert worker_daemon_module({"spark.master": "local[2]"}, sys.executable) == MODULE
    assert worker_daemon_module({"spark.master": "spark://127.0.0.1:7077"}, sys.executable) is None
    assert worker_daemon_module({"spark.master": "local[*]", DAEMON_SETTING: "pyspark.daemon"}, sys.executable) is None
    assert worker_daemon_module({"spark.master": "local[*]"}, "/nonexistent/python3") is None


def test_workers_fork_from_it_with_the_libraries_loaded(spark):
    import pandas as pd

    def report(batches):
        import os
        import sys

        loaded = all(name in sys.modules for name in ("numba", "pyarrow", "wtsj_core.screened_distance"))
        import pyspark

        with open(f"/proc/{os.getppid()}/cmdline", "rb") as handle:
            parent = handle.read().replace(b"\0", b" ").decode()
        for _ in batches:
            yield pd.DataFrame({"parent": [parent], "pyspark": [pyspark.__file__], "loaded": [loaded]})

    row = spark.range(1).mapInPandas(report, "parent string, pyspark string, loaded boolean").collect()[0]
    assert f"-m {MODULE} " in row.parent + " "
    assert "pyspark.zip" not in row.pyspark
    assert row.loaded
