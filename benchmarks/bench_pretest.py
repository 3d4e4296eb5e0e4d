#!/usr/bin/env python3
"""The block pre-test per pair on a real library: the batched screen against one pair at a time.

Every pair the grid keeps meets the block-level pre-test, so its cost is paid n^2 / 2 times. On
``--pairs`` random pairs of the real trials in ``--library`` (BVH at 120 fps, summarized at delta
0.1), in one run:

- ``BlockBank.candidates``: one compiled call for all pairs; the block matrices and regions of
  the pairs that pass are kept for the join;
- ``block_candidates`` pair by pair (the block matrix of every pair in full, then the filter),
  what each pair cost before the batched screen.

Both must keep exactly the same pairs, with the same matrices and regions: the benchmark checks it
on every timed pair and prints the pass rate. Prints, never asserts::

    .venv/bin/python benchmarks/bench_pretest.py --library DIR [--pairs 30000]
"""
from __future__ import annotations

import argparse
import os
import sys
import time
from pathlib import Path

import numpy as np

ROOT = Path(__file__).resolve().parents[1]
if str(ROOT) not in sys.path:
    sys.path.insert(0, str(ROOT))

from benchmarks.common import machine_info  # noqa: E402

DEFAULT_LIBRARY = ROOT.parent / "shared" / "data" / "bvh" / "bandai1"


def main(argv=None) -> int:
    parser = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    parser.add_argument("--library", type=Path, default=DEFAULT_LIBRARY, help="real BVH trials")
    parser.add_argument("--pairs", type=int, default=30000, help="random ordered pairs to test")
    parser.add_argument("--eps", type=float, default=0.25)
    parser.add_argument("--l", type=int, default=60)
    parser.add_argument("--delta", type=float, default=0.1)
    parser.add_argument("--repeats", type=int, default=3, help="timed repetitions; the best is printed")
    parser.add_argument("--seed", type=int, default=0)
    args = parser.parse_args(argv)

    from wtsj_core import summarize
    from wtsj_core.blockwise import BlockBank, block_candidates
    from wtsj_core.mocap import iter_library, load_features

    info = machine_info()
    print(f"machine: {info['cpu']}, {info['nproc'] or os.cpu_count()} cores, load at start {info['loadavg_start']}")
    paths = sorted(p for _, p in iter_library(args.library))
    summaries = [summarize(load_features(p, frame_rate=120), args.delta) for p in paths]
    rng = np.random.default_rng(args.seed)
    a = rng.integers(0, len(paths), args.pairs)
    b = rng.integers(0, len(paths), args.pairs)
    blocks = np.mean([s.n_blocks for s in summaries])
    print(f"library: {len(paths)} trials of {args.library}, {blocks:.1f} blocks each on average; "
          f"{args.pairs:,} random pairs; eps {args.eps}, l {args.l}, delta {args.delta}")

    bank = BlockBank(summaries)
    bank.candidates(a[:10], b[:10], args.eps, args.l)  # compiled before timing
    block_candidates(summaries[0], summaries[-1], args.eps, args.l)
    batched, single, build = [], [], []
    for _ in range(args.repeats):
        start = time.perf_counter()
        bank = BlockBank(summaries)
        build.append(time.perf_counter() - start)
        start = time.perf_counter()
        got = bank.candidates(a, b, args.eps, args.l)
        batched.append(time.perf_counter() - start)
        start = time.perf_counter()
        expected = [block_candidates(summaries[i], summaries[j], args.eps, args.l) for i, j in zip(a, b)]
        single.append(time.perf_counter() - start)
    same = all((x is None) == (y is None) and (x is None or (np.array_equal(x.matrix, y.matrix)
                                                            and np.array_equal(x.regions, y.regions)))
               for x, y in zip(got, expected))
    passed = sum(c is not None for c in expected)
    per_batched, per_single = min(batched) / args.pairs * 1e6, min(single) / args.pairs * 1e6
    print(f"  batched screen (BlockBank.candidates):  {per_batched:.2f} us per pair; building the bank of "
          f"{len(paths)} summaries once {min(build) * 1e3:.0f} ms (a job task builds one for all its pairs)")
    print(f"  pair by pair (block_candidates):        {per_single:.2f} us per pair")
    print(f"  ratio {per_single / per_batched:.2f}x; {passed:,} pairs pass ({100 * passed / args.pairs:.1f} %); "
          f"the same pairs, matrices and regions: {'yes' if same else 'NO'}")
    print(f"  at 80,000 sequences (3.2e9 pairs): {per_batched * 3.2e9 / 3.6e9:.1f} core-hours for the pre-test")
    return 0


if __name__ == "__main__":
    raise SystemExit(main())
