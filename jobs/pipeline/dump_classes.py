"""Make the driver JVM's class-data-sharing archive: run the job once on the sample and dump.

The archive and its use are :mod:`jobs.runtime.class_archive`'s; this is setup's step that makes
it, as :mod:`jobs.pipeline.precompile` fills the numba caches.

Usage::

    python -m jobs.pipeline.dump_classes [--if-missing] [--library DIR]
"""
from __future__ import annotations

import argparse
import os
import sys
import tempfile
from pathlib import Path

from jobs.runtime.class_archive import PREFIX, SUFFIX
from jobs.runtime.session import driver_class_archive


class ArchiveProblem(RuntimeError):
    """The archive could not be made; the message says why (the job still runs without it)."""


def make_archive(library: Path | None = None, timeout: float = 600) -> Path:
    """Run the job once on ``library`` in a JVM that dumps its classes at exit; keep its archive.

    Parameters
    ----------
    library : Path, optional
        A small mocap library; the bundled sample by default.
    timeout : float
        Seconds the dumping process may take.

    Returns
    -------
    Path
        The archive (:func:`jobs.runtime.session.driver_class_archive`). It appears complete or
        not at all: the JVM writes a file of its own, renamed into place after the JVM has
        exited. Archives of other installs in the folder are removed.

    Raises
    ------
    ArchiveProblem
        The dumping run failed or the JVM wrote no archive.
    """
    import subprocess

    target = driver_class_archive()
    target.parent.mkdir(parents=True, exist_ok=True)
    partial = target.with_name(f".{target.name}.{os.getpid()}.partial")
    command = [sys.executable, "-m", "jobs.pipeline.dump_classes", "--dump-to", str(partial)]
    if library is not None:
        command += ["--library", str(library)]
    try:
        done = subprocess.run(command, capture_output=True, text=True, timeout=timeout)
        if done.returncode != 0 or not partial.is_file() or partial.stat().st_size == 0:
            last = (done.stderr.strip().splitlines() or ["no output"])[-1]
            raise ArchiveProblem(f"the JVM wrote no class archive (exit {done.returncode}): {last}")
        os.replace(partial, target)
    except subprocess.TimeoutExpired:
        raise ArchiveProblem(f"making the class archive took over {timeout:g} s") from None
    finally:
        partial.unlink(missing_ok=True)
    for old in target.parent.glob(f"{PREFIX}*{SUFFIX}"):
        if old != target:
            old.unlink(missing_ok=True)
    return target


def _dump(partial: Path, library: Path | None) -> None:
    # The dumping JVM: run the job on the sample, then let the JVM exit normally, which writes
    # the archive, and wait for it.
    from pyspark import SparkContext

    from jobs.runtime.config import load_config
    from jobs.runtime.session import build_session, spark_output

    from .precompile import SAMPLE
    from .run import run_all_pairs

    # C1 only: the archive holds classes, not compiled code, and C2 only slows this short run.
    with spark_output(quiet=True):
        spark = build_session("local[*]", app_name="wtsj-class-archive", class_archive=False, quick_jit=True,
                              conf={"spark.driver.extraJavaOptions": f"-XX:ArchiveClassesAtExit={partial}"})
    with tempfile.TemporaryDirectory(prefix="wtsj-class-archive-") as out:
        config = load_config(None, library=str(library or SAMPLE), out=out)
        run_all_pairs(spark, config, log=lambda line: None)
        spark.read.format("delta").load(os.path.join(out, "connections")).count()
    proc = SparkContext._gateway.proc
    spark.stop()
    proc.stdin.close()  # the gateway exits on end of input; the JVM dumps as it exits
    proc.wait(timeout=300)


def main(argv: list[str] | None = None) -> int:
    """``python -m jobs.pipeline.dump_classes``: make the archive; return the exit status."""
    parser = argparse.ArgumentParser(prog="python -m jobs.pipeline.dump_classes",
                                     description="Dump the Spark driver's classes into a CDS archive "
                                                 "that later runs start from.")
    parser.add_argument("--if-missing", action="store_true", help="do nothing when the archive exists")
    parser.add_argument("--library", type=Path, help="the library the dumping run joins (default: the sample)")
    parser.add_argument("--dump-to", type=Path, help=argparse.SUPPRESS)
    args = parser.parse_args(argv)
    if args.dump_to is not None:
        _dump(args.dump_to, args.library)
        return 0
    if args.if_missing and driver_class_archive().is_file():
        return 0
    print("class archive: running the job once on the sample to dump the Spark driver's classes", flush=True)
    try:
        path = make_archive(args.library)
    except ArchiveProblem as exc:
        print(f"class archive: {exc}; Spark starts without it", file=sys.stderr)
        return 1
    print(f"class archive: {path} ({path.stat().st_size / 2**20:.0f} MiB)")
    return 0


if __name__ == "__main__":
    sys.exit(main())
