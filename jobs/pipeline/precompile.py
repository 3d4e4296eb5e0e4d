"""Compile the job's numba kernels into their on-disk caches once, at setup, on the bundled sample.

numba compiles a kernel on its first call in a process and, with ``cache=True``, keeps the
machine code beside the source (``__pycache__``) for every later process. Without this step the
first job on a fresh clone spends about 20 s compiling, in the driver and in every Python worker
at once. Setup runs it, as pip compiles ``.pyc`` files: it calls the job's core on the sample
library with the argument types the job passes (frames stored as float32, checked into float64).

Usage::

    python -m jobs.pipeline.precompile [LIBRARY]
"""
from __future__ import annotations

import itertools
import sys
import time
from pathlib import Path

import numpy as np

SAMPLE = Path(__file__).resolve().parents[2] / "data" / "sample"


def compile_kernels(library: Path = SAMPLE, eps: float = 0.25, l: int = 60, delta: float = 0.1) -> int:
    """Run every compiled kernel of the job once on ``library``; return the pairs joined.

    Parameters
    ----------
    library : Path
        A small mocap library (the bundled sample).
    eps, l, delta : float, int, float
        Join parameters (the defaults of ``conf/default.toml``).

    Returns
    -------
    int
        Pairs of the library that passed the pre-test and were joined.
    """
    from jobs.pipeline.grid_join import cell_name, occupancy_bits, side_pairs
    from wtsj_core import join_trusted, pair_transitions, score_and_time_scale, summarize
    from wtsj_core.blockwise import BlockBank
    from wtsj_core.grid import cell_keys, cell_side, fit_projection
    from wtsj_core.mocap import iter_library, load_features
    from wtsj_core.validation import check_sequence

    _read_tiny_bvh()
    frames = [check_sequence(load_features(path).astype(np.float32), str(path)) for _, path in iter_library(library)]
    summaries = [summarize(P, delta) for P in frames]
    refs = np.concatenate([s.refs for s in summaries])
    projection = fit_projection(refs, 2)
    cells = [sorted({cell_name(k) for k in cell_keys(s.refs, projection, cell_side(eps, delta))}) for s in summaries]
    own, near = occupancy_bits(cells)
    everyone = np.arange(len(frames), dtype=np.int64)
    pairs = np.concatenate(list(side_pairs(own, near, everyone, everyone)) or [np.empty((0, 2), np.int64)])
    pairs = np.concatenate([pairs, np.array(list(itertools.product(everyone, everyone)), dtype=np.int64)])
    joined = 0
    bank = BlockBank(summaries)
    for (a, b), blocks in zip(pairs, bank.candidates(pairs[:, 0], pairs[:, 1], eps, l)):
        for method in ("flood", "skywave"):
            rows, _ = join_trusted(frames[a], frames[b], summaries[a], summaries[b], eps, l, method=method,
                                   blocks=blocks)
            rows, _ = join_trusted(frames[a], frames[b], summaries[a], summaries[b], eps, l, method=method)
        if len(rows):
            pair_transitions(frames[a], frames[b], rows, eps)
            score_and_time_scale(rows[:, 0], rows[:, 1], rows[:, 2], rows[:, 3])
        joined += blocks is not None
    # Two equally long connections of one family take the best-path kernels, which the sample's
    # pairs may not reach.
    pair_transitions(frames[0], frames[0], np.array([[0, 9, 0, 9], [1, 10, 1, 10]]), eps)
    return joined


_TINY_BVH = """HIERARCHY
ROOT Hips
{
  OFFSET 0 0 0
  CHANNELS 6 Xposition Yposition Zposition Zrotation Yrotation Xrotation
  End Site
  {
    OFFSET 0 1 0
  }
}
MOTION
Frames: 1
Frame Time: 0.0333333
0 0 0 10 20 30
"""


def _read_tiny_bvh() -> None:
    # The sample library is AMC; BVH forward kinematics has a kernel of its own.
    import tempfile

    from wtsj_core.mocap import read_bvh

    with tempfile.TemporaryDirectory(prefix="wtsj-precompile-") as folder:
        path = Path(folder) / "tiny.bvh"
        path.write_text(_TINY_BVH)
        read_bvh(path)


def main(argv=None) -> int:
    """Compile the kernels on the given library (default: the bundled sample); print the time."""
    args = sys.argv[1:] if argv is None else argv
    start = time.perf_counter()
    joined = compile_kernels(Path(args[0]) if args else SAMPLE)
    print(f"compiled the kernels on the sample ({joined} pairs joined) in {time.perf_counter() - start:.1f} s")
    return 0


if __name__ == "__main__":
    raise SystemExit(main())
