"""Weighted digraphs and their matrices (Sec. 2 of the paper).

Conventions (those of the paper, used throughout edgeagree):

* An edge ``e_k = (j, i)`` points from the **tail** ``j`` to the **head** ``i``. Agent ``i``
  (the head) measures ``x_j - x_i``; the adjacency entry is ``a_ij = w_k > 0``.
* Incidence ``E`` (N x L): ``E[j, k] = +1`` at the tail, ``E[i, k] = -1`` at the head. So
  ``E^T x`` is the vector of edge states ``x_tail - x_head``. NetworkX's oriented incidence
  matrix has the opposite sign (-1 at the tail);
  [`incidence_from_networkx_sign()`][edgeagree.graph.incidence_from_networkx_sign] converts.
* In-incidence ``E_odot`` (N x L): ``E_odot[i, k] = -1`` at the head, 0 elsewhere; weighted
  ``E_odot^w = E_odot W`` with ``W = diag(w)``.
* Graph Laplacian ``L_G = E_odot^w E^T = Delta - A`` (in-degree Laplacian, ``Delta_ii =
  sum_j a_ij``) and edge Laplacian ``L_e = E^T E_odot^w`` (Eq. (1) of the paper).

Every matrix is a pure function of an immutable [`Digraph`][edgeagree.graph.Digraph]. Each comes
dense
(``numpy.ndarray``) or sparse (``scipy.sparse.csr_array``, ``sparse=True``); the sparse forms
cost memory linear in the edges and are built in seconds for millions of edges.
"""

from __future__ import annotations

import re
import sys
from collections.abc import Hashable, Iterable, Sequence
from dataclasses import dataclass
from pathlib import Path
from typing import TYPE_CHECKING, Any, TypeAlias

import numpy as np
from numpy.typing import ArrayLike, NDArray

from ._validate import not_real, real_array
from .errors import (
    ArgumentTypeError,
    ConfigError,
    GraphError,
    NotQuasiStronglyConnectedError,
    TooLargeError,
)

if TYPE_CHECKING:  # both imported where they are used: ~1 s of every cold start together
    import networkx as nx
    import scipy.sparse as sp

__all__ = [
    "DENSE_MAX_BYTES",
    "PY_SEARCH_MAX_EDGES",
    "Digraph",
    "adjacency",
    "as_digraph",
    "bfs_tree_edges",
    "check_dense_size",
    "edge_laplacian",
    "in_incidence",
    "incidence",
    "incidence_from_networkx_sign",
    "is_networkx",
    "is_quasi_strongly_connected",
    "laplacian",
    "reachable",
    "read_only",
    "require_quasi_strongly_connected",
    "roots",
    "weight_matrix",
    "weighted_in_incidence",
]

#: Largest dense matrix (in bytes) that the library builds before refusing with TooLargeError.
DENSE_MAX_BYTES = 2 * 1024**3

#: A dense ``ndarray`` or, with ``sparse=True``, a ``scipy.sparse.csr_array``.
Matrix: TypeAlias = "NDArray[np.float64] | sp.csr_array"


def read_only(a: NDArray[Any]) -> NDArray[Any]:
    """A contiguous copy-if-needed of ``a`` that cannot be written (frozen inputs)."""
    a = np.ascontiguousarray(a)
    a.setflags(write=False)
    return a


@dataclass(frozen=True, eq=False)
class Digraph:
    """An immutable weighted digraph with edges ``e_k = (tail, head)``.

    Build one with [`from_edges()`][edgeagree.graph.Digraph.from_edges],
    [`from_adjacency()`][edgeagree.graph.Digraph.from_adjacency],
    [`from_networkx()`][edgeagree.graph.Digraph.from_networkx] or
    [`from_csv()`][edgeagree.graph.Digraph.from_csv] rather than calling the constructor directly.

    Attributes
    ----------
    nodes : tuple of hashable
        Node labels in their fixed order (row order of ``E``).
    tails, heads : (L,) ndarray of int64
        Positions in ``nodes`` of each edge's tail ``j`` and head ``i``; read-only.
    weights : (L,) ndarray of float64
        Positive finite edge weights ``w_k = a_ij``; read-only.

    Examples
    --------
    >>> g = Digraph.from_edges([(1, 2), (2, 3), (3, 1)], weights=[1.0, 2.0, 0.5])
    >>> g.num_nodes, g.num_edges
    (3, 3)
    >>> g.edges[1]
    (2, 3)
    """

    nodes: tuple[Hashable, ...]
    tails: NDArray[np.int64]
    heads: NDArray[np.int64]
    weights: NDArray[np.float64]

    def __post_init__(self) -> None:
        _validate_arrays(self.nodes, self.tails, self.heads, self.weights)
        object.__setattr__(self, "tails", read_only(np.asarray(self.tails, dtype=np.int64)))
        object.__setattr__(self, "heads", read_only(np.asarray(self.heads, dtype=np.int64)))
        object.__setattr__(self, "weights", read_only(np.asarray(self.weights, dtype=np.float64)))

    # ----------------------------------------------------------------- constructors
    @classmethod
    def from_edges(
        cls,
        edges: Iterable[Sequence[Hashable]],
        weights: ArrayLike | None = None,
        nodes: Sequence[Hashable] | None = None,
    ) -> Digraph:
        """Build a digraph from ``(tail, head)`` pairs.

        Parameters
        ----------
        edges : iterable of (tail, head)
            Edge ``k`` is ``e_k = (j, i)``: head ``i`` measures relative to tail ``j``.
        weights : (L,) array_like of float, optional
            Positive finite weights; all ones when omitted.
        nodes : sequence of hashable, optional
            The node order. When omitted: the labels sorted if they are mutually comparable,
            else in order of first appearance.

        Raises
        ------
        ArgumentTypeError
            If ``edges`` is not a sequence of pairs (a flat array, a string, a number).
        GraphError
            On self-loops, duplicate edges, unknown node labels, or bad weights.
        """
        pairs = _edge_pairs(edges)
        for k, e in enumerate(pairs):
            if len(e) != 2:
                raise GraphError(
                    f"edges[{k}]: expected a (tail, head) pair, got {e!r}; "
                    "write each edge as [tail, head]"
                )
        if nodes is None:
            nodes = _default_node_order(pairs)
        node_tuple = tuple(nodes)
        index = _node_index(node_tuple)
        tails = np.empty(len(pairs), dtype=np.int64)
        heads = np.empty(len(pairs), dtype=np.int64)
        for k, (j, i) in enumerate(pairs):
            for end, label in (("tail", j), ("head", i)):
                if label not in index:
                    raise GraphError(
                        f"edges[{k}]: unknown {end} node {label!r}; known nodes are "
                        f"{_short(node_tuple)}"
                    )
            tails[k], heads[k] = index[j], index[i]
        w = np.ones(len(pairs)) if weights is None else _as_weights(weights, len(pairs))
        return cls(node_tuple, tails, heads, w)

    @classmethod
    def from_adjacency(
        cls, A: ArrayLike | sp.sparray | sp.spmatrix, nodes: Sequence[Hashable] | None = None
    ) -> Digraph:
        """Build a digraph from the paper's adjacency matrix ``A = [a_ij]``.

        ``a_ij > 0`` means an edge ``(j, i)`` of weight ``a_ij``: row ``i`` lists whom agent
        ``i`` listens to. Edges are ordered by head, then tail (row-major order of ``A``).

        Parameters
        ----------
        A : (N, N) array_like or sparse matrix of float
            Nonnegative, finite, zero diagonal.
        nodes : sequence of hashable, optional
            Node labels; ``0 .. N-1`` when omitted.
        """
        if isinstance(A, str | bytes) or A is None or isinstance(A, Digraph) or is_networkx(A):
            raise ArgumentTypeError(
                f"expected an (N, N) array_like or sparse matrix of numbers, got "
                f"{type(A).__name__} {A!r:.60}",
                field="A",
            )
        if _is_sparse(A):
            import scipy.sparse as sp

            coo = sp.coo_array(A)
            shape = coo.shape
            heads, tails, vals = coo.row, coo.col, coo.data
        else:
            try:
                kind = np.asarray(A).dtype.kind  # a boolean matrix is the 0/1 pattern
                dense = np.asarray(A, np.float64) if kind == "b" else real_array("A", A)
            except ConfigError as exc:
                raise GraphError(str(exc)) from None
            except (TypeError, ValueError):
                raise ArgumentTypeError(
                    f"expected an (N, N) array_like of numbers, got {type(A).__name__} {A!r:.60}",
                    field="A",
                ) from None
            shape = dense.shape
            if dense.ndim != 2:
                raise GraphError(f"A: expected a square (N, N) matrix, got shape {shape}")
            heads, tails = np.nonzero(dense)
            vals = dense[heads, tails]
        if len(shape) != 2 or shape[0] != shape[1]:
            raise GraphError(f"A: expected a square (N, N) matrix, got shape {shape}")
        if not np.all(np.isfinite(vals)) or np.any(vals < 0):
            raise GraphError("A: entries must be finite and nonnegative (a_ij >= 0)")
        keep = vals != 0
        heads, tails, vals = heads[keep], tails[keep], vals[keep]
        order = np.lexsort((tails, heads))
        node_tuple = tuple(range(shape[0])) if nodes is None else tuple(nodes)
        if len(node_tuple) != shape[0]:
            raise GraphError(f"nodes: expected {shape[0]} labels, got {len(node_tuple)}")
        return cls(node_tuple, tails[order], heads[order], vals[order])

    @classmethod
    def from_networkx(cls, G: nx.DiGraph, weight: str = "weight") -> Digraph:
        """Build a digraph from a ``networkx.DiGraph``.

        NetworkX's edge ``(u, v)`` becomes ``e_k = (u, v)``: tail ``u``, head ``v``. Edge order
        and node order are those of ``G``; a missing ``weight`` attribute counts as 1.
        """
        if is_networkx(G, "DiGraph") and G.is_multigraph():
            raise GraphError(f"G: expected a networkx.DiGraph, got {_multidigraph(G)}")
        if not is_networkx(G, "DiGraph"):
            raise GraphError(
                f"G: expected a networkx.DiGraph, got {type(G).__name__}; convert with "
                "networkx.DiGraph(G)"
            )
        edges = list(G.edges(data=weight, default=1.0))
        _check_networkx_weights(edges, weight)
        return cls.from_edges(
            [(u, v) for u, v, _ in edges], [w for _, _, w in edges], nodes=list(G.nodes)
        )

    @classmethod
    def from_csv(cls, path: str | Path) -> Digraph:
        """Read an edge list: one ``tail,head[,weight]`` row per edge.

        A header row is recognised when its first two fields are ``tail`` and ``head`` (any
        case); ``#`` starts a comment that runs to the end of the line (so labels cannot
        contain it); a UTF-8 byte-order mark is ignored. Labels become ints when every label
        is an integer, strings otherwise; nodes are the labels in sorted order. The file is
        parsed by pandas' C reader, so millions of edges take seconds. Errors count data rows
        from 1 (comment lines and the header are not counted), which is also the edge number.

        Raises
        ------
        ConfigError
            Naming the file and the row for unreadable files, wrong field counts, weights that
            are not numbers, and every error of the graph itself (self-loops, duplicates, ...).
        """
        import pandas as pd

        path = Path(path)
        if path.is_dir():
            raise ConfigError("is a folder, not an edge-list file", source=str(path))
        try:
            with path.open(encoding="utf-8-sig") as fh:
                first = next((ln for ln in fh if ln.strip() and not ln.startswith("#")), "")
            head = [c.strip().lower() for c in first.split(",")[:2]]
            has_header = head == ["tail", "head"]
            opts: dict[str, Any] = {
                "header": 0 if has_header else None,
                "comment": "#",
                "skipinitialspace": True,
                "encoding": "utf-8-sig",
            }
            df = pd.read_csv(path, **opts)
            types = pd.api.types
            if not all(types.is_integer_dtype(t) for t in df.dtypes.iloc[:2]) or (
                df.shape[1] == 3
                and not (types.is_numeric_dtype(df.dtypes.iloc[2]) and df.iloc[:, 2].notna().all())
            ):  # labels or weights that are not plain numbers (or NaN): re-read as text
                df = pd.read_csv(path, dtype=str, keep_default_na=False, **opts)
        except OSError as exc:
            raise ConfigError(f"cannot read edge list: {exc.strerror}", source=str(path)) from exc
        except UnicodeDecodeError as exc:
            raise ConfigError(
                f"not a text edge list (byte {exc.object[exc.start]:#04x} at offset {exc.start} "
                "is not UTF-8); expected rows 'tail,head' or 'tail,head,weight'",
                source=str(path),
            ) from None
        except (pd.errors.ParserError, pd.errors.EmptyDataError) as exc:
            msg = " ".join(str(exc).split())
            raise ConfigError(
                f"malformed edge list: {msg}; expected rows 'tail,head' or 'tail,head,weight'",
                source=str(path),
            ) from None
        try:
            return cls._from_frame(df, 1)
        except GraphError as exc:
            # the graph's own checks speak of edges[k] and weights[k]: k + 1 is the data row
            msg = re.sub(
                r"(?:edges|weights)\[(\d+)\]", lambda m: f"data row {int(m.group(1)) + 1}", str(exc)
            )
            raise ConfigError(msg, source=str(path)) from None

    @classmethod
    def _from_frame(cls, df: Any, offset: int) -> Digraph:
        """Digraph from a 2- or 3-column frame; ``offset`` is the file row of frame row 0."""
        if df.shape[1] not in (2, 3) or len(df) == 0:
            raise GraphError(
                f"expected rows 'tail,head' or 'tail,head,weight', got "
                f"{df.shape[1]} columns and {len(df)} rows"
            )
        import pandas as pd

        if all(pd.api.types.is_integer_dtype(t) for t in df.dtypes.iloc[:2]):
            labels: NDArray[Any] = df.iloc[:, :2].to_numpy(np.int64)
        else:
            labels = _text_labels(df.iloc[:, :2].astype(str), offset)
        w = _csv_weights(df, offset)
        uniq, inverse = np.unique(labels.ravel(), return_inverse=True)
        pos = inverse.reshape(-1, 2)
        nodes = tuple(int(u) if isinstance(u, int | np.integer) else str(u) for u in uniq)
        return cls(nodes, pos[:, 0], pos[:, 1], w)

    def to_networkx(self) -> nx.DiGraph:
        """Return a ``networkx.DiGraph`` with the same nodes, edges (tail -> head) and weights."""
        import networkx as nx

        G = nx.DiGraph()
        G.add_nodes_from(self.nodes)
        G.add_weighted_edges_from(
            (self.nodes[j], self.nodes[i], float(w))
            for j, i, w in zip(self.tails, self.heads, self.weights, strict=True)
        )
        return G

    # ----------------------------------------------------------------- properties
    @property
    def num_nodes(self) -> int:
        """N, the number of nodes."""
        return len(self.nodes)

    @property
    def num_edges(self) -> int:
        """L, the number of edges."""
        return int(self.tails.shape[0])

    @property
    def edges(self) -> list[tuple[Hashable, Hashable]]:
        """The edges as ``(tail, head)`` label pairs, in edge order."""
        return [(self.nodes[j], self.nodes[i]) for j, i in zip(self.tails, self.heads, strict=True)]

    def with_weights(self, weights: ArrayLike) -> Digraph:
        """Return the same digraph with new edge weights."""
        return Digraph(self.nodes, self.tails, self.heads, _as_weights(weights, self.num_edges))

    def reversed(self) -> Digraph:
        """Return the digraph with every edge reversed (same order and weights)."""
        return Digraph(self.nodes, self.heads, self.tails, self.weights)

    def __repr__(self) -> str:
        return f"Digraph(N={self.num_nodes}, L={self.num_edges})"


# --------------------------------------------------------------------- validation helpers
def _validate_arrays(nodes: tuple[Hashable, ...], tails: Any, heads: Any, weights: Any) -> None:
    N = len(nodes)
    if N == 0:
        raise GraphError("nodes: a digraph needs at least one node")
    if len(set(nodes)) != N:
        raise GraphError("nodes: labels must be unique")
    tails, heads = np.asarray(tails), np.asarray(heads)
    w = np.asarray(weights, dtype=np.float64)
    if not (tails.ndim == heads.ndim == w.ndim == 1 and tails.shape == heads.shape == w.shape):
        raise GraphError(
            f"tails, heads, weights: expected three (L,) arrays, got shapes "
            f"{tails.shape}, {heads.shape}, {w.shape}"
        )
    if tails.size and (min(tails.min(), heads.min()) < 0 or max(tails.max(), heads.max()) >= N):
        raise GraphError(f"tails, heads: node positions must lie in [0, {N})")
    loops = np.flatnonzero(tails == heads)
    if loops.size:
        k = int(loops[0])
        raise GraphError(
            f"edges[{k}]: self-loop at node {nodes[int(tails[k])]!r}; a node does not measure "
            "itself, remove the edge"
        )
    _check_weights(w)
    _check_duplicates(nodes, tails, heads)


def _check_weights(w: NDArray[np.float64]) -> None:
    bad = np.flatnonzero(~np.isfinite(w) | (w <= 0))
    if bad.size:
        k = int(bad[0])
        raise GraphError(
            f"weights[{k}]: expected a positive finite number, got {float(w[k])!r}; every edge "
            "weight a_ij must be > 0"
        )


def _check_duplicates(nodes: tuple[Hashable, ...], tails: Any, heads: Any) -> None:
    key = tails.astype(np.int64) * len(nodes) + heads.astype(np.int64)
    order = np.argsort(key, kind="stable")
    same = np.flatnonzero(key[order][1:] == key[order][:-1])
    if same.size:
        first, second = sorted((int(order[same[0]]), int(order[same[0] + 1])))
        raise GraphError(
            f"edges[{second}]: duplicate of edges[{first}] ({nodes[int(tails[first])]!r} -> "
            f"{nodes[int(heads[first])]!r}); merge them into one edge with the summed weight"
        )


def _check_networkx_weights(edges: list[tuple[Any, Any, Any]], weight: str) -> None:
    """Refuse the first edge whose ``weight`` attribute is a boolean, a string or complex."""
    for u, v, w in edges:
        if not_real(w) is not None:
            raise GraphError(
                f"G: edge ({u!r}, {v!r}) has {weight}={w!r} ({type(w).__name__}); an edge "
                f"weight must be a positive number: set G.edges[{u!r}, {v!r}][{weight!r}] to a "
                "float, or remove the attribute (weight 1)"
            )


def _edge_pairs(edges: Any) -> list[tuple[Hashable, ...]]:
    """``edges`` as a list of tuples; anything that is not a sequence of pairs is refused
    (``np.array([1, 2, 3])`` is three labels, and ``"ab"`` would split into ``('a', 'b')``)."""
    fix = "write each edge as [tail, head], e.g. [(1, 2), (2, 3)]"
    if isinstance(edges, np.ndarray) and edges.size and (edges.ndim != 2 or edges.shape[1] != 2):
        raise ArgumentTypeError(
            f"expected (tail, head) pairs, an (L, 2) array_like, got an array of shape "
            f"{edges.shape}; {fix}",
            field="edges",
        )
    if isinstance(edges, str | bytes) or not isinstance(edges, Iterable):
        raise ArgumentTypeError(
            f"expected (tail, head) pairs, an (L, 2) array_like, got {type(edges).__name__} "
            f"{edges!r:.60}; {fix}",
            field="edges",
        )
    pairs = []
    for k, e in enumerate(edges):
        if isinstance(e, str | bytes) or not isinstance(e, Iterable):
            raise ArgumentTypeError(
                f"expected a (tail, head) pair, got {type(e).__name__} {e!r:.60}; {fix}",
                field=f"edges[{k}]",
            )
        pairs.append(tuple(e))
    return pairs


def _as_weights(weights: ArrayLike, L: int) -> NDArray[np.float64]:
    """``weights`` as ``(L,)`` floats; booleans and strings are refused (``True`` is not a
    weight of 1, ``"0.3"`` is not a number), as a scenario file refuses them."""
    try:
        w = real_array("weights", weights, "positive numbers (one weight per edge)")
    except ConfigError as exc:
        raise GraphError(str(exc)) from None
    if w.shape != (L,):
        raise GraphError(f"weights: expected shape ({L},) (one per edge), got {w.shape}")
    _check_weights(w)
    return w


def _default_node_order(pairs: list[tuple[Hashable, ...]]) -> list[Hashable]:
    seen = list(dict.fromkeys(label for e in pairs for label in e))
    try:
        return sorted(seen)  # type: ignore[type-var]
    except TypeError:
        return seen


def _node_index(nodes: tuple[Hashable, ...]) -> dict[Hashable, int]:
    index = {label: n for n, label in enumerate(nodes)}
    if len(index) != len(nodes):
        raise GraphError("nodes: labels must be unique")
    return index


_NONFINITE = ("nan", "inf", "infinity")
_INT_TEXT = re.compile(r"[+-]?\d+")


def _text_labels(ends: Any, offset: int) -> NDArray[Any]:
    """Node labels read as text: ints when every label is an integer, else stripped strings."""
    import pandas as pd

    ends = ends.apply(lambda c: c.str.strip())
    empty = np.array((ends == "").any(axis=1), dtype=bool)
    if empty.any():
        raise GraphError(
            f"data row {int(np.argmax(empty)) + offset}: missing node label; expected "
            "'tail,head' or 'tail,head,weight'"
        )
    flat = ends.to_numpy().ravel()
    if all(_INT_TEXT.fullmatch(str(t)) for t in flat):  # exact, however many digits
        exact = [int(t) for t in flat]
        if all(-(2**63) <= i < 2**63 for i in exact):
            return np.asarray(exact, dtype=np.int64).reshape(-1, 2)
        return np.asarray(exact, dtype=object).reshape(-1, 2)
    as_num = pd.to_numeric(pd.Series(flat), errors="coerce")
    if (
        as_num.notna().all()
        and bool((as_num == as_num.round()).all())
        and bool((as_num.abs() < 2**53).all())  # beyond, a float is not the label written
    ):
        return np.asarray(as_num.to_numpy(), dtype=np.int64).reshape(-1, 2)
    return np.asarray(flat, dtype=str).reshape(-1, 2)


def _csv_weights(df: Any, offset: int) -> NDArray[np.float64]:
    import pandas as pd

    if df.shape[1] == 2:
        return np.ones(len(df))
    col = df.iloc[:, 2]
    w = np.array(pd.to_numeric(col, errors="coerce"), dtype=np.float64)
    if np.isnan(w).any():
        n = int(np.argmax(np.isnan(w)))
        raw = col.iloc[n]
        if pd.isna(raw) or str(raw).strip() == "":
            raise GraphError(
                f"data row {n + offset}: missing weight; give 'tail,head,weight' "
                "on every row, or no weight on any row (all weights 1)"
            )
        kind = (
            "a finite number" if str(raw).strip().lstrip("+-").lower() in _NONFINITE else "a number"
        )
        raise GraphError(f"data row {n + offset}: weight {str(raw)!r} is not {kind}")
    return w


def _short(items: Sequence[Any], n: int = 8) -> str:
    shown = ", ".join(repr(x) for x in items[:n])
    return f"[{shown}{', ...' if len(items) > n else ''}]"


# --------------------------------------------------------------------- matrices
def check_dense_size(rows: int, cols: int, what: str, max_bytes: int | None = None) -> None:
    """Refuse a dense float64 ``rows x cols`` matrix that would exceed ``max_bytes``.

    Raises
    ------
    TooLargeError
        Naming the object, the memory it would need and the limit.
    """
    limit = DENSE_MAX_BYTES if max_bytes is None else max_bytes
    need = rows * cols * 8
    if need > limit:
        raise TooLargeError(
            f"{what}: a dense {rows} x {cols} matrix needs {need / 2**30:.1f} GiB, over the "
            f"limit of {limit / 2**30:.1f} GiB; use sparse=True, or a smaller graph"
        )


def is_networkx(obj: Any, kind: str = "Graph") -> bool:
    """``isinstance(obj, networkx.<kind>)``, without importing networkx.

    Parameters
    ----------
    obj : object
    kind : str
        A networkx class name: ``"Graph"`` (any networkx graph) or ``"DiGraph"``.

    Returns
    -------
    bool
        False while networkx is not imported (an object of its classes cannot exist then): the
        package imports networkx only for a conversion, not at ``import edgeagree``.
    """
    nx_module = sys.modules.get("networkx")
    return nx_module is not None and isinstance(obj, getattr(nx_module, kind))


def as_digraph(g: Any, field: str = "g") -> Digraph:
    """``g`` as a [Digraph][edgeagree.graph.Digraph]: a ``networkx.DiGraph`` is converted with
    [Digraph.from_networkx][edgeagree.graph.Digraph.from_networkx] (edge ``(u, v)``: tail
    ``u``, head ``v``); anything else is refused.

    Raises
    ------
    ArgumentTypeError
        Naming ``field``, what is expected and what was given (an undirected
        ``networkx.Graph`` is refused: orient it first, e.g. ``G.to_directed()``).
    """
    if isinstance(g, Digraph):
        return g
    if is_networkx(g, "DiGraph") and not g.is_multigraph():
        return Digraph.from_networkx(g)
    if is_networkx(g, "DiGraph"):
        got = _multidigraph(g)
    elif is_networkx(g):  # undirected: its repr is an address, its size says more
        got = (
            f"an undirected {type(g).__name__} ({g.number_of_nodes()} nodes, "
            f"{g.number_of_edges()} edges); orient it first (networkx.DiGraph(G) or "
            "G.to_directed()), then Digraph.from_networkx"
        )
    else:
        got = f"{type(g).__name__} {g!r:.60}"
    raise ArgumentTypeError(f"expected a Digraph (or a networkx.DiGraph), got {got}", field=field)


def _multidigraph(G: Any) -> str:
    """What is wrong with a ``networkx.MultiDiGraph`` and how to collapse it."""
    extra = G.number_of_edges() - len(set(G.edges()))
    return (
        f"a MultiDiGraph with {extra} parallel edge{'s' if extra != 1 else ''} (edges that "
        "repeat a (tail, head) pair); collapse them into one edge per pair first, e.g. "
        "networkx.DiGraph(G) (keeps the last edge's attributes) or a DiGraph whose weight is "
        "the sum of each pair's weights"
    )


def _build(
    rows: NDArray[Any],
    cols: NDArray[Any],
    vals: NDArray[Any],
    shape: tuple[int, int],
    sparse: bool,
    what: str,
) -> Matrix:
    if sparse:
        import scipy.sparse as sp

        return sp.csr_array((vals, (rows, cols)), shape=shape)
    check_dense_size(*shape, what)
    M = np.zeros(shape)
    np.add.at(M, (rows, cols), vals)
    return M


def incidence(g: Digraph, sparse: bool = False) -> Matrix:
    """Incidence matrix ``E`` (N x L): +1 at the tail, -1 at the head of each edge.

    >>> g = Digraph.from_edges([(1, 2)])
    >>> incidence(g)
    array([[ 1.],
           [-1.]])
    """
    g = as_digraph(g)
    L = g.num_edges
    k = np.arange(L)
    rows = np.concatenate([g.tails, g.heads])
    cols = np.concatenate([k, k])
    vals = np.concatenate([np.ones(L), -np.ones(L)])
    return _build(rows, cols, vals, (g.num_nodes, L), sparse, "E")


def in_incidence(g: Digraph, sparse: bool = False) -> Matrix:
    """In-incidence matrix ``E_odot`` (N x L): -1 at the head of each edge, 0 elsewhere."""
    g = as_digraph(g)
    L = g.num_edges
    return _build(g.heads, np.arange(L), -np.ones(L), (g.num_nodes, L), sparse, "E_odot")


def weighted_in_incidence(g: Digraph, sparse: bool = False) -> Matrix:
    """Weighted in-incidence ``E_odot^w = E_odot W`` (N x L): ``-w_k`` at the head of edge k."""
    g = as_digraph(g)
    L = g.num_edges
    return _build(g.heads, np.arange(L), -g.weights, (g.num_nodes, L), sparse, "E_odot^w")


def weight_matrix(g: Digraph, sparse: bool = False) -> Matrix:
    """Weight matrix ``W = diag(w_1, ..., w_L)`` (L x L)."""
    g = as_digraph(g)
    k = np.arange(g.num_edges)
    return _build(k, k, g.weights, (g.num_edges, g.num_edges), sparse, "W")


def adjacency(g: Digraph, sparse: bool = False) -> Matrix:
    """Adjacency matrix ``A = [a_ij]`` (N x N): ``a_ij = w_k`` for ``e_k = (j, i)``."""
    g = as_digraph(g)
    N = g.num_nodes
    return _build(g.heads, g.tails, g.weights, (N, N), sparse, "A")


def laplacian(g: Digraph, sparse: bool = False) -> Matrix:
    """Graph Laplacian ``L_G = E_odot^w E^T = Delta - A`` (N x N), the in-degree Laplacian.

    Notes
    -----
    $$
    [L_G]_{ii} = \\sum_j a_{ij}, \\qquad [L_G]_{ij} = -a_{ij}
    $$

    so that ``L_G 1 = 0`` and ``(L_G x)_i = sum_j a_ij (x_i - x_j)``.
    """
    g = as_digraph(g)
    N = g.num_nodes
    rows = np.concatenate([g.heads, g.heads])
    cols = np.concatenate([g.heads, g.tails])
    vals = np.concatenate([g.weights, -g.weights])
    return _build(rows, cols, vals, (N, N), sparse, "L_G")


def edge_laplacian(g: Digraph, sparse: bool = False) -> Matrix:
    """Edge Laplacian ``L_e = E^T E_odot^w`` (L x L), Eq. (1) of the paper.

    Notes
    -----
    ``[L_e]_{kl} = E[head(l), k] (-w_l)``: ``+w_l`` when edges k and l share their head,
    ``-w_l`` when the head of ``l`` is the tail of ``k``.
    """
    g = as_digraph(g)
    if sparse:
        import scipy.sparse as sp

        return sp.csr_array(incidence(g, True).T @ weighted_in_incidence(g, True))
    check_dense_size(g.num_edges, g.num_edges, "L_e")
    E = incidence(g)
    Ew = weighted_in_incidence(g)
    return E.T @ Ew


def incidence_from_networkx_sign(M: ArrayLike | sp.sparray | sp.spmatrix) -> Matrix:
    """Convert NetworkX's oriented incidence (-1 at the tail) to the paper's ``E`` (+1 at tail).

    ``networkx.incidence_matrix(G, oriented=True)`` puts -1 at the source and +1 at the
    target, the opposite of the paper; the conversion is a sign flip.
    """
    if _is_sparse(M):
        import scipy.sparse as sp

        return sp.csr_array(-sp.csr_array(M))
    return -np.asarray(M, dtype=np.float64)


# --------------------------------------------------------------------- connectivity
def _is_sparse(A: Any) -> bool:
    """``scipy.sparse.issparse(A)``, False while scipy.sparse is not imported."""
    sparse = sys.modules.get("scipy.sparse")
    return sparse is not None and bool(sparse.issparse(A))


def _out_csr(g: Digraph) -> sp.csr_array:
    import scipy.sparse as sp

    N = g.num_nodes
    return sp.csr_array((np.ones(g.num_edges), (g.tails, g.heads)), shape=(N, N))


#: Graphs with at most this many edges are searched in Python (breadth first over adjacency
#: lists, the same orders as scipy.sparse.csgraph's): importing scipy.sparse.csgraph is 0.2-0.4 s
#: of a cold start, while a search of the paper's 5 agents takes microseconds; larger graphs
#: are searched by scipy's compiled code.
PY_SEARCH_MAX_EDGES = 4096


def _successors(g: Digraph) -> list[list[int]] | None:
    """Each node's heads in ascending order (the rows of ``_out_csr``), or None for a graph
    above ``PY_SEARCH_MAX_EDGES`` edges."""
    if g.num_edges > PY_SEARCH_MAX_EDGES:
        return None
    out: list[list[int]] = [[] for _ in range(g.num_nodes)]
    order = np.lexsort((g.heads, g.tails))
    for j, i in zip(g.tails[order].tolist(), g.heads[order].tolist(), strict=True):
        out[j].append(i)
    return out


def _bfs(succ: list[list[int]], source: int) -> tuple[list[int], list[int]]:
    """Breadth-first order from ``source`` and each node's predecessor (-9999 if unreached),
    as ``scipy.sparse.csgraph.breadth_first_order`` returns them."""
    pred = [-9999] * len(succ)
    order = [source]
    for n in order:
        for m in succ[n]:
            if pred[m] == -9999 and m != source:
                pred[m] = n
                order.append(m)
    return order, pred


def _py_root_positions(succ: list[list[int]]) -> NDArray[np.int64] | None:
    """The roots in ascending position, or None where there are none.

    Searches from the first node not reached yet, each through the nodes no earlier search
    reached, reach every node once; the node that starts the last one is a root if any node
    is (the search that reaches a root reaches every node left, so it is the last, and its
    start reaches the root). The roots are the nodes that reach it.
    """
    N = len(succ)
    seen = [False] * N
    last = 0
    for s in range(N):
        if seen[s]:
            continue
        last, seen[s], queue = s, True, [s]
        for n in queue:
            for m in succ[n]:
                if not seen[m]:
                    seen[m] = True
                    queue.append(m)
    if len(_bfs(succ, last)[0]) != N:
        return None
    pred: list[list[int]] = [[] for _ in range(N)]
    for j, heads in enumerate(succ):
        for i in heads:
            pred[i].append(j)
    return np.sort(np.array(_bfs(pred, last)[0], dtype=np.int64))


def _root_positions(g: Digraph) -> tuple[NDArray[np.int64], list[NDArray[np.int64]]]:
    """Positions of all roots, and the source components of the condensation."""
    succ = _successors(g)
    pos = None if succ is None else _py_root_positions(succ)
    if pos is not None:
        return pos, [pos]
    from scipy.sparse.csgraph import connected_components  # it imports scipy.linalg: lazily

    A = _out_csr(g)
    ncomp, label = connected_components(A, directed=True, connection="strong")
    cross = label[g.tails] != label[g.heads]
    has_in = np.zeros(ncomp, dtype=bool)
    has_in[label[g.heads[cross]]] = True
    sources = np.flatnonzero(~has_in)
    comps = [np.flatnonzero(label == c) for c in sources]
    if len(sources) == 1:
        return comps[0], comps
    return np.empty(0, dtype=np.int64), comps


def roots(g: Digraph) -> tuple[Hashable, ...]:
    """The nodes from which every node is reachable by a directed path (empty if none).

    They are the nodes of the unique source strongly connected component; a directed
    spanning tree may be rooted at any of them.
    """
    pos, _ = _root_positions(g)
    return tuple(g.nodes[int(n)] for n in pos)


def is_quasi_strongly_connected(g: Digraph) -> bool:
    """True when the digraph has a directed spanning tree (some node reaches all others)."""
    return bool(_root_positions(g)[0].size)


def require_quasi_strongly_connected(g: Digraph) -> tuple[Hashable, ...]:
    """Return the roots, or raise an error that says which parts of the graph no root reaches.

    Raises
    ------
    NotQuasiStronglyConnectedError
        Listing the source components of the condensation: no node of one reaches the other.
    """
    pos, comps = _root_positions(g)
    if pos.size:
        return tuple(g.nodes[int(n)] for n in pos)
    groups = "; ".join(_short([g.nodes[int(n)] for n in c], 5) for c in comps[:4])
    more = f" and {len(comps) - 4} more" if len(comps) > 4 else ""
    raise NotQuasiStronglyConnectedError(
        f"the digraph is not quasi-strongly connected: no single node reaches every other. "
        f"It has {len(comps)} groups of nodes that nothing outside the group reaches: "
        f"{groups}{more}. Add an edge from one group into each other group"
    )


def reachable(g: Digraph, source: int) -> NDArray[np.int64]:
    """Positions of the nodes reachable from node position ``source`` (itself included)."""
    return np.asarray(_breadth_first(g, source)[0], dtype=np.int64)


def bfs_tree_edges(g: Digraph, root: int) -> NDArray[np.int64]:
    """Edge positions of a breadth-first directed spanning tree rooted at node position ``root``.

    The tree's edges point away from the root; they are returned ordered by the breadth-first
    discovery order of their heads, so that a parent's edge precedes its children's.
    """
    N = g.num_nodes
    order, pred = _breadth_first(g, root)
    if order.size != N:
        raise NotQuasiStronglyConnectedError(
            f"node {g.nodes[root]!r} does not reach every node; choose a root from {roots(g)}"
        )
    children = order[1:]
    # edge id of (pred[child], child): look the pair up among the sorted edge keys
    keys = g.tails * N + g.heads
    sort = np.argsort(keys, kind="stable")
    wanted = np.sort(pred[children].astype(np.int64) * N + children)
    found = sort[np.searchsorted(keys[sort], wanted)]
    # back to breadth-first order of the heads
    rank = np.empty(N, dtype=np.int64)
    rank[children] = np.arange(children.size)
    return np.asarray(found[np.argsort(rank[g.heads[found]], kind="stable")], dtype=np.int64)


def _breadth_first(g: Digraph, root: int) -> tuple[NDArray[np.int64], NDArray[np.int64]]:
    """``scipy.sparse.csgraph.breadth_first_order`` from ``root`` with predecessors."""
    succ = _successors(g)
    if succ is not None:
        order, pred = _bfs(succ, root)
        return np.array(order, dtype=np.int64), np.array(pred, dtype=np.int64)
    from scipy.sparse.csgraph import breadth_first_order

    return breadth_first_order(_out_csr(g), root, directed=True, return_predecessors=True)
