"""The ``graph`` command: the edge-space report of a scenario's graph."""

from __future__ import annotations

from collections.abc import Sequence
from typing import Any

import click
from rich.table import Table

from ..edgespace import EdgeSpace, edge_space_report
from .app import (
    cli,
    console,
    load,
    naming,
    print_json,
)

__all__: list[str] = []


def _matrix_table(
    title: str, M: Sequence[Sequence[float]], rows: Sequence[str], cols: Sequence[str]
) -> Table:
    table = Table(title=title, show_edge=False, pad_edge=False)
    table.add_column("")
    for c in cols:
        table.add_column(c, justify="right")
    for name, row in zip(rows, M, strict=True):
        table.add_row(name, *(f"{v: .4f}" for v in row))
    return table


def _brief(items: Sequence[Any], n: int = 16) -> str:
    """``[1, 2, ...]`` with at most ``n`` items shown and the count of the rest."""
    if len(items) <= n:
        return str(list(items))
    shown = ", ".join(str(x) for x in items[:n])
    return f"[{shown}, ... ({len(items) - n} more)]"


def _print_graph_report(report: dict[str, Any], es: EdgeSpace) -> None:
    con = console()
    con.print(
        f"[bold]Digraph[/bold]: N = {report['num_nodes']} nodes, "
        f"L = {report['num_edges']} edges (edges numbered from 1)"
    )
    con.print(f"root of the spanning tree: {report['root']}")
    con.print(
        f"tree edges: {_brief(report['tree_edges'])}   "
        f"co-tree edges: {_brief(report['cotree_edges'])}"
    )
    if "note" in report:
        con.print(report["note"])
        return
    if report["num_edges"] <= 40:
        names = [f"e{k + 1}" for k in es.order]
        edges = Table(title="edges (tail -> head)", show_edge=False)
        for col in ("edge", "tail", "head", "weight", "part"):
            edges.add_column(col)
        for c, k in enumerate(es.order):
            tail, head = report["edges"][k]
            edges.add_row(
                names[c],
                str(tail),
                str(head),
                f"{report['weights'][k]:g}",
                "tree" if c < es.n_tree else "co-tree",
            )
        con.print(edges)
        tree_names = names[: es.n_tree]
        con.print(
            _matrix_table(
                "essential edge Laplacian L_hat_e = E_T^T E_odot^w R^T",
                report["essential_edge_laplacian"],
                tree_names,
                tree_names,
            )
        )
        con.print(_matrix_table("L_hat_O = E_T^T E_odot^w", report["L_hat_O"], tree_names, names))
        if es.n_cotree:
            con.print(_matrix_table("T (E_T T = E_C)", report["T"], tree_names, names[es.n_tree :]))
    eig = ", ".join(f"{re:.4f}{im:+.4f}j" for re, im in report["laplacian_eigenvalues"][:12])
    con.print(f"eigenvalues of L_G: {eig}")
    lem = Table(title="checks of the paper's lemmas", show_edge=False)
    lem.add_column("check")
    lem.add_column("holds")
    lem.add_column("statement")
    for c in report["lemmas"].values():
        lem.add_row(c["name"], "yes" if c["holds"] else "[red]NO[/red]", c["statement"])
    con.print(lem)


@cli.command("graph", short_help="The edge-space report of the graph: tree, T, L_hat_e, lemmas.")
@click.argument("scenario", metavar="SCENARIO")
@click.option("--json", "as_json", is_flag=True, help="Print the report as JSON.")
def graph_cmd(scenario: str, as_json: bool) -> None:
    """Print the edge-space report of the scenario's graph (Secs. 2 and 3.2).

    SCENARIO is a scenario TOML file or a built-in name (paper-uniform, paper-logarithmic).
    The report gives the nodes, edges, root, tree and co-tree edges, T, L_hat_e, L_hat_O, the
    Laplacian's eigenvalues and the numerical checks of Lemmas 1-3.
    """
    sc = load(scenario)
    with naming(sc):
        es = sc.edge_space()
        report = edge_space_report(es)
    if as_json:
        print_json(report)
    else:
        _print_graph_report(report, es)
