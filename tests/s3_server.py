"""A real S3 server for tests and benchmarks: ``moto`` in server mode, its own process on 127.0.0.1.

Nothing is mocked in-process: the job, delta-rs, Spark's S3A connector and boto3 all talk HTTP to
it. The server's request log (one line per request) is kept, so a caller can count the requests a
run made by method (:meth:`S3Server.requests`).
"""
from __future__ import annotations

import os
import re
import signal
import socket
import subprocess
import sys
import tempfile
import time
import urllib.request
from contextlib import contextmanager
from pathlib import Path

# Credentials the server accepts (any will do); they reach the clients through the environment.
CREDENTIALS = {"AWS_ACCESS_KEY_ID": "wtsj-test", "AWS_SECRET_ACCESS_KEY": "wtsj-test-secret",
               "AWS_REGION": "us-east-1"}
_ANSI = re.compile(r"\x1b\[[0-9;]*m")  # werkzeug colours the lines of failed requests
_REQUEST = re.compile(r'"(GET|PUT|POST|HEAD|DELETE) (\S+) HTTP/[\d.]+" (\d{3})')


def _free_port() -> int:
    with socket.socket() as probe:
        probe.bind(("127.0.0.1", 0))
        return probe.getsockname()[1]


class S3Server:
    """A running moto server: its endpoint, the environment its clients need, and its request log."""

    def __init__(self, process: subprocess.Popen, endpoint: str, log: Path):
        self.process = process
        self.endpoint = endpoint
        self.log = log

    def environment(self) -> dict:
        """``AWS_*`` variables for a client process: the endpoint and the test credentials."""
        return {**CREDENTIALS, "AWS_ENDPOINT_URL": self.endpoint}

    def client(self):
        """A boto3 S3 client of this server (path-style)."""
        import boto3
        from botocore.config import Config

        return boto3.client("s3", endpoint_url=self.endpoint, region_name=CREDENTIALS["AWS_REGION"],
                            aws_access_key_id=CREDENTIALS["AWS_ACCESS_KEY_ID"],
                            aws_secret_access_key=CREDENTIALS["AWS_SECRET_ACCESS_KEY"],
                            config=Config(s3={"addressing_style": "path"}))

    def bucket(self, name: str) -> str:
        """Create bucket ``name`` (if missing) and return it."""
        client = self.client()
        try:
            client.create_bucket(Bucket=name)
        except client.exceptions.BucketAlreadyOwnedByYou:
            pass
        return name

    def upload_folder(self, folder: Path, bucket: str, prefix: str) -> int:
        """Copy every file under ``folder`` to ``s3://bucket/prefix/...``; return how many."""
        client = self.client()
        count = 0
        for path in sorted(p for p in Path(folder).rglob("*") if p.is_file()):
            client.upload_file(str(path), bucket, f"{prefix}/{path.relative_to(folder).as_posix()}")
            count += 1
        return count

    def log_offset(self) -> int:
        """The request log's length now: pass it to :meth:`requests` to count what came after."""
        return self.log.stat().st_size

    def requests(self, since: int = 0) -> dict[str, int]:
        """Requests the server answered after log offset ``since``, by kind.

        Returns
        -------
        dict
            ``LIST`` (GET of a bucket with ``list-type``/``prefix``), ``GET``, ``PUT``, ``HEAD``,
            ``DELETE``, ``POST`` and ``total``.
        """
        with open(self.log, "rb") as handle:
            handle.seek(since)
            text = _ANSI.sub("", handle.read().decode("utf-8", errors="replace"))
        counts = {"LIST": 0, "GET": 0, "PUT": 0, "HEAD": 0, "DELETE": 0, "POST": 0}
        for method, target, _status in _REQUEST.findall(text):
            path, _, query = target.partition("?")
            is_list = method == "GET" and (path.strip("/").count("/") == 0 or "list-type" in query
                                           or "prefix=" in query)
            counts["LIST" if is_list else method] += 1
        counts["total"] = sum(counts.values())
        return counts


@contextmanager
def s3_server():
    """Start a moto S3 server on a free port of 127.0.0.1; always stop it.

    Yields
    ------
    S3Server
    """
    port = _free_port()
    log = Path(tempfile.mkdtemp(prefix="wtsj-moto-")) / "requests.log"
    with open(log, "wb") as sink:
        process = subprocess.Popen([sys.executable, "-m", "moto.server", "-H", "127.0.0.1", "-p", str(port)],
                                   stdout=sink, stderr=subprocess.STDOUT, start_new_session=True,
                                   env={**os.environ, "MOTO_ALLOW_NONEXISTENT_REGION": "true"})
    endpoint = f"http://127.0.0.1:{port}"
    try:
        deadline = time.monotonic() + 60
        while True:
            if process.poll() is not None:
                raise RuntimeError(f"the moto server exited at start: {log.read_text(errors='replace')[-500:]}")
            try:
                urllib.request.urlopen(f"{endpoint}/moto-api/", timeout=2).close()
                break
            except OSError:
                if time.monotonic() > deadline:
                    raise RuntimeError(f"the moto server did not answer on {endpoint} within 60 s") from None
                time.sleep(0.1)
        yield S3Server(process, endpoint, log)
    finally:
        if process.poll() is None:
            os.killpg(process.pid, signal.SIGTERM)
            try:
                process.wait(timeout=10)
            except subprocess.TimeoutExpired:
                os.killpg(process.pid, signal.SIGKILL)
                process.wait()
