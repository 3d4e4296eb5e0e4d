"""Per-pair cost of the checked join entry against the unchecked engine the Spark join stage uses.

``join_sequences(P, Q, eps, l, summaries=...)`` checks both sequences (float64 copies, NaN/inf
scan) and both summaries (tiling, references, every frame within delta) on every call;
``join_trusted`` skips all of that, for callers that check each sequence once (the join UDF).
Both are timed side by side on every pair of the shared CMU library, interleaved, and their
answers compared. Prints figures; asserts nothing about time.

Usage::

    .venv/bin/python benchmarks/bench_trusted.py [LIBRARY_ROOT] [--repeat N]
"""
from __future__ import annotations

import argparse
import itertools
import sys
import time
from pathlib import Path

import numpy as np

ROOT = Path(__file__).resolve().parents[1]
if str(ROOT) not in sys.path:
    sys.path.insert(0, str(ROOT))

from benchmarks.common import machine_info, print_machine, table  # noqa: E402
from wtsj_core import join_sequences, join_trusted, summarize  # noqa: E402
from wtsj_core.mocap import iter_library, load_features  # noqa: E402
from wtsj_core.validation import check_sequence  # noqa: E402

DEFAULT_ROOT = ROOT.parent / "shared" / "data" / "cmu"
EPS, L, DELTA = 0.25, 60, 0.1


def main(argv=None) -> int:
    parser = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    parser.add_argument("root", nargs="?", type=Path, default=DEFAULT_ROOT, help="library folder")
    parser.add_argument("--repeat", type=int, default=3, help="timed passes over all pairs (best kept)")
    args = parser.parse_args(argv)

    features = {s: load_features(p) for s, p in iter_library(args.root)}
    checked = {s: check_sequence(f, s) for s, f in features.items()}
    summaries = {s: summarize(f, DELTA) for s, f in checked.items()}
    pairs = list(itertools.combinations(sorted(features), 2))
    print_machine(machine_info())
    print(f"{len(features)} sequences, {len(pairs)} pairs; eps {EPS}, l {L}, delta {DELTA}")

    best = {"checked": np.full(len(pairs), np.inf), "trusted": np.full(len(pairs), np.inf)}
    for _ in range(args.repeat):
        for k, (a, b) in enumerate(pairs):
            t0 = time.perf_counter()
            rows_c, _ = join_sequences(features[a], features[b], EPS, L, summaries=(summaries[a], summaries[b]))
            t1 = time.perf_counter()
            rows_t, _ = join_trusted(checked[a], checked[b], summaries[a], summaries[b], EPS, L)
            t2 = time.perf_counter()
            if rows_c.tolist() != rows_t.tolist():
                print(f"DIFFERENT ANSWERS for {a} x {b}")
                return 1
            best["checked"][k] = min(best["checked"][k], t1 - t0)
            best["trusted"][k] = min(best["trusted"][k], t2 - t1)
    overhead = best["checked"] - best["trusted"]
    rows = [
        (name, f"{1e3 * np.median(t):.3f}", f"{1e3 * t.mean():.3f}", f"{t.sum():.3f}")
        for name, t in best.items()
    ]
    print(table(("entry", "median ms/pair", "mean ms/pair", "total s"), rows))
    print(f"checks per pair: median {1e3 * np.median(overhead):.3f} ms, "
          f"{100 * overhead.sum() / best['checked'].sum():.1f} % of the checked entry's time; "
          f"identical answers on all {len(pairs)} pairs")
    return 0


if __name__ == "__main__":
    sys.exit(main())
