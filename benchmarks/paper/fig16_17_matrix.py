"""Fig. 16 and Fig. 17: pair-wise vs block-wise epsilon-matching matrix, over eps and l.

Paper: block-wise matrix computation saves most of the cost; pair-wise, the matrix is most of the
join's time, block-wise only a small part; the block-wise cost grows slightly with eps.

Usage::

    .venv/bin/python -m benchmarks.paper.fig16_17_matrix --out DIR [--quick]
"""
from __future__ import annotations

from benchmarks.paper.context import Context, script_main
from benchmarks.paper.plotting import COST_COLUMNS, cost_figure, cost_rows
from benchmarks.paper.sweeps import costs

PAIR, BLOCK = "pair-wise, filter, flood", "block-wise, filter, flood"


def run(context: Context) -> list:
    """Time both matrices at every point, write the PNGs and the CSV; returns the paths."""
    rows = [r for r in costs(context) if r["variant"] in (PAIR, BLOCK)]
    for r in rows:
        print(f"  {r['axis']} = {r['value']:g}, {r['variant'].split(',')[0]}: matrix {r['matrix_ms']:.3f} ms, "
              f"join {r['join_ms']:.3f} ms ({100 * r['matrix_ms'] / r['join_ms']:.0f} % matrix), "
              f"{100 * r['distance_fraction']:.1f} % of distances computed")
    written = [context.write_csv("fig16_17_matrix.csv", COST_COLUMNS, cost_rows(rows, COST_COLUMNS))]
    series = [("pair-wise matrix", PAIR, "matrix_ms", "s--"), ("pair-wise join", PAIR, "join_ms", "s-"),
              ("block-wise matrix", BLOCK, "matrix_ms", "o--"), ("block-wise join", BLOCK, "join_ms", "o-")]
    for axis, number in (("eps", 16), ("l", 17)):
        fig = cost_figure(rows, axis, series, f"Fig. {number}: {len(context.cost_pairs)} random pairs")
        written.append(context.save(fig, f"fig{number}_matrix_over_{axis}.png"))
    return written


def main(argv=None) -> int:
    """Run this experiment alone; see the module docstring."""
    return script_main(run, __doc__.splitlines()[0], argv)


if __name__ == "__main__":
    raise SystemExit(main())
