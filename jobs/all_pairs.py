"""The all-pairs job's entry point: library -> sequences -> blocks -> grid join -> pair filter -> connections.

Run it embedded (``wtsj all-pairs --library DIR --out DIR``) or through ``spark-submit``::

    PYSPARK_PYTHON=.venv/bin/python .venv/bin/spark-submit \\
        --packages io.delta:delta-spark_2.13:4.1.0 jobs/all_pairs.py --library DIR --out DIR

The stages are in :mod:`jobs.pipeline`; :func:`jobs.pipeline.run.run_all_pairs` runs them once.
"""
from __future__ import annotations

import argparse
import sys
from pathlib import Path

if __package__ in (None, ""):  # launched as a file by spark-submit
    sys.path.insert(0, str(Path(__file__).resolve().parents[1]))

from jobs.cli.errors import EXIT_FAILED, EXIT_OK  # noqa: E402
from jobs.config import Config, ConfigError, load_config  # noqa: E402
from jobs.pipeline import tables  # noqa: E402
from jobs.pipeline.run import run_all_pairs  # noqa: E402
from jobs.pipeline.runs import params_condition  # noqa: E402
from wtsj_core.join import METHODS  # noqa: E402

__all__ = ["add_arguments", "build_parser", "main", "print_connections", "run_all_pairs", "run_from_args"]


def build_parser() -> argparse.ArgumentParser:
    """Argument parser shared by ``spark-submit jobs/all_pairs.py`` and ``wtsj all-pairs``."""
    parser = argparse.ArgumentParser(
        prog="all_pairs.py", description="Join every pair of a mocap library; write connections to Delta."
    )
    add_arguments(parser)
    return parser


def add_arguments(parser: argparse.ArgumentParser) -> None:
    """Add the all-pairs options to ``parser``."""
    parser.add_argument("--library", type=Path, help="mocap library folder (config paths.library)")
    parser.add_argument("--out", type=Path, help="results folder (config paths.out)")
    parser.add_argument("--config", type=Path, help="TOML config (default: conf/default.toml)")
    parser.add_argument("--master", help="Spark master URL (config spark.master; ignored under spark-submit)")
    parser.add_argument("--eps", type=float, help="matching threshold (config join.eps)")
    parser.add_argument("-l", "--min-length", dest="l", type=int, help="minimum score (config join.l)")
    parser.add_argument("--delta", type=float, help="block radius (config join.delta)")
    parser.add_argument("--method", choices=sorted(METHODS), help="refinement (config join.method)")
    parser.add_argument("--partitions", type=int, help="tasks of the join stage (config spark.partitions)")


def print_connections(spark, config: Config, limit_per_pair: int = 3) -> None:
    """Print, per connectable pair, its longest connections under the config's parameters."""
    from pyspark.sql import Window
    from pyspark.sql import functions as F

    from jobs.pipeline.schemas import CONNECTIONS

    conns = tables.read_table(spark, str(config.out), "connections", CONNECTIONS).where(params_condition(config.join))
    ranked = conns.withColumn(
        "rank", F.row_number().over(Window.partitionBy("seq_a", "seq_b").orderBy(F.desc("score"), "a_start"))
    )
    counts = {(r.seq_a, r.seq_b): r["count"] for r in conns.groupBy("seq_a", "seq_b").count().collect()}
    rows = ranked.where(F.col("rank") <= limit_per_pair).orderBy("seq_a", "seq_b", "rank").collect()
    last = None
    for r in rows:
        if (r.seq_a, r.seq_b) != last:
            last = (r.seq_a, r.seq_b)
            print(f"{r.seq_a} x {r.seq_b}: {counts[last]} maximal connection(s); longest:")
        print(f"  {r.seq_a}[{r.a_start}:{r.a_end}] ~ {r.seq_b}[{r.b_start}:{r.b_end}]  "
              f"score {r.score}  time scale {r.time_scale:.3f}")


def run_from_args(args, show_connections: bool = False) -> int:
    """Load the config from parsed arguments, run the job, print the summary; return exit status."""
    import os

    from jobs.session import EnvironmentProblem, build_session

    try:
        config = load_config(
            args.config, eps=args.eps, l=args.l, delta=args.delta, method=args.method,
            library=args.library.resolve() if args.library else None,
            out=args.out.resolve() if args.out else None,
            master=args.master, partitions=args.partitions,
        )
        if not Path(config.library).is_dir():
            raise ConfigError(f"library folder not found: {config.library}")
        under_submit = "PYSPARK_GATEWAY_PORT" in os.environ and not args.master
        spark = build_session(None if under_submit else config.spark.master, conf=config.spark.conf)
    except (ConfigError, EnvironmentProblem, ValueError) as exc:
        print(f"wtsj: {exc}", file=sys.stderr)
        return EXIT_FAILED
    print(f"library {config.library} -> {config.out}; eps {config.join.eps}, l {config.join.l}, "
          f"delta {config.join.delta}, method {config.join.method}")
    summary = run_all_pairs(spark, config, partitions=config.spark.partitions or None)
    print("\n".join(summary.lines()))
    if show_connections:
        print_connections(spark, config)
    return EXIT_OK


def main(argv: list[str] | None = None) -> int:
    """Entry point for ``spark-submit jobs/all_pairs.py``."""
    return run_from_args(build_parser().parse_args(argv))


if __name__ == "__main__":
    sys.exit(main())
