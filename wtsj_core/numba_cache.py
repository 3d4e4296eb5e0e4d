"""numba's on-disk cache for this package when it is imported from a zip (Spark's ``--py-files``).

numba keys the cache folder of a zip-imported module by the zip's path. Spark unpacks the
shipped zip under a new folder for every application on every executor, so without this every
executor compiles every kernel on every run (tens of seconds). :class:`ContentKeyedZipLocator`
keys the folder by the module's path inside the zip and a hash of every module in the zip
instead, so the next run of the same code finds what the last one compiled. The whole zip, not the
module alone: numba checks a cached kernel only against its own file, so a kernel that calls
another module's kernel would otherwise keep the old callee's code after that module changed.
:func:`use_content_keyed_cache` puts it first in numba's locator list
(``NUMBA_CACHE_LOCATOR_CLASSES``); the package calls it on import, only when imported from a zip.
"""
from __future__ import annotations

import functools
import hashlib
import os
import zipfile

from numba.core import config
from numba.core.caching import ZipCacheLocator

_DEFAULT_LOCATORS = ("UserProvidedCacheLocator", "InTreeCacheLocator", "UserWideCacheLocator",
                     "IPythonCacheLocator", "ZipCacheLocator")


class ContentKeyedZipLocator(ZipCacheLocator):
    """numba cache locator for modules in a zip, keyed by content instead of the zip's location."""

    def __init__(self, py_func, py_file):
        super().__init__(py_func, py_file)
        st = os.stat(self._zip_path)
        digest = _zip_digest(self._zip_path, st.st_mtime_ns, st.st_size)
        key = hashlib.sha1(f"{self._internal_path}:{digest}".encode()).hexdigest()[:24]
        root = config.CACHE_DIR or os.path.dirname(self._cache_path)
        module = os.path.splitext(os.path.basename(self._internal_path))[0]
        self._cache_path = os.path.join(root, "wtsj-shipped", f"{module}_{key}")


@functools.lru_cache(maxsize=None)
def _zip_digest(zip_path: str, mtime_ns: int, size: int) -> str:
    # SHA-256 of every module's name and source in the zip (memoized per file version).
    digest = hashlib.sha256()
    with zipfile.ZipFile(zip_path) as archive:
        for name in sorted(archive.namelist()):
            if name.endswith(".py"):
                digest.update(name.encode() + b"\0" + archive.read(name) + b"\0")
    return digest.hexdigest()


def use_content_keyed_cache() -> None:
    """Put :class:`ContentKeyedZipLocator` first in numba's cache locators (the others follow)."""
    ours = f"{__name__}.{ContentKeyedZipLocator.__name__}"
    current = config.CACHE_LOCATOR_CLASSES or ",".join(_DEFAULT_LOCATORS)
    if ours not in current:
        config.CACHE_LOCATOR_CLASSES = ",".join([ours, current])
