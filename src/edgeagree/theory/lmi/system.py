"""The $n = 1$ system of the LMIs: the reduced tree matrices, the channels and their
aggregation by head node, and the limits (see [edgeagree.theory.lmi][]).
"""

from __future__ import annotations

import math
from dataclasses import dataclass, field
from typing import Any, Literal

import numpy as np
from numpy.typing import NDArray

from ...edgespace import EdgeSpace, decompose
from ...errors import ConfigError, TooLargeError, UnknownChoiceError
from ...graph import Digraph
from ..inputs import validate_delta_l, validate_positive, validate_xi

__all__ = [
    "EPS_SOLVER",
    "FULL_P_MAX_NODES",
    "INFEASIBLE",
    "LMI_FULL_MAX_NODES",
    "LMI_MAX_NODES",
    "MACHINE_EPS",
    "P_FAMILIES",
    "SOLVERS",
    "Kind",
    "LmiSystem",
    "lmi_system",
    "log_step",
    "tree_matrices",
]


#: Largest number of agents ``N`` accepted with a free ``P`` (``p_family="full"``): one SDP takes
#: about 4 s at N = 10 and 36 s at N = 15, 136 s at N = 20 (2 shared cores, Clarabel), about the
#: fifth power of the PSD block; a bisection needs 12-20 of them. See ``docs/lmi.md``.
LMI_FULL_MAX_NODES = 16

#: ``p_family="auto"`` uses the free ``P`` up to this many agents (a bisection within about
#: 15 s), the structured one above.
FULL_P_MAX_NODES = 8

#: Largest number of agents ``N`` accepted at all (the structured ``P``,
#: `edgeagree.theory.lmi.structured`): a Newton step costs about ``35 d^3`` flops for the
#: aggregated S-procedure matrix of size ``d = 3(N-1) + N_h``, a search 1-2 minutes at N = 50
#: on 2 shared cores, about twice that at 64; see ``docs/lmi.md``.
LMI_MAX_NODES = 64

#: The families of ``P``: ``"full"`` (every symmetric ``P``, cvxpy), ``"structured"``
#: (7 basis matrices, the barrier method), ``"auto"`` (full up to ``FULL_P_MAX_NODES``).
P_FAMILIES = ("auto", "full", "structured")


#: The SDP solvers tried, in order, each with its options.
SOLVERS: dict[str, dict[str, Any]] = {
    "CLARABEL": {"max_iter": 300},
    "SCS": {"eps_abs": 1e-8, "eps_rel": 1e-8, "max_iters": 10_000},
}


#: Margin the SDP asks for, ``M <= -EPS_SOLVER I`` with ``P >= I``, so that a solution survives
#: the solver's own tolerance and the a-posteriori check.
EPS_SOLVER = 1e-6


MACHINE_EPS = float(np.finfo(np.float64).eps)


Array = NDArray[np.float64]


Kind = Literal["logarithmic", "uniform"]


INFEASIBLE = ("infeasible", "infeasible_inaccurate", "unbounded", "unbounded_inaccurate")


def log_step(delta_l: float) -> float:
    """Log-domain step of the project's logarithmic quantizer whose exact bound is ``delta_l``.

    The map ``sign(a) exp(q_u(ln |a|))`` with mid-rise step ``delta`` has
    ``sup |q(a) - a| / |a| = exp(delta / 2) - 1`` (`quantizers.py`, ``rel_bound``), so
    $\\delta = 2 \\ln(1 + \\delta_l)$.

    >>> round(log_step(0.01), 8)
    0.01990066
    """
    return 2.0 * math.log1p(validate_delta_l(delta_l))


@dataclass(frozen=True, eq=False)
class LmiSystem:
    """The matrices of Eq. (STsubsys) for ``n = 1`` and the solver's channel aggregation.

    Attributes
    ----------
    space : EdgeSpace
    alpha, beta : float
        The gains of Eq. (quantizedpro).
    xi : (float, float)
        Lipschitz constants of Assumption 1.
    L_T : (2m, 2m) ndarray
    L_T1 : (2m, 2L) ndarray
        Columns ``[(c, x) for c] + [(c, v) for c]``, edges in ``space.order``.
    C : (2L, 2m) ndarray
        ``blkdiag(R^T, R^T)``: the measured edge state ``y = C z_T``.
    group : (2L,) ndarray of int
        The head-node group of each channel.
    gain : (2L,) ndarray
        ``g_cp`` with ``L_T1[:, cp] = gain[cp] * B_s[:, group[cp]]``.
    B_s : (2m, N_h) ndarray
        One input direction ``[0; E_T^T e_i]`` per head node ``i``.
    p_family : {"full", "structured"}
        The family ``P`` is searched in (see [P_FAMILIES][edgeagree.theory.lmi.P_FAMILIES]).
    warm : dict
        The structured solver's cache between the solves of one search (its basis and last
        point); it changes what the solver starts from, never what the check accepts.
    """

    space: EdgeSpace
    alpha: float
    beta: float
    xi: tuple[float, float]
    L_T: Array
    L_T1: Array
    C: Array
    group: NDArray[np.int64]
    gain: Array
    B_s: Array
    p_family: str = "full"
    warm: dict[str, Any] = field(default_factory=dict, repr=False)

    @property
    def m(self) -> int:
        """``N - 1``, the number of tree edges."""
        return self.space.n_tree

    @property
    def channels(self) -> int:
        """``2L``, the number of scalar measurement channels (per component)."""
        return int(self.C.shape[0])

    @property
    def has_lipschitz(self) -> bool:
        """Whether the nonlinear term needs a block (``xi != (0, 0)``)."""
        return self.xi[0] > 0.0 or self.xi[1] > 0.0


def tree_matrices(es: EdgeSpace, alpha: float, beta: float) -> tuple[Array, Array, Array]:
    """``L_T``, ``L_T1``, ``C`` built from ``L_hat_e``, ``L_hat_O``, ``R`` (Eq. (STsubsys))."""
    m, L = es.n_tree, es.graph.num_edges
    I, Z = np.eye(m), np.zeros((m, m))
    LT = np.block([[Z, I], [-alpha * es.L_hat_e, -beta * es.L_hat_e]])
    LO = es.L_hat_O
    LT1 = np.block([[np.zeros((m, 2 * L))], [-alpha * LO, -beta * LO]])
    C = np.block([[es.R.T, np.zeros((L, m))], [np.zeros((L, m)), es.R.T]])
    return LT, LT1, C


def lmi_system(
    space: EdgeSpace | Digraph,
    xi: tuple[float, float],
    *,
    sigma: float | None = 1.0,
    alpha: float | None = None,
    beta: float | None = None,
    p_family: str = "auto",
) -> LmiSystem:
    """Build the ``n = 1`` matrices for the LMIs of this module.

    Parameters
    ----------
    space : EdgeSpace or Digraph
        A quasi-strongly connected digraph or its spanning-tree decomposition.
    xi : (float, float)
        Lipschitz constants ``(xi_1, xi_2)``: proven bounds (an estimate certifies nothing).
    sigma : float, optional
        ``alpha = sigma^2``, ``beta = sigma^3`` unless ``alpha`` and ``beta`` are given.
    alpha, beta : float, optional
    p_family : {"auto", "full", "structured"}
        ``"auto"``: a free ``P`` for ``N <= FULL_P_MAX_NODES``, the structured family above.

    Raises
    ------
    ConfigError
        On bad gains or ``xi``, or a graph with one node.
    UnknownChoiceError
        On an unknown ``p_family``.
    TooLargeError
        If ``N > LMI_MAX_NODES``, or ``N > LMI_FULL_MAX_NODES`` with ``p_family="full"``.
    """
    es = decompose(space) if isinstance(space, Digraph) else space
    if not isinstance(es, EdgeSpace):
        raise ConfigError(
            f"expected an EdgeSpace or a Digraph, got {type(space).__name__}; build one with "
            "decompose(graph) or scenario.edge_space()",
            field="space",
        )
    family = _family(es, p_family)
    _check_size(es, family)
    a, b = _gains(sigma, alpha, beta)
    x = validate_xi(xi)
    LT, LT1, C = tree_matrices(es, a, b)
    group, gain, B_s = _aggregate(es, a, b)
    if not np.allclose(LT1, B_s[:, group] * gain, rtol=1e-12, atol=1e-14):
        raise AssertionError("L_T1 columns are not parallel per head node")  # pragma: no cover
    return LmiSystem(es, a, b, x, LT, LT1, C, group, gain, B_s, family)


def _family(es: EdgeSpace, p_family: str) -> str:
    if p_family not in P_FAMILIES:
        raise UnknownChoiceError(
            f"unknown p_family {p_family!r}; valid families are {', '.join(P_FAMILIES)}",
            field="p_family",
        )
    if p_family != "auto":
        return p_family
    return "full" if es.graph.num_nodes <= FULL_P_MAX_NODES else "structured"


def _check_size(es: EdgeSpace, family: str) -> None:
    N = es.graph.num_nodes
    if N > LMI_MAX_NODES:
        d = 3 * es.n_tree + int(np.unique(es.graph.heads).size)
        raise TooLargeError(
            f"graph: the LMI for N = {N} agents is over the limit of N <= LMI_MAX_NODES = "
            f"{LMI_MAX_NODES}: even with the structured P every Newton step costs about 35 d^3 "
            f"flops for the S-procedure matrix of size d = 3(N-1) + (head nodes) = {d} "
            f"({35 * d**3:.1e} flops), and a search takes hundreds of steps (see docs/lmi.md); "
            "certify a smaller "
            "graph, or use edgeagree.theory.analyze (closed form, O(N^3))"
        )
    if family == "full" and N > LMI_FULL_MAX_NODES:
        size = 3 * es.n_tree + int(np.unique(es.graph.heads).size)
        est = 36.0 * (size / 56.0) ** 5
        raise TooLargeError(
            f"graph: the LMI for N = {N} agents has a PSD block of size 3(N-1) + (head nodes) "
            f"= {size}, over the limit of N <= LMI_FULL_MAX_NODES = {LMI_FULL_MAX_NODES} for "
            "p_family='full': the "
            "interior-point solve grows like the fifth power of that size (one SDP took 36 s at "
            f"size 56, N = 15, on 2 shared cores; this one would take about {est:.0f} s, and a "
            "bisection 12-20 of them; see docs/lmi.md); use p_family='structured' (or 'auto')"
        )
    if es.n_tree == 0:
        raise ConfigError(
            "expected a graph with at least 2 nodes: with one node there is no edge state",
            field="space",
        )


def _gains(sigma: float | None, alpha: float | None, beta: float | None) -> tuple[float, float]:
    if alpha is None and beta is None:
        if sigma is None:
            raise ConfigError("expected sigma, or alpha and beta", field="sigma")
        s = validate_positive(sigma, "sigma")
        return s**2, s**3
    if alpha is None or beta is None:
        missing = "alpha" if alpha is None else "beta"
        raise ConfigError(
            f"expected both alpha and beta, got only one; give {missing} too (or sigma alone)",
            field=missing,
        )
    return validate_positive(alpha, "alpha"), validate_positive(beta, "beta")


def _aggregate(es: EdgeSpace, alpha: float, beta: float) -> tuple[NDArray[np.int64], Array, Array]:
    """Group the ``2L`` channels by the head node of their edge (see the module docstring)."""
    g = es.graph
    heads = np.asarray(g.heads)[es.order]
    w = np.asarray(g.weights, dtype=np.float64)[es.order]
    uniq, inv = np.unique(heads, return_inverse=True)
    m = es.n_tree
    B_s = np.vstack([np.zeros((m, uniq.size)), es.E_T.T[:, uniq]])
    group = np.concatenate([inv, inv]).astype(np.int64)
    gain = np.concatenate([alpha * w, beta * w])
    return group, gain, B_s
