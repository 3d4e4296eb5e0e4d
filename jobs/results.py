"""Reading a results folder without Spark: tables, finished runs, sequences, connection rows.

Every read goes through the Delta log with delta-rs (``deltalake``), so files that a later commit
removed are never seen. What a reader sees is decided by the ``runs`` log, read first:

* a row counts only if its run is *done* (a ``done`` row and no ``aborted`` row): a run that died
  or failed part-way may have committed rows before it was rolled back;
* a sequence's *current* version is its latest version written by a done run; a file that changed
  is ingested again under the next version, a deleted file gets a ``removed`` version;
* a connection counts only if both its sequences are at the versions it was joined at.

So a run's whole change (new, changed and removed files with their connections) becomes visible
at once, when its ``done`` row is committed: no reader ever sees both the old and the new
connections of a changed file, or neither. Serving (queries, the online index) and the plots read
the tables through this module only.
"""
from __future__ import annotations

import difflib
from dataclasses import dataclass, replace
from pathlib import Path

import numpy as np
import pandas as pd

from jobs.results_folder.folder_format import FolderFormatError, check_folder
from jobs.results_folder.runs_log import current_versions, done_run_ids
from jobs.runtime import s3
from jobs.runtime.storage import current_settings, delta_location, is_object_store, listing_prefix, parse_folder
from jobs.results_folder.schemas import RUN_ABORTED, RUN_DONE, RUN_STARTED, STATUS_OK, STATUS_REMOVED
from wtsj_core import score_and_time_scale

# Query-side connection rows: the query's interval, the other sequence's, score and time scale.
ROW_COLUMNS = ["seq", "query_start", "query_end", "seq_start", "seq_end", "score", "time_scale"]
# The same intervals in the source files' own frame numbers (see add_file_frames).
FILE_COLUMNS = ["query_file_start", "query_file_end", "seq_file_start", "seq_file_end"]
# The connection's transition family within its pair, and whether it represents the family.
FAMILY_COLUMNS = ["family", "representative"]


class QueryError(Exception):
    """A query cannot be answered (no results, unknown sequence, no such run); one-line message."""


@dataclass(frozen=True)
class LibraryState:
    """Which runs count and which version of each sequence is current.

    Attributes
    ----------
    done_runs : frozenset of str
        Runs with a ``done`` row and no ``aborted`` row.
    current : pandas.DataFrame
        Indexed by ``seq_id``: ``version``, ``status``, ``error``, ``source_frame_rate`` and
        ``source_frames`` of each sequence's current version.
    """

    done_runs: frozenset
    current: pd.DataFrame

    def current_ok(self) -> dict[str, int]:
        """``seq_id -> version`` of the sequences whose current version parsed (status ok)."""
        ok = self.current[self.current.status == STATUS_OK]
        return {str(k): int(v) for k, v in ok.version.items()}


def library_state(out) -> LibraryState:
    """Read the runs log and the sequences' versions: what a reader of ``out`` sees now.

    Parameters
    ----------
    out : str or Path
        Results folder.

    Returns
    -------
    LibraryState
    """
    return _state_at(out, done_run_ids(read_table(out, "runs", columns=["run_id", "status"])))


_STATE_COLUMNS = ["version", "status", "error", "source_frame_rate", "source_frames"]


def _state_at(out, done: frozenset) -> LibraryState:
    if not done or not has_table(out, "sequences"):
        return LibraryState(done, pd.DataFrame({c: pd.Series(dtype=object) for c in _STATE_COLUMNS},
                                               index=pd.Index([], name="seq_id")))
    rows = read_table(out, "sequences", columns=["seq_id", *_STATE_COLUMNS, "run_id"],
                      filters=[("run_id", "in", sorted(done))])
    return LibraryState(done, current_versions(rows, done)[_STATE_COLUMNS])


@dataclass(frozen=True)
class RunParams:
    """The parameter set of a finished run, and the grid it used.

    Attributes
    ----------
    run_id : str
        The latest ``done`` run with these parameters.
    run_ids : tuple of str
        Every ``done`` run with these parameters (incremental runs add up to one library).
    eps, l, delta, method
        Join parameters.
    projection : numpy.ndarray or None
        ``(grid_dims, d)`` orthonormal rows of the grid of the latest of those runs that built one.
    state : LibraryState or None
        The runs and sequence versions the answer is read at (None for an in-memory library).
    library : dict or None
        ``seq_id -> version`` joined under these parameters at the current versions (read once by
        :func:`resolve_run`, so every read of one query sees the same library).
    frame_rate : float
        The library frame rate of the latest run: frames per second of every sequence.
    """

    run_id: str
    run_ids: tuple
    eps: float
    l: int
    delta: float
    method: str
    projection: np.ndarray | None
    state: LibraryState | None = None
    library: dict | None = None
    frame_rate: float = 120.0

    def label(self) -> str:
        """Describe the parameter set.

        Returns
        -------
        str
            ``"eps E, l L, delta D"``.
        """
        return f"eps {self.eps:g}, l {self.l}, delta {self.delta:g}"


def delta_table(out, name: str):
    """Open a results table with delta-rs.

    Parameters
    ----------
    out : str or Path
        Results folder.
    name : str
        Table name.

    Returns
    -------
    deltalake.DeltaTable

    Raises
    ------
    QueryError
        If ``out/name`` is not a Delta table.
    """
    from deltalake import DeltaTable

    if not has_table(out, name):
        raise QueryError(f"{out} has no {name} table yet: no run has written it (run `wtsj all-pairs`)")
    uri, options = delta_location(out, name)
    return DeltaTable(uri, storage_options=options)


def has_table(out, name: str) -> bool:
    """True if ``out/name`` is a Delta table with at least one commit.

    A folder whose first append was killed holds data files, perhaps an empty ``_delta_log``, and
    no commit: no table yet.
    """
    if is_object_store(out):
        listed = s3.list_objects(current_settings(), *listing_prefix(out, name, "_delta_log"), limit=100)
        return any(item.key.endswith((".json", "_last_checkpoint")) for item in listed)
    log = parse_folder(out) / name / "_delta_log"
    return log.is_dir() and any(log.glob("*.json"))


def read_arrow(out, name: str, columns=None, filters=None):
    """Read a results table through its Delta log (delta-rs, DataFusion engine) as Arrow.

    Parameters
    ----------
    out : str or Path
        Results folder.
    name : str
        Table name (``sequences``, ``blocks``, ``connections``, ``joined``, ``runs``).
    columns : list of str, optional
        Columns to read (default all).
    filters : list, optional
        Row filter in disjunctive normal form: a list of ``(column, op, value)`` tuples (AND), or
        a list of such lists (OR of ANDs).

    Returns
    -------
    pyarrow.Table

    Notes
    -----
    Not ``DeltaTable.to_pyarrow_dataset()``: a process that scanned one aborts at exit now and then
    ("terminate called without an active exception", deltalake 1.7 / pyarrow 26), which would
    turn an answered query into exit status 134.
    """
    return delta_table(out, name).to_pyarrow_table(engine="datafusion", columns=columns, filters=filters)


def read_table(out, name: str, columns=None, filters=None) -> pd.DataFrame:
    """Read a results table through its Delta log (see :func:`read_arrow`) as pandas.

    Parameters
    ----------
    out : str or Path
        Results folder.
    name : str
        Table name.
    columns : list of str, optional
        Columns to read (default all).
    filters : list, optional
        Row filter in disjunctive normal form (see :func:`read_arrow`).

    Returns
    -------
    pandas.DataFrame

    Raises
    ------
    QueryError
        If ``out/name`` is not a Delta table.
    """
    return read_arrow(out, name, columns, filters).to_pandas()


def check_results_folder(out) -> Path | str:
    """Return ``out`` (a Path, or an S3 URI) if it holds a ``runs`` table; raise :class:`QueryError` if not.

    Parameters
    ----------
    out : str or Path
        Results folder.

    Returns
    -------
    pathlib.Path or str
    """
    out = parse_folder(out)
    if is_object_store(out):
        try:
            check_folder(out)
        except (FolderFormatError, s3.StoreError) as exc:
            raise QueryError(str(exc)) from None
        if not has_table(out, "runs"):
            raise QueryError(f"{out} holds no run yet: run `wtsj all-pairs --out {out}` first")
        return out
    if not out.is_dir():
        raise QueryError(f"results folder not found: {out} (run `wtsj all-pairs --out {out}` first)")
    try:
        check_folder(out)
    except FolderFormatError as exc:
        raise QueryError(str(exc)) from None
    if not (out / "runs" / "_delta_log").is_dir():
        raise QueryError(f"{out} holds no run yet: run `wtsj all-pairs --out {out}` first")
    return out


def resolve_run(out, eps=None, l=None, delta=None) -> RunParams:
    """Pick the parameter set of a query: the latest ``done`` run matching the given values.

    Parameters
    ----------
    out : str or Path
        Results folder.
    eps, l, delta : optional
        Required values; None means "any" (so no values at all means the latest done run).

    Returns
    -------
    RunParams

    Raises
    ------
    QueryError
        If no done run exists, or none has these parameters (the message lists those that exist).
    """
    out = check_results_folder(out)
    runs = read_table(out, "runs")
    done_ids = done_run_ids(runs)
    done = runs[(runs.status == RUN_DONE) & runs.run_id.isin(list(done_ids))].copy()
    if done.empty:
        raise QueryError(f"{out} holds no finished run (status 'done'); run `wtsj all-pairs` first")
    done["order"] = list(zip(done.finished_at.fillna(done.started_at), done.run_id))
    done = done.sort_values("order", kind="stable")
    match = np.ones(len(done), dtype=bool)
    if eps is not None:
        match &= np.isclose(done.eps.to_numpy(), float(eps), rtol=1e-12, atol=0.0)
    if l is not None:
        match &= done.l.to_numpy() == int(l)
    if delta is not None:
        match &= np.isclose(done.delta.to_numpy(), float(delta), rtol=1e-12, atol=0.0)
    if not match.any():
        wanted = ", ".join(f"{k} {v:g}" for k, v in (("eps", eps), ("l", l), ("delta", delta)) if v is not None)
        have = sorted({(r.eps, int(r.l), r.delta) for r in done.itertuples()})
        listed = "; ".join(f"eps {e:g}, l {k}, delta {d:g}" for e, k, d in have)
        raise QueryError(f"no finished run with {wanted} in {out}; parameter sets that exist: {listed}")
    latest = done[match].iloc[-1]
    same = done[(done.eps == latest.eps) & (done.l == latest.l) & (done.delta == latest.delta)]
    projection = None
    gridded = same[[p is not None and len(p) > 0 for p in same.projection]]
    if len(gridded):
        last = gridded.iloc[-1]
        projection = np.asarray(last.projection, dtype=np.float64).reshape(int(last.grid_dims), -1)
    params = RunParams(
        run_id=str(latest.run_id), run_ids=tuple(same.run_id), eps=float(latest.eps), l=int(latest.l),
        delta=float(latest.delta), method=str(latest.method), projection=projection, state=_state_at(out, done_ids),
        frame_rate=float(latest.frame_rate),
    )
    return replace(params, library=library_versions(out, params))


def runs_filter(params: RunParams) -> list[tuple]:
    """Row filter (AND terms) for rows of ``params`` written by its finished runs.

    Parameters
    ----------
    params : RunParams

    Returns
    -------
    list of tuple
        ``(column, op, value)`` terms for :func:`read_table`.
    """
    return [("eps", "=", params.eps), ("l", "=", params.l), ("delta", "=", params.delta),
            ("run_id", "in", list(params.run_ids))]


def _state(out, params: RunParams) -> LibraryState:
    return params.state if params.state is not None else library_state(out)


def library_versions(out, params: RunParams) -> dict[str, int]:
    """Return the sequences joined under ``params`` at their current versions.

    Parameters
    ----------
    out : str or Path
        Results folder.
    params : RunParams

    Returns
    -------
    dict
        ``seq_id -> version`` of the library a query is answered against (sorted by id).
    """
    if params.library is not None:
        return dict(params.library)
    current = _state(out, params).current_ok()
    joined = read_table(out, "joined", columns=["seq_id", "version"], filters=runs_filter(params))
    marked = {(str(s), int(v)) for s, v in zip(joined.seq_id, joined.version)}
    return {s: v for s, v in sorted(current.items()) if (s, v) in marked}


def library_ids(out, params: RunParams) -> list[str]:
    """Return the sequences joined under ``params`` (the library a query is answered against).

    Parameters
    ----------
    out : str or Path
        Results folder.
    params : RunParams

    Returns
    -------
    list of str
        Sorted sequence ids (current versions joined by a done run of ``params``).
    """
    return list(library_versions(out, params))


def resolve_sequence_id(out, name: str, params: RunParams, library: list[str] | None = None) -> str:
    """The library sequence a person means by ``name``: its id, or an unambiguous tail of it.

    Parameters
    ----------
    out : str or Path
        Results folder.
    name : str
        A sequence id (``subjects/02/02_01``) or a tail of one (``02_01``, the file's stem).
    params : RunParams
    library : list of str, optional
        :func:`library_ids` if already read.

    Returns
    -------
    str
        The sequence id, joined under ``params``.

    Raises
    ------
    QueryError
        Unknown, ambiguous, removed, unreadable or not joined under ``params``.
    """
    from wtsj_core.mocap import id_matches

    library = library_ids(out, params) if library is None else library
    if name in library:
        return name
    current = _state(out, params).current
    if name not in current.index:
        matches = [seq_id for seq_id in library if id_matches(seq_id, name)]
        if len(matches) == 1:
            return matches[0]
        if matches:
            raise QueryError(f"{name!r} names {len(matches)} sequences: {', '.join(matches[:5])}; give more of the path")
        known = [seq_id for seq_id in current.index if id_matches(seq_id, name)]
        if len(known) != 1:
            close = difflib.get_close_matches(name, library, n=3)
            if not close:  # compare file names too: "02_99" is close to "subjects/02/02_09"
                by_tail = {seq_id.rsplit("/", 1)[-1]: seq_id for seq_id in library}
                close = [by_tail[t] for t in difflib.get_close_matches(name.rsplit("/", 1)[-1], list(by_tail), n=3)]
            hint = f"; did you mean {', '.join(close)}?" if close else ""
            raise QueryError(f"unknown sequence {name!r} in {out} ({len(library)} sequences{hint})")
        name = known[0]
    row = current.loc[name]
    if row.status == STATUS_REMOVED:
        raise QueryError(f"sequence {name!r} was removed from the library (its file is gone)")
    if row.status != STATUS_OK:
        raise QueryError(f"sequence {name!r} could not be read when ingested: {row.error}")
    raise QueryError(f"sequence {name!r} was not joined under {params.label()}")


def read_features(out, seq_ids=None, *, versions: dict | None = None, runs=None) -> dict[str, np.ndarray]:
    """Read feature matrices from the ``sequences`` table (status ok only).

    Parameters
    ----------
    out : str or Path
        Results folder.
    seq_ids : iterable of str, optional
        Sequences to read (default: every sequence of ``versions``, or every current ok sequence).
    versions : dict, optional
        ``seq_id -> version`` to read (default: the current versions).
    runs : collection of str, optional
        Runs whose rows count (default: the done runs). The job passes its own run as well.

    Returns
    -------
    dict
        ``seq_id -> (n_frames, dim) float32``.
    """
    import pyarrow.compute as pc

    if versions is None or runs is None:
        state = library_state(out)
        versions = state.current_ok() if versions is None else versions
        runs = state.done_runs if runs is None else runs
    wanted = sorted(set(versions) if seq_ids is None else set(seq_ids) & set(versions))
    if not wanted or not runs:
        return {}
    condition = [("status", "=", STATUS_OK), ("seq_id", "in", wanted), ("run_id", "in", sorted(runs))]
    table = read_arrow(out, "sequences", columns=["seq_id", "version", "n_frames", "dim", "features"],
                       filters=condition)
    features = {}
    for batch in table.to_batches():
        values = pc.list_flatten(batch.column("features")).to_numpy(zero_copy_only=False).astype(np.float32, copy=False)
        offset = 0
        for seq_id, version, n, d in zip(batch.column("seq_id").to_pylist(), batch.column("version").to_pylist(),
                                         batch.column("n_frames").to_pylist(), batch.column("dim").to_pylist()):
            size = int(n) * int(d)
            if versions.get(seq_id) == version:
                features[seq_id] = values[offset : offset + size].reshape(int(n), int(d))
            offset += size
    return features


def oriented_rows(conns: pd.DataFrame, query_id: str) -> pd.DataFrame:
    """Turn ``connections`` rows involving ``query_id`` into query-side rows (:data:`ROW_COLUMNS`).

    Parameters
    ----------
    conns : pandas.DataFrame
        Rows of the ``connections`` schema with ``seq_a == query_id`` or ``seq_b == query_id``.
    query_id : str
        The query sequence.

    Returns
    -------
    pandas.DataFrame
        ``time_scale = query length / sequence length``, computed from the intervals; sorted by
        sequence, then query position.
    """
    is_a = (conns.seq_a == query_id).to_numpy()
    pick = lambda a, b: np.where(is_a, conns[a].to_numpy(), conns[b].to_numpy())  # noqa: E731
    rows = pd.DataFrame({
        "seq": pick("seq_b", "seq_a"),
        "query_start": pick("a_start", "b_start"), "query_end": pick("a_end", "b_end"),
        "seq_start": pick("b_start", "a_start"), "seq_end": pick("b_end", "a_end"),
    })
    for column in FAMILY_COLUMNS:
        if column in conns.columns:
            rows[column] = conns[column].to_numpy()
    return finish_rows(rows)


def finish_rows(rows: pd.DataFrame) -> pd.DataFrame:
    """Add ``score`` and ``time_scale`` to query-side intervals, fix dtypes and sort.

    Parameters
    ----------
    rows : pandas.DataFrame
        Columns ``seq, query_start, query_end, seq_start, seq_end`` (0-based, inclusive).

    Returns
    -------
    pandas.DataFrame
        Columns :data:`ROW_COLUMNS`, sorted by ``seq, query_start, query_end, seq_start, seq_end``.
    """
    rows = rows.astype({c: np.int64 for c in ROW_COLUMNS[1:5]}).astype({"seq": object})
    # The query is the "Q" side of the ratio: time_scale = query length / sequence length.
    score, time_scale = score_and_time_scale(rows.seq_start, rows.seq_end, rows.query_start, rows.query_end)
    rows = rows.assign(score=np.asarray(score, dtype=np.int64), time_scale=np.asarray(time_scale))
    rows = rows.sort_values(ROW_COLUMNS[:5], kind="stable").reset_index(drop=True)
    return rows[ROW_COLUMNS + [c for c in FAMILY_COLUMNS if c in rows.columns]]


def add_file_frames(rows: pd.DataFrame, params: RunParams, query_source=None) -> pd.DataFrame:
    """Add the intervals in the source files' own frame numbers (:data:`FILE_COLUMNS`).

    Library frames are at ``params.frame_rate``; a file recorded at another rate has other frame
    numbers. :func:`wtsj_core.mocap.source_frames` maps each end to the nearest source frame.

    Parameters
    ----------
    rows : pandas.DataFrame
        Columns :data:`ROW_COLUMNS`.
    params : RunParams
        The parameter set; its ``state`` gives each sequence's source frame rate and count.
    query_source : tuple of (float, int), optional
        ``(source frame rate, source frame count)`` of the query recording, or of the library
        sequence queried (look it up with :func:`source_of`). None leaves the query columns at
        the library frames.

    Returns
    -------
    pandas.DataFrame
        ``rows`` with :data:`FILE_COLUMNS` added.
    """
    from wtsj_core.mocap import source_frames

    current = params.state.current if params.state is not None else None
    sources = {seq: source_of(current, seq, params.frame_rate) for seq in set(rows.seq)}
    rates = np.array([sources[seq][0] for seq in rows.seq], dtype=np.float64).reshape(-1)
    counts = np.array([sources[seq][1] for seq in rows.seq], dtype=np.float64).reshape(-1)
    counts[np.isnan(counts)] = np.inf
    file = lambda column, rate, count: np.asarray(  # noqa: E731
        source_frames(rows[column].to_numpy(), rate, params.frame_rate, count), dtype=np.int64).reshape(-1)
    query_rate, query_count = query_source if query_source is not None else (params.frame_rate, np.inf)
    return rows.assign(query_file_start=file("query_start", query_rate, query_count),
                       query_file_end=file("query_end", query_rate, query_count),
                       seq_file_start=file("seq_start", rates, counts), seq_file_end=file("seq_end", rates, counts))


def source_of(current: pd.DataFrame | None, seq_id: str, frame_rate: float) -> tuple[float, float]:
    """The source frame rate and frame count of a sequence's current version.

    Parameters
    ----------
    current : pandas.DataFrame or None
        :attr:`LibraryState.current`.
    seq_id : str
        The sequence.
    frame_rate : float
        The library frame rate, returned when the source's is not known.

    Returns
    -------
    tuple of (float, float)
        ``(frames per second, frame count)``; the count is NaN when not known.
    """
    if current is None or seq_id not in current.index:
        return float(frame_rate), float("nan")
    row = current.loc[seq_id]
    rate = row.get("source_frame_rate")
    count = row.get("source_frames")
    rate = float(frame_rate) if rate is None or pd.isna(rate) else float(rate)
    return rate, float("nan") if count is None or pd.isna(count) else float(count)


def pair_connections(out, a: str, b: str, params: RunParams, *, distinct: bool = False) -> np.ndarray:
    """The maximal connections of two library sequences, with rows = ``a``.

    Parameters
    ----------
    out : str or Path
        Results folder.
    a, b : str
        Two different sequences.
    params : RunParams
    distinct : bool, optional
        Only the representative of each transition family.

    Returns
    -------
    numpy.ndarray
        ``(k, 4)`` int64 ``(a_start, a_end, b_start, b_end)``, sorted.
    """
    rows = sequence_rows(out, a, params)
    rows = rows[rows.seq == b]
    if distinct:
        rows = rows[rows.representative.astype(bool)]
    return rows[["query_start", "query_end", "seq_start", "seq_end"]].to_numpy(dtype=np.int64).reshape(-1, 4)


def _current_connections(conns: pd.DataFrame, out, params: RunParams) -> pd.DataFrame:
    # A connection counts only while both its sequences are at the versions it was joined at.
    current = library_versions(out, params)
    ver_a = conns.seq_a.map(current)
    ver_b = conns.seq_b.map(current)
    keep = (ver_a == conns.ver_a) & (ver_b == conns.ver_b)
    return conns[keep.to_numpy(dtype=bool)].reset_index(drop=True)


def sequence_rows(out, seq_id: str, params: RunParams) -> pd.DataFrame:
    """Every connection of ``seq_id`` under ``params``, oriented from its side.

    Parameters
    ----------
    out : str or Path
        Results folder.
    seq_id : str
        A library sequence.
    params : RunParams

    Returns
    -------
    pandas.DataFrame
        Columns :data:`ROW_COLUMNS` (see :func:`oriented_rows`).
    """
    runs = runs_filter(params)
    conns = read_table(out, "connections",
                       columns=["seq_a", "ver_a", "seq_b", "ver_b", "a_start", "a_end", "b_start", "b_end",
                                *FAMILY_COLUMNS],
                       filters=[runs + [("seq_a", "=", seq_id)], runs + [("seq_b", "=", seq_id)]])
    return oriented_rows(_current_connections(conns, out, params), seq_id)


def library_connections(out, params: RunParams) -> pd.DataFrame:
    """The connections of one parameter set a reader sees (done runs, current versions).

    Parameters
    ----------
    out : str or Path
        Results folder.
    params : RunParams

    Returns
    -------
    pandas.DataFrame
        ``seq_a, seq_b, a_start, a_end, b_start, b_end, score, time_scale, family, representative``.
    """
    return library_connections_arrow(out, params).to_pandas()


def library_connections_arrow(out, params: RunParams):
    """:func:`library_connections` as an Arrow table, without a per-row pass over the common case.

    A connection's sequences were joined at the versions it records, so only connections of a
    sequence whose current version is not the joined one (changed or removed since) can be stale.
    Those few are checked row by row; every other row is read as stored.

    Parameters
    ----------
    out : str or Path
        Results folder.
    params : RunParams

    Returns
    -------
    pyarrow.Table
        The same rows and columns (strings may be Arrow ``string_view``), in no promised order.
    """
    import pyarrow as pa

    columns = ["seq_a", "ver_a", "seq_b", "ver_b", "a_start", "a_end", "b_start", "b_end", "score", "time_scale",
               "family", "representative"]
    current = library_versions(out, params)
    joined = read_table(out, "joined", columns=["seq_id", "version"], filters=runs_filter(params))
    changed = sorted({str(s) for s, v in zip(joined.seq_id, joined.version) if current.get(str(s)) != int(v)})
    base = runs_filter(params)
    if not changed:
        return read_arrow(out, "connections", columns=columns, filters=base).drop_columns(["ver_a", "ver_b"])
    clean = read_arrow(out, "connections", columns=columns,
                       filters=base + [("seq_a", "not in", changed), ("seq_b", "not in", changed)])
    touched = read_table(out, "connections", columns=columns,
                         filters=[base + [("seq_a", "in", changed)], base + [("seq_b", "in", changed)]])
    kept = _current_connections(touched, out, params)
    rest = pa.Table.from_pandas(kept, schema=pa.schema([clean.schema.field(c) for c in columns]),
                                preserve_index=False)
    return pa.concat_tables([clean, rest]).drop_columns(["ver_a", "ver_b"])


# A run's rows in the log, from first to last word.
_RUN_ORDER = {RUN_STARTED: 0, RUN_ABORTED: 1, RUN_DONE: 2}


def run_table(out) -> pd.DataFrame:
    """One row per run: its final state (``done``, ``aborted``, or ``started`` if it never ended).

    Parameters
    ----------
    out : str or Path
        Results folder.

    Returns
    -------
    pandas.DataFrame
        Columns of the ``runs`` table, sorted by start time; ``status`` is the run's last word.
    """
    rows = read_table(out, "runs")
    if rows.empty:
        return rows
    started = rows[rows.status == "started"].set_index("run_id").started_at
    rows = rows.assign(rank=rows.status.map(_RUN_ORDER).fillna(-1))
    final = rows.sort_values("rank", kind="stable").drop_duplicates("run_id", keep="last").set_index("run_id")
    final["started_at"] = started.reindex(final.index).fillna(final.started_at)
    return final.drop(columns="rank").sort_values("started_at", kind="stable").reset_index()
