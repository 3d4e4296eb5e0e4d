"""The Spark session: Java check, the project's interpreter for Python workers, Delta Lake."""
from __future__ import annotations

import os
import re
import shutil
import subprocess
import sys

DELTA_PACKAGE = "io.delta:delta-spark_2.13:4.1.0"  # matches the pinned delta-spark wheel
MIN_JAVA = 17


class EnvironmentProblem(RuntimeError):
    """The machine lacks something the job needs (Java, a writable folder); the message says what."""


def java_major_version() -> int:
    """Return the major version of the ``java`` on PATH (or in JAVA_HOME).

    Returns
    -------
    int
        E.g. 17.

    Raises
    ------
    EnvironmentProblem
        If no Java is found or its version cannot be read.
    """
    home = os.environ.get("JAVA_HOME")
    java = os.path.join(home, "bin", "java") if home else shutil.which("java")
    if not java or not os.path.exists(java):
        raise EnvironmentProblem(f"Java {MIN_JAVA}+ is required by Spark but no 'java' was found (set JAVA_HOME or PATH)")
    try:
        text = subprocess.run([java, "-version"], capture_output=True, text=True, timeout=60).stderr
    except (OSError, subprocess.TimeoutExpired) as exc:
        raise EnvironmentProblem(f"could not run {java} -version: {exc}") from None
    match = re.search(r'version "(\d+)(?:\.(\d+))?', text)
    if not match:
        raise EnvironmentProblem(f"could not read the Java version from: {text.strip()[:200]}")
    major = int(match.group(1))
    return int(match.group(2)) if major == 1 and match.group(2) else major


def build_session(master: str | None = "local[*]", app_name: str = "wtsj", conf: dict | None = None,
                  ui: bool = False):
    """Create (or reuse) a Spark session with Delta Lake, running workers on this interpreter.

    Parameters
    ----------
    master : str or None
        Spark master URL; ``local[*]`` runs embedded; None keeps what spark-submit set.
    app_name : str
        Application name.
    conf : dict, optional
        Extra Spark settings (e.g. ``spark.sql.shuffle.partitions``).
    ui : bool, optional
        Start the Spark UI and show the console progress bar (interactive runs); off by default.

    Returns
    -------
    pyspark.sql.SparkSession
    """
    major = java_major_version()
    if major < MIN_JAVA:
        raise EnvironmentProblem(f"Spark 4 needs Java {MIN_JAVA}+, found Java {major}")
    # Python workers must import numpy/numba/wtsj_core: use this very interpreter, not bare python3.
    os.environ["PYSPARK_PYTHON"] = sys.executable
    os.environ["PYSPARK_DRIVER_PYTHON"] = sys.executable
    from pyspark.sql import SparkSession

    builder = SparkSession.builder.appName(app_name)
    if master:
        builder = builder.master(master)
    builder = (
        builder
        .config("spark.pyspark.python", sys.executable)
        .config("spark.jars.packages", DELTA_PACKAGE)
        .config("spark.sql.extensions", "io.delta.sql.DeltaSparkSessionExtension")
        .config("spark.sql.catalog.spark_catalog", "org.apache.spark.sql.delta.catalog.DeltaCatalog")
        .config("spark.ui.enabled", str(bool(ui)).lower())
        .config("spark.ui.showConsoleProgress", str(bool(ui)).lower())
        .config("spark.sql.execution.arrow.pyspark.enabled", "true")
    )
    for key, value in (conf or {}).items():
        builder = builder.config(key, str(value))
    spark = builder.getOrCreate()
    spark.sparkContext.setLogLevel("ERROR" if not ui else "WARN")
    return spark
