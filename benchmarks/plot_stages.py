"""Stacked bars of stage seconds from ``bench_scale.py --json`` files, one bar per file, as a PNG.

Usage::

    .venv/bin/python benchmarks/plot_stages.py before.json after.json --labels before after -o stages.png

Each bar stacks the stages of the job's first run (plan, ingest, summarize, grid, the join and the
write of its connections, mark joined); where the file holds the exact-work floor, a marker shows it
beside the bar. Runs of revisions where the join and the write were separate stages show both.
"""
from __future__ import annotations

import argparse
import json
import sys
from pathlib import Path

STAGES = ("plan", "ingest", "summarize", "grid", "filter + join", "write", "filter + join + write", "mark joined")


def plot(runs: list[dict], labels: list[str], out: Path) -> None:
    """Write the stacked bars of ``runs`` (parsed JSON) with ``labels`` to ``out``."""
    import matplotlib

    matplotlib.use("Agg")
    import matplotlib.pyplot as plt

    fig, ax = plt.subplots(figsize=(8.5, 4.2))
    colours = plt.get_cmap("tab10").colors
    for x, run in enumerate(runs):
        seconds = {s["stage"]: s["seconds"] for s in run["stages"]}
        bottom = 0.0
        for k, stage in enumerate(STAGES):
            value = seconds.get(stage, 0.0)
            ax.bar(x, value, bottom=bottom, color=colours[k], width=0.55, label=stage if x == 0 else None)
            if value >= 4:
                ax.text(x, bottom + value / 2, f"{value:.0f}", ha="center", va="center", fontsize=8, color="white")
            bottom += value
        ax.text(x, bottom + 2, f"{run['job_seconds']:.0f} s", ha="center", va="bottom", fontsize=9)
        if run.get("floor_seconds"):
            ax.plot([x + 0.32], [run["floor_seconds"]], marker="<", color="black", markersize=8,
                    label="exact-work floor" if x == len(runs) - 1 else None)
    ax.set_xticks(range(len(runs)), labels)
    ax.set_ylabel("seconds (2 cores)")
    ax.set_title(f"All-pairs job, {runs[-1].get('sequences', '?')} real trials: seconds per stage")
    ax.legend(fontsize=8, loc="upper left", bbox_to_anchor=(1.01, 1.0))
    ax.set_ylim(0, max(r["job_seconds"] for r in runs) * 1.15)
    fig.tight_layout()
    fig.savefig(out, dpi=110)


def main(argv=None) -> int:
    """Parse the arguments, write the PNG; return 0."""
    parser = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    parser.add_argument("runs", nargs="+", type=Path, help="bench_scale.py --json files")
    parser.add_argument("--labels", nargs="+", help="one label per file (default: file names)")
    parser.add_argument("-o", "--output", type=Path, required=True, help="PNG to write")
    args = parser.parse_args(argv)
    labels = args.labels or [p.stem for p in args.runs]
    if len(labels) != len(args.runs):
        parser.error("give one label per file")
    plot([json.loads(p.read_text()) for p in args.runs], labels, args.output)
    print(f"wrote {args.output}")
    return 0


if __name__ == "__main__":
    sys.exit(main())
