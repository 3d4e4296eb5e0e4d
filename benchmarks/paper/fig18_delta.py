"""Fig. 18: the block radius delta and the cost of the block-wise matching matrix.

Paper: a larger delta summarizes more frames per block, but the looser block bounds match more
block pairs, so the cost does not always drop; delta = 0.1 gave the lowest matrix cost.

Usage::

    .venv/bin/python -m benchmarks.paper.fig18_delta --out DIR [--quick]
"""
from __future__ import annotations

from matplotlib.figure import Figure

from benchmarks.paper.context import Context, script_main
from benchmarks.paper.sweeps import delta_costs

COLUMNS = ["delta", "frames_per_block", "matrix_ms", "total_ms", "distance_fraction", "block_pairs_matched", "pairs"]


def run(context: Context) -> list:
    """Time the block-wise join for every delta, write the PNG and the CSV; returns the paths."""
    rows = delta_costs(context)
    for r in rows:
        print(f"  delta {r['delta']:g}: {r['frames_per_block']:.1f} frames per block, matrix {r['matrix_ms']:.3f} ms, "
              f"join {r['total_ms']:.3f} ms, {100 * r['distance_fraction']:.1f} % of distances computed")
    written = [context.write_csv("fig18_delta.csv", COLUMNS, [[r[c] for c in COLUMNS] for r in rows])]
    fig = Figure(figsize=(4.8, 3.4))
    ax = fig.add_subplot()
    ax.plot([r["delta"] for r in rows], [r["matrix_ms"] for r in rows], "o-", color="k", label="matrix")
    ax.plot([r["delta"] for r in rows], [r["total_ms"] for r in rows], "s--", color="0.5", label="whole join")
    ax.set_xlabel("delta (epsilon 0.25, l 60)")
    ax.set_ylabel("ms per join (mean)")
    ax.legend(fontsize=7)
    twin = ax.twinx()
    twin.plot([r["delta"] for r in rows], [r["frames_per_block"] for r in rows], "^:", color="tab:blue")
    twin.set_ylabel("frames per block", color="tab:blue")
    ax.set_title(f"Fig. 18: block-wise, {len(context.cost_pairs)} random pairs", fontsize=9)
    written.append(context.save(fig, "fig18_delta.png"))
    return written


def main(argv=None) -> int:
    """Run this experiment alone; see the module docstring."""
    return script_main(run, __doc__.splitlines()[0], argv)


if __name__ == "__main__":
    raise SystemExit(main())
