"""Stage 1, ingest (map): library files -> the ``sequences`` rows (features, or the error)."""
from __future__ import annotations

from collections.abc import Iterator
from pathlib import Path

import numpy as np
import pandas as pd
import pyarrow as pa

from jobs.runtime.config import IngestConfig
from jobs.runtime import s3
from jobs.runtime.storage import bucket_and_key, current_settings, is_object_store, listing_prefix, use_settings
from jobs.results_folder.file_identity import (FileIdentity, file_stat, object_stat, recording_files,
                                               recording_identity)
from jobs.results_folder.schemas import BLOCKS, SEQUENCES, STATUS_ERROR, STATUS_OK, STATUS_REMOVED, column_names
from wtsj_core.feature_file import FEATURE_SUFFIX, read_feature_file
from wtsj_core.mocap import FEATURE_DIM

from .task_files import TASK_FILES



def library_files(library: str | Path) -> list[tuple[str, Path]]:
    """List a library's sequences: motion files (AMC, BVH) and precomputed feature files (``.npy``).

    Parameters
    ----------
    library : str or Path
        Folder; motion files are those of :func:`wtsj_core.mocap.iter_library`, ``NAME.npy``
        files hold an ``(n_frames, 30)`` feature matrix (e.g. a synthetic library).

    Returns
    -------
    list of (str, Path)
        ``(seq_id, path)`` sorted by seq_id, named by :func:`wtsj_core.mocap.sequence_ids`:
        the path relative to the library without its suffix.
    """
    from wtsj_core.mocap import iter_library, sequence_ids

    if is_object_store(library):
        return [(seq_id, uri) for seq_id, (uri, _) in object_library(library).items()]
    library = Path(library)
    paths = [path for _, path in iter_library(library)]
    paths += [path for path in sorted(library.rglob("*" + FEATURE_SUFFIX))
              if path.is_file() and not any(part.startswith(".") for part in path.relative_to(library).parts)]
    return sorted(sequence_ids(library, paths).items())


def library_listing(library) -> tuple[dict, dict]:
    """The library as a run plans it: each sequence's file and that file's cheap identity.

    Parameters
    ----------
    library : str or Path
        Folder, or ``s3a://bucket/prefix``.

    Returns
    -------
    (dict, dict)
        ``seq_id -> source`` (a path, or an ``s3a://`` URI) and ``seq_id -> (size, mtime_ns)``; on
        S3 both come from one listing (``Last-Modified`` for the mtime).
    """
    if is_object_store(library):
        found = object_library(library)
        return {s: uri for s, (uri, _) in found.items()}, {s: stat for s, (_, stat) in found.items()}
    listed = {seq_id: str(path) for seq_id, path in library_files(library)}
    return listed, {seq_id: file_stat(path) for seq_id, path in listed.items()}


def object_library(library: str) -> dict[str, tuple[str, tuple[int, int]]]:
    """List a library on S3 as :func:`library_files` lists a folder (same suffixes, ids and hidden names).

    Parameters
    ----------
    library : str
        ``s3a://bucket/prefix``.

    Returns
    -------
    dict
        ``seq_id -> (s3a:// URI, (size, mtime_ns))``, sorted by id.

    Raises
    ------
    FileNotFoundError
        If nothing is stored under the prefix (no such library).
    """
    from pathlib import PurePosixPath

    from wtsj_core.mocap import MOTION_SUFFIXES, sequence_ids

    bucket, prefix = bucket_and_key(library)
    listed = s3.list_objects(current_settings(), *listing_prefix(library))
    if not listed:
        raise FileNotFoundError(f"motion library not found: nothing is stored under {library}/")
    root = PurePosixPath("/", prefix)
    stats, keys = {}, []
    for item in listed:
        path = PurePosixPath("/", item.key)
        if any(part.startswith(".") for part in path.relative_to(root).parts):
            continue
        if path.suffix.lower() in MOTION_SUFFIXES or item.key.endswith(FEATURE_SUFFIX):
            keys.append(path)
            stats[path] = object_stat(item)
    named = sequence_ids(root, keys)
    return {seq_id: (f"s3a://{bucket}{path}", stats[path]) for seq_id, path in sorted(named.items())}


def subject_of(seq_id: str) -> str:
    """The subject of a sequence id: its file name up to the first ``_`` (CMU ``NN_MM`` naming)."""
    return seq_id.rsplit("/", 1)[-1].split("_", 1)[0]


def load_sequence(seq_id: str, version: int, subject: str, source: str, run_id: str,
                  settings: IngestConfig = IngestConfig()) -> dict:
    """Parse one file into a ``sequences`` row; a bad file becomes a row with status ``error``.

    Parameters
    ----------
    seq_id, subject, source : str
        Identity and path of the file.
    version : int
        The sequence version this ingest creates.
    run_id : str
        The run that ingests it.
    settings : jobs.runtime.config.IngestConfig, optional
        Library frame rate, up axis and joint map.

    Returns
    -------
    dict
        One row of the ``sequences`` schema. Motion files are resampled to
        ``settings.frame_rate``; feature files (``.npy``) are taken to be at it already.
        ``size``, ``mtime_ns`` and ``sha256`` describe the file as it was read, ``other_files``
        the other files of the recording (an AMC file's ASF), and ``ingest_key`` the settings:
        the next run re-ingests the recording when any of them changes.
    """
    if is_object_store(source):
        return _load_object_sequence(seq_id, version, subject, source, run_id, settings)
    files = recording_files(source)
    return _parse_sequence(seq_id, version, subject, source, run_id, settings, files, recording_identity(files))


def _load_object_sequence(seq_id, version, subject, source, run_id, settings) -> dict:
    # The recording's objects are read into a temporary folder, under their own names, and parsed
    # there; their identity is that of the bytes read.
    import hashlib
    import tempfile

    try:
        files = recording_files(source)
    except s3.StoreError as exc:
        files = (source,)
        failure = str(exc)
    else:
        failure = None
    with tempfile.TemporaryDirectory(prefix="wtsj-object-") as folder:
        local, identity = [], []
        for k, uri in enumerate(files):
            target = Path(folder) / str(k) / uri.rsplit("/", 1)[-1]
            target.parent.mkdir()
            try:
                found = None if failure else s3.get_object(current_settings(), *bucket_and_key(uri))
            except s3.StoreError as exc:
                found, failure = None, str(exc)
            if found is None:
                identity.append(FileIdentity(uri, -1, -1, None))
                failure = failure or f"{uri}: no such object"
                continue
            target.write_bytes(found[0])
            size, mtime_ns = object_stat(found[1])
            identity.append(FileIdentity(uri, size, mtime_ns, hashlib.sha256(found[0]).hexdigest()))
            local.append(str(target))
        row = _parse_sequence(seq_id, version, subject, source, run_id, settings, files, tuple(identity),
                              local=None if failure else local, failure=failure)
    if row["error"]:  # name the objects, not the temporary copies
        for k, uri in enumerate(files):
            row["error"] = row["error"].replace(str(Path(folder) / str(k) / uri.rsplit("/", 1)[-1]), uri)
    return row


def _parse_sequence(seq_id, version, subject, source, run_id, settings, files, identity, local=None,
                    failure=None) -> dict:
    from wtsj_core.mocap import MocapParseError, load_recording
    from wtsj_core.transitions import check_frame_count

    own, *others = identity
    read = list(files) if local is None else local
    row = {"seq_id": seq_id, "version": int(version), "subject": subject, "source": source, "size": own.size,
           "mtime_ns": own.mtime_ns, "sha256": own.sha256, "other_files": [other._asdict() for other in others],
           "ingest_key": settings.key(), "source_frame_rate": None, "source_frames": None, "run_id": run_id}
    if failure is not None:
        return _error_row(row, failure)
    try:
        if source.endswith(FEATURE_SUFFIX):
            features = read_feature_file(read[0])
            source_rate, source_frames = settings.frame_rate, len(features)
        else:
            features, source_rate, source_frames = load_recording(  # from exactly the files identified
                read[0], read[1] if len(read) > 1 else None, frame_rate=settings.frame_rate,
                joint_map=dict(settings.joint_map), up=settings.up)
        if len(features) == 0:
            raise ValueError("no frames")
        check_frame_count(len(features), Path(source).name)
    except (MocapParseError, ValueError, OSError) as exc:
        return _error_row(row, str(exc))
    except Exception as exc:  # anything else is still this file's problem, not the job's
        return _error_row(row, f"{type(exc).__name__}: {exc}")
    row |= {"source_frame_rate": float(source_rate), "source_frames": int(source_frames)}
    n, d = features.shape
    if d != FEATURE_DIM:
        return _error_row(row, f"{Path(source).name}: {d} features per frame, the library uses {FEATURE_DIM}")
    return row | {"n_frames": n, "dim": d, "features": features.reshape(-1), "status": STATUS_OK, "error": None}


def removed_row(seq_id: str, version: int, source: str, run_id: str) -> tuple:
    """A ``sequences`` row saying that the file of ``seq_id`` is gone from the library."""
    return (seq_id, int(version), subject_of(seq_id), source, -1, -1, None, [], None, None, None, 0, 0, None,
            STATUS_REMOVED, "file removed from the library", run_id)


def _error_row(row: dict, reason: str) -> dict:
    return row | {"n_frames": 0, "dim": 0, "features": None, "status": STATUS_ERROR, "error": reason}


def ingest(files_df, run_id: str, settings: IngestConfig = IngestConfig(), storage: s3.S3Settings | None = None):
    """Parse every listed file in parallel (``mapInPandas``) into ``sequences`` rows, as a DataFrame.

    The job itself has its tasks write the rows (:func:`ingest_files`); this is the same parse
    handed to Spark, for reading a library without a results folder.

    Parameters
    ----------
    files_df : pyspark.sql.DataFrame
        ``(seq_id, version, subject, source)``: the files to ingest and the version each creates.
    run_id : str
        Recorded on every row.
    settings : jobs.runtime.config.IngestConfig, optional
        Library frame rate, up axis and joint map (:func:`load_sequence`).
    storage : jobs.runtime.s3.S3Settings, optional
        Where the S3 API answers, for a library on S3 (the executors read the bytes themselves).

    Returns
    -------
    pyspark.sql.DataFrame
        Rows of the ``sequences`` schema; failures have status ``error`` and the reason.
    """
    columns = column_names(SEQUENCES)

    def parse(batches: Iterator[pd.DataFrame]) -> Iterator[pd.DataFrame]:
        if storage is not None:
            use_settings(storage)
        for batch in batches:
            rows = [load_sequence(r.seq_id, r.version, r.subject, r.source, run_id, settings) for r in batch.itertuples()]
            yield pd.DataFrame(rows, columns=columns)

    # One partition per core, without turning the frame into an RDD to count its partitions (a second).
    cores = files_df.sparkSession.sparkContext.defaultParallelism
    return files_df.repartition(max(1, cores)).mapInPandas(parse, SEQUENCES)


# One row per data file an ingest task wrote: the table it belongs to, and its Delta ``add`` fields.
INGEST_FILES = f"table string, {TASK_FILES}"


def ingest_files(files_df, out, run_id: str, settings: IngestConfig = IngestConfig(), delta: float | None = None,
                 storage: s3.S3Settings | None = None):
    """Parse every listed file in parallel; each task writes its rows as data files of the tables.

    Each task parses its files (:func:`load_sequence`) and writes their ``sequences`` rows, and
    with ``delta`` the ``blocks`` of its ok sequences, as one Parquet file per table into the
    results folder's table folders (:func:`jobs.pipeline.task_files.write_task_file`). Nothing is
    committed: the rows become visible once the driver commits the files
    (:func:`jobs.pipeline.task_files.commit_task_files`); a file no commit names is invisible.

    Parameters
    ----------
    files_df : pyspark.sql.DataFrame
        ``(seq_id, version, subject, source)``: the files to ingest and the version each creates.
    out : str or Path
        Results folder.
    run_id : str
        Recorded on every row.
    settings : jobs.runtime.config.IngestConfig, optional
        Library frame rate, up axis and joint map.
    delta : float, optional
        Also summarize every ok sequence into blocks of this radius, from its features exactly
        as stored (float32), as :func:`jobs.pipeline.summarize.summarize_sequences` does.
    storage : jobs.runtime.s3.S3Settings, optional
        Where the S3 API answers, for a library or a results folder on S3.

    Returns
    -------
    pyspark.sql.DataFrame
        :data:`INGEST_FILES` rows, one per file written; an action runs the tasks.
    """
    from jobs.runtime.storage import delta_location

    from .local_rows import local_arrow
    from .tables import stats_columns
    from .task_files import arrow_schema, write_task_file

    columns = column_names(SEQUENCES)
    sequences_schema, blocks_schema = local_arrow([], SEQUENCES).schema, local_arrow([], BLOCKS).schema
    targets = {name: (delta_location(out, name)[0], stats_columns(name)) for name in ("sequences", "blocks")}
    file_schema = arrow_schema(INGEST_FILES)

    def parse(batches: Iterator) -> Iterator:
        if storage is not None:
            use_settings(storage)
        for batch in batches:
            rows = [load_sequence(r["seq_id"], r["version"], r["subject"], r["source"], run_id, settings)
                    for r in batch.to_pylist()]
            made = {"sequences": pa.Table.from_pandas(pd.DataFrame(rows, columns=columns), sequences_schema,
                                                      preserve_index=False)}
            if delta is not None:
                made["blocks"] = blocks_table(rows, delta, run_id, blocks_schema)
            written = [(name, *write_task_file(targets[name][0], table, targets[name][1], storage))
                       for name, table in made.items() if table.num_rows]
            yield pa.RecordBatch.from_pylist([dict(zip(file_schema.names, w)) for w in written], schema=file_schema)

    # One partition per core, without turning the frame into an RDD to count its partitions (a second).
    cores = files_df.sparkSession.sparkContext.defaultParallelism
    return files_df.repartition(max(1, cores)).mapInArrow(parse, INGEST_FILES)


def blocks_table(rows, delta: float, run_id: str, schema: pa.Schema) -> pa.Table:
    """The ``blocks`` rows of the ok ``sequences`` rows among ``rows`` (Alg. 5 on their stored features).

    Parameters
    ----------
    rows : sequence of dict
        ``sequences`` rows, as :func:`load_sequence` returns them.
    delta : float
        Block radius.
    run_id : str
        The run writing the blocks.
    schema : pyarrow.Schema
        The ``blocks`` table's Arrow schema.

    Returns
    -------
    pyarrow.Table
        One row per block, in sequence order then block order.
    """
    from wtsj_core import summarize

    parts = {name: [] for name in ("seq_id", "version", "block_idx", "start", "end", "ref_index", "ref")}
    for row in rows:
        if row["status"] != STATUS_OK:
            continue
        stored = np.asarray(row["features"], dtype=np.float32).reshape(int(row["n_frames"]), int(row["dim"]))
        made = summarize(stored, delta).to_columns()
        n = len(made["block_idx"])
        parts["seq_id"].append(np.full(n, row["seq_id"], dtype=object))
        parts["version"].append(np.full(n, row["version"], dtype=np.int32))
        for name in ("block_idx", "start", "end", "ref_index"):
            parts[name].append(made[name].astype(np.int32))
        parts["ref"].append(made["ref"])
    if not parts["seq_id"]:
        return schema.empty_table()
    refs = np.concatenate(parts["ref"])
    count = len(refs)
    width = refs.shape[1] if refs.ndim == 2 else 0
    arrays = {
        "seq_id": pa.array(np.concatenate(parts["seq_id"]), pa.string()),
        "version": pa.array(np.concatenate(parts["version"])),
        "delta": pa.array(np.full(count, float(delta))),
        **{name: pa.array(np.concatenate(parts[name])) for name in ("block_idx", "start", "end", "ref_index")},
        "ref": pa.ListArray.from_arrays(pa.array(np.arange(count + 1, dtype=np.int32) * width),
                                        pa.array(refs.reshape(-1), pa.float32())),
        "run_id": pa.array(np.full(count, run_id, dtype=object), pa.string()),
    }
    return pa.Table.from_arrays([arrays[name].cast(field.type) for name, field in zip(schema.names, schema)],
                                schema=schema)
