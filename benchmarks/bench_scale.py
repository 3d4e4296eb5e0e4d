#!/usr/bin/env python3
"""Scale benchmark of the all-pairs Spark job on real or synthetic libraries: prints, never asserts.

Real libraries (the case that decides)::

    .venv/bin/python benchmarks/bench_scale.py --library DIR [--sample N] [--add 10] [--queries 30]

``--sample N`` takes N files of DIR at random (``--seed``), linked into a temporary library.
``--add K`` holds K more random files back, runs the job, then adds them and runs it again (the
incremental run). ``--queries Q`` holds Q more back as *new recordings* for the online index.

Synthetic libraries (:mod:`benchmarks.synthetic`, cut from the CMU features)::

    .venv/bin/python benchmarks/bench_scale.py --synthetic N [--isolate]

By default the synthetic library is *natural*: the spliced real features as they are, so walks
meet walks as in a real library. ``--isolate`` gives every family its own symmetry of the feature
cube, which makes unrelated families about 1.0 apart (a best case for pruning, not a real one).

Printed for every run: per stage (from ``RunSummary.stages``: plan, ingest, summarize, grid,
filter + join + write, mark joined) the seconds, rows in and out, and shuffle bytes; the pairs considered,
after the grid, after the block-level filter, refined and connectable; refined / connectable;
frames per second of the job; the peak resident memory of the driver, its JVM and the Python
workers. Then the *no-pruning loop*: ``wtsj_core.join_sequences`` (block-wise, as the core is
used on its own) timed on ``--loop-pairs`` random pairs of the library, scaled to all pairs and to
the machine's cores, and the job time divided by it. The same sampled pairs are compared with the
job's connections (exactness spot check). Then the *exact-work floor*, the core on exactly the pairs
the run found connectable, and the job's *own work* outside Spark, part by part on as many forked
processes as cores: that core, those pairs' families, writing their connections, the block
pre-test of every pair, the core on the pairs the pre-test passes that do not connect, and parsing
and summarizing every file. Job / floor and job / own work tell what is the engine's overhead and
what is work any run of this design does. With ``--queries``: the online index's load time and
the median, p90 and max of ``BlockIndex.query`` over the held-back recordings.

Targets on 2 cores (defaults eps 0.25, l 60, delta 0.1, 120 fps): the job at most 0.25 x the
no-pruning loop; the 968 Bandai ds2 trials in at most 1 min; refined at most 1.5 x connectable;
10 added trials in at most 60 s; driver plus executors within 8 GB; online query p90 at most
300 ms against 1,000 real trials.
"""
from __future__ import annotations

import argparse
import json
import os
import shutil
import sys
import tempfile
import threading
import time
from pathlib import Path

import numpy as np

ROOT = Path(__file__).resolve().parents[1]
if str(ROOT) not in sys.path:
    sys.path.insert(0, str(ROOT))

from benchmarks.common import machine_info  # noqa: E402
from jobs.serving.text_table import format_table  # noqa: E402

DEFAULT_SOURCE = ROOT.parent / "shared" / "data" / "cmu"


# -- memory of the process tree -----------------------------------------------------------------
def _tree_rss(root_pid: int) -> int:
    """Resident bytes of a process and all its descendants (Linux /proc)."""
    children: dict[int, list[int]] = {}
    rss: dict[int, int] = {}
    page = os.sysconf("SC_PAGE_SIZE")
    for entry in os.listdir("/proc"):
        if not entry.isdigit():
            continue
        try:
            stat = Path(f"/proc/{entry}/stat").read_text()
            fields = stat[stat.rindex(")") + 2:].split()
            children.setdefault(int(fields[1]), []).append(int(entry))
            rss[int(entry)] = int(fields[21]) * page
        except (OSError, ValueError, IndexError):
            continue
    total, stack = 0, [root_pid]
    while stack:
        pid = stack.pop()
        total += rss.get(pid, 0)
        stack.extend(children.get(pid, []))
    return total


class PeakMemory:
    """Samples the resident memory of this process tree twice a second; keeps the peak."""

    def __init__(self):
        self.peak = 0
        self._stop = threading.Event()
        self._thread = threading.Thread(target=self._run, daemon=True)

    def _run(self):
        while not self._stop.is_set():
            self.peak = max(self.peak, _tree_rss(os.getpid()))
            self._stop.wait(0.5)

    def __enter__(self):
        self._thread.start()
        return self

    def __exit__(self, *exc):
        self._stop.set()
        self._thread.join()


# -- libraries ---------------------------------------------------------------------------------
def link_library(files: list[Path], source_root: Path, target: Path) -> Path:
    """Link ``files`` (and the skeleton of every AMC file) into ``target``, keeping relative paths."""
    from wtsj_core.mocap import find_skeleton

    for path in files:
        extra = [find_skeleton(path)] if path.suffix.lower() == ".amc" else []
        for item in [path, *extra]:
            link = target / item.relative_to(source_root)
            link.parent.mkdir(parents=True, exist_ok=True)
            if not link.exists():
                link.symlink_to(item.resolve())
    return target


def split_library(root: Path, sample: int | None, add: int, queries: int, seed: int):
    """Random disjoint picks of the library's files: the sample, the files to add, the queries."""
    from jobs.pipeline.ingest import library_files

    files = [path for _, path in library_files(root)]
    order = np.random.default_rng(seed).permutation(len(files))
    wanted = (sample or len(files) - add - queries) + add + queries
    if wanted > len(files):
        raise SystemExit(f"{root} has {len(files)} files; asked for {wanted}")
    picked = [files[k] for k in order[:wanted]]
    n = wanted - add - queries
    return picked[:n], picked[n:n + add], picked[n + add:]


# -- one job run ---------------------------------------------------------------------------------
def run_job(spark, config, label: str, partitions: int | None = None) -> dict:
    from jobs.pipeline.run import run_all_pairs

    with PeakMemory() as memory:
        started = time.perf_counter()
        summary = run_all_pairs(spark, config, partitions=partitions, log=lambda line: print("    " + line))
        wall = time.perf_counter() - started
    print(f"\n  {label}: {wall:.1f} s, peak memory of driver + JVM + Python workers {memory.peak / 2**30:.2f} GiB")
    print("  " + "\n  ".join(summary.lines()))
    rows = [(s.stage, f"{s.seconds:.1f}", f"{100 * s.seconds / wall:.0f} %", f"{s.rows_in:,}", f"{s.rows_out:,}",
             f"{s.shuffle_read / 2**20:.1f}", f"{s.shuffle_write / 2**20:.1f}") for s in summary.stages]
    print(format_table(("stage", "seconds", "share", "rows in", "rows out", "shuffle read MB", "shuffle write MB"),
                       rows))
    return {"label": label, "seconds": wall, "peak_rss": memory.peak, "summary": summary}


def pair_report(summary, frames: int, wall: float) -> None:
    s = summary
    considered = max(s.pairs_considered, 1)
    pct = lambda v: f"{v:,} ({100 * v / considered:.2f} %)"  # noqa: E731
    print(f"  pairs considered {s.pairs_considered:,}; after the grid {pct(s.pairs_after_grid)}; after the block "
          f"filter {pct(s.pairs_after_filter)}; refined {pct(s.pairs_refined)}; connectable {pct(s.connectable_pairs)}")
    ratio = s.pairs_refined / s.connectable_pairs if s.connectable_pairs else float("nan")
    print(f"  refined / connectable: {ratio:.2f} (target <= 1.5); {frames:,} frames, {frames / wall:,.0f} frames/s")


def no_pruning_loop(out, eps: float, l: int, delta: float, n_pairs: int, seed: int, cores: int) -> dict:
    """Time the core's join on random pairs; scale to every pair of the library and ``cores``."""
    from jobs.results import read_features
    from wtsj_core import join_sequences

    features = read_features(out)
    ids = sorted(features)
    total = len(ids) * (len(ids) - 1) // 2
    rng = np.random.default_rng(seed + 1)
    pairs = set()
    while len(pairs) < min(n_pairs, total):
        a, b = sorted(rng.choice(len(ids), 2, replace=False))
        pairs.add((ids[a], ids[b]))
    pairs = sorted(pairs)
    join_sequences(features[ids[0]], features[ids[1]], eps, l, delta=delta)  # compile outside the clock
    found, seconds = {}, []
    for a, b in pairs:
        start = time.perf_counter()
        rows, _ = join_sequences(features[a], features[b], eps, l, delta=delta)
        seconds.append(time.perf_counter() - start)
        found[(a, b)] = {tuple(int(v) for v in r) for r in rows}
    per_pair = float(np.mean(seconds))
    return {"pairs": pairs, "found": found, "per_pair": per_pair, "total_pairs": total,
            "loop_seconds": per_pair * total / max(cores, 1),
            "connectable_share": float(np.mean([bool(v) for v in found.values()]))}


_JOB_WORK: dict = {}
_PRE_TEST_CHUNK = 4096  # pairs per pre-test call, as a join task screens a chunk of its tile
_WORK_PARTS = ("core", "families", "write", "pre-test", "rejected", "parse")


def _work_share(share: int) -> tuple[dict, int]:
    # In a forked process: this process's share of the job's own work, part by part (seconds),
    # and how many of its pairs passed the pre-test without connecting. "core" over the
    # connectable pairs is the exact-work floor.
    import pyarrow as pa

    from jobs.pipeline.ingest import load_sequence
    from jobs.pipeline.tables import stats_columns
    from jobs.pipeline.task_files import write_task_file
    from wtsj_core import join_trusted, pair_transitions, score_and_time_scale, summarize

    work = _JOB_WORK
    (eps, l, delta), cores, prepared = work["params"], work["cores"], work["prepared"]
    seconds = dict.fromkeys(_WORK_PARTS, 0.0)

    def timed(part, call, *args, **kwargs):
        start = time.perf_counter()
        result = call(*args, **kwargs)
        seconds[part] += time.perf_counter() - start
        return result

    def join(a, b, blocks=None):
        (P, sP, P32), (Q, sQ, Q32) = prepared[a], prepared[b]
        return join_trusted(P, Q, sP, sQ, eps, l, blocks=blocks, frames32=(P32, Q32))[0]

    found = [(a, b, timed("core", join, a, b)) for a, b in work["pairs"][share::cores]]
    for a, b, rows in found:
        timed("families", pair_transitions, prepared[a][0], prepared[b][0], rows, eps, work["tolerance"])
        timed("families", score_and_time_scale, rows[:, 0], rows[:, 1], rows[:, 2], rows[:, 3])
    rows = work["connections"]
    size = -(-rows.num_rows // cores)
    with tempfile.TemporaryDirectory(prefix="bench_write_") as folder:
        timed("write", write_task_file, folder, rows.slice(share * size, size), stats_columns("connections"), None)
    # Every pair of the library through the pre-test; the pairs it passes that do not connect
    # through the core, from the blocks the pre-test kept, as in a join task.
    bank, names, connectable = work["bank"], work["names"], work["connectable"]
    a_all, b_all = np.triu_indices(len(names), 1)
    rejected = 0
    for at in range(share * _PRE_TEST_CHUNK, len(a_all), cores * _PRE_TEST_CHUNK):
        a, b = a_all[at:at + _PRE_TEST_CHUNK], b_all[at:at + _PRE_TEST_CHUNK]
        for x, y, blocks in zip(a, b, timed("pre-test", bank.candidates, a, b, eps, l)):
            if blocks is not None and (names[x], names[y]) not in connectable:
                timed("rejected", join, names[x], names[y], blocks)
                rejected += 1
    settings = work["ingest"]
    for seq_id, path in work["files"][share::cores]:
        row = timed("parse", load_sequence, seq_id, 1, "s", str(path), "bench", settings)
        if row["features"] is not None:
            stored = np.asarray(row["features"], dtype=np.float32).reshape(row["n_frames"], row["dim"])
            timed("parse", summarize, stored, delta)
    return seconds, rejected


def job_work(config, cores: int) -> dict:
    """The job's own work outside Spark, split over ``cores`` forked processes, part by part.

    Parts: the core on the pairs the run found connectable (the exact-work floor), their
    families and representatives, writing the run's connections as Parquet, the block pre-test
    of every pair of the library, the core on the pairs it passes that do not connect, and
    parsing and summarizing every file.

    Returns
    -------
    dict
        ``pairs`` (connectable), ``per_pair`` (the core on one thread, seconds), ``seconds`` (the
        floor: the slowest process's core time), ``parts`` (each part's seconds, the mean over
        the processes), ``total`` (the slowest process's sum), ``library_pairs``, ``rejected``
        (pairs that pass the pre-test and do not connect) and ``files``.
    """
    import multiprocessing

    from jobs.pipeline.ingest import library_files, load_sequence
    from jobs.pipeline.join_pairs import CONNECTIONS_SCHEMA
    from jobs.pipeline.prepared import prepare
    from jobs.results import read_arrow, read_features, resolve_run, runs_filter
    from wtsj_core import family_tolerance, join_trusted, pair_transitions
    from wtsj_core.blockwise import BlockBank

    j = config.join
    params = resolve_run(config.out, j.eps, j.l, j.delta)
    connections = read_arrow(config.out, "connections", filters=runs_filter(params))
    connections = connections.select(CONNECTIONS_SCHEMA.names).cast(CONNECTIONS_SCHEMA).combine_chunks()
    pairs = sorted(set(zip(connections.column("seq_a").to_pylist(), connections.column("seq_b").to_pylist())))
    order = np.random.default_rng(0).permutation(len(pairs))  # even shares, whatever the pair order
    features = read_features(config.out)
    names = sorted(features)
    prepared = {name: prepare(name, features[name], j.delta) for name in names}
    bank = BlockBank([prepared[name][1] for name in names])
    files = library_files(config.library)
    # Every kernel loaded (compiled or from its cache) before the processes fork, outside the clock.
    if files:
        load_sequence(files[0][0], 1, "s", str(files[0][1]), "bench", config.ingest)
    if pairs:
        (P, sP, P32), (Q, sQ, Q32) = prepared[pairs[0][0]], prepared[pairs[0][1]]
        join_trusted(P, Q, sP, sQ, j.eps, j.l, frames32=(P32, Q32))
        join_trusted(P, Q, sP, sQ, j.eps, j.l, frames32=(P32, Q32), blocks=bank.candidates(
            np.array([names.index(pairs[0][0])]), np.array([names.index(pairs[0][1])]), j.eps, j.l)[0])
        pair_transitions(P, P, np.array([[0, 9, 0, 9], [1, 10, 1, 10]]), j.eps)  # the tie-break's kernels too
    _JOB_WORK.update(params=(j.eps, j.l, j.delta), cores=cores, prepared=prepared,
                       pairs=[pairs[k] for k in order], connectable=set(pairs), connections=connections,
                       tolerance=family_tolerance(config.ingest.frame_rate), bank=bank, names=names,
                       files=files, ingest=config.ingest)
    with multiprocessing.get_context("fork").Pool(cores) as pool:
        shares = pool.map(_work_share, range(cores))
    parts = {part: sum(s[part] for s, _ in shares) / cores for part in _WORK_PARTS}
    return {"pairs": len(pairs), "per_pair": sum(s["core"] for s, _ in shares) / max(1, len(pairs)),
            "seconds": max(s["core"] for s, _ in shares), "parts": parts,
            "total": max(sum(s.values()) for s, _ in shares), "library_pairs": len(names) * (len(names) - 1) // 2,
            "rejected": sum(n for _, n in shares), "files": len(files)}


def spot_check(out, params_l: int, loop: dict, eps: float, delta: float) -> int:
    from jobs.results import library_connections, resolve_run

    conns = library_connections(out, resolve_run(out, eps, params_l, delta))
    by_pair: dict = {}
    for r in conns.itertuples(index=False):
        by_pair.setdefault((r.seq_a, r.seq_b), set()).add((r.a_start, r.a_end, r.b_start, r.b_end))
    return sum(1 for pair in loop["pairs"] if by_pair.get(pair, set()) != loop["found"][pair])


def online_queries(out, files: list[Path], frame_rate: float) -> None:
    from jobs.serving.online import BlockIndex, read_query_features

    start = time.perf_counter()
    index = BlockIndex.load(out)
    load = time.perf_counter() - start
    queries = [read_query_features(path, frame_rate=frame_rate)[0] for path in files]
    index.query(queries[0])  # compile outside the clock
    times = []
    for features in queries:
        start = time.perf_counter()
        index.query(features)
        times.append(time.perf_counter() - start)
    t = np.array(times) * 1000
    print(f"  online index: load {load:.2f} s; {len(t)} new recordings: median {np.median(t):.0f} ms, "
          f"p90 {np.percentile(t, 90):.0f} ms, max {t.max():.0f} ms (target p90 <= 300 ms)")


def main(argv=None) -> int:
    parser = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    source = parser.add_mutually_exclusive_group(required=True)
    source.add_argument("--library", type=Path, help="a real library folder (AMC, BVH or .npy)")
    source.add_argument("--synthetic", type=int, metavar="N", help="a synthetic library of N sequences")
    parser.add_argument("--sample", type=int, help="take this many random files of --library")
    parser.add_argument("--add", type=int, default=0, help="files added in a second, incremental run")
    parser.add_argument("--queries", type=int, default=0, help="files held back as new recordings to query")
    parser.add_argument("--isolate", action="store_true", help="synthetic: isolate families (best case)")
    parser.add_argument("--source", type=Path, default=DEFAULT_SOURCE, help="synthetic: real features to cut")
    parser.add_argument("--loop-pairs", type=int, default=2000, help="random pairs timed for the no-pruning loop")
    parser.add_argument("--partitions", type=int, help="tasks of the join stage (default: the job's)")
    parser.add_argument("--seed", type=int, default=0)
    parser.add_argument("--json", type=Path, help="write the figures here")
    args = parser.parse_args(argv)

    from jobs.cli.all_pairs import quick_jit
    from jobs.runtime.config import load_config
    from jobs.runtime.session import build_session

    info = machine_info()
    cores = info["nproc"] or os.cpu_count() or 1
    print(f"machine: {info['cpu']}, {cores} cores, load at start {info['loadavg_start']}")
    work = Path(tempfile.mkdtemp(prefix="bench_scale_"))
    try:
        library = work / "library"
        added, queries = [], []
        if args.library is not None:
            picked, added, queries = split_library(args.library, args.sample, args.add, args.queries, args.seed)
            link_library(picked, args.library, library)
            print(f"library: {len(picked)} files of {args.library} (seed {args.seed}); {len(added)} to add, "
                  f"{len(queries)} to query")
        else:
            from benchmarks.synthetic import load_sources, make_library

            planted = make_library(load_sources(args.source), args.synthetic, library, seed=args.seed,
                                   isolate=args.isolate)
            print(f"synthetic library: {args.synthetic} sequences, {'isolated' if args.isolate else 'natural'}; "
                  f"{len(planted)} planted connections")
        config = load_config(None, library=library, out=work / "out")
        j = config.join
        print(f"join: eps {j.eps}, l {j.l}, delta {j.delta}, method {j.method}, grid dims {config.grid.dims}, "
              f"{config.ingest.frame_rate:g} fps")
        start = time.perf_counter()
        spark = build_session(f"local[{cores}]", conf=config.spark.conf, quick_jit=quick_jit(config))
        print(f"spark {spark.version} local[{cores}]; session start {time.perf_counter() - start:.1f} s")
        try:
            first = run_job(spark, config, "first run", args.partitions)
            from jobs.results import read_table

            frames = int(read_table(config.out, "sequences", columns=["n_frames"]).n_frames.sum())
            pair_report(first["summary"], frames, first["seconds"])
            if added:
                link_library(added, args.library, library)
                run_job(spark, config, f"incremental run (+{len(added)} files, target <= 60 s)")
        finally:
            spark.stop()
        loop = no_pruning_loop(config.out, j.eps, j.l, j.delta, args.loop_pairs, args.seed, cores)
        print(f"\n  no-pruning loop: join_sequences {loop['per_pair'] * 1000:.3f} ms per random pair "
              f"({len(loop['pairs'])} timed, {100 * loop['connectable_share']:.1f} % connectable); "
              f"{loop['total_pairs']:,} pairs on {cores} cores ~ {loop['loop_seconds']:.0f} s")
        print(f"  job / no-pruning loop: {first['seconds']:.1f} / {loop['loop_seconds']:.1f} = "
              f"{first['seconds'] / loop['loop_seconds']:.2f} (target <= 0.25)")
        floor = job_work(config, cores)
        print(f"  exact-work floor: join_trusted on the {floor['pairs']:,} connectable pairs, "
              f"{floor['per_pair'] * 1000:.3f} ms per pair on one thread, {floor['seconds']:.1f} s on {cores} processes")
        print(f"  job / floor: {first['seconds']:.1f} / {floor['seconds']:.1f} = "
              f"{first['seconds'] / max(floor['seconds'], 1e-9):.2f} (target <= 1.25)")
        parts, n_files = floor["parts"], floor["files"]
        print(f"\n  the job's own work outside Spark, on {cores} processes (seconds, the mean of the processes):")
        work_rows = [
            (f"the core on the {floor['pairs']:,} connectable pairs (the floor)", parts["core"]),
            ("their families and representatives", parts["families"]),
            (f"writing their {first['summary'].connections:,} connections", parts["write"]),
            (f"the pre-test of all {floor['library_pairs']:,} pairs", parts["pre-test"]),
            (f"the core on the {floor['rejected']:,} pairs it passes that do not connect", parts["rejected"]),
            (f"parsing and summarizing the {n_files:,} files", parts["parse"]),
            ("in all (the slowest process)", floor["total"])]
        print("\n".join("    " + line for line in format_table(
            ("part", "seconds"), [(name, f"{value:.2f}") for name, value in work_rows]).splitlines()))
        print(f"  own work / floor: {floor['total'] / max(floor['seconds'], 1e-9):.2f}; job / own work: "
              f"{first['seconds']:.1f} / {floor['total']:.1f} = {first['seconds'] / max(floor['total'], 1e-9):.2f}")
        differ = spot_check(config.out, j.l, loop, j.eps, j.delta)
        print(f"  exactness: the job's connections of the {len(loop['pairs'])} timed pairs equal the core's: "
              f"{'yes' if not differ else f'NO, {differ} pairs differ'}")
        if queries:
            online_queries(config.out, queries, config.ingest.frame_rate)
        if args.json:
            s = first["summary"]
            args.json.write_text(json.dumps({
                "job_seconds": first["seconds"], "peak_rss": first["peak_rss"], "frames": frames,
                "sequences": first["summary"].sequences_total,
                "stages": [vars(x) for x in s.stages], "loop_seconds": loop["loop_seconds"],
                "per_pair": loop["per_pair"], "floor_seconds": floor["seconds"],
                "floor_per_pair": floor["per_pair"], "own_work_seconds": floor["total"],
                "own_work_parts": floor["parts"], **{k: getattr(s, k) for k in (
                    "pairs_considered", "pairs_after_grid", "pairs_after_filter", "pairs_refined",
                    "connectable_pairs", "connections")}}, indent=1))
        return 1 if differ else 0
    finally:
        shutil.rmtree(work, ignore_errors=True)


if __name__ == "__main__":
    sys.exit(main())
