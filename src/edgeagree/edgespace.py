"""The spanning-tree view of the edge space (Sec. 2 and Sec. 3.2 of the paper).

For a quasi-strongly connected digraph with a directed spanning tree ``G_T`` and co-tree
``G_C``, edges are permuted to ``[tree, co-tree]`` so that ``E = [E_T E_C]`` and

* ``T = (E_T^T E_T)^{-1} E_T^T E_C`` with ``E_T T = E_C`` (Eq. (2)),
* ``R = [I  T]`` with ``E = E_T R`` (Eqs. (3)-(4)); the rows of ``R`` span the cut space and
  the rows of ``[-T^T  I]`` the flow space ``N(E)``,
* ``theta_e``: an orthonormal basis of the flow space, ``S_e = [R^T  theta_e]`` and
  ``S_e^{-1} = [(R R^T)^{-1} R ; theta_e^T]``,
* the essential edge Laplacian ``L_hat_e = E_T^T E_odot^w R^T`` and ``L_hat_O = E_T^T E_odot^w``
  with ``S_e^{-1} L_e S_e = [[L_hat_e, E_T^T E_odot^w theta_e], [0, 0]]`` (Eq. (simtrans)).

All matrices of [`EdgeSpace`][edgeagree.edgespace.EdgeSpace] are in the permuted edge order
``order``: column ``c`` of
``L_hat_O`` belongs to the graph's edge ``order[c]``. ``T`` is computed exactly from tree
paths (``T[k, c] = +1`` when tree edge ``k`` lies on the root path of the head of co-tree edge
``c`` only, ``-1`` when on that of its tail only), not by a floating-point solve.

Dense objects here are inherently dense (``T``, ``S_e``, spectra); building them for a graph
too large to hold them raises [`TooLargeError`][edgeagree.errors.TooLargeError].
"""

from __future__ import annotations

from collections.abc import Hashable, Sequence
from dataclasses import dataclass, field
from functools import cached_property
from typing import Any

import numpy as np
from numpy.typing import NDArray

from ._html import html_table
from ._validate import positive_number
from .errors import ArgumentTypeError, ConfigError, TooLargeError
from .graph import (
    Digraph,
    as_digraph,
    bfs_tree_edges,
    check_dense_size,
    incidence,
    is_networkx,
    laplacian,
    reachable,
    read_only,
    require_quasi_strongly_connected,
    weighted_in_incidence,
)

__all__ = [
    "SPECTRAL_MAX",
    "EdgeSpace",
    "LemmaCheck",
    "check_lemmas",
    "decompose",
    "edge_space_report",
]

#: Largest N or L for which O(n^3) spectral computations run before refusing.
SPECTRAL_MAX = 4000

Array = NDArray[np.float64]


@dataclass(frozen=True, eq=False)
class EdgeSpace:
    """Spanning-tree decomposition of a quasi-strongly connected digraph.

    Build it with [`decompose()`][edgeagree.edgespace.decompose]. Every matrix attribute is
    computed on first access and then cached; all are read-only.

    Attributes
    ----------
    graph : Digraph
        The digraph.
    root : hashable
        The root of the directed spanning tree.
    tree_edges : (N-1,) ndarray of int
        Graph edge positions (0-based) of the tree, in the order of the rows of ``T``.
    cotree_edges : (L-N+1,) ndarray of int
        Graph edge positions of the co-tree, in the order of the columns of ``T``.
    order : (L,) ndarray of int
        ``concatenate([tree_edges, cotree_edges])``: the edge permutation to ``[E_T E_C]``.
    """

    graph: Digraph
    root: Hashable
    tree_edges: NDArray[np.int64]
    cotree_edges: NDArray[np.int64]
    _parent_edge: NDArray[np.int64] = field(repr=False)

    def _repr_html_(self) -> str:
        g = self.graph
        label = self.edge_label
        rows = [
            ("nodes, edges", f"{g.num_nodes}, {g.num_edges}"),
            ("root", self.root),
            ("tree edges", self.n_tree),
            ("co-tree edges", self.n_cotree),
            ("tree (tail, head)", ", ".join(str(label(c)) for c in range(min(self.n_tree, 8)))),
        ]
        return html_table("EdgeSpace", rows)

    @property
    def order(self) -> NDArray[np.int64]:
        """Permutation of the graph's edges to ``[tree, co-tree]``."""
        return read_only(np.concatenate([self.tree_edges, self.cotree_edges]))

    @property
    def n_tree(self) -> int:
        """N - 1, the number of tree edges."""
        return int(self.tree_edges.size)

    @property
    def n_cotree(self) -> int:
        """L - N + 1, the number of co-tree edges (independent cycles)."""
        return int(self.cotree_edges.size)

    def _dense(self, rows: int, cols: int, what: str) -> None:
        check_dense_size(rows, cols, what)

    @cached_property
    def E(self) -> Array:
        """Incidence ``[E_T E_C]`` (N x L), columns in the permuted order."""
        self._dense(self.graph.num_nodes, self.graph.num_edges, "E")
        return read_only(np.asarray(incidence(self.graph))[:, self.order])

    @cached_property
    def E_T(self) -> Array:
        """Tree incidence ``E_T`` (N x (N-1))."""
        return read_only(self.E[:, : self.n_tree])

    @cached_property
    def E_C(self) -> Array:
        """Co-tree incidence ``E_C`` (N x (L-N+1))."""
        return read_only(self.E[:, self.n_tree :])

    @cached_property
    def E_odot_w(self) -> Array:
        """Weighted in-incidence ``E_odot^w`` (N x L), permuted."""
        self._dense(self.graph.num_nodes, self.graph.num_edges, "E_odot^w")
        return read_only(np.asarray(weighted_in_incidence(self.graph))[:, self.order])

    @cached_property
    def L_e(self) -> Array:
        """Edge Laplacian ``L_e = E^T E_odot^w`` (L x L) in the permuted order."""
        self._dense(self.graph.num_edges, self.graph.num_edges, "L_e")
        return read_only(self.E.T @ self.E_odot_w)

    @cached_property
    def path_matrix(self) -> Array:
        """``D`` (N x (N-1)): ``D[n, k] = 1`` when tree edge ``k`` is on the root-to-n path.

        Node states satisfy ``x_n = x_root - sum_k D[n, k] x_T[k]``.
        """
        N = self.graph.num_nodes
        self._dense(N, self.n_tree, "tree path matrix")
        row_of = {int(e): r for r, e in enumerate(self.tree_edges)}
        D = np.zeros((N, self.n_tree))
        for n in _topological(self._parent_edge, self.graph):
            k = int(self._parent_edge[n])
            if k >= 0:
                D[n] = D[self.graph.tails[k]]
                D[n, row_of[k]] = 1.0
        return read_only(D)

    @cached_property
    def T(self) -> Array:
        """``T`` ((N-1) x (L-N+1)) with ``E_T T = E_C`` (Eq. (2)); entries in {-1, 0, 1}."""
        self._dense(self.n_tree, self.n_cotree, "T")
        D = self.path_matrix
        c = self.cotree_edges
        return read_only((D[self.graph.heads[c]] - D[self.graph.tails[c]]).T)

    @cached_property
    def R(self) -> Array:
        """``R = [I  T]`` ((N-1) x L), Eq. (3); its rows span the cut space."""
        self._dense(self.n_tree, self.graph.num_edges, "R")
        return read_only(np.hstack([np.eye(self.n_tree), self.T]))

    @property
    def cut_basis(self) -> Array:
        """Rows spanning the cut space (the column space of ``E^T``): ``R``."""
        return self.R

    @cached_property
    def flow_basis(self) -> Array:
        """Rows spanning the flow space ``N(E)``: ``[-T^T  I]`` ((L-N+1) x L)."""
        self._dense(self.n_cotree, self.graph.num_edges, "flow basis")
        return read_only(np.hstack([-self.T.T, np.eye(self.n_cotree)]))

    @cached_property
    def theta_e(self) -> Array:
        """Orthonormal basis of the flow space (L x (L-N+1)): ``E theta_e = 0``."""
        if self.n_cotree == 0:
            return read_only(np.zeros((self.graph.num_edges, 0)))
        q, _ = np.linalg.qr(self.flow_basis.T)
        return read_only(q)

    @cached_property
    def S_e(self) -> Array:
        """Similarity ``S_e = [R^T  theta_e]`` (L x L)."""
        self._dense(self.graph.num_edges, self.graph.num_edges, "S_e")
        return read_only(np.hstack([self.R.T, self.theta_e]))

    @cached_property
    def S_e_inv(self) -> Array:
        """``S_e^{-1} = [(R R^T)^{-1} R ; theta_e^T]`` (L x L), as printed in Sec. 3.2."""
        import scipy.linalg as sla  # here, not at import: ~0.3 s of every cold start

        self._dense(self.graph.num_edges, self.graph.num_edges, "S_e^{-1}")
        R = self.R
        top = sla.solve(R @ R.T, R, assume_a="pos")
        return read_only(np.vstack([top, self.theta_e.T]))

    @cached_property
    def L_hat_O(self) -> Array:
        """``L_hat_O = E_T^T E_odot^w`` ((N-1) x L)."""
        self._dense(self.n_tree, self.graph.num_edges, "L_hat_O")
        return read_only(self.E_T.T @ self.E_odot_w)

    @cached_property
    def L_hat_e(self) -> Array:
        """Essential edge Laplacian ``L_hat_e = E_T^T E_odot^w R^T`` ((N-1) x (N-1))."""
        self._dense(self.n_tree, self.n_tree, "L_hat_e")
        return read_only(self.L_hat_O @ self.R.T)

    @cached_property
    def similarity_coupling(self) -> Array:
        """Upper-right block ``E_T^T E_odot^w theta_e`` of Eq. (simtrans)."""
        return read_only(self.L_hat_O @ self.theta_e)

    def edge_label(self, c: int) -> tuple[Hashable, Hashable]:
        """The ``(tail, head)`` labels of permuted edge ``c``."""
        k = int(self.order[c])
        return self.graph.nodes[self.graph.tails[k]], self.graph.nodes[self.graph.heads[k]]


def _topological(parent_edge: NDArray[np.int64], g: Digraph) -> list[int]:
    """Nodes ordered so that each comes after its tree parent."""
    N = g.num_nodes
    children: list[list[int]] = [[] for _ in range(N)]
    root = -1
    for n in range(N):
        k = int(parent_edge[n])
        if k < 0:
            root = n
        else:
            children[int(g.tails[k])].append(n)
    out, stack = [], [root]
    while stack:
        n = stack.pop()
        out.append(n)
        stack.extend(children[n])
    return out


def decompose(
    g: Digraph, tree_edges: Sequence[int] | None = None, root: Hashable | None = None
) -> EdgeSpace:
    """Split the edges of ``g`` into a directed spanning tree and its co-tree.

    Parameters
    ----------
    g : Digraph
        A quasi-strongly connected digraph.
    tree_edges : sequence of int, optional
        0-based positions of the ``N - 1`` edges of a directed spanning tree, in the order
        wanted for the rows of ``T``. When omitted, a breadth-first tree from ``root`` is used,
        its edges in ascending edge order.
    root : hashable, optional
        Root label for the automatic tree; the first root in node order when omitted.

    Returns
    -------
    EdgeSpace

    Raises
    ------
    NotQuasiStronglyConnectedError
        If ``g`` has no directed spanning tree.
    ConfigError
        If ``tree_edges`` is not a directed spanning tree of ``g`` or ``root`` is no root.

    Examples
    --------
    >>> g = Digraph.from_edges([(1, 2), (2, 3), (3, 4), (3, 5), (5, 1)])
    >>> es = decompose(g)
    >>> es.tree_edges.tolist(), es.cotree_edges.tolist()
    ([0, 1, 2, 3], [4])
    >>> es.T.ravel().tolist()
    [-1.0, -1.0, 0.0, -1.0]
    """
    if not (isinstance(g, Digraph) or is_networkx(g, "DiGraph")):
        raise ArgumentTypeError(
            f"expected a Digraph, got {type(g).__name__}; build one with Digraph.from_edges"
            "(...), or use load_scenario(...).edge_space() for a scenario",
            field="g",
        )
    g = as_digraph(g)
    automatic = tree_edges is None and root is None and g.num_edges <= _SPLITS_MAX_EDGES
    key = (g.num_nodes, g.tails.tobytes(), g.heads.tobytes()) if automatic else None
    split = _SPLITS.get(key) if key is not None else None
    if split is None:
        split = _split(g, tree_edges, root)
        if key is not None:
            if len(_SPLITS) >= _SPLITS_KEPT:
                _SPLITS.clear()  # atomic: runs on threads may share the cache
            _SPLITS[key] = split
    root_pos, tree, cotree, parent = split
    return EdgeSpace(g, g.nodes[root_pos], tree, cotree, parent)


Split = tuple[int, NDArray[np.int64], NDArray[np.int64], NDArray[np.int64]]

#: The automatic splits of the last graphs, by their structure (node count, tails, heads: all
#: the split depends on), so that a key cannot go stale; up to 32, then forgotten at once. A
#: run of ``simulate_system`` without an edge space splits the same graph each call (0.1 ms
#: of a 1 ms run of the paper's system).
_SPLITS: dict[tuple[int, bytes, bytes], Split] = {}
_SPLITS_KEPT = 32
_SPLITS_MAX_EDGES = 100_000


def _split(g: Digraph, tree_edges: Sequence[int] | None, root: Hashable | None) -> Split:
    """The root position, tree, co-tree and parent edges of ``decompose``, read-only."""
    roots = require_quasi_strongly_connected(g)
    if tree_edges is None:
        r = _choose_root(g, roots, root)
        tree = np.sort(bfs_tree_edges(g, g.nodes.index(r)))
    else:
        tree = _validate_tree(g, tree_edges)
    parent = np.full(g.num_nodes, -1, dtype=np.int64)
    parent[g.heads[tree]] = tree
    root_pos = int(np.flatnonzero(parent < 0)[0])
    in_tree = np.zeros(g.num_edges, dtype=bool)
    in_tree[tree] = True
    cotree = np.flatnonzero(~in_tree)
    return root_pos, read_only(tree), read_only(cotree), read_only(parent)


def _choose_root(g: Digraph, roots: tuple[Hashable, ...], root: Hashable | None) -> Hashable:
    if root is None:
        return roots[0]
    if root not in roots:
        raise ConfigError(
            f"expected one of the roots {list(roots)[:10]} (nodes that reach every node), "
            f"got {root!r}",
            field="root",
        )
    return root


def _validate_tree(g: Digraph, tree_edges: Sequence[int]) -> NDArray[np.int64]:
    N, L = g.num_nodes, g.num_edges
    try:
        tree = np.asarray(tree_edges, dtype=np.int64).ravel()
    except (TypeError, ValueError):
        msg = f"expected edge positions, got {tree_edges!r}"
        raise ConfigError(msg, field="tree_edges") from None
    if tree.size != N - 1:
        raise ConfigError(
            f"a spanning tree of {N} nodes has {N - 1} edges, got {tree.size}", field="tree_edges"
        )
    if tree.size and (tree.min() < 0 or tree.max() >= L):
        raise ConfigError(
            f"edge positions must lie in [0, {L}), got {tree.tolist()}", field="tree_edges"
        )
    if np.unique(tree).size != tree.size:
        raise ConfigError(f"edge positions repeat: {tree.tolist()}", field="tree_edges")
    heads = g.heads[tree]
    if np.unique(heads).size != heads.size:
        dup = g.nodes[int(np.argmax(np.bincount(heads)))]
        raise ConfigError(
            f"node {dup!r} is the head of two tree edges; in a directed spanning tree every "
            "node but the root has exactly one incoming tree edge",
            field="tree_edges",
        )
    sub = Digraph(g.nodes, g.tails[tree], g.heads[tree], np.ones(tree.size))
    root_pos = int(np.setdiff1d(np.arange(N), heads)[0])
    if reachable(sub, root_pos).size != N:
        raise ConfigError(
            f"the given edges contain a cycle and do not reach every node from "
            f"{g.nodes[root_pos]!r}; they are not a directed spanning tree",
            field="tree_edges",
        )
    return tree


# ===================================================================== lemma checks
@dataclass(frozen=True)
class LemmaCheck:
    """Outcome of one numerical check of a statement of the paper.

    Attributes
    ----------
    name : str
        Short identifier (``"lemma1"``, ...).
    statement : str
        What is checked, in words.
    holds : bool
        Whether it held within ``tol``.
    details : dict
        The numbers behind the verdict (errors, counts, tolerances).
    """

    name: str
    statement: str
    holds: bool
    details: dict[str, Any]

    def to_dict(self) -> dict[str, Any]:
        """JSON-ready form."""
        return {
            "name": self.name,
            "statement": self.statement,
            "holds": self.holds,
            **{k: _jsonable(v) for k, v in self.details.items()},
        }


def _jsonable(v: Any) -> Any:
    if isinstance(v, np.generic):
        return v.item()
    if isinstance(v, np.ndarray):
        return v.tolist()
    return v


def _require_spectral(n: int, what: str) -> None:
    if n > SPECTRAL_MAX:
        raise TooLargeError(
            f"{what}: a dense eigen-decomposition of size {n} is O(n^3) and over the limit of "
            f"{SPECTRAL_MAX}; check the lemmas on a smaller graph (they hold for every "
            "quasi-strongly connected digraph)"
        )


def _nonzero(eigs: NDArray[Any], count: int) -> NDArray[Any]:
    return eigs[np.argsort(-np.abs(eigs), kind="stable")[:count]]


def _match_error(a: NDArray[Any], b: NDArray[Any]) -> float:
    from scipy.optimize import linear_sum_assignment  # here, not at import: ~0.5 s cold

    if a.size == 0:
        return 0.0
    cost = np.abs(a[:, None] - b[None, :])
    r, c = linear_sum_assignment(cost)
    return float(cost[r, c].max())


def check_lemmas(es: EdgeSpace | Digraph, rtol: float = 1e-8) -> tuple[LemmaCheck, ...]:
    """Check Lemmas 1-3 and the block form of Eq. (simtrans) numerically on ``es``.

    Parameters
    ----------
    es : EdgeSpace or Digraph
        The decomposition to check (a digraph is decomposed with its automatic tree).
    rtol : float
        Tolerance relative to ``max(1, ||L_e||_2)``.

    Returns
    -------
    tuple of LemmaCheck
        ``lemma1`` (shared nonzero spectrum of ``L_G`` and ``L_e`` in the open right
        half-plane), ``lemma2`` (``L - N + 1`` zero eigenvalues of ``L_e``; zero a simple root
        of its minimal polynomial when the co-tree is not empty), ``lemma3`` (``L_hat_e`` holds
        exactly the nonzero eigenvalues) and ``simtrans``.
    """
    rtol = positive_number("rtol", rtol)
    if not isinstance(es, EdgeSpace):
        if not (isinstance(es, Digraph) or is_networkx(es, "DiGraph")):
            raise ArgumentTypeError(
                f"expected an EdgeSpace or a Digraph, got {type(es).__name__} {es!r:.60}",
                field="es",
            )
        es = decompose(as_digraph(es, "es"))
    g = es.graph
    N, L = g.num_nodes, g.num_edges
    _require_spectral(max(N, L), "check_lemmas")
    L_e = es.L_e
    scale = max(1.0, float(np.linalg.norm(L_e, 2)))
    tol = rtol * scale
    eig_G = np.linalg.eigvals(np.asarray(laplacian(g)))
    eig_e = np.linalg.eigvals(L_e)
    eig_hat = np.linalg.eigvals(es.L_hat_e) if N > 1 else np.zeros(0, complex)
    nz_G, nz_e = _nonzero(eig_G, N - 1), _nonzero(eig_e, N - 1)
    return (
        _lemma1(nz_G, nz_e, tol),
        _lemma2(L_e, eig_e, N, L, tol),
        _lemma3(eig_hat, nz_e, tol),
        _simtrans(es, tol),
    )


def _lemma1(nz_G: NDArray[Any], nz_e: NDArray[Any], tol: float) -> LemmaCheck:
    err = _match_error(nz_G, nz_e)
    min_re = float(nz_G.real.min()) if nz_G.size else float("inf")
    return LemmaCheck(
        "lemma1",
        "L_G and L_e have the same N-1 nonzero eigenvalues, all in the open right half-plane",
        err <= tol and min_re > tol,
        {"max_eigenvalue_mismatch": err, "min_real_part": min_re, "tol": tol},
    )


def _lemma2(L_e: Array, eig_e: NDArray[Any], N: int, L: int, tol: float) -> LemmaCheck:
    zeros = int(np.sum(np.abs(eig_e) <= np.sqrt(tol)))
    rank = int(np.linalg.matrix_rank(L_e, tol=tol)) if L else 0
    rank2 = int(np.linalg.matrix_rank(L_e @ L_e, tol=tol)) if L else 0
    semisimple = rank == rank2 == N - 1
    return LemmaCheck(
        "lemma2",
        "L_e has L-N+1 zero eigenvalues; zero is a simple root of its minimal polynomial "
        "(rank L_e = rank L_e^2 = N-1)",
        zeros == L - N + 1 and semisimple,
        {
            "zero_eigenvalues": zeros,
            "expected_zero_eigenvalues": L - N + 1,
            "rank_L_e": rank,
            "rank_L_e_squared": rank2,
            "tol": tol,
        },
    )


def _lemma3(eig_hat: NDArray[Any], nz_e: NDArray[Any], tol: float) -> LemmaCheck:
    err = _match_error(eig_hat, nz_e)
    min_abs = float(np.abs(eig_hat).min()) if eig_hat.size else float("inf")
    return LemmaCheck(
        "lemma3",
        "the essential edge Laplacian L_hat_e holds exactly the N-1 nonzero eigenvalues of L_e",
        err <= tol and min_abs > tol,
        {"max_eigenvalue_mismatch": err, "min_abs_eigenvalue": min_abs, "tol": tol},
    )


def _simtrans(es: EdgeSpace, tol: float) -> LemmaCheck:
    n = es.n_tree
    M = es.S_e_inv @ es.L_e @ es.S_e
    expected = np.zeros_like(M)
    expected[:n, :n] = es.L_hat_e
    expected[:n, n:] = es.similarity_coupling
    inv_err = float(np.abs(es.S_e_inv @ es.S_e - np.eye(M.shape[0])).max()) if M.size else 0.0
    err = float(np.abs(M - expected).max()) if M.size else 0.0
    return LemmaCheck(
        "simtrans",
        "S_e^{-1} L_e S_e = [[L_hat_e, E_T^T E_odot^w theta_e], [0, 0]]",
        err <= tol and inv_err <= tol,
        {"max_block_error": err, "max_inverse_error": inv_err, "tol": tol},
    )


def _complex_list(eigs: np.ndarray) -> list[list[float]]:
    order = np.lexsort((eigs.imag, eigs.real))
    return [[float(z.real), float(z.imag)] for z in eigs[order]]


def edge_space_report(es: EdgeSpace) -> dict[str, Any]:
    """The edge-space algebra of ``es`` as plain data (what ``edgeagree graph`` prints).

    Edges are numbered 1-based, as in the paper and in scenario files; matrices are in
    tree/co-tree order; eigenvalues are ``[real, imag]`` pairs sorted by real part. Above
    ``SPECTRAL_MAX`` nodes or edges the dense matrices and the lemma checks are left out
    (with a note saying so).
    """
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
