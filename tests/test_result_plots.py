"""Result objects that plot themselves and show as compact tables in notebooks.

``SimulationResult.plot`` draws the panels of Figs. 2-3 of the paper; ``plot_certificate``
draws Fig. 4 for any run; ``SweepResult.plot`` one metric against one grid axis; the plotting
functions take a result or a ``Digraph``; ``_repr_html_`` is a short table.
"""

from __future__ import annotations

import subprocess
import sys
from pathlib import Path
from typing import Any

import numpy as np
import pytest
from matplotlib.figure import Figure

from edgeagree.edgespace import decompose
from edgeagree.errors import UnknownChoiceError
from edgeagree.graph import Digraph
from edgeagree.plots import plot_certificate, plot_decay, plot_graph, plot_states
from edgeagree.scenario import load_scenario
from edgeagree.simulation import simulate, simulate_batch
from edgeagree.theory import analyze_scenario

from .test_sweep import fake_runner, sweep


@pytest.fixture(scope="module")
def sc() -> Any:
    return load_scenario("paper-uniform").with_overrides({"simulation.t_end": 0.5})


@pytest.fixture(scope="module")
def res(sc: Any) -> Any:
    return simulate(sc)


@pytest.mark.parametrize(
    ("kind", "panels"), [("all", 4), ("states", 2), ("edges", 2), ("norms", 1)]
)
def test_plot_kinds_draw_their_panels(res: Any, kind: str, panels: int) -> None:
    fig = res.plot(kind)
    assert isinstance(fig, Figure)
    assert len(fig.axes) == panels
    assert all(ax.lines for ax in fig.axes)


def test_plot_draws_the_data_on_the_given_axes(res: Any) -> None:
    fig = Figure()
    ax = fig.add_subplot()
    assert res.plot("x_e", ax=ax) is fig
    ds = res.ds
    first = ax.lines[0]  # edge 1, component 1
    np.testing.assert_array_equal(first.get_xdata(), ds["time"].values)
    np.testing.assert_array_equal(first.get_ydata(), ds["x_e"].values[:, 0, 0])
    assert ax.get_ylabel() == "$x_e(t)$"  # mathtext


def test_plot_refuses_unknown_kind_and_wrong_axes(res: Any) -> None:
    with pytest.raises(UnknownChoiceError, match="valid kinds"):
        res.plot("nope")
    with pytest.raises(ValueError, match="2 panels, got 1"):
        res.plot("states", ax=Figure().add_subplot())


def test_batch_plot_draws_the_chosen_run(sc: Any) -> None:
    batch = simulate_batch(sc, seeds=[0, 1])
    fig = batch.plot("x", run=1, ax=Figure().add_subplot())
    y = fig.axes[0].lines[0].get_ydata()
    np.testing.assert_array_equal(y, batch.ds["x"].values[1, :, 0, 0])


def test_certificate_plot_overlays_both_estimates(sc: Any, res: Any) -> None:
    an = analyze_scenario(sc)
    ax = plot_certificate(res, an).axes[0]
    labels = [ln.get_label() for ln in ax.lines]
    assert labels[0] == "simulated $|z_T(t)|$"
    assert [lb.split(" (")[0] for lb in labels[1:]] == ["estimate, printed", "estimate, corrected"]
    zT = res.ds["z_T_norm"].values
    expected = an.corrected.z_bound(res.ds["time"].values, float(zT[0]))
    np.testing.assert_array_equal(ax.lines[2].get_ydata(), expected)


def test_plotting_functions_take_a_result_or_a_digraph(res: Any) -> None:
    assert len(plot_states(res).axes) == 4
    line = plot_decay(res).axes[0].lines[0]
    np.testing.assert_array_equal(line.get_ydata(), res.ds["z_T_norm"].values)
    g = Digraph.from_edges([(0, 1), (1, 2), (2, 0), (0, 2)])
    for obj in (g, decompose(g)):
        ax = plot_graph(obj).axes[0]
        assert {t.get_text() for t in ax.texts} >= {"0", "1", "2"}


def test_sweep_result_plots_itself(sc: Any, tmp_path: Path) -> None:
    out = sweep(sc, tmp_path / "o", runner=fake_runner, grid=["quantizer.delta=0.1,1"], seeds=3)
    ax = out.plot("ss_z_final", "quantizer_delta").axes[0]
    medians = out.summary.sort_values("quantizer_delta")["ss_z_final_median"].to_numpy()
    line = next(ln for ln in ax.lines if ln.get_label() == "median")
    np.testing.assert_allclose(line.get_ydata(), medians)
    with pytest.raises(UnknownChoiceError, match="grid axes"):
        out.plot("ss_z_final", "protocol_sigma")
    html = out._repr_html_()
    assert "<table" in html and "quantizer.delta (2)" in html and len(html) < 2000


def test_repr_html_is_a_compact_table(sc: Any, res: Any) -> None:
    an = analyze_scenario(sc)
    for obj, name in ((res, "SimulationResult"), (an, "TheoremAnalysis"), (an.space, "EdgeSpace")):
        html = obj._repr_html_()
        assert html.startswith('<table class="edgeagree-summary">') and name in html
        assert len(html) < 3000
    assert "ok: 1" in res._repr_html_()
    assert "holds" in an._repr_html_() or "fails" in an._repr_html_()


def test_computing_modules_do_not_import_matplotlib() -> None:
    code = (
        "import sys, edgeagree.simulation, edgeagree.sweep, edgeagree.theory; "
        "assert 'matplotlib' not in sys.modules, 'matplotlib imported'"
    )
    subprocess.run([sys.executable, "-c", code], check=True)
