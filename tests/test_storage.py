"""Results and library folders given as paths, file:// or S3 URIs, mapped for each engine; other schemes refused."""
from __future__ import annotations

from pathlib import Path

import pytest

from jobs.runtime.config import ConfigError, DEFAULT_CONFIG, load_config
from jobs.runtime.s3 import S3Settings
from jobs.runtime.storage import (bucket_and_key, child, delta_location, delta_storage_options, local_folder,
                                  parse_folder, spark_settings, table_location, use_settings)

from .spark_helpers import job_connections, write_walk_library


@pytest.mark.parametrize("given, expected", [
    ("/data/wtsj", Path("/data/wtsj")), ("relative/dir", Path("relative/dir")),
    ("file:///data/wtsj", Path("/data/wtsj")), ("file://localhost/data/w%20tsj", Path("/data/w tsj")),
    (Path("/x/y"), Path("/x/y")),
])
def test_local_folder_of_paths_and_file_uris(given, expected):
    assert local_folder(given) == expected


@pytest.mark.parametrize("given, message", [
    ("hdfs://nn/wtsj", "hdfs:// is not supported"), ("file://otherhost/data", "must name this machine"),
    ("s3a:///no-bucket", "names its bucket"), ("s3a://bucket/wtsj", "needs a local folder"),
])
def test_other_schemes_are_refused_with_the_reason(given, message):
    with pytest.raises(ValueError, match=message):
        local_folder(given)


@pytest.mark.parametrize("given, expected", [
    ("s3a://bucket/wtsj", "s3a://bucket/wtsj"), ("s3://bucket/wtsj/", "s3a://bucket/wtsj"),
    ("s3a://bucket", "s3a://bucket"), ("s3://bucket/a%20b/c", "s3a://bucket/a b/c"),
])
def test_s3_uris_take_one_canonical_form(given, expected):
    assert parse_folder(given) == expected


def test_each_engine_gets_its_own_form_of_an_s3_table():
    use_settings(S3Settings("http://127.0.0.1:9", "eu-west-3", path_style=True))
    try:
        assert table_location("s3://bucket/res", "runs") == "s3a://bucket/res/runs"
        uri, options = delta_location("s3a://bucket/res", "runs")
        assert uri == "s3://bucket/res/runs"
        assert options["AWS_ENDPOINT_URL"] == "http://127.0.0.1:9" and options["AWS_ALLOW_HTTP"] == "true"
        assert options["AWS_REGION"] == "eu-west-3" and options["conditional_put"] == "etag"
        assert options["AWS_VIRTUAL_HOSTED_STYLE_REQUEST"] == "false"
        assert bucket_and_key("s3a://bucket/res", "runs", "_delta_log") == ("bucket", "res/runs/_delta_log")
        assert bucket_and_key("s3a://bucket") == ("bucket", "")
        assert child("s3a://bucket/res", "current", "x.json") == "s3a://bucket/res/current/x.json"
    finally:
        use_settings(None)


def test_s3a_settings_name_the_endpoint_and_the_standard_chain():
    conf = spark_settings(S3Settings("http://127.0.0.1:9", None, path_style=True))
    assert conf["spark.hadoop.fs.s3a.endpoint"] == "http://127.0.0.1:9"
    assert conf["spark.hadoop.fs.s3a.path.style.access"] == "true"
    assert conf["spark.hadoop.fs.s3a.connection.ssl.enabled"] == "false"
    assert conf["spark.hadoop.fs.s3a.aws.credentials.provider"].endswith("DefaultCredentialsProvider")
    assert not any("secret" in key.lower() or "access.key" in key for key in conf)  # never credentials
    assert "AWS_ENDPOINT_URL" not in delta_storage_options(S3Settings())


def test_table_location_is_absolute(tmp_path, monkeypatch):
    monkeypatch.chdir(tmp_path)
    assert table_location("out", "runs") == str(tmp_path / "out" / "runs")
    assert table_location(f"file://{tmp_path}/out", "runs") == str(tmp_path / "out" / "runs")


def test_config_paths_take_file_and_s3_uris_and_refuse_others(tmp_path):
    text = DEFAULT_CONFIG.read_text()
    good = tmp_path / "good.toml"
    good.write_text(text.replace('out = "out"', f'out = "file://{tmp_path}/results"'))
    assert load_config(good).out == tmp_path / "results"
    s3 = tmp_path / "s3.toml"
    s3.write_text(text.replace('out = "out"', 'out = "s3://bucket/results"')
                  .replace('endpoint = ""', 'endpoint = "http://127.0.0.1:9000/"').replace("path_style = false",
                                                                                          "path_style = true"))
    config = load_config(s3)
    assert config.out == "s3a://bucket/results"
    assert config.storage == S3Settings("http://127.0.0.1:9000", config.storage.region, True)
    bad = tmp_path / "bad.toml"
    bad.write_text(text.replace('out = "out"', 'out = "hdfs://nn/results"'))
    with pytest.raises(ConfigError, match="paths.out: hdfs://nn/results: the folder must be"):
        load_config(bad)
    for key, value, message in (("endpoint", '"127.0.0.1:9000"', "must be an http:// or https:// URL"),
                                ("path_style", '"yes"', "storage.path_style has the wrong type")):
        wrong = tmp_path / f"wrong-{key}.toml"
        line = next(row for row in text.splitlines() if row.startswith(f"{key} ="))
        wrong.write_text(text.replace(line, f"{key} = {value}"))
        with pytest.raises(ConfigError, match=message):
            load_config(wrong)


def test_the_job_and_the_readers_take_file_uris(spark, tmp_path, cli):
    lib = write_walk_library(tmp_path / "lib", 3, seed=4)
    out = tmp_path / "out"
    code, stdout, err = cli("all-pairs", "--library", f"file://{lib}", "--out", f"file://{out}")
    assert code == 0, err
    assert (out / "_wtsj.json").is_file() and (out / "connections" / "_delta_log").is_dir()
    rows = job_connections(spark, out)
    assert rows  # the planted segments connect
    code, listing, _ = cli("runs", "--out", f"file://{out}")
    assert code == 0 and " done " in listing
    code, answer, _ = cli("query", "walk_00", "--out", f"file://{out}", "--format", "csv")
    assert code == 0 and answer.startswith("seq,query_start")
    with pytest.raises(SystemExit) as usage:
        cli("query", "walk_00", "--out", "hdfs://nn/x")
    assert usage.value.code == 2
