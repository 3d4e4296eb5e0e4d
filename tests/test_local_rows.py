"""Driver-side rows made into DataFrames through Arrow equal Spark's own list path, row for row."""
from datetime import datetime, timedelta, timezone

import pytest
from hypothesis import HealthCheck, given, settings
from hypothesis import strategies as st

from jobs.pipeline.local_rows import local_arrow, local_frame, rows_with_keys
from jobs.results_folder.schemas import JOINED, RUNS, SEQUENCES

texts = st.one_of(st.none(), st.text(max_size=8))
ints = st.one_of(st.none(), st.integers(-(2**31), 2**31 - 1))
longs = st.one_of(st.none(), st.integers(-(2**63), 2**63 - 1))
doubles = st.one_of(st.none(), st.floats(allow_nan=False, width=64))
stamps = st.one_of(st.none(), st.datetimes(min_value=datetime(1990, 1, 1), max_value=datetime(2100, 1, 1)),
                   st.datetimes(min_value=datetime(1990, 1, 1), max_value=datetime(2100, 1, 1),
                                timezones=st.just(timezone(timedelta(hours=-5)))).map(lambda d: d),
                   st.just(datetime(2026, 12, 17, 15, 0, tzinfo=timezone.utc)))
stage_rows = st.one_of(st.none(), st.lists(st.tuples(texts, doubles, longs, longs, longs, longs), max_size=3))
run_rows = st.tuples(texts, texts, stamps, stamps, texts, doubles, ints, doubles, texts, ints,
                     *[longs] * 8, doubles, st.one_of(st.none(), st.lists(doubles, max_size=4)), doubles,
                     longs, stage_rows)
joined_rows = st.tuples(texts, ints, doubles, ints, doubles, texts)


def _same(spark, rows, schema):
    ours = local_frame(spark, rows, schema)
    theirs = spark.createDataFrame(rows, schema)
    assert ours.schema == theirs.schema
    assert ours.collect() == theirs.collect()


@settings(max_examples=15, deadline=None, suppress_health_check=[HealthCheck.function_scoped_fixture])
@given(rows=st.lists(run_rows, max_size=3))
def test_run_log_rows_equal_the_list_path(spark, rows):
    _same(spark, rows, RUNS)


@settings(max_examples=10, deadline=None, suppress_health_check=[HealthCheck.function_scoped_fixture])
@given(rows=st.lists(joined_rows, max_size=4))
def test_joined_marks_equal_the_list_path(spark, rows):
    _same(spark, rows, JOINED)


def _read_both(spark, folder):
    # (Spark rows, delta-rs rows) of a table, each in a canonical order.
    from deltalake import DeltaTable

    spark_rows = sorted(map(repr, spark.read.format("delta").load(folder).collect()))
    rs_rows = sorted(map(repr, DeltaTable(folder).to_pyarrow_table(engine="datafusion").to_pylist()))
    return spark_rows, rs_rows


@settings(max_examples=3, deadline=None, suppress_health_check=[HealthCheck.function_scoped_fixture])
@given(first=st.lists(run_rows, min_size=1, max_size=3), second=st.lists(run_rows, max_size=5))
def test_run_log_rows_appended_by_the_driver_read_as_spark_appended_ones(spark, tmp_path_factory, first, second):
    from jobs.pipeline import tables

    # The same rows, appended once by Spark's Delta writer and once by the driver through delta-rs,
    # each on top of a Spark append, read the same through Spark and through delta-rs; the
    # delta-rs commit leaves the table's schema as Spark made it.
    by_spark, by_driver = tmp_path_factory.mktemp("spark"), tmp_path_factory.mktemp("driver")
    for out in (by_spark, by_driver):
        tables.append(spark.createDataFrame(first, RUNS), str(out), "runs")
    made = spark.read.format("delta").load(str(by_driver / "runs")).schema
    tables.append(spark.createDataFrame(second, RUNS), str(by_spark), "runs")
    assert tables.append_rows(local_arrow(second, RUNS), str(by_driver), "runs") == len(second)
    assert spark.read.format("delta").load(str(by_driver / "runs")).schema == made
    assert _read_both(spark, str(by_driver / "runs")) == _read_both(spark, str(by_spark / "runs"))


def test_driver_rows_create_a_missing_table_that_spark_then_appends_to(spark, tmp_path):
    from jobs.pipeline import tables

    rows = [("s", 1, 0.25, 60, 0.1, "r1"), (None, None, None, None, None, None)]
    assert tables.append_rows(local_arrow(rows, JOINED), str(tmp_path), "joined") == 2
    assert tables.append_rows(local_arrow([], JOINED), str(tmp_path), "joined") == 0  # no commit
    tables.append(spark.createDataFrame(rows[:1], JOINED), str(tmp_path), "joined")
    got = spark.read.format("delta").load(str(tmp_path / "joined"))
    assert got.schema == spark.createDataFrame([], JOINED).schema
    assert sorted(map(repr, got.collect())) == sorted(map(repr, spark.createDataFrame(rows + rows[:1], JOINED).collect()))
    with pytest.raises(ValueError, match="unknown table"):
        tables.append_rows(local_arrow(rows, JOINED), str(tmp_path), "marks")


def test_removed_sequence_rows_and_an_empty_list(spark):
    other = [("a/b.bvh", 10, 123456789, "ff" * 32)]
    row = ("s1", 2, "07", "07/s1.bvh", None, None, None, other, "key", 120.0, None, None, None, [0.5, -1.25],
           "removed", "gone from the library", "run-1")
    _same(spark, [row, (None,) * 17], SEQUENCES)
    _same(spark, [], "seq_id string, version int, subject string, source string")


def test_a_row_of_the_wrong_width_is_refused(spark):
    with pytest.raises(ValueError, match="2 values for the 3 columns"):
        local_frame(spark, [("a", 1)], "a string, b int, c int")


def test_naive_timestamps_are_local_time_as_in_the_list_path(spark, monkeypatch):
    import time

    monkeypatch.setenv("TZ", "America/New_York")
    time.tzset()
    try:
        rows = [("r", "done", datetime(2026, 7, 1, 12, 30), datetime(2026, 1, 1, 0, 0, 1), *[None] * 19)]
        _same(spark, rows, RUNS)
    finally:
        monkeypatch.undo()
        time.tzset()


small_ids = st.one_of(st.none(), st.sampled_from(["a", "b", "c#1", "d'x", ""]))
small_versions = st.one_of(st.none(), st.integers(0, 3))


@settings(max_examples=15, deadline=None, suppress_health_check=[HealthCheck.function_scoped_fixture])
@given(rows=st.lists(st.tuples(small_ids, small_versions, st.integers(-(2**63), 2**63 - 1)), max_size=12),
       keys=st.lists(st.tuples(small_ids, small_versions), max_size=6))
def test_rows_with_keys_keeps_what_a_python_filter_keeps(spark, rows, keys):
    df = spark.createDataFrame(rows, "seq_id string, version int, value long")
    wanted = {k for k in keys if None not in k}  # a null key matches nothing, as in SQL
    expected = sorted((r for r in rows if (r[0], r[1]) in wanted), key=repr)
    got = rows_with_keys(df, keys, "seq_id string, version int").collect()
    assert sorted((tuple(r) for r in got), key=repr) == expected
    one = rows_with_keys(df, [(k[0],) for k in keys], "seq_id string").collect()
    ids = {k[0] for k in keys if k[0] is not None}
    assert sorted((tuple(r) for r in one), key=repr) == sorted((r for r in rows if r[0] in ids), key=repr)
