"""DataFrames of a few rows the driver holds (run log rows, file lists, marks), made in the JVM.

``spark.createDataFrame`` of a Python list pickles the rows through Python workers of their own:
Spark keeps one worker pool for plain RDD functions and another for the pandas and Arrow UDFs, so
the first such list in a run starts a second Python daemon and workers of its own, each loading
its libraries again. An Arrow table is handed to the JVM directly and starts no Python worker.
"""
from __future__ import annotations

from datetime import datetime


def local_frame(spark, rows, schema: str):
    """A DataFrame of ``rows``, equal to ``spark.createDataFrame(rows, schema)``, built from Arrow.

    Parameters
    ----------
    spark : pyspark.sql.SparkSession
    rows : sequence of tuple
        Values in the order of ``schema``'s columns; structs as tuples, arrays as lists, None for
        nulls. A timestamp without a time zone is local time, as Spark reads Python datetimes.
    schema : str
        The columns as a DDL string (``"seq_id string, version int"``).

    Returns
    -------
    pyspark.sql.DataFrame
    """
    from pyspark.sql.types import StructType

    return spark.createDataFrame(local_arrow(rows, schema), StructType.fromDDL(schema))


def local_arrow(rows, schema: str):
    """The Arrow table of ``rows`` in Spark's Arrow types for ``schema`` (parsed by the active session).

    Parameters
    ----------
    rows : sequence of tuple
        As :func:`local_frame` takes them.
    schema : str
        The columns as a DDL string.

    Returns
    -------
    pyarrow.Table
        Every field nullable, as Spark's schema of the DDL; timestamps in UTC.

    Raises
    ------
    ValueError
        A row has another number of values than ``schema`` has columns.
    """
    import pyarrow as pa
    from pyspark.sql.pandas.types import to_arrow_schema
    from pyspark.sql.types import StructType, TimestampType

    struct = StructType.fromDDL(schema)
    arrow = to_arrow_schema(struct)
    rows = list(rows)
    for row in rows:
        if len(row) != len(struct.fields):
            raise ValueError(f"a row of {len(row)} values for the {len(struct.fields)} columns of {schema!r}")
    columns = []
    for k, (field, arrow_field) in enumerate(zip(struct.fields, arrow)):
        values = [row[k] for row in rows]
        if isinstance(field.dataType, TimestampType):
            values = [_aware(v) for v in values]
        columns.append(pa.array(values, type=arrow_field.type))
    return pa.Table.from_arrays(columns, schema=arrow)


def _aware(value):
    # Spark takes a naive datetime as local time; Arrow would take it as UTC.
    if isinstance(value, datetime) and value.tzinfo is None:
        return value.astimezone()
    return value


def rows_with_keys(df, keys, schema: str):
    """The rows of ``df`` whose key columns equal one of ``keys``: a filter by a set of values.

    ``Column.isin`` makes one JVM call per value; this hands the values over as one Arrow table
    (:func:`local_frame`) and keeps the matching rows by a broadcast left-semi join, so each row
    of ``df`` appears at most once, as with ``isin``, and null keys match nothing.

    Parameters
    ----------
    df : pyspark.sql.DataFrame
    keys : sequence of tuple
        Key values, in the order of ``schema``'s columns.
    schema : str
        The key columns of ``df`` as a DDL string (``"seq_id string, version int"``).

    Returns
    -------
    pyspark.sql.DataFrame
        ``df``'s columns, its matching rows.
    """
    from pyspark.sql import functions as F
    from pyspark.sql.types import StructType

    # A key with a null matches nothing (nor would it sort among the others).
    wanted = local_frame(df.sparkSession, sorted({tuple(k) for k in keys if None not in k}), schema)
    return df.join(F.broadcast(wanted), StructType.fromDDL(schema).fieldNames(), "left_semi")
