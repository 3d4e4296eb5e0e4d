"""Options shared by several commands: a results folder's (``query``, ``plot``), Spark's output."""
from __future__ import annotations

import argparse
from pathlib import Path

from jobs.runtime.storage import folder_argument


def add_results_options(parser: argparse.ArgumentParser) -> None:
    """Add ``--out DIR`` and the parameter set options ``--eps``, ``-l``, ``--delta`` to ``parser``.

    Parameters
    ----------
    parser : argparse.ArgumentParser
        A subcommand's parser.

    Returns
    -------
    None
    """
    parser.add_argument("--out", type=folder_argument, metavar="DIR",
                        help="results folder: a path, file:// or s3a://bucket/prefix URI (default: config paths.out)")
    add_config_option(parser)
    parser.add_argument("--eps", type=float, metavar="E", help="parameter set (default: the latest finished run's)")
    parser.add_argument("-l", "--min-length", dest="l", type=int, help="parameter set")
    parser.add_argument("--delta", type=float, metavar="D", help="parameter set")


def add_config_option(parser: argparse.ArgumentParser) -> None:
    """Add ``--config FILE`` to a reader: its ``paths.out`` and ``[storage]`` section (S3 endpoint).

    Parameters
    ----------
    parser : argparse.ArgumentParser
        A subcommand's parser.

    Returns
    -------
    None
    """
    parser.add_argument("--config", type=Path, help="TOML config: paths.out, the [storage] section (S3 endpoint) "
                                                    "and splice.blend_seconds (default: conf/default.toml)")


def add_verbose_option(parser: argparse.ArgumentParser) -> None:
    """Add ``--verbose`` to a command that starts Spark (``all-pairs``, ``demo``).

    Parameters
    ----------
    parser : argparse.ArgumentParser
        A subcommand's parser.

    Returns
    -------
    None
    """
    parser.add_argument("--verbose", action="store_true",
                        help="show Spark's own output (Ivy's report, log4j's lines) on the terminal; by default "
                             "it goes to a log file whose path is printed")


def default_out(args) -> Path:
    """The results folder of a command: ``--out``, or the default config's ``paths.out``.

    Parameters
    ----------
    args : argparse.Namespace
        Parsed options (``out`` may be None).

    Returns
    -------
    pathlib.Path
    """
    if getattr(args, "out", None) is not None:
        return args.out
    from jobs.runtime.config import load_config

    return load_config(getattr(args, "config", None)).out
