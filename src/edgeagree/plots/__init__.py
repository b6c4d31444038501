"""Figures (matplotlib, object-oriented API; plotting only, no computation).

* [paper][edgeagree.plots.paper] - the figures of the paper's Sec. 4.
* [sweep][edgeagree.plots.sweep] - a sweep's metric against one grid axis, with spread bands
  and Theorem 1's bound.
* [results][edgeagree.plots.results] - the result objects drawn directly: a simulation
  (``SimulationResult.plot``), a certificate against a run, a sweep (``SweepResult.plot``).

Labels are written in matplotlib mathtext ($|z_T(t)|$, $\\delta_u$).

Every function returns a ``matplotlib.figure.Figure``; [save_figure][edgeagree.plots.save_figure]
writes one as PNG and PDF, atomically and without dates in the files (the same figure gives
the same bytes).
"""

from __future__ import annotations

from .paper import (
    plot_conservatism,
    plot_decay,
    plot_error_vs_delta,
    plot_graph,
    plot_rates,
    plot_states,
    save_figure,
)
from .results import PLOT_KINDS, plot_certificate, plot_result, plot_sweep_result
from .sweep import MAX_LINES, bound_column, metric_label, plot_metric, plot_sweep, wants_log_x

__all__ = [
    "MAX_LINES",
    "PLOT_KINDS",
    "bound_column",
    "metric_label",
    "plot_certificate",
    "plot_conservatism",
    "plot_decay",
    "plot_error_vs_delta",
    "plot_graph",
    "plot_metric",
    "plot_rates",
    "plot_result",
    "plot_states",
    "plot_sweep",
    "plot_sweep_result",
    "save_figure",
    "wants_log_x",
]
