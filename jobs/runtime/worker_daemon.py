"""PySpark's Python worker daemon, started with its imports done once instead of in every worker.

Spark starts the daemon (``python -m pyspark.daemon``) at a session's first Python task and forks
one worker from it per concurrent task. Two costs come with that on every run:

- Spark puts ``pyspark.zip`` first on the daemon's path. A zip holds no compiled bytecode, so the
  daemon compiles PySpark's sources (about a second) each time. When the installed ``pyspark``
  package is the same release as the zip, this daemon imports the installed one, whose bytecode
  is cached.
- Each new worker imports pandas, pyarrow, numba and the core, and its first compiled call sets
  numba's code generator up (about 1.3 s of CPU per worker). This daemon does that once, and
  every worker forks with it done.

Then it runs PySpark's own daemon loop. Spark starts it as
``python -m jobs.runtime.worker_daemon pyspark.worker`` when ``spark.python.daemon.module`` names
it (:func:`jobs.runtime.session.build_session` does, for a local master whose workers run this
interpreter).
"""
from __future__ import annotations

import contextlib
import sys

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
    try:
        warm()
    except Exception as exc:  # noqa: BLE001 - the daemon must start whatever the warm-up met
        print(f"worker daemon: warm-up skipped: {exc!r}", file=sys.stderr, flush=True)
    from pyspark import daemon

    daemon.manager()


if __name__ == "__main__":
    main()
