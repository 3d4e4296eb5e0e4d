"""A checkout's cached kernels follow an update of any module, not only of their own.

numba checks a cached kernel only against its own file, but the flood's kernel
(``wtsj_core/flooding.py``) keeps the compiled code of ``reach_and_opens``, which lives in
``wtsj_core/reach.py``. The package stamps its kernels with the whole project's source
(:mod:`wtsj_core.numba_cache`), so after ``reach.py`` changes the next process compiles the flood
again and answers with the new code. Every kernel of both packages gets that stamp, beside the
modules or under a ``NUMBA_CACHE_DIR``.
"""
from __future__ import annotations

import json
import os
import shutil
import subprocess
import sys
from pathlib import Path

REPO = Path(__file__).resolve().parents[1]

PROBE = """
import json
import numpy as np
import wtsj_core
from wtsj_core.flooding import flood_region_counted

A = np.ascontiguousarray(np.ones((30, 30), dtype=np.uint8))
rows, nodes = flood_region_counted(A, 5)
stats = flood_region_counted.stats
print(json.dumps({"file": wtsj_core.__file__, "rows": int(len(rows)), "hits": sum(stats.cache_hits.values()),
                  "misses": sum(stats.cache_misses.values())}))
"""


def probe(checkout: Path, cache_dir: Path | None) -> dict:
    env = {key: value for key, value in os.environ.items() if not key.startswith("NUMBA_")}
    env["PYTHONPATH"] = str(checkout)
    if cache_dir is not None:
        env["NUMBA_CACHE_DIR"] = str(cache_dir)
    done = subprocess.run([sys.executable, "-c", PROBE], cwd=checkout, env=env, capture_output=True, text=True,
                          timeout=600)
    assert done.returncode == 0, done.stderr[-2000:]
    return json.loads(done.stdout.strip().splitlines()[-1])


def test_a_change_to_a_callees_module_reaches_the_cached_caller(tmp_path):
    checkout = tmp_path / "checkout"
    for package in ("wtsj_core", "jobs"):
        shutil.copytree(REPO / package, checkout / package, ignore=shutil.ignore_patterns("__pycache__"))
    cache = None  # numba's default for a checkout: __pycache__ beside the modules
    one = probe(checkout, cache)
    assert one["file"] == str(checkout / "wtsj_core" / "__init__.py")
    assert one["misses"] == 1 and one["hits"] == 0 and one["rows"] > 0
    two = probe(checkout, cache)
    assert two["hits"] == 1 and two["misses"] == 0 and two["rows"] == one["rows"]
    # An update of reach.py alone: reach_and_opens now finds no open node, so no flood starts.
    reach = checkout / "wtsj_core" / "reach.py"
    text = reach.read_text()
    assert text.count("    return bounds, opens, nodes\n") == 1
    reach.write_text(text.replace("    return bounds, opens, nodes\n", "    return bounds, opens[:0], nodes\n"))
    three = probe(checkout, cache)
    assert three["misses"] == 1 and three["hits"] == 0
    assert three["rows"] == 0


LOCATORS = """
import json
from jobs.pipeline import grid_join
from wtsj_core.flooding import flood_region_counted
from wtsj_core.numba_cache import project_digest

found = {}
for name, kernel in (("flood", flood_region_counted), ("grid", grid_join._fill_bits)):
    locator = kernel._cache._impl.locator
    found[name] = [type(locator).__name__, locator.get_source_stamp()[1] == project_digest()]
print(json.dumps(found))
"""


def test_every_project_kernel_is_stamped_with_the_project_wherever_numba_caches_it(tmp_path):
    # Without compiling: which locator each kernel got, with NUMBA_CACHE_DIR set and without.
    for cache_dir, locator in ((None, "ProjectInTreeLocator"), (tmp_path / "cache", "ProjectUserProvidedLocator")):
        env = {key: value for key, value in os.environ.items() if not key.startswith("NUMBA_")}
        if cache_dir is not None:
            env["NUMBA_CACHE_DIR"] = str(cache_dir)
        done = subprocess.run([sys.executable, "-c", LOCATORS], cwd=REPO, env=env, capture_output=True, text=True,
                              timeout=300)
        assert done.returncode == 0, done.stderr[-2000:]
        assert json.loads(done.stdout.strip().splitlines()[-1]) == {"flood": [locator, True], "grid": [locator, True]}
