"""Table files a task writes itself, committed by the driver in one Delta transaction.

A join task's connections are hundreds of thousands of rows a task. Handed to Spark, each row
crosses into the JVM (Arrow to rows, then Parquet encoding), which cost the join stage more CPU
than the families of the same rows. Instead the task writes its rows as one Parquet file with
pyarrow into the table's folder (:func:`write_task_file`) and yields only the file's Delta ``add``
fields (:data:`TASK_FILES`); the driver commits every task's files in one transaction through
delta-rs (:func:`commit_task_files`). A file that no commit names is invisible to every reader,
whatever wrote it: a failed task attempt's, or a killed run's, as with Spark's own Delta writer.
"""
from __future__ import annotations

import json
import os
import time
import uuid

import pyarrow as pa

# One row per file a task wrote: its path in the table's folder and its Delta ``add`` fields.
TASK_FILES = "path string, size long, modification_time long, stats string, rows long"

_ARROW_TYPES = {"string": pa.string(), "int": pa.int32(), "long": pa.int64(), "boolean": pa.bool_(),
                "double": pa.float64()}
# Delta keeps string statistics as prefixes of this length (Spark's default); longer values get
# none here, which readers take as "no statistics" for that column.
_STRING_STATS_CHARS = 32


def arrow_schema(ddl: str) -> pa.Schema:
    """The Arrow schema of a flat DDL string of scalar columns (``"seq_a string, ver_a int"``).

    Parameters
    ----------
    ddl : str
        Columns of types ``string``, ``int``, ``long``, ``boolean`` or ``double``.

    Returns
    -------
    pyarrow.Schema
        Every field nullable, as Spark writes a Delta table's schema.
    """
    return pa.schema([(name, _ARROW_TYPES[kind]) for name, kind in (c.split() for c in ddl.split(", "))])


def file_stats(table: pa.Table, columns) -> str:
    """The Delta ``stats`` JSON of one data file: rows, and min, max and nulls of ``columns``.

    Parameters
    ----------
    table : pyarrow.Table
        The file's rows.
    columns : sequence of str or None
        Columns to keep statistics of (the table's ``delta.dataSkippingStatsColumns``); None for
        Delta's default, the first 32.

    Returns
    -------
    str
        ``{"numRecords", "minValues", "maxValues", "nullCount"}``. Bounds are kept of integer,
        floating and string columns. Any other scalar column (booleans, timestamps, binary), or one
        whose values are all null, hold a NaN or an infinity, or (strings) are longer than Delta's
        32-character prefix, has a null count only: readers then never skip the file by it. Array,
        map and struct columns have no statistics.
    """
    import pyarrow.compute as pc

    low, high, nulls = {}, {}, {}
    for name in table.column_names[:32] if columns is None else columns:
        column = table.column(name)
        if pa.types.is_nested(column.type):
            continue  # Delta keeps no statistics of arrays and maps; none of structs here either
        nulls[name] = column.null_count
        bounded = pa.types.is_integer(column.type) or pa.types.is_floating(column.type) or pa.types.is_string(
            column.type)
        if column.null_count == len(column) or not bounded:
            continue
        if pa.types.is_floating(column.type) and not pc.all(pc.is_finite(column.drop_null())).as_py():
            continue
        bounds = pc.min_max(column)
        lo, hi = bounds["min"].as_py(), bounds["max"].as_py()
        if isinstance(lo, str) and max(len(lo), len(hi)) > _STRING_STATS_CHARS:
            continue
        low[name], high[name] = lo, hi
    return json.dumps({"numRecords": table.num_rows, "minValues": low, "maxValues": high, "nullCount": nulls},
                      separators=(",", ":"))


def write_task_file(location: str, table: pa.Table, stats_columns, storage=None) -> tuple:
    """Write ``table`` as one new Parquet data file in a Delta table's folder (inside a task).

    Parameters
    ----------
    location : str
        The table's folder: an absolute path, or ``s3://bucket/prefix/name`` (as
        :func:`jobs.runtime.storage.delta_location` gives it).
    table : pyarrow.Table
        Rows in the table's schema.
    stats_columns : sequence of str or None
        Columns the file's statistics cover (:func:`file_stats`).
    storage : jobs.runtime.s3.S3Settings, optional
        Where the S3 API answers, for a folder on S3.

    Returns
    -------
    tuple
        One :data:`TASK_FILES` row: the file's name (a new UUID, in Spark's naming), its size in
        bytes, its modification time in ms, its statistics and its number of rows.
    """
    import pyarrow.parquet as pq

    name = f"part-{uuid.uuid4()}-c000.snappy.parquet"
    sink = pa.BufferOutputStream()
    pq.write_table(table, sink, compression="snappy")
    data = sink.getvalue()
    if location.startswith("s3://"):
        from jobs.runtime import s3
        from jobs.runtime.storage import bucket_and_key

        s3.put(storage, *bucket_and_key(location, name), data.to_pybytes())
        modified = int(time.time() * 1000)
    else:
        os.makedirs(location, exist_ok=True)
        path = os.path.join(location, name)
        with open(path, "wb") as out:
            out.write(memoryview(data))
        modified = os.stat(path).st_mtime_ns // 1_000_000
    return name, data.size, modified, file_stats(table, stats_columns), table.num_rows


def commit_task_files(out, name: str, files, schema: pa.Schema, properties: dict | None = None) -> int:
    """Commit the data files tasks wrote into ``out/name`` as one Delta append (delta-rs).

    Parameters
    ----------
    out : str or Path
        Results folder.
    name : str
        Table name.
    files : iterable of tuple
        :data:`TASK_FILES` rows, as :func:`write_task_file` returned them.
    schema : pyarrow.Schema
        The table's schema (the files' too).
    properties : dict, optional
        Table properties, applied when this commit creates the table.

    Returns
    -------
    int
        Rows committed: the sum of the files' rows. Without files, an existing table gets no
        commit (as Spark's empty append makes none) and a missing one is created empty, so
        readers find the table either way.

    Notes
    -----
    The commit writes no checkpoint and removes no old log entry itself; every tenth version of
    the table gets a checkpoint afterwards, as Spark's writer makes them, so readers replay at
    most ten commits.
    """
    from deltalake import DeltaTable, Schema
    from deltalake.transaction import AddAction, PostCommitHookProperties, create_table_with_add_actions

    from jobs.results import has_table
    from jobs.runtime.storage import delta_location

    files = list(files)
    exists = has_table(out, name)
    if not files and exists:
        return 0
    uri, options = delta_location(out, name)
    actions = [AddAction(str(path), int(size), {}, int(modified), True, stats)
               for path, size, modified, stats, _ in files]
    hooks = PostCommitHookProperties(create_checkpoint=False, cleanup_expired_logs=False)
    schema = Schema.from_arrow(schema)
    if exists:
        table = DeltaTable(uri, storage_options=options)
        table.create_write_transaction(actions, "append", schema, post_commithook_properties=hooks)
    else:
        create_table_with_add_actions(uri, schema, actions, mode="append", configuration=properties,
                                      storage_options=options, post_commithook_properties=hooks)
        table = DeltaTable(uri, storage_options=options)
    table.update_incremental()
    if table.version() > 0 and table.version() % 10 == 0:
        table.create_checkpoint()
    return int(sum(rows for *_, rows in files))

