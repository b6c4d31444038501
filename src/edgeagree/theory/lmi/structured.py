"""The LMI with a structured $P$ for large graphs, solved by a barrier method in few variables.

A free $P$ has $m(2m + 1)$ entries and a general interior-point solver carries either the dense
scaling of the PSD cone (Clarabel: $d^2/2$ rows for a block of size $d$) or a Schur complement
in all those variables; at $N = 50$ either takes hours. Here $P$ is restricted to a family

$$P = \\sum_j p_j B_j,\\quad B \\in \\{E_{11}, E_{12}, E_{22}\\} \\otimes H\\ \\cup\\
\\{E_{11}, E_{12}, E_{22}\\} \\otimes I_m \\cup \\{P_0\\},$$

$H$ the solution of $H \\hat L_e + \\hat L_e^T H = I$ (the $H$ of Theorem 1, whose
$P = [[\\sigma H, H], [H, \\sigma H]]$ is in the family) and $P_0$ that of
$P_0 \\mathcal L_T + \\mathcal L_T^T P_0 = -I$. The Lipschitz multipliers stay free (one
per tree edge); the channel multipliers of one head node $i$ keep fixed ratios,
$\\lambda_{cp} = \\mu_i |g_{cp}|$, so that the aggregated block of [edgeagree.theory.lmi][]
is linear, $-\\nu_i = -\\mu_i / \\sum_{cp \\to i} |g_{cp}|$. That leaves $7 + m + N_h$
variables, and in the aggregated matrix $M$ of size $d = 3m + N_h$ every multiplier enters
through a few rank-one terms, so the Hessian of $-\\log\\det(-M)$ in the multipliers is
$\\Sigma (K \\circ K) \\Sigma^T$ with $K = W^T M^{-1} W$ for those vectors $W$: a Newton
step costs one inverse of $M$ and 16 dense products ($M^{-1} A_j M^{-1}$ for the 7 basis
matrices and $t$), about $35 d^3$ flops.

The solver is a plain barrier method: phase I minimises $t$ with $t I - M(x) \\succ 0$,
$P(x) \\succ I$ until $t < 0$ (feasible) or the duality-gap bound shows $t^* > 0$
(infeasible in this family); phase II moves toward small $\\mathrm{tr}\\, P$ (logarithmic, 10 steps:
a well-conditioned $P$ deep inside the feasible set, which the exact polishing of
`edgeagree.theory.lmi.sdp` then pushes to the boundary) or $\\sum \\lambda$ (uniform bound)
along the central path. Its answer is trusted no more than a solver's: the certificate goes
through the same numpy check of the full matrix.

Both Lipschitz constants positive: the Cauchy-Schwarz split is fixed at
$c_1 = \\xi_1 (\\xi_1 + \\xi_2)$, $c_2 = \\xi_2 (\\xi_1 + \\xi_2)$ (so that $a_k = c_1 \\tau_k$,
$b_k = c_2 \\tau_k$ stay linear), the optimum when $|x_k|$ and $|v_k|$ weigh alike.
"""

from __future__ import annotations

import math
import time
from dataclasses import dataclass

import numpy as np
import scipy.linalg as sla

from .system import Array, LmiSystem

__all__ = [
    "P_FAMILY",
    "p_basis",
    "solve_structured",
]

#: Name of the structured family, as reported in a certificate's ``p_family``.
P_FAMILY = "structured: E (x) H, E (x) I, P0"


def p_basis(sysm: LmiSystem) -> list[Array]:
    """The basis matrices ``B_j`` of the structured ``P`` (each ``(2m, 2m)``, symmetric).

    Parameters
    ----------
    sysm : LmiSystem

    Returns
    -------
    list of (2m, 2m) ndarray
        ``E_11 (x) H, E_12 (x) H, E_22 (x) H``, the same with ``I_m``, and ``P_0``; ``H`` and
        ``P_0`` scaled to unit largest eigenvalue.
    """
    m = sysm.m
    eye = np.eye(m)
    H = sla.solve_continuous_lyapunov(sysm.space.L_hat_e.T, eye)
    H = 0.5 * (H + H.T)
    H /= float(np.linalg.eigvalsh(H)[-1])
    P0 = sla.solve_continuous_lyapunov(sysm.L_T.T, -np.eye(2 * m))
    P0 = 0.5 * (P0 + P0.T)
    P0 /= float(np.linalg.eigvalsh(P0)[-1])
    E = [np.array([[1.0, 0.0], [0.0, 0.0]]), np.array([[0.0, 1.0], [1.0, 0.0]]),
         np.array([[0.0, 0.0], [0.0, 1.0]])]  # fmt: skip
    return [np.kron(e, X) for X in (H, eye) for e in E] + [P0]


@dataclass
class _Lmi:
    """``M(x) = M0 + sum_j p_j MP_j + sum_i mu_i (Sigma_i . W W^T)`` and ``P(x)``."""

    MP: list[Array]  # (d, d) per basis matrix
    B: list[Array]  # (2m, 2m) per basis matrix
    idx: np.ndarray  # unit vectors of W: indices into M
    Uz: Array  # (2m, nu) dense vectors of W (zero outside the z block)
    Sig: Array  # (n_mult, len(idx) + nu): the coefficient of each vector for each multiplier
    d: int
    n_tau: int

    @property
    def q(self) -> int:
        return len(self.B)

    def M(self, x: Array) -> Array:
        q, k = self.q, self.Sig.shape[0]
        out = np.tensordot(x[:q], np.asarray(self.MP), axes=1) if q else np.zeros((self.d,) * 2)
        if k:
            coef = x[q : q + k] @ self.Sig
            ni = self.idx.size
            np.add.at(out, (self.idx, self.idx), coef[:ni])
            z = self.Uz.shape[0]
            out[:z, :z] += (self.Uz * coef[ni:]) @ self.Uz.T
        return out

    def P(self, x: Array) -> Array:
        return np.tensordot(x[: self.q], np.asarray(self.B), axes=1)


def channel_weights(sysm: LmiSystem) -> Array:
    """``kappa_cp = |g_cp|``: the fixed ratios of the channel multipliers of one head node.

    With ``lam_cp = mu_i kappa_cp`` for the channels ``cp`` of head ``i``, the aggregated block
    ``-nu_i`` of [edgeagree.theory.lmi][] is ``-mu_i / sum_cp (g_cp^2 / kappa_cp)``, linear in
    ``mu_i``: one variable and one row per head node instead of two per edge.
    """
    return np.abs(sysm.gain)


def _build(sysm: LmiSystem, basis: list[Array], two_r: float, delta: float | None) -> _Lmi:
    """The aggregated S-procedure matrix as an affine function of ``(p, tau, mu)``: rows
    ``[z_T (2m), tau (m), head nodes (N_h)]``, ``lam_cp = mu_i kappa_cp``."""
    m, LT = sysm.m, sysm.L_T
    k = m if sysm.has_lipschitz else 0
    nh = sysm.B_s.shape[1] if (delta is None or delta > 0.0) else 0
    d = 2 * m + k + nh
    Bs = sysm.B_s[:, :nh]
    MP = []
    for B in basis:
        X = np.zeros((d, d))
        X[: 2 * m, : 2 * m] = B @ LT + LT.T @ B + two_r * B
        X[: 2 * m, 2 * m : 2 * m + k] = B[:, m : m + k]
        X[: 2 * m, 2 * m + k :] = B @ Bs
        X[2 * m :, : 2 * m] = X[: 2 * m, 2 * m :].T
        MP.append(X)
    x1, x2 = sysm.xi
    c1, c2 = x1 * (x1 + x2), x2 * (x1 + x2)
    idx: list[int] = []
    coef: list[tuple[int, int, float]] = []  # (variable, vector, coefficient)
    for j in range(k):  # tau_j: +c1 at x_j, +c2 at v_j, -1 at its own row
        for pos, c in ((j, c1), (m + j, c2), (2 * m + j, -1.0)):
            if c != 0.0:
                coef.append((j, len(idx), c))
                idx.append(pos)
    kap = channel_weights(sysm)
    G = np.bincount(sysm.group, weights=sysm.gain**2 / kap, minlength=sysm.B_s.shape[1])
    for i in range(nh):  # mu_i: -1/G_i at its own row (and +delta^2 kappa_cp u_cp u_cp^T)
        coef.append((k + i, len(idx), -1.0 / G[i]))
        idx.append(2 * m + k + i)
    nu = sysm.channels if (nh and delta is not None) else 0
    Uz = sysm.C[:nu].T.copy() * (delta if delta else 0.0)
    for cp in range(nu):
        coef.append((k + int(sysm.group[cp]), len(idx) + cp, float(kap[cp])))
    Sig = np.zeros((k + nh, len(idx) + nu))
    for v, w, c in coef:
        Sig[v, w] += c
    return _Lmi(MP, basis, np.asarray(idx, dtype=np.int64), Uz, Sig, d, k)


@dataclass
class _State:
    """The barrier's value, gradient and Hessian at one point (``None`` when infeasible)."""

    f: float
    g: Array
    H: Array


def _barrier(lmi: _Lmi, x: Array, t: float | None) -> _State | None:
    """``-log det(t I - M(x)) - log det(P(x) - I)`` (phase I; ``t = None``: no ``t`` and
    ``-log det(-M)``) with its derivatives in ``(x[, t])``.

    A long function on purpose: it is the whole cost of a Newton step, and each product is
    formed once.
    """
    q, k = lmi.q, lmi.Sig.shape[0]
    F1 = -lmi.M(x)
    if t is not None:
        F1[np.diag_indices_from(F1)] += t
    F2 = lmi.P(x) - np.eye(lmi.B[0].shape[0])
    try:
        L1 = np.linalg.cholesky(F1)
        L2 = np.linalg.cholesky(F2)
    except np.linalg.LinAlgError:
        return None
    f = -2.0 * float(np.log(np.diag(L1)).sum() + np.log(np.diag(L2)).sum())
    S1 = sla.cho_solve((L1, True), np.eye(lmi.d))
    S2 = sla.cho_solve((L2, True), np.eye(F2.shape[0]))
    # dense directions of F1: -MP_j (and +I for t)
    A = [-X for X in lmi.MP] + ([np.eye(lmi.d)] if t is not None else [])
    nd = len(A)
    n = q + k + (1 if t is not None else 0)
    g = np.zeros(n)
    H = np.zeros((n, n))
    dpos = list(range(q)) + ([n - 1] if t is not None else [])
    # Z_j = S1 A_j: tr(S1 A_a S1 A_b) = sum(Z_a * Z_b^T), one product per direction
    Z = [S1 @ Aj for Aj in A[:q]] + ([S1] if t is not None else [])
    ZT = [Zj.T for Zj in Z]
    for a, ja in enumerate(dpos):
        g[ja] = -float(np.trace(Z[a]))
        for b in range(a, nd):
            H[ja, dpos[b]] = H[dpos[b], ja] = float(np.sum(Z[a] * ZT[b]))
    Z2 = [S2 @ B for B in lmi.B]  # the P - I block
    for a in range(q):
        g[a] -= float(np.trace(Z2[a]))
        for b in range(a, q):
            v = float(np.sum(Z2[a] * Z2[b].T))
            H[a, b] += v
            if b != a:
                H[b, a] += v
    if k:
        # multipliers: F1 direction -Sigma_i . (W W^T), W = [unit vectors idx, Uz]
        idx, Uz = lmi.idx, lmi.Uz
        z = Uz.shape[0]
        Kuu = S1[np.ix_(idx, idx)]
        SU = S1[:, :z] @ Uz
        K = np.block([[Kuu, SU[idx]], [SU[idx].T, Uz.T @ SU[:z]]])
        Sig = lmi.Sig
        sl = slice(q, q + k)
        g[sl] = Sig @ np.diag(K)  # -tr(S1 A_i) with A_i = -Sigma_i . W W^T
        H[sl, sl] = Sig @ (K * K) @ Sig.T
        S_idx = S1[idx]
        for a, ja in enumerate(dpos):
            # w^T S1 A_a S1 w = w^T Z_a S1 w: units from the rows of Z_a, Uz through S1 Uz
            units = np.sum(Z[a][idx] * S_idx, axis=1)
            dense = np.sum((ZT[a][:, :z] @ Uz) * SU, axis=0)
            H[ja, sl] = H[sl, ja] = -(Sig @ np.concatenate([units, dense]))
    return _State(f, g, H)


def _value(lmi: _Lmi, y: Array, n: int, t_on: bool) -> float:
    """The barrier at ``y = (x[, t])``; ``inf`` outside (``t I - M(x) > 0``, ``P(x) > I``)."""
    F1 = -lmi.M(y[:n])
    if t_on:
        F1[np.diag_indices_from(F1)] += y[-1]
    F2 = lmi.P(y[:n]) - np.eye(lmi.B[0].shape[0])
    try:
        L1 = np.linalg.cholesky(F1)
        L2 = np.linalg.cholesky(F2)
    except np.linalg.LinAlgError:
        return math.inf
    return -2.0 * float(np.log(np.diag(L1)).sum() + np.log(np.diag(L2)).sum())


def _solve_pd(H: Array, g: Array) -> Array:
    """``H^{-1} g`` for the (positive definite, badly scaled) Hessian, Jacobi-scaled."""
    dg = np.sqrt(np.maximum(np.diag(H), 1e-300))
    Hs = H / dg[:, None] / dg[None, :]
    try:
        return sla.cho_solve(sla.cho_factor(Hs), g / dg) / dg
    except np.linalg.LinAlgError:
        return np.linalg.lstsq(Hs, g / dg, rcond=None)[0] / dg


def _negative(lmi: _Lmi, x: Array) -> bool:
    """Whether ``M(x) < -1e-6 max |M_ii| I`` (phase I is done)."""
    M = lmi.M(x)
    F = -M
    F[np.diag_indices_from(F)] -= 1e-6 * float(np.abs(np.diag(M)).max())
    try:
        np.linalg.cholesky(F)
    except np.linalg.LinAlgError:
        return False
    return True


def _newton(
    lmi: _Lmi, x: Array, t: float | None, c: Array, s: float, stop: float | None, iters: int
) -> tuple[Array, float | None, int, bool]:
    """Centre ``s c^T y + barrier(y)`` by damped Newton from ``y = (x[, t])``.

    Returns the point, the Newton steps taken and whether phase I reached ``t < stop``.
    """
    y = np.append(x, t) if t is not None else x.copy()
    used = 0
    for _ in range(iters):
        st = _barrier(lmi, y[: len(x)], None if t is None else float(y[-1]))
        assert st is not None
        grad = s * c + st.g
        step = -_solve_pd(st.H, grad)
        dec = math.sqrt(max(float(-grad @ step), 0.0))
        used += 1
        h = 1.0 / (1.0 + dec) if dec > 0.25 else 1.0  # damped Newton: stays inside, and
        # short enough not to run off along the unbounded directions of phase I
        while h > 1e-12 and not math.isfinite(_value(lmi, y + h * step, len(x), t is not None)):
            h *= 0.5
        y = y + h * step
        if t is not None and stop is not None and (y[-1] < stop or _negative(lmi, y[: len(x)])):
            # on a feasible problem the phase-I barrier is unbounded in x as well (along any
            # direction with M < 0), so M(x) < 0 can come before t < 0
            return y[: len(x)], float(y[-1]), used, True
        if dec < (PHASE1_DECREMENT if t is not None else 1e-3):
            break
    return y[: len(x)], None if t is None else float(y[-1]), used, False


def _start(lmi: _Lmi, sysm: LmiSystem) -> Array:
    """``P = 2 I (x) H / lambda_min(H)``-like start with unit multipliers."""
    B = lmi.B
    h_min = float(np.linalg.eigvalsh(B[0][: sysm.m, : sysm.m])[0])
    x = np.zeros(lmi.q + lmi.Sig.shape[0])
    x[0] = x[2] = 2.0 / h_min
    x[lmi.q :] = 1.0
    return x


def solve_structured(
    sysm: LmiSystem,
    two_r: float,
    delta: float | None,
    objective: str,
    *,
    warm: dict[str, Array] | None = None,
    max_newton: int = 120,
) -> tuple[Array, Array, Array, Array, Array, str, float] | str:
    """Find ``P`` in the structured family and multipliers with ``M < 0``, ``P > I``.

    Parameters
    ----------
    sysm : LmiSystem
    two_r : float
        ``2 r`` (logarithmic) or the decay ``a`` (uniform).
    delta : float or None
        ``delta_l`` (logarithmic; ``0``: no channel rows) or ``None`` (uniform).
    objective : {"cond", "lambda"}
        Phase II: minimise ``tr P`` or ``sum lam``.
    warm : dict, optional
        A cache kept between the solves of one search: the basis, and the last point found
        (the start of the next solve when it has the same variables).
    max_newton : int
        Newton steps of each phase (phase I out of steps: ``"max_iter"``, not certified).

    Returns
    -------
    (P, tau, a, b, lam, status, seconds) or str
        The status string (``"infeasible"``, ``"max_iter"``) when nothing was found.
    """
    from threadpoolctl import threadpool_limits

    # a few hundred rows: one BLAS thread is as fast on idle cores, and on busy ones two
    # threads that spin waiting for each other made a 295 x 295 Cholesky 0.34 s instead of 2 ms
    with threadpool_limits(limits=1, user_api="blas"):
        return _solve(sysm, two_r, delta, objective, warm, max_newton)


def _solve(
    sysm: LmiSystem,
    two_r: float,
    delta: float | None,
    objective: str,
    warm: dict[str, Array] | None,
    max_newton: int,
) -> tuple[Array, Array, Array, Array, Array, str, float] | str:
    t0 = time.perf_counter()
    cache = {} if warm is None else warm
    if "basis" not in cache:
        cache["basis"] = np.asarray(p_basis(sysm))
    lmi = _build(sysm, list(cache["basis"]), two_r, delta)
    x = _start(lmi, sysm)
    x_warm = cache.get("x")
    if x_warm is not None and x_warm.shape == x.shape:
        x = x_warm.copy()
    res = _phase1(lmi, x, max_newton)
    if isinstance(res, str):
        return res
    x, used = res
    x, k2 = _phase2(sysm, lmi, x, objective, max_newton)
    cache["x"] = x
    status = f"feasible ({used + k2} Newton steps)"
    return (*_unpack(sysm, lmi, x), status, time.perf_counter() - t0)


def _phase1(lmi: _Lmi, x: Array, max_newton: int) -> tuple[Array, int] | str:
    """Minimise ``t`` with ``t I - M(x) > 0``, ``P(x) > I`` until ``t < 0``.

    Gives up when the gap bound of the central path shows ``t^* > 0`` (``"infeasible"``:
    the bisections read it as not certified, which is sound whichever way it errs).
    """
    scale = float(np.abs(np.diag(lmi.M(x))).max())
    t = float(np.linalg.eigvalsh(lmi.M(x))[-1])
    if t < -1e-6 * scale:
        return x, 0
    slack = 0.1 * max(abs(t), 1e-3 * scale)
    t = t + slack
    n_bar = lmi.d + lmi.B[0].shape[0]  # the barrier parameter
    c1 = np.zeros(x.size + 1)
    c1[-1] = 1.0
    s, used = n_bar / slack, 0
    while used < max_newton:
        scale = float(np.abs(np.diag(lmi.M(x))).max())
        x, tv, k, found = _newton(lmi, x, t, c1, s, -1e-6 * scale, min(50, max_newton - used))
        used += k
        assert tv is not None
        t = tv
        if found:
            return x, used
        if t - 2.0 * n_bar / s > 0.0:  # 2x: the centring is loose (decrement < PHASE1_DECREMENT)
            return "infeasible"
        if n_bar / s < 1e-10 * scale:
            return "infeasible_inaccurate"
        s *= 10.0
    return "max_iter"


#: Phase I stops centring at this Newton decrement (loose: only the sign of ``t^*`` matters).
PHASE1_DECREMENT = 0.5

#: Newton steps of phase II towards small ``tr P`` (logarithmic: a point inside, not optimal).
PHASE2_STEPS = 10


def _phase2(sysm: LmiSystem, lmi: _Lmi, x: Array, objective: str, budget: int) -> tuple[Array, int]:
    """Towards small ``tr P`` (``PHASE2_STEPS`` steps) or minimal ``sum lam`` (relative gap
    1e-2) on the central path."""
    q = lmi.q
    c = np.zeros(x.size)
    if objective == "lambda":
        kap = channel_weights(sysm)
        c[q + lmi.n_tau :] = np.bincount(sysm.group, weights=kap, minlength=x.size - q - lmi.n_tau)
    else:
        c[:q] = [float(np.trace(B)) for B in lmi.B]
    n_bar = lmi.d + lmi.B[0].shape[0]
    val = float(c @ x)
    if val <= 0.0:
        return x, 0
    s = n_bar / val
    used = 0
    while used < budget:
        steps = min(50 if objective == "lambda" else PHASE2_STEPS, budget - used)
        x_new, _, k2, _ = _newton(lmi, x, None, c, s, None, steps)
        used += k2
        x = x_new
        if objective != "lambda" or n_bar / s <= 1e-2 * float(c @ x):
            break
        s *= 8.0
    return x, used


def _unpack(sysm: LmiSystem, lmi: _Lmi, x: Array) -> tuple[Array, Array, Array, Array, Array]:
    """``P, tau, a, b, lam`` of a point."""
    q, k = lmi.q, lmi.n_tau
    P = lmi.P(x)
    tau = x[q : q + k].copy()
    x1, x2 = sysm.xi
    a, b = x1 * (x1 + x2) * tau, x2 * (x1 + x2) * tau
    mu = x[q + k :]
    lam = mu[sysm.group] * channel_weights(sysm) if mu.size else mu.copy()
    return 0.5 * (P + P.T), tau, a, b, lam
