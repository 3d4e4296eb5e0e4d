"""``wtsj report``: write the browser report of a results folder (a static site that works offline)."""
from __future__ import annotations

import argparse
from pathlib import Path

from jobs.cli.errors import failures, report_failure
from jobs.cli.options import add_results_options, default_out


def add_report_arguments(parser: argparse.ArgumentParser) -> None:
    """Add the ``wtsj report`` options to a (sub)parser; its handler is :func:`run_report`.

    Parameters
    ----------
    parser : argparse.ArgumentParser
        The ``report`` subcommand's parser.

    Returns
    -------
    None
    """
    add_results_options(parser)
    parser.add_argument("-o", "--output", type=Path, default=Path("report"), metavar="DIR",
                        help="folder of the site, replaced if it holds a report (default: report); open DIR/index.html")
    parser.add_argument("--pair", nargs=2, action="append", default=[], metavar=("A", "B"),
                        help="also show this pair in full: matching matrix, best cuts, splice players (repeatable)")
    parser.add_argument("--featured", type=_count, default=24, metavar="N",
                        help="show in full the N pairs with the longest connections (default 24)")
    parser.add_argument("--players", type=_count, default=3, metavar="N",
                        help="splice players per pair shown in full: its N longest families (default 3)")
    parser.add_argument("--player-seconds", type=float, default=2.0, metavar="S",
                        help="a player shows S seconds before the cut and after the blend (default 2)")
    parser.set_defaults(handler=run_report)


def _count(text: str) -> int:
    value = int(text)
    if value < 0:
        raise argparse.ArgumentTypeError(f"must be >= 0, got {value}")
    return value


def run_report(args) -> int:
    """Run ``wtsj report``; print where the site is and return the exit status.

    Parameters
    ----------
    args : argparse.Namespace
        Parsed :func:`add_report_arguments` options.

    Returns
    -------
    int
        0 on success, 1 if the report could not be written.
    """
    from jobs.report.site import build_report
    from jobs.runtime.config import load_config

    try:
        out = default_out(args)
        summary = build_report(out, args.output, eps=args.eps, l=args.l, delta=args.delta,
                               pairs=[tuple(p) for p in args.pair], featured=args.featured, players=args.players,
                               seconds=args.player_seconds,
                               blend_seconds=load_config(args.config).splice.blend_seconds)
    except failures() as exc:
        return report_failure(exc)
    print(f"report of {summary.sequences} sequences, {summary.pairs} connectable pairs, {summary.connections} "
          f"connections ({len(summary.featured)} pairs in full, {summary.players} players): "
          f"{summary.files} files, {summary.bytes / 2**20:.1f} MB in {summary.seconds:.1f} s")
    for problem in summary.problems:
        print(f"  no splice for {problem}")
    print("  " + ", ".join(f"{name} {seconds:.1f} s" for name, seconds in summary.stages.items()))
    print(f"open {(summary.path / 'index.html').resolve().as_uri()}")
    return 0
