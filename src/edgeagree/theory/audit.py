"""Numerical audit of the proof of Theorem 1, step by step (Sec. 3.2 and Sec. 4 of the paper).

Each step of the proof is checked on a case (the paper's, or any scenario) and, optionally, on
random quasi-strongly connected digraphs. Where a step bounds a norm, the bound is evaluated on
random vectors and on adversarial ones, and the worst ratio ``lhs / rhs`` is reported (the
claim holds when it stays ``<= 1``, up to ``RTOL``). Identities report their largest residual
relative to the size of the terms. Each result is an
[AuditFinding][edgeagree.theory.AuditFinding];
[the errata](https://edgeagree.readthedocs.io/errata/) discusses those that fail.

Steps (``STEPS``): ``edgelyap_sign``, ``p_pd_iff_sigma_gt_1``, ``q_closed_form``,
``schur_identity``, ``q_pd_iff_sigma_gt_sigma_min``, ``stsubsys``, ``normf``, ``normque``,
``normqle``, ``delta_l_relation``, ``vdot_uniform``, ``vdot_logarithmic``, ``uccond_ball``,
``esm_estimate``, ``chua_lipschitz``.
"""

from __future__ import annotations

import math
from collections.abc import Mapping
from dataclasses import dataclass, field
from typing import Any

import numpy as np
from numpy.typing import NDArray
from scipy.integrate import solve_ivp
from scipy.linalg import solve_continuous_lyapunov

from ..edgespace import EdgeSpace, decompose
from ..graph import Digraph
from ..models import chua_lipschitz, resolve_model
from ..paper import PAPER_XI
from ..quantizers import make_quantizer
from ..scenario import Scenario, as_scenario
from .analysis import analyze
from .inputs import as_edge_space, validate_sigma, validate_xi
from .lyapunov import lambda_min_Q, solve_edge_lyapunov, theory_matrices

__all__ = [
    "RTOL",
    "STEPS",
    "AuditCase",
    "AuditFinding",
    "audit_proof",
    "random_qsc_digraph",
]

#: Relative slack allowed on a bound or identity before it counts as failing.
RTOL = 1e-9

Array = NDArray[np.float64]


@dataclass(frozen=True)
class AuditFinding:
    """The verdict on one step of the proof.

    Attributes
    ----------
    step : str
        Identifier (one of ``STEPS``).
    equation : str
        Where the step is printed (``"Eq. (normf)"``, ...).
    claim : str
        The step as printed.
    holds : bool
        Whether every sample satisfied it (up to ``RTOL``).
    worst_ratio : float
        Largest ``lhs / rhs`` seen for a bound (``> 1`` violates it), or the largest relative
        residual for an identity (``measure`` says which).
    measure : str
        What ``worst_ratio`` measures.
    samples : int
        Number of evaluations.
    counterexample : dict or None
        The numbers of the worst sample when the step fails.
    correction : str or None
        The corrected statement, where the step fails.
    """

    step: str
    equation: str
    claim: str
    holds: bool
    worst_ratio: float
    measure: str
    samples: int
    counterexample: dict[str, Any] | None = None
    correction: str | None = None

    def to_dict(self) -> dict[str, Any]:
        """JSON-ready form."""
        return {k: _plain(v) for k, v in self.__dict__.items()}


def _plain(v: Any) -> Any:
    if isinstance(v, np.ndarray):
        return v.tolist()
    if isinstance(v, np.generic):
        return v.item()
    if isinstance(v, dict):
        return {k: _plain(x) for k, x in v.items()}
    if isinstance(v, tuple | list):
        return [_plain(x) for x in v]
    return v


@dataclass(frozen=True, eq=False)
class AuditCase:
    """One case on which the proof is checked.

    Attributes
    ----------
    space : EdgeSpace
    sigma : float
    xi : (float, float)
        Lipschitz constants used in the bounds.
    n : int
        Agent dimension.
    delta_u : float
        Step of the uniform quantizer (Eq. (qus)).
    delta_log : float
        Step ``delta_u`` of the logarithmic quantizer in the log domain (Sec. 4.2).
    """

    space: EdgeSpace
    sigma: float
    xi: tuple[float, float]
    n: int = 1
    delta_u: float = 1.0
    delta_log: float = 0.01
    label: str = field(default="case")


def _as_case(target: Any) -> AuditCase:
    if isinstance(target, AuditCase):
        return target
    if isinstance(target, Mapping):
        es = as_edge_space(target["space"])
        return AuditCase(
            es, validate_sigma(target["sigma"]), validate_xi(target["xi"]),
            int(target.get("n", 1)), float(target.get("delta_u", 1.0)),
            float(target.get("delta_log", 0.01)), str(target.get("label", "case")),
        )  # fmt: skip
    if isinstance(target, tuple):
        space, sigma, xi, *rest = target
        return _as_case({"space": space, "sigma": sigma, "xi": xi, "n": rest[0] if rest else 1})
    return _case_from_scenario(as_scenario(target, field="target"))


def _case_from_scenario(sc: Scenario) -> AuditCase:
    xi = sc.agents.lipschitz
    if xi is None:
        info = sc.model().lipschitz()
        xi = (info.xi1, info.xi2)
    kind, delta = sc.quantizer.kind, sc.quantizer.delta
    return AuditCase(
        as_edge_space(sc.edge_space()), validate_sigma(sc.protocol.sigma), validate_xi(xi),
        int(sc.agents.dim), delta if kind in ("uniform", "midtread") else 1.0,
        delta if kind == "logarithmic" else 0.01, str(getattr(sc, "name", "scenario")),
    )  # fmt: skip


# ============================================================ random graphs
def random_qsc_digraph(
    rng: np.random.Generator,
    num_nodes: int,
    extra_edges: int = 0,
    weight_range: tuple[float, float] = (0.05, 2.0),
) -> tuple[Digraph, list[int]]:
    """A random quasi-strongly connected digraph: a random spanning arborescence plus extras.

    Parameters
    ----------
    rng : numpy.random.Generator
    num_nodes : int
        ``N >= 2``.
    extra_edges : int
        Number of extra (co-tree) edges, at most the number of free ordered pairs.
    weight_range : (float, float)
        Weights are drawn uniformly from this range.

    Returns
    -------
    (Digraph, list of int)
        The digraph (nodes ``0 .. N-1``) and the positions of its tree edges.
    """
    perm = rng.permutation(num_nodes)
    edges = [(int(perm[rng.integers(0, k)]), int(perm[k])) for k in range(1, num_nodes)]
    used = set(edges)
    free = [(a, b) for a in range(num_nodes) for b in range(num_nodes) if a != b]
    free = [e for e in free if e not in used]
    pick = rng.permutation(len(free))[: min(extra_edges, len(free))]
    edges += [free[int(p)] for p in pick]
    w = rng.uniform(*weight_range, size=len(edges))
    g = Digraph.from_edges(edges, weights=w, nodes=list(range(num_nodes)))
    return g, list(range(num_nodes - 1))


def _random_case(rng: np.random.Generator, k: int) -> AuditCase:
    N = int(rng.integers(3, 9))
    g, tree = random_qsc_digraph(rng, N, int(rng.integers(0, N + 2)))
    es = decompose(g, tree_edges=tree)
    sol = solve_edge_lyapunov(es)
    s_min = math.sqrt(sol.lambda_max / 2.0 + 1.0)
    sigma = max(s_min, 1.0) * float(rng.uniform(1.05, 1.6))
    lq = float(lambda_min_Q(sol.eigenvalues, sigma))
    norm_P = (sigma + 1.0) * sol.lambda_max
    xi_max = lq / (2.0 * math.sqrt(2.0) * norm_P)
    xi = (float(rng.uniform(0, xi_max)), float(rng.uniform(0, xi_max)))
    return AuditCase(es, sigma, xi, int(rng.integers(1, 4)), 1.0, 0.01, f"random-{k}")


# ============================================================ helpers
@dataclass
class _Worst:
    ratio: float = -math.inf
    detail: dict[str, Any] | None = None
    count: int = 0

    def add(self, ratio: float, detail: dict[str, Any]) -> None:
        self.count += 1
        if ratio > self.ratio:
            self.ratio, self.detail = float(ratio), detail


def _rel(a: Array, b: Array) -> float:
    scale = max(1.0, float(np.abs(a).max()), float(np.abs(b).max()))
    return float(np.abs(a - b).max()) / scale


# ============================================================ the steps
def _edgelyap_sign(case: AuditCase, w: _Worst) -> None:
    sol = solve_edge_lyapunov(case.space)
    # the printed equation H L + L^T H = -I, solved on its own (theory derives it as -H)
    m = case.space.n_tree
    printed = solve_continuous_lyapunov(case.space.L_hat_e.T, -np.eye(m))
    lam = float(np.linalg.eigvalsh(0.5 * (printed + printed.T))[-1])
    # "ratio": 1 + how far the printed solution is from positive definite (> 1: not PD)
    w.add(1.0 - lam / max(sol.lambda_max, 1e-300), {
        "graph": case.label,
        "printed_solution_max_eigenvalue": lam,
        "min_real_eigenvalue_L_hat_e": float(np.linalg.eigvals(case.space.L_hat_e).real.min()),
    })  # fmt: skip


def _p_pd(case: AuditCase, w: _Worst) -> None:
    H = solve_edge_lyapunov(case.space).H
    for s in (0.5, 0.9, 0.999, 1.001, 1.1, 2.0, case.sigma):
        P = np.kron(np.array([[s, 1.0], [1.0, s]]), H)
        pd = bool(np.linalg.eigvalsh(P)[0] > 0)
        w.add(0.0 if pd == (s > 1.0) else 1.0, {"graph": case.label, "sigma": s})


def _q_closed_form(case: AuditCase, w: _Worst, printed_sign: bool = False) -> None:
    H = solve_edge_lyapunov(case.space).H
    for s in (case.sigma, 1.3 * case.sigma, 2.5):
        m = theory_matrices(case.space, s, -H if printed_sign else H)
        w.add(_rel(m.Q, m.Q_closed_form), {
            "graph": case.label, "sigma": s, "max_abs_residual": m.Q_residual,
        })  # fmt: skip


def _schur(case: AuditCase, w: _Worst) -> None:
    for s in (case.sigma, 1.7 * case.sigma):
        m = theory_matrices(case.space, s)
        w.add(_rel(m.schur, m.schur_closed_form), {"graph": case.label, "sigma": s})


def _q_pd(case: AuditCase, w: _Worst) -> None:
    sol = solve_edge_lyapunov(case.space)
    s_min = math.sqrt(sol.lambda_max / 2.0 + 1.0)
    for s in s_min * np.array([0.7, 0.95, 0.999, 1.001, 1.05, 1.5]):
        Q = theory_matrices(case.space, float(s), sol.H).Q
        pd = bool(np.linalg.eigvalsh(Q)[0] > 0)
        w.add(0.0 if pd == (s > s_min) else 1.0, {"graph": case.label, "sigma": s})


def _linear_f(rng: np.random.Generator, xi: tuple[float, float], n: int) -> tuple[Array, Array]:
    """Random ``f(x, v) = A x + B v`` with ``||A|| = xi_1``, ``||B|| = xi_2`` (Assumption 1)."""
    out = []
    for c in xi:
        M = rng.standard_normal((n, n))
        out.append(c * M / np.linalg.norm(M, 2))
    return out[0], out[1]


def _stsubsys(case: AuditCase, w: _Worst, rng: np.random.Generator, samples: int) -> None:
    es, s, n = case.space, case.sigma, case.n
    m = theory_matrices(es, s)
    q = make_quantizer("uniform", case.delta_u)
    E, Ew, ET = es.E, es.E_odot_w, es.E_T
    for _ in range(max(3, samples // 20)):
        A, B = _linear_f(rng, (1.0, 1.0), n)
        x, v = rng.standard_normal((2, es.graph.num_nodes, n)) * 3.0
        xe, ve = E.T @ x, E.T @ v
        F = x @ A.T + v @ B.T
        vdot = F - s**2 * Ew @ q(xe) - s**3 * Ew @ q(ve)
        lhs = np.vstack([ET.T @ v, ET.T @ vdot])
        z = np.vstack([ET.T @ x, ET.T @ v])
        om = np.vstack([q(xe) - xe, q(ve) - ve])
        F_T = np.vstack([np.zeros_like(ET.T @ F), ET.T @ F])
        w.add(_rel(lhs, F_T + m.L_T @ z + m.L_T1 @ om), {"graph": case.label})


def _normf(case: AuditCase, w: _Worst, wc: _Worst, rng: np.random.Generator, samples: int) -> None:
    es, n = case.space, case.n
    ET = es.E_T
    xis = [case.xi, (1.0, 1.0), *(tuple(rng.uniform(0, 1, 2)) for _ in range(3))]
    for xi in xis:
        for k in range(max(4, samples // 10)):
            A, B = (xi[0] * np.eye(n), xi[1] * np.eye(n)) if k == 0 else _linear_f(rng, xi, n)
            x = rng.standard_normal((es.graph.num_nodes, n))
            v = x.copy() if k == 0 else rng.standard_normal(x.shape)
            F_T = ET.T @ (x @ A.T + v @ B.T)
            zn = math.hypot(np.linalg.norm(ET.T @ x), np.linalg.norm(ET.T @ v))
            if zn == 0.0 or max(xi) == 0.0:
                continue
            lhs = float(np.linalg.norm(F_T))
            w.add(lhs / (max(xi) * zn), {
                "graph": case.label, "xi": list(xi), "f": "A x + B v, ||A|| = xi1, ||B|| = xi2",
                "x_T_equals_v_T": k == 0, "norm_F_T": lhs, "norm_z_T": zn,
                "printed_bound": max(xi) * zn, "correct_bound": math.hypot(*xi) * zn,
            })  # fmt: skip
            wc.add(lhs / (math.hypot(*xi) * zn), {"graph": case.label})


def _omega(q: Any, xe: Array, ve: Array) -> Array:
    return np.vstack([q(xe) - xe, q(ve) - ve])


def _normque(case: AuditCase, w: _Worst, rng: np.random.Generator, samples: int) -> None:
    es, n, L = case.space, case.n, case.space.graph.num_edges
    q = make_quantizer("uniform", case.delta_u)
    for _ in range(samples):
        x, v = rng.standard_normal((2, es.graph.num_nodes, n)) * 5.0
        om = _omega(q, es.E.T @ x, es.E.T @ v)
        w.add(float(np.linalg.norm(om)) / (math.sqrt(2 * n * L) * case.delta_u), {})


def _normqle(case: AuditCase, w: _Worst, rng: np.random.Generator, samples: int) -> None:
    es, n = case.space, case.n
    q = make_quantizer("logarithmic", case.delta_log)
    dl = -math.expm1(-case.delta_log)  # the paper's delta_l = 1 - exp(-delta_u)
    norm_RT = float(np.linalg.norm(es.R, 2))
    for _ in range(samples):
        x, v = rng.standard_normal((2, es.graph.num_nodes, n)) * 5.0
        ET = es.E_T
        zT = math.hypot(np.linalg.norm(ET.T @ x), np.linalg.norm(ET.T @ v))
        om = _omega(q, es.E.T @ x, es.E.T @ v)
        w.add(float(np.linalg.norm(om)) / (dl * norm_RT * zT), {"graph": case.label})


def _delta_l_relation(w: _Worst) -> None:
    for du in (0.01, 0.1, 0.5, 0.9, 0.96, 0.97, 1.0, 1.5, 2.0):
        q = make_quantizer("logarithmic", du)
        a = np.exp(du * np.arange(-3, 4, dtype=float))  # ln a on the grid: error exactly du/2
        a = np.concatenate([a, np.exp(rng_grid(du))])
        ratio = float(np.max(np.abs(q(a) - a) / a)) / -math.expm1(-du)
        w.add(ratio, {
            "delta_u": du, "a": float(a[0]), "q_l(a)": float(q(a[:1])[0]),
            "relative_error": float(abs(q(a[:1])[0] - a[0]) / a[0]),
            "paper_delta_l": -math.expm1(-du), "exact_delta_l": math.expm1(du / 2),
        })  # fmt: skip


def rng_grid(du: float) -> Array:
    """Log-domain points spread over a few cells (deterministic)."""
    return np.linspace(-3 * du, 3 * du, 61)


def _worst_omega(q_bound: Array, g: Array) -> Array:
    """The error in ``|omega_i| <= bound_i`` maximising ``g . omega`` (a box corner)."""
    return q_bound * np.where(g >= 0, 1.0, -1.0)


def _adversarial_z(P: Array, m: int, A: Array, B: Array, n: int) -> Array:
    """The unit ``z_T`` (shape ``(2m, n)``) maximising ``z^T (P (x) I_n) F_T(z)``."""
    Im = np.eye(m)
    M = np.block([[np.zeros((m * n, 2 * m * n))], [np.kron(Im, A), np.kron(Im, B)]])
    K = np.kron(P, np.eye(n)) @ M
    _, U = np.linalg.eigh(0.5 * (K + K.T))
    return np.asarray(U[:, -1].reshape(2 * m, n))


def _vdot_chain(
    case: AuditCase, w: _Worst, rng: np.random.Generator, samples: int, kind: str
) -> None:
    """The perturbation terms of V' against the bound the corrected proof claims for them."""
    es, s, n = case.space, case.sigma, case.n
    m_t, L = es.n_tree, es.graph.num_edges
    mats = theory_matrices(es, s)
    delta = case.delta_u if kind == "uniform" else case.delta_log
    c = analyze(es, s, case.xi, n=n, quantizer=kind, delta=delta).corrected
    if not c.hypotheses_hold:
        return
    RT = np.kron(np.eye(2), es.R.T)
    PL = mats.P @ mats.L_T1
    root = math.sqrt(2 * n * L)
    for k in range(samples):
        A, B = _linear_f(rng, case.xi, n)
        z = _adversarial_z(mats.P, m_t, A, B, n) if k == 0 else rng.standard_normal((2 * m_t, n))
        zn = float(np.linalg.norm(z))
        F_T = np.vstack([np.zeros((m_t, n)), z[:m_t] @ A.T + z[m_t:] @ B.T])
        if kind == "uniform":
            bound = np.full((2 * L, n), delta)
            rhs = 2 * zn * (c.xi_effective * c.norm_P * zn + root * delta * c.norm_P_LT1)
        else:
            assert c.delta_l is not None and c.pi is not None
            bound = c.delta_l * np.abs(RT @ z)
            rhs = (c.lambda_min_Q - c.pi) * zn**2
        om = _worst_omega(bound, PL.T @ z)
        pert = 2.0 * float(np.sum(z * (mats.P @ F_T))) + 2.0 * float(np.sum(z * (PL @ om)))
        w.add(pert / rhs if rhs > 0 else 0.0, {"graph": case.label, "sample": k})


def _uccond_ball(w: _Worst) -> None:
    """V' < 0 outside |z| <= r0 does not keep z in that ball: a planar counterexample.

    ``P = diag(1, kappa)``, ``r0 = 1``, ``z' = P^{-1} S z - g (|z|^2 - 1) z`` with ``S`` skew:
    ``V' = -2 g (|z|^2 - 1) V < 0`` for ``|z| > 1``, yet the orbit settles on a cycle that
    leaves the unit ball (its sup is below ``sqrt(kappa)``).
    """
    kappa, g = 4.0, 0.05
    Pinv_S = np.array([[0.0, 1.0], [-1.0 / kappa, 0.0]])

    def rhs(t: float, z: Array) -> Array:
        return np.asarray(Pinv_S @ z - g * (z @ z - 1.0) * z)

    sol = solve_ivp(rhs, (0.0, 400.0), [0.0, 1.0], rtol=1e-10, atol=1e-12, max_step=0.5)
    late = np.linalg.norm(sol.y[:, sol.t > 200.0], axis=0)
    zmax = float(late.max())
    w.add(zmax / 1.0, {
        "system": "z' = P^-1 S z - 0.05 (|z|^2 - 1) z, P = diag(1, 4), S = [[0, 1], [-1, 0]]",
        "r0": 1.0, "limsup_norm_z": zmax, "sqrt_kappa_r0": math.sqrt(kappa),
    })  # fmt: skip


def _esm(w: _Worst, wc: _Worst) -> None:
    """``z' = -(pi / (2 lam)) z`` with ``P = lam I`` meets ``V' = -pi |z|^2`` exactly."""
    lam, pi_ = 2.0, 1.0
    for t in (1.0, 5.0, 10.0, 20.0):
        actual = math.exp(-pi_ * t / (2 * lam))
        printed = 1.0 * math.exp(-pi_ * t / lam)  # kappa = 1
        w.add(actual / printed, {
            "system": "z' = -(pi/(2 lam)) z, P = lam I, lam = 2, pi = 1 (V' = -pi |z|^2)",
            "t": t, "norm_z": actual, "printed_estimate": printed, "corrected_estimate": actual,
        })  # fmt: skip
        wc.add(actual / (1.0 * math.exp(-pi_ * t / (2 * lam))), {})


def _chua(w: _Worst, xi2_published: float = PAPER_XI[1]) -> None:
    model = resolve_model("chua", {}, 3)
    exact = chua_lipschitz().xi2
    zeta, tau, chi, a = 0.01, 0.001, 0.018, -4.0 / 3.0
    J = np.array([[zeta * (-1 - a), zeta, 0.0], [tau, -tau, tau], [0.0, -chi, 0.0]])
    d = np.linalg.svd(J)[2][0] * 0.5  # inside |v1| < 1: f is linear with Jacobian J
    x = np.zeros((2, 3))
    fv = model.f(x, np.stack([np.zeros(3), d]), 0.0)
    ratio = float(np.linalg.norm(fv[1] - fv[0])) / (xi2_published * float(np.linalg.norm(d)))
    w.add(ratio, {
        "v": [0.0, 0.0, 0.0], "w": d.tolist(), "published_xi2": xi2_published,
        "exact_xi2": exact, "difference_quotient": ratio * xi2_published,
    })  # fmt: skip


# ============================================================ driver
_CLAIMS: dict[str, tuple[str, str]] = {
    "edgelyap_sign": ("Eq. (edgelyap)", "H L_hat_e + L_hat_e^T H = -I has a positive definite H"),
    "p_pd_iff_sigma_gt_1": (
        "proof of Thm. 1",
        "P = [[sigma H, H], [H, sigma H]] > 0 iff sigma > 1",
    ),
    "q_closed_form": (
        "proof of Thm. 1",
        "-(P L_T + L_T^T P) = [[s^2 I, s^3 I - s H], [s^3 I - s H, s^4 I - 2H]]",
    ),
    "schur_identity": ("proof of Thm. 1", "Q_3 - Q_2^T Q_1^-1 Q_2 = H (2 (sigma^2 - 1) I - H)"),
    "q_pd_iff_sigma_gt_sigma_min": (
        "proof of Thm. 1",
        "Q > 0 iff sigma > sqrt(lambda_max(H)/2 + 1)",
    ),
    "stsubsys": ("Eq. (STsubsys)", "z_T' = F_T + (L_T (x) I) z_T + (L_T1 (x) I) omega"),
    "normf": ("Eq. (normf)", "|F_T| <= max(xi_1, xi_2) |z_T|"),
    "normque": ("Eq. (normque)", "|omega| <= sqrt(2 n L) delta_u"),
    "normqle": ("Eq. (normqle)", "|omega| <= delta_l |z| <= delta_l ||R^T|| |z_T|"),
    "delta_l_relation": (
        "Sec. 4.2",
        "q_l = exp(q_u(ln .)) with step delta_u satisfies |q_l(a) - a| <= (1 - e^-delta_u) |a|",
    ),
    "vdot_uniform": (
        "proof of Thm. 1 (1)",
        "2 z^T P F_T + 2 z^T P L_T1 w <= 2 xi ||P|| |z|^2 + 2 sqrt(2nL) d_u ||P L_T1|| |z|",
    ),
    "vdot_logarithmic": (
        "proof of Thm. 1 (2)",
        "2 z^T P F_T + 2 z^T P L_T1 w <= (2 xi ||P|| + 2 d_l ||P L_T1|| ||R^T||) |z|^2",
    ),
    "uccond_ball": ("Thm. 1 (1), Eq. (uccond)", "V' < 0 for |z_T| > r0 implies |z_T| -> ball r0"),
    "esm_estimate": (
        "Eq. (esm)",
        "V' <= -pi |z|^2 implies |z(t)| <= kappa exp(-pi t / lambda_max(P)) |z(0)|",
    ),
    "chua_lipschitz": ("Sec. 4", "Chua's f satisfies Assumption 1 with xi = (0, 4.3871e-3)"),
}

#: The audited steps, in the order of the proof.
STEPS: tuple[str, ...] = tuple(_CLAIMS)

_CORRECTIONS = {
    "edgelyap_sign": "solve H L_hat_e + L_hat_e^T H = +I (then H > 0 and Q's closed form holds)",
    "normf": "|F_T| <= sqrt(xi_1^2 + xi_2^2) |z_T|",
    "delta_l_relation": "exact relative bound exp(delta_u/2) - 1; 1 - e^-delta_u bounds it only "
    "for delta_u <= 2 ln(golden ratio) ~ 0.962",
    "uccond_ball": "|z_T| is ultimately <= sqrt(lambda_max(P)/lambda_min(P)) r0 (Khalil Thm 4.18)",
    "esm_estimate": "|z(t)| <= sqrt(kappa) exp(-pi t / (2 lambda_max(P))) |z(0)|",
    "chua_lipschitz": "xi = (0, max_k ||J_k||_2) = (0, 0.0206765) for the printed parameters",
}

_IDENTITY = "largest residual relative to the size of the terms"

#: ``step -> (what worst_ratio measures, the limit it must not exceed)``.
_MEASURES: dict[str, tuple[str, float]] = {
    "edgelyap_sign": ("1 - lambda_max(H_printed)/lambda_max(H); >= 1 means not PD", 1.0),
    "p_pd_iff_sigma_gt_1": ("1 where the equivalence fails on a grid of sigma", 0.0),
    "q_closed_form": (_IDENTITY + " (H from the +I equation)", 0.0),
    "schur_identity": (_IDENTITY, 0.0),
    "q_pd_iff_sigma_gt_sigma_min": ("1 where the equivalence fails near sigma_min", 0.0),
    "stsubsys": (_IDENTITY + " (node dynamics, uniform quantizer, linear f)", 0.0),
}


def audit_proof(
    target: Any,
    rng: np.random.Generator | None = None,
    *,
    samples: int = 100,
    random_graphs: int = 0,
) -> tuple[AuditFinding, ...]:
    """Check each step of the proof of Theorem 1 numerically.

    Parameters
    ----------
    target : Scenario, AuditCase, mapping or tuple
        The case: a scenario (a Scenario, a built-in name or a TOML file); an
        [AuditCase][edgeagree.theory.AuditCase]; ``{"space", "sigma", "xi", "n", "delta_u",
        "delta_log"}``; or ``(space, sigma, xi[, n])``.
    rng : numpy.random.Generator, optional
        Source of the random vectors and graphs (``default_rng(0)`` when omitted).
    samples : int
        Random vectors per step and graph.
    random_graphs : int
        Number of random quasi-strongly connected digraphs checked besides the case.

    Returns
    -------
    tuple of AuditFinding
        One per step of ``STEPS``, in that order. ``normf``, ``q_closed_form`` and
        ``esm_estimate`` also report, in ``measure``, the check of the corrected statement
        (or of the printed sign).

    Examples
    --------
    >>> from edgeagree.scenario import load_scenario
    >>> fs = audit_proof(load_scenario("paper-uniform"), samples=5)
    >>> sorted(f.step for f in fs if not f.holds)  # doctest: +NORMALIZE_WHITESPACE
    ['chua_lipschitz', 'delta_l_relation', 'edgelyap_sign', 'esm_estimate', 'normf',
     'uccond_ball']
    """
    rng = np.random.default_rng(0) if rng is None else rng
    cases = [_as_case(target)] + [_random_case(rng, k) for k in range(random_graphs)]
    W = {k: _Worst() for k in [*STEPS, "normf_corrected", "esm_corrected", "q_closed_printed"]}
    for case in cases:
        _graph_steps(case, W, rng, samples)
    _delta_l_relation(W["delta_l_relation"])
    _uccond_ball(W["uccond_ball"])
    _esm(W["esm_estimate"], W["esm_corrected"])
    _chua(W["chua_lipschitz"])
    return tuple(_collect(step, W) for step in STEPS)


def _graph_steps(
    case: AuditCase, W: dict[str, _Worst], rng: np.random.Generator, samples: int
) -> None:
    _edgelyap_sign(case, W["edgelyap_sign"])
    _p_pd(case, W["p_pd_iff_sigma_gt_1"])
    _q_closed_form(case, W["q_closed_form"])
    _q_closed_form(case, W["q_closed_printed"], printed_sign=True)
    _schur(case, W["schur_identity"])
    _q_pd(case, W["q_pd_iff_sigma_gt_sigma_min"])
    _stsubsys(case, W["stsubsys"], rng, samples)
    _normf(case, W["normf"], W["normf_corrected"], rng, samples)
    _normque(case, W["normque"], rng, samples)
    _normqle(case, W["normqle"], rng, samples)
    _vdot_chain(case, W["vdot_uniform"], rng, samples, "uniform")
    _vdot_chain(case, W["vdot_logarithmic"], rng, samples, "logarithmic")


def _collect(step: str, W: dict[str, _Worst]) -> AuditFinding:
    w = W[step]
    measure, limit = _MEASURES.get(step, ("worst lhs / rhs over the samples", 1.0))
    extra = {
        "normf": ("normf_corrected", "corrected bound: worst ratio"),
        "esm_estimate": ("esm_corrected", "corrected estimate: worst ratio"),
        "q_closed_form": ("q_closed_printed", "with the printed -I sign: relative residual"),
    }
    if step in extra:
        key, label = extra[step]
        measure = f"{measure}; {label} {W[key].ratio:.6g}"
    eq, claim = _CLAIMS[step]
    if step == "edgelyap_sign":
        holds = w.ratio < 1.0
    else:
        holds = w.ratio <= limit * (1.0 + RTOL) if limit else w.ratio <= RTOL
    return AuditFinding(
        step, eq, claim, bool(holds), w.ratio, measure, w.count,
        None if holds else _plain(w.detail), None if holds else _CORRECTIONS.get(step),
    )  # fmt: skip
