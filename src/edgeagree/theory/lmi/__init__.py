"""Tight Lyapunov LMI certificates for the reduced tree dynamics, verified a posteriori.

The package's modules: `system` (the $n = 1$ system), `check` (the numpy check), `sdp` (the
semidefinite programs), `results` (certificates and searches as data) and `search` (the
bisections, the uniform bound, the gain design, the summary beside Theorem 1).

Theorem 1 of the paper fixes the Lyapunov matrix to
$P = [[\\sigma H, H], [H, \\sigma H]]$ and bounds every term by a norm; this module searches over
*all* quadratic Lyapunov functions $V = z_T^T (P \\otimes I_n) z_T$ with the S-procedure, with an
SDP (cvxpy + Clarabel, SCS as fallback), and then checks every certificate in plain numpy.

Setting (Sec. 3.2, Eq. (STsubsys), gains generalised to $\\alpha, \\beta$). With $m = N - 1$
tree edges, $L$ edges, in the permuted edge order of
[`EdgeSpace`][edgeagree.edgespace.EdgeSpace] (tree edges first):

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
  $\\delta = 2 \\ln(1 + \\delta_l)$ ([`log_step`][edgeagree.theory.lmi.log_step]).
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
[`check_certificate`][edgeagree.theory.lmi.check_certificate] repairs nothing but the multiplier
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

Cost: with a free $P$, one SDP with a PSD cone of size $3m + N_h$ ($N_h \\le N$ head nodes)
per bisection step; Clarabel's cost grows like the fifth power of that size (measured), so a
free $P$ is used up to [`FULL_P_MAX_NODES`][edgeagree.theory.lmi.FULL_P_MAX_NODES] agents and
refused above [`LMI_FULL_MAX_NODES`][edgeagree.theory.lmi.LMI_FULL_MAX_NODES]. Larger graphs
(up to [`LMI_MAX_NODES`][edgeagree.theory.lmi.LMI_MAX_NODES], refused above with
[`TooLargeError`][edgeagree.errors.TooLargeError]) search $P$ in a 7-dimensional family that
contains Theorem 1's, with a barrier method whose Newton step costs a few dense products of the
S-procedure matrix (`edgeagree.theory.lmi.structured`); every certificate names its family
(`p_family`). Measured times in `docs/lmi.md`.
"""

from __future__ import annotations

from .check import CertificateCheck, check_certificate, lmi_matrix
from .results import LmiCertificate, LmiResult
from .sdp import feasible_log
from .search import (
    analyze_lmi,
    design_lmi_gains,
    design_scenario_lmi,
    max_delta_l,
    max_rate,
    scenario_summary,
    uniform_bound,
)
from .system import (
    FULL_P_MAX_NODES,
    LMI_FULL_MAX_NODES,
    LMI_MAX_NODES,
    P_FAMILIES,
    SOLVERS,
    LmiSystem,
    lmi_system,
    log_step,
)

__all__ = [
    "FULL_P_MAX_NODES",
    "LMI_FULL_MAX_NODES",
    "LMI_MAX_NODES",
    "P_FAMILIES",
    "SOLVERS",
    "CertificateCheck",
    "LmiCertificate",
    "LmiResult",
    "LmiSystem",
    "analyze_lmi",
    "check_certificate",
    "design_lmi_gains",
    "design_scenario_lmi",
    "feasible_log",
    "lmi_matrix",
    "lmi_system",
    "log_step",
    "max_delta_l",
    "max_rate",
    "scenario_summary",
    "uniform_bound",
]
