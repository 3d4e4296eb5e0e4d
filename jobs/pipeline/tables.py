"""Delta tables under the results folder: paths, existence, reads, appends, run bookkeeping."""
from __future__ import annotations

from pathlib import Path

from jobs.runtime.storage import delta_location, is_object_store, table_location

from .local_rows import local_frame

TABLES = ("sequences", "blocks", "connections", "joined", "runs")
# Table properties set when an append creates the table. The connections keep file statistics
# only of the columns readers skip files by (the parameter set and the run): every file of a run
# spans nearly the whole id range, and statistics of the other columns cost a third of the write.
CREATE_PROPERTIES = {"connections": {"delta.dataSkippingStatsColumns": "eps,l,delta,run_id"}}


def stats_columns(name: str) -> list[str] | None:
    """The columns whose file statistics table ``name`` keeps, from its :data:`CREATE_PROPERTIES`.

    Returns
    -------
    list of str or None
        None when the table keeps Delta's default statistics.
    """
    listed = CREATE_PROPERTIES.get(name, {}).get("delta.dataSkippingStatsColumns")
    return None if listed is None else listed.split(",")


def table_path(out: str | Path, name: str) -> str:
    """Return the folder of table ``name`` under the results folder ``out``."""
    if name not in TABLES:
        raise ValueError(f"unknown table {name!r}")
    return table_location(out, name)


def is_table(spark, out, name: str) -> bool:
    """True if ``out/name`` holds a Delta table."""
    from delta.tables import DeltaTable

    path = table_path(out, name)
    if not is_object_store(out) and not Path(path).exists():
        return False
    return DeltaTable.isDeltaTable(spark, path)


def spark_table(spark, out, name: str, schema: str):
    """Read ``out/name`` as a Spark DataFrame, or an empty one with ``schema`` if it does not exist yet."""
    if is_table(spark, out, name):
        return spark.read.format("delta").load(table_path(out, name))
    return local_frame(spark, [], schema)


def read_metadata(out, name: str, columns: list[str], filters=None):
    """Read a few columns of a table on the driver through delta-rs (no Spark job), as pandas.

    For the job's bookkeeping reads (run log, sequence versions, joined marks): a Spark read of a
    Delta table costs about a second, delta-rs a few milliseconds.

    Parameters
    ----------
    out : str or Path
        Results folder.
    name : str
        Table name.
    columns : list of str
        Columns to read.
    filters : list, optional
        Row filter in disjunctive normal form (see :func:`jobs.results.read_arrow`).

    Returns
    -------
    pandas.DataFrame
        Empty (with ``columns``) if the table does not exist yet.
    """
    import pandas as pd

    from jobs.results import has_table, read_table

    if not has_table(out, name):
        return pd.DataFrame({c: pd.Series(dtype=object) for c in columns})
    return read_table(out, name, columns=columns, filters=filters)


def append(df, out, name: str) -> int:
    """Append ``df`` to the Delta table ``out/name`` in one transaction (created if missing, with
    its :data:`CREATE_PROPERTIES`).

    Returns
    -------
    int
        Rows written: the commit's ``numOutputRows`` (-1 if the commit does not say), or 0 when
        nothing was committed (Delta records no commit for an empty append). The run holds the
        folder's lease, so a new latest commit is its own.
    """
    path = table_path(out, name)
    before = _latest_version(out, name)
    writer = df.write.format("delta").mode("append")
    for key, value in CREATE_PROPERTIES.get(name, {}).items():
        writer = writer.option(key, value)  # Delta applies them only when the append creates the table
    writer.save(path)
    if before == -1:
        return -1
    try:
        table = _delta_rs_table(out, name)
        if table is None or (before is not None and table.version() == before):
            return 0
        metrics = next(iter(table.history(1))).get("operationMetrics") or {}
        return int(metrics.get("numOutputRows", -1))
    except Exception:  # noqa: BLE001  (a report only)
        return -1


def append_rows(rows, out, name: str) -> int:
    """Append rows the driver holds to ``out/name`` in one transaction, through delta-rs.

    For the job's bookkeeping rows (its run log rows and joined marks): a Spark append of a row
    costs a job, a Parquet write in the JVM and about a second, delta-rs a few milliseconds.
    The rows become one data file (:func:`jobs.pipeline.task_files.write_task_file`), committed
    as :func:`jobs.pipeline.task_files.commit_task_files` commits a task's, with the table's
    :data:`CREATE_PROPERTIES` if the append creates it.

    Parameters
    ----------
    rows : pyarrow.Table
        Rows in the table's schema, as :func:`jobs.pipeline.local_rows.local_arrow` makes them.
    out : str or Path
        Results folder.
    name : str
        Table name.

    Returns
    -------
    int
        Rows committed; 0 for no rows, which commits nothing to an existing table.
    """
    from .task_files import commit_task_files

    table_path(out, name)  # a known table
    files = [write_rows_file(rows, out, name)] if rows.num_rows else []
    return commit_task_files(out, name, files, rows.schema, CREATE_PROPERTIES.get(name))


def write_rows_file(rows, out, name: str) -> tuple:
    """Write rows the driver holds as one data file of ``out/name``, committed by nobody yet.

    Parameters
    ----------
    rows : pyarrow.Table
        Rows in the table's schema.
    out : str or Path
        Results folder.
    name : str
        Table name.

    Returns
    -------
    tuple
        The file's :data:`jobs.pipeline.task_files.TASK_FILES` row, for
        :func:`jobs.pipeline.task_files.commit_task_files`.
    """
    from jobs.runtime.storage import current_settings, delta_location, is_object_store

    from .task_files import write_task_file

    table_path(out, name)  # a known table
    storage = current_settings() if is_object_store(out) else None
    return write_task_file(delta_location(out, name)[0], rows, stats_columns(name), storage)


def _delta_rs_table(out, name: str):
    from deltalake import DeltaTable

    from jobs.results import has_table

    if not has_table(out, name):
        return None
    uri, options = delta_location(out, name)
    return DeltaTable(uri, storage_options=options)


def _latest_version(out, name: str) -> int | None:
    # The table's latest version, None if there is no table yet, -1 if it cannot be read.
    try:
        table = _delta_rs_table(out, name)
    except Exception:  # noqa: BLE001  (a report only: the append then says -1)
        return -1
    return None if table is None else table.version()


def delete_where(spark, out, name: str, condition: str) -> None:
    """Delete the rows matching a SQL ``condition`` from ``out/name`` (one Delta transaction)."""
    from delta.tables import DeltaTable

    if is_table(spark, out, name):
        DeltaTable.forPath(spark, table_path(out, name)).delete(condition)
