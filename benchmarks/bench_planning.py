#!/usr/bin/env python3
"""Planning stage at collection scale: grid cells and candidate pairs of 20,000 to 100,000 sequences.

Public mocap collections hold about 15,000 (AMASS, HumanML3D) to 80,000 (Motion-X) sequences.
This benchmark builds libraries of that size from real block references and runs the job's
planning stage on them, as the job runs it, in Spark:

1. the projection fit on a sample of the references (:func:`jobs.pipeline.grid_join.fit_block_projection`);
2. each sequence's grid cells (:func:`jobs.pipeline.grid_join.sequence_cells`);
3. the tiles' candidate pairs, enumerated and counted where they are made
   (:func:`jobs.pipeline.grid_join.count_grid_candidates`).

The sequences model a library that records the same human repertoire over and over: each takes
the block references of a random real trial (``--library``, BVH at 120 fps, summarized at
delta 0.1) and moves each by Gaussian noise of ``--jitter`` per feature (0.01 is 4 % of eps):
walks meet walks, standing meets standing, as in real collections. The references are made in
the executors, so the driver never holds them.

Printed per size: seconds per step, blocks, tiles, candidate pairs (and their share of all
pairs), and the peak memory of the driver: the Python process, the JVM heap (in local mode the
JVM also runs the executors), and the whole process tree. Prints, never asserts::

    .venv/bin/python benchmarks/bench_planning.py [--sizes 20000 100000] [--library DIR]
"""
from __future__ import annotations

import argparse
import os
import resource
import sys
import time
from pathlib import Path

import numpy as np

ROOT = Path(__file__).resolve().parents[1]
if str(ROOT) not in sys.path:
    sys.path.insert(0, str(ROOT))

from benchmarks.bench_scale import PeakMemory  # noqa: E402
from benchmarks.common import machine_info  # noqa: E402
from jobs.serving.text_table import format_table  # noqa: E402

DEFAULT_LIBRARY = ROOT.parent / "shared" / "data" / "bvh" / "bandai1"
BLOCK_ROWS = "seq_id string, version int, block_idx int, ref array<float>"


def real_block_pool(library: Path, trials: int, delta: float, seed: int) -> list[np.ndarray]:
    """Block references of up to ``trials`` random real trials of ``library`` (float32 arrays)."""
    from wtsj_core import summarize
    from wtsj_core.mocap import iter_library, load_features

    paths = sorted(p for _, p in iter_library(library))
    picked = np.random.default_rng(seed).permutation(len(paths))[:trials]
    return [summarize(load_features(paths[k], frame_rate=120), delta).refs.astype(np.float32) for k in sorted(picked)]


def synthetic_blocks(spark, pool: list[np.ndarray], sequences: int, jitter: float, seed: int, partitions: int):
    """A ``blocks`` table of ``sequences`` sequences drawn from ``pool``, made in the executors."""
    import pandas as pd

    counts = np.array([len(r) for r in pool])
    starts = np.concatenate([[0], np.cumsum(counts)[:-1]])
    flat = np.concatenate(pool)

    def make(batches):
        for batch in batches:
            ids, refs, index = [], [], []
            for seq in batch["id"].to_numpy():
                rng = np.random.default_rng([seed, int(seq)])
                t = int(rng.integers(len(counts)))
                moved = flat[starts[t]: starts[t] + counts[t]] + rng.normal(0, jitter, (counts[t], flat.shape[1]))
                ids += [f"syn{int(seq):06d}"] * counts[t]
                refs += list(moved.astype(np.float32))
                index.append(np.arange(counts[t], dtype=np.int32))
            yield pd.DataFrame({"seq_id": ids, "version": 1, "block_idx": np.concatenate(index), "ref": refs})

    return spark.range(0, sequences, numPartitions=partitions).mapInPandas(make, BLOCK_ROWS)


def jvm_heap_peak(spark) -> int:
    """Bytes: the sum of the peak usage of the JVM's heap pools."""
    jvm = spark.sparkContext._jvm
    pools = jvm.java.lang.management.ManagementFactory.getMemoryPoolMXBeans()
    return sum(p.getPeakUsage().getUsed() for p in pools if str(p.getType()) == "Heap memory")


def plan(spark, pool, sequences: int, args) -> dict:
    """Run the planning stage on one synthetic size; return its figures."""
    from pyspark import StorageLevel

    from jobs.pipeline.grid_join import count_grid_candidates, fit_block_projection, sequence_cells
    from jobs.pipeline.tiles import tile_groups

    parts = max(2, sequences // 500)
    seconds = {}
    t = time.perf_counter()
    blocks = synthetic_blocks(spark, pool, sequences, args.jitter, args.seed, parts).persist(StorageLevel.DISK_ONLY)
    n_blocks = blocks.count()
    seconds["make references (not planning)"] = time.perf_counter() - t
    t = time.perf_counter()
    projection = fit_block_projection(blocks, args.dims, 0, expected_rows=n_blocks)
    seconds["projection fit"] = time.perf_counter() - t
    t = time.perf_counter()
    cells = sequence_cells(blocks, args.eps, args.delta, projection).persist(StorageLevel.DISK_ONLY)
    n_cells = cells.count()
    seconds["sequence cells"] = time.perf_counter() - t
    groups = tile_groups(args.partitions, sequences)
    t = time.perf_counter()
    per_tile = count_grid_candidates(cells, groups).toPandas()
    seconds["candidate pairs"] = time.perf_counter() - t
    blocks.unpersist()
    cells.unpersist()
    pairs = int(per_tile.pairs.sum())
    return {"sequences": sequences, "blocks": n_blocks, "with cells": n_cells, "tiles": groups * groups,
            "pairs": pairs, "share": pairs / (sequences * (sequences - 1) / 2), "seconds": seconds,
            "slowest tile": float(per_tile.pairs.max()) if len(per_tile) else 0.0}


def main(argv=None) -> int:
    parser = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    parser.add_argument("--sizes", type=int, nargs="+", default=[20000, 100000], help="library sizes")
    parser.add_argument("--library", type=Path, default=DEFAULT_LIBRARY, help="real BVH trials to draw from")
    parser.add_argument("--trials", type=int, default=120, help="real trials in the pool")
    parser.add_argument("--jitter", type=float, default=0.01, help="noise per feature on each reference")
    parser.add_argument("--eps", type=float, default=0.25)
    parser.add_argument("--delta", type=float, default=0.1)
    parser.add_argument("--dims", type=int, default=2, help="grid dimensions")
    parser.add_argument("--partitions", type=int, default=8, help="about this many tiles at least")
    parser.add_argument("--seed", type=int, default=0)
    args = parser.parse_args(argv)

    from jobs.runtime.config import load_config
    from jobs.runtime.session import build_session

    info = machine_info()
    cores = info["nproc"] or os.cpu_count() or 1
    print(f"machine: {info['cpu']}, {cores} cores, load at start {info['loadavg_start']}")
    t = time.perf_counter()
    pool = real_block_pool(args.library, args.trials, args.delta, args.seed)
    print(f"pool: block references of {len(pool)} real trials of {args.library.name} "
          f"({sum(len(r) for r in pool) / len(pool):.1f} blocks each), {time.perf_counter() - t:.1f} s; "
          f"jitter {args.jitter}, eps {args.eps}, delta {args.delta}, grid dims {args.dims}")
    config = load_config(None, library=ROOT, out=ROOT / "unused")
    spark = build_session(f"local[{cores}]", conf=config.spark.conf)
    rows = []
    try:
        with PeakMemory() as tree:
            for size in args.sizes:
                r = plan(spark, pool, size, args)
                planning = sum(v for k, v in r["seconds"].items() if not k.startswith("make"))
                print(f"\n{size:,} sequences: {r['blocks']:,} blocks, {r['tiles']:,} tiles, "
                      f"{r['pairs']:,} candidate pairs ({100 * r['share']:.1f} % of all pairs)")
                for step, s in r["seconds"].items():
                    print(f"  {step:32s} {s:8.1f} s")
                print(f"  {'planning (fit + cells + pairs)':32s} {planning:8.1f} s; "
                      f"{r['pairs'] / max(r['seconds']['candidate pairs'], 1e-9) / 1e6:.1f} M pairs/s")
                rows.append([f"{size:,}", f"{r['blocks']:,}", f"{r['tiles']:,}", f"{r['pairs']:,}",
                             f"{planning:.1f}"])
        python_peak = resource.getrusage(resource.RUSAGE_SELF).ru_maxrss * 1024
        heap = jvm_heap_peak(spark)
    finally:
        spark.stop()
    print()
    print(format_table(["sequences", "blocks", "tiles", "candidate pairs", "planning s"], rows))
    print(f"\ndriver peak memory: Python {python_peak / 2**20:.0f} MiB; JVM heap {heap / 2**20:.0f} MiB "
          f"(local mode: it also runs the executors); process tree {tree.peak / 2**20:.0f} MiB")
    return 0


if __name__ == "__main__":
    raise SystemExit(main())
