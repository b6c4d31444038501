"""The semidefinite programs (cvxpy; Clarabel, SCS as fallback) and the exact polishing of
a certificate that passed the check.
"""

from __future__ import annotations

import math
import time
import warnings
from dataclasses import dataclass
from typing import Any, Literal

import numpy as np
import scipy.linalg as sla

from ...edgespace import EdgeSpace
from .check import check_certificate, lmi_matrix
from .results import LmiCertificate
from .structured import P_FAMILY, solve_structured
from .system import EPS_SOLVER, INFEASIBLE, SOLVERS, Array, Kind, LmiSystem, tree_matrices

__all__ = [
    "feasible_log",
    "make_certificate",
    "polished_delta",
    "polished_rate",
    "recheck",
    "sdp",
]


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


def sdp(
    sysm: LmiSystem, two_r: float, delta: float | None, objective: Literal["cond", "lambda"]
) -> _Solved | str:
    """Solve the aggregated SDP once; the status string when no solution came back.

    ``delta`` is ``delta_l`` (logarithmic) or ``None`` (uniform: no sector term). At
    ``delta = 0`` the channels carry no error and their rows are dropped (else the multipliers
    would be unbounded, ``lambda -> inf`` costing nothing, and the solution inaccurate).
    With ``sysm.p_family == "structured"`` the structured family and its barrier method
    (`edgeagree.theory.lmi.structured`) replace cvxpy.
    """
    if sysm.p_family == "structured":
        return _sdp_structured(sysm, two_r, delta, objective)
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


def _sdp_structured(
    sysm: LmiSystem, two_r: float, delta: float | None, objective: str
) -> _Solved | str:
    res = solve_structured(sysm, two_r, delta, objective, warm=sysm.warm)
    if isinstance(res, str):
        return res
    P, tau, a, b, lam, status, seconds = res
    return _Solved(P, tau, a, b, lam, "barrier", status, seconds)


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
        if status in INFEASIBLE or status.startswith("optimal"):
            break
    return name, status, time.perf_counter() - t0


def make_certificate(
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
        P_FAMILY if sysm.p_family == "structured" else "full",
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
    sol = sdp(sysm, 2.0 * rate, delta_l, "cond")
    if isinstance(sol, str):
        return sol
    return make_certificate(sysm, sol, "logarithmic", 2.0 * rate, delta_l)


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


def polished_rate(cert: LmiCertificate) -> float | None:
    """The largest ``r`` for this certificate's ``P`` and multipliers (generalised eigenvalue)."""
    negS = _schur(cert)
    if negS is None:
        return None
    try:
        w = sla.eigh(0.5 * (negS + negS.T), cert.P, eigvals_only=True)
    except (np.linalg.LinAlgError, ValueError):
        return None
    return cert.rate + 0.5 * float(w[0])


def polished_delta(cert: LmiCertificate, es: EdgeSpace) -> float | None:
    """The largest ``delta_l`` for this certificate's ``P`` and multipliers."""
    negS = _schur(cert)
    if negS is None or cert.lam.size == 0:  # a delta_l = 0 certificate has no channel rows
        return None
    _, _, C = tree_matrices(es, cert.alpha, cert.beta)
    G = (C.T * cert.lam) @ C
    try:
        mu = float(sla.eigh(0.5 * (G + G.T), 0.5 * (negS + negS.T), eigvals_only=True)[-1])
    except (np.linalg.LinAlgError, ValueError):
        return None
    if mu <= 0.0:
        return None
    return math.sqrt((cert.delta_l or 0.0) ** 2 + 1.0 / mu)


def recheck(sysm: LmiSystem, cert: LmiCertificate, rate: float, delta: float) -> LmiCertificate:
    """The same ``P`` and multipliers, checked again at another ``(rate, delta_l)``."""
    sol = _Solved(cert.P, cert.tau, cert.a, cert.b, cert.lam, cert.solver, cert.status + "+polish",
                  0.0)  # fmt: skip
    return make_certificate(sysm, sol, "logarithmic", 2.0 * rate, delta)
