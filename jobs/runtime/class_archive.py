"""A class-data-sharing archive of the driver JVM's classes, made once at setup, for faster starts.

A local Spark driver loads, parses and verifies over ten thousand classes (Spark, Scala, Delta,
Parquet, Arrow) before and during a small run's first jobs, all on the cores that also parse the
files. Java's class-data sharing (CDS) keeps them, already parsed and verified, in an archive
that every later JVM maps from disk. Setup dumps one after the job has run once on the bundled
sample (:mod:`jobs.pipeline.dump_classes`); :func:`jobs.runtime.session.build_session` starts the
driver with it (``-XX:SharedArchiveFile``) when it exists.

The archive belongs to one Java build and one Spark and Delta install: its name carries a digest
of them, and a JVM that finds it does not match its class path ignores it and starts as without.
"""
from __future__ import annotations

import hashlib
import os
import sys
from pathlib import Path

DIR_VARIABLE = "WTSJ_CLASS_ARCHIVE_DIR"  # where the archive is kept, if not in the environment's var/wtsj
PREFIX = "spark-classes-"
SUFFIX = ".jsa"
# Without them, a JVM whose class path differs from the archive's prints a warning at start.
QUIET_SHARING = ("-Xshare:auto", "-Xlog:cds=off", "-Xlog:cds+dynamic=off")


def archive_dir() -> Path:
    """The folder of the archive: ``$WTSJ_CLASS_ARCHIVE_DIR``, else ``var/wtsj`` of this environment."""
    given = os.environ.get(DIR_VARIABLE)
    return Path(given) if given else Path(sys.prefix) / "var" / "wtsj"


def archive_path(java: str, java_version: str, packages: str) -> Path:
    """The archive of one Java build and one Spark + Delta install (it may not exist yet).

    Parameters
    ----------
    java : str
        The ``java`` executable Spark starts.
    java_version : str
        What ``java -version`` prints.
    packages : str
        The Maven packages the session loads (``spark.jars.packages``).

    Returns
    -------
    Path
        ``archive_dir() / spark-classes-<digest>.jsa``; the digest covers the arguments,
        PySpark's version and the names of its jars.
    """
    import pyspark

    digest = hashlib.sha256()
    jars = Path(pyspark.__file__).parent / "jars"
    names = sorted(p.name for p in jars.glob("*.jar")) if jars.is_dir() else []
    for part in (os.path.realpath(java), java_version, pyspark.__version__, packages, *names):
        digest.update(part.encode() + b"\0")
    return archive_dir() / f"{PREFIX}{digest.hexdigest()[:16]}{SUFFIX}"


def sharing_options(path: Path) -> list[str]:
    """JVM options that map the archive at ``path``, or none when it has not been made.

    Returns
    -------
    list of str
        ``-XX:SharedArchiveFile=...`` and :data:`QUIET_SHARING`, or ``[]``.
    """
    return [f"-XX:SharedArchiveFile={path}", *QUIET_SHARING] if path.is_file() else []
