"""Table II queries: every maximal l-connection of one sequence, as a text table, JSON or CSV.

``wtsj query SEQ_ID --out DIR`` answers like the paper's Table II: every maximal l-connection of
the library sequence with any other sequence, oriented from the query's side, sorted by sequence
then query position. A new recording is answered by :class:`jobs.serving.online.BlockIndex`.
"""
from __future__ import annotations

import json

import pandas as pd

from jobs.results import ROW_COLUMNS, RunParams, check_sequence_id, resolve_run, sequence_rows
from jobs.text_table import format_table

FORMATS = ("table", "json", "csv")


def connectable_sequences(out, seq_id: str, eps=None, l=None, delta=None) -> tuple[pd.DataFrame, RunParams]:
    """Every maximal l-connection of a library sequence with the others (the paper's Table II).

    Parameters
    ----------
    out : str or Path
        Results folder.
    seq_id : str
        The query: a sequence of the library.
    eps, l, delta : optional
        Parameter set (default: the latest done run's; see :func:`jobs.results.resolve_run`).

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
    return sequence_rows(out, seq_id, params), params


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
        raise ValueError(f"unknown format {fmt!r} (known: {', '.join(FORMATS)})")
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
    return head + "\n" + format_table(header, cells)
