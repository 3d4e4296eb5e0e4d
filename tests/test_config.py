"""Configuration files: defaults, overrides, and a clear error for every bad key or value."""
from __future__ import annotations

import pytest

from jobs.config import DEFAULT_CONFIG, ConfigError, load_config


def test_defaults_match_the_design():
    c = load_config()
    assert (c.join.eps, c.join.l, c.join.delta, c.join.method) == (0.25, 60, 0.1, "flood")
    assert c.grid.dims >= 1 and c.spark.master == "local[*]"
    assert c.library.name == "sample" and c.spark.conf["spark.sql.shuffle.partitions"] == 16


def test_overrides_win_and_none_keeps_the_file_value():
    c = load_config(eps=0.3, l=40, delta=None, master="local[2]", partitions=8, dims=3)
    assert (c.join.eps, c.join.l, c.join.delta, c.spark.master, c.spark.partitions, c.grid.dims) == (
        0.3, 40, 0.1, "local[2]", 8, 3)


@pytest.mark.parametrize(
    "replace, message",
    [
        (("eps = 0.25", "eps = -1"), "join.eps: eps must be finite and >= 0"),
        (("l = 60", "l = 0"), "join.l: l must be >= 1"),
        (("l = 60", "l = 6.5"), "join.l has the wrong type"),
        (("delta = 0.1", "delta = 0"), "join.delta: delta must be finite and > 0"),
        (('method = "flood"', 'method = "dfs"'), "join.method must be"),
        (("dims = 2", "dims = 9"), "grid.dims must be"),
        (("partitions = 0", "partitions = -2"), "spark.partitions must be"),
        (("[join]", "[join]\ncolour = 3"), "unknown key join.colour"),
        (("[grid]", "[gird]"), "unknown section"),
        (("eps = 0.25 ", "# eps = 0.25 "), "missing keys: join.eps"),
        (("eps = 0.25", "eps = 0.25 0.3"), "not valid TOML"),
    ],
)
def test_bad_values_raise_config_error_naming_the_key(tmp_path, replace, message):
    text = DEFAULT_CONFIG.read_text()
    assert replace[0] in text
    path = tmp_path / "bad.toml"
    path.write_text(text.replace(replace[0], replace[1], 1))
    with pytest.raises(ConfigError, match=message):
        load_config(path)


def test_missing_file_is_a_config_error(tmp_path):
    with pytest.raises(ConfigError, match="not found"):
        load_config(tmp_path / "nope.toml")


def test_cli_reports_a_bad_value_in_one_line(capsys, tmp_path):
    from jobs.cli import main

    assert main(["all-pairs", "--eps", "-1", "--out", str(tmp_path / "never-written")]) == 1
    assert not (tmp_path / "never-written").exists()
    err = capsys.readouterr().err.strip().splitlines()
    assert err == ["wtsj: join.eps: eps must be finite and >= 0, got -1.0"]


def test_cli_reports_a_missing_library(capsys, tmp_path):
    from jobs.cli import main

    assert main(["all-pairs", "--library", str(tmp_path / "none"), "--out", str(tmp_path / "o")]) == 1
    assert "library folder not found" in capsys.readouterr().err
