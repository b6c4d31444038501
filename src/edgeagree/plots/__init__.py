"""Figures (matplotlib, object-oriented API only; plotting never computes).

[edgeagree.plots.paper][] draws the figures of the paper's Sec. 4 (the graph, the states of
Figs. 2-3, the decay of Fig. 4, Table 1 as a figure, the rates), [edgeagree.plots.sweep][] the
figures of a sweep. Every function returns a ``matplotlib.figure.Figure``;
[save_figure][edgeagree.plots.save_figure] writes it as PNG and PDF, atomically and without
dates in the files (the same figure gives the same bytes).
"""

from __future__ import annotations

from .paper import (
    plot_decay,
    plot_error_vs_delta,
    plot_graph,
    plot_rates,
    plot_states,
    save_figure,
)

__all__ = [
    "plot_decay",
    "plot_error_vs_delta",
    "plot_graph",
    "plot_rates",
    "plot_states",
    "save_figure",
]
