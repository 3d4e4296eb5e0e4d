"""The measurements behind the figures: joins of random real pairs over eps, l and delta.

Every variant of a join (pair-wise or block-wise matrix, with or without the filter, Flooding or
Skywave) must return the default's rows exactly; a difference is counted in
``context.cache["mismatches"]`` and makes the scripts exit 1.
"""
from __future__ import annotations

import time

import numpy as np

from benchmarks.paper.context import DELTA, DELTA_VALUES, EPS, EPS_VALUES, L, L_VALUES, Context
from wtsj_core import join_sequences

VARIANTS = {
    "block-wise, filter, flood": {"blockwise": True, "use_filter": True, "method": "flood"},
    "pair-wise, filter, flood": {"blockwise": False, "use_filter": True, "method": "flood"},
    "block-wise, no filter, flood": {"blockwise": True, "use_filter": False, "method": "flood"},
    "block-wise, filter, skywave": {"blockwise": True, "use_filter": True, "method": "skywave"},
}
DEFAULT_VARIANT = "block-wise, filter, flood"


def sweep_points() -> list[tuple[str, float, float, int]]:
    """``(axis, value, eps, l)`` of the eps sweep (l = 60) and the l sweep (eps = 0.25)."""
    return [("eps", e, e, L) for e in EPS_VALUES] + [("l", v, EPS, v) for v in L_VALUES]


def _join(context: Context, a: str, b: str, eps: float, l: int, variant: dict, delta: float = DELTA):
    P, Q = context.library.features[a], context.library.features[b]
    options = {"method": variant["method"], "use_filter": variant["use_filter"]}
    if variant["blockwise"]:
        summaries = context.summaries(delta)
        options["summaries"] = (summaries[a], summaries[b])
    started = time.perf_counter()
    rows, stats = join_sequences(P, Q, eps, l, **options)
    return rows, stats, time.perf_counter() - started


def _warm_up(context: Context) -> None:
    a, b = context.pairs[0]
    for variant in VARIANTS.values():
        _join(context, a, b, EPS, L, variant)  # compiles the numba kernels before anything is timed


def connectivity(context: Context) -> list[dict]:
    """How many random pairs are connectable at every sweep point (block-wise Flooding, exact).

    Returns
    -------
    list of dict
        ``axis, value, eps, l, pairs, connectable, probability, per_query`` (the expected number
        of connectable sequences of one query in this library), ``seconds``.
    """
    if "connectivity" in context.cache:
        return context.cache["connectivity"]
    _warm_up(context)
    results = []
    for axis, value, eps, l in sweep_points():
        started = time.perf_counter()
        found = [(a, b) for a, b in context.pairs if len(_join(context, a, b, eps, l, VARIANTS[DEFAULT_VARIANT])[0])]
        connectable = len(found)
        if (eps, l) == (EPS, L):
            context.cache["connectable_pairs"] = found
        probability = connectable / len(context.pairs)
        results.append({"axis": axis, "value": value, "eps": eps, "l": l, "pairs": len(context.pairs),
                        "connectable": connectable, "probability": probability,
                        "per_query": probability * (len(context.library.ids) - 1),
                        "seconds": time.perf_counter() - started})
    context.cache["connectivity"] = results
    return results


def costs(context: Context) -> list[dict]:
    """Mean time per join of every variant at every sweep point, on the cost pairs.

    Returns
    -------
    list of dict
        ``axis, value, eps, l, variant, pairs, matrix_ms, filter_ms, refine_ms``, ``join_ms``
        (their sum: the paper's join cost), ``total_ms`` (the whole call, argument and summary
        checks included), all means per join, ``median_total_ms``, ``distance_fraction``.
    """
    if "costs" in context.cache:
        return context.cache["costs"]
    _warm_up(context)
    results = []
    for axis, value, eps, l in sweep_points():
        # Variants interleaved pair by pair, so a slow moment of the machine hits them all alike.
        stages = {name: [] for name in VARIANTS}
        totals = {name: [] for name in VARIANTS}
        fractions = {name: [] for name in VARIANTS}
        for a, b in context.cost_pairs:
            reference = None
            for name, variant in VARIANTS.items():
                rows, stats, seconds = _join(context, a, b, eps, l, variant)
                if reference is None:
                    reference = rows
                elif not np.array_equal(rows, reference):
                    context.cache["mismatches"] = context.cache.get("mismatches", 0) + 1
                    print(f"MISMATCH: {name} differs from {DEFAULT_VARIANT} on {a} x {b}, eps {eps}, l {l}")
                stages[name].append([stats.seconds["matrix"], stats.seconds["filter"], stats.seconds["refine"]])
                totals[name].append(seconds)
                fractions[name].append(stats.distance_fraction)
        for name in VARIANTS:
            mean = 1000 * np.mean(stages[name], axis=0)
            results.append({"axis": axis, "value": value, "eps": eps, "l": l, "variant": name,
                            "pairs": len(context.cost_pairs), "matrix_ms": mean[0], "filter_ms": mean[1],
                            "refine_ms": mean[2], "join_ms": float(mean.sum()),
                            "total_ms": 1000 * np.mean(totals[name]),
                            "median_total_ms": 1000 * np.median(totals[name]),
                            "distance_fraction": float(np.mean(fractions[name]))})
    context.cache["costs"] = results
    return results


def delta_costs(context: Context) -> list[dict]:
    """Block-wise joins at the default eps and l for every delta, on the cost pairs.

    Returns
    -------
    list of dict
        ``delta, frames_per_block, matrix_ms, total_ms`` (matrix + filter + refine),
        ``distance_fraction, block_pairs_matched, pairs``.
    """
    if "delta" in context.cache:
        return context.cache["delta"]
    _warm_up(context)
    results, reference = [], None
    for delta in DELTA_VALUES:
        summaries = context.summaries(delta)
        frames = sum(len(context.library.features[s]) for s in context.library.ids)
        blocks = sum(len(summaries[s].start) for s in context.library.ids)
        matrix, totals, fractions, matched, answers = [], [], [], [], []
        for a, b in context.cost_pairs:
            rows, stats, _ = _join(context, a, b, EPS, L, VARIANTS[DEFAULT_VARIANT], delta)
            matrix.append(stats.seconds["matrix"])
            totals.append(sum(stats.seconds.values()))
            fractions.append(stats.distance_fraction)
            matched.append(stats.block_pairs_matched)
            answers.append(rows)
        if reference is None:
            reference = answers
        else:
            for (a, b), rows, expected in zip(context.cost_pairs, answers, reference):
                if not np.array_equal(rows, expected):
                    context.cache["mismatches"] = context.cache.get("mismatches", 0) + 1
                    print(f"MISMATCH: delta {delta} differs from delta {DELTA_VALUES[0]} on {a} x {b}")
        results.append({"delta": delta, "frames_per_block": frames / blocks, "matrix_ms": 1000 * np.mean(matrix),
                        "total_ms": 1000 * np.mean(totals), "distance_fraction": float(np.mean(fractions)),
                        "block_pairs_matched": float(np.mean(matched)), "pairs": len(context.cost_pairs)})
    context.cache["delta"] = results
    return results
