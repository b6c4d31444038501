"""Renumbering the agents for memory locality: reverse Cuthill-McKee (RCM).

A large-graph step gathers, for every edge `e_k = (j, i)`, the state of the tail `j` while it
streams the heads `i` in order (the CSR kernels of `edgeagree.kernels`). When `j` and `i`
are far apart in the numbering, each such gather is a cache miss; RCM numbers the agents so
that neighbours get nearby numbers (small bandwidth of the adjacency matrix), which turns the
gathers of a graph with locality (lattices, meshes, road networks) into streaming.

Convention: `perm` is the new order, agent `perm[n]` of the user's numbering becomes agent
`n`; `inverse[perm[n]] = n`. A state `x` `(..., N, dim)` in the user's numbering becomes
`x[..., perm, :]`, and back with `x_new[..., inverse, :]`.

The renumbered graph keeps the edge list in its order (only the endpoints are renamed), so
every head's in-edges are summed in the same order as before and a simulation on it is the
original one, bit for bit, once mapped back (the right-hand side of each agent is the same
expressions on the same numbers; `tests/test_reorder.py`).

`simulation.reorder = "rcm"` in a scenario (or `reorder="rcm"` of
[simulate_system][edgeagree.simulation.simulate_system]) runs the fixed-step engine on the
renumbered graph and maps the states back: the dataset is in the user's numbering.
"""

from __future__ import annotations

from typing import Any

import numpy as np
from numpy.typing import NDArray

from .graph import Digraph

__all__ = ["ORDERINGS", "bandwidth", "permute_graph", "rcm_order"]

#: Every `simulation.reorder`: `"none"` (the user's numbering) or `"rcm"` (reverse
#: Cuthill-McKee, [rcm_order][edgeagree.reorder.rcm_order]).
ORDERINGS = ("none", "rcm")


def _adjacency(graph: Digraph) -> Any:
    """The symmetrised 0/1 adjacency pattern (RCM needs an undirected graph)."""
    import scipy.sparse as sp  # scipy.sparse only when an ordering is asked for

    N = graph.num_nodes
    A = sp.coo_matrix((np.ones(graph.num_edges), (graph.heads, graph.tails)), shape=(N, N))
    return (A + A.T).tocsr()


def rcm_order(graph: Digraph) -> tuple[NDArray[np.int64], NDArray[np.int64]]:
    """The reverse Cuthill-McKee order of the agents of `graph` and its inverse.

    Parameters
    ----------
    graph : Digraph

    Returns
    -------
    perm : (N,) ndarray of int64
        Agent `perm[n]` (the user's numbering) becomes agent `n`.
    inverse : (N,) ndarray of int64
        `inverse[perm] = arange(N)`: the new number of each of the user's agents.

    Notes
    -----
    `scipy.sparse.csgraph.reverse_cuthill_mckee` on the symmetrised adjacency `A + A^T`
    (edge directions do not matter for locality: a gather reads the tail, the scatter writes
    the head, either way both rows are touched).

    Examples
    --------
    >>> g = Digraph.from_edges([(1, 3), (3, 2), (2, 4)])  # a path, numbered 1, 3, 2, 4
    >>> perm, inverse = rcm_order(g)
    >>> bandwidth(g), bandwidth(permute_graph(g, perm))
    (2, 1)
    """
    from scipy.sparse.csgraph import reverse_cuthill_mckee

    perm = reverse_cuthill_mckee(_adjacency(graph), symmetric_mode=True).astype(np.int64)
    inverse = np.empty_like(perm)
    inverse[perm] = np.arange(perm.size, dtype=np.int64)
    return perm, inverse


def permute_graph(graph: Digraph, perm: NDArray[np.int64]) -> Digraph:
    """`graph` with agent `perm[n]` renumbered `n`; the edges, weights and their order kept.

    Parameters
    ----------
    graph : Digraph
    perm : (N,) array_like of int
        A permutation of `range(N)`, e.g. from [rcm_order][edgeagree.reorder.rcm_order].

    Returns
    -------
    Digraph
        Its `nodes` are the original labels in the new order.
    """
    perm = np.asarray(perm, dtype=np.int64)
    inverse = np.empty_like(perm)
    inverse[perm] = np.arange(perm.size, dtype=np.int64)
    nodes = tuple(graph.nodes[p] for p in perm)
    return Digraph(nodes, inverse[graph.tails], inverse[graph.heads], graph.weights.copy())


def bandwidth(graph: Digraph) -> int:
    """`max |tail - head|` over the edges: the adjacency matrix's bandwidth."""
    if graph.num_edges == 0:
        return 0
    return int(np.max(np.abs(graph.tails - graph.heads)))
