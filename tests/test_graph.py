"""Tests of edgeagree.graph: matrices, conventions, constructors, connectivity, errors."""

from __future__ import annotations

import networkx as nx
import numpy as np
import pytest
import scipy.sparse as sp
from scipy.sparse.csgraph import laplacian as cs_laplacian

import edgeagree.graph as graph_mod
from edgeagree.errors import (
    ArgumentTypeError,
    GraphError,
    NotQuasiStronglyConnectedError,
    TooLargeError,
)
from edgeagree.graph import (
    Digraph,
    adjacency,
    bfs_tree_edges,
    check_dense_size,
    edge_laplacian,
    in_incidence,
    incidence,
    incidence_from_networkx_sign,
    is_quasi_strongly_connected,
    laplacian,
    reachable,
    require_quasi_strongly_connected,
    roots,
    weight_matrix,
    weighted_in_incidence,
)

PAPER_EDGES = [(1, 2), (2, 3), (3, 4), (3, 5), (5, 1)]
PAPER_W = [0.12, 0.24, 0.44, 0.43, 0.09]


@pytest.fixture
def path3() -> Digraph:
    # 1 -> 2 -> 3 with weights 2 and 5: hand-worked below.
    return Digraph.from_edges([(1, 2), (2, 3)], [2.0, 5.0])


def test_incidence_hand_worked(path3: Digraph) -> None:
    # Sec. 2: E[j,k] = +1 at the tail, -1 at the head.
    np.testing.assert_array_equal(incidence(path3), [[1, 0], [-1, 1], [0, -1]])
    np.testing.assert_array_equal(in_incidence(path3), [[0, 0], [-1, 0], [0, -1]])
    np.testing.assert_array_equal(weighted_in_incidence(path3), [[0, 0], [-2, 0], [0, -5]])
    np.testing.assert_array_equal(weight_matrix(path3), np.diag([2.0, 5.0]))


def test_laplacians_hand_worked(path3: Digraph) -> None:
    # a_21 = 2, a_32 = 5: L_G = Delta - A with in-degrees (0, 2, 5).
    A = np.array([[0, 0, 0], [2, 0, 0], [0, 5, 0]], float)
    np.testing.assert_array_equal(adjacency(path3), A)
    np.testing.assert_array_equal(laplacian(path3), np.diag(A.sum(1)) - A)
    # L_e = E^T E_odot^w: [[w1, 0], [-w1, w2]] for a path (edge 2's tail is edge 1's head).
    np.testing.assert_array_equal(edge_laplacian(path3), [[2, 0], [-2, 5]])


def test_laplacian_is_product_of_incidences() -> None:
    g = Digraph.from_edges(PAPER_EDGES, PAPER_W)
    E, Ew = incidence(g), weighted_in_incidence(g)
    np.testing.assert_allclose(laplacian(g), Ew @ E.T, atol=1e-15)
    np.testing.assert_allclose(edge_laplacian(g), E.T @ Ew, atol=1e-15)


def test_sparse_equals_dense() -> None:
    g = Digraph.from_edges(PAPER_EDGES, PAPER_W)
    for fn in (
        incidence,
        in_incidence,
        weighted_in_incidence,
        weight_matrix,
        adjacency,
        laplacian,
        edge_laplacian,
    ):
        S = fn(g, sparse=True)
        assert sp.issparse(S), fn.__name__
        np.testing.assert_allclose(S.toarray(), fn(g), atol=1e-15, err_msg=fn.__name__)


def test_networkx_incidence_has_opposite_sign() -> None:
    g = Digraph.from_edges(PAPER_EDGES, PAPER_W)
    G = g.to_networkx()
    M = nx.incidence_matrix(G, nodelist=list(g.nodes), edgelist=list(G.edges), oriented=True)
    # networkx orders edges by adjacency; reorder ours the same way
    order = [g.edges.index(e) for e in G.edges]
    E = incidence(g)[:, order]
    np.testing.assert_array_equal(M.toarray(), -E)
    np.testing.assert_array_equal(incidence_from_networkx_sign(M).toarray(), E)
    np.testing.assert_array_equal(incidence_from_networkx_sign(M.toarray()), E)


def test_scipy_csgraph_in_degree_laplacian() -> None:
    g = Digraph.from_edges(PAPER_EDGES, PAPER_W)
    # csgraph[j, i] = w for the edge j -> i; scipy's in-degree Laplacian is D_in - csgraph.
    C = adjacency(g).T
    np.testing.assert_allclose(cs_laplacian(C).T, laplacian(g), atol=1e-15)


def test_constructors_round_trip(tmp_path) -> None:
    g = Digraph.from_edges(PAPER_EDGES, PAPER_W)
    g2 = Digraph.from_networkx(g.to_networkx())
    assert g2.edges == g.edges and np.array_equal(g2.weights, g.weights)
    g3 = Digraph.from_adjacency(adjacency(g), nodes=g.nodes)
    np.testing.assert_array_equal(laplacian(g3), laplacian(g))
    g4 = Digraph.from_adjacency(sp.csr_array(adjacency(g)), nodes=g.nodes)
    np.testing.assert_array_equal(laplacian(g4), laplacian(g))
    path = tmp_path / "edges.csv"
    path.write_text(
        "tail,head,weight\n"
        + "\n".join(f"{a},{b},{w}" for (a, b), w in zip(PAPER_EDGES, PAPER_W, strict=True))
    )
    g5 = Digraph.from_csv(path)
    assert g5.edges == g.edges and np.array_equal(g5.weights, g.weights)


def test_string_labels_and_immutability() -> None:
    g = Digraph.from_edges([("a", "b"), ("b", "c")])
    assert g.nodes == ("a", "b", "c")
    with pytest.raises(ValueError, match="read-only"):
        g.weights[0] = 3.0
    with pytest.raises(AttributeError):
        g.nodes = ("x",)  # type: ignore[misc]


def test_reversed_negates_incidence() -> None:
    g = Digraph.from_edges(PAPER_EDGES, PAPER_W)
    np.testing.assert_array_equal(incidence(g.reversed()), -incidence(g))


@pytest.mark.parametrize(
    ("edges", "weights", "match"),
    [
        ([(1, 1)], None, r"edges\[0\]: self-loop at node 1"),
        ([(1, 2), (1, 2)], None, r"edges\[1\]: duplicate of edges\[0\]"),
        ([(1, 2)], [0.0], r"weights\[0\]: expected a positive finite number, got 0.0"),
        ([(1, 2)], [float("nan")], r"weights\[0\]: expected a positive finite number"),
        ([(1, 2)], [-1.0], r"weights\[0\]"),
        ([(1, 2)], [1.0, 2.0], r"weights: expected shape \(1,\)"),
        ([(1, 2, 3)], None, r"edges\[0\]: expected a \(tail, head\) pair"),
    ],
)
def test_bad_graphs(edges, weights, match) -> None:
    with pytest.raises(GraphError, match=match):
        Digraph.from_edges(edges, weights)


@pytest.mark.parametrize(
    ("edges", "match"),
    [
        (np.array([1, 2, 3]), r"^edges: expected \(tail, head\) pairs, an \(L, 2\) "
         r"array_like, got an array of shape \(3,\); write each edge as \[tail, head\]"),
        (np.zeros((2, 2, 1), int), r"^edges: .*got an array of shape \(2, 2, 1\)"),
        (5, r"^edges: expected \(tail, head\) pairs.*got int 5"),
        ([1, 2, 3], r"^edges\[0\]: expected a \(tail, head\) pair, got int 1"),
        (["ab", "bc"], r"^edges\[0\]: expected a \(tail, head\) pair, got str 'ab'"),
    ],
)  # fmt: skip
def test_edges_that_are_not_pairs_are_refused(edges, match) -> None:
    # a flat array used to raise "'numpy.int64' object is not iterable", and a string
    # edge "ab" used to split into the edge ('a', 'b')
    with pytest.raises(ArgumentTypeError, match=match) as info:
        Digraph.from_edges(edges)
    assert isinstance(info.value, TypeError)


@pytest.mark.parametrize(
    ("weights", "match"),
    [
        ([True, True], r"^weights: expected positive numbers .*got a boolean True at index \[0\]"),
        (np.array([1.0, 2.0]).astype(str), r"^weights: .*got a string '1\.0' at index \[0\]"),
        ([1.0, "0.3"], r"^weights: .*got a string '0\.3' at index \[1\]"),
        ([1.0, 2 + 0j], r"^weights: .*got a complex number \(2\+0j\) at index \[1\]"),
    ],
)  # fmt: skip
def test_weights_are_numbers(weights, match) -> None:
    # True counted as a weight of 1 and "0.3" was parsed, while a scenario file refuses both
    with pytest.raises(GraphError, match=match):
        Digraph.from_edges([(1, 2), (2, 1)], weights)
    with pytest.raises(GraphError, match=match):
        Digraph.from_edges([(1, 2), (2, 1)]).with_weights(weights)


def test_networkx_weight_that_is_not_a_number() -> None:
    G = nx.DiGraph([(1, 2), (2, 1)])
    G.edges[2, 1]["weight"] = "0.3"
    with pytest.raises(GraphError, match=r"^G: edge \(2, 1\) has weight='0\.3' \(str\); .*"
                       r"set G\.edges\[2, 1\]\['weight'\] to a float"):  # fmt: skip
        Digraph.from_networkx(G)
    G.edges[2, 1]["weight"] = True
    with pytest.raises(GraphError, match=r"has weight=True \(bool\)"):
        Digraph.from_networkx(G)


def test_multidigraph_is_refused_for_its_parallel_edges() -> None:
    # the advice was "orient it first", and the message held a cut-off object repr
    from edgeagree.errors import ArgumentTypeError

    M = nx.MultiDiGraph([(1, 2), (1, 2), (2, 1)])
    want = (
        r"got a MultiDiGraph with 1 parallel edge \(edges that repeat a \(tail, head\) pair\); "
        r"collapse them into one edge per pair first, e.g\. networkx\.DiGraph\(G\)"
    )
    with pytest.raises(GraphError, match=r"^G: expected a networkx\.DiGraph, " + want):
        Digraph.from_networkx(M)
    with pytest.raises(ArgumentTypeError, match=r"^g: expected a Digraph .*, " + want) as info:
        laplacian(M)
    assert "orient" not in str(info.value) and "<networkx" not in str(info.value)
    with pytest.raises(ArgumentTypeError, match=r"got an undirected Graph \(2 nodes, 1 edges\); "
                       r"orient it first"):  # fmt: skip
        laplacian(nx.Graph([(1, 2)]))


def test_adjacency_of_strings_is_refused() -> None:
    with pytest.raises(GraphError, match=r"^A: expected real numbers, got a string '0'"):
        Digraph.from_adjacency([["0", "1"], ["1", "0"]])
    pattern = Digraph.from_adjacency(np.array([[0, 1], [1, 0]], bool))  # a 0/1 pattern
    assert pattern.weights.tolist() == [1.0, 1.0]


def test_unknown_node() -> None:
    with pytest.raises(GraphError, match=r"edges\[0\]: unknown head node 9"):
        Digraph.from_edges([(1, 9)], nodes=[1, 2])


def test_bad_adjacency() -> None:
    with pytest.raises(GraphError, match="square"):
        Digraph.from_adjacency(np.ones((2, 3)))
    with pytest.raises(GraphError, match="nonnegative"):
        Digraph.from_adjacency([[0, -1], [1, 0]])
    with pytest.raises(GraphError, match="self-loop"):
        Digraph.from_adjacency([[1, 0], [1, 0]])


def test_roots_of_paper_graph() -> None:
    # 1 -> 2 -> 3 -> 5 -> 1 is a cycle; node 4 is a sink reached from 3.
    g = Digraph.from_edges(PAPER_EDGES, PAPER_W)
    assert roots(g) == (1, 2, 3, 5)
    assert is_quasi_strongly_connected(g)


def test_not_quasi_strongly_connected_names_the_groups() -> None:
    g = Digraph.from_edges([(1, 2), (3, 2), (4, 5)], nodes=[1, 2, 3, 4, 5])
    assert roots(g) == ()
    assert not is_quasi_strongly_connected(g)
    with pytest.raises(NotQuasiStronglyConnectedError, match=r"3 groups.*\[1\]; \[3\]; \[4\]"):
        require_quasi_strongly_connected(g)


def _random_digraph(rng: np.random.Generator) -> Digraph:
    """A digraph of 1-12 nodes, its edges in a random order, often with a spanning tree."""
    N = int(rng.integers(1, 13))
    pairs = [(j, i) for j in range(N) for i in range(N) if j != i]
    k = int(rng.integers(0, len(pairs) + 1)) if pairs else 0
    pick = rng.permutation(len(pairs))[: min(k, int(rng.integers(N - 1, 3 * N + 1)))]
    return Digraph.from_edges([pairs[p] for p in pick], nodes=list(range(N)))


def _search(g: Digraph) -> tuple:
    """Everything the graph searches return, errors included."""
    try:
        req: object = require_quasi_strongly_connected(g)
    except NotQuasiStronglyConnectedError as exc:
        req = str(exc)
    found = [reachable(g, n).tolist() for n in range(g.num_nodes)]
    trees = [bfs_tree_edges(g, g.nodes.index(r)).tolist() for r in roots(g)]
    return roots(g), is_quasi_strongly_connected(g), req, found, trees


def test_python_searches_equal_scipy_csgraph(monkeypatch) -> None:
    # small graphs are searched in Python (no scipy.sparse at a cold start); scipy's
    # connected_components and breadth_first_order are the reference, orders included
    rng = np.random.default_rng(15)
    graphs = [_random_digraph(rng) for _ in range(300)]
    graphs.append(Digraph.from_edges(PAPER_EDGES, PAPER_W))
    python = [_search(g) for g in graphs]
    monkeypatch.setattr(graph_mod, "PY_SEARCH_MAX_EDGES", -1)
    scipy_ = [_search(g) for g in graphs]
    assert python == scipy_
    assert sum(r[1] for r in python) > 100 and sum(not r[1] for r in python) > 50


def test_dense_size_guard() -> None:
    with pytest.raises(TooLargeError, match=r"E: a dense 100000 x 200000 matrix needs .* GiB"):
        check_dense_size(100_000, 200_000, "E")
    n = 200_000
    rng = np.random.default_rng(0)
    g = Digraph(tuple(range(n)), np.arange(n - 1), np.arange(1, n), rng.uniform(0.5, 1, n - 1))
    with pytest.raises(TooLargeError, match="use sparse=True"):
        incidence(g)
    assert incidence(g, sparse=True).nnz == 2 * (n - 1)


@pytest.mark.parametrize(
    ("text", "match"),
    [
        ("tail,head,weight\n1,2,0.5\n2,3,abc\n", r"data row 2: weight 'abc' is not a number"),
        ("tail,head,weight\n1,2,0.5\n2,3,\n", r"data row 2: missing weight"),
        ("1,2\n2,2\n", r"data row 2: self-loop at node 2"),
        ("1,2,1\n1,2,3\n", r"data row 2: duplicate of data row 1"),
        ("1,2,-1\n", r"data row 1: expected a positive finite number"),
        ("1,2,3,4\n", r"expected rows 'tail,head' or 'tail,head,weight', got 4 columns"),
        ("a,b\n,c\n", r"data row 2: missing node label"),
        ("", r"malformed edge list"),
    ],
)
def test_bad_csv_names_file_and_row(tmp_path, text, match) -> None:
    from edgeagree.errors import ConfigError

    path = tmp_path / "e.csv"
    path.write_text(text)
    with pytest.raises(ConfigError, match=match) as info:
        Digraph.from_csv(path)
    assert str(path) in str(info.value)


def test_csv_labels_comments_and_defaults(tmp_path) -> None:
    path = tmp_path / "e.csv"
    path.write_text("# a comment\nTail, Head\nb, a\nc, b\n")
    g = Digraph.from_csv(path)
    assert g.nodes == ("a", "b", "c")
    assert g.edges == [("b", "a"), ("c", "b")]
    np.testing.assert_array_equal(g.weights, [1.0, 1.0])
    path.write_text("10,2,0.5\n2,3,1e-3\n")
    g = Digraph.from_csv(path)
    assert g.nodes == (2, 3, 10)
    assert g.edges == [(10, 2), (2, 3)]
    with pytest.raises(Exception, match="cannot read edge list"):
        Digraph.from_csv(tmp_path / "missing.csv")
    with pytest.raises(Exception, match="is a folder"):
        Digraph.from_csv(tmp_path)
    path.write_bytes("\ufefftail,head\n1,2\n".encode())  # a byte-order mark
    assert Digraph.from_csv(path).nodes == (1, 2)
