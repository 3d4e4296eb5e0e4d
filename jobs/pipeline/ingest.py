"""Stage 1, ingest (map): library files -> the ``sequences`` rows (features, or the error)."""
from __future__ import annotations

from collections.abc import Iterator
from pathlib import Path

import pandas as pd

from wtsj_core.feature_file import FEATURE_SUFFIX, read_feature_file
from wtsj_core.mocap import FEATURE_DIM

from .schemas import SEQUENCES


def library_files(library: str | Path) -> list[tuple[str, Path]]:
    """List a library's sequences: motion files (AMC, BVH) and precomputed feature files (``.npy``).

    Parameters
    ----------
    library : str or Path
        Folder; motion files are found by :func:`wtsj_core.mocap.iter_library`, ``NAME.npy``
        files hold an ``(n_frames, 30)`` feature matrix (e.g. a synthetic library).

    Returns
    -------
    list of (str, Path)
        ``(seq_id, path)`` sorted by seq_id; seq_id is the file stem.

    Raises
    ------
    ValueError
        If two files share a seq_id.
    """
    from wtsj_core.mocap import iter_library

    files = dict(iter_library(library))
    for path in sorted(Path(library).rglob("*" + FEATURE_SUFFIX)):
        if path.stem in files:
            raise ValueError(f"duplicate sequence id {path.stem!r}: {files[path.stem]} and {path}")
        if not any(part.startswith(".") for part in path.relative_to(library).parts):
            files[path.stem] = path
    return sorted(files.items())


def list_library(spark, library: str | Path):
    """List a library's sequences as a DataFrame ``(seq_id, subject, source)``.

    Parameters
    ----------
    spark : pyspark.sql.SparkSession
    library : str or Path
        Library folder (see :func:`library_files`).

    Returns
    -------
    pyspark.sql.DataFrame
    """
    rows = [(seq_id, seq_id.split("_", 1)[0], str(path)) for seq_id, path in library_files(library)]
    return spark.createDataFrame(rows, "seq_id string, subject string, source string")


def load_sequence(seq_id: str, subject: str, source: str, run_id: str) -> dict:
    """Parse one file into a ``sequences`` row; a bad file becomes a row with status ``error``.

    Parameters
    ----------
    seq_id, subject, source : str
        Identity and path of the file.
    run_id : str
        The run that ingests it.

    Returns
    -------
    dict
        One row of the ``sequences`` schema.
    """
    from wtsj_core.mocap import MocapParseError, load_features

    row = {"seq_id": seq_id, "subject": subject, "source": source, "run_id": run_id}
    try:
        reader = read_feature_file if source.endswith(FEATURE_SUFFIX) else load_features
        features = reader(source)
        if len(features) == 0:
            raise ValueError("no frames")
    except (MocapParseError, ValueError, OSError) as exc:
        return _error_row(row, str(exc))
    except Exception as exc:  # anything else is still this file's problem, not the job's
        return _error_row(row, f"{type(exc).__name__}: {exc}")
    n, d = features.shape
    if d != FEATURE_DIM:
        return _error_row(row, f"{Path(source).name}: {d} features per frame, the library uses {FEATURE_DIM}")
    return row | {"n_frames": n, "dim": d, "features": features.reshape(-1), "status": "ok", "error": None}


def _error_row(row: dict, reason: str) -> dict:
    return row | {"n_frames": 0, "dim": 0, "features": None, "status": "error", "error": reason}


def ingest(files_df, run_id: str):
    """Parse every listed file in parallel (``mapInPandas``) into ``sequences`` rows.

    Parameters
    ----------
    files_df : pyspark.sql.DataFrame
        ``(seq_id, subject, source)`` as from :func:`list_library`.
    run_id : str
        Recorded on every row.

    Returns
    -------
    pyspark.sql.DataFrame
        Rows of the ``sequences`` schema; failures have status ``error`` and the reason.
    """

    def parse(batches: Iterator[pd.DataFrame]) -> Iterator[pd.DataFrame]:
        for batch in batches:
            rows = [load_sequence(r.seq_id, r.subject, r.source, run_id) for r in batch.itertuples()]
            yield pd.DataFrame(rows, columns=[c.split()[0] for c in SEQUENCES.split(", ")])

    return files_df.repartition(max(1, files_df.rdd.getNumPartitions())).mapInPandas(parse, SEQUENCES)
