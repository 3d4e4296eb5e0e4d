"""Kernels of the project imported from a shipped zip are compiled once, not once per unpacked copy.

Spark unpacks ``--py-files`` under a new folder for every application, and numba keys the cache
of a zip-imported module by the zip's path; the package keys it by content instead
(:mod:`wtsj_core.numba_cache`). Two processes import two copies of the same zip from two folders:
the first compiles, the second must load every kernel it calls from the first one's cache. A
change to any module of the zip compiles everything again: numba checks a cached kernel only
against its own file, and a kernel keeps the code of the kernels it calls.
"""
from __future__ import annotations

import json
import os
import shutil
import subprocess
import sys
import zipfile

import pytest

from jobs.runtime.shipping import project_zip

PROBE = """
import json
import numpy as np
import wtsj_core
from wtsj_core import join_trusted, summarize
from wtsj_core.reach import reach_and_opens
from wtsj_core.validation import check_sequence

rng = np.random.default_rng(0)
P = check_sequence(np.cumsum(rng.normal(scale=0.01, size=(200, 30)), axis=0), "P")
rows, _ = join_trusted(P, P, summarize(P, 0.1), summarize(P, 0.1), 0.25, 20)
A = np.ascontiguousarray(np.eye(40, dtype=np.uint8))
reach_and_opens(A, 5)
stats = reach_and_opens.stats
print(json.dumps({"file": wtsj_core.__file__, "rows": int(len(rows)), "hits": sum(stats.cache_hits.values()),
                  "misses": sum(stats.cache_misses.values())}))
"""


def probe(zip_path, cache_dir, cwd) -> dict:
    env = {**os.environ, "PYTHONPATH": str(zip_path), "NUMBA_CACHE_DIR": str(cache_dir)}
    done = subprocess.run([sys.executable, "-c", PROBE], cwd=cwd, env=env, capture_output=True, text=True,
                          timeout=600)
    assert done.returncode == 0, done.stderr[-2000:]
    return json.loads(done.stdout.strip().splitlines()[-1])


@pytest.fixture(scope="module")
def compiled(tmp_path_factory):
    """The project zip, a numba cache folder, and the probe of a first unpacked copy that filled it."""
    root = tmp_path_factory.mktemp("shipped")
    (root / "build").mkdir()
    bundle = project_zip(root / "build")
    first = root / "app-1"
    first.mkdir()
    shutil.copy(bundle, first / bundle.name)
    cache = root / "numba-cache"
    return bundle, cache, first / bundle.name, probe(first / bundle.name, cache, root)


def test_a_second_unpacked_copy_of_the_zip_loads_the_kernels_the_first_compiled(compiled, tmp_path):
    bundle, cache, first, one = compiled
    second = tmp_path / "app-2"
    second.mkdir()
    shutil.copy(bundle, second / bundle.name)
    assert str(first) in one["file"]  # imported from the zip, not the checkout
    assert one["misses"] == 1 and one["hits"] == 0
    two = probe(second / bundle.name, cache, tmp_path)
    assert str(second / bundle.name) in two["file"]
    assert two["hits"] == 1 and two["misses"] == 0
    assert two["rows"] == one["rows"] > 0


def changed_copy(bundle, target, module: str):
    # The same zip with one line appended to one module.
    with zipfile.ZipFile(bundle) as source, zipfile.ZipFile(target, "w") as copy:
        for item in source.infolist():
            data = source.read(item.filename)
            copy.writestr(item, data + b"\n# changed\n" if item.filename == module else data)


def test_a_change_to_another_module_of_the_zip_compiles_again(compiled, tmp_path):
    bundle, cache, _, one = compiled
    second = tmp_path / "app-2"
    second.mkdir()
    # reach_and_opens is in wtsj_core/reach.py; the flood, which calls it, changes.
    changed_copy(bundle, second / bundle.name, "wtsj_core/flooding.py")
    assert one["misses"] == 1
    two = probe(second / bundle.name, cache, tmp_path)
    assert two["misses"] == 1 and two["hits"] == 0
