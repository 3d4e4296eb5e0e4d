"""What the paper's experiments share: options, the library, the random pairs, the sweeps, output.

Each figure script calls :func:`context_from_args`; ``python -m benchmarks.paper`` builds one
context for all of them, so the library is read and each sweep is measured once per run.
"""
from __future__ import annotations

import argparse
import csv
import time
from dataclasses import dataclass, field
from pathlib import Path

import matplotlib

matplotlib.use("Agg")

from benchmarks.common import machine_info  # noqa: E402
from benchmarks.paper.library import LIBRARIES, MAX_FRAMES, MIN_FRAMES, QUICK_LIBRARIES, Library, load_library, \
    random_pairs  # noqa: E402
from wtsj_core import summarize  # noqa: E402

# The paper's defaults (Sec. VI-B, VI-C) and the values each figure varies.
EPS, L, DELTA = 0.25, 60, 0.1
EPS_VALUES = (0.15, 0.2, 0.25, 0.3, 0.35, 0.4)
L_VALUES = (20, 40, 60, 80, 100, 120)
DELTA_VALUES = (0.05, 0.1, 0.15, 0.2, 0.3)
FULL = {"pairs": 10_000, "cost_pairs": 1_000, "libraries": tuple(LIBRARIES)}
QUICK = {"pairs": 1_000, "cost_pairs": 200, "libraries": QUICK_LIBRARIES}


@dataclass
class Context:
    """One run of the experiments: settings, data and the measurements made so far.

    Attributes
    ----------
    out : Path
        Folder of the PNG and CSV files.
    library : Library
        The sequences.
    pairs : list of tuple
        The random pairs of the connectivity experiments (Fig. 13, 14).
    cost_pairs : list of tuple
        The first of them, for the cost experiments (Fig. 16-22).
    seed : int
        Seed of the pair draw.
    quick : bool
        Smaller sample, for a look in minutes.
    cache : dict
        Sweeps already measured in this run, by name.
    """

    out: Path
    library: Library
    pairs: list
    cost_pairs: list
    seed: int
    quick: bool
    cache: dict = field(default_factory=dict)
    _summaries: dict = field(default_factory=dict)

    def summaries(self, delta: float) -> dict:
        """``summarize(features, delta)`` of every sequence (computed once per delta)."""
        if delta not in self._summaries:
            self._summaries[delta] = {k: summarize(v, delta) for k, v in self.library.features.items()}
        return self._summaries[delta]

    def write_csv(self, name: str, header, rows) -> Path:
        """Write ``rows`` under ``header`` to ``out/name``; returns the path."""
        path = self.out / name
        with open(path, "w", newline="", encoding="utf-8") as handle:
            writer = csv.writer(handle)
            writer.writerow(header)
            writer.writerows(rows)
        return path

    def save(self, fig, name: str) -> Path:
        """Save a matplotlib figure as ``out/name`` (PNG, 120 dpi); returns the path."""
        path = self.out / name
        fig.savefig(path, dpi=120, bbox_inches="tight")
        return path

    def describe(self) -> str:
        """The data and sample this run measured, for the start of every script's output."""
        machine = machine_info()
        return (f"machine: nproc {machine['nproc']}, {machine['cpu']}\n{self.library.describe()}\n"
                f"{len(self.library.ids)} sequences; {len(self.pairs)} random pairs (seed {self.seed}), "
                f"the first {len(self.cost_pairs)} for the cost figures"
                + (" [quick]" if self.quick else ""))


def add_arguments(parser: argparse.ArgumentParser) -> None:
    """Add the options every experiment script takes.

    Parameters
    ----------
    parser : argparse.ArgumentParser

    Returns
    -------
    None
    """
    parser.add_argument("--out", type=Path, required=True, metavar="DIR", help="folder for the PNG and CSV files")
    parser.add_argument("--quick", action="store_true",
                        help=f"a small sample ({QUICK['pairs']} pairs, libraries {', '.join(QUICK_LIBRARIES)})")
    parser.add_argument("--pairs", type=int, metavar="N", help="random pairs (default 10,000; quick 1,000)")
    parser.add_argument("--cost-pairs", type=int, metavar="N",
                        help="pairs timed in the cost figures (default 1,000; quick 200)")
    parser.add_argument("--library", action="append", metavar="NAME|DIR",
                        help=f"library to use, repeatable: {', '.join(LIBRARIES)} or a folder "
                             "(default: all; quick: the unpacked ones)")
    parser.add_argument("--min-frames", type=int, default=MIN_FRAMES, help=f"shortest sequence kept (default {MIN_FRAMES})")
    parser.add_argument("--max-frames", type=int, default=MAX_FRAMES, help=f"longest sequence kept (default {MAX_FRAMES})")
    parser.add_argument("--files-per-library", type=int, metavar="N", help="read at most N files of each library")
    parser.add_argument("--seed", type=int, default=0, help="seed of the pair draw (default 0)")


def context_from_args(args) -> Context:
    """Read the libraries and draw the pairs an argument set asks for.

    Parameters
    ----------
    args : argparse.Namespace
        From a parser with :func:`add_arguments`.

    Returns
    -------
    Context
    """
    preset = QUICK if args.quick else FULL
    names = [n if n in LIBRARIES else f"dir:{n}" for n in (args.library or preset["libraries"])]
    started = time.perf_counter()
    library = load_library(names, window=(args.min_frames, args.max_frames), limit=args.files_per_library)
    if len(library.ids) < 2:
        raise SystemExit(f"fewer than two sequences of {args.min_frames}-{args.max_frames} frames in {names}")
    pairs = random_pairs(library.ids, args.pairs or preset["pairs"], args.seed)
    cost_pairs = pairs[: args.cost_pairs or preset["cost_pairs"]]
    args.out.mkdir(parents=True, exist_ok=True)
    context = Context(args.out, library, pairs, cost_pairs, args.seed, args.quick)
    context.cache["load_seconds"] = time.perf_counter() - started
    return context


def script_main(run, description: str, argv=None) -> int:
    """The ``main`` of one figure script: parse the options, build the context, run, list the files.

    Parameters
    ----------
    run : callable
        ``run(context) -> list of Path``.
    description : str
        The script's one-line description.
    argv : list of str, optional

    Returns
    -------
    int
        The exit status (1 if a variant's answer differed from the default's).
    """
    parser = argparse.ArgumentParser(description=description)
    add_arguments(parser)
    context = context_from_args(parser.parse_args(argv))
    print(context.describe())
    for path in run(context):
        print(f"wrote {path}")
    return 1 if context.cache.get("mismatches") else 0
