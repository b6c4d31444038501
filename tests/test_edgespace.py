"""Tests of edgeagree.edgespace against the paper's printed matrices and closed forms."""

from __future__ import annotations

import numpy as np
import pytest

from edgeagree.edgespace import _lemma1, check_lemmas, decompose
from edgeagree.errors import ConfigError, NotQuasiStronglyConnectedError
from edgeagree.graph import Digraph, edge_laplacian, incidence

PAPER_EDGES = [(1, 2), (2, 3), (3, 4), (3, 5), (5, 1)]
PAPER_W = [0.12, 0.24, 0.44, 0.43, 0.09]

# Sec. 4 of the paper, printed to two decimals.
PRINTED_L_HAT_E = np.array(
    [
        [0.21, 0.09, 0.00, 0.09],
        [-0.12, 0.24, 0.00, 0.00],
        [0.00, -0.24, 0.44, 0.00],
        [0.00, -0.24, 0.00, 0.43],
    ]
)
PRINTED_L_HAT_O = np.array(
    [
        [0.12, 0.00, 0.00, 0.00, -0.09],
        [-0.12, 0.24, 0.00, 0.00, 0.00],
        [0.00, -0.24, 0.44, 0.00, -0.00],
        [0.00, -0.24, 0.00, 0.43, 0.00],
    ]
)


@pytest.fixture
def paper():
    return decompose(Digraph.from_edges(PAPER_EDGES, PAPER_W))


def test_paper_matrices_to_printed_precision(paper) -> None:
    assert paper.tree_edges.tolist() == [0, 1, 2, 3]
    assert paper.cotree_edges.tolist() == [4]
    np.testing.assert_allclose(paper.L_hat_e, PRINTED_L_HAT_E, atol=0.005 + 1e-12)
    np.testing.assert_allclose(paper.L_hat_O, PRINTED_L_HAT_O, atol=0.005 + 1e-12)
    # exact values: row 1 of L_hat_e is w1 + w5, w5, 0, w5
    np.testing.assert_allclose(paper.L_hat_e[0], [0.21, 0.09, 0.0, 0.09], rtol=1e-14)


def test_paper_T_and_R(paper) -> None:
    # e5 = (5, 1): x5 - x1 = -(e1 + e2 + e4), so T = [-1, -1, 0, -1]^T.
    np.testing.assert_array_equal(paper.T.ravel(), [-1, -1, 0, -1])
    np.testing.assert_array_equal(paper.R, np.hstack([np.eye(4), paper.T]))
    np.testing.assert_allclose(paper.E_T @ paper.T, paper.E_C, atol=0)
    np.testing.assert_allclose(paper.E_T @ paper.R, paper.E, atol=0)


def test_T_matches_formula_of_eq2() -> None:
    rng = np.random.default_rng(5)
    from tests.strategies import random_qsc_digraph

    g = random_qsc_digraph(rng, 12, 15)
    es = decompose(g)
    ET, EC = es.E_T, es.E_C
    T_formula = np.linalg.solve(ET.T @ ET, ET.T @ EC)
    np.testing.assert_allclose(es.T, T_formula, atol=1e-10)


def test_flow_and_cut_spaces(paper) -> None:
    np.testing.assert_allclose(paper.E @ paper.flow_basis.T, 0, atol=1e-15)
    np.testing.assert_allclose(paper.E @ paper.theta_e, 0, atol=1e-14)
    np.testing.assert_allclose(paper.theta_e.T @ paper.theta_e, np.eye(1), atol=1e-14)
    np.testing.assert_allclose(paper.S_e_inv @ paper.S_e, np.eye(5), atol=1e-14)
    # The cut space (column space of E^T) is spanned by the rows of R.
    E = paper.E
    proj = paper.R.T @ np.linalg.solve(paper.R @ paper.R.T, paper.R)
    np.testing.assert_allclose(proj @ E.T, E.T, atol=1e-14)


def test_permuted_edge_laplacian(paper) -> None:
    g = paper.graph
    o = paper.order
    np.testing.assert_allclose(paper.L_e, np.asarray(edge_laplacian(g))[np.ix_(o, o)])
    np.testing.assert_allclose(paper.E, np.asarray(incidence(g))[:, o])


def test_lemmas_hold_on_paper(paper) -> None:
    checks = {c.name: c for c in check_lemmas(paper)}
    assert set(checks) == {"lemma1", "lemma2", "lemma3", "simtrans"}
    assert all(c.holds for c in checks.values())
    assert checks["lemma2"].details["zero_eigenvalues"] == 1
    # Eigenvalues of L_hat_e in the open right half-plane (Lemma 1)
    assert checks["lemma1"].details["min_real_part"] == pytest.approx(0.2063, abs=1e-4)


def test_lemma_check_can_fail() -> None:
    a = np.array([1.0, 2.0 + 1j, 2.0 - 1j])
    assert not _lemma1(a, a + 1e-3, 1e-8).holds
    assert not _lemma1(a - 1.5, a - 1.5, 1e-8).holds  # left half-plane
    assert _lemma1(a, a[::-1], 1e-8).holds


def test_user_tree_and_order() -> None:
    g = Digraph.from_edges(PAPER_EDGES, PAPER_W)
    # rooted at 2: 2->3, 3->4, 3->5, 5->1 (edges 2, 3, 4, 5; 1-based)
    es = decompose(g, tree_edges=[1, 2, 3, 4])
    assert es.root == 2
    assert es.cotree_edges.tolist() == [0]
    np.testing.assert_allclose(es.E_T @ es.T, es.E_C, atol=0)
    assert all(c.holds for c in check_lemmas(es))
    es3 = decompose(g, root=5)
    assert es3.root == 5


@pytest.mark.parametrize(
    ("tree", "match"),
    [
        ([0, 1, 2], "has 4 edges, got 3"),
        ([0, 1, 2, 9], r"lie in \[0, 5\)"),
        ([0, 0, 1, 2], "repeat"),
        ([0, 1, 2, 4], None),  # valid: 5->1->2->3->4, wait - 5 unreached? checked below
    ],
)
def test_bad_user_trees(tree, match) -> None:
    g = Digraph.from_edges(PAPER_EDGES, PAPER_W)
    if match is None:
        # edges e1, e2, e3, e5 leave node 5 with no incoming edge: root 5, reaches all.
        es = decompose(g, tree_edges=tree)
        assert es.root == 5
        return
    with pytest.raises(ConfigError, match=match):
        decompose(g, tree_edges=tree)


def test_two_parents_names_the_right_node() -> None:
    # node 1 is the head of e1 (0 -> 1) and e5 (3 -> 1)
    g = Digraph.from_edges([(0, 1), (1, 2), (2, 0), (2, 3), (3, 1)])
    with pytest.raises(ConfigError, match="node 1 is the head of two tree edges"):
        decompose(g, tree_edges=[0, 1, 4])


def test_tree_with_two_parents_or_cycle() -> None:
    g = Digraph.from_edges([(1, 2), (2, 3), (3, 1), (1, 3), (3, 4)])
    with pytest.raises(ConfigError, match="head of two tree edges"):
        decompose(g, tree_edges=[1, 3, 4])  # 3 has parents 2 and 1
    with pytest.raises(ConfigError, match="contain a cycle"):
        decompose(g, tree_edges=[0, 1, 2])  # the cycle 1 -> 2 -> 3 -> 1 misses node 4
    with pytest.raises(ConfigError, match="root: expected one of the roots"):
        decompose(g, root=4)


def test_not_qsc_refused() -> None:
    g = Digraph.from_edges([(1, 2), (3, 2)])
    with pytest.raises(NotQuasiStronglyConnectedError, match="not quasi-strongly connected"):
        decompose(g)


def test_tree_only_graph() -> None:
    g = Digraph.from_edges([(1, 2), (1, 3), (3, 4)], [1.0, 2.0, 3.0])
    es = decompose(g)
    assert es.n_cotree == 0 and es.T.shape == (3, 0)
    assert all(c.holds for c in check_lemmas(es))
    np.testing.assert_allclose(es.L_hat_e, es.L_e)


def test_dense_objects_of_a_huge_graph_are_refused() -> None:
    from edgeagree.errors import TooLargeError

    n = 200_000
    rng = np.random.default_rng(1)
    tails = np.concatenate([np.arange(n - 1), rng.integers(0, n, n)])
    heads = np.concatenate([np.arange(1, n), rng.integers(0, n, n)])
    keep = tails != heads
    key = np.unique(tails[keep] * n + heads[keep])
    g = Digraph(tuple(range(n)), key // n, key % n, np.ones(key.size))
    es = decompose(g)  # the split itself is linear in the edges
    assert es.n_tree == n - 1
    assert es.n_cotree == g.num_edges - n + 1
    for attr in ("T", "E", "R", "S_e", "S_e_inv", "L_e", "L_hat_O", "L_hat_e", "theta_e"):
        with pytest.raises(TooLargeError, match="GiB, over the limit"):
            getattr(es, attr)
    with pytest.raises(TooLargeError, match=r"O\(n\^3\)"):
        check_lemmas(es)


def test_wrong_argument_types() -> None:
    g = Digraph.from_edges(PAPER_EDGES, PAPER_W)
    with pytest.raises(TypeError, match="g: expected a Digraph, got str"):
        decompose("paper-uniform")  # type: ignore[arg-type]
    assert [c.holds for c in check_lemmas(g)] == [True] * 4  # a Digraph is decomposed
    with pytest.raises(TypeError, match="expected an EdgeSpace or a Digraph, got int"):
        check_lemmas(3)  # type: ignore[arg-type]


def test_the_automatic_split_is_remembered_by_structure_not_by_object() -> None:
    # decompose keeps the automatic splits by (N, tails, heads): a graph of the same
    # structure shares the split but keeps its own labels; a changed structure is split anew
    edges = [(1, 2), (2, 3), (3, 4), (3, 5), (5, 1)]
    g = Digraph.from_edges(edges)
    h = Digraph.from_edges([(str(j), str(i)) for j, i in edges], nodes=list("12345"))
    a, b = decompose(g), decompose(h)
    assert (a.graph, b.graph, a.root, b.root) == (g, h, 1, "1")
    assert a.tree_edges.tolist() == b.tree_edges.tolist() == [0, 1, 2, 3]
    assert decompose(g).tree_edges.tolist() == [0, 1, 2, 3]
    heads = np.array([1, 2, 3, 3], dtype=np.int64)
    k = Digraph(tuple(range(4)), np.array([0, 1, 2, 0]), heads[:], np.ones(4))
    assert decompose(k).tree_edges.tolist() == [0, 1, 3]
    heads[3] = 2  # the array under the view k.heads changes: the edge (0, 3) becomes (0, 2)
    fresh = Digraph.from_edges([(0, 1), (1, 2), (2, 3), (0, 2)], nodes=range(4))
    assert decompose(k).tree_edges.tolist() == decompose(fresh).tree_edges.tolist() == [0, 2, 3]
