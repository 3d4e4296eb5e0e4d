"""Per-stage metrics of a run: wall seconds, rows in and out, and shuffle bytes.

Spark runs a stage's work when an action needs it; each step of :mod:`jobs.pipeline.run` ends in
such an action (a count or an append), so the wall time between step boundaries is the stage's
time. Shuffle bytes are the executors' totals from the driver's status store (available with the
UI off), taken before and after.
"""
from __future__ import annotations

import time
from contextlib import contextmanager
from dataclasses import dataclass


@dataclass
class StageMetrics:
    """Time, rows and shuffle bytes of one stage of a run."""

    stage: str
    seconds: float = 0.0
    rows_in: int = 0
    rows_out: int = 0
    shuffle_read: int = 0
    shuffle_write: int = 0

    def brief(self) -> str:
        """``"name 1.2 s"``."""
        return f"{self.stage} {self.seconds:.1f} s"

    def row(self) -> tuple:
        """The stage as a ``runs.stages`` struct."""
        return (self.stage, float(self.seconds), int(self.rows_in), int(self.rows_out), int(self.shuffle_read),
                int(self.shuffle_write))


def shuffle_totals(spark) -> tuple[int, int]:
    """Shuffle bytes read and written by all executors so far.

    Parameters
    ----------
    spark : pyspark.sql.SparkSession

    Returns
    -------
    tuple of int
        ``(read, write)``; ``(0, 0)`` when the status store cannot be reached (the counts are
        a report, never a reason to fail a run).
    """
    try:
        executors = spark.sparkContext._jsc.sc().statusStore().executorList(True)
        read = write = 0
        for k in range(executors.size()):
            e = executors.apply(k)
            read += int(e.totalShuffleRead())
            write += int(e.totalShuffleWrite())
        return read, write
    except Exception:  # noqa: BLE001  (py4j or API drift)
        return 0, 0


@contextmanager
def measured(spark, stages: list, name: str):
    """Time a stage and record its shuffle bytes; the caller fills in ``rows_in`` / ``rows_out``.

    Parameters
    ----------
    spark : pyspark.sql.SparkSession
    stages : list
        Receives the :class:`StageMetrics` (also when the stage fails).
    name : str
        The stage's name.

    Yields
    ------
    StageMetrics
    """
    metrics = StageMetrics(name)
    read0, write0 = shuffle_totals(spark)
    start = time.perf_counter()
    try:
        yield metrics
    finally:
        metrics.seconds = time.perf_counter() - start
        read1, write1 = shuffle_totals(spark)
        metrics.shuffle_read, metrics.shuffle_write = read1 - read0, write1 - write0
        stages.append(metrics)
