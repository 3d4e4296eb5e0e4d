"""Stage 1, ingest (map): library files -> the ``sequences`` rows (features, or the error)."""
from __future__ import annotations

from collections.abc import Iterator
from pathlib import Path

import numpy as np
import pandas as pd

from jobs.runtime.config import IngestConfig
from jobs.results_folder.file_identity import recording_files, recording_identity
from jobs.results_folder.schemas import SEQUENCES, STATUS_ERROR, STATUS_OK, STATUS_REMOVED, column_names
from wtsj_core.feature_file import FEATURE_SUFFIX, read_feature_file
from wtsj_core.mocap import FEATURE_DIM

# What ingest adds when it also summarizes: each ok sequence's blocks, as parallel arrays (the
# references flattened, ``dim`` floats per block).
BLOCK_COLUMNS = "block_start array<int>, block_end array<int>, block_ref_index array<int>, block_refs array<float>"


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

    library = Path(library)
    paths = [path for _, path in iter_library(library)]
    paths += [path for path in sorted(library.rglob("*" + FEATURE_SUFFIX))
              if path.is_file() and not any(part.startswith(".") for part in path.relative_to(library).parts)]
    return sorted(sequence_ids(library, paths).items())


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
    from wtsj_core.mocap import MocapParseError, load_recording

    files = recording_files(source)
    own, *others = recording_identity(files)
    row = {"seq_id": seq_id, "version": int(version), "subject": subject, "source": source, "size": own.size,
           "mtime_ns": own.mtime_ns, "sha256": own.sha256, "other_files": [other._asdict() for other in others],
           "ingest_key": settings.key(), "source_frame_rate": None, "source_frames": None, "run_id": run_id}
    try:
        if source.endswith(FEATURE_SUFFIX):
            features = read_feature_file(source)
            source_rate, source_frames = settings.frame_rate, len(features)
        else:
            features, source_rate, source_frames = load_recording(  # from exactly the files identified
                source, files[1] if len(files) > 1 else None, frame_rate=settings.frame_rate,
                joint_map=dict(settings.joint_map), up=settings.up)
        if len(features) == 0:
            raise ValueError("no frames")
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


def ingest(files_df, run_id: str, settings: IngestConfig = IngestConfig(), delta: float | None = None):
    """Parse every listed file in parallel (``mapInPandas``) into ``sequences`` rows.

    Parameters
    ----------
    files_df : pyspark.sql.DataFrame
        ``(seq_id, version, subject, source)``: the files to ingest and the version each creates.
    run_id : str
        Recorded on every row.
    settings : jobs.runtime.config.IngestConfig, optional
        Library frame rate, up axis and joint map (:func:`load_sequence`).
    delta : float, optional
        Also summarize every ok sequence into blocks of this radius in the same pass, while its
        features are at hand: the rows then carry :data:`BLOCK_COLUMNS` too (null on errors),
        which :func:`jobs.pipeline.summarize.blocks_of_ingested` turns into ``blocks`` rows.

    Returns
    -------
    pyspark.sql.DataFrame
        Rows of the ``sequences`` schema; failures have status ``error`` and the reason.
    """
    columns = column_names(SEQUENCES)
    schema = SEQUENCES if delta is None else f"{SEQUENCES}, {BLOCK_COLUMNS}"

    def parse(batches: Iterator[pd.DataFrame]) -> Iterator[pd.DataFrame]:
        for batch in batches:
            rows = [load_sequence(r.seq_id, r.version, r.subject, r.source, run_id, settings) for r in batch.itertuples()]
            frame = pd.DataFrame(rows, columns=columns)
            yield frame if delta is None else _with_blocks(frame, delta)

    return files_df.repartition(max(1, files_df.rdd.getNumPartitions())).mapInPandas(parse, schema)


def _with_blocks(frame: pd.DataFrame, delta: float) -> pd.DataFrame:
    # The blocks of each ok row, from its features exactly as stored (float32), as
    # jobs.pipeline.summarize.summarize_sequences computes them from the table.
    from wtsj_core import summarize

    from .summarize import features_of

    made = {name: [None] * len(frame) for name in column_names(BLOCK_COLUMNS)}
    for k, row in enumerate(frame.itertuples()):
        if row.status != STATUS_OK:
            continue
        summary = summarize(features_of(row), delta)
        made["block_start"][k] = summary.start.astype(np.int32)
        made["block_end"][k] = summary.end.astype(np.int32)
        made["block_ref_index"][k] = summary.ref_index.astype(np.int32)
        made["block_refs"][k] = summary.refs.astype(np.float32).reshape(-1)
    return frame.assign(**made)
