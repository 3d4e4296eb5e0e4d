"""Querying a results folder without Spark: runs, sequences, and a sequence's connectable sequences.

Every read goes through the Delta log with delta-rs (``deltalake``), so files that a later commit
removed are never seen. Only rows of runs with status ``done`` count: a run that died part-way
may have committed connections before it was rolled back.

``wtsj query SEQ_ID --out DIR`` answers like the paper's Table II: every maximal l-connection of
the library sequence with any other sequence, oriented from the query's side, sorted by sequence
then query position. ``wtsj query --amc FILE`` (or ``--npy``) answers for a new recording through
:class:`jobs.online.BlockIndex`.
"""
from __future__ import annotations

import argparse
import difflib
import json
import sys
from dataclasses import dataclass
from pathlib import Path

import numpy as np
import pandas as pd

ROW_COLUMNS = ["seq", "query_start", "query_end", "seq_start", "seq_end", "score", "time_scale"]
EXIT_FAILED = 1
EXIT_USAGE = 2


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


def _runs_filter(params: RunParams) -> list[tuple]:
    # Rows of this parameter set written by finished runs (AND of the terms).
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
    joined = read_table(out, "joined", columns=["seq_id"], filters=_runs_filter(params))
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
    q_len = rows.query_end - rows.query_start + 1
    s_len = rows.seq_end - rows.seq_start + 1
    rows = rows.assign(score=np.minimum(q_len, s_len).astype(np.int64), time_scale=q_len / s_len)
    rows = rows.sort_values(ROW_COLUMNS[:5], kind="stable").reset_index(drop=True)
    return rows[ROW_COLUMNS]


def connectable_sequences(out, seq_id: str, eps=None, l=None, delta=None) -> tuple[pd.DataFrame, RunParams]:
    """Every maximal l-connection of a library sequence with the others (the paper's Table II).

    Parameters
    ----------
    out : str or Path
        Results folder.
    seq_id : str
        The query: a sequence of the library.
    eps, l, delta : optional
        Parameter set (default: the latest done run's; see :func:`resolve_run`).

    Returns
    -------
    tuple
        ``(rows, params)``: rows with columns :data:`ROW_COLUMNS` and the :class:`RunParams` used.

    Raises
    ------
    QueryError
        Missing results, no such run, or an unknown sequence.
    """
    params = resolve_run(out, eps, l, delta)
    check_sequence_id(out, seq_id, params)
    return _sequence_rows(out, seq_id, params), params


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
    rows = _sequence_rows(out, a, params)
    rows = rows[rows.seq == b]
    return rows[["query_start", "query_end", "seq_start", "seq_end"]].to_numpy(dtype=np.int64).reshape(-1, 4)


def _sequence_rows(out, seq_id, params) -> pd.DataFrame:
    runs = _runs_filter(params)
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
                                                   "score", "time_scale"], filters=_runs_filter(params))


# -- output ---------------------------------------------------------------------------------------
def format_rows(rows: pd.DataFrame, fmt: str, title: str = "query") -> str:
    """Render query rows as a Table II-style text table, JSON (a list of objects) or CSV.

    Parameters
    ----------
    rows : pandas.DataFrame
        Columns :data:`ROW_COLUMNS`.
    fmt : {"table", "json", "csv"}
        Output format.
    title : str
        First line of the text table.

    Returns
    -------
    str
        Without a trailing newline.
    """
    if fmt == "json":
        records = [
            {k: (str(v) if k == "seq" else float(v) if k == "time_scale" else int(v)) for k, v in zip(ROW_COLUMNS, r)}
            for r in rows[ROW_COLUMNS].itertuples(index=False)
        ]
        return json.dumps(records)
    if fmt == "csv":
        return rows[ROW_COLUMNS].to_csv(index=False, lineterminator="\n").rstrip("\n")
    if fmt != "table":
        raise ValueError(f"unknown format {fmt!r}")
    return _text_table(rows, title)


def _text_table(rows: pd.DataFrame, title: str) -> str:
    n_seq = rows.seq.nunique()
    head = f"{title}: {n_seq} connectable sequence(s), {len(rows)} maximal connection(s)"
    if rows.empty:
        return head
    width = max(3, len(str(int(rows[ROW_COLUMNS[1:5]].to_numpy().max()))))
    span = lambda s, e: f"[{s:0{width}d}:{e:0{width}d}]"  # noqa: E731  (Table II style)
    cells = [
        (span(r.query_start, r.query_end), span(r.seq_start, r.seq_end), str(r.seq), f"{r.time_scale:.3f}", str(r.score))
        for r in rows.itertuples(index=False)
    ]
    header = ("subseq. in query", "subseq. in seq.", "sequence", "time scale", "score")
    widths = [max(len(h), *(len(c[k]) for c in cells)) for k, h in enumerate(header)]
    line = lambda vals: "  ".join(v.ljust(w) for v, w in zip(vals, widths)).rstrip()  # noqa: E731
    return "\n".join([head, line(header), *(line(c) for c in cells)])


# -- command line ---------------------------------------------------------------------------------
def add_query_arguments(parser: argparse.ArgumentParser) -> None:
    """Add the ``wtsj query`` options to a (sub)parser; its handler is :func:`run_query`.

    Parameters
    ----------
    parser : argparse.ArgumentParser
        The ``query`` subcommand's parser.

    Returns
    -------
    None
    """
    parser.add_argument("seq_id", nargs="?", metavar="SEQ_ID", help="a sequence of the library")
    parser.add_argument("--amc", type=Path, metavar="FILE.amc", help="query with a new recording (AMC, or BVH) instead")
    parser.add_argument("--asf", type=Path, metavar="FILE.asf", help="skeleton of --amc (default: NN.asf beside it)")
    parser.add_argument("--npy", type=Path, metavar="FILE.npy", help="query with an (n_frames, 30) feature matrix instead")
    parser.add_argument("--out", type=Path, metavar="DIR", help="results folder (default: config paths.out)")
    parser.add_argument("--format", choices=["table", "json", "csv"], default="table", help="output format")
    parser.add_argument("--eps", type=float, metavar="E", help="parameter set (default: the latest finished run's)")
    parser.add_argument("-l", "--min-length", dest="l", type=int, help="parameter set")
    parser.add_argument("--delta", type=float, metavar="D", help="parameter set")
    parser.set_defaults(handler=run_query)


def default_out(args) -> Path:
    """The results folder of a command: ``--out``, or the default config's ``paths.out``.

    Parameters
    ----------
    args : argparse.Namespace
        Parsed options (``out`` may be None).

    Returns
    -------
    pathlib.Path
    """
    if getattr(args, "out", None) is not None:
        return args.out
    from jobs.config import load_config

    return load_config(None).out


def one_line(exc: BaseException) -> str:
    """An exception's message on one line (line breaks joined with spaces).

    Parameters
    ----------
    exc : BaseException

    Returns
    -------
    str
        The message, or the exception's type name if it has none.
    """
    text = " ".join(part.strip() for part in str(exc).splitlines() if part.strip())
    return text or type(exc).__name__


def report_failure(exc: BaseException) -> int:
    """Print ``wtsj: <message>`` (one line) on stderr.

    Parameters
    ----------
    exc : BaseException
        What went wrong.

    Returns
    -------
    int
        The failure exit status (1).
    """
    print(f"wtsj: {one_line(exc)}", file=sys.stderr)
    return EXIT_FAILED


def failures() -> tuple:
    """Exception types a query or plot turns into a one-line error (missing data, bad input).

    Returns
    -------
    tuple of type
        :class:`QueryError`, ``ValueError`` (incl. ``MocapParseError``), ``OSError``, delta-rs's
        ``DeltaError`` and ``pyarrow.ArrowException``.
    """
    import pyarrow as pa
    from deltalake.exceptions import DeltaError

    return (QueryError, ValueError, OSError, DeltaError, pa.ArrowException)


def run_query(args) -> int:
    """Run ``wtsj query``; print the answer on stdout and return the exit status.

    Parameters
    ----------
    args : argparse.Namespace
        Parsed :func:`add_query_arguments` options.

    Returns
    -------
    int
        0 on success, 1 if the query failed, 2 for a wrong combination of options.
    """
    sources = [name for name in ("seq_id", "amc", "npy") if getattr(args, name) is not None]
    if len(sources) != 1:
        print("wtsj query: give exactly one of SEQ_ID, --amc FILE or --npy FILE", file=sys.stderr)
        return EXIT_USAGE
    if args.asf is not None and args.amc is None:
        print("wtsj query: --asf goes with --amc", file=sys.stderr)
        return EXIT_USAGE
    try:
        out = default_out(args)
        if args.seq_id is not None:
            rows, params = connectable_sequences(out, args.seq_id, args.eps, args.l, args.delta)
            title = f"query {args.seq_id} ({params.label()})"
        else:
            rows, params, name = _online_query(out, args)
            title = f"query {name} (new recording; {params.label()})"
    except failures() as exc:
        return report_failure(exc)
    print(format_rows(rows, args.format, title))
    return 0


def _online_query(out, args):
    from jobs.online import BlockIndex, read_query_features

    path = args.amc if args.amc is not None else args.npy
    features = read_query_features(path, asf=args.asf, npy=args.npy is not None)
    index = BlockIndex.load(out, args.eps, args.l, args.delta)
    return index.query(features), index.params, path.stem
