"""Fig. 12 and Fig. 15: distances of frames a fixed shift apart, and of random frame pairs.

Paper (1,136 CMU trials): random frame pairs are mostly closer than 2.0, mean 1.12; frames 20
apart (0.17 s) are about 0.3 apart, which is why eps is set in [0.2, 0.3].

Usage::

    .venv/bin/python -m benchmarks.paper.fig12_15_distances --out DIR [--quick]
"""
from __future__ import annotations

import numpy as np
from matplotlib.figure import Figure

from benchmarks.feature_stats import random_pair_distances, shift_distances
from benchmarks.paper.context import Context, script_main
from benchmarks.paper.library import FRAME_RATE

FRAME_PAIRS = 200_000
SHIFTS = np.arange(1, 201)
BINS = np.arange(0.0, 3.01, 0.1)


def run(context: Context) -> list:
    """Measure both distributions, write the two PNGs and CSVs; returns the paths."""
    sequences = [context.library.features[s] for s in context.library.ids]
    pairs = random_pair_distances(sequences, FRAME_PAIRS, context.seed)
    means = shift_distances(sequences, SHIFTS)
    context.cache["fig15"] = {"mean": float(pairs.mean()), "below_2": float(np.mean(pairs < 2.0))}
    context.cache["fig12"] = {"shift_20": float(means[19]), "shift_12": float(means[11])}
    print(f"Fig. 15: {FRAME_PAIRS:,} random frame pairs: mean distance {pairs.mean():.3f}, "
          f"{100 * np.mean(pairs < 2.0):.1f} % below 2.0 (paper: 1.12, most below 2.0)")
    print(f"Fig. 12: frames 20 apart: mean distance {means[19]:.3f} (paper: about 0.3); "
          f"12 apart (0.1 s): {means[11]:.3f}")
    counts, _ = np.histogram(np.clip(pairs, 0, BINS[-1] - 1e-9), BINS)
    written = [context.write_csv("fig15_pair_distances.csv", ["bin_low", "bin_high", "fraction"],
                                 [[f"{lo:.1f}", f"{hi:.1f}", c / len(pairs)] for lo, hi, c in zip(BINS[:-1], BINS[1:], counts)]),
               context.write_csv("fig12_shift_distances.csv", ["shift_frames", "shift_seconds", "mean_distance"],
                                 [[int(s), s / FRAME_RATE, float(m)] for s, m in zip(SHIFTS, means)])]
    fig = Figure(figsize=(4.5, 3.2))
    ax = fig.add_subplot()
    ax.bar(BINS[:-1] + 0.05, counts / len(pairs), width=0.09, color="0.4")
    ax.set_xlabel("distance of two random frames")
    ax.set_ylabel("fraction of pairs")
    ax.set_title(f"Fig. 15: mean {pairs.mean():.2f}, {100 * np.mean(pairs < 2.0):.0f} % < 2.0", fontsize=9)
    written.append(context.save(fig, "fig15_pair_distances.png"))
    fig = Figure(figsize=(4.5, 3.2))
    ax = fig.add_subplot()
    ax.plot(SHIFTS, means, color="k")
    ax.axvline(20, color="0.6", ls=":")
    ax.axhspan(0.2, 0.3, color="0.9")
    ax.set_xlabel("shift (frames at 120 fps)")
    ax.set_ylabel("average distance")
    ax.set_title(f"Fig. 12: shift 20 -> {means[19]:.2f}", fontsize=9)
    written.append(context.save(fig, "fig12_shift_distances.png"))
    return written


def main(argv=None) -> int:
    """Run this experiment alone; see the module docstring."""
    return script_main(run, __doc__.splitlines()[0], argv)


if __name__ == "__main__":
    raise SystemExit(main())
