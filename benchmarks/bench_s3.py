#!/usr/bin/env python3
"""What results on S3 cost: requests and seconds of a run, against a local folder: prints, never asserts.

::

    .venv/bin/python benchmarks/bench_s3.py [--library DIR ...] [--library-on-s3]

Starts a real S3 server (``moto`` in its own process on 127.0.0.1) and runs ``wtsj all-pairs`` as
a user would, in its own process, once into a local folder and once into ``s3a://`` on the
server, for each library (default: the bundled sample). The server's request log gives the
requests of the S3 run by kind (LIST, GET, PUT, HEAD, DELETE, POST): every client counts, Spark's
S3A connector, delta-rs and boto3 alike. ``--library-on-s3`` also uploads each library and runs
from ``s3a://`` (library and results both on the server). A moto server answers from memory on
this machine, so the seconds show the clients' cost of the S3 API, not a network's latency.
"""
from __future__ import annotations

import argparse
import os
import re
import subprocess
import sys
import tempfile
import time
import uuid
from pathlib import Path

ROOT = Path(__file__).resolve().parents[1]
if str(ROOT) not in sys.path:
    sys.path.insert(0, str(ROOT))

from benchmarks.common import machine_info, print_machine, table  # noqa: E402
from jobs.runtime.config import DEFAULT_CONFIG  # noqa: E402
from tests.s3_server import s3_server  # noqa: E402

KINDS = ("LIST", "GET", "PUT", "HEAD", "DELETE", "POST", "total")


def _run(argv, env) -> tuple[float, str]:
    began = time.perf_counter()
    done = subprocess.run([sys.executable, "-m", "jobs.cli", "all-pairs", *map(str, argv)], cwd=ROOT, env=env,
                          capture_output=True, text=True)
    seconds = time.perf_counter() - began
    if done.returncode != 0:
        raise SystemExit(f"bench_s3: the run failed ({done.returncode}): {done.stderr.strip()[-500:]}")
    found = re.search(r"connections: (\d+)", done.stdout)
    return seconds, found.group(1) if found else "?"


def main(argv=None) -> int:
    parser = argparse.ArgumentParser(description=__doc__.split("\n\n")[0])
    parser.add_argument("--library", action="append", type=Path,
                        help="library folder (repeatable; default: the bundled sample)")
    parser.add_argument("--library-on-s3", action="store_true", help="also run with the library uploaded to S3")
    args = parser.parse_args(argv)
    libraries = args.library or [ROOT / "data" / "sample"]
    print_machine(machine_info())
    rows = []
    with s3_server() as server, tempfile.TemporaryDirectory(prefix="wtsj-bench-s3-") as scratch:
        bucket = server.bucket("wtsj-bench")
        config = Path(scratch) / "s3.toml"
        config.write_text(DEFAULT_CONFIG.read_text().replace('endpoint = ""', f'endpoint = "{server.endpoint}"')
                          .replace("path_style = false", "path_style = true"))
        env = {**os.environ, **server.environment()}
        env.pop("AWS_ENDPOINT_URL")
        for library in libraries:
            files = sum(1 for p in library.rglob("*") if p.is_file())
            local = Path(scratch) / f"out-{uuid.uuid4().hex[:6]}"
            seconds, conns = _run(["--config", config, "--library", library, "--out", local], env)
            rows.append([library.name, files, "local", "local", f"{seconds:.1f}", conns] + ["-"] * len(KINDS))
            cases = [("local", library)]
            if args.library_on_s3:
                prefix = f"library-{uuid.uuid4().hex[:6]}"
                server.upload_folder(library, bucket, prefix)
                cases.append(("s3", f"s3a://{bucket}/{prefix}"))
            for where, source in cases:
                out = f"s3a://{bucket}/out-{uuid.uuid4().hex[:6]}"
                offset = server.log_offset()
                seconds, conns = _run(["--config", config, "--library", source, "--out", out], env)
                counts = server.requests(offset)
                rows.append([library.name, files, where, "s3", f"{seconds:.1f}", conns]
                            + [str(counts[k]) for k in KINDS])
    print(table(["library", "files", "library on", "results on", "seconds", "connections", *KINDS], rows))
    return 0


if __name__ == "__main__":
    sys.exit(main())
