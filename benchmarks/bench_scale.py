#!/usr/bin/env python3
"""Scale benchmark of the all-pairs Spark job: prints figures, never asserts a time.

For each N in ``--sizes``: a synthetic library of N sequences of 500-3000 frames is generated
from the real CMU features (:mod:`benchmarks.synthetic`: families of 2-4 sequences share planted,
time-warped segments; families are isolated from each other by per-family cube symmetries), then
the job runs embedded (``build_session("local[*]")`` + ``run_all_pairs``) into a fresh temporary
results folder. Printed per N:

* generation time; job wall time, split into stages (ingest, summarize, projection, grid join,
  block filter, join UDF + write). Stage boundaries are taken by wrapping the job's stage
  functions (``jobs.pipeline.ingest.ingest``, ``jobs.pipeline.summarize.summarize_sequences``, ...) with
  timestamping shims for the run: a stage function is called right after the action of the
  previous stage finished, so the gaps are the stages' times;
* pairs considered and surviving each pruning stage (``RunSummary``), block pairs of the grid;
* the fraction of *unrelated* pairs (not in ``planted.csv``) pruned before the join UDF. The job
  does not expose which pairs reached stage 5 (``RunSummary`` only has counts); the shim around
  ``jobs.pipeline.join_pairs.join_candidate_pairs`` collects its (cached) input pairs. The hook the job
  would need: return or persist the stage-4 survivor list (e.g. a ``candidates`` table or a
  ``RunSummary.survivors`` field);
* shuffle read/write bytes: from the driver's live status store
  (``sparkContext._jsc.sc().statusStore().executorList``; works with the UI disabled),
  difference over the run;
* connections found, connectable pairs, connections on unrelated pairs, and the recall of the
  planted connections (a planted row is recalled if a connection of its pair overlaps both of
  its intervals); ``joinable`` = planted rows whose intervals both have >= l frames;
* a spot check of exactness: ``--check`` sampled candidate pairs and pruned pairs are joined
  directly with ``wtsj_core.l_eps_join``; the job's rows must be the same (pruned: none).

Targets: N = 1,000 in at most 10 minutes on a 2-core machine, >= 95 % of unrelated pairs
pruned before the UDF. ``--time-limit`` cancels a run that exceeds it (the stage it reached and
the elapsed time are printed). The plot ``benchmarks/results/scale.png`` shows time vs N
(``--plot-with`` adds the results of other ``--json`` files, e.g. of a separate N = 1000 run).

Usage::

    .venv/bin/python benchmarks/bench_scale.py --quick            # N = 10, ~2 min with the Spark start
    .venv/bin/python benchmarks/bench_scale.py --sizes 100 300 --json OUT/scale_small.json
    .venv/bin/python benchmarks/bench_scale.py --sizes 1000 --time-limit 1500 --plot-with OUT/scale_small.json
"""
from __future__ import annotations

import argparse
import json
import os
import platform
import shutil
import sys
import tempfile
import threading
import time
from contextlib import contextmanager
from pathlib import Path

import numpy as np
import pandas as pd

ROOT = Path(__file__).resolve().parents[1]
if str(ROOT) not in sys.path:
    sys.path.insert(0, str(ROOT))

from jobs.pipeline import tables  # noqa: E402
from benchmarks.synthetic import load_sources, make_library  # noqa: E402

DEFAULT_SOURCE = ROOT.parent / "shared" / "data" / "cmu"
DEFAULT_PLOT = ROOT / "benchmarks" / "results" / "scale.png"
TARGET_N, TARGET_SECONDS, TARGET_PRUNED = 1000, 600.0, 0.95

# (module, function, stage that starts when it is called)
STAGE_HOOKS = [
    ("jobs.pipeline.ingest", "ingest", "ingest"),
    ("jobs.pipeline.summarize", "summarize_sequences", "summarize"),
    ("jobs.pipeline.grid_join", "fit_block_projection", "projection"),
    ("jobs.pipeline.grid_join", "grid_block_pairs", "grid join"),
    ("jobs.pipeline.pair_filter", "filter_pairs", "block filter"),
    ("jobs.pipeline.join_pairs", "join_candidate_pairs", "join UDF + write"),
]


class Probe:
    """Timestamps of the job's stages and the data the shims collect."""

    def __init__(self):
        self.marks: list[tuple[str, float]] = []
        self.extra: dict[str, float] = {}  # seconds the shims themselves spent, per stage
        self.block_pairs = None
        self.survivors = None

    def mark(self, stage: str):
        self.marks.append((stage, time.perf_counter()))
        print(f"    [{time.strftime('%H:%M:%S')}] stage: {stage}", flush=True)

    @property
    def stage(self) -> str:
        return self.marks[-1][0] if self.marks else "start"


@contextmanager
def instrumented(probe: Probe):
    """Wrap the job's stage functions with timestamping shims for the duration of a run."""
    import importlib

    saved = []
    for module_name, fn_name, stage in STAGE_HOOKS:
        module = importlib.import_module(module_name)
        original = getattr(module, fn_name)
        saved.append((module, fn_name, original))

        def shim(*args, __original=original, __stage=stage, **kwargs):
            probe.mark(__stage)
            t = time.perf_counter()
            if __stage == "block filter":  # its input (block pairs) is cached by the job already
                probe.block_pairs = args[0].count()
            elif __stage == "join UDF + write":  # the stage-4 survivors, cached by the job
                probe.survivors = args[0].select("seq_a", "seq_b").toPandas()
            probe.extra[__stage] = probe.extra.get(__stage, 0.0) + time.perf_counter() - t
            return __original(*args, **kwargs)

        setattr(module, fn_name, shim)
    try:
        yield probe
    finally:
        for module, fn_name, original in saved:
            setattr(module, fn_name, original)


def shuffle_bytes(spark) -> tuple[int, int] | None:
    """(read, write) shuffle bytes of all executors so far, from the live status store."""
    try:
        store = spark.sparkContext._jsc.sc().statusStore()
        executors = store.executorList(True)
        read = write = 0
        for i in range(executors.size()):
            e = executors.apply(i)
            read += int(e.totalShuffleRead())
            write += int(e.totalShuffleWrite())
        return read, write
    except Exception as exc:  # py4j / API drift: say so, do not die
        print(f"    shuffle metrics not reachable: {type(exc).__name__}: {exc}")
        return None


def _mb(b) -> str:
    return f"{b / 2**20:.1f} MB"


def overlaps(conn: pd.DataFrame, row) -> bool:
    return bool(((conn.a_start <= row.a_end) & (row.a_start <= conn.a_end)
                 & (conn.b_start <= row.b_end) & (row.b_start <= conn.b_end)).any())


def recall(planted: pd.DataFrame, connections: pd.DataFrame, l: int) -> dict:
    by_pair = {k: g for k, g in connections.groupby(["seq_a", "seq_b"])}
    empty = connections.iloc[:0]
    hit = np.array([overlaps(by_pair.get((r.seq_a, r.seq_b), empty), r) for r in planted.itertuples()], bool)
    joinable = ((planted.a_end - planted.a_start + 1 >= l) & (planted.b_end - planted.b_start + 1 >= l)).to_numpy()
    return {"planted": len(planted), "recalled": int(hit.sum()), "joinable": int(joinable.sum()),
            "joinable_recalled": int((hit & joinable).sum()),
            "missed": planted[~hit & joinable][["seq_a", "seq_b", "a_start", "a_end", "b_start", "b_end"]]}


def spot_check(lib: Path, connections: pd.DataFrame, survivors: set, pruned_sample: list, joined_sample: list,
               eps: float, l: int, delta: float) -> list[str]:
    """Join sampled pairs with wtsj_core directly; return the disagreements with the job."""
    from wtsj_core import l_eps_join

    problems = []
    cols = ["a_start", "a_end", "b_start", "b_end"]
    for a, b in pruned_sample + joined_sample:
        P, Q = np.load(lib / f"{a}.npy"), np.load(lib / f"{b}.npy")
        direct = sorted((c.p_start, c.p_end, c.q_start, c.q_end) for c in l_eps_join(P, Q, eps, l, delta=delta))
        job = connections[(connections.seq_a == a) & (connections.seq_b == b)]
        got = sorted(tuple(int(v) for v in r) for r in job[cols].itertuples(index=False))
        if direct != got:
            where = "pruned" if (a, b) not in survivors else "joined"
            problems.append(f"{a}-{b} ({where}): job {len(got)} rows, l_eps_join {len(direct)} rows")
    return problems


class Watchdog:
    """Cancel all Spark jobs once ``limit`` seconds have passed since ``start()``."""

    def __init__(self, spark, limit: float | None, probe: Probe):
        self.spark, self.limit, self.probe = spark, limit, probe
        self.fired = False
        self._timer = None

    def start(self):
        if self.limit:
            self._timer = threading.Timer(self.limit, self._fire)
            self._timer.daemon = True
            self._timer.start()

    def _fire(self):
        self.fired = True
        print(f"    time limit {self.limit:.0f} s reached in stage '{self.probe.stage}': cancelling", flush=True)
        self.spark.sparkContext.cancelAllJobs()

    def stop(self):
        if self._timer:
            self._timer.cancel()


def run_size(spark, sources, n: int, args, workdir: Path) -> dict:
    from jobs.pipeline.run import run_all_pairs
    from jobs.config import load_config

    lib, out = workdir / f"lib_{n}", workdir / f"out_{n}"
    shutil.rmtree(out, ignore_errors=True)
    print(f"\n=== N = {n} ===", flush=True)
    t = time.perf_counter()
    planted = make_library(sources, n, lib, min_len=args.min_len, max_len=args.max_len, seed=args.seed)
    gen_s = time.perf_counter() - t
    lengths = [len(np.load(p, mmap_mode="r")) for p in sorted(lib.glob("syn_*.npy"))]
    planted_pairs = set(zip(planted.seq_a, planted.seq_b))
    total_pairs = n * (n - 1) // 2
    print(f"  generation: {gen_s:.1f} s; {n} sequences, {sum(lengths)} frames "
          f"(min {min(lengths)}, median {int(np.median(lengths))}, max {max(lengths)}); "
          f"{len(planted)} planted connections in {len(planted_pairs)} pairs", flush=True)

    config = load_config(library=lib, out=out)
    j = config.join
    probe = Probe()
    before = shuffle_bytes(spark)
    dog = Watchdog(spark, args.time_limit, probe)
    res = {"n": n, "frames": int(sum(lengths)), "generation_s": gen_s, "planted": len(planted),
           "planted_pairs": len(planted_pairs), "pairs_total": total_pairs, "finished": False}
    started = time.perf_counter()
    dog.start()
    try:
        with instrumented(probe):
            summary = run_all_pairs(spark, config, log=lambda s: print("    " + s))
    except Exception as exc:
        elapsed = time.perf_counter() - started
        dog.stop()
        reason = "time limit" if dog.fired else f"{type(exc).__name__}: {str(exc).splitlines()[0][:300]}"
        print(f"  NOT FINISHED ({reason}): reached stage '{probe.stage}' after {elapsed:.1f} s")
        res.update(job_s=elapsed, stage_reached=probe.stage, stage_s=_stage_times(probe, started, time.perf_counter()))
        for name, s in res["stage_s"].items():
            print(f"    {name:<18} {s:8.1f} s")
        return res
    ended = time.perf_counter()
    dog.stop()
    time.sleep(1.0)  # let the status store see the last task ends
    after = shuffle_bytes(spark)
    wall = ended - started
    stages = _stage_times(probe, started, ended)
    res.update(finished=True, job_s=wall, stage_s=stages, summary={k: v for k, v in vars(summary).items() if k != "errors"})

    print(f"  job wall time: {wall:.1f} s (RunSummary.seconds {summary.seconds:.1f}; "
          f"shims {sum(probe.extra.values()):.1f} s excluded from the stages); load average after: "
          + " ".join(f"{v:.1f}" for v in os.getloadavg()) + f" on {os.cpu_count()} cores")
    for name, s in stages.items():
        print(f"    {name:<18} {s:8.1f} s  ({100 * s / wall:4.1f} %)")
    print("  " + "\n  ".join(summary.lines()))
    print(f"  block pairs from the grid join: {probe.block_pairs}")
    print(f"  pairs: considered {summary.pairs_considered}, after grid {summary.pairs_after_grid} "
          f"({100 * summary.pairs_after_grid / max(total_pairs, 1):.2f} %), after filter "
          f"{summary.pairs_after_filter} ({100 * summary.pairs_after_filter / max(total_pairs, 1):.2f} %)")

    survivors = set(zip(probe.survivors.seq_a, probe.survivors.seq_b)) if probe.survivors is not None else set()
    unrelated_total = total_pairs - len(planted_pairs)
    unrelated_joined = len(survivors - planted_pairs)
    pruned_frac = 1.0 - unrelated_joined / unrelated_total if unrelated_total else float("nan")
    planted_joined = len(survivors & planted_pairs)
    print(f"  unrelated pairs: {unrelated_total}; reached the join UDF: {unrelated_joined}; "
          f"pruned before the UDF: {100 * pruned_frac:.2f} % (target >= {100 * TARGET_PRUNED:.0f} %)")
    print(f"  planted pairs reaching the UDF: {planted_joined} / {len(planted_pairs)}")

    conn = _read_connections(out)
    conn = conn[conn.run_id == summary.run_id]
    conn_pairs = set(zip(conn.seq_a, conn.seq_b))
    rec = recall(planted, conn, j.l)
    print(f"  connections: {len(conn)} in {len(conn_pairs)} pairs; on unrelated pairs: "
          f"{int(sum(1 for p in zip(conn.seq_a, conn.seq_b) if p not in planted_pairs))} rows in "
          f"{len(conn_pairs - planted_pairs)} pairs")
    print(f"  recall of planted connections: {rec['recalled']} / {rec['planted']} "
          f"({100 * rec['recalled'] / max(rec['planted'], 1):.1f} %); joinable (both intervals >= l): "
          f"{rec['joinable_recalled']} / {rec['joinable']} ({100 * rec['joinable_recalled'] / max(rec['joinable'], 1):.1f} %)")
    if len(rec["missed"]):
        print("    missed joinable rows (first 5):\n" + rec["missed"].head().to_string())
    if before and after:
        sr, sw = after[0] - before[0], after[1] - before[1]
        print(f"  shuffle: read {_mb(sr)}, write {_mb(sw)}")
        res.update(shuffle_read=sr, shuffle_write=sw)
    else:
        print("  shuffle: not reachable")

    rng = np.random.default_rng(args.seed)
    ids = [f"syn_{i:04d}" for i in range(n)]
    pruned_sample, joined_sample = [], sorted(survivors)
    if args.check:
        joined_sample = [joined_sample[k] for k in rng.permutation(len(joined_sample))[: args.check]]
        tries = 0
        while len(pruned_sample) < args.check and tries < 100 * args.check and n > 1:
            tries += 1
            a, b = sorted(rng.choice(n, 2, replace=False))
            if (ids[a], ids[b]) not in survivors:
                pruned_sample.append((ids[a], ids[b]))
        t = time.perf_counter()
        problems = spot_check(lib, conn, survivors, pruned_sample, joined_sample, j.eps, j.l, j.delta)
        print(f"  exactness spot check: {len(pruned_sample)} pruned + {len(joined_sample)} joined pairs "
              f"vs l_eps_join: {'OK' if not problems else f'{len(problems)} DIFFER'} ({time.perf_counter() - t:.1f} s)")
        for p in problems[:10]:
            print("    " + p)
        res["check_problems"] = problems
    res.update(unrelated_total=unrelated_total, unrelated_joined=unrelated_joined, unrelated_pruned=pruned_frac,
               block_pairs=probe.block_pairs, connections=len(conn), connectable_pairs=len(conn_pairs),
               unrelated_connectable_pairs=len(conn_pairs - planted_pairs),
               recalled=rec["recalled"], joinable=rec["joinable"], joinable_recalled=rec["joinable_recalled"])
    return res


def _read_connections(out) -> pd.DataFrame:
    from jobs.results import read_table

    return read_table(out, "connections")


def _stage_times(probe: Probe, started: float, ended: float) -> dict:
    names = ["setup"] + [m[0] for m in probe.marks]
    times = [started] + [m[1] for m in probe.marks] + [ended]
    out = {}
    for name, t0, t1 in zip(names, times, times[1:]):
        out[name] = out.get(name, 0.0) + (t1 - t0)
    for name, extra in probe.extra.items():  # the shims' own work is not the job's
        out[name] = max(0.0, out[name] - extra)
    return out


def plot(results: list[dict], path: Path) -> None:
    import matplotlib

    matplotlib.use("Agg")
    import matplotlib.pyplot as plt

    done = sorted((r for r in results if r.get("finished")), key=lambda r: r["n"])
    if not done:
        print("no finished runs to plot")
        return
    ns = [r["n"] for r in done]
    fig, ax = plt.subplots(figsize=(9, 4.5))
    ax.plot(ns, [r["job_s"] for r in done], "o-", color="k", lw=2, label="job wall time")
    stage_names = [s for s in done[-1]["stage_s"]]
    for s in stage_names:
        ax.plot(ns, [r["stage_s"].get(s, 0.0) for r in done], ".--", label=s)
    ax.plot(ns, [r["generation_s"] for r in done], "x:", color="grey", label="generation")
    for r in results:
        if not r.get("finished"):
            ax.plot([r["n"]], [r["job_s"]], "rv", ms=10, label=f"N={r['n']} cancelled ({r['stage_reached']})")
    ax.axhline(TARGET_SECONDS, color="r", lw=0.8, ls=":", label="10 min target (N=1000)")
    ax.set_xscale("log")
    ax.set_yscale("log")
    ax.set_xlabel("library size N (sequences of 500-3000 frames)")
    ax.set_ylabel("seconds")
    ax.set_title(f"all-pairs job, local[*] on {os.cpu_count()} cores")
    ax.legend(fontsize=7, loc="upper left", bbox_to_anchor=(1.01, 1.0))
    ax.grid(True, which="both", alpha=0.3)
    fig.tight_layout()
    path.parent.mkdir(parents=True, exist_ok=True)
    fig.savefig(path, dpi=120)
    print(f"plot: {path}")


def main(argv=None) -> int:
    parser = argparse.ArgumentParser(description=__doc__.split("\n")[0])
    parser.add_argument("--sizes", type=int, nargs="+", default=[100, 300, 1000])
    parser.add_argument("--quick", action="store_true", help="N = 10 only (smoke run)")
    parser.add_argument("--source", type=Path, default=DEFAULT_SOURCE)
    parser.add_argument("--seed", type=int, default=0)
    parser.add_argument("--min-len", type=int, default=500)
    parser.add_argument("--max-len", type=int, default=3000)
    parser.add_argument("--check", type=int, default=30, help="pairs of each kind for the exactness spot check")
    parser.add_argument("--warmup", type=int, default=6, help="N of an unreported first run (0: none)")
    parser.add_argument("--time-limit", type=float, default=None, help="seconds per job run before cancelling")
    parser.add_argument("--workdir", type=Path, default=None, help="keep libraries and results here")
    parser.add_argument("--json", type=Path, default=None, help="write the figures here")
    parser.add_argument("--plot", type=Path, default=DEFAULT_PLOT)
    parser.add_argument("--plot-with", type=Path, nargs="*", default=[], help="other --json files to plot too")
    args = parser.parse_args(argv)
    sizes = [10] if args.quick else args.sizes
    if args.quick:
        args.warmup = 0

    from jobs.config import load_config
    from jobs.session import build_session

    print(f"machine: {platform.machine()}, {os.cpu_count()} cores, Python {platform.python_version()}")
    t = time.perf_counter()
    sources = load_sources(args.source)
    print(f"sources: {len(sources)} CMU sequences, {sum(map(len, sources.values()))} frames, "
          f"features in {time.perf_counter() - t:.1f} s")
    config = load_config()
    t = time.perf_counter()
    spark = build_session("local[*]", conf=config.spark.conf)
    print(f"spark {spark.version}, master {spark.sparkContext.master}, default parallelism "
          f"{spark.sparkContext.defaultParallelism}; session start {time.perf_counter() - t:.1f} s")
    print(f"join: eps {config.join.eps}, l {config.join.l}, delta {config.join.delta}, method {config.join.method}, "
          f"grid dims {config.grid.dims}; spark conf {config.spark.conf}")

    tmp = None
    workdir = args.workdir
    if workdir is None:
        tmp = tempfile.mkdtemp(prefix="bench_scale_")
        workdir = Path(tmp)
    workdir.mkdir(parents=True, exist_ok=True)
    results = []
    try:
        if args.warmup:  # first runs pay for Python-worker start, numba compilation, Delta setup
            t = time.perf_counter()
            quiet = argparse.Namespace(**{**vars(args), "check": 0, "time_limit": None})
            run_size(spark, sources, args.warmup, quiet, workdir)
            print(f"(warm-up run N={args.warmup}: {time.perf_counter() - t:.1f} s, not in the figures)")
        for n in sizes:
            results.append(run_size(spark, sources, n, args, workdir))
            if args.json:
                args.json.write_text(json.dumps(results, indent=1, default=str))
    finally:
        spark.stop()
        if tmp:
            shutil.rmtree(tmp, ignore_errors=True)

    other = []
    for p in args.plot_with:
        other += json.loads(Path(p).read_text())
    ns_now = {r["n"] for r in results}
    all_results = [r for r in other if r["n"] not in ns_now] + results
    print("\n=== summary ===")
    print(f"{'N':>6} {'frames':>9} {'gen s':>7} {'job s':>8} {'considered':>10} {'grid':>8} {'filter':>7} "
          f"{'unrel. pruned':>13} {'recall':>7} {'shuffle MB':>10}  dominant stage")
    for r in sorted(all_results, key=lambda r: r["n"]):
        if not r.get("finished"):
            print(f"{r['n']:>6} {r['frames']:>9} {r['generation_s']:>7.1f} {r['job_s']:>8.1f}  "
                  f"NOT FINISHED, reached '{r['stage_reached']}'")
            continue
        s = r["summary"]
        dom = max(r["stage_s"].items(), key=lambda kv: kv[1])
        shuf = (r.get("shuffle_read", 0) + r.get("shuffle_write", 0)) / 2**20 if "shuffle_read" in r else float("nan")
        print(f"{r['n']:>6} {r['frames']:>9} {r['generation_s']:>7.1f} {r['job_s']:>8.1f} {s['pairs_considered']:>10} "
              f"{s['pairs_after_grid']:>8} {s['pairs_after_filter']:>7} {100 * r['unrelated_pruned']:>12.2f}% "
              f"{100 * r['recalled'] / max(r['planted'], 1):>6.1f}% {shuf:>10.1f}  {dom[0]} ({dom[1]:.0f} s)")
    if any(r["n"] == TARGET_N and r.get("finished") for r in all_results):
        r = next(r for r in all_results if r["n"] == TARGET_N and r.get("finished"))
        print(f"target N={TARGET_N}: {r['job_s']:.0f} s vs {TARGET_SECONDS:.0f} s; unrelated pruned "
              f"{100 * r['unrelated_pruned']:.2f} % vs {100 * TARGET_PRUNED:.0f} %")
    plot(all_results, args.plot)
    return 1 if any(r.get("check_problems") for r in results) else 0


if __name__ == "__main__":
    sys.exit(main())
