#!/usr/bin/env python3
"""Benchmark of the exact l-eps-join: prints figures, never asserts a time.

What it measures, all in one run so that the figures can be read as ratios:

1. Smooth 30-dim random walks in [0, 1] (mocap-like: frames ~20 apart are ~0.3 apart, random
   frame pairs ~1.1) with planted time-warped matching segments, m = n in ``--sizes``. For each
   size, interleaved and repeated (median reported): the bare BLAS full distance matrix (the floor),
   the matching matrix, the filter, the Flooding and Skywave refinements and the public
   ``l_eps_join`` end to end; node/region/connection counts; whether every planted pair was found.
2. The brute-force reference (``tests/naive.py``) on small inputs, timed once side by side with
   Flooding and Skywave, and checked for identical output.
3. Adversarial matching matrices (all ones, fed blocks, bands, random densities) through
   ``join_matrix`` with both refinements; their results must be identical.

Exit status is non-zero only for a correctness failure (outputs that differ), never for a time.

Usage::

    .venv/bin/python benchmarks/bench_join.py            # full run (a few minutes on 2 cores)
    .venv/bin/python benchmarks/bench_join.py --quick    # smoke run, a few seconds
    .venv/bin/python benchmarks/bench_join.py --sizes 1500 --repeats 11 --json out.json
"""
from __future__ import annotations

import argparse
import gc
import json
import os
import sys
import time
from pathlib import Path

import numpy as np

ROOT = Path(__file__).resolve().parents[1]
if str(ROOT) not in sys.path:
    sys.path.insert(0, str(ROOT))

from benchmarks.common import bare_full_matrix, bare_gemm, machine_info, print_machine, table  # noqa: E402

import wtsj_core  # noqa: E402
from wtsj_core import join_matrix, l_eps_join, resample_frames  # noqa: E402
from wtsj_core.join import find_regions, refine_regions  # noqa: E402
from wtsj_core.matching import matching_matrix_trusted  # noqa: E402
from tests.matrices import band, fed_block  # noqa: E402
from tests.naive import naive_join_matrix, naive_matching_matrix  # noqa: E402

DIM = 30
DEFAULT_SIZES = (500, 1000, 1500, 2000, 3000, 5000)
DEFAULT_NAIVE_SIZES = (120, 200)
TARGET_SIZE = 1500  # target: at 1,500 x 1,500 the join costs at most TARGET_RATIO x the bare matrix
TARGET_RATIO = 2.0

# Random-walk calibration (checked by calibration() and printed): a mean-reverting walk
# (Ornstein-Uhlenbeck: cumulative sums of Gaussian steps pulled towards a per-feature centre) with
# stationary spread WALK_SIGMA per feature and time constant WALK_TAU frames, smoothed by a moving
# average of WALK_SMOOTH frames, clipped into [0, 1]. Gives ~0.28 at lag 20 and ~1.1 between
# random frames of two independent walks that share the centre (one "skeleton" for the library).
WALK_SIGMA = 0.142
WALK_TAU = 250.0
WALK_SMOOTH = 9
PLANT_MIN, PLANT_MAX = 100, 300  # planted segment length in P (frames)
PLANT_SCALE = (0.7, 1.3)  # Q length / P length of a planted segment
PLANT_NOISE = 0.004  # per-feature Gaussian jitter added to the planted Q frames
PLANT_TIME_JITTER = 0.5  # amplitude (frames) of the smooth jitter of the resampling positions
FRAMES_PER_PLANT = 750  # one planted segment per this many frames (at least one)


# --------------------------------------------------------------------------------------------
# Inputs
# --------------------------------------------------------------------------------------------
def random_walk(rng: np.random.Generator, n: int, center: np.ndarray) -> np.ndarray:
    """Smooth mean-reverting 30-dim walk of ``n`` frames in [0, 1] (float64)."""
    a = 1.0 / WALK_TAU
    step = WALK_SIGMA * np.sqrt(2.0 * a)
    burn = 4 * int(WALK_TAU)
    total = n + burn + WALK_SMOOTH - 1
    steps = step * rng.standard_normal((total, center.shape[0]))
    x = np.empty_like(steps)
    x[0] = center + WALK_SIGMA * rng.standard_normal(center.shape[0])
    for t in range(1, total):
        x[t] = x[t - 1] + a * (center - x[t - 1]) + steps[t]
    c = np.cumsum(np.vstack([np.zeros((1, x.shape[1])), x]), axis=0)
    smooth = (c[WALK_SMOOTH:] - c[:-WALK_SMOOTH]) / WALK_SMOOTH  # moving average, 'valid'
    return np.ascontiguousarray(np.clip(smooth[burn : burn + n], 0.0, 1.0))


def plant_segments(rng, P, Q, count):
    """Copy ``count`` segments of P into Q, time-warped; return the planted (p0, p1, q0, q1, scale).

    P and Q are cut into ``count`` equal slots; segment k of Q comes from a randomly permuted slot
    of P, so planted pairs lie anywhere in the matrix, not only on its diagonal.
    """
    m, n = P.shape[0], Q.shape[0]
    slot_p, slot_q = m // count, n // count
    order = rng.permutation(count)
    planted = []
    for k in range(count):
        p_lo, q_lo = order[k] * slot_p, k * slot_q
        length = int(rng.integers(min(PLANT_MIN, slot_p), min(PLANT_MAX, slot_p) + 1))
        hi_scale = min(PLANT_SCALE[1], slot_q / length)
        lo_scale = min(PLANT_SCALE[0], hi_scale)
        scale = float(rng.uniform(lo_scale, hi_scale))
        q_len = max(1, min(slot_q, int(round(length * scale))))
        p0 = p_lo + int(rng.integers(0, slot_p - length + 1))
        q0 = q_lo + int(rng.integers(0, slot_q - q_len + 1))
        # Resampling positions along P's segment with a small smooth time jitter.
        pos = np.linspace(0.0, length - 1.0, q_len)
        jitter = np.convolve(rng.standard_normal(q_len + 8), np.ones(9) / 3.0, mode="valid")[:q_len]
        pos = np.clip(pos + PLANT_TIME_JITTER * np.clip(jitter, -1, 1), 0.0, length - 1.0) + p0
        seg = resample_frames(P, pos)
        seg += PLANT_NOISE * rng.standard_normal(seg.shape)
        Q[q0 : q0 + q_len] = np.clip(seg, 0.0, 1.0)
        planted.append((p0, p0 + length - 1, q0, q0 + q_len - 1, q_len / length))
    return planted


def make_pair(n: int, seed: int, frames_per_plant: int = FRAMES_PER_PLANT):
    """Two independent smooth walks of ``n`` frames with planted time-warped matches in Q."""
    rng = np.random.default_rng(seed)
    center = np.random.default_rng(12345).uniform(0.35, 0.65, DIM)  # one library-wide centre
    P = random_walk(rng, n, center)
    Q = random_walk(rng, n, center)
    planted = plant_segments(rng, P, Q, max(1, n // frames_per_plant))
    return P, Q, planted


def calibration(seed: int) -> dict:
    """Distances the walk generator produces (printed so the calibration can be checked)."""
    rng = np.random.default_rng(seed)
    center = np.random.default_rng(12345).uniform(0.35, 0.65, DIM)
    P = random_walk(rng, 3000, center)
    Q = random_walk(rng, 3000, center)
    out = {f"lag_{k}": float(np.linalg.norm(P[k:] - P[:-k], axis=1).mean()) for k in (1, 5, 20, 60)}
    i = rng.integers(0, 3000, 20000)
    j = rng.integers(0, 3000, 20000)
    d = np.linalg.norm(P[i] - Q[j], axis=1)
    out["random_pair_mean"] = float(d.mean())
    out["random_pair_min"] = float(d.min())
    return out


def adversarial_cases(size: int, seed: int):
    """The adversarial matrices, scaled from their 2,000 x 2,000 definitions to ``size``."""
    s = size / 2000.0
    block = max(2, int(round(1000 * s)))
    width = max(1, int(round(100 * s)))
    rng = np.random.default_rng(seed)
    return [
        ("all ones", lambda: np.ones((size, size), dtype=bool)),
        (f"fed_block({size},{size},{block},{int(round(500 * s))})",
         lambda: fed_block(size, size, block, max(1, int(round(500 * s))))),
        (f"fed_block({size},{size},{block},{int(round(1000 * s))})",
         lambda: fed_block(size, size, block, max(1, int(round(1000 * s))))),
        (f"band({size},{size},{width})", lambda: band(size, size, width)),
        (f"band({size},{size},{width},holes=0.3)", lambda: band(size, size, width, holes=0.3)),
        ("random density 0.5", lambda: rng.random((size, size)) < 0.5),
        ("random density 0.7", lambda: rng.random((size, size)) < 0.7),
    ]


# --------------------------------------------------------------------------------------------
# Timing helpers
# --------------------------------------------------------------------------------------------
def timed(fn, *args, **kwargs):
    """Run ``fn`` once; return (seconds, result)."""
    t0 = time.perf_counter()
    result = fn(*args, **kwargs)
    return time.perf_counter() - t0, result


def as_rows(connections) -> list[tuple[int, int, int, int]]:
    return [(c.p_start, c.p_end, c.q_start, c.q_end) for c in connections]


def rows_of(array: np.ndarray) -> list[tuple[int, int, int, int]]:
    return [tuple(int(v) for v in r) for r in np.asarray(array).reshape(-1, 4)]


def nodes_in_regions(M: np.ndarray, regions: np.ndarray) -> tuple[int, int]:
    nodes = cells = 0
    for r0, r1, c0, c1 in regions:
        nodes += int(np.count_nonzero(M[r0 : r1 + 1, c0 : c1 + 1]))
        cells += int((r1 - r0 + 1) * (c1 - c0 + 1))
    return nodes, cells


def recovery(planted, rows) -> tuple[int, float]:
    """How many planted pairs some found connection overlaps (on both axes); worst coverage.

    Coverage of a planted pair = the best, over found connections, of the smaller of the fractions
    of its P and Q intervals the connection covers.
    """
    hit = 0
    worst = 1.0
    for p0, p1, q0, q1, _ in planted:
        best = 0.0
        for a0, a1, b0, b1 in rows:
            op = min(p1, a1) - max(p0, a0) + 1
            oq = min(q1, b1) - max(q0, b0) + 1
            if op > 0 and oq > 0:
                best = max(best, min(op / (p1 - p0 + 1), oq / (q1 - q0 + 1)))
        hit += best > 0
        worst = min(worst, best)
    return hit, worst


def warm_up(eps: float, l: int) -> float:
    """Compile/load every numba path once on small inputs; return the seconds it took."""
    t0 = time.perf_counter()
    P, Q, _ = make_pair(200, seed=1)
    bare_full_matrix(P, Q)
    M = matching_matrix_trusted(P, Q, eps)
    for use_filter in (True, False):
        regions = find_regions(M, l, use_filter)
        for method in ("flood", "skywave"):
            refine_regions(M, regions, l, method)
            l_eps_join(P, Q, eps, l, method=method, use_filter=use_filter)
    for A in (np.ones((80, 90), dtype=bool), fed_block(90, 90, 40, 12), band(90, 80, 4, holes=0.3)):
        for method in ("flood", "skywave"):
            join_matrix(A, 20, method=method)
            join_matrix(A, 20, method=method, use_filter=False)
    return time.perf_counter() - t0


def repeats_for(n: int, repeats: int) -> int:
    """Fewer repeats for the big sizes so the full run stays within a few minutes."""
    if n <= 2000:
        return repeats
    if n <= 3000:
        return min(repeats, max(3, repeats * 2 // 3))
    return min(repeats, max(3, repeats // 2))


# --------------------------------------------------------------------------------------------
# Sections
# --------------------------------------------------------------------------------------------
def bench_random_walk(sizes, repeats, eps, l, seed, failures):
    keys = ("bare", "gemm", "matrix", "filter", "flood", "skywave", "e2e_flood", "e2e_skywave")
    results = []
    for n in sizes:
        P, Q, planted = make_pair(n, seed + n)
        reps = repeats_for(n, repeats)
        times = {k: [] for k in keys}
        info = {}
        for rep in range(reps):
            gc.collect()
            # Interleave the measured steps and rotate their order from repeat to repeat.
            steps = ["bare", "gemm", "staged", "e2e_flood", "e2e_skywave"]
            steps = steps[rep % len(steps):] + steps[: rep % len(steps)]
            for step in steps:
                if step == "bare":
                    t, D = timed(bare_full_matrix, P, Q)
                    times["bare"].append(t)
                    del D
                elif step == "gemm":
                    t, G = timed(bare_gemm, P, Q)
                    times["gemm"].append(t)
                    del G
                elif step == "staged":
                    t, M = timed(matching_matrix_trusted, P, Q, eps)
                    times["matrix"].append(t)
                    t, regions = timed(find_regions, M, l, True)
                    times["filter"].append(t)
                    t, flood_rows = timed(refine_regions, M, regions, l, "flood")
                    times["flood"].append(t)
                    t, sky_rows = timed(refine_regions, M, regions, l, "skywave")
                    times["skywave"].append(t)
                    if rep == 0:
                        info["nodes"] = int(np.count_nonzero(M))
                        info["region_nodes"], info["region_cells"] = nodes_in_regions(M, regions)
                        info["regions"] = int(regions.shape[0])
                        info["flood_rows"] = rows_of(flood_rows)
                        info["sky_rows"] = rows_of(sky_rows)
                    del M
                else:
                    method = step.split("_", 1)[1]
                    t, conns = timed(l_eps_join, P, Q, eps, l, method=method)
                    times[step].append(t)
                    if rep == 0:
                        info[step] = as_rows(conns)
        med = {k: float(np.median(v)) for k, v in times.items()}
        flood_rows = info["flood_rows"]
        same = (
            flood_rows == info["sky_rows"] == info["e2e_flood"] == info["e2e_skywave"]
        )
        if not same:
            failures.append(f"random walk n={n}: flood / skywave / l_eps_join outputs differ")
        hit, worst = recovery(planted, flood_rows)
        total_flood = med["matrix"] + med["filter"] + med["flood"]
        total_sky = med["matrix"] + med["filter"] + med["skywave"]
        results.append({
            "n": n, "repeats": reps, "median_s": med, "all_s": times,
            "total_flood_s": total_flood, "total_skywave_s": total_sky,
            "ratio_flood": total_flood / med["bare"], "ratio_skywave": total_sky / med["bare"],
            "ratio_e2e_flood": med["e2e_flood"] / med["bare"],
            "ratio_e2e_skywave": med["e2e_skywave"] / med["bare"],
            "ratio_e2e_flood_gemm": med["e2e_flood"] / med["gemm"],
            "ratio_e2e_flood_min": min(times["e2e_flood"]) / min(times["bare"]),
            "nodes": info["nodes"], "density": info["nodes"] / (n * n),
            "region_nodes": info["region_nodes"], "region_cells": info["region_cells"],
            "regions": info["regions"], "connections": len(flood_rows),
            "planted": [list(p) for p in planted], "planted_recovered": hit,
            "planted_worst_coverage": worst, "identical": same,
        })
        r = results[-1]
        print(
            f"  n={n:5d}  reps={reps:2d}  bare {ms(med['bare'])}  join(flood) {ms(total_flood)}"
            f"  ratio {r['ratio_flood']:.2f}x  recovered {hit}/{len(planted)}"
            f"  identical: {'yes' if same else 'NO'}",
            flush=True,
        )
    return results


def bench_naive(sizes, eps, l, seed, failures):
    results = []
    for n in sizes:
        P, Q, planted = make_pair(n, seed + 7 * n, frames_per_plant=n)
        t_mm, M_naive = timed(naive_matching_matrix, P, Q, eps)
        t_jm, expected = timed(naive_join_matrix, M_naive, l)
        M_fast = wtsj_core.matching_matrix(P, Q, eps)
        same_matrix = bool(np.array_equal(M_naive, M_fast.astype(bool)))
        row = {"n": n, "naive_s": t_mm + t_jm, "naive_matrix_s": t_mm, "naive_join_s": t_jm,
               "nodes": int(M_naive.sum()), "matrix_identical": same_matrix,
               "connections": len(expected), "planted": [list(p) for p in planted]}
        same_all = same_matrix
        for method in ("flood", "skywave"):
            t, got = timed(l_eps_join, P, Q, eps, l, method=method)
            row[f"{method}_s"] = t
            row[f"{method}_identical"] = as_rows(got) == expected
            same_all &= row[f"{method}_identical"]
        row["identical"] = same_all
        row["planted_recovered"] = recovery(planted, expected)[0]
        if not same_all:
            failures.append(f"naive reference n={n}: outputs differ (matrix {same_matrix}, "
                            f"flood {row['flood_identical']}, skywave {row['skywave_identical']})")
        results.append(row)
        print(f"  n={n:5d}  naive {ms(row['naive_s'])}  flood {ms(row['flood_s'])}  skywave "
              f"{ms(row['skywave_s'])}  identical: {'yes' if same_all else 'no'}", flush=True)
    return results


def bench_adversarial(size, repeats, l, seed, failures):
    results = []
    for name, build in adversarial_cases(size, seed):
        t_build, A = timed(build)
        M = np.ascontiguousarray(A, dtype=np.uint8)
        times = {"filter": [], "flood": [], "skywave": []}
        outputs = {}
        for rep in range(repeats):
            gc.collect()
            t, regions = timed(find_regions, M, l, True)
            times["filter"].append(t)
            for method in (("flood", "skywave") if rep % 2 == 0 else ("skywave", "flood")):
                t, conns = timed(join_matrix, A, l, method=method)
                times[method].append(t)
                if rep == 0:
                    outputs[method] = as_rows(conns)
        med = {k: float(np.median(v)) for k, v in times.items()}
        same = outputs["flood"] == outputs["skywave"]
        if not same:
            failures.append(f"adversarial {name}: flood and skywave differ")
        region_nodes, _ = nodes_in_regions(M, regions)
        results.append({
            "name": name, "median_s": med, "all_s": times, "build_s": t_build,
            "nodes": int(np.count_nonzero(M)), "regions": int(regions.shape[0]),
            "region_nodes": region_nodes, "connections": len(outputs["flood"]), "identical": same,
        })
        print(f"  {name:34s} flood {ms(med['flood'])}  skywave {ms(med['skywave'])}"
              f"  identical: {'yes' if same else 'NO'}", flush=True)
    return results


# --------------------------------------------------------------------------------------------
# Printing
# --------------------------------------------------------------------------------------------
def ms(seconds: float) -> str:
    return f"{seconds * 1e3:9.2f} ms"


def fmt_ms(seconds: float) -> str:
    return f"{seconds * 1e3:.2f}"




def print_header(args, machine, calib, warm_s):
    print("=" * 100)
    print("WTSJ l-eps-join benchmark")
    print("=" * 100)
    print_machine(machine)
    print(f"params  : eps {args.eps}, l {args.l}, d {DIM}, sizes {args.sizes} (m = n), "
          f"repeats {args.repeats} (<= {repeats_for(3000, args.repeats)} for 3000, "
          f"<= {repeats_for(5000, args.repeats)} above), seed {args.seed}")
    print(f"          naive sizes {args.naive_sizes}; adversarial {args.adv_size} x {args.adv_size}, "
          f"repeats {args.adv_repeats}")
    print(f"inputs  : OU random walk sigma {WALK_SIGMA}, tau {WALK_TAU:g}, moving average "
          f"{WALK_SMOOTH}, clipped to [0, 1]; one planted segment per {FRAMES_PER_PLANT} frames,")
    print(f"          P length {PLANT_MIN}-{PLANT_MAX}, time scale {PLANT_SCALE[0]}-{PLANT_SCALE[1]}, "
          f"jitter {PLANT_NOISE}/feature + {PLANT_TIME_JITTER} frame")
    print("          calibration: mean distance at lag "
          + ", ".join(f"{k.split('_')[1]}: {v:.3f}" for k, v in calib.items() if k.startswith("lag"))
          + f"; random P/Q frame pairs: mean {calib['random_pair_mean']:.3f}, "
          f"min {calib['random_pair_min']:.3f}")
    print(f"warm-up : every numba path once, {warm_s:.2f} s")
    print("timing  : time.perf_counter, median over repeats, steps interleaved (order rotated)")
    print()


def print_random_walk(results):
    print("-" * 100)
    print("1. Random walks with planted warped segments: median ms per join")
    print("   bare = BLAS full float64 distance matrix (the floor); total = matrix + filter + refine;")
    print("   gemm = P @ Q.T alone (float64 BLAS, no norms/sqrt); e2e = l_eps_join(P, Q, eps, l, method)")
    print("   end to end; ratio = time / bare (the measure of the target); e2e/gemm = end to end / gemm alone;")
    print("   min e2e/bare = fastest l_eps_join(flood) / fastest bare (less sensitive to a busy machine)")
    print("-" * 100)
    rows = []
    for r in results:
        m = r["median_s"]
        rows.append([
            r["n"], r["repeats"], fmt_ms(m["bare"]), fmt_ms(m["gemm"]), fmt_ms(m["matrix"]),
            fmt_ms(m["filter"]),
            fmt_ms(m["flood"]), fmt_ms(m["skywave"]), fmt_ms(r["total_flood_s"]),
            fmt_ms(r["total_skywave_s"]), fmt_ms(m["e2e_flood"]), fmt_ms(m["e2e_skywave"]),
            f"{r['ratio_flood']:.2f}", f"{r['ratio_skywave']:.2f}",
            f"{r['ratio_e2e_flood']:.2f}", f"{r['ratio_e2e_skywave']:.2f}",
            f"{r['ratio_e2e_flood_gemm']:.2f}", f"{r['ratio_e2e_flood_min']:.2f}",
        ])
    print(table(["n", "reps", "bare", "gemm", "matrix", "filter", "flood", "skywave", "total(fl)",
                 "total(sw)", "e2e(fl)", "e2e(sw)", "ratio fl", "ratio sw", "e2e/bare fl",
                 "e2e/bare sw", "e2e/gemm fl", "min e2e/bare fl"], rows))
    print()
    rows = []
    for r in results:
        rows.append([
            r["n"], r["nodes"], f"{r['density'] * 100:.3f}%", r["regions"], r["region_nodes"],
            r["region_cells"], r["connections"],
            f"{r['planted_recovered']}/{len(r['planted'])}", f"{r['planted_worst_coverage'] * 100:.0f}%",
            "yes" if r["identical"] else "NO",
        ])
    print(table(["n", "nodes in M", "density", "regions", "nodes in regions", "region cells",
                 "connections", "planted found", "min coverage", "identical"], rows))
    print("   identical = flood, skywave and both l_eps_join calls give the same connections;")
    print("   coverage = share of a planted pair's P and Q intervals covered by the best found connection")
    print()
    for r in results:
        if r["n"] == TARGET_SIZE:
            ok = max(r["ratio_e2e_flood"], r["ratio_flood"]) <= TARGET_RATIO
            print(f"   target at {TARGET_SIZE} x {TARGET_SIZE}: join <= {TARGET_RATIO:g}x bare -> "
                  f"flood {r['ratio_flood']:.2f}x staged / {r['ratio_e2e_flood']:.2f}x e2e, "
                  f"skywave {r['ratio_skywave']:.2f}x / {r['ratio_e2e_skywave']:.2f}x: "
                  f"{'met' if ok else 'NOT met'} (flood)")
    share = []
    for r in results:
        m = r["median_s"]
        total = r["total_flood_s"]
        share.append(f"{r['n']}: matrix {m['matrix'] / total:.0%}, filter {m['filter'] / total:.0%}, "
                     f"refine {m['flood'] / total:.0%}")
    print("   share of join(flood) time: " + "; ".join(share))
    slower = [str(r["n"]) for r in results if r["median_s"]["flood"] > r["median_s"]["skywave"]]
    print(f"   sizes where flood refinement is slower than skywave: {', '.join(slower) or 'none'}")
    print()


def print_naive(results):
    print("-" * 100)
    print("2. Brute-force reference (tests/naive.py: naive_matching_matrix + naive_join_matrix), timed once")
    print("-" * 100)
    rows = []
    for r in results:
        rows.append([
            r["n"], r["nodes"], r["connections"], f"{r['planted_recovered']}/{len(r['planted'])}",
            fmt_ms(r["naive_s"]), fmt_ms(r["flood_s"]), fmt_ms(r["skywave_s"]),
            f"{r['naive_s'] / r['flood_s']:.0f}x", "yes" if r["identical"] else "no",
        ])
    print(table(["n", "nodes", "connections", "planted found", "naive ms", "flood ms", "skywave ms",
                 "naive/flood", "identical"], rows))
    print("   identical = same matching matrix and same connections from naive, flood and skywave")
    print()


def print_adversarial(results, size, l):
    print("-" * 100)
    print(f"3. Adversarial {size} x {size} matrices through join_matrix(M, l={l}) (filter on), median ms")
    print("-" * 100)
    rows = []
    for r in results:
        m = r["median_s"]
        rows.append([
            r["name"], r["nodes"], r["regions"], r["region_nodes"], r["connections"],
            fmt_ms(m["filter"]), fmt_ms(m["flood"]), fmt_ms(m["skywave"]),
            f"{m['skywave'] / m['flood']:.2f}", "yes" if r["identical"] else "NO",
        ])
    print(table(["matrix", "nodes", "regions", "nodes in regions", "connections", "filter",
                 "flood", "skywave", "sw/fl", "identical"], rows))
    print("   filter = find_regions alone; flood / skywave = the whole join_matrix call")
    print()


# --------------------------------------------------------------------------------------------
def parse_args(argv=None):
    ap = argparse.ArgumentParser(
        description="Benchmark of the exact l-eps-join. Prints figures; exits non-zero "
                    "only if outputs that must be identical differ.")
    ap.add_argument("--quick", action="store_true",
                    help="fast smoke run (a few seconds): small sizes, 2 repeats, small adversarial")
    ap.add_argument("--repeats", type=int, default=None,
                    help="repeats per size (median reported); fewer for sizes > 2000 (default 11)")
    ap.add_argument("--sizes", type=int, nargs="+", default=None,
                    help=f"random-walk sizes m = n (default {' '.join(map(str, DEFAULT_SIZES))})")
    ap.add_argument("--naive-sizes", type=int, nargs="*", default=None,
                    help="sizes for the brute-force check (default 120 200; none to skip)")
    ap.add_argument("--adv-size", type=int, default=None,
                    help="side of the adversarial matrices (default 2000; 0 to skip)")
    ap.add_argument("--adv-repeats", type=int, default=None, help="repeats per adversarial matrix (default 5)")
    ap.add_argument("--eps", type=float, default=0.25, help="matching threshold (default 0.25)")
    ap.add_argument("--l", type=int, default=60, help="minimum score (default 60)")
    ap.add_argument("--seed", type=int, default=2009, help="random seed (default 2009)")
    ap.add_argument("--json", metavar="PATH", help="also write all figures to this JSON file")
    args = ap.parse_args(argv)
    quick = args.quick
    if args.sizes is None:
        args.sizes = [500, 1000] if quick else list(DEFAULT_SIZES)
    if args.repeats is None:
        args.repeats = 2 if quick else 11
    if args.naive_sizes is None:
        args.naive_sizes = [120] if quick else list(DEFAULT_NAIVE_SIZES)
    if args.adv_size is None:
        args.adv_size = 400 if quick else 2000
    if args.adv_repeats is None:
        args.adv_repeats = 1 if quick else 5
    if args.repeats < 1 or args.adv_repeats < 1:
        ap.error("repeats must be >= 1")
    if any(n < 1 for n in args.sizes + args.naive_sizes) or args.adv_size < 0:
        ap.error("sizes must be positive")
    return args


def main(argv=None) -> int:
    args = parse_args(argv)
    t_start = time.perf_counter()
    machine = machine_info()
    warm_s = warm_up(args.eps, args.l)
    calib = calibration(args.seed)
    print_header(args, machine, calib, warm_s)
    failures: list[str] = []
    report = {"machine": machine, "params": {k: v for k, v in vars(args).items() if k != "json"},
              "calibration": calib, "warmup_s": warm_s}

    print("running random walks ...", flush=True)
    report["random_walk"] = bench_random_walk(args.sizes, args.repeats, args.eps, args.l,
                                              args.seed, failures)
    if args.naive_sizes:
        print("running naive reference ...", flush=True)
        report["naive"] = bench_naive(args.naive_sizes, args.eps, args.l, args.seed, failures)
    if args.adv_size:
        print("running adversarial matrices ...", flush=True)
        report["adversarial"] = bench_adversarial(args.adv_size, args.adv_repeats, args.l,
                                                  args.seed, failures)
    print()
    print_random_walk(report["random_walk"])
    if args.naive_sizes:
        print_naive(report["naive"])
    if args.adv_size:
        print_adversarial(report["adversarial"], args.adv_size, args.l)

    wall = time.perf_counter() - t_start
    report["wall_s"] = wall
    report["failures"] = failures
    print("=" * 100)
    if failures:
        print("CORRECTNESS FAILURES:")
        for f in failures:
            print(f"  - {f}")
    else:
        print("correctness: all outputs that must be identical are identical")
    load = list(os.getloadavg()) if hasattr(os, "getloadavg") else None
    report["loadavg_end"] = load
    print(f"wall time: {wall:.1f} s" + (f"; load average at end: {load[0]:.2f} / {load[1]:.2f} / "
                                       f"{load[2]:.2f}" if load else ""))
    if args.json:
        Path(args.json).write_text(json.dumps(report, indent=1, default=float))
        print(f"figures written to {args.json}")
    return 1 if failures else 0


if __name__ == "__main__":
    sys.exit(main())
