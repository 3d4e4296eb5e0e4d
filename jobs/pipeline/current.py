"""The current answer as plain Parquet: what :mod:`jobs.results` answers, for readers without Delta.

The Delta tables hold history (superseded versions, rows of aborted runs), which a plain Parquet
reader cannot tell apart. So after every finished run the job also writes the answer itself:

* ``OUT/_current/NAME/connections/part-0.parquet``: :func:`jobs.results.library_connections` of
  every parameter set with a finished run (columns ``eps``, ``l``, ``delta`` first);
* ``OUT/_current/NAME/sequences/part-0.parquet``: each sequence's current version with its status
  and error (:func:`jobs.results.library_state`).

A version is written whole, then made current in one atomic step, so a reader sees the answer
before a run or after it, never a mix:

* on a file system ``OUT/current`` is a symbolic link to ``_current/NAME``, replaced by a rename
  (``read_parquet('OUT/current/connections/*.parquet')``); ``OUT/current.json`` names it too;
* on S3 the pointer ``OUT/current.json`` is replaced by one PUT; it names the version's folders.

The version before the current one is kept, for readers still reading it; older ones are deleted.
"""
from __future__ import annotations

import json
import os
import shutil
import tempfile
import uuid
from datetime import datetime, timezone
from pathlib import Path

import numpy as np
import pyarrow as pa
import pyarrow.parquet as pq

from jobs.runtime import s3
from jobs.runtime.storage import bucket_and_key, current_settings, is_object_store, listing_prefix, parse_folder

CURRENT_LINK = "current"
POINTER = "current.json"
VERSIONS = "_current"
KEEP = 2  # versions kept: the current one and the one before it
_EMPTY_CONNECTIONS = [("eps", pa.float64()), ("l", pa.int32()), ("delta", pa.float64()), ("seq_a", pa.string()),
                      ("seq_b", pa.string()), ("a_start", pa.int32()), ("a_end", pa.int32()), ("b_start", pa.int32()),
                      ("b_end", pa.int32()), ("score", pa.int32()), ("time_scale", pa.float64()),
                      ("family", pa.int32()), ("representative", pa.bool_())]


def answer_tables(out) -> tuple[pa.Table, pa.Table, str]:
    """The current answer of ``out``, as :mod:`jobs.results` gives it.

    Parameters
    ----------
    out : str or Path
        Results folder with at least one finished run.

    Returns
    -------
    (pyarrow.Table, pyarrow.Table, str)
        Connections of every parameter set, sequences, and the latest finished run's id.
    """
    from jobs.results import library_connections_arrow, library_state, resolve_run

    done, as_of = _finished_runs(out)
    tables = []
    for eps, l, delta in sorted({(float(r.eps), int(r.l), float(r.delta)) for r in done.itertuples()}):
        rows = library_connections_arrow(out, resolve_run(out, eps, l, delta))
        n = rows.num_rows
        tables.append(rows.add_column(0, "delta", pa.array(np.full(n, delta)))
                      .add_column(0, "l", pa.array(np.full(n, l, dtype=np.int32)))
                      .add_column(0, "eps", pa.array(np.full(n, eps))))
    connections = (pa.concat_tables(tables) if tables
                   else pa.schema(_EMPTY_CONNECTIONS).empty_table())
    state = library_state(out).current.reset_index()
    return connections, pa.Table.from_pandas(state, preserve_index=False), as_of


def read_pointer(out) -> dict | None:
    """The pointer of ``out``'s current answer, or None if none was written yet.

    Parameters
    ----------
    out : str or Path
        Results folder.

    Returns
    -------
    dict or None
        ``version``, ``as_of`` (the latest finished run it holds), ``connections`` and ``sequences``
        (the folders of its Parquet files: absolute paths, or ``s3://`` URIs) and ``written_at``.
    """
    if is_object_store(out):
        bucket, key = bucket_and_key(out, POINTER)
        found = s3.get(current_settings(), bucket, key)
        text = None if found is None else found[0].decode("utf-8", errors="replace")
    else:
        try:
            text = (parse_folder(out) / POINTER).read_text(encoding="utf-8")
        except FileNotFoundError:
            text = None
    if text is None:
        return None
    try:
        pointer = json.loads(text)
        return pointer if isinstance(pointer, dict) and "version" in pointer else None
    except ValueError:
        return None


def publish_current(out) -> dict:
    """Write the current answer of ``out`` as a new version and make it current (one atomic step).

    Parameters
    ----------
    out : str or Path
        Results folder; the caller holds its lease.

    Returns
    -------
    dict
        The new pointer (see :func:`read_pointer`), with ``rows`` per table.
    """
    connections, sequences, as_of = answer_tables(out)
    name = f"{as_of or 'empty'}-{uuid.uuid4().hex[:8]}"
    staged = Path(tempfile.mkdtemp(prefix="wtsj-current-"))
    try:
        files = {}
        for table_name, table in (("connections", connections), ("sequences", sequences)):
            path = staged / table_name / "part-0.parquet"
            path.parent.mkdir(parents=True)
            # Without Arrow's own schema in the file, every reader sees plain UTF-8 strings.
            pq.write_table(table, path, compression="zstd", store_schema=False)
            files[table_name] = path
        pointer = {"format": "wtsj-current", "version": name, "as_of": as_of,
                   "written_at": datetime.now(timezone.utc).isoformat(),
                   "rows": {"connections": connections.num_rows, "sequences": sequences.num_rows}}
        if is_object_store(out):
            pointer = _publish_object(out, name, files, pointer)
        else:
            pointer = _publish_local(parse_folder(out).absolute(), name, staged, pointer)
    finally:
        shutil.rmtree(staged, ignore_errors=True)
    return pointer


def is_current(out) -> bool:
    """True if ``out``'s current answer holds its latest finished run (nothing to publish).

    Parameters
    ----------
    out : str or Path

    Returns
    -------
    bool
    """
    _, as_of = _finished_runs(out)
    if not as_of:
        return True
    pointer = read_pointer(out)
    return pointer is not None and pointer.get("as_of") == as_of


def _finished_runs(out):
    # The done runs (a done row, no aborted row) and the latest of them, as the readers order them.
    from jobs.results import read_table
    from jobs.results_folder.runs_log import done_run_ids
    from jobs.results_folder.schemas import RUN_DONE

    runs = read_table(out, "runs", columns=["run_id", "status", "eps", "l", "delta", "started_at", "finished_at"])
    done = runs[(runs.status == RUN_DONE) & runs.run_id.isin(list(done_run_ids(runs)))]
    if done.empty:
        return done, ""
    latest = done.assign(order=done.finished_at.fillna(done.started_at)).sort_values(["order", "run_id"])
    return done, str(latest.run_id.iloc[-1])


def _publish_local(out: Path, name: str, staged: Path, pointer: dict) -> dict:
    versions = out / VERSIONS
    versions.mkdir(exist_ok=True)
    target = versions / name
    shutil.copytree(staged, target)
    _fsync_tree(target)
    pointer = {**pointer, "connections": str(target / "connections"), "sequences": str(target / "sequences")}
    link = out / f".{CURRENT_LINK}.{uuid.uuid4().hex}"
    os.symlink(Path(VERSIONS) / name, link)
    os.replace(link, out / CURRENT_LINK)  # atomic: readers follow the old link or the new one
    tmp = out / f".{POINTER}.{uuid.uuid4().hex}"
    tmp.write_text(json.dumps(pointer) + "\n", encoding="utf-8")
    os.replace(tmp, out / POINTER)
    kept = {name, *_previous_local(versions, name)}
    for old in versions.iterdir():
        if old.name not in kept:
            shutil.rmtree(old, ignore_errors=True)
    return pointer


def _previous_local(versions: Path, name: str) -> list[str]:
    others = sorted((p for p in versions.iterdir() if p.name != name), key=lambda p: p.stat().st_mtime_ns)
    return [p.name for p in others[-(KEEP - 1):]] if KEEP > 1 else []


def _fsync_tree(folder: Path) -> None:
    for path in folder.rglob("*.parquet"):
        with open(path, "rb") as handle:
            os.fsync(handle.fileno())


def _publish_object(out, name: str, files: dict, pointer: dict) -> dict:
    settings = current_settings()
    bucket, _ = bucket_and_key(out)
    for table_name, path in files.items():
        _, key = bucket_and_key(out, VERSIONS, name, table_name, path.name)
        s3.client(settings).upload_file(str(path), bucket, key)
    folders = {t: f"s3://{bucket}/{bucket_and_key(out, VERSIONS, name, t)[1]}" for t in files}
    old = read_pointer(out)
    pointer = {**pointer, **folders}
    _, pointer_key = bucket_and_key(out, POINTER)
    s3.put(settings, bucket, pointer_key, (json.dumps(pointer) + "\n").encode())
    kept = {name} | ({old["version"]} if old and KEEP > 1 else set())
    _, prefix = listing_prefix(out, VERSIONS)
    stale = [item.key for item in s3.list_objects(settings, bucket, prefix)
             if item.key[len(prefix):].split("/")[0] not in kept]
    if stale:
        s3.delete(settings, bucket, stale)
    return pointer
