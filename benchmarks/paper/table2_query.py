"""Table II: the connectable sequences of one query, with every maximal connection and time scale.

The paper's query, CMU 64_01 (a golf swing), is not in the shared data. The query here is
``--query ID`` or, by default, the CMU trial (the paper's database) with the most connectable
sequences in the library at eps 0.25, l 60 (ties: the first in sorted order; without CMU
trials, the sequence with the most connectable partners among the random pairs). It is joined
with every other sequence of the library; the table lists each maximal connection as the paper
does: the subsequence in the query Q, the one in the other sequence P, P, and the time scale
``|Q interval| / |P interval|``. Paper: 9 connectable swing sequences, 19 connections, time
scales 0.724-1.026, 2.0 s for the query.

Usage::

    .venv/bin/python -m benchmarks.paper.table2_query --out DIR [--quick] [--query ID]
"""
from __future__ import annotations

import argparse
import time
from collections import Counter

from matplotlib.figure import Figure

from benchmarks.paper.context import DELTA, EPS, L, Context, add_arguments, context_from_args
from benchmarks.paper.sweeps import connectivity
from wtsj_core import join_sequences

SHOWN = 24


def _answer(context: Context, query: str) -> list[tuple]:
    """Every maximal connection of ``query`` (as Q) with the other sequences (as P)."""
    summaries = context.summaries(DELTA)
    Q = context.library.features[query]
    rows = []
    for other in context.library.ids:
        if other == query:
            continue
        found, _ = join_sequences(context.library.features[other], Q, EPS, L,
                                  summaries=(summaries[other], summaries[query]))
        for p0, p1, q0, q1 in found.tolist():
            rows.append((f"[{q0}:{q1}]", f"[{p0}:{p1}]", other, (q1 - q0 + 1) / (p1 - p0 + 1), q0, p0))
    return rows


def pick_query(context: Context) -> str:
    """The default query (module docstring)."""
    if context.cache.get("query"):
        return context.cache["query"]
    cmu = [s for s in context.library.ids if context.library.source[s] == "cmu"]
    if cmu:
        counts = {s: len({r[2] for r in _answer(context, s)}) for s in cmu}
        return min(cmu, key=lambda s: (-counts[s], s))
    connectivity(context)
    partners = Counter(s for pair in context.cache.get("connectable_pairs", []) for s in pair)
    return min(partners, key=lambda s: (-partners[s], s)) if partners else context.library.ids[0]


def run(context: Context) -> list:
    """Answer the query against the whole library, write the table PNG and CSV; returns the paths."""
    query = pick_query(context)
    Q = context.library.features[query]
    started = time.perf_counter()
    rows = _answer(context, query)
    seconds = time.perf_counter() - started
    rows.sort(key=lambda r: (r[2], r[4], r[5]))
    sequences = sorted({r[2] for r in rows})
    scales = [r[3] for r in rows]
    context.cache["table2"] = {"query": query, "sequences": len(sequences), "connections": len(rows),
                               "seconds": seconds, "scales": (min(scales), max(scales)) if scales else None}
    print(f"Table II: query {query} ({len(Q)} frames) against {len(context.library.ids) - 1} sequences in "
          f"{seconds:.2f} s: {len(sequences)} connectable sequences, {len(rows)} maximal connections"
          + (f", time scales {min(scales):.3f}-{max(scales):.3f}" if scales else ""))
    written = [context.write_csv("table2_query.csv", ["query", "subseq_in_Q", "subseq_in_P", "seq_P", "time_scale"],
                                 [[query, q, p, s, f"{t:.3f}"] for q, p, s, t, _, _ in rows])]
    shown = rows[:SHOWN]
    fig = Figure(figsize=(7.5, 0.9 + 0.22 * (len(shown) + 1)))
    ax = fig.add_subplot()
    ax.axis("off")
    if shown:
        table = ax.table(cellText=[[q, p, s, f"{t:.3f}"] for q, p, s, t, _, _ in shown],
                         colLabels=["subseq. in Q", "subseq. in P", "seq. P", "time scale"], loc="center",
                         colWidths=[0.16, 0.16, 0.56, 0.12])
        table.auto_set_font_size(False)
        table.set_fontsize(7)
    more = f" (first {SHOWN} of {len(rows)})" if len(rows) > SHOWN else ""
    ax.set_title(f"Table II: query {query}, eps {EPS}, l {L}: {len(sequences)} sequences, {len(rows)} connections"
                 f"{more}, {seconds:.2f} s", fontsize=8)
    written.append(context.save(fig, "table2_query.png"))
    return written


def main(argv=None) -> int:
    """Run this experiment alone; see the module docstring."""
    parser = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    add_arguments(parser)
    parser.add_argument("--query", metavar="ID", help="library/sequence id of the query (default: see above)")
    args = parser.parse_args(argv)
    context = context_from_args(args)
    if args.query:
        if args.query not in context.library.features:
            raise SystemExit(f"unknown query {args.query!r}; ids look like {context.library.ids[0]!r}")
        context.cache["query"] = args.query
    print(context.describe())
    for path in run(context):
        print(f"wrote {path}")
    return 0


if __name__ == "__main__":
    raise SystemExit(main())
