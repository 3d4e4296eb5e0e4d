"""One plot style for the cost figures: milliseconds per join over eps or l, one line per series."""
from __future__ import annotations

from matplotlib.figure import Figure

AXIS_LABELS = {"eps": "epsilon (l = 60)", "l": "l (epsilon = 0.25)"}


def cost_figure(rows, axis: str, series, title: str):
    """Lines of mean milliseconds per join over one sweep axis.

    Parameters
    ----------
    rows : list of dict
        :func:`benchmarks.paper.sweeps.costs` rows.
    axis : {"eps", "l"}
        The sweep to draw.
    series : list of tuple
        ``(label, variant, column, style)``: a line for ``column`` of ``variant``'s rows.
    title : str
        The figure title.

    Returns
    -------
    matplotlib.figure.Figure
    """
    fig = Figure(figsize=(4.8, 3.4))
    ax = fig.add_subplot()
    for label, variant, column, style in series:
        points = [r for r in rows if r["axis"] == axis and r["variant"] == variant]
        ax.plot([r["value"] for r in points], [r[column] for r in points], style, label=label)
    ax.set_xlabel(AXIS_LABELS[axis])
    ax.set_ylabel("ms per join (mean)")
    ax.set_title(title, fontsize=9)
    ax.legend(fontsize=7)
    return fig


def cost_rows(rows, columns):
    """CSV rows of the cost sweep with ``columns``."""
    return [[r[c] for c in columns] for r in rows]


COST_COLUMNS = ["axis", "value", "eps", "l", "variant", "pairs", "matrix_ms", "filter_ms", "refine_ms", "join_ms",
                "total_ms",
                "median_total_ms", "distance_fraction"]
