"""PySpark's Python worker daemon, started with its imports done once instead of in every worker.

Spark starts the daemon (``python -m pyspark.daemon``) at a session's first Python task and forks
one worker from it per concurrent task. These costs come with that on every run:

- Spark puts ``pyspark.zip`` first on the daemon's path. A zip holds no compiled bytecode, so the
  daemon compiles PySpark's sources (about a second) each time. When the installed ``pyspark``
  package is the same release as the zip, this daemon imports the installed one, whose bytecode
  is cached.
- Spark puts its core jar on the workers' path, and each task adds the jars of the session's
  Maven packages. Every task starts with ``importlib.invalidate_caches()``, which re-reads the
  whole directory of each archive an import ever looked in (the core jar has 5,400 entries,
  delta-spark 2,600): 0.05 to 0.13 s a task. These archives do not change while a worker lives
  (Spark ships a session's files once), so in this daemon's workers an archive is read once:
  one without Python gets a finder that finds nothing (:class:`NothingToImport`), any other a
  zip finder that keeps what it read (:class:`ReadOnce`).
- Each new worker imports pandas, pyarrow, numba and the core, and its first compiled call sets
  numba's code generator up (about 1.3 s of CPU per worker). This daemon does that once, and
  every worker forks with it done.
- PySpark's daemon loop runs ``gc.collect()`` in a worker after each task: a full collection over
  the 170,000 objects those imports hold, about 65 ms a task. This daemon freezes them
  (``gc.freeze()``) before it forks, so collections pass over them: about 1 ms.

Then it runs PySpark's own daemon loop. Spark starts it as
``python -m jobs.runtime.worker_daemon pyspark.worker`` when ``spark.python.daemon.module`` names
it (:func:`jobs.runtime.session.build_session` does, for a local master whose workers run this
interpreter).
"""
from __future__ import annotations

import contextlib
import gc
import os
import sys
import zipimport

MODULE = "jobs.runtime.worker_daemon"


def installed_pyspark_path(path: list[str]) -> list[str]:
    """``path`` without the PySpark zips Spark put first, if the installed package is the same release.

    Parameters
    ----------
    path : list of str
        A module search path (``sys.path``).

    Returns
    -------
    list of str
        The same entries, less every ``pyspark.zip`` whose ``pyspark/version.py`` equals the one
        of the ``pyspark`` package found on the rest of the path; ``path`` itself when there is no
        such package or another release.
    """
    import importlib.machinery
    import zipfile
    from pathlib import Path

    zips = [p for p in path if Path(p).name == "pyspark.zip"]
    rest = [p for p in path if p not in zips]
    spec = importlib.machinery.PathFinder.find_spec("pyspark", rest)
    if not zips or spec is None or not spec.submodule_search_locations:
        return path
    installed = Path(list(spec.submodule_search_locations)[0]) / "version.py"
    try:
        mine = installed.read_bytes()
        for z in zips:
            with zipfile.ZipFile(z) as archive:
                if archive.read("pyspark/version.py") != mine:
                    return path
    except (OSError, KeyError, zipfile.BadZipFile):
        return path
    return rest


def holds_no_python(entry) -> bool:
    """Whether the path entry ``entry`` is a readable zip or jar archive with no Python module in it.

    Parameters
    ----------
    entry : str
        A module search path entry.

    Returns
    -------
    bool
        True for a file ending in ``.zip`` or ``.jar`` with no ``.py``, ``.pyc`` or compiled
        extension member; False for anything else, unreadable archives included.
    """
    import zipfile
    from pathlib import Path

    if not isinstance(entry, str) or not entry.endswith((".zip", ".jar")) or not Path(entry).is_file():
        return False
    try:
        with zipfile.ZipFile(entry) as archive:
            return not any(name.endswith((".py", ".pyc", ".so", ".pyd")) for name in archive.namelist())
    except (OSError, zipfile.BadZipFile):
        return False


class NothingToImport:
    """The path finder of an archive with no Python in it: it finds nothing and caches nothing."""

    def find_spec(self, fullname, target=None):
        """No module is found here: None."""
        return None

    def invalidate_caches(self) -> None:
        """There is nothing to re-read."""


class ReadOnce(zipimport.zipimporter):
    """A zip finder that keeps the directory it read: the archive does not change under a worker."""

    def invalidate_caches(self) -> None:
        """Keep the directory (a plain zip finder reads the whole archive's again)."""


def archive_of(entry) -> str | None:
    """The zip or jar file a path entry names or lies inside (``a.zip`` or ``a.zip/pkg``), else None.

    Parameters
    ----------
    entry : str
        A module search path entry.

    Returns
    -------
    str or None
    """
    if not isinstance(entry, str):
        return None
    for suffix in (".zip", ".jar"):
        at = entry.find(suffix)
        while at >= 0:
            candidate = entry[:at + len(suffix)]
            if (len(candidate) == len(entry) or entry[len(candidate)] in "/\\") and os.path.isfile(candidate):
                return candidate
            at = entry.find(suffix, at + 1)
    return None


def archive_hook(entry):
    """A ``sys.path_hooks`` entry for zip and jar archives that reads each one once.

    Parameters
    ----------
    entry : str
        The path entry a finder is asked for.

    Returns
    -------
    NothingToImport or ReadOnce
        :class:`NothingToImport` for an archive that :func:`holds_no_python`, else a
        :class:`ReadOnce` zip finder.

    Raises
    ------
    ImportError
        For an entry outside any archive, or one the zip finder refuses, so the next hook takes it.
    """
    archive = archive_of(entry)
    if archive is None:
        raise ImportError(f"not in a zip or jar archive: {entry!r}")
    if holds_no_python(archive):
        return NothingToImport()
    return ReadOnce(entry)


def forget_archive_finders(cache: dict) -> None:
    """Drop from ``cache`` (``sys.path_importer_cache``) every plain zip finder.

    Parameters
    ----------
    cache : dict
        Path entry (an archive, or a folder inside one) to its finder; edited in place. A later
        import asks the path hooks again, so :func:`archive_hook` makes the new finders.
    """
    for entry, finder in list(cache.items()):
        if isinstance(finder, zipimport.zipimporter) and not isinstance(finder, ReadOnce):
            del cache[entry]


def warm() -> None:
    """Import the workers' libraries and make this process's first compiled call.

    The daemon's standard output carries the port it listens on, so nothing is printed there.
    """
    with contextlib.redirect_stdout(sys.stderr):
        import numpy as np
        import pandas  # noqa: F401
        import pyarrow  # noqa: F401
        import pyspark.sql.pandas.serializers  # noqa: F401
        import pyspark.worker  # noqa: F401

        from wtsj_core.screened_distance import frames32

        frames32(np.zeros((1, 1)))  # a process's first numba call sets up its code generator


def main() -> None:
    """Choose PySpark's copy, warm up (a failure leaves the work to each worker), run the daemon."""
    sys.path[:] = installed_pyspark_path(sys.path)
    sys.path_hooks.insert(0, archive_hook)
    forget_archive_finders(sys.path_importer_cache)
    try:
        warm()
    except Exception as exc:  # noqa: BLE001 - the daemon must start whatever the warm-up met
        print(f"worker daemon: warm-up skipped: {exc!r}", file=sys.stderr, flush=True)
    from pyspark import daemon

    gc.freeze()  # what the workers inherit lives as long as they do: no collection need visit it

    daemon.manager()


if __name__ == "__main__":
    main()
