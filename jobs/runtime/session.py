"""The Spark session: Java check, the executors' Python, Delta Lake, and where Spark's own output goes."""
from __future__ import annotations

import contextlib
import functools
import os
import re
import shlex
import shutil
import subprocess
import sys
import tempfile
import threading
from collections.abc import Iterator, Mapping
from pathlib import Path

DELTA_PACKAGE = "io.delta:delta-spark_2.13:4.1.0"  # matches the pinned delta-spark wheel
MIN_JAVA = 17
PYTHON_SETTING = "spark.pyspark.python"
DRIVER_OPTIONS = "spark.driver.extraJavaOptions"
QUICK_JIT = "-XX:TieredStopAtLevel=1"  # the driver JVM compiles with C1 only
DAEMON_SETTING = "spark.python.daemon.module"
LOG4J2_CONFIG = Path(__file__).with_name("log4j2.properties")
LOG_PROPERTY = "wtsj.spark.log"  # the log file's path, read by LOG4J2_CONFIG

_spark_output = {"quiet": False}


class EnvironmentProblem(RuntimeError):
    """The machine lacks something the job needs (Java, a writable folder); the message says what."""


def java_executable() -> str:
    """The ``java`` Spark starts: ``$JAVA_HOME/bin/java``, else the one on PATH.

    Returns
    -------
    str

    Raises
    ------
    EnvironmentProblem
        If no Java is found.
    """
    home = os.environ.get("JAVA_HOME")
    java = os.path.join(home, "bin", "java") if home else shutil.which("java")
    if not java or not os.path.exists(java):
        raise EnvironmentProblem(f"Java {MIN_JAVA}+ is required by Spark but no 'java' was found (set JAVA_HOME or PATH)")
    return java


@functools.lru_cache(maxsize=8)
def _version_text(java: str) -> str:
    try:
        return subprocess.run([java, "-version"], capture_output=True, text=True, timeout=60).stderr
    except (OSError, subprocess.TimeoutExpired) as exc:
        raise EnvironmentProblem(f"could not run {java} -version: {exc}") from None


def java_version_text() -> str:
    """What ``java -version`` prints (read once per ``java`` and process).

    Returns
    -------
    str

    Raises
    ------
    EnvironmentProblem
        If no Java is found or it does not run.
    """
    return _version_text(java_executable())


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
    text = java_version_text()
    match = re.search(r'version "(\d+)(?:\.(\d+))?', text)
    if not match:
        raise EnvironmentProblem(f"could not read the Java version from: {text.strip()[:200]}")
    major = int(match.group(1))
    return int(match.group(2)) if major == 1 and match.group(2) else major


def driver_class_archive() -> Path:
    """Where the class archive of this Java and this install of Spark and Delta is kept.

    Returns
    -------
    Path
        :func:`jobs.runtime.class_archive.archive_path` of them (the file may not exist yet).

    Raises
    ------
    EnvironmentProblem
        If no Java is found or it does not run.
    """
    from .class_archive import archive_path

    return archive_path(java_executable(), java_version_text(), DELTA_PACKAGE)


def worker_python(conf: Mapping | None = None, jvm_conf: Mapping | None = None,
                  environ: Mapping | None = None) -> str:
    """The Python the executors run, by Spark's precedence; this interpreter if nothing was given.

    Parameters
    ----------
    conf : mapping, optional
        The program's own Spark settings: ``spark.pyspark.python`` there comes first.
    jvm_conf : mapping, optional
        Settings the JVM started with (``spark-submit --conf``, ``spark-defaults.conf``): next.
    environ : mapping, optional
        The environment (default ``os.environ``): ``PYSPARK_PYTHON`` comes last.

    Returns
    -------
    str
        The interpreter, possibly relative to the executors' working folder (``./env/bin/python``
        for an environment shipped with ``--archives env.tar.gz#env``); ``sys.executable`` when
        none of the three names one.
    """
    environ = os.environ if environ is None else environ
    for given in ((conf or {}).get(PYTHON_SETTING), (jvm_conf or {}).get(PYTHON_SETTING),
                  environ.get("PYSPARK_PYTHON")):
        if given:
            return str(given)
    return sys.executable


def worker_daemon_module(settings: Mapping, python: str) -> str | None:
    """The Python daemon module a session should name, or None to leave Spark's.

    Parameters
    ----------
    settings : mapping
        The session's Spark settings so far (``spark.master``, and the user's own).
    python : str
        The executors' Python (:func:`worker_python`).

    Returns
    -------
    str or None
        :data:`jobs.runtime.worker_daemon.MODULE` for a local master whose workers run this
        interpreter (which has this project), when the settings name no daemon module of their own.
    """
    import shutil

    from .worker_daemon import MODULE

    if DAEMON_SETTING in settings or not str(settings.get("spark.master", "")).startswith("local"):
        return None
    found = shutil.which(python)
    same = found is not None and os.path.realpath(found) == os.path.realpath(sys.executable)
    return MODULE if same else None


@contextlib.contextmanager
def spark_output(quiet: bool) -> Iterator[None]:
    """Choose, for the sessions built inside the block, where a newly started JVM's output goes.

    Parameters
    ----------
    quiet : bool
        True: Ivy's dependency report, log4j's lines and the JVM's warnings go to a log file whose
        path :func:`build_session` prints on stderr, and only the console progress bar reaches the
        terminal. False (also outside any block): all of it goes to the terminal, as Spark does.

    Yields
    ------
    None
    """
    before = _spark_output["quiet"]
    _spark_output["quiet"] = bool(quiet)
    try:
        yield
    finally:
        _spark_output["quiet"] = before


def _is_progress(record: bytes) -> bool:
    """Whether a CR-ended piece of the JVM's stderr is the console progress bar (drawn or cleared)."""
    if not record.endswith(b"\r"):
        return False
    text = record.strip(b"\r")
    return not text.strip() or text.startswith(b"[Stage ")


def _relay_stderr(source: int, log, terminal: int) -> None:
    """Copy the JVM's stderr: the progress bar to ``terminal`` (a file descriptor), the rest to ``log``."""
    pending = b""
    with os.fdopen(source, "rb", buffering=0) as stream:
        while chunk := stream.read(65536):
            *records, pending = re.split(rb"(?<=[\r\n])", pending + chunk)
            bar = b"".join(r for r in records if _is_progress(r))
            rest = b"".join(r for r in records if not _is_progress(r))
            if rest:
                log.write(rest)
            if bar and terminal >= 0:
                try:
                    os.write(terminal, bar)
                except OSError:  # the terminal went away: keep draining so the JVM never blocks
                    terminal = -1
    if pending:
        log.write(pending)


def _launch_quiet_gateway(launch_conf):
    """Start the JVM with its output in a fresh log file; return (py4j gateway, log path).

    The JVM's stdout and log4j's lines (``LOG4J2_CONFIG``) go to the file; its stderr through
    :func:`_relay_stderr`, read from before the JVM starts so a long Ivy report cannot fill the pipe.
    """
    from pyspark.java_gateway import launch_gateway

    path = Path(tempfile.mkdtemp(prefix="wtsj-spark-")) / "spark.log"
    options = [f"-D{LOG_PROPERTY}={path}"]
    if LOG4J2_CONFIG.is_file():
        options.insert(0, f"-Dlog4j2.configurationFile={LOG4J2_CONFIG}")
    java_options = " ".join(shlex.quote(o) for o in options)
    user_options = launch_conf.get(DRIVER_OPTIONS)
    # The user's own options come last, so theirs win (a log4j2.configurationFile of their own too).
    launch_conf.set(DRIVER_OPTIONS, f"{java_options} {user_options}".strip() if user_options
                    else java_options)
    log = open(path, "ab", buffering=0)  # noqa: SIM115  (shared with the relay thread and the JVM)
    read_end, write_end = os.pipe()
    # The bar goes to file descriptor 2, the one the JVM would otherwise have inherited.
    relay = threading.Thread(target=_relay_stderr, args=(read_end, log, 2), name="spark-stderr", daemon=True)
    relay.start()
    try:
        gateway = launch_gateway(launch_conf, popen_kwargs={"stdout": log, "stderr": write_end})
    except Exception as exc:  # noqa: BLE001  (pyspark's own error says only that the JVM exited)
        os.close(write_end)
        relay.join(timeout=10)
        # The message is the last line that is not part of a Java stack trace.
        lines = [line for line in path.read_text(errors="replace").splitlines() if line.strip()
                 and not line[0].isspace()]
        last = lines[-1].strip() if lines else type(exc).__name__
        raise EnvironmentProblem(f"Spark's JVM did not start: {last} (Spark's log: {path})") from None
    os.close(write_end)
    return gateway, path


def build_session(master: str | None = "local[*]", app_name: str = "wtsj", conf: dict | None = None,
                  ui: bool = False, object_store: bool = False, class_archive: bool = True,
                  quick_jit: bool = False, worker_daemon: bool = True):
    """Create (or reuse) a Spark session with Delta Lake.

    The executors run the Python that ``spark.pyspark.python`` names (in ``conf``, or given to
    ``spark-submit``), else ``PYSPARK_PYTHON``, else this interpreter (see :func:`worker_python`).
    Inside ``with spark_output(quiet=True)`` a JVM started here writes its own output to a log
    file whose path is printed on stderr (see :func:`spark_output`).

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
    object_store : bool, optional
        Also load Hadoop's S3A connector (``hadoop-aws`` and its AWS SDK, from Maven) for
        ``s3a://`` folders; its ``fs.s3a.*`` settings come in ``conf``.
    class_archive : bool, optional
        A driver JVM started here maps the classes of :mod:`jobs.runtime.class_archive`'s archive,
        when setup has made it (its options come before ``spark.driver.extraJavaOptions``).
    quick_jit : bool, optional
        A driver JVM started here compiles with C1 only (:data:`QUICK_JIT`): seconds less for a
        small run, whose JVM work is mostly warming up; slower code for a long one.
    worker_daemon : bool, optional
        With a local master started here whose workers run this interpreter, the Python workers
        fork from :mod:`jobs.runtime.worker_daemon`, which has done their imports once, unless
        ``conf`` names another ``spark.python.daemon.module``.

    Returns
    -------
    pyspark.sql.SparkSession

    Raises
    ------
    EnvironmentProblem
        Java is missing or too old, or (quiet output) the JVM did not start.
    """
    major = java_major_version()
    if major < MIN_JAVA:
        raise EnvironmentProblem(f"Spark 4 needs Java {MIN_JAVA}+, found Java {major}")
    from pyspark import SparkConf, SparkContext
    from pyspark.sql import SparkSession

    settings = {
        "spark.app.name": app_name,
        "spark.jars.packages": DELTA_PACKAGE,
        "spark.sql.extensions": "io.delta.sql.DeltaSparkSessionExtension",
        "spark.sql.catalog.spark_catalog": "org.apache.spark.sql.delta.catalog.DeltaCatalog",
        "spark.ui.enabled": str(bool(ui)).lower(),
        "spark.ui.showConsoleProgress": str(bool(ui)).lower(),
        "spark.sql.execution.arrow.pyspark.enabled": "true",
    }
    if master:
        settings["spark.master"] = master
    settings.update({key: str(value) for key, value in (conf or {}).items()})
    from .class_archive import sharing_options

    # Only a JVM started here takes these (spark-submit's has started already).
    launching = SparkContext._gateway is None and "PYSPARK_GATEWAY_PORT" not in os.environ
    own = [*(sharing_options(driver_class_archive()) if class_archive and launching else []),
           *([QUICK_JIT] if quick_jit and launching else [])]
    if own:
        user = settings.get(DRIVER_OPTIONS)
        joined = " ".join(shlex.quote(o) for o in own)
        settings[DRIVER_OPTIONS] = f"{joined} {user}" if user else joined
    if object_store:
        from jobs.runtime.storage import HADOOP_AWS_PACKAGE

        packages = [p for p in settings["spark.jars.packages"].split(",") if p]
        settings["spark.jars.packages"] = ",".join(dict.fromkeys([*packages, HADOOP_AWS_PACKAGE]))
    quiet = False
    if SparkContext._active_spark_context is None:
        # Start (or, under spark-submit, join) the JVM first, as getOrCreate would, so that what it
        # was started with can be read before the executors' Python is chosen.
        gateway = None
        if _spark_output["quiet"] and SparkContext._gateway is None and "PYSPARK_GATEWAY_PORT" not in os.environ:
            gateway, log_path = _launch_quiet_gateway(SparkConf(loadDefaults=False).setAll(settings.items()))
            print(f"Spark's log: {log_path}", file=sys.stderr, flush=True)
            quiet = True
        SparkContext._ensure_initialized(gateway=gateway, conf=SparkConf(loadDefaults=False).setAll(settings.items()))
        started_with = SparkContext._jvm.java.lang.System.getProperty(PYTHON_SETTING)
        python = worker_python(conf, {PYTHON_SETTING: started_with} if started_with else {})
        # PySpark hands the executors the PYSPARK_PYTHON of the driver's environment.
        os.environ["PYSPARK_PYTHON"] = python
        os.environ.setdefault("PYSPARK_DRIVER_PYTHON", sys.executable)
        settings[PYTHON_SETTING] = python
        daemon = worker_daemon_module(settings, python) if worker_daemon and launching else None
        if daemon:
            settings[DAEMON_SETTING] = daemon
    builder = SparkSession.builder
    for key, value in settings.items():
        builder = builder.config(key, value)
    spark = builder.getOrCreate()
    spark.sparkContext.setLogLevel("WARN" if quiet or ui else "ERROR")
    return spark
