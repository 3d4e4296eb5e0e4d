"""Run the all-pairs job and stop at one stage boundary, so a test can kill it there.

``python -m tests.fault_runner --point POINT --marker FILE --library DIR --out DIR`` runs the job in
local mode; when the run passes ``POINT`` (one of ``jobs.pipeline.run.CHECKPOINTS``) it writes
``FILE`` and waits to be killed. The pause lives here, in the tests, not in the job.
"""
from __future__ import annotations

import argparse
import sys
import time
from pathlib import Path

from jobs.config import load_config
from jobs.pipeline.run import CHECKPOINTS, run_all_pairs
from jobs.session import build_session

_PAUSE_LIMIT = 600.0  # seconds; the test kills the process long before this


def main(argv=None) -> int:
    parser = argparse.ArgumentParser(prog="python -m tests.fault_runner")
    parser.add_argument("--point", required=True, choices=CHECKPOINTS)
    parser.add_argument("--marker", type=Path, required=True)
    parser.add_argument("--library", type=Path, required=True)
    parser.add_argument("--out", type=Path, required=True)
    args = parser.parse_args(argv)
    config = load_config(None, library=args.library, out=args.out, partitions=2)
    spark = build_session("local[1]", conf={"spark.sql.shuffle.partitions": 2})

    def pause_at(point: str) -> None:
        if point == args.point:
            args.marker.write_text(point)
            deadline = time.monotonic() + _PAUSE_LIMIT
            while time.monotonic() < deadline:
                time.sleep(0.2)
            raise SystemExit(f"fault_runner: nobody killed the job at {point}")

    run_all_pairs(spark, config, checkpoint=pause_at)
    return 0


if __name__ == "__main__":
    sys.exit(main())
