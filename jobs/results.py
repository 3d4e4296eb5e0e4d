"""Reading a results folder without Spark: tables, finished runs, sequences, connection rows.

Every read goes through the Delta log with delta-rs (``deltalake``), so files that a later commit
removed are never seen. Only rows of runs with status ``done`` count: a run that died part-way
may have committed connections before it was rolled back. Serving (queries, the online index)
and the plots read the tables through this module only.
"""
from __future__ import annotations

import difflib
from dataclasses import dataclass
from pathlib import Path

import numpy as np
import pandas as pd

from wtsj_core import score_and_time_scale

# Query-side connection rows: the query's interval, the other sequence's, score and time scale.
ROW_COLUMNS = ["seq", "query_start", "query_end", "seq_start", "seq_end", "score", "time_scale"]


class QueryError(Exception):
    """A query cannot be answered (no results, unknown sequence, no such run); one-line message."""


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
        ``(grid_dims, d)`` orthonormal rows of the grid of run ``run_id``.
    """

    run_id: str
    run_ids: tuple
    eps: float
    l: int
    delta: float
    method: str
    projection: np.ndarray | None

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

    path = Path(out) / name
    if not (path / "_delta_log").is_dir():
        raise QueryError(f"{out} has no {name} table: not a results folder of `wtsj all-pairs`")
    return DeltaTable(str(path))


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


def check_results_folder(out) -> Path:
    """Return ``out`` as a Path if it holds a ``runs`` table; raise :class:`QueryError` if not.

    Parameters
    ----------
    out : str or Path
        Results folder.

    Returns
    -------
    pathlib.Path
    """
    out = Path(out)
    if not out.is_dir():
        raise QueryError(f"results folder not found: {out} (run `wtsj all-pairs --out {out}` first)")
    if not (out / "runs" / "_delta_log").is_dir():
        raise QueryError(f"{out} has no runs table: not a results folder of `wtsj all-pairs`")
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
    done = runs[runs.status == "done"].copy()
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
    if latest.projection is not None and len(latest.projection):
        projection = np.asarray(latest.projection, dtype=np.float64).reshape(int(latest.grid_dims), -1)
    return RunParams(
        run_id=str(latest.run_id), run_ids=tuple(same.run_id), eps=float(latest.eps), l=int(latest.l),
        delta=float(latest.delta), method=str(latest.method), projection=projection,
    )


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
        Sorted sequence ids.
    """
    joined = read_table(out, "joined", columns=["seq_id"], filters=runs_filter(params))
    return sorted(set(joined.seq_id))


def check_sequence_id(out, seq_id: str, params: RunParams, library: list[str] | None = None) -> None:
    """Raise :class:`QueryError` unless ``seq_id`` is a library sequence joined under ``params``.

    Parameters
    ----------
    out : str or Path
        Results folder.
    seq_id : str
        Sequence to check.
    params : RunParams
    library : list of str, optional
        :func:`library_ids` if already read.
    """
    library = library_ids(out, params) if library is None else library
    if seq_id in library:
        return
    rows = read_table(out, "sequences", columns=["seq_id", "status", "error"], filters=[("seq_id", "=", seq_id)])
    if len(rows) and (rows.status != "ok").all():
        raise QueryError(f"sequence {seq_id!r} could not be read when ingested: {rows.error.iloc[0]}")
    if len(rows):
        raise QueryError(f"sequence {seq_id!r} was not joined under {params.label()}")
    close = difflib.get_close_matches(seq_id, library, n=3)
    hint = f"; did you mean {', '.join(close)}?" if close else ""
    raise QueryError(f"unknown sequence {seq_id!r} in {out} ({len(library)} sequences{hint})")


def load_features(out, seq_ids=None) -> dict[str, np.ndarray]:
    """Read feature matrices from the ``sequences`` table (status ok only).

    Parameters
    ----------
    out : str or Path
        Results folder.
    seq_ids : iterable of str, optional
        Sequences to read (default: every ok sequence).

    Returns
    -------
    dict
        ``seq_id -> (n_frames, dim) float32`` (first row kept if an id occurs twice).
    """
    import pyarrow.compute as pc

    condition = [("status", "=", "ok")]
    if seq_ids is not None:
        seq_ids = sorted(set(seq_ids))
        if not seq_ids:
            return {}
        condition.append(("seq_id", "in", seq_ids))
    table = read_arrow(out, "sequences", columns=["seq_id", "n_frames", "dim", "features"], filters=condition)
    features = {}
    for batch in table.to_batches():
        values = pc.list_flatten(batch.column("features")).to_numpy(zero_copy_only=False).astype(np.float32, copy=False)
        offset = 0
        for seq_id, n, d in zip(batch.column("seq_id").to_pylist(), batch.column("n_frames").to_pylist(),
                                batch.column("dim").to_pylist()):
            size = int(n) * int(d)
            if seq_id not in features:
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
    return rows[ROW_COLUMNS]


def pair_connections(out, a: str, b: str, params: RunParams) -> np.ndarray:
    """The maximal connections of two library sequences, with rows = ``a``.

    Parameters
    ----------
    out : str or Path
        Results folder.
    a, b : str
        Two different sequences.
    params : RunParams

    Returns
    -------
    numpy.ndarray
        ``(k, 4)`` int64 ``(a_start, a_end, b_start, b_end)``, sorted.
    """
    rows = sequence_rows(out, a, params)
    rows = rows[rows.seq == b]
    return rows[["query_start", "query_end", "seq_start", "seq_end"]].to_numpy(dtype=np.int64).reshape(-1, 4)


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
    conns = read_table(out, "connections", columns=["seq_a", "seq_b", "a_start", "a_end", "b_start", "b_end"],
                       filters=[runs + [("seq_a", "=", seq_id)], runs + [("seq_b", "=", seq_id)]])
    return oriented_rows(conns, seq_id)


def library_connections(out, params: RunParams) -> pd.DataFrame:
    """All connections rows of one parameter set (done runs only).

    Parameters
    ----------
    out : str or Path
        Results folder.
    params : RunParams

    Returns
    -------
    pandas.DataFrame
        ``seq_a, seq_b, a_start, a_end, b_start, b_end, score, time_scale``.
    """
    return read_table(out, "connections", columns=["seq_a", "seq_b", "a_start", "a_end", "b_start", "b_end",
                                                   "score", "time_scale"], filters=runs_filter(params))
