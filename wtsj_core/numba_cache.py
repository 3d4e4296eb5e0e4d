"""numba's on-disk cache for this project, keyed by the project's whole source.

numba checks a cached kernel only against its own file, but a kernel keeps the compiled code of
the kernels it calls from other modules. So after an update that changes only a callee's module
(``wtsj_core/matching.py``'s distance is called from kernels of five other modules), a caller
would keep loading the old callee's code. The locators here stamp every cached kernel of the project's
packages with a SHA-256 of all their modules instead, so any change compiles everything again:

- :class:`ProjectInTreeLocator`, :class:`ProjectUserWideLocator` and
  :class:`ProjectUserProvidedLocator` are numba's own locators for a checkout or an installed
  copy, with that stamp;
- :class:`ContentKeyedZipLocator` is for the package imported from a zip (Spark's
  ``--py-files``). numba keys the cache folder of a zip-imported module by the zip's path, and
  Spark unpacks the shipped zip under a new folder for every application on every executor, so
  without it every executor would compile every kernel on every run (tens of seconds). It keys
  the folder by the module's path inside the zip and a hash of every module in the zip.

:func:`use_project_cache` puts them first in numba's locator list
(``NUMBA_CACHE_LOCATOR_CLASSES``); the package calls it on import. Files outside the project's
packages are left to numba's own locators.
"""
from __future__ import annotations

import functools
import hashlib
import os
import zipfile

from numba.core import config
from numba.core.caching import InTreeCacheLocator, UserProvidedCacheLocator, UserWideCacheLocator, ZipCacheLocator

_DEFAULT_LOCATORS = ("UserProvidedCacheLocator", "InTreeCacheLocator", "UserWideCacheLocator",
                     "IPythonCacheLocator", "ZipCacheLocator")


_PACKAGES = ("wtsj_core", "jobs")  # the project's packages, siblings in one folder
_ROOT = os.path.dirname(os.path.dirname(os.path.abspath(__file__)))


def _in_project(py_file: str) -> bool:
    inside = os.path.relpath(os.path.abspath(py_file), _ROOT).split(os.sep)
    return len(inside) > 1 and inside[0] in _PACKAGES


@functools.lru_cache(maxsize=None)
def project_digest() -> str:
    """SHA-256 of the name and source of every module of the project's packages, once per process.

    Returns
    -------
    str
        Hex digest over ``wtsj_core/**/*.py`` and ``jobs/**/*.py`` beside this package, in
        sorted path order.
    """
    digest = hashlib.sha256()
    for package in _PACKAGES:
        files = []
        for folder, dirs, names in os.walk(os.path.join(_ROOT, package)):
            dirs[:] = [d for d in dirs if d != "__pycache__"]
            files += [os.path.join(folder, name) for name in names if name.endswith(".py")]
        for path in sorted(files):
            with open(path, "rb") as handle:
                digest.update(os.path.relpath(path, _ROOT).encode() + b"\0" + handle.read() + b"\0")
    return digest.hexdigest()


class _ProjectStamp:
    # A kernel of the project is valid for its own file's content and the whole project's.

    @classmethod
    def from_function(cls, py_func, py_file):
        if not _in_project(py_file):
            return None
        return super().from_function(py_func, py_file)

    def get_source_stamp(self):
        return super().get_source_stamp(), project_digest()


class ProjectInTreeLocator(_ProjectStamp, InTreeCacheLocator):
    """numba's in-tree locator (``__pycache__`` beside the module), stamped with :func:`project_digest`."""


class ProjectUserWideLocator(_ProjectStamp, UserWideCacheLocator):
    """numba's user-wide locator (a read-only install), stamped with :func:`project_digest`."""


class ProjectUserProvidedLocator(_ProjectStamp, UserProvidedCacheLocator):
    """numba's locator under ``NUMBA_CACHE_DIR``, stamped with :func:`project_digest`."""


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


def use_project_cache() -> None:
    """Put this module's locators first in numba's cache locators (numba's own follow).

    The order is numba's: a ``NUMBA_CACHE_DIR`` first, then beside the module, then user-wide,
    then the zip.
    """
    ours = [f"{__name__}.{locator.__name__}" for locator in
            (ProjectUserProvidedLocator, ProjectInTreeLocator, ProjectUserWideLocator, ContentKeyedZipLocator)]
    current = config.CACHE_LOCATOR_CLASSES or ",".join(_DEFAULT_LOCATORS)
    if ours[0] not in current:
        config.CACHE_LOCATOR_CLASSES = ",".join([*ours, current])
