"""Property tests over random quasi-strongly connected digraphs (Secs. 2-3 identities)."""

from __future__ import annotations

import networkx as nx
import numpy as np
from hypothesis import HealthCheck, given, settings
from scipy.sparse.csgraph import laplacian as cs_laplacian

from edgeagree.edgespace import check_lemmas, decompose
from edgeagree.graph import adjacency, incidence, laplacian, roots
from tests.strategies import qsc_digraphs

SETTINGS = settings(max_examples=40, deadline=None, suppress_health_check=[HealthCheck.too_slow])


@SETTINGS
@given(qsc_digraphs())
def test_incidence_identities(g) -> None:
    E = incidence(g)
    N = g.num_nodes
    np.testing.assert_array_equal(np.ones(N) @ E, 0)
    np.testing.assert_allclose(laplacian(g) @ np.ones(N), 0, atol=1e-12)
    assert np.linalg.matrix_rank(E) == N - 1
    np.testing.assert_array_equal(incidence(g.reversed()), -E)
    C = adjacency(g).T
    np.testing.assert_allclose(cs_laplacian(C).T, laplacian(g), atol=1e-12)


@SETTINGS
@given(qsc_digraphs())
def test_tree_decomposition_identities(g) -> None:
    es = decompose(g)
    np.testing.assert_allclose(es.E_T @ es.R, es.E, atol=1e-12)
    np.testing.assert_allclose(es.E_T @ es.T, es.E_C, atol=1e-12)
    np.testing.assert_allclose(es.E @ es.theta_e, 0, atol=1e-10)
    assert set(np.unique(es.T)) <= {-1.0, 0.0, 1.0}
    # every non-root node has exactly one incoming tree edge
    heads = g.heads[es.tree_edges]
    assert len(set(heads.tolist())) == g.num_nodes - 1
    assert es.root in roots(g)


@SETTINGS
@given(qsc_digraphs(max_nodes=30))
def test_lemmas_hold(g) -> None:
    es = decompose(g)
    for check in check_lemmas(es, rtol=1e-7):
        assert check.holds, check


@settings(max_examples=25, deadline=None)
@given(qsc_digraphs())
def test_roots_match_networkx(g) -> None:
    G = g.to_networkx()
    expected = {n for n in G if len(nx.descendants(G, n)) == g.num_nodes - 1}
    assert set(roots(g)) == expected
