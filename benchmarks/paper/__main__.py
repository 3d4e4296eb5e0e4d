"""Run every experiment of the paper's Section VI on real libraries: ``python -m benchmarks.paper --out DIR``.

One script per figure (``benchmarks/paper/fig*.py``, ``table2_query.py``); this runs them all on
one read of the libraries and one draw of random pairs, so every sweep is measured once.
``--quick`` takes a few minutes on 2 cores; the full run is documented in docs/paper-results.md.
Prints what it measured and asserts nothing about time; exits 1 if a variant of the join (block-
or pair-wise, with or without the filter, Flooding or Skywave, any delta) ever differs from the
default's answer.
"""
from __future__ import annotations

import argparse
import json
import time

from benchmarks.paper import (fig12_15_distances, fig13_14_connectable, fig16_17_matrix, fig18_delta,
                              fig19_20_filtering, fig21_22_refinement, table2_query)
from benchmarks.paper.context import add_arguments, context_from_args

EXPERIMENTS = {
    "fig12_15": fig12_15_distances, "fig13_14": fig13_14_connectable, "fig16_17": fig16_17_matrix,
    "fig18": fig18_delta, "fig19_20": fig19_20_filtering, "fig21_22": fig21_22_refinement, "table2": table2_query,
}


def main(argv=None) -> int:
    """Run the experiments; returns the exit status."""
    parser = argparse.ArgumentParser(prog="python -m benchmarks.paper", description=__doc__.splitlines()[0])
    add_arguments(parser)
    parser.add_argument("--only", action="append", choices=sorted(EXPERIMENTS), help="run only these (repeatable)")
    args = parser.parse_args(argv)
    started = time.perf_counter()
    context = context_from_args(args)
    print(context.describe())
    print(f"libraries read in {context.cache['load_seconds']:.1f} s")
    timings = {}
    for name in args.only or EXPERIMENTS:
        print(f"\n== {name} ==")
        began = time.perf_counter()
        for path in EXPERIMENTS[name].run(context):
            print(f"wrote {path}")
        timings[name] = time.perf_counter() - began
        print(f"({timings[name]:.1f} s)")
    total = time.perf_counter() - started
    summary = {"seconds": total, "experiment_seconds": timings, "sequences": len(context.library.ids),
               "pairs": len(context.pairs), "cost_pairs": len(context.cost_pairs), "quick": context.quick,
               "mismatches": context.cache.get("mismatches", 0)}
    (args.out / "summary.json").write_text(json.dumps(summary, indent=1))
    print(f"\nall experiments: {total:.1f} s; answers that differed between variants: {summary['mismatches']}")
    return 1 if summary["mismatches"] else 0


if __name__ == "__main__":
    raise SystemExit(main())
