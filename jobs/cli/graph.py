"""``wtsj graph``: export the motion graph (sequences, transition families) as GraphML or JSON."""
from __future__ import annotations

import argparse
from pathlib import Path

from jobs.cli.errors import failures, report_failure
from jobs.cli.options import add_results_options, default_out


def add_graph_arguments(parser: argparse.ArgumentParser) -> None:
    """Add the ``wtsj graph`` options to a (sub)parser; its handler is :func:`run_graph`.

    Parameters
    ----------
    parser : argparse.ArgumentParser
        The ``graph`` subcommand's parser.

    Returns
    -------
    None
    """
    add_results_options(parser)
    parser.add_argument("-o", "--output", type=Path, default=Path("motion-graph.graphml"), metavar="FILE",
                        help="FILE.graphml or FILE.json (networkx node-link) (default motion-graph.graphml)")
    parser.set_defaults(handler=run_graph)


def run_graph(args) -> int:
    """Run ``wtsj graph``; print what was written and return the exit status.

    Parameters
    ----------
    args : argparse.Namespace
        Parsed :func:`add_graph_arguments` options.

    Returns
    -------
    int
        0 on success, 1 if the graph could not be made.
    """
    from jobs.serving.graph import motion_graph, write_graph

    try:
        data = motion_graph(default_out(args), args.eps, args.l, args.delta)
        written = write_graph(data, args.output)
    except failures() as exc:
        return report_failure(exc)
    print(f"wrote {written}: {len(data['nodes'])} sequences, {len(data['edges'])} transition families")
    return 0
