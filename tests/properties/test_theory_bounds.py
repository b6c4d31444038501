"""Property tests: every bound the corrected proof of Theorem 1 claims, on random digraphs.

Graphs: a random spanning arborescence plus random extra edges, weights in [0.05, 2]
(``tests.strategies.qsc_digraphs``). Vectors: random node states, random Lipschitz ``f``
(linear with prescribed spectral norms, and a componentwise ``sin``/``tanh`` one), the actual
quantizers of ``edgeagree.quantizers`` and the worst-case quantization error allowed by the
bounds. Oracles: ``numpy.linalg.eigvalsh`` for the closed forms, ``scipy.linalg.expm`` for the
linear closed loop. ``SLACK`` is the floating-point slack of each inequality.
"""

from __future__ import annotations

import math

import numpy as np
import scipy.linalg as sla
from hypothesis import HealthCheck, given, settings
from hypothesis import strategies as st

from edgeagree.edgespace import decompose
from edgeagree.quantizers import make_quantizer
from edgeagree.theory import analyze, lambda_min_Q, solve_edge_lyapunov, theory_matrices
from tests.strategies import qsc_digraphs

SETTINGS = settings(max_examples=60, deadline=None, suppress_health_check=[HealthCheck.too_slow])
SLACK = 1e-9
seeds = st.integers(0, 2**32 - 1)


def _setup(g, seed: int, n_max: int = 3):
    """A feasible case: sigma above sigma_min, xi small enough for a positive margin."""
    rng = np.random.default_rng(seed)
    es = decompose(g)
    sol = solve_edge_lyapunov(es)
    sigma = math.sqrt(sol.lambda_max / 2 + 1) * float(rng.uniform(1.05, 1.8))
    sigma = max(sigma, 1.05)
    lq = float(lambda_min_Q(sol.eigenvalues, sigma))
    xi_cap = lq / (2 * (sigma + 1) * sol.lambda_max * math.sqrt(2))
    xi = (float(rng.uniform(0, xi_cap)), float(rng.uniform(0, xi_cap)))
    n = int(rng.integers(1, n_max + 1))
    return rng, es, sigma, xi, n


def _linear_f(rng, xi, n):
    mats = []
    for c in xi:
        M = rng.standard_normal((n, n))
        mats.append(c * M / np.linalg.norm(M, 2))
    return mats


def _edge_states(es, x, v):
    ET = es.E_T
    return np.vstack([ET.T @ x, ET.T @ v]), es.E.T @ x, es.E.T @ v


@SETTINGS
@given(qsc_digraphs(max_nodes=10), seeds)
def test_closed_forms(g, seed):
    _, es, sigma, _, _ = _setup(g, seed)
    m = theory_matrices(es, sigma)
    scale = max(1.0, float(np.abs(m.Q).max()))
    assert m.Q_residual <= 1e-10 * scale
    assert m.schur_residual <= 1e-10 * scale
    h = solve_edge_lyapunov(es).eigenvalues
    assert math.isclose(float(lambda_min_Q(h, sigma)), np.linalg.eigvalsh(m.Q)[0], abs_tol=1e-9)
    assert np.linalg.eigvalsh(m.P)[0] > 0  # sigma > 1
    assert np.linalg.eigvalsh(m.Q)[0] > 0  # sigma > sigma_min


@SETTINGS
@given(qsc_digraphs(max_nodes=10), seeds)
def test_normf_corrected(g, seed):
    rng, es, _, _, n = _setup(g, seed)
    xi = tuple(rng.uniform(0, 2, 2))
    A, B = _linear_f(rng, xi, n)
    x, v = rng.standard_normal((2, g.num_nodes, n))
    if rng.random() < 0.3:
        v = x * xi[1] / max(xi[0], 1e-12)  # the equality direction (a, b) || (xi_1, xi_2)
    for F in (x @ A.T + v @ B.T, xi[0] * np.sin(x) + xi[1] * np.tanh(v)):
        F_T = es.E_T.T @ F
        z, _, _ = _edge_states(es, x, v)
        assert np.linalg.norm(F_T) <= math.hypot(*xi) * np.linalg.norm(z) * (1 + SLACK)


@SETTINGS
@given(qsc_digraphs(max_nodes=10), seeds, st.sampled_from(["uniform", "midtread"]))
def test_normque(g, seed, kind):
    rng, es, _, _, n = _setup(g, seed)
    delta = float(rng.uniform(0.01, 3))
    q = make_quantizer(kind, delta)
    x, v = rng.standard_normal((2, g.num_nodes, n)) * 10
    _, xe, ve = _edge_states(es, x, v)
    om = np.vstack([q(xe) - xe, q(ve) - ve])
    assert np.linalg.norm(om) <= math.sqrt(2 * n * g.num_edges) * delta * (1 + SLACK)


@SETTINGS
@given(qsc_digraphs(max_nodes=10), seeds)
def test_normqle_exact_bound(g, seed):
    rng, es, _, _, n = _setup(g, seed)
    delta_u = float(rng.uniform(0.001, 3))  # also beyond 2 ln(golden ratio)
    q = make_quantizer("logarithmic", delta_u)
    dl = math.expm1(delta_u / 2)
    x, v = rng.standard_normal((2, g.num_nodes, n)) * 10
    zT, xe, ve = _edge_states(es, x, v)
    om = np.vstack([q(xe) - xe, q(ve) - ve])
    z = np.vstack([xe, ve])
    assert np.linalg.norm(om) <= dl * np.linalg.norm(z) * (1 + 1e-12) + 1e-300
    norm_RT = np.linalg.norm(es.R.T, 2)
    assert np.linalg.norm(z) <= norm_RT * np.linalg.norm(zT) * (1 + SLACK)


def _vdot(m, z, F_T, om):
    zdot = F_T + m.L_T @ z + m.L_T1 @ om
    return 2.0 * float(np.sum(z * (m.P @ zdot)))


@SETTINGS
@given(qsc_digraphs(max_nodes=10), seeds)
def test_vdot_logarithmic_worst_case(g, seed):
    """V' <= -pi |z_T|^2 along Eq. (STsubsys) with the worst error |omega_i| <= d_l |z_i|."""
    rng, es, sigma, xi, n = _setup(g, seed)
    a = analyze(es, sigma, xi, n=n, quantizer="logarithmic", delta=0.01).corrected
    m = theory_matrices(es, sigma)
    RT = np.kron(np.eye(2), es.R.T)
    A, B = _linear_f(rng, xi, n)
    for _ in range(5):
        z = rng.standard_normal((2 * es.n_tree, n))
        m_t = es.n_tree
        F_T = np.vstack([np.zeros((m_t, n)), z[:m_t] @ A.T + z[m_t:] @ B.T])
        g_om = (m.P @ m.L_T1).T @ z
        om = a.delta_l * np.abs(RT @ z) * np.where(g_om >= 0, 1.0, -1.0)
        bound = -a.pi * float(np.sum(z * z))
        assert _vdot(m, z, F_T, om) <= bound + SLACK * abs(bound)


@SETTINGS
@given(qsc_digraphs(max_nodes=10), seeds)
def test_vdot_uniform_worst_case(g, seed):
    rng, es, sigma, xi, n = _setup(g, seed)
    delta = float(rng.uniform(0.01, 2))
    a = analyze(es, sigma, xi, n=n, quantizer="uniform", delta=delta).corrected
    m = theory_matrices(es, sigma)
    A, B = _linear_f(rng, xi, n)
    m_t, L = es.n_tree, g.num_edges
    z = rng.standard_normal((2 * m_t, n)) * float(rng.uniform(0.1, 100))
    F_T = np.vstack([np.zeros((m_t, n)), z[:m_t] @ A.T + z[m_t:] @ B.T])
    om = delta * np.where((m.P @ m.L_T1).T @ z >= 0, 1.0, -1.0)
    zn = float(np.linalg.norm(z))
    bound = -a.stability_margin * zn**2 + 2 * math.sqrt(2 * n * L) * delta * a.norm_P_LT1 * zn
    assert _vdot(m, z, F_T, om) <= bound + SLACK * max(1.0, abs(bound))


@SETTINGS
@given(qsc_digraphs(max_nodes=8), seeds)
def test_corrected_trajectory_estimate_linear_closed_loop(g, seed):
    """Eq. (esm) corrected, on z' = (L_T (x) I + G) z with f = A x + B v (no quantizer)."""
    rng, es, sigma, xi, n = _setup(g, seed, n_max=2)
    c = analyze(es, sigma, xi, n=n, delta_l=1e-12).corrected
    m = theory_matrices(es, sigma)
    A, B = _linear_f(rng, xi, n)
    m_t = es.n_tree
    Z = np.zeros((m_t * n, 2 * m_t * n))
    G = np.vstack([Z, np.hstack([np.kron(np.eye(m_t), A), np.kron(np.eye(m_t), B)])])
    M = np.kron(m.L_T, np.eye(n)) + G
    z0 = rng.standard_normal(2 * m_t * n)
    for t in (0.5, 2.0, 10.0, 40.0):
        zt = sla.expm(M * t) @ z0
        est = float(c.z_bound(t, float(np.linalg.norm(z0))))
        assert np.linalg.norm(zt) <= est * (1 + 1e-7)


@SETTINGS
@given(qsc_digraphs(max_nodes=8), seeds)
def test_corrected_radius_encloses_sublevel_set(g, seed):
    """sqrt(kappa) r0 bounds |z| on {V <= lambda_max(P) r0^2} (Khalil Thm 4.18); r0 may not."""
    _, es, sigma, xi, n = _setup(g, seed)
    c = analyze(es, sigma, xi, n=n, quantizer="uniform", delta=0.1).corrected
    r = c.uniform_radius
    r0 = r / math.sqrt(c.kappa)  # Eq. (uccond) with the corrected margin
    P = theory_matrices(es, sigma).P
    w, U = np.linalg.eigh(P)
    z = U[:, 0] * r0 * math.sqrt(w[-1] / w[0])  # on the boundary of the sublevel set
    assert float(z @ P @ z) <= w[-1] * r0**2 * (1 + 1e-9)
    assert np.linalg.norm(z) <= r * (1 + 1e-9)
    assert np.linalg.norm(z) >= r0 * (1 - 1e-9)
