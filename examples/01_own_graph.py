"""Tutorial 1: your own graph, from an edge-list CSV or a networkx DiGraph.

Builds a five-agent digraph from a CSV edge list, prints its spanning-tree decomposition
(tree, co-tree, T, the essential edge Laplacian L_hat_e) and the checks of Lemmas 1-3, then
does the same from networkx, converts networkx's incidence sign, shows the error for a graph
without a directed spanning tree, and finally uses the CSV from a scenario file with the
``edgeagree graph`` command.

Run: ``python examples/01_own_graph.py [--out DIR]`` (writes ``edges.csv`` and
``my-graph.toml`` into DIR).
"""

from __future__ import annotations

import networkx as nx
import numpy as np
from _common import out_dir, result

from edgeagree.cli import main as edgeagree_cli
from edgeagree.edgespace import check_lemmas, decompose
from edgeagree.errors import NotQuasiStronglyConnectedError
from edgeagree.graph import Digraph, incidence, incidence_from_networkx_sign, roots

CSV = """\
# tail,head,weight: edge e_k = (tail, head), the head measures x_tail - x_head
tail,head,weight
A,B,1.0
B,C,0.5
C,D,0.8
D,E,1.2
B,E,0.3
E,C,0.7
"""


def from_csv(out):
    path = out / "edges.csv"
    path.write_text(CSV)
    g = Digraph.from_csv(path)
    print(f"{g}: nodes {g.nodes}, edges {g.edges}")
    print("roots (agents that reach every agent):", roots(g))
    es = decompose(g)  # breadth-first spanning tree from the first root
    tree = [g.edges[k] for k in es.tree_edges]
    cotree = [g.edges[k] for k in es.cotree_edges]
    print("tree edges:", tree, " co-tree edges:", cotree)
    print("T (rows: tree edges, columns: co-tree edges):\n", es.T)
    print("essential edge Laplacian L_hat_e:\n", es.L_hat_e.round(3))
    for check in check_lemmas(es):
        print(f"  {check.name:9s} holds={check.holds}  {check.statement}")
        result(check.name, check.holds)
    result("tree", es.tree_edges.tolist())
    result("T", es.T.T.tolist())  # one list per co-tree edge
    # E = E_T R: the co-tree differences are sums of tree differences
    result("E_eq_ET_R", bool(np.allclose(es.E, es.E_T @ es.R)))
    return path


def from_networkx():
    G = nx.DiGraph()
    G.add_weighted_edges_from([(0, 1, 2.0), (1, 2, 1.0), (2, 0, 0.5), (2, 3, 1.5), (3, 1, 1.0)])
    g = Digraph.from_networkx(G)  # networkx edge (u, v) becomes e_k = (tail u, head v)
    es = decompose(g)
    print(f"\nfrom networkx: {g}, tree {es.tree_edges.tolist()}, co-tree {es.cotree_edges}")
    print("Lemmas hold:", all(c.holds for c in check_lemmas(es)))
    # networkx's oriented incidence is -1 at the tail: the opposite of the paper's sign
    M = nx.incidence_matrix(G, oriented=True, weight=None).toarray()
    same = np.array_equal(incidence_from_networkx_sign(M), incidence(g))
    print("networkx incidence == -E:", np.array_equal(M, -incidence(g)))
    result("networkx_sign_converted", same)


def not_connected():
    # Two agents that nobody links: no agent reaches every other one.
    g = Digraph.from_edges([(1, 2), (3, 4)])
    try:
        decompose(g)
    except NotQuasiStronglyConnectedError as exc:
        print("\nexpected error:", exc)
        result("not_qsc_error", type(exc).__name__)


def scenario_cli(out):
    toml = out / "my-graph.toml"
    toml.write_text(
        '[graph]\nedge_list = "edges.csv"\n\n[agents]\ndim = 1\nmodel = "double-integrator"\n'
    )
    print(f"\n$ edgeagree graph {toml}")
    status = edgeagree_cli(["graph", str(toml)])
    result("cli_status", status)


def main():
    out = out_dir(__doc__.splitlines()[0])
    from_csv(out)
    from_networkx()
    not_connected()
    scenario_cli(out)
    result("out", out)


if __name__ == "__main__":
    main()
