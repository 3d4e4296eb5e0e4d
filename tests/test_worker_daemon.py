"""The Python worker daemon of local sessions: PySpark's installed copy, a path without dead archives,
and imports done before fork."""
import importlib.machinery
import sys
import zipfile
import zipimport

import pytest

from jobs.runtime.session import DAEMON_SETTING, worker_daemon_module
from jobs.runtime.worker_daemon import (MODULE, NothingToImport, ReadOnce, archive_hook, archive_of,
                                        forget_archive_finders, installed_pyspark_path)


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


def _classes_jar(path):
    with zipfile.ZipFile(path, "w") as archive:
        archive.writestr("org/", b"")  # folder entries, as jars have them
        archive.writestr("org/apache/", b"")
        archive.writestr("org/apache/Thing.class", b"\xca\xfe")
        archive.writestr("org/apache/readme.txt", "classes only")
    return str(path)


def test_archives_get_finders_that_read_them_once_and_other_entries_go_on(tmp_path):
    jar = _classes_jar(tmp_path / "core.jar")
    assert isinstance(archive_hook(jar), NothingToImport)
    assert isinstance(archive_hook(jar + "/org"), NothingToImport)
    code = _zip(tmp_path / "code.zip", b"1")
    assert type(archive_hook(code)) is ReadOnce and type(archive_hook(code + "/pyspark")) is ReadOnce
    compiled = tmp_path / "compiled.zip"
    with zipfile.ZipFile(compiled, "w") as archive:
        archive.writestr("mod.cpython-311.pyc", b"")
    assert type(archive_hook(str(compiled))) is ReadOnce
    broken = tmp_path / "broken.jar"
    broken.write_bytes(b"not a zip")
    (tmp_path / "folder.zip").mkdir()
    for entry in (str(broken), str(tmp_path), str(tmp_path / "missing.zip"), str(tmp_path / "folder.zip"),
                  str(tmp_path / "code.zipper")):
        with pytest.raises(ImportError):
            archive_hook(entry)
    assert archive_of(code + "/pyspark/sql") == code and archive_of(str(tmp_path / "code.zipper")) is None


def test_a_read_once_finder_keeps_the_directory_it_read(tmp_path):
    path = tmp_path / "code.zip"
    with zipfile.ZipFile(path, "w") as archive:
        archive.writestr("first_module.py", "")
    finder = ReadOnce(str(path))
    with zipfile.ZipFile(path, "a") as archive:
        archive.writestr("second_module.py", "")
    finder.invalidate_caches()
    assert finder.find_spec("first_module") is not None and finder.find_spec("second_module") is None
    plain = zipimport.zipimporter(str(path))
    plain.invalidate_caches()  # what every task did to each archive: read its directory again
    assert plain.find_spec("second_module") is not None


def test_an_import_looks_past_an_archive_of_classes_without_reading_it_again(tmp_path, monkeypatch):
    jar = _classes_jar(tmp_path / "core.jar")
    (tmp_path / "pkg").mkdir()
    (tmp_path / "pkg" / "probe_module_past_jar.py").write_text("VALUE = 7\n")
    monkeypatch.setattr(sys, "path", [jar, str(tmp_path / "pkg"), *sys.path])
    monkeypatch.setattr(sys, "path_hooks", [archive_hook, *sys.path_hooks])
    monkeypatch.setattr(sys, "path_importer_cache", {})
    monkeypatch.delitem(sys.modules, "probe_module_past_jar", raising=False)
    import probe_module_past_jar

    assert probe_module_past_jar.VALUE == 7
    assert isinstance(sys.path_importer_cache[jar], NothingToImport)
    # A plain zip finder would make the jar's folder a namespace package "org".
    assert importlib.machinery.PathFinder.find_spec("org", [jar]) is None


def test_plain_zip_finders_are_forgotten_and_read_once_finders_kept(tmp_path):
    kept = _zip(tmp_path / "kept.zip", b"1")
    dropped = _zip(tmp_path / "dropped.zip", b"1")
    cache = {kept: ReadOnce(kept), kept + "/pyspark": ReadOnce(kept + "/pyspark"),
             dropped: zipimport.zipimporter(dropped), dropped + "/pyspark": zipimport.zipimporter(dropped + "/pyspark"),
             str(tmp_path): None}
    forget_archive_finders(cache)
    assert sorted(cache) == sorted([kept, kept + "/pyspark", str(tmp_path)])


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
        import zipimport

        import jobs.pipeline.join_pairs  # noqa: F401 - an import walks the path, as a task's do

        # Each task starts with importlib.invalidate_caches(), which re-reads every archive a
        # plain zip finder of an import holds: no such finder may be left.
        dead = sorted({finder.archive for finder in sys.path_importer_cache.values()
                       if type(finder) is zipimport.zipimporter})
        jars_on_path = [p for p in sys.path if p.endswith(".jar")]

        with open(f"/proc/{os.getppid()}/cmdline", "rb") as handle:
            parent = handle.read().replace(b"\0", b" ").decode()
        import gc

        # The daemon's objects are frozen, and outnumber what the worker made since the fork.
        frozen, tracked = gc.get_freeze_count(), len(gc.get_objects())
        for _ in batches:
            yield pd.DataFrame({"parent": [parent], "pyspark": [pyspark.__file__], "loaded": [loaded],
                                "dead": [" ".join(dead)], "jars": [len(jars_on_path)], "frozen": [frozen],
                                "tracked": [tracked]})

    row = spark.range(1).mapInPandas(report, "parent string, pyspark string, loaded boolean, dead string, jars int, "
                                     "frozen long, tracked long").collect()[0]
    assert row.frozen > 2 * row.tracked > 0
    assert f"-m {MODULE} " in row.parent + " "
    assert "pyspark.zip" not in row.pyspark
    assert row.loaded
    assert row.jars > 0 and row.dead == ""  # the session's package jars are on the path, and not read

