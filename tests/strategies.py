"""Shared test helpers: random quasi-strongly connected digraphs."""

from __future__ import annotations

import numpy as np
from hypothesis import strategies as st

from edgeagree.graph import Digraph


def random_qsc_digraph(rng: np.random.Generator, n: int, extra: int) -> Digraph:
    """A random arborescence on ``n`` nodes plus up to ``extra`` random extra edges.

    Node labels are shuffled so that the root is not always node 0, and edge order is
    shuffled so that tree edges are not always first.
    """
    perm = rng.permutation(n)
    edges = {(int(perm[rng.integers(0, k)]), int(perm[k])) for k in range(1, n)}
    for _ in range(extra):
        a, b = (int(t) for t in rng.integers(0, n, 2))
        if a != b:
            edges.add((a, b))
    ordered = sorted(edges)
    order = rng.permutation(len(ordered))
    weights = rng.uniform(0.05, 2.0, len(ordered))
    return Digraph.from_edges([ordered[k] for k in order], weights, nodes=range(n))


@st.composite
def qsc_digraphs(draw: st.DrawFn, max_nodes: int = 40) -> Digraph:
    """Hypothesis strategy for random quasi-strongly connected digraphs."""
    n = draw(st.integers(2, max_nodes))
    extra = draw(st.integers(0, 2 * n))
    seed = draw(st.integers(0, 2**32 - 1))
    return random_qsc_digraph(np.random.default_rng(seed), n, extra)
