"""Tight Lyapunov LMI certificates for the reduced tree dynamics, verified a posteriori.

Issue 14. Theorem 1 of the paper fixes the Lyapunov matrix to
$P = [[\\sigma H, H], [H, \\sigma H]]$ and bounds every term by a norm; this module searches over
*all* quadratic Lyapunov functions $V = z_T^T (P \\otimes I_n) z_T$ with the S-procedure, with an
SDP (cvxpy + Clarabel, SCS as fallback), and then checks every certificate in plain numpy.

Setting (Sec. 3.2, Eq. (STsubsys), gains generalised to $\\alpha, \\beta$). With $m = N - 1$
tree edges, $L$ edges, in the permuted edge order of
[`EdgeSpace`](edgeagree.edgespace.EdgeSpace) (tree edges first):

$$\\dot z_T = F_T + (\\mathcal L_T \\otimes I_n) z_T + (\\mathcal L_{T1} \\otimes I_n)\\,\\omega,
\\quad \\mathcal L_T = \\begin{pmatrix} 0 & I \\\\ -\\alpha \\hat L_e & -\\beta \\hat L_e
\\end{pmatrix},\\quad \\mathcal L_{T1} = \\begin{pmatrix} 0 & 0 \\\\ -\\alpha \\hat L_O &
-\\beta \\hat L_O \\end{pmatrix},$$

$F_T = [0; \\varphi]$ with $\\varphi_k = f(x_j, v_j) - f(x_i, v_i)$ for tree edge
$e_k = (j, i)$, so (Assumption 1) $|\\varphi_k| \\le \\xi_1 |x_k| + \\xi_2 |v_k|$, and
$\\omega = Q(y) - y$ the error of every scalar channel of the measured edge state
$y = \\mathrm{blkdiag}(R^T, R^T) z_T$ (channel $(c, p)$: edge $c$, part $p \\in \\{x, v\\}$).

* Logarithmic quantizer: $|\\omega_{cp}| \\le \\delta_l |y_{cp}|$. The project's map with
  log-domain step $\\delta$ has the exact bound $\\delta_l = e^{\\delta/2} - 1$, i.e.
  $\\delta = 2 \\ln(1 + \\delta_l)$ ([`log_step`](edgeagree.lmi.log_step)).
* Uniform (mid-rise) quantizer: $|\\omega_{cp}| \\le \\delta_u / 2$.

The S-procedure (for $n = 1$; see below for $n > 1$): with multipliers $\\tau_k, a_k, b_k \\ge 0$
per tree edge and $\\lambda_{cp} \\ge 0$ per channel, the LMI

$$M = \\begin{pmatrix} P \\mathcal L_T + \\mathcal L_T^T P + 2 r P + D + \\delta_l^2 C^T \\Lambda C
& P B_F & P \\mathcal L_{T1} \\\\ B_F^T P & -\\mathrm{diag}(\\tau) & 0 \\\\
\\mathcal L_{T1}^T P & 0 & -\\Lambda \\end{pmatrix} \\preceq 0,$$

$D = \\mathrm{diag}(a, b)$, $B_F = [0; I]$, $C = \\mathrm{blkdiag}(R^T, R^T)$,
$\\Lambda = \\mathrm{diag}(\\lambda)$, with $\\xi_1^2 \\tau_k / a_k + \\xi_2^2 \\tau_k / b_k \\le 1$
(then $a_k |x_k|^2 + b_k |v_k|^2 \\ge \\tau_k (\\xi_1 |x_k| + \\xi_2 |v_k|)^2 \\ge \\tau_k
|\\varphi_k|^2$ by Cauchy-Schwarz), implies $\\dot V \\le -2 r V$, hence
$|z_T(t)| \\le \\sqrt{\\mathrm{cond}\\,P}\\, e^{-r t} |z_T(0)|$. For the uniform quantizer the
$\\delta_l^2$ term is dropped, $2r$ is replaced by a decay $a > 0$, and
$\\dot V + a V \\le \\sum \\lambda_{cp} \\omega_{cp}^2
\\le n \\sum \\lambda_{cp} \\delta_u^2 / 4$, so
$\\limsup |z_T| \\le \\rho = \\sqrt{n \\sum_{cp} \\lambda_{cp} \\delta_u^2 / (4 a\\,
\\lambda_{\\min}(P))}$.

**The Kronecker reduction is exact.** For $n > 1$ use $P \\otimes I_n$ and multipliers shared
by the $n$ components; the S-procedure matrix is then, after a permutation, $M \\otimes I_n$,
and $M \\otimes I_n \\preceq 0 \\iff M \\preceq 0$. Nothing is lost: the system matrices are
$X \\otimes I_n$ and both constraint families are invariant under signed permutations $S$ of the
components (the Lipschitz bound uses Euclidean norms, the quantizer bound is per scalar channel
and is permuted with them). The feasible set of $(P, \\text{multipliers})$ is convex, so averaging
any solution over the (finite) group of $I \\otimes S$ gives a feasible one whose $P$ commutes
with all $I \\otimes S$, i.e. has the form $P_0 \\otimes I_n$ (signed permutations act absolutely
irreducibly on $R^n$), with multipliers equal over components. A general $2mn \\times 2mn$ $P$ or
per-component multipliers certify nothing more than the $n = 1$ LMI.

**What the solver sees: an exact aggregation.** The columns of $\\mathcal L_{T1}$ belonging to
edges with the same head $i$ are parallel: column $(c, x)$ is $\\alpha w_c [0; E_T^T e_i]$,
$(c, v)$ is $\\beta w_c [0; E_T^T e_i]$. So $\\omega$ enters only through one scalar per head
node, $s_i = \\sum_{(c,p) \\to i} g_{cp} \\omega_{cp}$. Minimising $\\sum \\lambda_{cp}
\\omega_{cp}^2$ at fixed $s_i$ gives $\\nu_i s_i^2$ with $1/\\nu_i = \\sum g_{cp}^2 /
\\lambda_{cp}$; the solver therefore uses the block $-\\mathrm{diag}(\\nu)$ (size at most $N$,
not $2L$) with the convex (second-order cone) constraint
$\\sum g_{cp}^2 \\nu_i^2 / \\lambda_{cp} \\le \\nu_i$. The two LMIs are equivalent (a Schur
complement); the **check** below rebuilds the full, un-aggregated $M$ from the graph.

**Soundness.** A solver's answer is never trusted:
[`check_certificate`](edgeagree.lmi.check_certificate) repairs nothing but the multiplier
constraints (scaling $a_k, b_k$ up until
$\\xi_1^2 \\tau_k/a_k + \\xi_2^2 \\tau_k/b_k \\le 1$ holds exactly, clipping negative
multipliers to 0), rebuilds $\\mathcal L_T$, $\\mathcal L_{T1}$, $C$ and $M$ from
$\\hat L_e$, $\\hat L_O$, $R$ in numpy and requires
$\\lambda_{\\max}(D M D) \\le -\\mathrm{tol}$ and $\\lambda_{\\min}(P) \\ge \\mathrm{tol}_P$ with
$\\mathrm{tol} = (d + 4)\\epsilon \\|D |M| D\\|_2 + 64\\, d\\, \\epsilon\\, \\|D M D\\|_2$ ($d$ the
size of $M$, at least its longest inner product, $\\epsilon$ the machine epsilon, $|M|$ the
same sums of absolute values: a bound on the rounding of forming $M$ and of a backward-stable
symmetric eigensolver), computed on the Jacobi-scaled (congruent) $D M D$,
$D = \\mathrm{diag}(|M_{ii}|^{-1/2})$, so that the margin is relative. Bisections return only
values whose certificates passed it.

Cost: one SDP with a PSD cone of size $3m + N_h$ ($N_h \\le N$ head nodes) per bisection step;
Clarabel's cost grows like the fifth power of that size (measured), so graphs above
[`LMI_MAX_NODES`](edgeagree.lmi.LMI_MAX_NODES) nodes are refused with
[`TooLargeError`](edgeagree.errors.TooLargeError) (measured times in `docs/lmi.md`).
"""

from __future__ import annotations

import json
import math
import time
import warnings
from collections.abc import Callable, Sequence
from dataclasses import dataclass, field
from typing import Any, Literal

import numpy as np
import scipy.linalg as sla
from numpy.typing import NDArray

from .edgespace import EdgeSpace, decompose
from .errors import ConfigError, TooLargeError, UnknownChoiceError
from .graph import Digraph
from .theory import validate_delta_l, validate_positive, validate_xi

__all__ = [
    "LMI_MAX_NODES",
    "SOLVERS",
    "CertificateCheck",
    "LmiCertificate",
    "LmiResult",
    "LmiSystem",
    "check_certificate",
    "design_lmi_gains",
    "feasible_log",
    "lmi_matrix",
    "lmi_system",
    "log_step",
    "max_delta_l",
    "max_rate",
    "scenario_summary",
    "uniform_bound",
]

#: Largest number of agents ``N`` accepted: one SDP takes about 4 s at N = 10 and 36 s at
#: N = 15, 136 s at N = 20 (2 shared cores, Clarabel), about the fifth power of the PSD block; a
#: bisection needs 12-20 of them. See ``docs/lmi.md`` for the measured solve times.
LMI_MAX_NODES = 16

#: The SDP solvers tried, in order, each with its options.
SOLVERS: dict[str, dict[str, Any]] = {
    "CLARABEL": {"max_iter": 300},
    "SCS": {"eps_abs": 1e-8, "eps_rel": 1e-8, "max_iters": 10_000},
}

#: Margin the SDP asks for, ``M <= -EPS_SOLVER I`` with ``P >= I``, so that a solution survives
#: the solver's own tolerance and the a-posteriori check.
EPS_SOLVER = 1e-6

_EPS = float(np.finfo(np.float64).eps)

Array = NDArray[np.float64]
Kind = Literal["logarithmic", "uniform"]
_INFEASIBLE = ("infeasible", "infeasible_inaccurate", "unbounded", "unbounded_inaccurate")


def log_step(delta_l: float) -> float:
    """Log-domain step of the project's logarithmic quantizer whose exact bound is ``delta_l``.

    The map ``sign(a) exp(q_u(ln |a|))`` with mid-rise step ``delta`` has
    ``sup |q(a) - a| / |a| = exp(delta / 2) - 1`` (`quantizers.py`, ``rel_bound``), so
    $\\delta = 2 \\ln(1 + \\delta_l)$.

    >>> round(log_step(0.01), 8)
    0.01990066
    """
    return 2.0 * math.log1p(validate_delta_l(delta_l))


# ============================================================ the n = 1 system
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


def _tree_matrices(es: EdgeSpace, alpha: float, beta: float) -> tuple[Array, Array, Array]:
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

    Raises
    ------
    ConfigError
        On bad gains or ``xi``, or a graph with one node.
    TooLargeError
        If ``N > LMI_MAX_NODES``.
    """
    es = decompose(space) if isinstance(space, Digraph) else space
    if not isinstance(es, EdgeSpace):
        raise ConfigError(
            f"expected an EdgeSpace or a Digraph, got {type(space).__name__}; build one with "
            "decompose(graph) or scenario.edge_space()",
            field="space",
        )
    _check_size(es)
    a, b = _gains(sigma, alpha, beta)
    x = validate_xi(xi)
    LT, LT1, C = _tree_matrices(es, a, b)
    group, gain, B_s = _aggregate(es, a, b)
    if not np.allclose(LT1, B_s[:, group] * gain, rtol=1e-12, atol=1e-14):
        raise AssertionError("L_T1 columns are not parallel per head node")  # pragma: no cover
    return LmiSystem(es, a, b, x, LT, LT1, C, group, gain, B_s)


def _check_size(es: EdgeSpace) -> None:
    N = es.graph.num_nodes
    if N > LMI_MAX_NODES:
        size = 3 * es.n_tree + int(np.unique(es.graph.heads).size)
        est = 36.0 * (size / 56.0) ** 5
        raise TooLargeError(
            f"graph: the LMI for N = {N} agents has a PSD block of size 3(N-1) + (head nodes) "
            f"= {size}, over the limit of N <= LMI_MAX_NODES = {LMI_MAX_NODES}: the "
            "interior-point solve grows like the fifth power of that size (one SDP took 36 s at "
            f"size 56, N = 15, on 2 shared cores; this one would take about {est:.0f} s, and a "
            "bisection 12-20 of them; see docs/lmi.md); certify a smaller graph, or use "
            "edgeagree.theory.analyze (closed form, O(N^3))"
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


# ============================================================ the numpy check
def lmi_matrix(
    space: EdgeSpace,
    alpha: float,
    beta: float,
    P: Array,
    *,
    two_r: float,
    delta_sq: float,
    tau: Array,
    a: Array,
    b: Array,
    lam: Array,
    absolute: bool = False,
) -> Array:
    """The full S-procedure matrix ``M`` of the module docstring, in plain numpy.

    Parameters
    ----------
    space : EdgeSpace
    alpha, beta : float
    P : (2m, 2m) ndarray
    two_r : float
        ``2 r`` (logarithmic) or the decay ``a`` (uniform).
    delta_sq : float
        ``delta_l^2`` (0 for the uniform quantizer).
    tau, a, b : (m,) ndarray
        Lipschitz multipliers (empty arrays when ``xi = (0, 0)``).
    lam : (2L,) or (0,) ndarray
        Channel multipliers; empty for exact measurements (``delta_l = 0``: no channel rows).
    absolute : bool
        Build the same sums from the absolute values of every factor (``|P| |L_T| + ...``,
        ``+diag(tau)``): the entrywise scale of the rounding error of forming ``M``.

    Returns
    -------
    (2m + len(tau) + 2L, 2m + len(tau) + 2L) ndarray
        Symmetric. Rebuilt from ``L_hat_e``, ``L_hat_O``, ``R``, independently of the solver.
    """
    LT, LT1, C = _tree_matrices(space, alpha, beta)
    f: Callable[[Array], Array] = np.abs if absolute else np.asarray
    sign = 1.0 if absolute else -1.0
    LT, LT1, C, P = f(LT), f(LT1), f(C), f(P)
    if lam.size == 0:  # exact measurements: no channel rows
        LT1, C = LT1[:, :0], C[:0]
    m = space.n_tree
    k = tau.size
    top = P @ LT + LT.T @ P + abs(two_r) * P + delta_sq * (C.T * lam) @ C
    if k:
        top = top + np.diag(np.concatenate([a, b]))
    BF = np.vstack([np.zeros((m, k)), np.eye(m)[:, :k]])
    nl = lam.size
    M = np.block(
        [
            [top, P @ BF, P @ LT1],
            [BF.T @ P, sign * np.diag(tau), np.zeros((k, nl))],
            [LT1.T @ P, np.zeros((nl, k)), sign * np.diag(lam)],
        ]
    )
    return 0.5 * (M + M.T)


@dataclass(frozen=True)
class CertificateCheck:
    """Outcome of the a-posteriori numpy check of one certificate.

    Attributes
    ----------
    passed : bool
    margin : float
        ``-lambda_max(D M D)`` with ``D = diag(|M_ii|^{-1/2})`` (congruent to ``M``, unit
        diagonal): positive when ``M < 0``, relative to the scale of each row.
    tol : float
        The margin required: a bound on the rounding of forming ``M`` and of the eigensolver
        (see ``_scaled_margin``).
    lambda_min_P : float
    reason : str
        Why it failed (empty when it passed).
    """

    passed: bool
    margin: float
    tol: float
    lambda_min_P: float
    reason: str = ""


def _repair(xi: tuple[float, float], tau: Array, a: Array, b: Array) -> tuple[Array, ...]:
    """Clip multipliers to ``>= 0`` and scale ``(a, b)`` so ``xi1^2 tau/a + xi2^2 tau/b <= 1``."""
    tau, a, b = (np.maximum(np.asarray(v, dtype=np.float64), 0.0) for v in (tau, a, b))
    if tau.size == 0:
        return tau, a, b
    with np.errstate(divide="ignore", invalid="ignore"):
        s = np.zeros_like(tau)
        for x, c in zip(xi, (a, b), strict=True):
            if x > 0.0:
                s = s + np.where(tau > 0.0, x**2 * tau / c, 0.0)
    s = np.where(np.isfinite(s), s, np.inf)
    scale = np.where(s > 1.0, s, 1.0)
    a = np.where(np.isfinite(scale), a * scale, np.inf) if xi[0] > 0 else np.zeros_like(a)
    b = np.where(np.isfinite(scale), b * scale, np.inf) if xi[1] > 0 else np.zeros_like(b)
    # a, b above are the *smallest* valid values for the given tau when scale > 1; an infinite
    # one (a ratio with a zero denominator) makes the check fail below
    return tau, a, b


def check_certificate(
    space: EdgeSpace,
    alpha: float,
    beta: float,
    xi: tuple[float, float],
    P: Array,
    *,
    two_r: float,
    delta_sq: float,
    tau: Array,
    a: Array,
    b: Array,
    lam: Array,
) -> tuple[CertificateCheck, tuple[Array, Array, Array, Array]]:
    """Check a certificate in numpy, independently of the solver that produced it.

    Parameters
    ----------
    space : EdgeSpace
        The decomposition; ``L_T``, ``L_T1`` and ``C`` are rebuilt from its ``L_hat_e``,
        ``L_hat_O`` and ``R``.
    alpha, beta : float
        The gains.
    xi : (float, float)
        The Lipschitz constants the multipliers must respect.
    P : (2m, 2m) array_like
        The Lyapunov matrix (symmetrised).
    two_r, delta_sq : float
        ``2 r`` (or the uniform decay ``a``) and ``delta_l^2`` (0 for the uniform quantizer).
    tau, a, b : (m,) array_like
        Lipschitz multipliers (empty when ``xi = (0, 0)``).
    lam : (2L,) array_like
        Channel multipliers (empty for exact measurements).

    Returns
    -------
    (CertificateCheck, (tau, a, b, lam))
        The verdict and the multipliers it was reached with (clipped to ``>= 0``; ``a``, ``b``
        raised just enough to satisfy ``xi_1^2 tau/a + xi_2^2 tau/b <= 1``).
    """
    P = np.asarray(P, dtype=np.float64)
    P = 0.5 * (P + P.T)
    tau, a, b = _repair(xi, tau, a, b)
    lam = np.maximum(np.asarray(lam, dtype=np.float64), 0.0)
    mult = (tau, a, b, lam)
    if not (np.isfinite(P).all() and all(np.isfinite(v).all() for v in mult)):
        return CertificateCheck(False, -math.inf, math.inf, math.nan, "not finite"), mult
    p_min = float(np.linalg.eigvalsh(P)[0])
    tol_p = 64.0 * P.shape[0] * _EPS * max(1.0, float(np.abs(P).max()))
    M, M_abs = (
        lmi_matrix(space, alpha, beta, P, two_r=two_r, delta_sq=delta_sq, tau=tau, a=a, b=b,
                   lam=lam, absolute=absolute)
        for absolute in (False, True)
    )  # fmt: skip
    margin, tol = _scaled_margin(M, M_abs)
    if p_min < tol_p:
        why = f"P is not positive definite (lambda_min {p_min:.3g} < {tol_p:.3g})"
        return CertificateCheck(False, margin, tol, p_min, why), mult
    if margin < tol:
        why = f"lambda_max(D M D) = {-margin:.3g} is not below -{tol:.3g}"
        return CertificateCheck(False, margin, tol, p_min, why), mult
    return CertificateCheck(True, margin, tol, p_min), mult


def _scaled_margin(M: Array, M_abs: Array) -> tuple[float, float]:
    """``-lambda_max(D M D)`` and the tolerance it must exceed, ``D = diag(|M_ii|^{-1/2})``.

    ``D M D`` is congruent to ``M`` (same inertia) and has a unit diagonal, so the margin is
    relative. The tolerance bounds (i) the rounding of forming ``M``, at most
    ``(d + 4) eps (D M_abs D)`` entrywise (``d``, the size of ``M``, is at least the longest
    inner product), hence in spectral norm at most ``(d + 4) eps ||D M_abs D||_2``, and (ii)
    the backward error of the symmetric eigensolver, ``64 d eps ||D M D||_2``.
    """
    dg = np.abs(np.diag(M))
    s = 1.0 / np.sqrt(np.where(dg > 0.0, dg, 1.0))
    Ms, As = M * s[:, None] * s[None, :], M_abs * s[:, None] * s[None, :]
    w = np.linalg.eigvalsh(Ms)
    d = M.shape[0]
    norm = float(max(abs(w[0]), abs(w[-1]), 1.0))
    norm_abs = float(np.linalg.eigvalsh(As)[-1])  # Perron root = spectral norm (As >= 0)
    tol = (d + 4) * _EPS * norm_abs + 64.0 * d * _EPS * norm
    return -float(w[-1]), tol


# ============================================================ results
def _finite_or_none(x: float | None) -> float | None:
    return None if x is None or not math.isfinite(x) else float(x)


def _jsonable(v: Any) -> Any:
    if isinstance(v, np.ndarray):
        return [_jsonable(x) for x in v.tolist()] if v.ndim else _jsonable(v.item())
    if isinstance(v, list | tuple):
        return [_jsonable(x) for x in v]
    if isinstance(v, dict):
        return {k: _jsonable(x) for k, x in v.items()}
    if isinstance(v, float | np.floating):
        return _finite_or_none(float(v))
    if isinstance(v, np.integer):
        return int(v)
    return v


@dataclass(frozen=True, eq=False)
class LmiCertificate:
    """A checked Lyapunov certificate: ``P``, the multipliers and what they certify.

    Attributes
    ----------
    kind : {"logarithmic", "uniform"}
    P : (2m, 2m) ndarray
        Rows and columns ``[x_T; v_T]`` in the order of ``tree_edges``.
    rate : float
        ``r`` with ``V' <= -2 r V`` (logarithmic); ``a / 2`` for the uniform decay ``a``.
    delta_l : float or None
        The sector bound certified (logarithmic).
    delta_u : float or None
        The uniform quantizer step (per-channel error ``<= delta_u / 2``).
    xi : (float, float)
    alpha, beta : float
    tau, a, b : (m,) ndarray
        Lipschitz multipliers per tree edge (empty when ``xi = (0, 0)``).
    lam : (2L,) ndarray
        Per-channel multipliers, channels ``[(c, x)] + [(c, v)]`` over ``channel_edges``.
    tree_edges, channel_edges : tuple of int
        1-based graph edge numbers of the tree edges and of the channels' edges.
    solver, status : str
        The SDP solver and its status.
    check : CertificateCheck
    solve_time : float
        Seconds in the solver.
    n : int
        Agent dimension (only the uniform bound depends on it).
    space : EdgeSpace
        The decomposition it was computed on (not exported).
    """

    kind: Kind
    P: Array
    rate: float
    delta_l: float | None
    delta_u: float | None
    xi: tuple[float, float]
    alpha: float
    beta: float
    tau: Array
    a: Array
    b: Array
    lam: Array
    tree_edges: tuple[int, ...]
    channel_edges: tuple[int, ...]
    solver: str
    status: str
    check: CertificateCheck
    solve_time: float = 0.0
    n: int = 1
    space: EdgeSpace | None = field(default=None, repr=False)

    @property
    def certified(self) -> bool:
        """Whether the numpy check passed."""
        return self.check.passed

    @property
    def gain(self) -> float:
        """``sqrt(cond P)``: the prefactor of ``|z_T(t)| <= gain e^{-rt} |z_T(0)|``."""
        w = np.linalg.eigvalsh(self.P)
        return math.sqrt(float(w[-1] / w[0])) if w[0] > 0 else math.inf

    @property
    def ultimate_bound(self) -> float | None:
        """Uniform quantizer: ``limsup |z_T| <= sqrt(n sum lam delta_u^2/4 / (2 rate lmin P))``."""
        if self.kind != "uniform" or self.delta_u is None:
            return None
        gamma = self.n * float(np.sum(self.lam)) * self.delta_u**2 / 4.0 / (2.0 * self.rate)
        return math.sqrt(gamma / self.check.lambda_min_P)

    def z_bound(self, t: Any, z0_norm: float) -> Array:
        """``gain * exp(-rate t) * |z_T(0)|`` (logarithmic quantizer), shape of ``t``."""
        return np.asarray(self.gain * np.exp(-self.rate * np.asarray(t, float)) * float(z0_norm))

    def convergence_time(self, radius: float, z0_norm: float) -> float:
        """Time after which ``|z_T(t)| <= radius``: ``ln(gain |z_T(0)| / radius) / rate``."""
        r = validate_positive(radius, "radius")
        if z0_norm <= 0.0:
            return 0.0
        return max(math.log(self.gain * float(z0_norm) / r) / self.rate, 0.0)

    def to_dict(self) -> dict[str, Any]:
        """JSON-ready dict (non-finite numbers as ``None``)."""
        d = {
            "kind": self.kind, "P": self.P, "rate": self.rate, "delta_l": self.delta_l,
            "delta_u": self.delta_u, "xi": list(self.xi), "alpha": self.alpha, "beta": self.beta,
            "multipliers": {"lipschitz_tau": self.tau, "lipschitz_a": self.a,
                            "lipschitz_b": self.b, "channel_lambda": self.lam},
            "tree_edges": list(self.tree_edges), "channel_edges": list(self.channel_edges),
            "solver": self.solver, "status": self.status, "certified": self.certified,
            "check_margin": self.check.margin, "check_tol": self.check.tol,
            "check_reason": self.check.reason, "lambda_min_P": self.check.lambda_min_P,
            "gain": self.gain, "ultimate_bound": self.ultimate_bound, "n": self.n,
            "solve_time": self.solve_time,
        }  # fmt: skip
        return dict(_jsonable(d))


@dataclass(frozen=True, eq=False)
class LmiResult:
    """The outcome of one search (bisection or design): the best checked certificate.

    Attributes
    ----------
    quantity : {"delta_l_max", "rate", "uniform_bound"}
    value : float or None
        The certified value (``None``: nothing certified; ``reason`` says why).
    certificate : LmiCertificate or None
        The certificate behind ``value`` (it passed the numpy check).
    reason : str
    log : tuple of dict
        Every solve: the parameter tried, solver status, check verdict and margin.
    solve_time : float
        Total seconds.
    """

    quantity: str
    value: float | None
    certificate: LmiCertificate | None
    reason: str = ""
    log: tuple[dict[str, Any], ...] = field(default=())
    solve_time: float = 0.0

    @property
    def delta_l_max(self) -> float | None:
        """The certified ``delta_l`` (for ``quantity == "delta_l_max"``)."""
        return self.value if self.quantity == "delta_l_max" else None

    def to_dict(self) -> dict[str, Any]:
        """JSON-ready dict with ``delta_l_max`` (or ``rate``/``uniform_bound``) and
        ``certificate``."""
        cert = None if self.certificate is None else self.certificate.to_dict()
        d = {
            self.quantity: self.value, "quantity": self.quantity, "certificate": cert,
            "reason": self.reason, "log": list(self.log), "solve_time": self.solve_time,
        }  # fmt: skip
        return dict(_jsonable(d))

    def to_json(self) -> str:
        """Strict JSON (``NaN``/``inf`` written as ``null``)."""
        return json.dumps(self.to_dict(), allow_nan=False)


# ============================================================ the SDP
@dataclass
class _Solved:
    P: Array
    tau: Array
    a: Array
    b: Array
    lam: Array
    solver: str
    status: str
    time: float


def _sdp(
    sysm: LmiSystem, two_r: float, delta: float | None, objective: Literal["cond", "lambda"]
) -> _Solved | str:
    """Solve the aggregated SDP once; the status string when no solution came back.

    ``delta`` is ``delta_l`` (logarithmic) or ``None`` (uniform: no sector term). At
    ``delta = 0`` the channels carry no error and their rows are dropped (else the multipliers
    would be unbounded, ``lambda -> inf`` costing nothing, and the solution inaccurate).
    """
    import cvxpy as cp

    m = sysm.m
    P = cp.Variable((2 * m, 2 * m), symmetric=True)
    cons: list[Any] = [P >> np.eye(2 * m)]
    tau, a, b, lip_cons = _lipschitz_vars(sysm)
    cons += lip_cons
    LT = sysm.L_T
    top = P @ LT + LT.T @ P + two_r * P
    blocks: list[tuple[Any, Any]] = []
    if tau is not None:
        top = top + cp.diag(cp.hstack([a, b]))
        blocks.append((P @ np.vstack([np.zeros((m, m)), np.eye(m)]), -cp.diag(tau)))
    lam = None
    if delta is None or delta > 0.0:
        lam, nu, ch_cons = _channel_vars(sysm)
        cons += ch_cons
        blocks.append((P @ sysm.B_s, -cp.diag(nu)))
        if delta is not None:
            top = top + delta**2 * (sysm.C.T @ cp.diag(lam) @ sysm.C)
    M = _assemble(top, blocks)
    cons.append(0.5 * (M + M.T) << -EPS_SOLVER * np.eye(M.shape[0]))
    if objective == "cond":
        s = cp.Variable()
        cons.append(P << s * np.eye(2 * m))
        goal = cp.Minimize(s)
    else:
        assert lam is not None
        goal = cp.Minimize(cp.sum(lam))
    status = _run_solvers(cp.Problem(goal, cons))
    if P.value is None:
        return status[1]
    z = np.zeros(0)
    lam_v = z if lam is None else np.asarray(lam.value, dtype=np.float64)
    return _Solved(
        np.asarray(P.value), z if tau is None else np.asarray(tau.value),
        z if tau is None else np.asarray(_val(a, m)), z if tau is None else np.asarray(_val(b, m)),
        lam_v, status[0], status[1], status[2],
    )  # fmt: skip


def _channel_vars(sysm: LmiSystem) -> tuple[Any, Any, list[Any]]:
    """Per-channel ``lam`` and per-head ``nu`` with ``sum g^2 nu^2 / lam <= nu`` (SOC form)."""
    import cvxpy as cp

    nc, ng = sysm.channels, sysm.B_s.shape[1]
    lam = cp.Variable(nc, nonneg=True)
    nu = cp.Variable(ng, nonneg=True)
    t = cp.Variable(nc, nonneg=True)
    cons = [
        cp.SOC(lam + t, cp.vstack([2.0 * nu[sysm.group], lam - t]), axis=0),  # t >= nu^2/lam
        _group_matrix(sysm) @ t <= nu,
    ]
    return lam, nu, cons


def _assemble(top: Any, blocks: list[tuple[Any, Any]]) -> Any:
    """``[[top, B_1, B_2], [B_1^T, D_1, 0], [B_2^T, 0, D_2]]`` as a cvxpy expression."""
    import cvxpy as cp

    rows = [[top] + [c for c, _ in blocks]]
    for i, (ci, di) in enumerate(blocks):
        row = [ci.T]
        for j, (cj, _) in enumerate(blocks):
            row.append(di if i == j else np.zeros((ci.shape[1], cj.shape[1])))
        rows.append(row)
    return cp.bmat(rows)


def _group_matrix(sysm: LmiSystem) -> Array:
    """``(N_h, 2L)``: ``g_cp^2`` at ``[group[cp], cp]``; row ``i`` sums a head's channels."""
    G = np.zeros((sysm.B_s.shape[1], sysm.channels))
    G[sysm.group, np.arange(sysm.channels)] = sysm.gain**2
    return G


def _val(e: Any, m: int) -> Array:
    v = getattr(e, "value", e)
    return np.broadcast_to(np.asarray(v, dtype=np.float64), (m,)).copy()


def _lipschitz_vars(sysm: LmiSystem) -> tuple[Any, Any, Any, list[Any]]:
    """``tau, a, b`` with ``xi_1^2 tau/a + xi_2^2 tau/b <= 1`` per tree edge (SOC form)."""
    import cvxpy as cp

    x1, x2 = sysm.xi
    m = sysm.m
    if not sysm.has_lipschitz:
        return None, None, None, []
    tau = cp.Variable(m, nonneg=True)
    if x1 == 0.0:  # then a = 0 and b = xi_2^2 tau are optimal (larger a, b only hurt)
        return tau, np.zeros(m), x2**2 * tau, []
    if x2 == 0.0:
        return tau, x1**2 * tau, np.zeros(m), []
    # scaled a_hat = a / xi_1^2, b_hat = b / xi_2^2: tau^2/a_hat + tau^2/b_hat <= tau, all of
    # the order of tau however small one of the xi is
    ah, bh = cp.Variable(m, nonneg=True), cp.Variable(m, nonneg=True)
    t1, t2 = cp.Variable(m, nonneg=True), cp.Variable(m, nonneg=True)
    cons = [
        cp.SOC(ah + t1, cp.vstack([2.0 * tau, ah - t1]), axis=0),  # t1 >= tau^2 / a_hat
        cp.SOC(bh + t2, cp.vstack([2.0 * tau, bh - t2]), axis=0),
        t1 + t2 <= tau,
    ]
    a, b = x1**2 * ah, x2**2 * bh
    return tau, a, b, cons


def _run_solvers(prob: Any) -> tuple[str, str, float]:
    """Solve with Clarabel, then SCS if Clarabel fails; ``(solver, status, seconds)``."""
    import cvxpy as cp

    status, name, t0 = "solver_error", "none", time.perf_counter()
    for name, opts in SOLVERS.items():
        try:
            with warnings.catch_warnings():
                # cvxpy warns "Solution may be inaccurate" for *_inaccurate statuses; the status
                # is recorded and the numpy check decides, so the warning carries nothing more
                warnings.filterwarnings("ignore", message="Solution may be inaccurate")
                prob.solve(solver=name, **opts)
            status = str(prob.status)
        except cp.error.SolverError:
            status = "solver_error"
            continue
        if status in _INFEASIBLE or status.startswith("optimal"):
            break
    return name, status, time.perf_counter() - t0


def _certificate(
    sysm: LmiSystem, sol: _Solved, kind: Kind, two_r: float, delta: float, n: int = 1
) -> LmiCertificate:
    """Check a solver's answer in numpy and wrap it."""
    es = sysm.space
    delta_sq = delta**2 if kind == "logarithmic" else 0.0
    chk, (tau, a, b, lam) = check_certificate(
        es, sysm.alpha, sysm.beta, sysm.xi, sol.P, two_r=two_r, delta_sq=delta_sq,
        tau=sol.tau, a=sol.a, b=sol.b, lam=sol.lam,
    )  # fmt: skip
    return LmiCertificate(
        kind, _ro(0.5 * (sol.P + sol.P.T)), 0.5 * two_r,
        delta if kind == "logarithmic" else None, delta if kind == "uniform" else None,
        sysm.xi, sysm.alpha, sysm.beta, _ro(tau), _ro(a), _ro(b), _ro(lam),
        tuple(int(e) + 1 for e in es.tree_edges), tuple(int(e) + 1 for e in es.order) * 2,
        sol.solver, sol.status, chk, sol.time, n, es,
    )  # fmt: skip


def _ro(a: Array) -> Array:
    out = np.array(a, dtype=np.float64)
    out.setflags(write=False)
    return out


def feasible_log(sysm: LmiSystem, delta_l: float, rate: float) -> LmiCertificate | str:
    """One SDP: a checked certificate of ``V' <= -2 rate V`` under the sector ``delta_l``.

    Returns the certificate (look at ``certified``) or the solver status when no solution
    came back (e.g. ``"infeasible"``).
    """
    sol = _sdp(sysm, 2.0 * rate, delta_l, "cond")
    if isinstance(sol, str):
        return sol
    return _certificate(sysm, sol, "logarithmic", 2.0 * rate, delta_l)


# ------------------------------------------------------------ polishing (exact, numpy)
def _schur(cert: LmiCertificate) -> Array | None:
    """``-S`` with ``S`` the Schur complement of ``M`` onto the ``z`` block (None if the
    multiplier block is not negative definite)."""
    assert cert.space is not None
    sysm_M = lmi_matrix(
        cert.space, cert.alpha, cert.beta, cert.P, two_r=2.0 * cert.rate,
        delta_sq=(cert.delta_l or 0.0) ** 2, tau=cert.tau, a=cert.a, b=cert.b, lam=cert.lam,
    )  # fmt: skip
    k = cert.P.shape[0]
    d = -np.diag(sysm_M)[k:]
    if not (d > 0).all():
        return None
    Mzw = sysm_M[:k, k:]
    return np.asarray(-(sysm_M[:k, :k] + (Mzw / d) @ Mzw.T))


def _polished_rate(cert: LmiCertificate) -> float | None:
    """The largest ``r`` for this certificate's ``P`` and multipliers (generalised eigenvalue)."""
    negS = _schur(cert)
    if negS is None:
        return None
    try:
        w = sla.eigh(0.5 * (negS + negS.T), cert.P, eigvals_only=True)
    except (np.linalg.LinAlgError, ValueError):
        return None
    return cert.rate + 0.5 * float(w[0])


def _polished_delta(cert: LmiCertificate, es: EdgeSpace) -> float | None:
    """The largest ``delta_l`` for this certificate's ``P`` and multipliers."""
    negS = _schur(cert)
    if negS is None or cert.lam.size == 0:  # a delta_l = 0 certificate has no channel rows
        return None
    _, _, C = _tree_matrices(es, cert.alpha, cert.beta)
    G = (C.T * cert.lam) @ C
    try:
        mu = float(sla.eigh(0.5 * (G + G.T), 0.5 * (negS + negS.T), eigvals_only=True)[-1])
    except (np.linalg.LinAlgError, ValueError):
        return None
    if mu <= 0.0:
        return None
    return math.sqrt((cert.delta_l or 0.0) ** 2 + 1.0 / mu)


def _recheck(sysm: LmiSystem, cert: LmiCertificate, rate: float, delta: float) -> LmiCertificate:
    """The same ``P`` and multipliers, checked again at another ``(rate, delta_l)``."""
    sol = _Solved(cert.P, cert.tau, cert.a, cert.b, cert.lam, cert.solver, cert.status + "+polish",
                  0.0)  # fmt: skip
    return _certificate(sysm, sol, "logarithmic", 2.0 * rate, delta)


# ------------------------------------------------------------ bisection
def _log_entry(x: float, res: LmiCertificate | str) -> dict[str, Any]:
    if isinstance(res, str):
        return {"value": x, "status": res, "passed": False}
    return {"value": x, "status": res.status, "solver": res.solver, "passed": res.certified,
            "check_margin": res.check.margin, "reason": res.check.reason}  # fmt: skip


def _bisect(
    try_at: Callable[[float], tuple[LmiCertificate | None, list[dict[str, Any]]]],
    lo: float,
    hi: float,
    rtol: float,
) -> tuple[float | None, LmiCertificate | None, list[dict[str, Any]]]:
    """Largest ``x`` in ``(lo, hi)`` whose certificate passes; ``try_at`` may return one for a
    value above ``x`` (polishing), whose ``value`` is then used."""
    log: list[dict[str, Any]] = []
    best: LmiCertificate | None = None
    best_x: float | None = None
    a, b = lo, hi
    x = lo
    while True:
        cert, entries = try_at(x)
        log += entries
        if cert is not None:
            best, best_x = cert, entries[-1]["value"]
            a = max(a, float(best_x))
        else:
            b = min(b, x)
        if best is None and x == lo:
            break
        if b - a <= rtol * max(b, 1e-12):
            break
        x = 0.5 * (a + b)
    return best_x, best, log


def max_rate(
    space: EdgeSpace | Digraph,
    xi: tuple[float, float],
    delta_l: float,
    *,
    sigma: float | None = 1.0,
    alpha: float | None = None,
    beta: float | None = None,
    rtol: float = 1e-3,
) -> LmiResult:
    """The largest certified decay rate ``r`` (``V' <= -2 r V``) under the sector ``delta_l``.

    Parameters
    ----------
    space : EdgeSpace or Digraph
    xi : (float, float)
        Proven Lipschitz constants (Assumption 1).
    delta_l : float
        Relative bound ``0 < delta_l < 1`` of every scalar channel (``0`` is accepted: exact
        measurements).
    sigma, alpha, beta : float, optional
        Gains (``alpha = sigma^2``, ``beta = sigma^3`` unless both are given).
    rtol : float
        Relative width of the final bisection bracket.

    Returns
    -------
    LmiResult
        ``quantity = "rate"``; the certificate gives ``|z_T(t)| <= sqrt(cond P) e^{-rt}
        |z_T(0)|``.

    Notes
    -----
    A generalised eigenvalue problem, quasi-convex in ``r``: bisection on the feasibility of the
    SDP in ``[0, -max Re lambda(L_T)]`` (no quadratic ``V`` certifies more than the spectral
    abscissa of ``L_T``). After each passing solve the rate is polished exactly for that ``P``
    and those multipliers (``S + 2 r P <= 0`` with ``S`` the Schur complement of ``M``) and
    rechecked.
    """
    sysm = lmi_system(space, xi, sigma=sigma, alpha=alpha, beta=beta)
    d = 0.0 if delta_l == 0 else validate_delta_l(delta_l)
    rt = validate_positive(rtol, "rtol")
    hi = -float(np.linalg.eigvals(sysm.L_T).real.max())
    t0 = time.perf_counter()
    if hi <= 0.0:
        return LmiResult("rate", None, None, "L_T is not Hurwitz: no gain certifies anything")

    def try_at(r: float) -> tuple[LmiCertificate | None, list[dict[str, Any]]]:
        r = max(r, 1e-9 * hi)
        t1 = time.perf_counter()
        res = feasible_log(sysm, d, r)
        entries = [_log_entry(r, res) | {"time": time.perf_counter() - t1}]
        if isinstance(res, str) or not res.certified:
            return None, entries
        rp = _polished_rate(res)
        if rp is not None and rp > r:
            r2 = r + 0.99 * (rp - r)
            pol = _recheck(sysm, res, r2, d)
            entries.append(_log_entry(r2, pol))
            if pol.certified:
                return pol, entries
            entries.pop()
        return res, entries

    x, cert, log = _bisect(try_at, 0.0, hi, rt)
    why = "" if cert is not None else _why(log, "no positive rate is certified")
    return LmiResult("rate", x, cert, why, tuple(log), time.perf_counter() - t0)


def _why(log: list[dict[str, Any]], what: str) -> str:
    last = log[-1] if log else {}
    return f"{what}: the solver returned {last.get('status')!r}" + (
        f" and the numpy check said {last['reason']!r}" if last.get("reason") else ""
    )


def max_delta_l(
    space: EdgeSpace | Digraph,
    xi: tuple[float, float],
    *,
    rate: float = 1e-3,
    sigma: float | None = 1.0,
    alpha: float | None = None,
    beta: float | None = None,
    rtol: float = 1e-3,
) -> LmiResult:
    """The largest sector bound ``delta_l`` certified with decay rate at least ``rate``.

    Parameters
    ----------
    space : EdgeSpace or Digraph
    xi : (float, float)
    rate : float
        The rate ``r > 0`` required (``V' <= -2 r V``): exponential convergence.
    sigma, alpha, beta : float, optional
    rtol : float

    Returns
    -------
    LmiResult
        ``quantity = "delta_l_max"``. Map it to the project's quantizer step with
        [`log_step`](edgeagree.lmi.log_step).

    Notes
    -----
    Bisection on ``delta_l`` in ``[0, 1)`` (``delta_l >= 1`` lets a channel read 0); after each
    passing solve ``delta_l`` is polished exactly for that ``P`` and those multipliers (largest
    ``d`` with ``S + (d^2 - delta_l^2) C^T Lambda C <= 0``) and rechecked.
    """
    sysm = lmi_system(space, xi, sigma=sigma, alpha=alpha, beta=beta)
    r = validate_positive(rate, "rate")
    rt = validate_positive(rtol, "rtol")
    t0 = time.perf_counter()

    def try_at(dl: float) -> tuple[LmiCertificate | None, list[dict[str, Any]]]:
        t1 = time.perf_counter()
        res = feasible_log(sysm, dl, r)
        entries = [_log_entry(dl, res) | {"time": time.perf_counter() - t1}]
        if isinstance(res, str) or not res.certified:
            return None, entries
        dp = _polished_delta(res, sysm.space)
        if dp is not None and dp > dl:
            d2 = min(dl + 0.99 * (dp - dl), 1.0 - 1e-12)
            pol = _recheck(sysm, res, r, d2)
            entries.append(_log_entry(d2, pol))
            if pol.certified:
                return pol, entries
            entries.pop()
        return res, entries

    x, cert, log = _bisect(try_at, 0.0, 1.0, rt)
    if cert is None:
        why = _why(log, f"not even exact measurements are certified at rate {r:g}")
        return LmiResult("delta_l_max", None, None, why, tuple(log), time.perf_counter() - t0)
    return LmiResult("delta_l_max", x, cert, "", tuple(log), time.perf_counter() - t0)


# ------------------------------------------------------------ uniform quantizer
def uniform_bound(
    space: EdgeSpace | Digraph,
    xi: tuple[float, float],
    delta_u: float,
    *,
    n: int = 1,
    sigma: float | None = 1.0,
    alpha: float | None = None,
    beta: float | None = None,
    decays: Sequence[float] | None = None,
) -> LmiResult:
    """The smallest certified ultimate bound on ``|z_T|`` for the uniform quantizer.

    Parameters
    ----------
    space : EdgeSpace or Digraph
    xi : (float, float)
    delta_u : float
        Step of the mid-rise quantizer: every scalar channel errs by at most ``delta_u / 2``.
    n : int
        Agent dimension (the bound grows as ``sqrt(n)``: ``n`` channels per edge and part).
    sigma, alpha, beta : float, optional
    decays : sequence of float, optional
        Decays ``a`` to try (default: 12 log-spaced in ``(0, -2 max Re lambda(L_T))``, then a
        golden-section refinement around the best).

    Returns
    -------
    LmiResult
        ``quantity = "uniform_bound"``;
        $\\limsup |z_T| \\le \\sqrt{n \\sum \\lambda_{cp} \\delta_u^2 / (4 a \\lambda_{\\min}(P))}$.
    """
    sysm = lmi_system(space, xi, sigma=sigma, alpha=alpha, beta=beta)
    du = validate_positive(delta_u, "delta_u")
    if isinstance(n, bool) or int(n) != n or n < 1:
        raise ConfigError(f"expected an agent dimension n >= 1, got {n!r}", field="n")
    hi = -2.0 * float(np.linalg.eigvals(sysm.L_T).real.max())
    t0 = time.perf_counter()
    if hi <= 0.0:
        return LmiResult("uniform_bound", None, None, "L_T is not Hurwitz")
    log: list[dict[str, Any]] = []
    found: dict[float, LmiCertificate] = {}

    def bound_at(a: float) -> float:
        t1 = time.perf_counter()
        sol = _sdp(sysm, a, None, "lambda")
        if isinstance(sol, str):
            log.append({"value": a, "status": sol, "passed": False,
                        "time": time.perf_counter() - t1})  # fmt: skip
            return math.inf
        cert = _certificate(sysm, sol, "uniform", a, du, int(n))
        log.append(_log_entry(a, cert) | {"bound": cert.ultimate_bound, "time": sol.time})
        if not cert.certified or cert.ultimate_bound is None:
            return math.inf
        found[a] = cert
        return cert.ultimate_bound

    grid = list(decays) if decays is not None else list(hi * np.geomspace(1e-3, 0.95, 12))
    values = [bound_at(float(a)) for a in grid]
    if decays is None and np.isfinite(values).any():
        _golden(bound_at, grid, values)
    if not found:
        return LmiResult("uniform_bound", None, None, _why(log, "no decay certified"),
                         tuple(log), time.perf_counter() - t0)  # fmt: skip
    best = min(found.values(), key=lambda c: c.ultimate_bound or math.inf)
    return LmiResult("uniform_bound", best.ultimate_bound, best, "", tuple(log),
                     time.perf_counter() - t0)  # fmt: skip


def _golden(f: Callable[[float], float], grid: list[float], values: list[float]) -> None:
    """Golden-section refinement (in ``log a``) around the best grid point."""
    i = int(np.argmin(values))
    lo = math.log(grid[max(i - 1, 0)])
    hi = math.log(grid[min(i + 1, len(grid) - 1)])
    g = (math.sqrt(5.0) - 1.0) / 2.0
    c, d = hi - g * (hi - lo), lo + g * (hi - lo)
    fc, fd = f(math.exp(c)), f(math.exp(d))
    for _ in range(8):
        if fc <= fd:
            hi, d, fd = d, c, fc
            c = hi - g * (hi - lo)
            fc = f(math.exp(c))
        else:
            lo, c, fc = c, d, fd
            d = lo + g * (hi - lo)
            fd = f(math.exp(d))


# ------------------------------------------------------------ gain design
_DESIGN_OBJECTIVES = ("delta_l", "rate")


def design_lmi_gains(
    space: EdgeSpace | Digraph,
    xi: tuple[float, float],
    *,
    objective: str = "delta_l",
    delta_l: float | None = None,
    sigmas: Sequence[float] | None = None,
    betas: Sequence[float] | None = None,
    rate: float = 1e-3,
    rtol: float = 1e-2,
) -> LmiResult:
    """Choose the gains that maximise the certified ``delta_l`` or rate.

    Parameters
    ----------
    space : EdgeSpace or Digraph
    xi : (float, float)
    objective : {"delta_l", "rate"}
        ``"rate"`` needs ``delta_l``.
    delta_l : float, optional
    sigmas : sequence of float, optional
        ``sigma`` values to scan (``alpha = sigma^2``, ``beta = sigma^3``); default 9 values
        in ``[0.5, 3]``, then a golden-section refinement around the best. With ``betas``,
        ``alpha = sigma^2`` and every ``beta`` in ``betas`` is tried (a 2-D grid, no
        refinement).
    betas : sequence of float, optional
    rate : float
        Required rate for ``objective = "delta_l"``.
    rtol : float
        Bisection tolerance of each evaluation.

    Returns
    -------
    LmiResult
        The best certified result; its certificate carries ``alpha`` and ``beta``.
    """
    if objective not in _DESIGN_OBJECTIVES:
        raise UnknownChoiceError(
            f"unknown objective {objective!r}; valid objectives are "
            f"{', '.join(_DESIGN_OBJECTIVES)}",
            field="objective",
        )
    if objective == "rate" and delta_l is None:
        raise ConfigError("objective 'rate' needs delta_l, e.g. delta_l=0.01", field="delta_l")
    es = decompose(space) if isinstance(space, Digraph) else space
    t0 = time.perf_counter()
    results: list[LmiResult] = []
    gains: list[tuple[float, float]] = []

    def evaluate(alpha: float, beta: float) -> float:
        if objective == "delta_l":
            res = max_delta_l(es, xi, rate=rate, alpha=alpha, beta=beta, rtol=rtol)
        else:
            assert delta_l is not None
            res = max_rate(es, xi, delta_l, alpha=alpha, beta=beta, rtol=rtol)
        results.append(res)
        gains.append((alpha, beta))
        return -math.inf if res.value is None else res.value

    if betas is not None:
        for s in sigmas if sigmas is not None else np.linspace(0.5, 3.0, 6):
            for b in betas:
                evaluate(float(s) ** 2, validate_positive(b, "betas"))
    else:
        grid = [float(s) for s in (sigmas if sigmas is not None else np.linspace(0.5, 3.0, 9))]
        vals = [evaluate(s**2, s**3) for s in grid]
        if sigmas is None and np.isfinite(vals).any():
            _golden(lambda s: -evaluate(s**2, s**3), grid, [-v for v in vals])
    ok = [r for r in results if r.value is not None]
    log = tuple({"alpha": a, "beta": b, "value": r.value, "reason": r.reason}
                for (a, b), r in zip(gains, results, strict=True))  # fmt: skip
    if not ok:
        return LmiResult(objective, None, None, "no gain certified anything", log,
                         time.perf_counter() - t0)  # fmt: skip
    best = max(ok, key=lambda r: r.value or -math.inf)
    q = "delta_l_max" if objective == "delta_l" else "rate"
    return LmiResult(q, best.value, best.certificate, "", log, time.perf_counter() - t0)


# ------------------------------------------------------------ side by side with Theorem 1
def scenario_summary(
    sc: Any, *, delta_l: float = 0.01, delta_u: float = 1.0, radius: float = 0.01
) -> dict[str, Any]:
    """The printed, corrected and LMI figures of a scenario side by side (JSON-ready).

    Parameters
    ----------
    sc : Scenario or str
        A scenario or a built-in name (``"paper-logarithmic"``); its gain ``sigma``, agent
        dimension and initial state are used, with the Lipschitz constants of
        [`scenario_xi`](edgeagree.theory.scenario_xi) (the LMI uses the corrected ones).
    delta_l : float
        Relative bound for the rates.
    delta_u : float
        Uniform step for the ultimate bounds.
    radius : float
        Radius of the convergence times.

    Returns
    -------
    dict
        ``{"printed": {...}, "corrected": {...}, "lmi": {...}, "xi": ..., "sigma": ...}`` with
        ``delta_l_max``, ``rate``, ``convergence_time`` and ``uniform_bound`` in each.
    """
    from .scenario import load_scenario
    from .theory import analyze_scenario, scenario_xi, z0_norm_of

    sc = load_scenario(sc) if isinstance(sc, str) else sc
    es = sc.edge_space()
    xi = scenario_xi(sc).corrected
    sigma, n = float(sc.protocol.sigma), int(sc.agents.dim)
    log = analyze_scenario(sc, delta_l=delta_l, radius=radius)
    uni = analyze_scenario(sc, {"quantizer.kind": "uniform", "quantizer.delta": delta_u})
    x0, v0 = sc.initial_state()
    z0 = z0_norm_of(es, x0, v0)
    out: dict[str, Any] = {"xi": list(xi), "sigma": sigma, "n": n, "z0_norm": z0}
    for variant in ("printed", "corrected"):
        c, u = getattr(log, variant), getattr(uni, variant)
        out[variant] = {"delta_l_max": c.delta_l_max, "rate": c.decay_rate,
                        "convergence_time": c.convergence_time,
                        "uniform_bound": u.uniform_radius}  # fmt: skip
    dmax = max_delta_l(es, xi, sigma=sigma)
    rate = max_rate(es, xi, delta_l, sigma=sigma)
    ub = uniform_bound(es, xi, delta_u, n=n, sigma=sigma)
    cert = rate.certificate
    out["lmi"] = {
        "delta_l_max": dmax.value, "rate": rate.value,
        "convergence_time": None if cert is None else cert.convergence_time(radius, z0),
        "uniform_bound": ub.value, "gain": None if cert is None else cert.gain,
    }  # fmt: skip
    return dict(_jsonable(out))
