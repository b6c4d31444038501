"""The ``edgeagree`` command line.

Every subcommand reads a scenario (a TOML file or a built-in name such as ``paper-uniform``).
Bad input never ends in a traceback: any :class:`~edgeagree.errors.EdgeAgreeError` (and an
unreadable or unwritable file) is printed as one line on stderr and the exit status is 2.
"""

from __future__ import annotations

import json
import sys
from collections.abc import Sequence
from typing import Any

import click
import numpy as np
from rich.console import Console
from rich.table import Table

from . import __version__
from .edgespace import SPECTRAL_MAX, EdgeSpace, check_lemmas
from .errors import EdgeAgreeError
from .scenario import BUILTIN_SCENARIOS, Scenario, load_scenario

__all__ = ["cli", "main"]

SCENARIO_HELP = "A scenario TOML file, or a built-in name: " + ", ".join(BUILTIN_SCENARIOS) + "."


def _console(err: bool = False) -> Console:
    return Console(stderr=err, highlight=False, soft_wrap=False)


def _load(scenario: str) -> Scenario:
    return load_scenario(scenario)


def _dump_json(data: Any) -> None:
    click.echo(json.dumps(data, indent=2, sort_keys=False, allow_nan=False))


@click.group(context_settings={"help_option_names": ["-h", "--help"], "max_content_width": 100})
@click.version_option(__version__, prog_name="edgeagree")
def cli() -> None:
    """Edge agreement of multi-agent systems with quantized measurements.

    Implements Zeng, Wang and Zheng, "Edge Agreement of Multi-agent System with Quantized
    Measurements via the Directed Edge Laplacian": the edge-space algebra of a digraph, the
    certificate of Theorem 1 (with the corrections of docs/errata.md), fast simulations,
    sweeps, and the reproduction of the paper's Sec. 4.
    """


# ============================================================================ graph
def _complex_list(eigs: np.ndarray) -> list[list[float]]:
    order = np.lexsort((eigs.imag, eigs.real))
    return [[float(z.real), float(z.imag)] for z in eigs[order]]


def graph_report(es: EdgeSpace) -> dict[str, Any]:
    """The data behind ``edgeagree graph``: edges 1-based, matrices in tree/co-tree order."""
    from .graph import laplacian

    g = es.graph
    report: dict[str, Any] = {
        "edge_numbering": "1-based, as in the paper and in scenario files",
        "num_nodes": g.num_nodes,
        "num_edges": g.num_edges,
        "nodes": [_jsonable_label(n) for n in g.nodes],
        "edges": [[_jsonable_label(a), _jsonable_label(b)] for a, b in g.edges],
        "weights": g.weights.tolist(),
        "root": _jsonable_label(es.root),
        "tree_edges": (es.tree_edges + 1).tolist(),
        "cotree_edges": (es.cotree_edges + 1).tolist(),
    }
    if max(g.num_nodes, g.num_edges) > SPECTRAL_MAX:
        report["note"] = (
            f"matrices and lemma checks are omitted above {SPECTRAL_MAX} nodes or edges "
            "(dense O(n^3)); use the Python API with sparse=True"
        )
        return report
    report.update(
        {
            "T": es.T.tolist(),
            "R": es.R.tolist(),
            "essential_edge_laplacian": es.L_hat_e.tolist(),
            "L_hat_O": es.L_hat_O.tolist(),
            "laplacian_eigenvalues": _complex_list(np.linalg.eigvals(np.asarray(laplacian(g)))),
            "essential_edge_laplacian_eigenvalues": _complex_list(np.linalg.eigvals(es.L_hat_e)),
            "lemmas": {c.name: c.to_dict() for c in check_lemmas(es)},
        }
    )
    return report


def _jsonable_label(label: Any) -> Any:
    return label if isinstance(label, (int, str)) else str(label)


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


def _print_graph_report(report: dict[str, Any], es: EdgeSpace) -> None:
    con = _console()
    con.print(
        f"[bold]Digraph[/bold]: N = {report['num_nodes']} nodes, "
        f"L = {report['num_edges']} edges (edges numbered from 1)"
    )
    con.print(f"root of the spanning tree: {report['root']}")
    con.print(f"tree edges: {report['tree_edges']}   co-tree edges: {report['cotree_edges']}")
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


@cli.command("graph")
@click.argument("scenario", metavar="SCENARIO")
@click.option("--json", "as_json", is_flag=True, help="Print the report as JSON.")
def graph_cmd(scenario: str, as_json: bool) -> None:
    """Print the edge-space report of the scenario's graph (Secs. 2 and 3.2).

    SCENARIO is a scenario TOML file or a built-in name (paper-uniform, paper-logarithmic).
    The report gives the nodes, edges, root, tree and co-tree edges, T, L_hat_e, L_hat_O, the
    Laplacian's eigenvalues and the numerical checks of Lemmas 1-3.
    """
    es = _load(scenario).edge_space()
    report = graph_report(es)
    if as_json:
        _dump_json(report)
    else:
        _print_graph_report(report, es)


# ============================================================================ entry point
def main(argv: Sequence[str] | None = None) -> int:
    """Run the command line; bad input gives one line on stderr and exit status 2."""
    try:
        cli.main(
            args=list(argv) if argv is not None else None,
            prog_name="edgeagree",
            standalone_mode=False,
        )
    except click.exceptions.Abort:
        click.echo("edgeagree: interrupted", err=True)
        return 130
    except click.exceptions.Exit as exc:
        return int(exc.exit_code)
    except click.ClickException as exc:
        exc.show()
        return exc.exit_code
    except (EdgeAgreeError, OSError) as exc:
        click.echo(f"edgeagree: error: {_one_line(exc)}", err=True)
        return 2
    return 0


def _one_line(exc: BaseException) -> str:
    return " ".join(str(exc).split())


if __name__ == "__main__":  # pragma: no cover
    sys.exit(main())
