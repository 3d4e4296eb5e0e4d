"""The Spark pipeline: one module per stage, each taking and returning DataFrames.

``ingest`` -> ``summarize`` -> ``grid_join`` -> ``pair_filter`` -> ``join_pairs``, with the
Delta tables (``tables``, ``schemas``), the run log (``runs``) and the driver that runs the stages
in order (``run``).
"""
