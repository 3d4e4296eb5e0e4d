"""Write the browser report of a results folder: a static site that works offline from ``file://``.

Layout of the site (every script and style is inside it; no page asks the network for anything)::

    index.html            overview of the last run and the library, the library map, search
    seq.html?s=<i>        one sequence's connections (the paper's Table II), sortable and filterable
    pair.html?a=<i>&b=<j> one pair: its connections by family; for featured pairs also the matching
                          matrix, best cuts, splice players and downloads
    assets/               the pages' JavaScript and CSS
    data/library.js       sequences, run, connectable pairs and the map's order
    data/tiles/<s>-<t>.js the connections, grouped in tiles of sequence numbers (each pair once)
    pairs/<i>-<j>/        a featured pair's picture, players' data and splice files

Sequences are numbered in sorted id order. The site is built in a temporary folder beside the
destination and moved into place when complete, so a reader never sees half a report.
"""
from __future__ import annotations

import errno
import json
import math
import os
import shutil
import tempfile
import time
from dataclasses import dataclass
from importlib import resources
from pathlib import Path

import numpy as np

from jobs.report.catalog import CONNECTION_FIELDS, Catalog, read_catalog
from jobs.report.featured import write_featured_pair
from jobs.report.library_map import pair_starts, pair_summary, similarity_order
from jobs.results import QueryError, read_features, resolve_sequence_id
from jobs.serving.plots import FAMILY_COLORS

# About this many tiles per side of the library: a sequence page reads one row of tiles.
TILES_PER_SIDE = 24
PAGES = ("index.html", "seq.html", "pair.html")
ASSETS = ("report.css", "report.js", "player.js")


@dataclass(frozen=True)
class ReportSummary:
    """What :func:`build_report` wrote.

    Attributes
    ----------
    path : Path
        The site's folder (open ``path / "index.html"``).
    sequences, pairs, connections : int
        Joined sequences, connectable pairs and connections shown.
    featured : tuple of str
        Keys ``"<i>-<j>"`` of the pairs shown in full.
    players : int
        Splice players written.
    problems : tuple of str
        Splices asked for but not made, with why (``"A x B: reason"``); their pages say so too.
    files : int
        Files in the site.
    bytes : int
        Their total size.
    seconds : float
        Time to build it.
    stages : dict of str to float
        Seconds of each step: ``read`` (the results), ``tiles``, ``featured`` (pictures, splices
        and players), ``library`` (the map's order and data) and ``pages``.
    """

    path: Path
    sequences: int
    pairs: int
    connections: int
    featured: tuple
    players: int
    problems: tuple
    files: int
    bytes: int
    seconds: float
    stages: dict


def build_report(out, dest, *, eps=None, l=None, delta=None, pairs=(), featured: int = 24,
                 players: int = 3, seconds: float = 2.0, blend_seconds: float = 0.25) -> ReportSummary:
    """Write the report of one parameter set of a results folder.

    Parameters
    ----------
    out : str or Path
        Results folder (a path or an ``s3a://`` URI).
    dest : str or Path
        The site's folder; replaced if it exists (it must then be a report: hold ``index.html``
        and ``data/library.js``, or be empty).
    eps, l, delta : optional
        Parameter set (default: the latest finished run's).
    pairs : sequence of (str, str), optional
        Pairs to show in full besides the ``featured`` longest: sequence ids or their tails.
    featured : int, optional
        Show in full this many pairs, those with the longest connections.
    players : int, optional
        Splice players per pair shown in full (its longest families).
    seconds : float, optional
        A player's margin before the cut and after the blend.
    blend_seconds : float, optional
        The splices' blend, as ``wtsj splice --blend-seconds`` (config ``splice.blend_seconds``).

    Returns
    -------
    ReportSummary

    Raises
    ------
    QueryError
        Missing results, an unknown sequence or a pair without connections in ``pairs``, or a
        destination that is a file or a folder other than a report.
    ValueError
        Negative ``featured``, ``players`` or ``seconds``.
    """
    started = time.perf_counter()
    if featured < 0 or players < 0 or not seconds >= 0 or not 0 <= blend_seconds < float("inf"):
        raise ValueError("featured, players, seconds and blend_seconds must be >= 0")
    dest = Path(dest)
    _check_destination(dest)
    stages = {}
    clock = [time.perf_counter()]

    def lap(name):
        now = time.perf_counter()
        stages[name] = now - clock[0]
        clock[0] = now

    catalog = read_catalog(out, eps, l, delta)
    summary = pair_summary(catalog.connections)
    chosen = _featured_pairs(out, catalog, summary, pairs, featured)
    lap("read")
    dest.parent.mkdir(parents=True, exist_ok=True)
    work = Path(tempfile.mkdtemp(prefix=f".{dest.name}.", dir=dest.parent))
    try:
        side = max(1, math.ceil(catalog.n_sequences / TILES_PER_SIDE))
        _write_tiles(work, catalog.connections, side)
        lap("tiles")
        written, problems = _write_featured(out, catalog, chosen, work, players, seconds, blend_seconds)
        lap("featured")
        library = _library_data(out, catalog, summary, side, written)
        (work / "data" / "library.js").write_text(f"WTSJ.library({_compact(library)});\n")
        lap("library")
        _write_pages(work, catalog)
        os.chmod(work, 0o755)
        # Counted before the move: once in place, another writer may replace the folder at any time.
        sizes = [p.stat().st_size for p in work.rglob("*") if p.is_file()]
        move_into_place(work, dest)
    except BaseException:
        shutil.rmtree(work, ignore_errors=True)
        raise
    return ReportSummary(dest, catalog.n_sequences, len(summary["a"]), len(catalog.connections["a"]),
                         tuple(written), sum(written.values()), problems, len(sizes), sum(sizes),
                         time.perf_counter() - started, stages | {"pages": time.perf_counter() - clock[0]})


def _check_destination(dest: Path) -> None:
    if dest.is_file():
        raise QueryError(f"{dest} is a file: give a folder for the report")
    if dest.is_dir() and any(dest.iterdir()) and not (dest / "index.html").is_file() \
            and not (dest / "data" / "library.js").is_file():
        raise QueryError(f"{dest} holds other files: give an empty folder or an earlier report")


def _featured_pairs(out, catalog: Catalog, summary: dict, asked, count: int) -> list[tuple[int, int]]:
    index = {s["id"]: s["index"] for s in catalog.sequences}
    known = {(int(a), int(b)) for a, b in zip(summary["a"], summary["b"])}
    chosen = []
    library = [s["id"] for s in catalog.sequences]
    for first, second in asked:
        a, b = (index[resolve_sequence_id(out, name, catalog.params, library)] for name in (first, second))
        pair = (min(a, b), max(a, b))
        if a == b or pair not in known:
            raise QueryError(f"{first} and {second} have no connections to show")
        if pair not in chosen:
            chosen.append(pair)
    order = np.lexsort((summary["b"], summary["a"], -summary["connections"], -summary["score"]))
    for k in order[:count]:
        pair = (int(summary["a"][k]), int(summary["b"][k]))
        if pair not in chosen:
            chosen.append(pair)
    return chosen


def _pair_rows(connections: dict, a: int, b: int) -> dict:
    lo = np.searchsorted(connections["a"], a, side="left")
    hi = np.searchsorted(connections["a"], a, side="right")
    inner = connections["b"][lo:hi]
    start = lo + np.searchsorted(inner, b, side="left")
    end = lo + np.searchsorted(inner, b, side="right")
    return {k: v[start:end] for k, v in connections.items()}


def _write_featured(out, catalog: Catalog, chosen, site: Path, players: int, seconds: float,
                    blend_seconds: float) -> tuple[dict, tuple]:
    if not chosen:
        return {}, ()
    params = catalog.params
    ids = sorted({catalog.sequences[i]["id"] for pair in chosen for i in pair})
    features = read_features(out, ids, versions=params.library, runs=params.state.done_runs)
    written, problems = {}, []
    for a, b in chosen:
        pair = (catalog.sequences[a]["id"], catalog.sequences[b]["id"])
        result = write_featured_pair(out, catalog, a, b, _pair_rows(catalog.connections, a, b), site,
                                     players=players, seconds=seconds, blend_seconds=blend_seconds,
                                     features={k: features[k] for k in pair})
        written[result.key] = result.players
        problems += [f"{pair[0]} x {pair[1]}: {reason}" for reason in result.problems]
    return written, tuple(problems)


def _write_tiles(site: Path, connections: dict, side: int) -> None:
    folder = site / "data" / "tiles"
    folder.mkdir(parents=True)
    a, b = connections["a"], connections["b"]
    if not len(a):
        return
    values = np.stack([connections[k] for k in CONNECTION_FIELDS[2:]], axis=1)
    starts = pair_starts(connections)
    tiles: dict[str, list[str]] = {}
    for start, end in zip(starts.tolist(), np.r_[starts[1:], len(a)].tolist()):
        i, j = int(a[start]), int(b[start])
        rows = json.dumps(values[start:end].reshape(-1).tolist(), separators=(",", ":"))
        tiles.setdefault(f"{i // side}-{j // side}", []).append(f"[{i},{j},{rows}]")
    for key, entries in tiles.items():
        (folder / f"{key}.js").write_text(f"WTSJ.tile({json.dumps(key)},[{','.join(entries)}]);\n")


def _library_data(out, catalog: Catalog, summary: dict, side: int, featured: dict) -> dict:
    params = catalog.params
    return {
        "results": str(out), "run": catalog.run, "earlier_runs": catalog.earlier_runs,
        "params": {"eps": params.eps, "l": params.l, "delta": params.delta, "method": params.method,
                   "frame_rate": params.frame_rate, "run_id": params.run_id},
        "sequences": catalog.sequences, "quarantined": catalog.quarantined,
        "pairs": {k: summary[k].tolist() for k in ("a", "b", "connections", "families", "score")},
        "order": similarity_order(catalog.n_sequences, summary).tolist(),
        "tile_side": side, "featured": featured, "family_colors": list(FAMILY_COLORS),
        "row_fields": list(CONNECTION_FIELDS[2:]),
    }


def _compact(data) -> str:
    return json.dumps(data, separators=(",", ":"), allow_nan=False)


def _write_pages(site: Path, catalog: Catalog) -> None:
    from jinja2 import Environment, PackageLoader, select_autoescape

    env = Environment(loader=PackageLoader("jobs.report", "templates"), autoescape=select_autoescape(),
                      trim_blocks=True, lstrip_blocks=True)
    context = {"title": f"WTSJ report: {catalog.n_sequences} sequences, {catalog.params.label()}"}
    for page in PAGES:
        (site / page).write_text(env.get_template(page).render(**context))
    assets = site / "assets"
    assets.mkdir()
    static = resources.files("jobs.report") / "static"
    for name in ASSETS:
        (assets / name).write_text(static.joinpath(name).read_text(encoding="utf-8"), encoding="utf-8")


def move_into_place(work: Path, dest: Path, attempts: int = 50) -> None:
    """Move a finished site to ``dest``; the earlier report there goes away after.

    Another ``wtsj report`` into the same folder may move reports in and out at the same moment:
    a move that finds the place taken (or already emptied) tries again.

    Parameters
    ----------
    work : Path
        The finished site, in the same folder as ``dest``.
    dest : Path
        Where it goes.
    attempts : int, optional
        Tries before giving up.

    Returns
    -------
    None

    Raises
    ------
    QueryError
        If other writers took the place ``attempts`` times in a row.
    """
    for _ in range(attempts):
        old = Path(tempfile.mkdtemp(prefix=f".{dest.name}.old.", dir=dest.parent))
        try:
            try:
                os.replace(dest, old / "report")
            except FileNotFoundError:
                pass  # no earlier report, or another writer moved it first
            try:
                os.replace(work, dest)
                return
            except OSError as exc:
                if exc.errno not in (errno.ENOTEMPTY, errno.EEXIST):
                    raise
        finally:
            shutil.rmtree(old, ignore_errors=True)
    raise QueryError(f"could not move the report into {dest}: other writers keep replacing it")
