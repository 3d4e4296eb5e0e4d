"""The ``wtsj`` command line: join recordings, run the all-pairs job, query and plot its results.

The top of the import graph: commands parse options and call the serving, plotting and pipeline
modules; nothing below imports from here except the exit statuses of :mod:`jobs.cli.errors`.
"""
from __future__ import annotations

import argparse
import json
import sys
from pathlib import Path

from jobs.cli.errors import EXIT_FAILED, reader_gone
from jobs.runtime.config import ConfigError, load_config
from wtsj_core.join import METHODS


def _add_join_options(parser: argparse.ArgumentParser) -> None:
    parser.add_argument("--config", type=Path, help="TOML config (default: conf/default.toml)")
    parser.add_argument("--eps", type=float, help="matching threshold (config join.eps)")
    parser.add_argument("-l", "--min-length", dest="l", type=int, help="minimum score (config join.l)")
    parser.add_argument("--method", choices=sorted(METHODS), help="refinement (config join.method)")
    parser.add_argument("--format", choices=["table", "json"], default="table", help="output format")


def build_parser() -> argparse.ArgumentParser:
    """Return the argument parser of the ``wtsj`` command."""
    parser = argparse.ArgumentParser(
        prog="wtsj",
        description="Warping time series join (l-epsilon-join) of motion capture data.",
    )
    commands = parser.add_subparsers(dest="command", required=True, metavar="COMMAND")
    join = commands.add_parser("join", help="join two recordings (AMC or BVH) and print their maximal l-connections")
    join.add_argument("p", type=Path, metavar="P", help="first recording (rows)")
    join.add_argument("q", type=Path, metavar="Q", help="second recording (columns)")
    join.add_argument("--asf", type=Path, help="skeleton file (default: NN.asf beside each AMC file)")
    join.add_argument("--frame-rate", type=float, metavar="FPS",
                      help="resample both to this rate first (config library.frame_rate)")
    _add_join_options(join)
    all_pairs = commands.add_parser(
        "all-pairs", help="run the Spark all-pairs job over a library, writing Delta tables"
    )
    from jobs.cli.all_pairs import add_arguments
    from jobs.cli.options import add_verbose_option

    add_arguments(all_pairs)
    add_verbose_option(all_pairs)
    demo = commands.add_parser(
        "demo", help="run the all-pairs job on the bundled sample library and print what it found"
    )
    add_arguments(demo)
    add_verbose_option(demo)
    from jobs.cli.query import add_query_arguments

    add_query_arguments(commands.add_parser(
        "query", help="connectable sequences of a library sequence or a new recording (Table II)"
    ))
    from jobs.cli.plot import add_plot_arguments

    add_plot_arguments(commands.add_parser("plot", help="draw a pair's matching matrix or the library's connections"))
    from jobs.cli.runs import add_runs_arguments

    add_runs_arguments(commands.add_parser("runs", help="the runs of a results folder, with their stages"))
    from jobs.cli.graph import add_graph_arguments

    add_graph_arguments(commands.add_parser("graph", help="export the motion graph (sequences, transition families)"))
    from jobs.cli.splice import add_splice_arguments

    add_splice_arguments(commands.add_parser(
        "splice", help="write a motion that plays A, then continues with B where they connect (BVH or AMC)"))
    from jobs.cli.report import add_report_arguments

    add_report_arguments(commands.add_parser(
        "report", help="write a static browser report: library map, sequence tables, pairs, splice players"))
    return parser


def _connection_records(connections) -> list[dict]:
    return [
        {
            "p_start": c.p_start, "p_end": c.p_end, "q_start": c.q_start, "q_end": c.q_end,
            "score": c.score, "time_scale": round(c.time_scale, 4),
        }
        for c in connections
    ]


def _print_connections(title: str, connections, fmt: str) -> None:
    if fmt == "json":
        print(json.dumps({"pair": title, "connections": _connection_records(connections)}))
        return
    print(f"{title}: {len(connections)} maximal l-connection(s)")
    for c in connections:
        print(f"  P[{c.p_start}:{c.p_end}] ~ Q[{c.q_start}:{c.q_end}]  score {c.score:5d}  time scale {c.time_scale:.3f}")


def _run_join(args, config) -> int:
    from wtsj_core import l_eps_join
    from wtsj_core.mocap import load_features

    settings = config.ingest
    read = lambda path: load_features(path, args.asf, frame_rate=settings.frame_rate,  # noqa: E731
                                      joint_map=dict(settings.joint_map), up=settings.up)
    P, Q = read(args.p), read(args.q)
    j = config.join
    result = l_eps_join(P, Q, j.eps, j.l, method=j.method)
    _print_connections(f"{args.p.stem} x {args.q.stem}", result, args.format)
    return 0


def main(argv: list[str] | None = None) -> int:
    """Run the ``wtsj`` command; returns the process exit status.

    When the reader of standard output goes away early (``wtsj runs | head -1``), the command
    ends quietly with status 1 instead of a ``BrokenPipeError`` traceback.
    """
    try:
        try:
            return _dispatch(argv)
        finally:
            sys.stdout.flush()  # here, so that a closed pipe shows up inside the try
    except BrokenPipeError:
        return reader_gone()


def run() -> None:
    """The ``wtsj`` program: :func:`main`, then end the process with its status, whatever the exit does.

    Native libraries (delta-rs, Arrow, the JVM's gateway) now and then abort at interpreter exit
    ("terminate called without an active exception"), which would turn an answered command into
    status 134. So once the output is flushed and Spark is stopped, the process ends at once with
    the status :func:`main` returned.

    Returns
    -------
    None
        Does not return.
    """
    import os

    try:
        code = main()
    except SystemExit as exc:  # argparse's usage errors and --help
        code = exc.code if isinstance(exc.code, int) else (0 if exc.code is None else EXIT_FAILED)
        if exc.code is not None and not isinstance(exc.code, int):
            print(exc.code, file=sys.stderr)
    except KeyboardInterrupt:
        code = 130
    for stream in (sys.stdout, sys.stderr):
        try:
            stream.flush()
        except (OSError, ValueError):
            pass
    _stop_spark()
    os._exit(code)


def _stop_spark() -> None:
    # Only if this command started Spark (pyspark is imported then): its shutdown would have run at exit.
    if "pyspark" not in sys.modules:
        return
    from pyspark.sql import SparkSession

    session = SparkSession.getActiveSession()
    if session is not None:
        try:
            session.stop()
        except Exception:  # noqa: BLE001  (the status is decided already)
            pass


def _dispatch(argv: list[str] | None) -> int:
    args = build_parser().parse_args(argv)
    if args.command in ("query", "plot", "runs", "graph", "splice", "report"):
        try:
            from jobs.runtime.storage import use_settings

            use_settings(load_config(args.config).storage)  # where an s3a:// folder's S3 API answers
        except ConfigError as exc:
            print(f"wtsj: {exc}", file=sys.stderr)
            return EXIT_FAILED
        return args.handler(args)
    if args.command in ("all-pairs", "demo"):
        from jobs.cli.all_pairs import run_from_args
        from jobs.runtime.session import spark_output

        with spark_output(quiet=not args.verbose):
            return run_from_args(args, show_connections=args.command == "demo")
    try:
        config = load_config(args.config, eps=args.eps, l=args.l, method=args.method, frame_rate=args.frame_rate)
        return _run_join(args, config)
    except BrokenPipeError:
        raise
    except (ConfigError, ValueError, OSError) as exc:
        print(f"wtsj: {exc}", file=sys.stderr)
        return EXIT_FAILED
