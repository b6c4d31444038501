"""Tests of edgeagree.theory: the certificate of Theorem 1, printed and corrected.

References: the figures printed in Sec. 4.2 of the paper (``sigma = 1.64`` admissible,
``delta_l < 0.0301``, ``pi = 0.5387`` at ``delta_l = 0.01``); values re-derived by hand from
the closed forms (``||P|| = (sigma+1) lambda_max(H)``, ...); python-control's ``lyap`` as an
independent Lyapunov solver.
"""

from __future__ import annotations

import json
import math
from types import SimpleNamespace

import control
import numpy as np
import pytest

from edgeagree.edgespace import decompose
from edgeagree.errors import (
    ArgumentTypeError,
    ConfigError,
    NotQuasiStronglyConnectedError,
    TooLargeError,
)
from edgeagree.graph import Digraph
from edgeagree.scenario import load_scenario
from edgeagree.theory import (
    THEORY_MAX,
    analyze,
    analyze_scenario,
    lambda_min_Q,
    model_lipschitz,
    scenario_xi,
    solve_edge_lyapunov,
    theory_matrices,
)

PAPER_EDGES = [(1, 2), (2, 3), (3, 4), (3, 5), (5, 1)]
PAPER_WEIGHTS = [0.12, 0.24, 0.44, 0.43, 0.09]
XI_PUBLISHED = (0.0, 4.3871e-3)  # Sec. 4 of the paper
XI_CHUA = 0.02067652450291105  # max_k ||J_k||_2 over Chua's two linear pieces (computed below)


@pytest.fixture(scope="module")
def es():
    g = Digraph.from_edges(PAPER_EDGES, weights=PAPER_WEIGHTS)
    return decompose(g, tree_edges=[0, 1, 2, 3])


def _chua_xi2() -> float:
    """Reference: Jacobian of Chua's f in v on |v1| < 1 (slope a) and |v1| > 1 (slope b)."""
    zeta, tau, chi, a, b = 0.01, 0.001, 0.018, -4 / 3, -3 / 4
    norms = []
    for slope in (a, b):
        J = np.array([[zeta * (-1 - slope), zeta, 0], [tau, -tau, tau], [0, -chi, 0]])
        norms.append(np.linalg.norm(J, 2))
    return float(max(norms))


# ------------------------------------------------------------------ Lyapunov equation
def test_printed_lyapunov_equation_has_no_pd_solution(es):
    # Eq. (edgelyap) as printed: H L + L^T H = -I; L_hat_e has its spectrum in Re > 0
    assert np.linalg.eigvals(es.L_hat_e).real.min() > 0
    sol = solve_edge_lyapunov(es)
    assert sol.printed_solution_max_eigenvalue < 0
    assert sol.printed_solution_max_eigenvalue == pytest.approx(-sol.lambda_min, rel=1e-12)


def test_lyapunov_solution_and_residual(es):
    sol = solve_edge_lyapunov(es)
    L = es.L_hat_e
    assert sol.residual < 1e-13
    np.testing.assert_allclose(sol.H @ L + L.T @ sol.H, np.eye(4), atol=1e-13)
    assert sol.lambda_min > 0
    assert sol.lambda_max == pytest.approx(3.06741, abs=1e-5)  # lead's independent value


def test_lyapunov_matches_python_control(es):
    # control.lyap(A, Q) solves A X + X A^T + Q = 0; with A = L^T, Q = -I: L^T X + X L = I
    X = control.lyap(es.L_hat_e.T, -np.eye(4))
    np.testing.assert_allclose(solve_edge_lyapunov(es).H, X, rtol=1e-10, atol=1e-12)


# ------------------------------------------------------------------ matrices of the proof
def test_q_closed_form_matches_product(es):
    m = theory_matrices(es, 1.64)
    assert m.Q_residual < 1e-12
    assert m.schur_residual < 1e-12


def test_q_closed_form_fails_with_printed_sign(es):
    H_printed = -solve_edge_lyapunov(es).H  # the solution of the printed equation
    m = theory_matrices(es, 1.64, H=H_printed)
    # the top-left block is -sigma^2 I instead of +sigma^2 I
    np.testing.assert_allclose(m.Q[:4, :4], -(1.64**2) * np.eye(4), atol=1e-12)
    assert m.Q_residual > 5.0


def test_closed_form_norms_match_dense(es):
    a = analyze(es, 1.64, XI_PUBLISHED, n=3, delta_l=0.01)
    m = a.matrices
    c = a.printed
    assert c.norm_P == pytest.approx(np.linalg.norm(m.P, 2), rel=1e-12)
    assert c.norm_P_LT1 == pytest.approx(np.linalg.norm(m.P @ m.L_T1, 2), rel=1e-12)
    assert c.lambda_min_Q == pytest.approx(np.linalg.eigvalsh(m.Q)[0], rel=1e-10)
    assert c.lambda_min_P == pytest.approx(np.linalg.eigvalsh(m.P)[0], rel=1e-10)
    assert c.norm_RT == pytest.approx(np.linalg.norm(es.R.T, 2), rel=1e-12)


def test_lambda_min_Q_batched_equals_loop(es):
    h = solve_edge_lyapunov(es).eigenvalues
    sig = np.array([[1.2, 1.64], [2.0, 3.0]])
    batched = lambda_min_Q(h, sig)
    assert batched.shape == (2, 2)
    loop = [[float(lambda_min_Q(h, s)) for s in row] for row in sig]
    np.testing.assert_allclose(batched, loop, rtol=0, atol=0)


# ------------------------------------------------------------------ the paper's figures
def test_paper_sec42_printed_figures(es):
    """Sec. 4.2: sigma = 1.64 admissible, delta_l < 0.0301, pi = 0.5387 at delta_l = 0.01."""
    a = analyze(es, 1.64, XI_PUBLISHED, n=3, delta_l=0.01)
    p = a.printed
    assert p.feasible
    assert p.sigma_min == pytest.approx(1.59176, abs=1e-5)
    assert p.lambda_min_Q == pytest.approx(0.878256, abs=1e-6)
    assert p.norm_P == pytest.approx(8.09797, abs=1e-5)
    assert p.norm_P_LT1 == pytest.approx(6.71214, abs=1e-5)
    assert p.norm_RT == pytest.approx(2.0, abs=1e-12)
    assert p.stability_margin == pytest.approx(0.807202, abs=1e-6)
    assert round(p.delta_l_max, 4) == 0.0301
    assert p.delta_l_max == pytest.approx(0.030065, abs=1e-6)
    assert round(p.pi, 4) == 0.5387
    assert p.decay_rate == pytest.approx(p.pi / p.lambda_max_P, rel=1e-14)


def test_corrected_figures_with_exact_chua_constant(es):
    xi2 = _chua_xi2()
    assert xi2 == pytest.approx(XI_CHUA, rel=1e-12)
    a = analyze(es, 1.64, XI_PUBLISHED, n=3, delta_l=0.01, xi_corrected=(0.0, xi2))
    c = a.corrected
    margin = 0.878256 - 2 * xi2 * 8.09797
    assert c.stability_margin == pytest.approx(margin, abs=2e-5)
    assert c.feasible  # still admissible with the exact constant
    assert c.delta_l_max == pytest.approx(margin / (2 * 6.71214 * 2.0), abs=2e-6)
    assert c.delta_l_max == pytest.approx(0.020239, abs=1e-6)
    # corrected exponent: pi / (2 lambda_max(P)); prefactor sqrt(kappa)
    assert c.decay_rate == pytest.approx(c.pi / (2 * c.lambda_max_P), rel=1e-14)
    assert c.estimate_gain == pytest.approx(math.sqrt(c.kappa), rel=1e-14)


def test_normf_correction_changes_nothing_when_xi1_is_zero(es):
    a = analyze(es, 1.64, XI_PUBLISHED, n=3, delta_l=0.01)
    assert a.printed.stability_margin == a.corrected.stability_margin
    b = analyze(es, 1.64, (0.01, 0.01), n=3, delta_l=0.01)
    diff = b.printed.stability_margin - b.corrected.stability_margin
    assert diff == pytest.approx(2 * (math.sqrt(2) - 1) * 0.01 * b.printed.norm_P, rel=1e-12)


def test_uniform_radius_printed_and_corrected(es):
    a = analyze(es, 1.64, XI_PUBLISHED, n=3, quantizer="uniform", delta=1.0)
    p, c = a.printed, a.corrected
    # Eq. (uccond): 2 sqrt(2 n L) delta_u ||P L_T1|| / margin, n = 3, L = 5
    r0 = 2 * math.sqrt(30) * 1.0 * 6.712144 / 0.807202
    assert p.uniform_radius == pytest.approx(r0, rel=1e-5)
    assert c.uniform_radius == pytest.approx(math.sqrt(p.kappa) * r0, rel=1e-5)
    assert p.pi is None and "pi" not in p.to_dict()


def test_convergence_time_estimates(es):
    a = analyze(es, 1.64, XI_PUBLISHED, n=3, delta_l=0.01, radius=0.01, z0_norm=10.0)
    p, c = a.printed, a.corrected
    lmax, lmin = p.lambda_max_P, p.lambda_min_P
    T_printed = -(lmax / p.pi) * math.log(lmin * 0.01 / (lmax * 10.0))  # remark after proof
    assert p.convergence_time == pytest.approx(T_printed, rel=1e-12)
    T_corr = (2 * lmax / c.pi) * math.log(math.sqrt(lmax / lmin) * 10.0 / 0.01)
    assert c.convergence_time == pytest.approx(T_corr, rel=1e-12)
    # the estimate is reached at T: z_bound(T) == r
    assert float(c.z_bound(T_corr, 10.0)) == pytest.approx(0.01, rel=1e-10)
    assert c.convergence_time_for(1e3, 10.0) == 0.0  # already inside: clamp


def test_log_quantizer_delta_l_printed_vs_exact(es):
    a = analyze(es, 1.64, XI_PUBLISHED, n=3, quantizer="logarithmic", delta=0.01)
    assert a.printed.delta_l == pytest.approx(1 - math.exp(-0.01), rel=1e-14)  # Sec. 4.2
    assert a.corrected.delta_l == pytest.approx(math.exp(0.005) - 1, rel=1e-14)


def test_infeasible_reports_failing_conditions(es):
    a = analyze(es, 1.2, XI_PUBLISHED, n=3, delta_l=0.01)
    names = {c.name for c in a.printed.failing}
    assert "sigma_gt_sigma_min" in names
    assert not a.printed.feasible
    assert a.printed.delta_l_max is None and a.printed.decay_rate is None
    fail = next(c for c in a.printed.failing if c.name == "sigma_gt_sigma_min")
    assert fail.shortfall == pytest.approx(1.5917622 - 1.2, abs=1e-6)
    b = analyze(es, 1.64, XI_PUBLISHED, n=3, delta_l=0.05)  # above 0.0301
    assert [c.name for c in b.printed.failing] == ["delta_l_below_max"]
    assert b.printed.pi < 0


# ------------------------------------------------------------------ scenarios and JSON
def test_analyze_scenario_paper_logarithmic():
    sc = load_scenario("paper-logarithmic")
    a = analyze_scenario(sc, delta_l=0.01)
    d = json.loads(json.dumps(a.to_dict()))
    required = {"sigma", "sigma_min", "xi", "xi_source", "lambda_min_Q", "norm_P"}
    required |= {"norm_P_LT1", "norm_RT", "stability_margin", "feasible", "delta_l_max"}
    required |= {"pi", "decay_rate", "convergence_time"}
    assert required <= d.keys()
    assert required <= d["corrected"].keys()
    assert d["xi_source"] == "scenario (published)"
    assert d["corrected"]["xi_source"] == "computed exactly"
    assert d["xi_computed"][1] == pytest.approx(XI_CHUA, rel=1e-12)
    assert round(d["pi"], 4) == 0.5387


def test_analyze_scenario_uniform_has_radius():
    a = analyze_scenario(load_scenario("paper-uniform"))
    d = a.to_dict()
    assert d["uniform_radius"] > 0 and d["corrected"]["uniform_radius"] > d["uniform_radius"]


def test_analyze_scenario_rejects_other_gains():
    sc = load_scenario("paper-uniform").with_overrides({"protocol.alpha": 3.0})
    with pytest.raises(ConfigError, match=r"protocol\.alpha.*sigma\^2"):
        analyze_scenario(sc)


def test_model_without_lipschitz_constant():
    sc = load_scenario("paper-uniform")
    fake = SimpleNamespace(
        agents=SimpleNamespace(lipschitz=None, model="mine", dim=3),
        model=lambda: object(),
        protocol=sc.protocol,
    )
    with pytest.raises(ConfigError, match=r"agents\.lipschitz.*no Lipschitz"):
        scenario_xi(fake)
    assert model_lipschitz(object()) is None


def test_analyze_scenario_takes_only_scenario_like_arguments():
    # the one way in (scenario.as_scenario): a Scenario, a name or a path, nothing else
    with pytest.raises(ArgumentTypeError, match=r"scenario: expected a Scenario"):
        analyze_scenario(SimpleNamespace(agents=None))
    by_name = analyze_scenario("paper-uniform").printed
    assert by_name == analyze_scenario(load_scenario("paper-uniform")).printed


# ------------------------------------------------------------------ errors
@pytest.mark.parametrize("sigma", [0.0, -1.0, float("nan"), "x"])
def test_bad_sigma(es, sigma):
    with pytest.raises(ConfigError, match=r"sigma"):
        analyze(es, sigma, XI_PUBLISHED)


@pytest.mark.parametrize("delta_l", [0.0, 1.0, 1.5, -0.1])
def test_bad_delta_l(es, delta_l):
    with pytest.raises(ConfigError, match=r"delta_l: expected .*0 < delta_l < 1"):
        analyze(es, 1.64, XI_PUBLISHED, delta_l=delta_l)


@pytest.mark.parametrize(
    ("call", "match"),
    [
        (lambda es: analyze(es, "1.64", XI_PUBLISHED),
         r"^sigma: expected a number, got the string '1\.64'; write it without quotes"),
        (lambda es: analyze(es, True, XI_PUBLISHED), r"^sigma: expected a number, got the boolean"),
        (lambda es: analyze(es, 1.64, ("0", 4.3871e-3)), r"^xi: .*got the string '0'"),
        (lambda es: analyze(es, 1.64, "12"), r"^xi: expected a pair .*got the string '12'"),
        (lambda es: analyze(es, 1.64, XI_PUBLISHED, radius="0.1"), r"^radius: .*the string"),
        (lambda es: analyze_scenario("paper-logarithmic", delta_l="0.01"),
         r"^delta_l: expected a number, got the string '0\.01'; write it without quotes"),
        (lambda es: analyze_scenario("paper-logarithmic", delta_l=True), r"^delta_l: .*boolean"),
    ],
)  # fmt: skip
def test_strings_and_booleans_are_not_numbers(es, call, match):
    # float() took "0.01" and True, while with_overrides refuses both: the API now agrees
    with pytest.raises(ConfigError, match=match):
        call(es)


def test_bad_xi(es):
    with pytest.raises(ConfigError, match=r"xi: expected finite non-negative"):
        analyze(es, 1.64, (-1.0, 0.0))


def test_not_quasi_strongly_connected():
    g = Digraph.from_edges([(1, 2), (3, 2)])
    with pytest.raises(NotQuasiStronglyConnectedError):
        analyze(g, 2.0, (0.0, 0.0))


def test_too_large_refuses_quickly():
    N = THEORY_MAX + 2
    g = Digraph.from_edges([(k, k + 1) for k in range(N - 1)])
    with pytest.raises(TooLargeError, match=r"O\(N\^3\).*over the limit") as exc:
        analyze(g, 2.0, (0.0, 0.0))
    # the message says why: the time at the limit and the time the refused size would take
    assert "20 s on 2 cores at the limit" in str(exc.value) and "would take about" in str(exc.value)
    # the limit keeps the analysis under a minute here (3000 took > 5 min; 1500 takes ~20 s)
    assert THEORY_MAX <= 1500


# ------------------------------------------------------------------ review fixes
def test_lambda_min_Q_is_accurate_for_large_sigma():
    # The 2 x 2 block of h has det s^2 h (2 s^2 - 2 - h) and tends to 2 h as sigma -> inf
    # (closed form in the docstring of lambda_min_Q): at sigma = 1e4 the naive difference
    # (a + c)/2 - hypot(...) loses all digits (terms ~ 5e15), the det / lambda_max form none.
    h = np.array([0.3, 1.0, 3.0])
    for s in (1.64, 2.0, 10.0):
        ref = min(np.linalg.eigvalsh([[s**2, s**3 - s * x], [s**3 - s * x, s**4 - 2 * x]])[0]
                  for x in h)  # fmt: skip
        assert float(lambda_min_Q(h, s)) == pytest.approx(ref, rel=1e-12)
    s = 1e4
    a, b, c = s**2, s**3 - s * 0.3, s**4 - 0.6
    exact = s**2 * 0.3 * (2 * s**2 - 2 - 0.3)  # the determinant, exactly
    lam_max = 0.5 * (a + c) + math.hypot(0.5 * (a - c), b)
    assert float(lambda_min_Q(h, s)) == pytest.approx(exact / lam_max, rel=1e-14)
    assert float(lambda_min_Q(h, 1e6)) == pytest.approx(0.6, rel=1e-9)


def test_no_upper_end_without_lipschitz_term(es):
    # xi = 0: Q > 0 for every sigma > sigma_min (det > 0 iff s^2 > 1 + h/2), so the
    # certificate holds at gains far beyond the old search cap 20 sigma_lo = 31.8
    for s in (40.0, 1e3, 1e6):
        assert analyze(es, s, (0.0, 0.0)).corrected.hypotheses_hold


@pytest.mark.parametrize("weight", [1e308, 1e-300])
def test_failed_lyapunov_solve_is_an_error(weight):
    # w = 1e308: scipy returns H = 0 (residual 1); w = 1e-300: it perturbs the equation.
    g = Digraph.from_edges([(1, 2)], weights=[weight])
    with pytest.raises(ConfigError, match=r"graph\.weights: .*Lyapunov.*rescale them"):
        solve_edge_lyapunov(g)
    # a large but representable weight is fine: H = 1 / (2 w)
    ok = solve_edge_lyapunov(Digraph.from_edges([(1, 2)], weights=[1e150]))
    assert ok.lambda_max == pytest.approx(0.5e-150, rel=1e-14)
    assert ok.relative_residual < 1e-15


def test_printed_solution_is_minus_H(es):
    # the printed equation's unique solution, solved independently, is -H
    import scipy.linalg as sla

    Hp = sla.solve_continuous_lyapunov(es.L_hat_e.T, -np.eye(4))
    sol = solve_edge_lyapunov(es)
    np.testing.assert_allclose(Hp, -sol.H, rtol=1e-12, atol=1e-14)
    np.testing.assert_allclose(sol.eigenvectors @ np.diag(sol.eigenvalues) @ sol.eigenvectors.T,
                               sol.H, atol=1e-13)  # fmt: skip


def test_analyze_scenario_accepts_a_name_and_overrides(tmp_path):
    a = analyze_scenario("paper-uniform", sigma=2.0, delta=0.5)
    b = analyze_scenario(
        load_scenario("paper-uniform"), {"protocol.sigma": 2.0, "quantizer.delta": 0.5}
    )
    assert a.sigma == 2.0 and a.printed.delta_u == 0.5
    assert a.printed.uniform_radius == b.printed.uniform_radius
    from importlib import resources

    path = tmp_path / "u.toml"
    path.write_text(
        resources.files("edgeagree.scenarios").joinpath("paper-uniform.toml").read_text()
    )
    assert analyze_scenario(path).printed.uniform_radius == pytest.approx(
        analyze_scenario("paper-uniform").printed.uniform_radius, rel=1e-15
    )


@pytest.mark.parametrize(
    ("delta_l", "match"),
    [
        (0.0, r"got 0\.0; a relative bound must be positive"),
        (-0.1, r"got -0\.1; a relative bound must be positive"),
        (float("nan"), r"got nan; it is not a number"),
        (1.5, r"got 1\.5; a logarithmic quantizer with delta_l >= 1"),
    ],
)
def test_delta_l_message_matches_the_value(es, delta_l, match):
    with pytest.raises(ConfigError, match=match) as exc:
        analyze(es, 1.64, XI_PUBLISHED, delta_l=delta_l)
    if delta_l <= 0 or delta_l != delta_l:
        assert ">= 1" not in str(exc.value)


@pytest.mark.parametrize("delta", [1.5, 1500.0])
def test_coarse_logarithmic_step_names_quantizer_delta(delta):
    # delta_u = 1.5: exp(0.75) - 1 = 1.117 (corrected); 1500: 1 - exp(-1500) = 1.0 (printed)
    with pytest.raises(ConfigError, match=r"^quantizer\.delta: .*delta_u = 1\.?5") as exc:
        analyze_scenario("paper-logarithmic", delta=delta)
    assert "delta_l: expected" not in str(exc.value)


def _user_model_scenario(tmp_path, monkeypatch, lipschitz=None):
    (tmp_path / "review_agents.py").write_text(
        "import numpy as np\n\ndef pend(x, v, t, g=0.02, c=0.01):\n"
        "    return -g * np.sin(x) - c * v\n"
    )
    monkeypatch.syspath_prepend(str(tmp_path))
    sc = load_scenario("paper-logarithmic")
    over = {"agents.model": "review_agents:pend", "agents.params": {"g": 0.02, "c": 0.01},
            "agents.lipschitz": lipschitz}  # fmt: skip
    return sc.with_overrides(over)


def test_estimated_lipschitz_constants_certify_nothing(tmp_path, monkeypatch):
    # f = -g sin x - c v: the sampled estimate (~(0.02, 0.01), a lower bound) is no proof
    sc = _user_model_scenario(tmp_path, monkeypatch)
    a = analyze_scenario(sc)
    for cert in (a.printed, a.corrected):
        assert cert.xi_source == "estimated"
        assert cert.hypotheses_hold and not cert.feasible
        fail = [c for c in cert.failing if c.name == "xi_is_a_bound"]
        assert len(fail) == 1 and "agents.lipschitz" in fail[0].advice
    assert a.xi_computed_source == "estimated" and a.xi_computed[0] == pytest.approx(0.02, 1e-2)
    d = json.loads(json.dumps(a.to_dict(), allow_nan=False))
    assert d["feasible"] is False and d["xi_computed"] is not None
    # the proven constants (g, c), given: certified, the estimate still shown
    b = analyze_scenario(sc.with_overrides({"agents.lipschitz": [0.02, 0.01]}))
    assert b.printed.feasible and b.corrected.feasible
    assert b.corrected.xi == (0.02, 0.01) and b.xi_computed_source == "estimated"
    # given constants below the sampled lower bound cannot hold
    c = analyze_scenario(sc.with_overrides({"agents.lipschitz": [0.001, 0.01]}))
    assert [f.name for f in c.printed.failing] == ["xi_is_a_bound"]
    assert "below the model's sampled" in c.printed.failing[0].advice


def test_exact_and_given_constants_still_certify():
    a = analyze_scenario("paper-logarithmic", delta_l=0.01)
    assert a.printed.feasible and a.corrected.feasible  # published, and computed exactly
    assert all(c.holds for c in a.corrected.conditions if c.name == "xi_is_a_bound")


def test_importing_the_theory_does_not_import_matplotlib():
    # compute never imports plotting (STYLE.md, rule 11): checked in a fresh interpreter
    import subprocess
    import sys

    code = "import sys, edgeagree.theory; print('matplotlib' in sys.modules)"
    out = subprocess.run([sys.executable, "-c", code], capture_output=True, text=True, check=True)
    assert out.stdout.strip() == "False"
