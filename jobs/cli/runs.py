"""``wtsj runs``: the runs log of a results folder, with each run's stages."""
from __future__ import annotations

import argparse
import json

import pandas as pd

from jobs.cli.errors import failures, report_failure
from jobs.cli.options import default_out
from jobs.cli.options import add_config_option
from jobs.results import run_table
from jobs.runtime.storage import folder_argument
from jobs.serving.text_table import format_table

def add_runs_arguments(parser: argparse.ArgumentParser) -> None:
    """Add the ``wtsj runs`` options to a (sub)parser; its handler is :func:`run_runs`.

    Parameters
    ----------
    parser : argparse.ArgumentParser
        The ``runs`` subcommand's parser.

    Returns
    -------
    None
    """
    parser.add_argument("run_id", nargs="?", metavar="RUN_ID", help="show only this run")
    parser.add_argument("--out", type=folder_argument, metavar="DIR",
                        help="results folder: a path, file:// or s3a://bucket/prefix URI (default: config paths.out)")
    add_config_option(parser)
    parser.add_argument("--last", type=int, metavar="N", help="only the N latest runs")
    parser.add_argument("--stages", action="store_true", help="list each run's stages (seconds, rows, shuffle)")
    parser.add_argument("--format", choices=("table", "json"), default="table", help="output format")
    parser.set_defaults(handler=run_runs)


def run_runs(args) -> int:
    """Run ``wtsj runs``; print the runs and return the exit status.

    Parameters
    ----------
    args : argparse.Namespace
        Parsed :func:`add_runs_arguments` options.

    Returns
    -------
    int
        0 on success, 1 if the folder could not be read.
    """
    from jobs.results_folder.folder_format import check_folder
    from jobs.results import QueryError

    try:
        out = default_out(args)
        check_folder(out)
        runs = run_table(out)
        if args.run_id is not None:
            runs = runs[runs.run_id == args.run_id]
            if runs.empty:
                raise QueryError(f"no run {args.run_id!r} in {out}")
        if args.last is not None:
            runs = runs.tail(max(args.last, 0))
    except failures() as exc:
        return report_failure(exc)
    print(format_runs(runs, args.format, stages=args.stages or args.run_id is not None))
    return 0


def _stages(run) -> list[dict]:
    stages = run.get("stages")
    return [dict(s) for s in stages] if stages is not None and not isinstance(stages, float) else []


def format_runs(runs: pd.DataFrame, fmt: str = "table", stages: bool = False) -> str:
    """Render runs as a text table (with stage lines if asked) or as JSON.

    Parameters
    ----------
    runs : pandas.DataFrame
        From :func:`jobs.results.run_table`.
    fmt : {"table", "json"}
        Output format.
    stages : bool
        Add each run's stages.

    Returns
    -------
    str
        Without a trailing newline.
    """
    if fmt == "json":
        records = []
        for r in runs.to_dict("records"):
            record = {k: (v.isoformat() if hasattr(v, "isoformat") else v) for k, v in r.items()
                      if k not in ("stages", "projection")}
            record = {k: (None if isinstance(v, float) and v != v else v) for k, v in record.items()}
            record["stages"] = _stages(r)
            records.append(record)
        return json.dumps(records, default=str)
    if runs.empty:
        return "no runs yet"
    header = ("run", "status", "started (UTC)", "seconds", "eps", "l", "delta", "sequences", "pairs",
              "refined", "connectable", "connections")
    records = runs.to_dict("records")
    cells = [_run_cells(r) for r in records]
    if not stages:
        return format_table(header, cells)
    blocks = []
    for record, row in zip(records, cells):
        blocks.append(format_table(header, [row]))
        if _stages(record):
            rows = [(s["stage"], f"{s['seconds']:.1f}", f"{s['rows_in']:,}", f"{s['rows_out']:,}",
                     _megabytes(s["shuffle_read"]), _megabytes(s["shuffle_write"])) for s in _stages(record)]
            table = format_table(("stage", "seconds", "rows in", "rows out", "shuffle read MB", "shuffle write MB"),
                                 rows)
            blocks.append("\n".join("    " + line for line in table.splitlines()))
    return "\n".join(blocks)


def _megabytes(n) -> str:
    return "n/a" if n is None or n != n else f"{n / 2**20:.1f}"


def _run_cells(r: dict) -> tuple:
    done = r["status"] == "done"

    def count(key):
        value = r.get(key)
        return str(int(value)) if done and value is not None and value == value else "-"

    return (r["run_id"], r["status"], str(r["started_at"])[:19], f"{r['seconds']:.1f}" if done else "-",
            f"{r['eps']:g}" if done else "-", count("l"), f"{r['delta']:g}" if done else "-",
            count("sequences_total"), count("pairs_considered"), count("pairs_refined"),
            count("connectable_pairs"), count("connections"))
