"""Ingest benchmark: parse ASF/AMC + forward kinematics + 30 features for a whole library.

Usage::

    .venv/bin/python benchmarks/bench_ingest.py [LIBRARY_ROOT] [--repeat N]

LIBRARY_ROOT defaults to the shared CMU data (../shared/data/cmu beside the repository).
Prints the time of each stage and the total; the target is at most 10 s for the shared library
(24 trials) on a 2-core machine. The first run reads the files cold(er); the best run is reported
too.
"""
from __future__ import annotations

import argparse
import time
from pathlib import Path

from wtsj_core.mocap import (CMU_FRAME_RATE, Motion, find_skeleton, geometric_features,
                             iter_library, load_features, read_asf)
from wtsj_core.mocap.amc import read_amc_channels
from wtsj_core.mocap.kinematics import forward_kinematics, rest_positions

DEFAULT_ROOT = Path(__file__).resolve().parents[1].parent / "shared" / "data" / "cmu"


def ingest_once(root: Path) -> dict[str, float]:
    """Run the three stages over every AMC file of the library; return seconds per stage."""
    seconds = {"parse": 0.0, "kinematics": 0.0, "features": 0.0}
    frames = sequences = 0
    for _, path in iter_library(root):
        start = time.perf_counter()
        skeleton = read_asf(find_skeleton(path))
        channels = read_amc_channels(path, skeleton)
        parsed = time.perf_counter()
        positions = forward_kinematics(skeleton, channels.values, channels.angle_unit)
        solved = time.perf_counter()
        motion = Motion(positions=positions, joint_names=skeleton.joint_names,
                        parents=skeleton.parents, frame_rate=CMU_FRAME_RATE,
                        rest_positions=rest_positions(skeleton))
        features = geometric_features(motion)
        done = time.perf_counter()
        seconds["parse"] += parsed - start
        seconds["kinematics"] += solved - parsed
        seconds["features"] += done - solved
        frames += features.shape[0]
        sequences += 1
    seconds["frames"], seconds["sequences"] = frames, sequences
    return seconds


def end_to_end(root: Path) -> tuple[float, int]:
    """Wall time of ``load_features`` over the library, as the ingest stage calls it."""
    start = time.perf_counter()
    frames = sum(load_features(path).shape[0] for _, path in iter_library(root))
    return time.perf_counter() - start, frames


def main() -> None:
    parser = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    parser.add_argument("root", nargs="?", type=Path, default=DEFAULT_ROOT)
    parser.add_argument("--repeat", type=int, default=3)
    args = parser.parse_args()

    runs = [end_to_end(args.root) for _ in range(args.repeat)]
    frames = runs[0][1]
    stages = ingest_once(args.root)
    print(f"library: {args.root}  ({stages['sequences']} sequences, {frames:,} frames)")
    print(f"stages (one run): parse {stages['parse']:.2f} s, "
          f"kinematics {stages['kinematics']:.2f} s, features {stages['features']:.2f} s")
    times = ", ".join(f"{seconds:.2f}" for seconds, _ in runs)
    best = min(seconds for seconds, _ in runs)
    print(f"load_features over the library: first {runs[0][0]:.2f} s, best {best:.2f} s "
          f"(runs: {times}); {frames / best:,.0f} frames/s; target <= 10 s")


if __name__ == "__main__":
    main()
