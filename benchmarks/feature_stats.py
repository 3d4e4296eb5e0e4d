"""Feature statistics of a library, as in the paper's Sec. VI-B (Fig. 12 and Fig. 15).

Usage::

    .venv/bin/python benchmarks/feature_stats.py [LIBRARY_ROOT] [--pairs N] [--seed S]

Prints the mean Euclidean distance of random frame pairs (frames drawn uniformly from the whole
library, independently), the fraction below 2.0, and the mean distance of frames ``s`` apart
within a sequence for several shifts ``s``; writes

- ``benchmarks/results/fig12_shift_distance.png``: mean distance vs. frame shift,
- ``benchmarks/results/fig15_pair_distances.png``: histogram of random frame-pair distances.

Paper (1,136 CMU sequences): random pairs mostly < 2.0, mean 1.12; shift 20 -> about 0.3.
"""
from __future__ import annotations

import argparse
from pathlib import Path

import matplotlib

matplotlib.use("Agg")
import matplotlib.pyplot as plt  # noqa: E402
import numpy as np  # noqa: E402

from wtsj_core.mocap import iter_library, load_features  # noqa: E402

REPO = Path(__file__).resolve().parents[1]
DEFAULT_ROOT = REPO.parent / "shared" / "data" / "cmu"
RESULTS = REPO / "benchmarks" / "results"
REPORTED_SHIFTS = (1, 5, 10, 12, 20, 40, 100)
FRAME_RATE = 120.0


def random_pair_distances(sequences: list[np.ndarray], n_pairs: int, seed: int) -> np.ndarray:
    """Distances of ``n_pairs`` pairs of frames drawn uniformly from all frames."""
    frames = np.concatenate(sequences).astype(np.float64)
    rng = np.random.default_rng(seed)
    first, second = rng.integers(0, len(frames), (2, n_pairs))
    return np.linalg.norm(frames[first] - frames[second], axis=1)


def shift_distances(sequences: list[np.ndarray], shifts: np.ndarray) -> np.ndarray:
    """Mean distance of frames ``s`` apart within a sequence, over all such pairs, per shift."""
    means = []
    for shift in shifts:
        total = count = 0.0
        for features in sequences:
            if len(features) > shift:
                step = np.linalg.norm(features[shift:].astype(np.float64) - features[:-shift],
                                      axis=1)
                total, count = total + step.sum(), count + len(step)
        means.append(total / count if count else np.nan)
    return np.array(means)


def main() -> None:
    parser = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    parser.add_argument("root", nargs="?", type=Path, default=DEFAULT_ROOT)
    parser.add_argument("--pairs", type=int, default=200_000)
    parser.add_argument("--seed", type=int, default=0)
    args = parser.parse_args()

    library = [(seq_id, load_features(path)) for seq_id, path in iter_library(args.root)]
    sequences = [features for _, features in library]
    n_frames = sum(len(features) for features in sequences)
    print(f"library: {args.root}  ({len(sequences)} sequences, {n_frames:,} frames)")

    pairs = random_pair_distances(sequences, args.pairs, args.seed)
    print(f"random frame pairs ({args.pairs:,}): mean {pairs.mean():.3f}, median "
          f"{np.median(pairs):.3f}, fraction < 2.0 {np.mean(pairs < 2.0):.4f}, "
          f"max {pairs.max():.3f}   (paper: mean 1.12, most < 2.0)")

    shifts = np.arange(1, 201)
    means = shift_distances(sequences, shifts)
    for shift in REPORTED_SHIFTS:
        print(f"shift {shift:4d} frames ({shift / FRAME_RATE:5.3f} s): mean distance "
              f"{means[shift - 1]:.3f}")
    print("(paper: shift 20 -> about 0.3; eps 0.2-0.3 ~ poses 0.1-0.17 s apart)")

    RESULTS.mkdir(parents=True, exist_ok=True)
    figure, axis = plt.subplots(figsize=(6, 4))
    axis.plot(shifts, means, color="tab:blue")
    axis.axhspan(0.2, 0.3, color="tab:orange", alpha=0.2, label="eps 0.2-0.3")
    axis.axvline(20, color="gray", linestyle=":", label="shift 20 (0.17 s)")
    axis.set(xlabel="shift (frames, 120 Hz)", ylabel="mean distance",
             title="Mean distance of frames with a fixed shift (cf. Fig. 12)")
    axis.legend()
    figure.tight_layout()
    figure.savefig(RESULTS / "fig12_shift_distance.png", dpi=120)

    figure, axis = plt.subplots(figsize=(6, 4))
    axis.hist(pairs, bins=np.arange(0.0, pairs.max() + 0.05, 0.05), color="tab:blue")
    axis.axvline(pairs.mean(), color="tab:red", label=f"mean {pairs.mean():.2f}")
    axis.set(xlabel="distance", ylabel="pairs",
             title="Distances of random frame pairs (cf. Fig. 15)")
    axis.legend()
    figure.tight_layout()
    figure.savefig(RESULTS / "fig15_pair_distances.png", dpi=120)
    print(f"wrote {RESULTS / 'fig12_shift_distance.png'} and "
          f"{RESULTS / 'fig15_pair_distances.png'}")


if __name__ == "__main__":
    main()
