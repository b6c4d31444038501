"""Figures for papers and reports (matplotlib; plotting only, no computation).

Every function takes data that was computed elsewhere and returns a ``matplotlib.figure.Figure``
drawn with the object-oriented API (no global ``pyplot`` state), sized for a journal column
(3.4 in) or a full width (7 in). [`save_figure()`][edgeagree.plots.paper.save_figure] writes PNG and
PDF side by side.

The figures of the paper's Sec. 4:

* [`plot_graph()`][edgeagree.plots.paper.plot_graph] - the digraph with its spanning tree (solid)
  and co-tree (dashed); it replaces the paper's missing Fig. 1.
* [`plot_states()`][edgeagree.plots.paper.plot_states] - the four panels of Figs. 2 and 3:
  ``x(m,:)``, ``v(m,:)``, ``x_e``, ``v_e``.
* [`plot_decay()`][edgeagree.plots.paper.plot_decay] - Fig. 4: ``|z_T(t)|`` on a log axis with
  trajectory estimates.
* [`plot_error_vs_delta()`][edgeagree.plots.paper.plot_error_vs_delta] - Table 1 as a figure, with
  the theorem's radius bound.
* [`plot_rates()`][edgeagree.plots.paper.plot_rates] - measured exponential rate against the
  certified one, over ``delta_l``.
"""

from __future__ import annotations

from collections.abc import Hashable, Mapping, Sequence
from pathlib import Path
from typing import Any

import networkx as nx
import numpy as np
from matplotlib.figure import Figure
from numpy.typing import ArrayLike

from .._files import write_with

__all__ = [
    "plot_conservatism",
    "plot_decay",
    "plot_error_vs_delta",
    "plot_graph",
    "plot_rates",
    "plot_states",
    "save_figure",
]

COMPONENT_STYLES = ("-", "--", ":")
#: Axis and legend labels in matplotlib mathtext (the paper's symbols).
LABELS: dict[str, str] = {
    "x": r"$x_i(m, t)$",
    "v": r"$v_i(m, t)$",
    "x_e": r"$x_e(t)$",
    "v_e": r"$v_e(t)$",
    "z": r"$|z(t)|$",
    "z_T": r"$|z_T(t)|$",
    "simulated": r"simulated $|z_T(t)|$",
    "t": r"$t$ [s]",
    "delta_u": r"quantization step $\delta_u$",
    "delta_l": r"$\delta_l$",
    "rate": r"exponential rate of $|z_T|$ [1/s]",
}
FULL_WIDTH = 7.0
COLUMN_WIDTH = 3.4


def save_figure(fig: Figure, stem: str | Path, dpi: int = 200) -> list[Path]:
    """Write ``stem.png`` and ``stem.pdf``; return the two paths.

    PDF metadata carries no creation date, so that the same figure gives the same file.
    """
    stem = Path(stem)
    png, pdf = stem.with_suffix(".png"), stem.with_suffix(".pdf")
    write_with(
        png,
        lambda t: fig.savefig(
            t, format="png", dpi=dpi, bbox_inches="tight", metadata={"Software": None}
        ),
    )
    meta = {"CreationDate": None, "Producer": None}
    write_with(pdf, lambda t: fig.savefig(t, format="pdf", bbox_inches="tight", metadata=meta))
    return [png, pdf]


def _graph_parts(
    graph: Any,
) -> tuple[list[Hashable], list[tuple[Hashable, Hashable]], Any, Any, Any]:
    """Nodes, edges, weights, tree edges and root of a ``Digraph`` or an ``EdgeSpace``."""
    from ..edgespace import EdgeSpace, decompose

    es = graph if isinstance(graph, EdgeSpace) else decompose(graph)
    g = es.graph
    edges = [(g.nodes[j], g.nodes[i]) for j, i in zip(g.tails, g.heads, strict=True)]
    return list(g.nodes), edges, g.weights, es.tree_edges, es.root


def plot_graph(
    nodes: Any,
    edges: Sequence[tuple[Hashable, Hashable]] | None = None,
    weights: ArrayLike | None = None,
    tree_edges: Sequence[int] | None = None,
    root: Hashable = None,
) -> Figure:
    """Draw a digraph, its directed spanning tree solid and its co-tree dashed.

    Parameters
    ----------
    nodes : Digraph, EdgeSpace or sequence of hashable
        A [Digraph][edgeagree.graph.Digraph] (its spanning tree from
        [decompose][edgeagree.edgespace.decompose]) or an
        [EdgeSpace][edgeagree.edgespace.EdgeSpace] alone; or the node labels, with the
        other arguments.
    edges : sequence of (tail, head)
        Edges in graph order; edge ``k`` is labelled ``e{k+1}`` with its weight.
    weights : (L,) array_like of float
    tree_edges : sequence of int
        0-based positions of the tree edges.
    root : hashable
        Drawn with a thicker outline.
    """
    if edges is None:
        nodes, edges, weights, tree_edges, root = _graph_parts(nodes)
    assert weights is not None and tree_edges is not None  # given with the node labels
    w = np.asarray(weights, dtype=float)
    G = nx.DiGraph()
    G.add_nodes_from(nodes)
    G.add_edges_from(edges)
    pos = nx.circular_layout(G) if len(nodes) <= 12 else nx.spring_layout(G, seed=0)
    fig = Figure(figsize=(COLUMN_WIDTH, COLUMN_WIDTH))
    ax = fig.add_subplot()
    tree = {int(k) for k in tree_edges}
    for k, (a, b) in enumerate(edges):
        style = "solid" if k in tree else "dashed"
        nx.draw_networkx_edges(
            G,
            pos,
            edgelist=[(a, b)],
            ax=ax,
            style=style,
            arrows=True,
            arrowsize=14,
            node_size=500,
            width=1.4,
            edge_color="black" if k in tree else "tab:red",
            connectionstyle="arc3,rad=0.08",
        )
    labels = {(a, b): f"e{k + 1}\n{w[k]:g}" for k, (a, b) in enumerate(edges)}
    if len(edges) <= 30:
        nx.draw_networkx_edge_labels(
            G, pos, edge_labels=labels, ax=ax, font_size=7, rotate=False, label_pos=0.5
        )
    widths = [2.5 if n == root else 1.0 for n in G.nodes]
    nx.draw_networkx_nodes(
        G, pos, ax=ax, node_color="white", edgecolors="black", linewidths=widths, node_size=500
    )
    nx.draw_networkx_labels(G, pos, ax=ax, font_size=10)
    ax.set_title("solid: spanning tree, dashed: co-tree", fontsize=8)
    ax.margins(0.12)  # room for the node circles at the edges of the layout
    ax.set_axis_off()
    return fig


def draw_lines(ax: Any, t: np.ndarray, data: np.ndarray) -> None:
    """Plot ``data[time, member, component]``: colour by member, line style by component."""
    for m in range(data.shape[1]):
        for c in range(data.shape[2]):
            ax.plot(
                t,
                data[:, m, c],
                color=f"C{m % 10}",
                lw=0.9,
                ls=COMPONENT_STYLES[c % len(COMPONENT_STYLES)],
            )


def legend_key(ax: Any, members: int, prefix: str, components: int) -> None:
    """A legend outside the axes: one colour per member, one line style per component."""
    from matplotlib.lines import Line2D

    handles = [Line2D([], [], color=f"C{m % 10}", lw=1.5) for m in range(members)]
    labels = [f"{prefix}{m + 1}" for m in range(members)]
    handles += [
        Line2D([], [], color="black", lw=1.0, ls=COMPONENT_STYLES[c % 3]) for c in range(components)
    ]
    labels += [f"$m = {c + 1}$" for c in range(components)]
    ax.legend(
        handles, labels, fontsize=6, loc="upper left", bbox_to_anchor=(1.01, 1.0), frameon=False
    )


def plot_states(
    t: Any,
    x: ArrayLike | None = None,
    v: ArrayLike | None = None,
    x_e: ArrayLike | None = None,
    v_e: ArrayLike | None = None,
    title: str = "",
    sliding: ArrayLike | None = None,
) -> Figure:
    """The four panels of Figs. 2 and 3 of the paper.

    Parameters
    ----------
    t : (T,) array_like, or SimulationResult
        The saved times; or a [SimulationResult][edgeagree.simulation.result.SimulationResult]
        (its first run), with no other array.
    x, v : (T, N, n) array_like
        Node positions and velocities; component ``m`` is drawn solid, dashed, dotted for
        ``m = 1, 2, 3`` (the paper's ``x(m,:)``), colour by agent.
    x_e, v_e : (T, L, n) array_like
        Edge states, colour by edge.
    title : str
        Figure title.
    sliding : (T,) array_like, optional
        The number of sliding channels at each time (the event engine's
        ``sliding_channels``); where it is positive the panels are shaded (a result from the
        event engine is shaded by default).
    """
    if x is None:
        ds = getattr(t, "ds", t)
        ds = ds.isel(run=0) if "run" in ds.dims else ds
        t, x, v, x_e, v_e = (ds[k].values for k in ("time", "x", "v", "x_e", "v_e"))
        if sliding is None and "sliding_channels" in ds:
            sliding = ds["sliding_channels"].values
    t = np.asarray(t)
    fig = Figure(figsize=(FULL_WIDTH, 5.2), layout="constrained")
    axes = fig.subplots(2, 2, sharex=True)
    panels = [(x, LABELS["x"]), (v, LABELS["v"]), (x_e, LABELS["x_e"]), (v_e, LABELS["v_e"])]
    for ax, (data, label), tag in zip(axes.flat, panels, "abcd", strict=True):
        draw_lines(ax, t, np.asarray(data))
        ax.set_ylabel(label)
        ax.set_title(f"({tag}) {label}", fontsize=9)
        ax.grid(alpha=0.3)
    x_arr, xe_arr = np.asarray(x), np.asarray(x_e)
    legend_key(axes[0, 1], x_arr.shape[1], "agent ", x_arr.shape[2])
    legend_key(axes[1, 1], xe_arr.shape[1], "e", xe_arr.shape[2])
    for ax in axes[1]:
        ax.set_xlabel(LABELS["t"])
    if sliding is not None:
        _shade_sliding(list(axes.flat), t, np.asarray(sliding))
    if title:
        fig.suptitle(title, fontsize=10)
    return fig


def _shade_sliding(axes: Any, t: Any, sliding: Any) -> None:
    """Shade the intervals where some channel slides (a Filippov sliding mode)."""
    on = sliding > 0
    if not on.any():
        return
    edges = np.flatnonzero(np.diff(np.concatenate([[0], on.astype(int), [0]])))
    for ax in axes:
        for a, b in zip(edges[::2], edges[1::2], strict=True):
            ax.axvspan(t[a], t[min(b, len(t) - 1)], color="0.85", zorder=0, lw=0)
    axes[0].figure.text(0.01, 0.005, "shaded: a velocity channel slides (Filippov)", fontsize=7)


def _single_axes() -> tuple[Figure, Any]:
    """A one-panel figure, 1.4 columns wide."""
    fig = Figure(figsize=(COLUMN_WIDTH * 1.4, 3.0), layout="constrained")
    return fig, fig.add_subplot()


def _finish(ax: Any, xlabel: str, ylabel: str) -> None:
    """Axis labels, a light grid on both scales, and the legend."""
    ax.set_xlabel(xlabel)
    ax.set_ylabel(ylabel)
    ax.grid(alpha=0.3, which="both")
    ax.legend(fontsize=7)


def plot_decay(
    t: Any,
    z_T_norm: ArrayLike | None = None,
    estimates: Mapping[str, ArrayLike] | None = None,
    title: str = "",
) -> Figure:
    """Fig. 4: ``|z_T(t)|`` on a log axis with trajectory estimates.

    Parameters
    ----------
    t : (T,) array_like, or SimulationResult
        The saved times; or a [SimulationResult][edgeagree.simulation.result.SimulationResult]
        (its first run) in place of ``t`` and ``z_T_norm``.
    z_T_norm : (T,) array_like
        The simulated ``|z_T(t)|``.
    estimates : mapping of label to (T,) array_like
        Bounds to overlay, e.g. ``{"published Eq. (esm)": ..., "corrected": ...}``; for the
        estimates of a certificate see [plot_certificate][edgeagree.plots.results.plot_certificate].
    """
    if z_T_norm is None:
        ds = getattr(t, "ds", t)
        ds = ds.isel(run=0) if "run" in ds.dims else ds
        t, z_T_norm = ds["time"].values, ds["z_T_norm"].values
    estimates = estimates or {}
    t = np.asarray(t)
    fig, ax = _single_axes()
    ax.semilogy(t, np.asarray(z_T_norm), color="black", lw=1.3, label=LABELS["simulated"])
    for k, (label, curve) in enumerate(estimates.items()):
        ax.semilogy(t, np.asarray(curve), lw=1.1, ls=("--", "-.", ":")[k % 3], label=label)
    _finish(ax, LABELS["t"], LABELS["z_T"])
    if title:
        ax.set_title(title, fontsize=9)
    return fig


def plot_error_vs_delta(
    delta: ArrayLike,
    mean: ArrayLike,
    low: ArrayLike,
    high: ArrayLike,
    references: Mapping[str, ArrayLike],
    ylabel: str = "steady-state agreement error",
) -> Figure:
    """Error against quantization step, with a spread band and reference curves.

    Parameters
    ----------
    delta : (K,) array_like
        Quantization steps.
    mean, low, high : (K,) array_like
        Monte-Carlo mean and the band (e.g. 5% and 95% quantiles).
    references : mapping of label to (K,) array_like
        E.g. the paper's Table 1 row and the theorem's radius bounds.
    """
    d = np.asarray(delta, dtype=float)
    fig, ax = _single_axes()
    ax.fill_between(
        d, np.asarray(low), np.asarray(high), alpha=0.25, color="C0", label="Monte-Carlo 5-95%"
    )
    ax.loglog(d, np.asarray(mean), "o-", color="C0", label="Monte-Carlo mean")
    markers = "sD^v<>"
    for k, (label, values) in enumerate(references.items()):
        ax.loglog(d, np.asarray(values), marker=markers[k % 6], ls="--", lw=1, label=label)
    _finish(ax, LABELS["delta_u"], ylabel)
    return fig


def plot_rates(
    delta_l: ArrayLike, measured: ArrayLike, certified: Mapping[str, ArrayLike]
) -> Figure:
    """Measured exponential decay rate of ``|z_T|`` against the certified ones.

    Parameters
    ----------
    delta_l : (K,) array_like
        Logarithmic quantizer coarseness.
    measured : (K,) array_like
        Fitted rates from simulation.
    certified : mapping of label to (K,) array_like
        Certified decay rates (printed and corrected).
    """
    d = np.asarray(delta_l, dtype=float)
    fig, ax = _single_axes()
    ax.plot(d, np.asarray(measured), "o-", color="black", label="measured (fit)")
    for k, (label, values) in enumerate(certified.items()):
        ax.plot(d, np.asarray(values), marker="sD^"[k % 3], ls="--", label=label)
    ax.set_yscale("log")
    _finish(ax, LABELS["delta_l"], LABELS["rate"])
    return fig


def plot_conservatism(rows: Sequence[Mapping[str, Any]]) -> Figure:
    """The conservatism map: each certificate's ``delta_l`` bound and rate beside the
    simulations' (two panels, horizontal bars on log axes).

    Parameters
    ----------
    rows : sequence of mapping
        One per certificate, with ``certificate`` (its label), ``delta_l_max`` and ``rate``
        (``None`` where it certifies nothing); the last row is the simulation's.
    """
    fig = Figure(figsize=(FULL_WIDTH, 2.8), layout="constrained")
    names = [str(r["certificate"]) for r in rows]
    y = np.arange(len(rows))[::-1]
    colors = ["#9ecae1"] * (len(rows) - 1) + ["#31a354"]
    for k, (key, label) in enumerate(
        (("delta_l_max", r"largest admissible $\delta_l$"),
         ("rate", r"rate of $|z_T|$ at $\delta_l = 0.01$ [1/s]"))
    ):  # fmt: skip
        ax = fig.add_subplot(1, 2, k + 1)
        vals = np.array([np.nan if r[key] is None else float(r[key]) for r in rows])
        ax.barh(y, np.where(np.isfinite(vals), vals, 0.0), color=colors)
        for yi, v in zip(y, vals, strict=True):
            ax.text(v if np.isfinite(v) else 0.0, yi, f" {v:.3g}" if np.isfinite(v) else " none",
                    va="center", fontsize=7)  # fmt: skip
        ax.set_xscale("log")
        ax.set_yticks(y, names if k == 0 else [""] * len(names), fontsize=7)
        ax.set_xlabel(label)
        ax.grid(alpha=0.3, which="both", axis="x")
    return fig
