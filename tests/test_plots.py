"""Tests of edgeagree.plots: figures are built from data, with the expected artists."""

from __future__ import annotations

from pathlib import Path

import numpy as np
from matplotlib.figure import Figure

from edgeagree.plots import (
    plot_decay,
    plot_error_vs_delta,
    plot_graph,
    plot_rates,
    plot_states,
    save_figure,
)


def test_states_figure_has_four_panels_with_one_line_per_series() -> None:
    t = np.linspace(0, 1, 11)
    x = np.random.default_rng(0).normal(size=(11, 5, 3))
    xe = np.random.default_rng(1).normal(size=(11, 5, 3))
    fig = plot_states(t, x, x, xe, xe, title="Fig. 2")
    axes = fig.axes
    assert len(axes) == 4
    assert all(len(ax.lines) == 15 for ax in axes)
    np.testing.assert_array_equal(axes[0].lines[0].get_ydata(), x[:, 0, 0])
    np.testing.assert_array_equal(axes[2].lines[4].get_ydata(), xe[:, 1, 1])


def test_decay_and_error_figures(tmp_path: Path) -> None:
    t = np.linspace(0, 10, 50)
    fig = plot_decay(t, np.exp(-t), {"published": 2 * np.exp(-0.5 * t)})
    ax = fig.axes[0]
    assert ax.get_yscale() == "log"
    assert [ln.get_label() for ln in ax.lines] == ["simulated $|z_T(t)|$", "published"]
    d = np.array([0.01, 0.1, 1.0])
    fig2 = plot_error_vs_delta(d, d / 2, d / 3, d, {"paper": [0.005, 0.05, 0.62]})
    assert fig2.axes[0].get_xscale() == "log"
    paths = save_figure(fig2, tmp_path / "table1")
    assert [p.name for p in paths] == ["table1.png", "table1.pdf"]
    assert all(p.stat().st_size > 1000 for p in paths)
    fig3 = plot_rates([0.01, 0.02], [0.3, 0.2], {"pi/(2 lambda_max)": [0.01, 0.008]})
    assert isinstance(fig3, Figure)


def test_graph_figure_marks_cotree_dashed() -> None:
    fig = plot_graph([1, 2, 3], [(1, 2), (2, 3), (3, 1)], [1, 2, 3], [0, 1], root=1)
    ax = fig.axes[0]
    styles = [p.get_linestyle() for p in ax.patches]
    assert len(ax.patches) == 3
    assert styles.count("--") == 1 or styles.count("dashed") == 1
