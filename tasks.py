#!/usr/bin/env python3
"""Project tasks: set up the pinned virtual environment, then run the demo job or the tests.

Usage::

    python3 tasks.py demo     # set up .venv, run the main job on the bundled sample library, write its report
    python3 tasks.py test     # set up .venv (and Debian's headless Chromium), run the whole test suite
    python3 tasks.py setup    # only set up .venv (compile the numba kernels, dump the JVM's class archive)

Only the Python standard library is used here, so it runs on a fresh machine with Python 3.11.
"""
from __future__ import annotations

import hashlib
import os
import subprocess
import sys
import venv
from pathlib import Path

ROOT = Path(__file__).resolve().parent
VENV = ROOT / ".venv"
STAMP = VENV / ".installed-requirements"
INPUTS = ("requirements.txt", "setup.py")


def _venv_python() -> Path:
    return VENV / "bin" / "python"


def _inputs_digest() -> str:
    digest = hashlib.sha256()
    for name in INPUTS:
        digest.update((ROOT / name).read_bytes())
    return digest.hexdigest()


def setup_env() -> Path:
    """Create ``.venv`` and install the pinned requirements once per change of them."""
    if sys.version_info[:2] != (3, 11):
        sys.exit(f"tasks.py: Python 3.11 is required, this is {sys.version.split()[0]}")
    if not _venv_python().exists():
        print("tasks.py: creating .venv", flush=True)
        venv.EnvBuilder(with_pip=True).create(VENV)
    digest = _inputs_digest()
    if not STAMP.exists() or STAMP.read_text() != digest:
        py = str(_venv_python())
        pip = [py, "-m", "pip", "install", "--disable-pip-version-check", "-q"]
        print("tasks.py: installing pinned requirements into .venv", flush=True)
        subprocess.run(pip + ["-r", str(ROOT / "requirements.txt")], check=True)
        subprocess.run(pip + ["--no-deps", "--no-build-isolation", "-e", str(ROOT)], check=True)
        STAMP.write_text(digest)
    return _venv_python()


def compile_kernels(py: Path) -> None:
    """Fill the numba caches once per change of the sources (about 20 s instead of in every job)."""
    stamp = VENV / ".compiled-kernels"
    digest = hashlib.sha256()
    for path in sorted([*ROOT.glob("wtsj_core/**/*.py"), *ROOT.glob("jobs/**/*.py")]):
        digest.update(path.relative_to(ROOT).as_posix().encode() + path.read_bytes())
    if stamp.exists() and stamp.read_text() == digest.hexdigest():
        return
    print("tasks.py: compiling the kernels", flush=True)
    subprocess.run([str(py), "-m", "jobs.pipeline.precompile"], cwd=ROOT, check=True)
    stamp.write_text(digest.hexdigest())


def make_class_archive(py: Path) -> None:
    """Dump the Spark driver's classes into a sharing archive once per Java and Spark install.

    Later Spark starts map it instead of loading the classes again (seconds a run). Without it
    the job still runs, only slower to start; a failure here says why and goes on.
    """
    subprocess.call([str(py), "-m", "jobs.pipeline.dump_classes", "--if-missing"], cwd=ROOT)


BROWSER_PACKAGES = ("chromium", "chromium-driver")  # Debian's: /usr/bin/chromium, /usr/bin/chromedriver


def ensure_browser() -> None:
    """Install Debian's Chromium and ChromeDriver for the report's browser tests, if missing."""
    if Path("/usr/bin/chromium").exists() and Path("/usr/bin/chromedriver").exists():
        return
    sudo = [] if os.geteuid() == 0 else ["sudo"]
    env = {**os.environ, "DEBIAN_FRONTEND": "noninteractive"}
    install = [*sudo, "apt-get", "install", "-y", "-q", *BROWSER_PACKAGES]
    print("tasks.py: installing Debian's chromium and chromium-driver for the browser tests", flush=True)
    if subprocess.call(install, env=env, stdout=subprocess.DEVNULL) != 0:
        subprocess.run([*sudo, "apt-get", "update", "-q"], env=env, check=True, stdout=subprocess.DEVNULL)
        subprocess.run(install, env=env, check=True, stdout=subprocess.DEVNULL)


def run_demo(py: Path, extra: list[str]) -> int:
    """Run the main job on the bundled sample library, print its summary, then write its report."""
    code = subprocess.call([str(py), "-m", "jobs.cli", "demo", *extra], cwd=ROOT)
    if code != 0:
        return code
    shared = []  # the demo's results folder and config, if given, are the report's too
    for k, word in enumerate(extra):
        for option in ("--out", "--config"):
            if word == option and k + 1 < len(extra):
                shared += [option, extra[k + 1]]
            elif word.startswith(option + "="):
                shared.append(word)
    return subprocess.call([str(py), "-m", "jobs.cli", "report", "-o", str(ROOT / "report"), *shared], cwd=ROOT)


def run_tests(py: Path, extra: list[str]) -> int:
    """Run pytest; 'no tests collected' (exit 5) counts as a failure."""
    code = subprocess.call([str(py), "-m", "pytest", *extra], cwd=ROOT)
    if code == 5:
        print("tasks.py: pytest collected no tests; treating that as a failure", file=sys.stderr)
        return 1
    return code


def main(argv: list[str]) -> int:
    if not argv or argv[0] not in {"demo", "test", "setup"}:
        print(__doc__)
        return 2
    py = setup_env()
    compile_kernels(py)
    make_class_archive(py)
    if argv[0] == "setup":
        return 0
    os.environ.setdefault("PYTHONHASHSEED", "0")
    if argv[0] == "test":
        ensure_browser()
    runner = run_demo if argv[0] == "demo" else run_tests
    return runner(py, argv[1:])


if __name__ == "__main__":
    sys.exit(main(sys.argv[1:]))
