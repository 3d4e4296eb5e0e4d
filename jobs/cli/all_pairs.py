"""``wtsj all-pairs`` and ``spark-submit jobs/all_pairs.py``: options, the run, exit statuses, one-line errors.

:func:`run_from_args` loads the config, checks the lease before starting Spark (a busy folder
exits 75 at once), builds the session and runs :func:`jobs.pipeline.run.run_all_pairs`.
"""
from __future__ import annotations

import argparse
import sys
from pathlib import Path

from jobs.cli.errors import EXIT_BUSY, EXIT_FAILED, EXIT_OK, one_line
from jobs.runtime.config import Config, ConfigError, load_config
from jobs.pipeline.run import planned_pairs, run_all_pairs
from jobs.runtime.storage import folder_argument
from wtsj_core.join import METHODS


def build_parser() -> argparse.ArgumentParser:
    """Argument parser shared by ``spark-submit jobs/all_pairs.py`` and ``wtsj all-pairs``."""
    parser = argparse.ArgumentParser(
        prog="all_pairs.py", description="Join every pair of a mocap library; write connections to Delta."
    )
    add_arguments(parser)
    return parser


def add_arguments(parser: argparse.ArgumentParser) -> None:
    """Add the all-pairs options to ``parser``."""
    parser.epilog = (f"exit status: {EXIT_OK} done (or nothing new), {EXIT_FAILED} failed (one line on stderr "
                     f"says why), 2 wrong options, {EXIT_BUSY} another run holds the results folder (try later)")
    parser.add_argument("--library", type=folder_argument,
                        help="mocap library folder: a path, file:// or s3a://bucket/prefix URI (config paths.library)")
    parser.add_argument("--out", type=folder_argument,
                        help="results folder: a path, file:// or s3a://bucket/prefix URI (config paths.out)")
    parser.add_argument("--config", type=Path, help="TOML config (default: conf/default.toml)")
    parser.add_argument("--master", help="Spark master URL (config spark.master; ignored under spark-submit)")
    parser.add_argument("--eps", type=float, help="matching threshold (config join.eps)")
    length = parser.add_mutually_exclusive_group()
    length.add_argument("-l", "--min-length", dest="l", type=int,
                        help="minimum score in frames at the library frame rate (config join.l)")
    length.add_argument("--min-seconds", type=float, metavar="SECONDS",
                        help="the minimum length in seconds instead (config join.min_seconds)")
    parser.add_argument("--delta", type=float, help="block radius (config join.delta)")
    parser.add_argument("--method", choices=sorted(METHODS), help="refinement (config join.method)")
    parser.add_argument("--frame-rate", type=float, metavar="FPS",
                        help="resample every recording to this rate on ingest (config library.frame_rate)")
    parser.add_argument("--up", choices=("auto", "y", "z"), help="the files' up axis (config skeleton.up)")
    parser.add_argument("--joint-map", type=Path, metavar="FILE",
                        help="TOML of body point = \"joint name\" for a rig the built-in tables do not know "
                             "(config [skeleton.joints])")
    parser.add_argument("--partitions", type=int, help="tasks of the join stage (config spark.partitions)")
    parser.add_argument("--wait", type=float, metavar="SECONDS",
                        help="wait this long for a live run on the same --out to finish (config runs.wait; "
                             "default: exit 75 at once)")


def print_connections(config: Config, limit_per_pair: int = 3) -> None:
    """Print, per connectable pair, its longest connections under the config's parameters."""
    from jobs.results import library_connections, resolve_run

    j = config.join
    params = resolve_run(config.out, j.eps, j.l, j.delta)
    conns = library_connections(config.out, params)
    conns = conns.assign(neg_score=-conns.score).sort_values(["seq_a", "seq_b", "neg_score", "a_start"], kind="stable")
    for (a, b), group in conns.groupby(["seq_a", "seq_b"], sort=True):
        print(f"{a} x {b}: {len(group)} maximal connection(s); longest:")
        for r in group.head(limit_per_pair).itertuples():
            print(f"  {a}[{r.a_start}:{r.a_end}] ~ {b}[{r.b_start}:{r.b_end}]  "
                  f"score {r.score}  time scale {r.time_scale:.3f}")


def run_from_args(args, show_connections: bool = False) -> int:
    """Load the config from parsed arguments, run the job, print the summary; return exit status.

    Returns
    -------
    int
        :data:`jobs.cli.errors.EXIT_OK` when the run finished (or had nothing new),
        :data:`jobs.cli.errors.EXIT_BUSY` when another live run holds the results folder,
        :data:`jobs.cli.errors.EXIT_FAILED` for anything else (one line on stderr says what).
    """
    import os

    from jobs.runtime.config import read_joint_map
    from jobs.results_folder.folder_format import FolderFormatError
    from jobs.results_folder.lease import LeaseBusy, read_holder
    from jobs.runtime.session import EnvironmentProblem, build_session
    from jobs.runtime.storage import absolute, is_object_store, use_settings

    try:
        config = load_config(
            args.config, eps=args.eps, l=args.l, min_seconds=args.min_seconds, delta=args.delta,
            method=args.method, library=absolute(args.library) if args.library else None,
            out=absolute(args.out) if args.out else None,
            master=args.master, partitions=args.partitions, wait=args.wait, frame_rate=args.frame_rate,
            up=args.up, joints=read_joint_map(args.joint_map) if args.joint_map else None,
        )
        use_settings(config.storage)
        if not is_object_store(config.library) and not Path(config.library).is_dir():
            raise ConfigError(f"library folder not found: {config.library}")
        holder = read_holder(config.out, config.runs.lease_timeout) if config.runs.wait == 0 else None
        if holder is not None and not holder.dead:  # busy: no Spark start needed
            raise LeaseBusy(f"{config.out} is busy: {holder.describe()} holds its lease")
        under_submit = "PYSPARK_GATEWAY_PORT" in os.environ and not args.master
        ui = config.spark.ui == "on" or (config.spark.ui == "auto" and sys.stderr.isatty())
        spark = build_session(None if under_submit else config.spark.master, conf=session_conf(config), ui=ui,
                              object_store=is_object_store(config.out) or is_object_store(config.library),
                              quick_jit=quick_jit(config))
        if ui and spark.sparkContext.uiWebUrl:
            print(f"Spark UI: {spark.sparkContext.uiWebUrl}")
        from jobs.runtime.shipping import ship_project

        shipped = ship_project(spark)
        if shipped is not None:
            print(f"shipped {shipped.name} to the executors of {spark.sparkContext.master}")
    except LeaseBusy as exc:
        return _busy(exc)
    except (ConfigError, EnvironmentProblem, ValueError) as exc:
        print(f"wtsj: {one_line(exc)}", file=sys.stderr)
        return EXIT_FAILED
    rate = config.ingest.frame_rate
    print(f"library {config.library} -> {config.out}; eps {config.join.eps}, l {config.join.l} "
          f"({config.join.l / rate:g} s at {rate:g} fps), delta {config.join.delta}, method {config.join.method}")
    try:
        summary = run_all_pairs(spark, config, partitions=config.spark.partitions or None)
    except LeaseBusy as exc:
        return _busy(exc)
    except FolderFormatError as exc:
        print(f"wtsj: {exc}", file=sys.stderr)
        return EXIT_FAILED
    except BrokenPipeError:
        raise  # the reader of the output went away: ended quietly by the caller
    except Exception as exc:  # noqa: BLE001  (one line for the user; the run rolled itself back)
        print(f"wtsj: the run failed: {failure_line(exc)}; nothing it wrote is visible to readers "
              f"(fix the cause and run again)", file=sys.stderr)
        return EXIT_FAILED
    print("\n".join(summary.lines()))
    if show_connections and summary.status in ("done", "nothing new"):
        print_connections(config)
    return EXIT_OK


QUICK_RUN_PAIRS = 50_000  # spark.jit = "auto": at most this many pairs to join run on C1 alone


def quick_jit(config: Config) -> bool:
    """Whether the run's driver JVM compiles with C1 only (``spark.jit``; "auto" by the run's size).

    Parameters
    ----------
    config : Config

    Returns
    -------
    bool
        True for "quick", False for "full"; for "auto", whether the run would join at most
        :data:`QUICK_RUN_PAIRS` pairs (:func:`jobs.pipeline.run.planned_pairs`). An estimate
        that fails (the run will say why) counts as a large run.
    """
    if config.spark.jit != "auto":
        return config.spark.jit == "quick"
    try:
        return planned_pairs(config) <= QUICK_RUN_PAIRS
    except Exception:  # noqa: BLE001  (only the compilers are chosen here)
        return False


def session_conf(config: Config) -> dict:
    """The Spark settings of a run: ``config.spark.conf``, plus the S3A connector's when a folder is on S3.

    Parameters
    ----------
    config : Config

    Returns
    -------
    dict
        The configured settings win over the connector's defaults.
    """
    from jobs.runtime.storage import is_object_store, spark_settings

    if not (is_object_store(config.out) or is_object_store(config.library)):
        return dict(config.spark.conf)
    return {**spark_settings(config.storage), **config.spark.conf}


def _busy(exc) -> int:
    print(f"wtsj: {exc}; not started (exit {EXIT_BUSY}: try again later, or pass --wait SECONDS)", file=sys.stderr)
    return EXIT_BUSY


def failure_line(exc: BaseException) -> str:
    """One line for an exception, Spark's included (the Java exception's first line, not its trace)."""
    java = getattr(exc, "java_exception", None)
    if java is not None:
        try:
            return one_line(Exception(str(java.toString()).splitlines()[0]))
        except Exception:  # noqa: BLE001  (the gateway may be gone)
            pass
    text = str(exc).strip().splitlines()
    first = next((line for line in text if line.strip()), type(exc).__name__)
    return f"{type(exc).__name__}: {first.strip()}"[:500]
