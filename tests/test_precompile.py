"""Setup's kernel compilation runs the job's core on the bundled sample."""
from __future__ import annotations

from jobs.pipeline.precompile import SAMPLE, compile_kernels


def test_compile_kernels_joins_the_sample_pairs():
    # 3 sample trials: the grid's pairs and all 9 ordered pairs; 02_01 x 02_02 connects in both orders.
    assert SAMPLE.is_dir()
    assert compile_kernels() >= 2
