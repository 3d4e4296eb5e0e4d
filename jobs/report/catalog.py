"""What the report shows, read through the public results readers: run, library, connections.

Everything comes from :mod:`jobs.results` (so the report follows the results wherever they live,
a folder or an object store). Sequences are numbered in sorted id order; the report's files are
named by those numbers, which any sequence id (slashes, spaces) can be turned into.
"""
from __future__ import annotations

from dataclasses import dataclass
from pathlib import Path, PurePosixPath

import numpy as np
import pandas as pd

from jobs.results import RunParams, library_connections_arrow, read_table, resolve_run, run_table
from jobs.results_folder.schemas import STATUS_OK
from wtsj_core.mocap import MocapParseError, read_bvh_joint_names
from wtsj_core.mocap.frame_rate import mapping_rate

# Columns of Catalog.connections, one int array each, in this order.
CONNECTION_FIELDS = ("a", "b", "a_start", "a_end", "b_start", "b_end", "family", "representative")
_RUN_COUNTS = ("sequences_total", "sequences_new", "sequences_error", "pairs_considered", "pairs_after_grid",
               "pairs_after_filter", "pairs_refined", "connectable_pairs", "connections")


@dataclass(frozen=True)
class Catalog:
    """The results of one parameter set, as the report shows them.

    Attributes
    ----------
    params : RunParams
        The parameter set.
    run : dict
        The latest finished run of it: parameters, counts at every pruning step, stages.
    earlier_runs : int
        Finished runs before it with the same parameters (incremental runs of one library).
    sequences : list of dict
        The joined sequences in sorted id order (``index`` = position): ``id``, ``frames`` at
        the library rate, ``seconds``, ``source``, ``format``, ``rig``, ``source_frame_rate``,
        ``source_frames``, and ``file_ratio``, ``file_last`` that map library frames to the file's own
        frames (:func:`wtsj_core.mocap.source_frames`: ``rint(frame * file_ratio)`` clipped to
        ``[0, file_last]``).
    quarantined : list of dict
        Sequences whose current version is not in the library: ``id``, ``status``, ``error``,
        ``source``.
    connections : dict of str to ndarray
        :data:`CONNECTION_FIELDS`: sequence numbers ``a < b`` (as the job writes ``seq_a < seq_b``)
        and the intervals (A's first),
        sorted by ``a, b, a_start, a_end, b_start, b_end``.
    """

    params: RunParams
    run: dict
    earlier_runs: int
    sequences: list
    quarantined: list
    connections: dict

    @property
    def n_sequences(self) -> int:
        """Number of joined sequences."""
        return len(self.sequences)


def read_catalog(out, eps=None, l=None, delta=None) -> Catalog:
    """Read what the report shows of a results folder.

    Parameters
    ----------
    out : str or Path
        Results folder (a path or an ``s3a://`` URI).
    eps, l, delta : optional
        Parameter set (default: the latest finished run's).

    Returns
    -------
    Catalog

    Raises
    ------
    QueryError
        Missing results or no such parameter set.
    """
    params = resolve_run(out, eps, l, delta)
    runs = run_table(out)
    done = runs[runs.run_id.isin(params.run_ids) & (runs.status == "done")]
    run = _run_record(done.iloc[-1].to_dict())
    ids = sorted(params.library)
    recorded = read_table(out, "sequences", columns=["seq_id", "version", "source", "other_files", "n_frames", "run_id"],
                          filters=[("run_id", "in", sorted(params.state.done_runs))])
    recorded = recorded.drop_duplicates(["seq_id", "version"]).set_index(["seq_id", "version"]).sort_index()
    sequences = _sequences(params, ids, recorded)
    current = params.state.current
    quarantined = []
    bad = current[current.status != STATUS_OK]
    if len(bad):
        sources = {str(s): recorded.loc[(s, int(v))].source for s, v in zip(bad.index, bad.version)
                   if (s, int(v)) in recorded.index}
        for seq_id, row in bad.sort_index().iterrows():
            quarantined.append({"id": str(seq_id), "status": str(row.status),
                                "error": "" if row.error is None or row.error != row.error else str(row.error),
                                "source": sources.get(str(seq_id)) or ""})
    return Catalog(params, run, len(done) - 1, sequences, quarantined, _connections(out, params, ids))


def _run_record(row: dict) -> dict:
    record = {k: (None if v is None or (isinstance(v, float) and v != v) else v) for k, v in row.items()
              if k not in ("stages", "projection")}
    for key in ("started_at", "finished_at"):
        value = record.get(key)
        record[key] = str(value)[:19] if value is not None else None
    for key in _RUN_COUNTS + ("l", "grid_dims"):
        if record.get(key) is not None:
            record[key] = int(record[key])
    stages = row.get("stages")
    record["stages"] = [] if stages is None or isinstance(stages, float) else [
        {"stage": str(s["stage"]), "seconds": float(s["seconds"]), "rows_in": int(s["rows_in"]),
         "rows_out": int(s["rows_out"])} for s in stages]
    return record


def _sequences(params: RunParams, ids: list[str], recorded: pd.DataFrame) -> list[dict]:
    current = params.state.current
    rigs = _RigNames()
    sequences = []
    for index, seq_id in enumerate(ids):
        row = recorded.loc[(seq_id, int(params.library[seq_id]))]
        source = "" if row.source is None else str(row.source)
        rate = current.loc[seq_id].get("source_frame_rate")
        count = current.loc[seq_id].get("source_frames")
        rate = float(params.frame_rate) if rate is None or pd.isna(rate) else float(rate)
        count = None if count is None or pd.isna(count) else int(count)
        frames = int(row.n_frames)
        skeleton = [entry["path"] for entry in (row.other_files if row.other_files is not None else [])]
        sequences.append({
            "index": index, "id": seq_id, "frames": frames, "seconds": frames / float(params.frame_rate),
            "source": source, "format": PurePosixPath(source).suffix.lower().lstrip(".") or "npy",
            "rig": rigs.name(source, skeleton), "source_frame_rate": rate, "source_frames": count,
            "file_ratio": float(mapping_rate(rate, params.frame_rate)) / float(params.frame_rate),
            "file_last": max(count - 1, 0) if count is not None else None,
        })
    return sequences


class _RigNames:
    """Short names of rigs: an AMC file's ASF, or a BVH hierarchy numbered by its joint names."""

    def __init__(self) -> None:
        self.bvh: dict[tuple, str] = {}

    def name(self, source: str, skeleton: list[str]) -> str:
        suffix = PurePosixPath(source).suffix.lower()
        if suffix == ".amc":
            return f"ASF {PurePosixPath(skeleton[0]).name}" if skeleton else "ASF"
        if suffix != ".bvh":
            return "features"
        if "://" in source or not Path(source).is_file():
            return "BVH"
        try:
            joints = read_bvh_joint_names(source)
        except (OSError, MocapParseError):
            return "BVH (file unreadable now)"
        if joints not in self.bvh:
            self.bvh[joints] = f"BVH rig {len(self.bvh) + 1} ({len(joints)} joints, root {joints[0]})"
        return self.bvh[joints]


def _connections(out, params: RunParams, ids: list[str]) -> dict[str, np.ndarray]:
    table = library_connections_arrow(out, params)
    position = pd.Series(np.arange(len(ids), dtype=np.int64), index=ids)
    frame = table.select(["seq_a", "seq_b", "a_start", "a_end", "b_start", "b_end", "family",
                          "representative"]).to_pandas()
    # The job writes each pair once with seq_a < seq_b, so a < b here too.
    data = {"a": position.reindex(frame.seq_a.astype(str)).to_numpy(dtype=np.int64),
            "b": position.reindex(frame.seq_b.astype(str)).to_numpy(dtype=np.int64),
            **{k: frame[k].to_numpy(dtype=np.int64) for k in ("a_start", "a_end", "b_start", "b_end", "family")},
            "representative": frame.representative.to_numpy(dtype=bool).astype(np.int64)}
    order = np.lexsort([data[k] for k in reversed(CONNECTION_FIELDS[:6])])
    return {k: data[k][order] for k in CONNECTION_FIELDS}
