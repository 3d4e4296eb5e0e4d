"""Fig. 13 and Fig. 14: the probability that two random sequences are connectable, over eps and l.

Paper (10,000 random CMU pairs): with l = 60, eps in [0.2, 0.3] gives 5 to 60 connectable
sequences per query out of 1,136; with eps = 0.25, l in [40, 80] gives 1.3-5.1 % connectable
pairs, and l > 100 makes them scarce.

Usage::

    .venv/bin/python -m benchmarks.paper.fig13_14_connectable --out DIR [--quick]
"""
from __future__ import annotations

from collections import Counter

from matplotlib.figure import Figure

from benchmarks.paper.context import Context, script_main
from benchmarks.paper.sweeps import connectivity

COLUMNS = ["axis", "value", "eps", "l", "pairs", "connectable", "probability", "per_query", "seconds"]


def run(context: Context) -> list:
    """Join the random pairs at every point, write the PNGs and the CSV; returns the paths."""
    rows = connectivity(context)
    for r in rows:
        print(f"  {r['axis']} = {r['value']:g} (eps {r['eps']:g}, l {r['l']}): {r['connectable']} of {r['pairs']} "
              f"pairs connectable ({100 * r['probability']:.2f} %), {r['per_query']:.1f} per query, "
              f"{r['seconds']:.1f} s")
    written = [context.write_csv("fig13_14_connectable.csv", COLUMNS, [[r[c] for c in COLUMNS] for r in rows])]
    # Which libraries the pairs come from, at the defaults: a library of many takes of few
    # contents (Bandai) connects more often than a varied one (CMU).
    kind = lambda pair: " x ".join(sorted(context.library.source[s] for s in pair))  # noqa: E731
    found = Counter(kind(pair) for pair in context.cache.get("connectable_pairs", []))
    drawn = Counter(kind(pair) for pair in context.pairs)
    breakdown = [[k, drawn[k], found[k], found[k] / drawn[k]] for k in sorted(drawn)]
    for k, n, c, p in breakdown:
        print(f"  at eps 0.25, l 60: {k}: {c} of {n} pairs connectable ({100 * p:.2f} %)")
    written.append(context.write_csv("fig13_14_by_library.csv", ["libraries", "pairs", "connectable", "probability"],
                                     breakdown))
    for axis, number, label in (("eps", 13, "epsilon (l = 60)"), ("l", 14, "l (epsilon = 0.25)")):
        points = [r for r in rows if r["axis"] == axis]
        fig = Figure(figsize=(4.5, 3.2))
        ax = fig.add_subplot()
        ax.plot([r["value"] for r in points], [100 * r["probability"] for r in points], "o-", color="k")
        ax.set_xlabel(label)
        ax.set_ylabel("connectable pairs (%)")
        ax.set_title(f"Fig. {number}: {points[0]['pairs']} random pairs", fontsize=9)
        written.append(context.save(fig, f"fig{number}_connectable_over_{axis}.png"))
    return written


def main(argv=None) -> int:
    """Run this experiment alone; see the module docstring."""
    return script_main(run, __doc__.splitlines()[0], argv)


if __name__ == "__main__":
    raise SystemExit(main())
