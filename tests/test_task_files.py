"""Data files written by tasks and committed by the driver (``jobs.pipeline.task_files``).

The statistics are checked against plain Python over the same values; the commits are read back
through Spark's own Delta reader (with its file skipping by those statistics) and through
delta-rs, including after a checkpoint the commits wrote and a Spark delete on top of them.
"""
from __future__ import annotations

import json
import math

import pyarrow as pa
from hypothesis import given, strategies as st

from jobs.pipeline.task_files import arrow_schema, commit_task_files, file_stats, write_task_file

SCHEMA = "name string, n int, big long, x double, flag boolean"


def _expected_stats(values: dict, n: int, columns) -> dict:
    # Delta's stats of one file, from the Python values: bounds only where every non-null value
    # is usable as one (finite numbers, strings within the 32-character prefix).
    low, high, nulls = {}, {}, {}
    for name in columns:
        present = [v for v in values[name] if v is not None]
        nulls[name] = n - len(present)
        if not present:
            continue
        if any(isinstance(v, float) and not math.isfinite(v) for v in present):
            continue
        if any(isinstance(v, str) and len(v) > 32 for v in (min(present), max(present))):
            continue
        low[name], high[name] = min(present), max(present)
    return {"numRecords": n, "minValues": low, "maxValues": high, "nullCount": nulls}


_floats = st.one_of(st.none(), st.floats(allow_nan=True, allow_infinity=True, width=64))
_names = st.one_of(st.none(), st.text(alphabet="abcxyzé_0123", max_size=40))
_ints = st.one_of(st.none(), st.integers(-2**31, 2**31 - 1))


@given(st.integers(1, 30).flatmap(lambda n: st.tuples(
    st.lists(_names, min_size=n, max_size=n), st.lists(_ints, min_size=n, max_size=n),
    st.lists(_floats, min_size=n, max_size=n))))
def test_file_stats_equal_plain_python_over_the_values(columns):
    names, ints, floats = columns
    values = {"name": names, "n": ints, "x": floats}
    table = pa.table({"name": pa.array(names, pa.string()), "n": pa.array(ints, pa.int32()),
                      "x": pa.array(floats, pa.float64())})
    got = json.loads(file_stats(table, ["name", "n", "x"]))
    assert got == _expected_stats(values, len(names), ["name", "n", "x"])


def test_file_stats_cover_only_the_named_columns_and_count_only_nulls_of_booleans():
    table = pa.table({"a": [3, 1, 2], "b": ["q", "p", None], "c": [True, None, False]})
    assert json.loads(file_stats(table, ["b"])) == {"numRecords": 3, "minValues": {"b": "p"},
                                                    "maxValues": {"b": "q"}, "nullCount": {"b": 1}}
    assert json.loads(file_stats(table, None)) == {"numRecords": 3, "minValues": {"a": 1, "b": "p"},
                                                   "maxValues": {"a": 3, "b": "q"},
                                                   "nullCount": {"a": 0, "b": 1, "c": 1}}


def test_file_stats_count_only_nulls_of_times_and_skip_arrays_and_structs():
    from datetime import datetime, timezone

    stamp = pa.array([datetime(2026, 1, 2, tzinfo=timezone.utc), None], pa.timestamp("us", tz="UTC"))
    table = pa.table({"t": stamp, "v": pa.array([[1.5], None], pa.list_(pa.float32())),
                      "s": pa.array([{"k": 1}, None], pa.struct([("k", pa.int64())])), "n": [2, 1]})
    assert json.loads(file_stats(table, None)) == {"numRecords": 2, "minValues": {"n": 1}, "maxValues": {"n": 2},
                                                   "nullCount": {"t": 1, "n": 0}}


def _rows(run: int, count: int) -> pa.Table:
    return pa.table({"name": [f"s{run}_{k}" for k in range(count)], "n": list(range(count)),
                     "big": [run * 10**12 + k for k in range(count)], "x": [run + k / 8 for k in range(count)],
                     "flag": [k % 2 == 0 for k in range(count)]}, schema=arrow_schema(SCHEMA))


def test_commits_read_the_same_through_spark_and_delta_rs_across_a_checkpoint(spark, tmp_path):
    from deltalake import DeltaTable

    out, schema = tmp_path / "out", arrow_schema(SCHEMA)
    location = str(out / "connections")
    expected = []
    for run in range(12):  # versions 0 to 11: version 10 gets a checkpoint
        files = [write_task_file(location, _rows(run, count), ["n", "x"]) for count in (run + 1, 3)]
        # an orphan: written like a task's file, named by no commit (a failed attempt)
        write_task_file(location, _rows(99, 5), ["n", "x"])
        assert commit_task_files(str(out), "connections", files, schema, {"delta.dataSkippingStatsColumns": "n,x"}) \
            == run + 4
        expected += _rows(run, run + 1).to_pylist() + _rows(run, 3).to_pylist()
    assert (out / "connections" / "_delta_log" / "00000000000000000010.checkpoint.parquet").is_file()
    assert commit_task_files(str(out), "connections", [], schema) == 0  # no files: no commit
    assert DeltaTable(location).version() == 11

    def key(row):
        return row["name"], row["n"]

    spark_rows = [r.asDict() for r in spark.read.format("delta").load(location).collect()]
    assert sorted(spark_rows, key=key) == sorted(expected, key=key)
    assert sorted(DeltaTable(location).to_pyarrow_table(engine="datafusion").to_pylist(), key=key) == sorted(expected, key=key)
    # Spark skips files by the committed statistics: bounds that were wrong would drop rows here.
    picked = spark.read.format("delta").load(location).where("x >= 7.25 and x < 9 and n = 2").collect()
    assert sorted(r.name for r in picked) == sorted(r["name"] for r in expected if 7.25 <= r["x"] < 9 and r["n"] == 2)
    assert len(picked) >= 3

    # Spark writes on top of the delta-rs commits (as a run's rollback deletes rows), both read it.
    from delta.tables import DeltaTable as SparkDeltaTable

    SparkDeltaTable.forPath(spark, location).delete("big >= 3000000000000 and big < 4000000000000")
    kept = sorted((r for r in expected if not 3 * 10**12 <= r["big"] < 4 * 10**12), key=key)
    assert sorted((r.asDict() for r in spark.read.format("delta").load(location).collect()), key=key) == kept
    assert sorted(DeltaTable(location).to_pyarrow_table(engine="datafusion").to_pylist(), key=key) == kept


def test_no_files_create_a_missing_table_empty_and_leave_an_existing_one_alone(spark, tmp_path):
    from deltalake import DeltaTable

    from jobs.results import has_table

    out, schema = tmp_path / "out", arrow_schema(SCHEMA)
    assert not has_table(out, "connections")
    assert commit_task_files(str(out), "connections", [], schema) == 0
    assert has_table(out, "connections") and DeltaTable(str(out / "connections")).version() == 0
    assert spark.read.format("delta").load(str(out / "connections")).count() == 0
    assert commit_task_files(str(out), "connections", [], schema) == 0
    assert DeltaTable(str(out / "connections")).version() == 0  # no second, empty commit
