"""Run the all-pairs job and stop it at one point, so a test can kill it there.

``python -m tests.fault_runner --point POINT --marker FILE --library DIR --out DIR`` runs the job in
local mode. ``POINT`` is one of ``jobs.pipeline.run.CHECKPOINTS`` (the run writes ``FILE`` when it
passes the point and waits there to be killed), or ``during-append:TABLE``: when the run is about
to append to ``TABLE``, a watcher thread waits for the first new data file of that append to
appear in the table's folder and then kills this process group at once (``SIGKILL``), while the
append's Spark job is still writing and before its commit. The pause lives here, not in the job.
"""
from __future__ import annotations

import argparse
import os
import signal
import sys
import threading
import time
from pathlib import Path

from jobs.cli.all_pairs import session_conf
from jobs.runtime.config import load_config
from jobs.pipeline.run import APPENDS, CHECKPOINTS, run_all_pairs
from jobs.runtime.session import build_session
from jobs.runtime.storage import folder_argument, is_object_store, use_settings

_PAUSE_LIMIT = 600.0  # seconds; the test kills the process long before this
DURING = tuple(f"during-append:{table}" for table in APPENDS)


def _data_files(folder: Path) -> set:
    return set(folder.glob("*.parquet")) | set(folder.glob("*/*.parquet"))


def _kill_when_a_file_appears(folder: Path, marker: Path) -> None:
    before = _data_files(folder)
    deadline = time.monotonic() + _PAUSE_LIMIT
    while time.monotonic() < deadline:
        if _data_files(folder) - before:
            marker.write_text("during")
            os.killpg(os.getpgid(0), signal.SIGKILL)
        time.sleep(0.002)


def main(argv=None) -> int:
    parser = argparse.ArgumentParser(prog="python -m tests.fault_runner")
    parser.add_argument("--point", required=True, choices=CHECKPOINTS + DURING)
    parser.add_argument("--marker", type=Path, required=True)
    parser.add_argument("--library", type=folder_argument, required=True)
    parser.add_argument("--out", type=folder_argument, required=True)
    parser.add_argument("--config", type=Path, help="for the [storage] section of a run on S3")
    parser.add_argument("--partitions", type=int, default=3)
    args = parser.parse_args(argv)
    config = load_config(args.config, library=args.library, out=args.out, partitions=args.partitions)
    use_settings(config.storage)
    object_store = is_object_store(config.out) or is_object_store(config.library)
    spark = build_session("local[1]", conf={**session_conf(config), "spark.sql.shuffle.partitions": args.partitions,
                                            "spark.default.parallelism": args.partitions},
                          object_store=object_store)
    during = args.point.startswith("during-append:")
    table = args.point.split(":", 1)[1] if during else None

    def pause_at(point: str) -> None:
        if during and point == f"before-append:{table}":
            watcher = threading.Thread(target=_kill_when_a_file_appears,
                                       args=(args.out / table, args.marker), daemon=True)
            watcher.start()
        elif point == args.point:
            args.marker.write_text(point)
            deadline = time.monotonic() + _PAUSE_LIMIT
            while time.monotonic() < deadline:
                time.sleep(0.2)
            raise SystemExit(f"fault_runner: nobody killed the job at {point}")

    summary = run_all_pairs(spark, config, checkpoint=pause_at, log=lambda line: None)
    print(summary.status)
    return 0


if __name__ == "__main__":
    sys.exit(main())
