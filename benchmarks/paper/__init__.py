"""The paper's Section VI regenerated on real data: one script per figure, ``python -m benchmarks.paper``."""
