"""What a person sees running ``wtsj all-pairs`` from a terminal: a real pseudo-terminal, a real run.

By default: the Spark UI's address, the progress bar, one line per stage and the summary, and the
path of the log file that took Spark's own output (Ivy's report, log4j, the JVM's warnings);
``--verbose`` brings Spark's own lines back to the terminal. The same run has Spark's event log on,
so its per-stage shuffle bytes are checked against the event log's task totals.
"""
from __future__ import annotations

import json
import os
import pty
import re
import select
import shutil
import signal
import subprocess
import sys
import time
from pathlib import Path

import pytest

from jobs.results import read_table

from .mocap_helpers import REPO, SAMPLE

pytestmark = pytest.mark.processes  # real processes

WTSJ = Path(sys.executable).parent / "wtsj"
LOG4J_LINE = re.compile(r"^\d\d/\d\d/\d\d \d\d:\d\d:\d\d (TRACE|DEBUG|INFO|WARN|ERROR|FATAL) ", re.M)
IVY_REPORT = (":: resolving dependencies ::", "Ivy Default Cache set to", ":: loading settings ::",
              "modules in use", "artifacts copied")
SPARK_CHATTER = ("Using Spark's default log4j profile", "Setting default log level", "WARNING: Using incubator")
PROGRESS = re.compile(r"\[Stage \d+:[^\]\r\n]*\]")
STAGE_LINE = re.compile(r"^  [a-z][a-z +]*: \d+(\.\d+)? s, [\d,]+ in, [\d,]+ out\b.*$", re.M)


def in_terminal(argv: list, cwd: Path, timeout: float = 900) -> tuple[int, str]:
    """Run ``argv`` with a pseudo-terminal as stdin, stdout and stderr; return (status, screen text).

    The text has the terminal's CR LF line ends turned into LF; bare CRs (the progress bar) stay.
    """
    env = {k: v for k, v in os.environ.items() if not k.startswith("PYSPARK_GATEWAY")}
    env.update(COLUMNS="100", LINES="40", TERM="xterm")
    leader, follower = pty.openpty()
    proc = subprocess.Popen([str(a) for a in argv], stdin=follower, stdout=follower, stderr=follower, cwd=cwd,
                            env=env, start_new_session=True)
    os.close(follower)
    chunks, deadline = [], time.monotonic() + timeout
    try:
        while True:
            left = deadline - time.monotonic()
            if left <= 0:
                os.killpg(proc.pid, signal.SIGKILL)
                pytest.fail(f"{argv[1]} did not finish in {timeout} s:\n" + b"".join(chunks).decode(errors="replace"))
            ready, _, _ = select.select([leader], [], [], min(left, 5))
            if not ready:
                continue
            try:
                data = os.read(leader, 65536)
            except OSError:  # EIO: every process holding the terminal has closed it
                break
            if not data:
                break
            chunks.append(data)
    finally:
        os.close(leader)
    status = proc.wait(timeout=120)
    return status, b"".join(chunks).decode(errors="replace").replace("\r\n", "\n")


def screen_lines(text: str) -> list[str]:
    """The lines as the terminal leaves them: a bare CR returns to column 0 and the next text
    overwrites; lines still holding a progress bar are left out."""
    lines = []
    for raw in text.split("\n"):
        shown = ""
        for piece in raw.split("\r"):
            shown = piece + shown[len(piece):]
        if shown.strip() and not shown.startswith("[Stage "):
            lines.append(shown.rstrip())
    return lines


@pytest.fixture(scope="module")
def quiet_run(tmp_path_factory):
    """``wtsj all-pairs`` on the bundled sample from a terminal, default options: (status, text, out)."""
    root = tmp_path_factory.mktemp("terminal")
    out, events = root / "out", root / "events"
    events.mkdir()
    config = (REPO / "conf" / "default.toml").read_text().replace(
        '"spark.driver.memory" = "4g"', '"spark.driver.memory" = "2g"\n"spark.eventLog.enabled" = true\n'
        f'"spark.eventLog.compress" = false\n"spark.eventLog.dir" = "{events.as_uri()}"')
    (root / "events.toml").write_text(config)
    status, text = in_terminal([WTSJ, "all-pairs", "--config", root / "events.toml", "--library", SAMPLE,
                                "--out", out], root)
    yield status, text, out
    for line in screen_lines(text):
        if line.startswith("Spark's log: "):
            shutil.rmtree(Path(line.split(": ", 1)[1]).parent, ignore_errors=True)


def test_a_terminal_run_shows_the_ui_progress_stages_and_summary_and_nothing_of_spark(quiet_run):
    status, text, _ = quiet_run
    assert status == 0, text
    for chatter in IVY_REPORT + SPARK_CHATTER:
        assert chatter not in text, f"{chatter!r} on the terminal:\n{text}"
    assert not LOG4J_LINE.search(text), text
    lines = screen_lines(text)
    assert any(re.fullmatch(r"Spark UI: https?://\S+", line) for line in lines), text
    assert PROGRESS.search(text), "no progress bar:\n" + text
    assert {"plan", "filter + join + write"} <= {m.group(0).split(":")[0].strip() for m in STAGE_LINE.finditer("\n".join(lines))}, text
    assert any(re.fullmatch(r"run \S+: done", line) for line in lines), text
    assert any(line.startswith("  connectable pairs: ") for line in lines), text
    # Nothing else: every line is one of the product's own.
    own = re.compile(r"(Spark UI: |Spark's log: |library |run |  \S).*")
    assert [line for line in lines if not own.fullmatch(line)] == [], text


def test_spark_s_own_output_is_in_the_log_file_whose_path_is_printed(quiet_run):
    status, text, _ = quiet_run
    paths = [line.split(": ", 1)[1] for line in screen_lines(text) if line.startswith("Spark's log: ")]
    assert len(paths) == 1, text
    log = Path(paths[0]).read_text(errors="replace")
    assert ":: resolving dependencies ::" in log  # Ivy's report, kept where a person can look it up
    assert LOG4J_LINE.search(log), log[-3000:]


def test_verbose_brings_spark_s_lines_back_to_the_terminal(quiet_run, tmp_path):
    _, _, out = quiet_run
    status, text = in_terminal([WTSJ, "all-pairs", "--verbose", "--library", SAMPLE, "--out", out], tmp_path)
    assert status == 0, text
    assert ":: resolving dependencies ::" in text, text
    assert LOG4J_LINE.search(text), text
    assert "Spark's log: " not in text
    assert any(re.fullmatch(r"run \S+: nothing new", line) for line in screen_lines(text)), text


def _event_log_shuffle(folder: Path) -> tuple[int, int]:
    """Shuffle bytes (read, written) summed over every finished task of the event logs in ``folder``."""
    read = write = 0
    for log in (p for p in folder.rglob("*") if p.is_file() and not p.name.startswith(("appstatus", "."))):
        for line in log.read_text().splitlines():
            event = json.loads(line)
            if event.get("Event") != "SparkListenerTaskEnd" or "Task Metrics" not in event:
                continue
            metrics = event["Task Metrics"]
            shuffle_read = metrics.get("Shuffle Read Metrics", {})
            read += shuffle_read.get("Remote Bytes Read", 0) + shuffle_read.get("Local Bytes Read", 0)
            write += metrics.get("Shuffle Write Metrics", {}).get("Shuffle Bytes Written", 0)
    return read, write


def test_stage_shuffle_bytes_match_the_event_log_and_each_stage_line_is_printed(quiet_run):
    status, text, out = quiet_run
    assert status == 0, text
    stages = read_table(out, "runs", columns=["status", "stages"]).query("status == 'done'").stages.iloc[0]
    recorded = (sum(s["shuffle_read"] for s in stages), sum(s["shuffle_write"] for s in stages))
    assert recorded == _event_log_shuffle(out.parent / "events") and recorded[1] > 0
    shown = [m.group(0).split(":")[0].strip() for m in STAGE_LINE.finditer("\n".join(screen_lines(text)))]
    assert shown == [s["stage"] for s in stages] and all("shuffle" in m.group(0) for m in STAGE_LINE.finditer(text))
