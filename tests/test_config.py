"""Configuration files: defaults, overrides, and a clear error for every bad key or value."""
from __future__ import annotations

import pytest

from jobs.runtime.config import DEFAULT_CONFIG, ConfigError, load_config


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
        (('jit = "quick"', 'jit = "c2"'), 'spark.jit must be "auto", "quick" or "full"'),
        (("[join]", "[join]\ncolour = 3"), "unknown key join.colour"),
        (("[grid]", "[gird]"), "unknown section"),
        (("eps = 0.25 ", "# eps = 0.25 "), "missing keys: join.eps"),
        (("eps = 0.25", "eps = 0.25 0.3"), "not valid TOML"),
        (("frame_rate = 120", "frame_rate = 0"), "library.frame_rate: frame_rate must be a finite number > 0"),
        (('up = "auto"', 'up = "x"'), "skeleton.up must be one of auto, y, z"),
        (("# lknee = ", 'elbow = "L_Elbow"\n# '), "skeleton.joints.elbow: not a body point"),
        (("# lknee = ", 'lknee = ""\n# '), "skeleton.joints.lknee must be a joint name"),
        (("# min_seconds = 0.5", "min_seconds = -1"), "join.min_seconds must be a number of seconds > 0"),
        (("[library]", "[libary]"), "unknown section"),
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


def test_min_seconds_sets_l_at_the_library_rate_and_l_overrides_it(tmp_path):
    path = tmp_path / "seconds.toml"
    path.write_text(DEFAULT_CONFIG.read_text().replace("# min_seconds = 0.5", "min_seconds = 0.5"))
    assert (load_config(path).join.l, load_config(path).join.min_seconds) == (60, 0.5)
    assert load_config(path, frame_rate=30.0).join.l == 15
    assert load_config(path, l=40).join == load_config(None, l=40).join  # the flag is the last word
    assert load_config(None, min_seconds=2.0, frame_rate=60.0).join.l == 120


def test_ingest_settings_and_their_key(tmp_path):
    from jobs.runtime.config import read_joint_map

    default = load_config()
    assert (default.ingest.frame_rate, default.ingest.up, default.ingest.joint_map) == (120.0, "auto", ())
    joints = tmp_path / "joints.toml"
    joints.write_text('[skeleton.joints]\nlknee = "L_Knee_JNT"\nrknee = "R_Knee_JNT"\n')
    flat = tmp_path / "flat.toml"
    flat.write_text('lknee = "L_Knee_JNT"\nrknee = "R_Knee_JNT"\n')
    assert read_joint_map(joints) == read_joint_map(flat) == {"lknee": "L_Knee_JNT", "rknee": "R_Knee_JNT"}
    mapped = load_config(joints=read_joint_map(joints), up="z")
    assert mapped.ingest.joint_map == (("lknee", "L_Knee_JNT"), ("rknee", "R_Knee_JNT"))
    keys = {c.ingest.key() for c in (default, mapped, load_config(frame_rate=60.0), load_config(up="y"))}
    assert len(keys) == 4  # every setting that changes features changes the key
    with pytest.raises(ConfigError, match="joint map file not found"):
        read_joint_map(tmp_path / "nope.toml")


def test_l_and_min_seconds_together_are_a_usage_error(capsys):
    from jobs.cli import main

    with pytest.raises(SystemExit) as exit_info:
        main(["all-pairs", "-l", "60", "--min-seconds", "0.5"])
    assert exit_info.value.code == 2
    assert "not allowed with argument" in capsys.readouterr().err
