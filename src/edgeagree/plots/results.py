"""Figures of result objects: a simulation, a certificate, a sweep (plotting only).

These are what [`SimulationResult.plot()`][edgeagree.simulation.result.SimulationResult.plot]
and [`SweepResult.plot()`][edgeagree.sweep.results.SweepResult.plot] call (matplotlib is
imported there, lazily, never by the computing modules). Every function takes the object
itself, draws on the given axes or on a new ``matplotlib.figure.Figure`` (no ``pyplot``
state), and returns the figure.

Kinds of [`plot_result()`][edgeagree.plots.results.plot_result], after Figs. 2-3 of the paper:

| kind | panels |
|---|---|
| `"all"` | $x_i$, $v_i$, $x_e$, $v_e$ (the four panels of Figs. 2-3) |
| `"states"` | $x_i$, $v_i$ |
| `"edges"` | $x_e$, $v_e$ |
| `"x"`, `"v"`, `"x_e"`, `"v_e"` | that variable alone |
| `"norms"` | $\\lvert z\\rvert$, $\\lvert z_T\\rvert$ (log scale) |
"""

from __future__ import annotations

from collections.abc import Sequence
from typing import Any

import numpy as np
from matplotlib.figure import Figure

from ..errors import UnknownChoiceError
from .paper import FULL_WIDTH, LABELS, draw_lines, legend_key

__all__ = ["PLOT_KINDS", "plot_certificate", "plot_result", "plot_sweep_result"]

#: The variables drawn by each kind of [plot_result][edgeagree.plots.results.plot_result].
PLOT_KINDS: dict[str, tuple[str, ...]] = {
    "all": ("x", "v", "x_e", "v_e"),
    "states": ("x", "v"),
    "edges": ("x_e", "v_e"),
    "x": ("x",),
    "v": ("v",),
    "x_e": ("x_e",),
    "v_e": ("v_e",),
    "norms": ("norms",),
}


def _axes(ax: Any, panels: int, height: float) -> tuple[Figure, list[Any]]:
    """The given axes (one, or a sequence of ``panels``) or a new figure's."""
    if ax is None:
        fig = Figure(figsize=(FULL_WIDTH, height), layout="constrained")
        grid = fig.subplots(*((2, 2) if panels == 4 else (1, panels)), sharex=True, squeeze=False)
        return fig, list(grid.flat)
    axes = [ax] if not isinstance(ax, Sequence | np.ndarray) else list(np.ravel(ax))
    if len(axes) != panels:
        raise ValueError(f"ax: this kind draws {panels} panels, got {len(axes)} axes")
    return axes[0].figure, axes


def _one_run(ds: Any, run: int) -> Any:
    return ds.isel(run=run) if "run" in ds.dims else ds


def plot_result(result: Any, kind: str = "all", ax: Any = None, run: int = 0) -> Figure:
    """Draw a [SimulationResult][edgeagree.simulation.result.SimulationResult].

    Parameters
    ----------
    result : SimulationResult or xarray.Dataset
    kind : str
        A key of [PLOT_KINDS][edgeagree.plots.results.PLOT_KINDS] (module docstring).
    ax : matplotlib Axes or sequence of Axes, optional
        Where to draw, one per panel of ``kind``; a new figure when omitted.
    run : int
        The run of a batch to draw.

    Returns
    -------
    matplotlib.figure.Figure
    """
    if kind not in PLOT_KINDS:
        raise UnknownChoiceError(
            f"unknown plot kind {kind!r}; valid kinds are {sorted(PLOT_KINDS)}", field="kind"
        )
    ds = _one_run(getattr(result, "ds", result), run)
    names = PLOT_KINDS[kind]
    fig, axes = _axes(ax, len(names), 5.2 if len(names) == 4 else 2.8)
    t = np.asarray(ds["time"])
    for a, name in zip(axes, names, strict=True):
        if name == "norms":
            a.semilogy(t, np.asarray(ds["z_norm"]), color="black", lw=1.1, label=LABELS["z"])
            a.semilogy(t, np.asarray(ds["z_T_norm"]), color="C0", lw=1.1, label=LABELS["z_T"])
            a.legend(fontsize=7)
        else:
            data = np.asarray(ds[name])
            draw_lines(a, t, data)
            a.set_ylabel(LABELS[name])
            prefix = "agent " if name in ("x", "v") else "e"
            if name in ("v", "v_e") or len(names) == 1:
                legend_key(a, data.shape[1], prefix, data.shape[2])
        a.set_xlabel(LABELS["t"])
        a.grid(alpha=0.3)
    return fig


def plot_certificate(
    result: Any, certificate: Any, ax: Any = None, run: int = 0, title: str = ""
) -> Figure:
    """Fig. 4 for any run: the simulated $|z_T(t)|$ with the estimate of Eq. (esm).

    Parameters
    ----------
    result : SimulationResult or xarray.Dataset
    certificate : TheoremAnalysis or Certificate
        A [TheoremAnalysis][edgeagree.theory.analysis.TheoremAnalysis] draws both estimates
        (printed and corrected); a [Certificate][edgeagree.theory.certificate.Certificate]
        its own. The estimate starts from the run's $|z_T(0)|$.
    ax : matplotlib Axes, optional
    run : int
        The run of a batch.
    title : str
    """
    ds = _one_run(getattr(result, "ds", result), run)
    t, zT = np.asarray(ds["time"]), np.asarray(ds["z_T_norm"])
    certs = (
        [certificate]
        if hasattr(certificate, "z_bound")
        else [certificate.printed, certificate.corrected]
    )
    fig, (a,) = _axes(ax, 1, 3.0)
    a.semilogy(t, zT, color="black", lw=1.3, label=LABELS["simulated"])
    for k, cert in enumerate(certs):
        curve = cert.z_bound(t, float(zT[0]))
        label = f"estimate, {cert.variant}" + ("" if np.isfinite(curve).any() else " (none)")
        a.semilogy(t, curve, lw=1.1, ls=("--", "-.")[k % 2], label=label)
    a.set_xlabel(LABELS["t"])
    a.set_ylabel(LABELS["z_T"])
    a.grid(alpha=0.3, which="both")
    a.legend(fontsize=7)
    if title:
        a.set_title(title, fontsize=9)
    return fig


def plot_sweep_result(
    result: Any, metric: str, axis: str, ax: Any = None, scenario: str | None = None
) -> Figure:
    """One sweep metric against one grid axis, with bands and Theorem 1's bound.

    Parameters
    ----------
    result : SweepResult
        [run_sweep][edgeagree.sweep.run_sweep]'s result.
    metric : str
        A metric of [METRICS][edgeagree.metrics.METRICS].
    axis : str
        A grid axis (its ``dim``, e.g. ``"quantizer_delta"``); a second axis, if any, gives
        one line per value (at most two axes).
    ax : matplotlib Axes, optional
    scenario : str, optional
        The scenario to draw (default: the first).
    """
    from .sweep import plot_metric

    dims = [a.dim for a in result.plan.axes]
    if axis not in dims:
        raise UnknownChoiceError(f"unknown axis {axis!r}; the grid axes are {dims}", field="axis")
    others = [d for d in dims if d != axis]
    if len(others) > 1:
        raise ValueError(
            f"axis: {len(dims)} grid axes; plot one against another with plots.plot_sweep"
        )
    summary = result.summary
    name = scenario if scenario is not None else summary["scenario"].iloc[0]
    rows = summary[summary["scenario"] == name]
    fig, (a,) = _axes(ax, 1, 3.4)
    field = next(x.field for x in result.plan.axes if x.dim == axis)
    plot_metric(a, rows, axis, metric, others[0] if others else None, field)
    if (rows[f"{metric}_median"].to_numpy(float) > 0).all() and not metric.startswith("decay"):
        a.set_yscale("log")
    a.set_title(str(name), fontsize="medium")
    return fig
