"""Fig. 19 and Fig. 20: the join with and without the filtering step, over eps and l.

Paper: the filter is very effective for small eps (it can prune all refinement at eps <= 0.2),
less so as eps grows, and prunes more as l grows.

Usage::

    .venv/bin/python -m benchmarks.paper.fig19_20_filtering --out DIR [--quick]
"""
from __future__ import annotations

from benchmarks.paper.context import Context, script_main
from benchmarks.paper.plotting import COST_COLUMNS, cost_figure, cost_rows
from benchmarks.paper.sweeps import costs

WITH, WITHOUT = "block-wise, filter, flood", "block-wise, no filter, flood"


def run(context: Context) -> list:
    """Time the join both ways at every point, write the PNGs and the CSV; returns the paths."""
    rows = [r for r in costs(context) if r["variant"] in (WITH, WITHOUT)]
    by_point = {(r["axis"], r["value"], r["variant"]): r for r in rows}
    for axis, value in sorted({(r["axis"], r["value"]) for r in rows}):
        a, b = by_point[(axis, value, WITH)], by_point[(axis, value, WITHOUT)]
        print(f"  {axis} = {value:g}: with filter {a['join_ms']:.3f} ms (filter {a['filter_ms']:.3f}, refine "
              f"{a['refine_ms']:.3f}), without {b['join_ms']:.3f} ms (refine {b['refine_ms']:.3f}): "
              f"{b['join_ms'] / a['join_ms']:.2f}x")
    written = [context.write_csv("fig19_20_filtering.csv", COST_COLUMNS, cost_rows(rows, COST_COLUMNS))]
    series = [("with filtering", WITH, "join_ms", "o-"), ("without filtering", WITHOUT, "join_ms", "s-"),
              ("with: refinement only", WITH, "refine_ms", "o:")]
    for axis, number in (("eps", 19), ("l", 20)):
        fig = cost_figure(rows, axis, series, f"Fig. {number}: {len(context.cost_pairs)} random pairs")
        written.append(context.save(fig, f"fig{number}_filtering_over_{axis}.png"))
    return written


def main(argv=None) -> int:
    """Run this experiment alone; see the module docstring."""
    return script_main(run, __doc__.splitlines()[0], argv)


if __name__ == "__main__":
    raise SystemExit(main())
