"""Fig. 21 and Fig. 22: Flooding vs Skywave refinement, over eps and l.

Paper: Flooding is faster than Skywave "in all our test cases" (Skywave's skyline unions are
costly when sky lists hold around 10 nodes).

Usage::

    .venv/bin/python -m benchmarks.paper.fig21_22_refinement --out DIR [--quick]
"""
from __future__ import annotations

from benchmarks.paper.context import Context, script_main
from benchmarks.paper.plotting import COST_COLUMNS, cost_figure, cost_rows
from benchmarks.paper.sweeps import costs

FLOOD, SKYWAVE = "block-wise, filter, flood", "block-wise, filter, skywave"


def run(context: Context) -> list:
    """Time both refinements at every point, write the PNGs and the CSV; returns the paths."""
    rows = [r for r in costs(context) if r["variant"] in (FLOOD, SKYWAVE)]
    by_point = {(r["axis"], r["value"], r["variant"]): r for r in rows}
    for axis, value in sorted({(r["axis"], r["value"]) for r in rows}):
        f, s = by_point[(axis, value, FLOOD)], by_point[(axis, value, SKYWAVE)]
        print(f"  {axis} = {value:g}: refinement Flooding {f['refine_ms']:.3f} ms, Skywave {s['refine_ms']:.3f} ms "
              f"(Skywave / Flooding {s['refine_ms'] / f['refine_ms']:.2f})" if f["refine_ms"] else
              f"  {axis} = {value:g}: nothing to refine")
    written = [context.write_csv("fig21_22_refinement.csv", COST_COLUMNS, cost_rows(rows, COST_COLUMNS))]
    series = [("Flooding", FLOOD, "refine_ms", "o-"), ("Skywave", SKYWAVE, "refine_ms", "s-")]
    for axis, number in (("eps", 21), ("l", 22)):
        fig = cost_figure(rows, axis, series, f"Fig. {number}: refinement, {len(context.cost_pairs)} random pairs")
        written.append(context.save(fig, f"fig{number}_refinement_over_{axis}.png"))
    return written


def main(argv=None) -> int:
    """Run this experiment alone; see the module docstring."""
    return script_main(run, __doc__.splitlines()[0], argv)


if __name__ == "__main__":
    raise SystemExit(main())
