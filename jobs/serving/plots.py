"""Pictures of the results: a pair's epsilon-matching matrix, and the library's connections.

``wtsj plot pair A B --out DIR -o pair.png`` draws the matching matrix of two library sequences
(rows = A, drawn bottom-up like the paper's Fig. 5), the filter's candidate regions (Fig. 8) and the
maximal connections of the results folder as segments from their first to their last node.
``wtsj plot library --out DIR -o library.png`` draws a heat map of the maximal connections per
sequence pair and the distribution of their time scales. Figures are drawn with matplotlib's Agg
canvas (no display, no global pyplot state).
"""
from __future__ import annotations

from pathlib import Path

import numpy as np
import pandas as pd

_MAX_LABELS = 40      # sequence names on the heat map's axes up to this many sequences
_MAX_ANNOTATED = 12   # counts written in the heat map's cells up to this many sequences
_MAX_HEAT_CELLS = 200  # larger libraries are drawn with counts summed over bins of sequences
# Colours of transition families 0, 1, 2, ... (repeating); the browser report uses the same ones.
FAMILY_COLORS = ("#d62728", "#1f77b4", "#2ca02c", "#ff7f0e", "#9467bd", "#8c564b", "#e377c2", "#17becf",
                 "#bcbd22", "#7f7f7f")


def _new_figure(width: float, height: float):
    from matplotlib.backends.backend_agg import FigureCanvasAgg
    from matplotlib.figure import Figure

    fig = Figure(figsize=(width, height), dpi=110, layout="constrained")
    FigureCanvasAgg(fig)
    return fig


def pair_figure(A, B, eps: float, l: int, connections, names=("A", "B"), frame_rate: float | None = None,
                families=None):
    """Draw the epsilon-matching matrix of ``A`` x ``B`` with candidate regions and connections.

    Parameters
    ----------
    A, B : array_like
        ``(m, d)`` and ``(n, d)`` feature matrices; A gives the rows (vertical axis).
    eps : float
        Matching threshold.
    l : int
        Minimum score (for the filter's candidate regions).
    connections : array_like
        ``(k, 4)`` rows ``(a_start, a_end, b_start, b_end)`` to draw, 0-based inclusive.
    names : tuple of str
        Names of A and B for the axes.
    frame_rate : float, optional
        Frames per second: given, the axes are labelled in seconds (frame / rate) and ``l`` too.
    families : array_like of int, optional
        Each connection's transition family: given, connections are coloured by family
        (:data:`FAMILY_COLORS`) instead of all red.

    Returns
    -------
    matplotlib.figure.Figure
        Artists with gid ``matrix`` (the image), ``regions`` (rectangles) and ``connections``
        (segments from each connection's first node to its last).
    """
    from matplotlib.collections import LineCollection, PatchCollection
    from matplotlib.lines import Line2D
    from matplotlib.patches import Patch, Rectangle

    from wtsj_core import candidate_regions, matching_matrix

    M = matching_matrix(A, B, eps)
    regions = candidate_regions(M, l)
    conns = np.asarray(connections, dtype=np.int64).reshape(-1, 4)
    m, n = M.shape
    scale = 7.5 / max(m, n)
    fig = _new_figure(max(5.5, n * scale + 1.8), max(4.5, m * scale + 1.6))
    ax = fig.add_subplot()
    ax.imshow(M, origin="lower", cmap="Greys", vmin=0, vmax=1, interpolation="antialiased",
              extent=(-0.5, n - 0.5, -0.5, m - 0.5), gid="matrix")
    boxes = [Rectangle((c0 - 0.5, r0 - 0.5), c1 - c0 + 1, r1 - r0 + 1) for r0, r1, c0, c1 in regions]
    ax.add_collection(PatchCollection(boxes, facecolor=(0.12, 0.47, 0.71, 0.12), edgecolor="tab:blue",
                                      linewidth=1.2, gid="regions"))
    segments = [[(q0, p0), (q1, p1)] for p0, p1, q0, q1 in conns]
    if families is None:
        colors = ["tab:red"] * len(conns)
    else:
        colors = [FAMILY_COLORS[int(f) % len(FAMILY_COLORS)] for f in np.asarray(families).reshape(-1)]
    ax.add_collection(LineCollection(segments, colors=colors, linewidths=1.6, alpha=0.8, gid="connections"))
    if len(conns) and families is None:
        ax.plot(conns[:, 2], conns[:, 0], "o", color="tab:red", markersize=2.5)
    elif len(conns):
        ax.scatter(conns[:, 2], conns[:, 0], s=6, c=colors, zorder=3)
    ax.set_xlim(-0.5, n - 0.5)
    ax.set_ylim(-0.5, m - 0.5)
    length = f"l = {l}"
    if frame_rate is None:
        ax.set_xlabel(f"{names[1]}: frame (columns, Q)")
        ax.set_ylabel(f"{names[0]}: frame (rows, P)")
    else:
        from matplotlib.ticker import FuncFormatter

        seconds = FuncFormatter(lambda frame, _: f"{frame / frame_rate:g}")
        ax.xaxis.set_major_formatter(seconds)
        ax.yaxis.set_major_formatter(seconds)
        ax.set_xlabel(f"{names[1]}: seconds at {frame_rate:g} fps (columns, Q)")
        ax.set_ylabel(f"{names[0]}: seconds at {frame_rate:g} fps (rows, P)")
        length = f"l = {l} ({l / frame_rate:g} s)"
    ax.set_title(f"{names[0]} x {names[1]}: {eps:g}-matching matrix, {length}\n"
                 f"{int(M.sum())} nodes, {len(regions)} candidate region(s), {len(conns)} maximal connection(s)",
                 fontsize=10)
    handles = [
        Patch(facecolor="black", label="node (frames within eps)"),
        Patch(facecolor=(0.12, 0.47, 0.71, 0.12), edgecolor="tab:blue", label="candidate region (filter)"),
        Line2D([], [], color="tab:red", marker="o", markersize=3,
               label="maximal l-connection" + (" (colour: family)" if families is not None else "")),
    ]
    fig.legend(handles=handles, loc="outside lower center", ncols=3, fontsize=8, frameon=False)
    return fig


def connection_counts(conns: pd.DataFrame, seq_ids) -> np.ndarray:
    """Return the symmetric ``(n, n)`` matrix of maximal connections per sequence pair.

    Parameters
    ----------
    conns : pandas.DataFrame
        ``connections`` rows (``seq_a``, ``seq_b``).
    seq_ids : list of str
        Sequences, in matrix order.

    Returns
    -------
    numpy.ndarray
        int64 counts; the diagonal is 0 (self-pairs are not joined).
    """
    position = {s: k for k, s in enumerate(seq_ids)}
    counts = np.zeros((len(seq_ids), len(seq_ids)), dtype=np.int64)
    if len(conns):
        pairs = conns.groupby(["seq_a", "seq_b"]).size()
        for (a, b), count in pairs.items():
            counts[position[a], position[b]] = counts[position[b], position[a]] = count
    return counts


def library_figure(conns: pd.DataFrame, seq_ids, title: str = ""):
    """Draw connections per sequence pair (heat map) and the distribution of time scales.

    Parameters
    ----------
    conns : pandas.DataFrame
        ``connections`` rows of one parameter set (``seq_a``, ``seq_b``, ``time_scale``).
    seq_ids : list of str
        The library's sequences (heat map order).
    title : str
        Figure title.

    Returns
    -------
    matplotlib.figure.Figure
        The heat map image has gid ``counts``, the histogram's bars gid ``time_scales``.
    """
    from matplotlib.colors import LogNorm

    seq_ids = list(seq_ids)
    counts = connection_counts(conns, seq_ids)
    n = len(seq_ids)
    binned, size = bin_counts(counts, _MAX_HEAT_CELLS)
    fig = _new_figure(12.5, 5.6)
    heat, hist = fig.subplots(1, 2, width_ratios=(1.15, 1))
    shown = np.ma.masked_equal(binned, 0)
    cmap = _colormap("viridis", bad="white")
    top = max(int(binned.max()), 2)
    extent = (-0.5, len(binned) * size - 0.5, len(binned) * size - 0.5, -0.5)
    image = heat.imshow(shown, cmap=cmap, norm=LogNorm(vmin=1, vmax=top), interpolation="nearest",
                        extent=extent, gid="counts")
    label = "maximal connections (log scale)" if size == 1 else f"maximal connections per {size} x {size} bin (log)"
    fig.colorbar(image, ax=heat, label=label, shrink=0.85)
    if n <= _MAX_LABELS:
        heat.set_xticks(range(n), seq_ids, rotation=90, fontsize=7 if n > 12 else 9)
        heat.set_yticks(range(n), seq_ids, fontsize=7 if n > 12 else 9)
    else:
        heat.set_xlabel("sequence (index)")
        heat.set_ylabel("sequence (index)")
    if n <= _MAX_ANNOTATED:
        for i, j in zip(*np.nonzero(counts)):
            red, green, blue, _ = cmap(image.norm(counts[i, j]))
            ink = "black" if 0.299 * red + 0.587 * green + 0.114 * blue > 0.5 else "white"
            heat.text(j, i, str(counts[i, j]), ha="center", va="center", fontsize=9, color=ink)
    pairs = int((counts > 0).sum() // 2)
    heat.set_title(f"maximal connections per pair: {pairs} connectable pair(s) of {n * (n - 1) // 2}", fontsize=10)

    scales = conns.time_scale.to_numpy(dtype=np.float64) if len(conns) else np.zeros(0)
    if len(scales):
        lo, hi = min(scales.min(), 1 / 1.05), max(scales.max(), 1.05)
        bins = np.geomspace(lo, hi, 41)
        _, _, bars = hist.hist(scales, bins=bins, color="tab:blue", edgecolor="white", linewidth=0.4)
        for bar in bars:
            bar.set_gid("time_scales")
        hist.set_xscale("log")
        ticks = ratio_ticks(lo, hi)
        hist.set_xticks(ticks, [f"{t:.3g}" for t in ticks])
        hist.minorticks_off()
        hist.axvline(1.0, color="0.3", linestyle="--", linewidth=1)
        median = float(np.median(scales))
        hist.set_title(f"time scales of {len(scales)} maximal connections (median {median:.3f})", fontsize=10)
    else:
        hist.text(0.5, 0.5, "no connections", ha="center", va="center", transform=hist.transAxes)
        hist.set_title("time scales", fontsize=10)
    hist.set_xlabel("time scale = length in seq_b / length in seq_a  (seq_a < seq_b; log axis)")
    hist.set_ylabel("maximal connections")
    if title:
        fig.suptitle(title, fontsize=11)
    return fig


_RATIO_TICKS = (0.2, 0.25, 1 / 3, 0.4, 0.5, 0.6, 2 / 3, 0.7, 0.75, 0.8, 0.85, 0.9, 0.95, 1.0, 1.05, 1.1,
                1.2, 1.25, 1.3, 1.4, 1.5, 1.75, 2.0, 2.5, 3.0, 4.0, 5.0)


def ratio_ticks(lo: float, hi: float, count: int = 9) -> list[float]:
    """Pick readable tick values for a log axis of ratios from ``lo`` to ``hi`` (1 always included).

    Parameters
    ----------
    lo, hi : float
        Axis range, ``0 < lo < 1 < hi``.
    count : int
        Roughly how many ticks to allow.

    Returns
    -------
    list of float
        Ticks at least ``log(hi / lo) / count`` apart on the log axis, growing outwards from 1.
    """
    gap = np.log(hi / lo) / count
    ticks = [1.0]
    for t in sorted((t for t in _RATIO_TICKS if lo <= t <= hi and t != 1.0), key=lambda t: abs(np.log(t))):
        if all(abs(np.log(t / u)) >= gap for u in ticks):
            ticks.append(t)
    return sorted(ticks)


def bin_counts(counts: np.ndarray, max_cells: int) -> tuple[np.ndarray, int]:
    """Sum a square count matrix over ``size x size`` bins so that it has at most ``max_cells`` rows.

    Parameters
    ----------
    counts : numpy.ndarray
        ``(n, n)`` counts.
    max_cells : int
        Largest number of rows (and columns) to keep.

    Returns
    -------
    tuple
        ``(binned, size)``; ``size == 1`` returns ``counts`` itself.
    """
    n = len(counts)
    size = max(1, -(-n // max_cells))
    if size == 1:
        return counts, 1
    bins = -(-n // size)
    padded = np.zeros((bins * size, bins * size), dtype=counts.dtype)
    padded[:n, :n] = counts
    return padded.reshape(bins, size, bins, size).sum(axis=(1, 3)), size


def _colormap(name: str, bad: str):
    import matplotlib

    return matplotlib.colormaps[name].with_extremes(bad=bad)


def plot_pair(out, a: str, b: str, path, eps=None, l=None, delta=None, *, seconds: bool = False,
              distinct: bool = False) -> Path:
    """Draw :func:`pair_figure` for two library sequences of a results folder into a PNG.

    Parameters
    ----------
    out : str or Path
        Results folder.
    a, b : str
        Two different library sequences; ``a`` gives the rows.
    path : str or Path
        PNG to write.
    eps, l, delta : optional
        Parameter set (default: the latest finished run's).
    seconds : bool, optional
        Label the axes in seconds at the library frame rate instead of frames.
    distinct : bool, optional
        Draw one connection per transition family (its representative).

    Returns
    -------
    pathlib.Path
        The PNG written.
    """
    from jobs.results import QueryError, library_ids, pair_connections, read_features, resolve_run, \
        resolve_sequence_id

    params = resolve_run(out, eps, l, delta)
    library = library_ids(out, params)
    a, b = (resolve_sequence_id(out, name, params, library) for name in (a, b))
    if a == b:
        raise QueryError(f"plot pair needs two different sequences, got {a!r} twice")
    features = read_features(out, [a, b], versions=params.library, runs=params.state.done_runs)
    connections = pair_connections(out, a, b, params, distinct=distinct)
    fig = pair_figure(features[a], features[b], params.eps, params.l, connections, (a, b),
                      frame_rate=params.frame_rate if seconds else None)
    return _save(fig, path)


def plot_library(out, path, eps=None, l=None, delta=None) -> Path:
    """Draw :func:`library_figure` for a results folder into a PNG.

    Parameters
    ----------
    out : str or Path
        Results folder.
    path : str or Path
        PNG to write.
    eps, l, delta : optional
        Parameter set (default: the latest finished run's).

    Returns
    -------
    pathlib.Path
        The PNG written.
    """
    from jobs.results import library_connections, library_ids, resolve_run

    params = resolve_run(out, eps, l, delta)
    seq_ids = library_ids(out, params)
    fig = library_figure(library_connections(out, params), seq_ids,
                         f"{Path(out).name}: {len(seq_ids)} sequences; {params.label()}")
    return _save(fig, path)


def _save(fig, path) -> Path:
    path = Path(path)
    fig.savefig(path, format="png")
    return path
