"""The built wheel carries the default config: an installed ``wtsj`` works outside a checkout."""
from __future__ import annotations

import subprocess
import sys
import zipfile

from .conftest import REPO


def test_wheel_ships_the_default_config_and_reads_it_outside_a_checkout(tmp_path):
    wheels = tmp_path / "wheels"
    subprocess.run([sys.executable, "-m", "pip", "wheel", "--no-deps", "--no-build-isolation", "-q", "-w",
                    str(wheels), str(REPO)], check=True, capture_output=True, timeout=600)
    wheel = next(wheels.glob("wtsj_on_spark-*.whl"))
    names = zipfile.ZipFile(wheel).namelist()
    assert "jobs/default.toml" in names and "wtsj_core/join.py" in names
    assert zipfile.ZipFile(wheel).read("jobs/default.toml") == (REPO / "conf" / "default.toml").read_bytes()
    site = tmp_path / "site"
    subprocess.run([sys.executable, "-m", "pip", "install", "--no-deps", "-q", "--target", str(site), str(wheel)],
                   check=True, capture_output=True, timeout=600)
    elsewhere = tmp_path / "elsewhere"
    elsewhere.mkdir()
    probe = ("import jobs.config as c; cfg = c.load_config(); "
             "print(c.DEFAULT_CONFIG); print(cfg.out); print(cfg.join.eps, cfg.join.l)")
    done = subprocess.run([sys.executable, "-c", probe], cwd=elsewhere, capture_output=True, text=True, timeout=120,
                          env={"PYTHONPATH": str(site), "PATH": "/usr/bin:/bin"})
    assert done.returncode == 0, done.stderr
    default, out, params = done.stdout.strip().splitlines()
    assert default == str(site / "jobs" / "default.toml")
    assert out == str(elsewhere / "out")  # relative paths of the packaged default mean the working folder
    assert params == "0.25 60"
