"""Delta tables under the results folder: paths, existence, reads, appends, run bookkeeping."""
from __future__ import annotations

from pathlib import Path

TABLES = ("sequences", "blocks", "connections", "joined", "runs")


def table_path(out: str | Path, name: str) -> str:
    """Return the folder of table ``name`` under the results folder ``out``."""
    if name not in TABLES:
        raise ValueError(f"unknown table {name!r}")
    return str(Path(out) / name)


def is_table(spark, out, name: str) -> bool:
    """True if ``out/name`` holds a Delta table."""
    from delta.tables import DeltaTable

    path = table_path(out, name)
    return Path(path).exists() and DeltaTable.isDeltaTable(spark, path)


def read_table(spark, out, name: str, schema: str):
    """Read ``out/name`` as a DataFrame, or an empty one with ``schema`` if it does not exist yet."""
    if is_table(spark, out, name):
        return spark.read.format("delta").load(table_path(out, name))
    return spark.createDataFrame([], schema)


def append(df, out, name: str) -> None:
    """Append ``df`` to the Delta table ``out/name`` in one transaction (created if missing)."""
    df.write.format("delta").mode("append").save(table_path(out, name))


def delete_where(spark, out, name: str, condition: str) -> None:
    """Delete the rows matching a SQL ``condition`` from ``out/name`` (one Delta transaction)."""
    from delta.tables import DeltaTable

    if is_table(spark, out, name):
        DeltaTable.forPath(spark, table_path(out, name)).delete(condition)
