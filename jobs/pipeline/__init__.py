"""The Spark pipeline: one module per stage, each taking and returning DataFrames.

``ingest`` -> ``summarize`` -> ``grid_join`` (candidate sequence pairs) -> ``join_pairs`` (the
block-level pre-test and the join of each pair), with the Delta tables (``tables``, ``schemas``),
the run log (``runs``), per-stage measurements (``metrics``) and the driver that runs the stages
in order (``run``).
"""
