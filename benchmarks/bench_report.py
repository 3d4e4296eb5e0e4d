#!/usr/bin/env python3
"""What the browser report costs: seconds and megabytes of ``wtsj report``: prints, never asserts.

::

    .venv/bin/python benchmarks/bench_report.py [--out DIR ...] [--library DIR ...]

For each results folder (``--out``; or a fresh run of ``wtsj all-pairs`` over each ``--library``;
default: the bundled sample) the report is built as a user builds it, ``wtsj report`` in its own
process, cold: a new Python, numba's kernels from their cache. Printed per report: the command's
wall seconds, the build's own steps (reading the results, the connection tiles, the pairs shown in
full with their pictures and splice players, the library data, the pages), files and size (the
bytes of the files, and the disk blocks they take).
"""
from __future__ import annotations

import argparse
import re
import subprocess
import sys
import tempfile
import time
from pathlib import Path

ROOT = Path(__file__).resolve().parents[1]
if str(ROOT) not in sys.path:
    sys.path.insert(0, str(ROOT))

from benchmarks.common import machine_info, print_machine, table  # noqa: E402

_STEPS = ("read", "tiles", "featured", "library", "pages")
def _job(library: Path, out: Path) -> None:
    done = subprocess.run([sys.executable, "-m", "jobs.cli", "all-pairs", "--library", str(library), "--out", str(out)],
                          cwd=ROOT, capture_output=True, text=True)
    if done.returncode != 0:
        raise SystemExit(f"bench_report: the job failed ({done.returncode}): {done.stderr.strip()[-500:]}")


def _report(out: Path, site: Path) -> tuple[float, float, dict]:
    began = time.perf_counter()
    command = subprocess.run([sys.executable, "-m", "jobs.cli", "report", "--out", str(out), "-o", str(site)],
                             cwd=ROOT, capture_output=True, text=True)
    wall = time.perf_counter() - began
    if command.returncode != 0:
        raise SystemExit(f"bench_report: wtsj report failed: {command.stderr.strip()[-500:]}")
    text = command.stdout
    counts = re.search(r"report of (\d+) sequences, (\d+) connectable pairs, (\d+) connections \((\d+) pairs in full, "
                       r"(\d+) players\): (\d+) files, ([\d.]+) MB", text)
    built = dict(zip(("sequences", "pairs", "connections", "featured", "players", "files"),
                     map(int, counts.groups()[:6])))
    built["megabytes"] = float(counts.group(7))
    steps = next(line for line in text.splitlines() if line.strip().startswith("read "))
    built["stages"] = {name: float(value) for name, value in re.findall(r"(\w+) ([\d.]+) s", steps)}
    disk = subprocess.run(["du", "-sk", str(site)], capture_output=True, text=True, check=True)
    return wall, int(disk.stdout.split()[0]) / 1024, built


def main(argv=None) -> int:
    parser = argparse.ArgumentParser(description=__doc__.split("\n\n")[0])
    parser.add_argument("--out", action="append", type=Path, default=[], help="results folder (repeatable)")
    parser.add_argument("--library", action="append", type=Path, default=[],
                        help="library to run the job over first (repeatable)")
    args = parser.parse_args(argv)
    print_machine(machine_info())
    rows = []
    with tempfile.TemporaryDirectory(prefix="wtsj-bench-report-") as scratch:
        outs = list(args.out)
        for k, library in enumerate(args.library or ([] if args.out else [ROOT / "data" / "sample"])):
            out = Path(scratch) / f"out{k}"
            _job(library, out)
            outs.append(out)
        for k, out in enumerate(outs):
            wall, disk_mb, built = _report(out, Path(scratch) / f"site{k}")
            rows.append([str(out) if k < len(args.out) else str(args.library[k - len(args.out)]),
                         built["sequences"], built["pairs"], f"{built['connections']:,}", built["featured"],
                         built["players"], f"{wall:.1f}", *(f"{built['stages'][s]:.1f}" for s in _STEPS),
                         built["files"], f"{built['megabytes']:.1f}", f"{disk_mb:.1f}"])
    print(table(["results", "sequences", "pairs", "connections", "in full", "players", "wtsj report s",
                 *(f"{s} s" for s in _STEPS), "files", "MB", "MB on disk"], rows))
    return 0


if __name__ == "__main__":
    sys.exit(main())
