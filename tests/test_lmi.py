"""Tests of edgeagree.theory.lmi: S-procedure LMI certificates, checked a posteriori.

References: the example of Sec. 4 of the paper (``paper-logarithmic``, ``sigma = 1.64``) with
the computed Lipschitz constant of Chua's circuit ``xi = (0, 0.0206765)`` (docs/errata.md E6),
for which the corrected closed form of Theorem 1 certifies ``delta_l < 0.020239`` and, at
``delta_l = 0.01``, the decay rate ``0.01697`` (docs/errata.md, summary table); the spectral
abscissa of ``L_T`` from ``numpy.linalg.eigvals`` and python-control's ``lyap`` as independent
oracles for the Lyapunov part; simulations of Eq. (dyn1) (``edgeagree.simulation``).
"""

from __future__ import annotations

import json
import math

import control
import numpy as np
import pytest

from edgeagree.edgespace import decompose
from edgeagree.errors import ConfigError, TooLargeError, UnknownChoiceError
from edgeagree.graph import Digraph
from edgeagree.models import resolve_model
from edgeagree.quantizers import make_quantizer
from edgeagree.scenario import load_scenario
from edgeagree.simulation import simulate_system
from edgeagree.theory import analyze, lmi, random_qsc_digraph, scenario_xi

#: one worker runs the module, so its module-scoped fixtures run once (``--dist loadgroup``)
pytestmark = pytest.mark.xdist_group("lmi")

SIGMA = 1.64  # Sec. 4 of the paper


@pytest.fixture(scope="module")
def paper():
    sc = load_scenario("paper-logarithmic")
    xi = scenario_xi(sc).corrected
    assert xi == pytest.approx((0.0, 0.0206765), abs=1e-7)  # computed, not the published one
    return sc, sc.edge_space(), xi


@pytest.fixture(scope="module")
def paper_delta(paper):
    _, es, xi = paper
    return lmi.max_delta_l(es, xi, sigma=SIGMA)


@pytest.fixture(scope="module")
def paper_rate(paper):
    _, es, xi = paper
    return lmi.max_rate(es, xi, 0.01, sigma=SIGMA)


def _tree_matrix(es, sigma):
    s = sigma
    m = es.n_tree
    return np.block([[np.zeros((m, m)), np.eye(m)], [-(s**2) * es.L_hat_e, -(s**3) * es.L_hat_e]])


# ------------------------------------------------------------ the paper's example
def test_paper_delta_l_max_far_above_the_closed_form(paper, paper_delta):
    _, es, xi = paper
    res = paper_delta
    assert res.certificate is not None and res.certificate.certified
    assert res.value >= 0.26
    assert res.value < 1.0
    corrected = analyze(es, SIGMA, xi, n=3, delta_l=0.01).corrected.delta_l_max
    assert corrected == pytest.approx(0.020239, abs=1e-6)  # docs/errata.md, E6
    assert res.value > 10 * corrected
    # only passing certificates are returned: the value is the best *passed* entry of the log
    passed = [e["value"] for e in res.log if e["passed"]]
    assert res.value == max(passed)
    assert res.certificate.delta_l == res.value
    assert res.certificate.rate == pytest.approx(1e-3)


def test_paper_rate_at_delta_l_001(paper, paper_rate):
    _, es, xi = paper
    res = paper_rate
    cert = res.certificate
    assert cert is not None and cert.certified
    assert res.value >= 0.34
    # no quadratic V certifies more than the spectral abscissa of L_T
    assert (
        res.value
        < -np.linalg.eigvals(_tree_matrix(es, SIGMA)).real.max()
        == pytest.approx(0.384081, abs=1e-6)
    )
    corrected = analyze(es, SIGMA, xi, n=3, delta_l=0.01).corrected.decay_rate
    assert corrected == pytest.approx(0.01697, abs=1e-5)  # docs/errata.md, summary table
    assert cert.P.shape == (8, 8)
    assert cert.tree_edges == (1, 2, 3, 4)
    assert cert.channel_edges == (1, 2, 3, 4, 5) * 2
    assert np.linalg.eigvalsh(cert.P)[0] > 0
    assert cert.gain == pytest.approx(math.sqrt(np.linalg.cond(cert.P)), rel=1e-9)
    t = cert.convergence_time(0.01, 13.48)
    assert t == pytest.approx(math.log(cert.gain * 13.48 / 0.01) / cert.rate, rel=1e-12)


def test_result_json_is_strict_and_complete(paper_rate):
    d = json.loads(paper_rate.to_json())
    assert d["rate"] == paper_rate.value
    c = d["certificate"]
    for key in ("P", "rate", "delta_l", "xi", "multipliers", "solver", "status", "check_margin"):
        assert key in c
    assert c["solver"] in lmi.SOLVERS and c["status"].startswith("optimal")
    assert c["p_family"] == "full"  # N = 5 <= FULL_P_MAX_NODES: the free P, as before
    assert c["check_margin"] > c["check_tol"] > 0
    assert len(c["multipliers"]["channel_lambda"]) == 10
    empty = lmi.LmiResult("delta_l_max", None, None, "why", ({"value": math.nan},))
    assert json.loads(empty.to_json()) == {
        "delta_l_max": None, "quantity": "delta_l_max", "certificate": None, "reason": "why",
        "log": [{"value": None}], "solve_time": 0.0,
    }  # fmt: skip


# ------------------------------------------------------------ the a-posteriori check
def _recheck(cert, P=None, rate=None, lam=None, tau=None):
    es = cert.space
    return lmi.check_certificate(
        es, cert.alpha, cert.beta, cert.xi, cert.P if P is None else P,
        two_r=2 * (cert.rate if rate is None else rate), delta_sq=cert.delta_l**2,
        tau=cert.tau if tau is None else tau, a=cert.a, b=cert.b,
        lam=cert.lam if lam is None else lam,
    )[0]  # fmt: skip


def test_check_rejects_a_perturbed_certificate(paper_rate):
    cert = paper_rate.certificate
    assert _recheck(cert).passed
    rng = np.random.default_rng(1)
    S = rng.normal(size=cert.P.shape)
    bad = _recheck(cert, P=cert.P + 0.05 * (S + S.T))
    assert not bad.passed and "lambda_max(D M D)" in bad.reason and bad.margin < 0
    assert not _recheck(cert, rate=1.2 * cert.rate).passed
    assert not _recheck(cert, lam=0.5 * cert.lam).passed
    assert not _recheck(cert, tau=np.zeros_like(cert.tau)).passed
    indefinite = _recheck(cert, P=cert.P - 2 * np.linalg.eigvalsh(cert.P)[0] * np.eye(8))
    assert not indefinite.passed and "positive definite" in indefinite.reason


def test_check_repairs_multiplier_constraint_only_upwards():
    es = decompose(Digraph.from_edges([(0, 1), (1, 2), (2, 0)]))
    sysm = lmi.lmi_system(es, (0.1, 0.2), sigma=1.5)
    cert = lmi.feasible_log(sysm, 0.05, 0.01)
    assert not isinstance(cert, str) and cert.certified
    # xi1^2 tau/a + xi2^2 tau/b <= 1 holds for the returned multipliers (SOC, both xi > 0)
    s = 0.01 * cert.tau / cert.a + 0.04 * cert.tau / cert.b
    assert (s <= 1 + 1e-12).all()
    _, (tau, a, b, _) = lmi.check_certificate(
        es, sysm.alpha, sysm.beta, sysm.xi, cert.P, two_r=0.02, delta_sq=0.05**2,
        tau=cert.tau, a=0.5 * cert.a, b=0.5 * cert.b, lam=cert.lam,
    )  # fmt: skip
    assert (0.01 * tau / a + 0.04 * tau / b <= 1 + 1e-12).all()  # raised back to valid
    assert (a >= 0.5 * cert.a).all() and (b >= 0.5 * cert.b).all()


# ------------------------------------------------------------ Lyapunov part, cross-checked
def test_lyapunov_part_equals_spectral_abscissa():
    g, tree = random_qsc_digraph(np.random.default_rng(3), 5, 2)
    es = decompose(g, tree_edges=tree)
    abscissa = float(np.linalg.eigvals(_tree_matrix(es, 1.3)).real.max())
    res = lmi.max_rate(es, (0.0, 0.0), 0.0, sigma=1.3, rtol=1e-4)
    assert res.certificate is not None and res.certificate.certified
    assert res.value <= -abscissa
    assert res.value == pytest.approx(-abscissa, rel=2e-3)
    # python-control: (L_T + r I)^T X + X (L_T + r I) = -I has X > 0 iff r < -abscissa
    A = _tree_matrix(es, 1.3)
    for r, ok in ((0.99 * -abscissa, True), (1.01 * -abscissa, False)):
        X = control.lyap((A + r * np.eye(A.shape[0])).T, np.eye(A.shape[0]))
        assert bool(np.linalg.eigvalsh(0.5 * (X + X.T))[0] > 0) is ok


def test_log_step_maps_delta_l_to_the_quantizer_step():
    for d in (0.01, 0.27, 0.5):
        q = make_quantizer("logarithmic", lmi.log_step(d))
        assert q.rel_bound == pytest.approx(d, rel=1e-12)


# ------------------------------------------------------------ against the closed form
def _random_cases(count, seed):
    rng = np.random.default_rng(seed)
    for _ in range(count):
        N = int(rng.integers(3, 7))
        g, tree = random_qsc_digraph(rng, N, int(rng.integers(0, 3)), weight_range=(0.3, 1.5))
        es = decompose(g, tree_edges=tree)
        xi = (float(rng.uniform(0, 0.02)), float(rng.uniform(0, 0.02)))
        yield es, xi


def test_lmi_certifies_at_least_the_corrected_closed_form():
    # The closed form's P with uniform multipliers is a feasible point of the LMI (Young's
    # inequality gives its norm bounds), so the LMI can only do better.
    compared = 0
    for es, xi in _random_cases(6, 11):
        sigma_min = analyze(es, 2.0, xi).corrected.sigma_min
        sigma = 1.3 * max(sigma_min, 1.0)
        cf = analyze(es, sigma, xi, delta_l=0.001).corrected
        if not cf.hypotheses_hold or cf.delta_l_max is None:
            continue
        d = 0.5 * cf.delta_l_max
        cf_rate = analyze(es, sigma, xi, delta_l=d).corrected.decay_rate
        res = lmi.max_rate(es, xi, d, sigma=sigma, rtol=1e-3)
        assert res.value is not None and res.value >= cf_rate * (1 - 1e-3)
        # the closed form's delta_l at the LMI's default rate 1e-3
        cf_d = (cf.stability_margin - 2 * 1e-3 * 2 * cf.lambda_max_P) / (
            2 * cf.norm_P_LT1 * cf.norm_RT
        )
        dres = lmi.max_delta_l(es, xi, sigma=sigma, rtol=1e-3)
        assert dres.value is not None and dres.value >= cf_d * (1 - 1e-3)
        compared += 1
    assert compared >= 3


# ------------------------------------------------------------ simulations
def _z_ratio(res, cert):
    t = np.asarray(res["time"])
    z = np.asarray(res["z_T_norm"])
    return np.max(z / cert.z_bound(t, z[0]))


def test_simulated_decay_is_no_slower_than_certified_random_graphs():
    rng = np.random.default_rng(5)
    model = resolve_model("double-integrator", {}, 2)
    for _ in range(3):
        N = int(rng.integers(3, 6))
        g, tree = random_qsc_digraph(rng, N, 1, weight_range=(0.3, 1.5))
        es = decompose(g, tree_edges=tree)
        dmax = lmi.max_delta_l(es, (0.0, 0.0), sigma=1.2, rtol=1e-2).value
        d = 0.9 * dmax
        cert = lmi.max_rate(es, (0.0, 0.0), d, sigma=1.2, rtol=1e-2).certificate
        assert cert is not None and cert.certified and cert.rate > 0
        q = make_quantizer("logarithmic", lmi.log_step(d))
        for _ in range(2):
            x0, v0 = rng.uniform(-3, 3, (N, 2)), rng.uniform(-3, 3, (N, 2))
            res = simulate_system(g, model, q, x0, v0, t_end=min(8 / cert.rate, 60.0), dt=0.005,
                                  sigma=1.2, edge_space=es, save_every=20)  # fmt: skip
            assert res.ok
            assert _z_ratio(res, cert) <= 1.0 + 1e-6


@pytest.mark.slow
def test_simulated_decay_chua_paper_example(paper):
    sc, es, xi = paper
    d = 0.25  # just inside the certified 0.272: a slow certified rate (about 0.03)
    cert = lmi.max_rate(es, xi, d, sigma=SIGMA, rtol=1e-2).certificate
    assert cert is not None and cert.certified and cert.rate > 0.01
    q = make_quantizer("logarithmic", lmi.log_step(d))
    rng = np.random.default_rng(7)
    for _ in range(2):
        x0, v0 = rng.uniform(-3, 3, (5, 3)), rng.uniform(-3, 3, (5, 3))
        res = simulate_system(sc.digraph(), sc.model(), q, x0, v0, t_end=40.0, dt=0.005,
                              sigma=SIGMA, edge_space=es, save_every=20)  # fmt: skip
        assert res.ok
        assert _z_ratio(res, cert) <= 1.0 + 1e-6


def test_uniform_bound_holds_along_trajectories():
    sc = load_scenario("paper-uniform")
    es = sc.edge_space()
    xi = scenario_xi(sc).corrected
    res = lmi.uniform_bound(es, xi, 1.0, n=3, sigma=SIGMA)
    cert = res.certificate
    assert cert is not None and cert.certified
    corrected = analyze(es, SIGMA, xi, n=3, quantizer="uniform", delta=1.0).corrected
    assert corrected.uniform_radius == pytest.approx(490.75, abs=0.01)  # docs/errata.md E3
    assert res.value < corrected.uniform_radius / 10
    rng = np.random.default_rng(2)
    q = make_quantizer("uniform", 1.0)
    for scale in (3.0, 30.0):
        x0, v0 = rng.uniform(-scale, scale, (5, 3)), rng.uniform(-scale, scale, (5, 3))
        sim = simulate_system(sc.digraph(), sc.model(), q, x0, v0, t_end=150.0, dt=0.01,
                              sigma=SIGMA, edge_space=es, save_every=10)  # fmt: skip
        z = np.asarray(sim["z_T_norm"])
        t = np.asarray(sim["time"])
        assert z[t > 100.0].max() <= res.value


# ------------------------------------------------------------ gain design
@pytest.mark.slow
def test_design_improves_on_the_paper_gain(paper, paper_delta):
    _, es, xi = paper
    res = lmi.design_lmi_gains(es, xi, sigmas=[1.0, SIGMA, 2.5], rtol=1e-2)
    assert res.certificate is not None and res.certificate.certified
    assert res.value >= paper_delta.value * (1 - 2e-2)
    assert len(res.log) == 3


@pytest.mark.slow
def test_design_on_an_alpha_beta_grid(paper):
    _, es, xi = paper
    res = lmi.design_lmi_gains(es, xi, sigmas=[SIGMA], betas=[2.0, SIGMA**3], rtol=1e-2)
    cert = res.certificate
    assert cert is not None and cert.certified
    assert cert.alpha == pytest.approx(SIGMA**2) and cert.beta in (2.0, pytest.approx(SIGMA**3))
    assert [e["beta"] for e in res.log] == [2.0, pytest.approx(SIGMA**3)]
    assert res.value == max(e["value"] for e in res.log if e["value"] is not None)


# ------------------------------------------------------------ validation
def test_bad_inputs_are_refused_with_the_field_named(paper):
    _, es, xi = paper
    with pytest.raises(ConfigError, match=r"delta_l: expected a relative quantization bound"):
        lmi.max_rate(es, xi, 1.5)
    with pytest.raises(ConfigError, match=r"xi: expected finite non-negative"):
        lmi.max_delta_l(es, (0.0, -1.0))
    with pytest.raises(ConfigError, match=r"beta: expected both alpha and beta"):
        lmi.max_delta_l(es, xi, alpha=2.0)
    with pytest.raises(ConfigError, match=r"delta_u: expected a finite positive"):
        lmi.uniform_bound(es, xi, 0.0)
    with pytest.raises(ConfigError, match=r"n: expected an agent dimension"):
        lmi.uniform_bound(es, xi, 1.0, n=0)
    with pytest.raises(UnknownChoiceError, match=r"valid objectives are delta_l, rate"):
        lmi.design_lmi_gains(es, xi, objective="speed")
    with pytest.raises(ConfigError, match=r"needs delta_l"):
        lmi.design_lmi_gains(es, xi, objective="rate")


def test_too_large_graph_is_refused():
    N = lmi.LMI_MAX_NODES + 1
    g = Digraph.from_edges([(k, k + 1) for k in range(N - 1)])
    with pytest.raises(TooLargeError, match=rf"N = {N} agents.*LMI_MAX_NODES = {N - 1}"):
        lmi.lmi_system(g, (0.0, 0.0))
    # a free P is refused above LMI_FULL_MAX_NODES; the structured family takes the graph
    N = lmi.LMI_FULL_MAX_NODES + 1
    g = Digraph.from_edges([(k, k + 1) for k in range(N - 1)])
    with pytest.raises(TooLargeError, match=rf"N = {N} agents.*LMI_FULL_MAX_NODES = {N - 1}"):
        lmi.lmi_system(g, (0.0, 0.0), p_family="full")
    assert lmi.lmi_system(g, (0.0, 0.0)).p_family == "structured"
    small = Digraph.from_edges([(k, k + 1) for k in range(lmi.FULL_P_MAX_NODES - 1)])
    assert lmi.lmi_system(small, (0.0, 0.0)).p_family == "full"


def test_unknown_p_family_is_refused_with_the_choices():
    g = Digraph.from_edges([(1, 2), (2, 3)])
    with pytest.raises(UnknownChoiceError, match=r"p_family: .*valid families are auto, full"):
        lmi.lmi_system(g, (0.0, 0.0), p_family="diagonal")


# ------------------------------------------------------------ the structured P (large graphs)
def test_structured_p_on_the_paper_example(paper):
    # The family holds Theorem 1's P = [[sigma H, H], [H, sigma H]], so the structured LMI
    # certifies at least the corrected closed form (0.020239 and 0.01697 /s, E6), and at most
    # what the free P does (0.27 and 0.35 /s, the tests above); measured 0.237 and 0.297.
    _, es, xi = paper
    d = lmi.max_delta_l(es, xi, sigma=SIGMA, p_family="structured", rtol=1e-2)
    r = lmi.max_rate(es, xi, 0.01, sigma=SIGMA, p_family="structured", rtol=1e-2)
    for res in (d, r):
        cert = res.certificate
        assert cert is not None and cert.certified and cert.solver == "barrier"
        assert cert.p_family.startswith("structured") and res.to_dict()["certificate"]
        # the independent check again, from the exported numbers alone
        chk, _ = lmi.check_certificate(
            es, cert.alpha, cert.beta, xi, cert.P, two_r=2 * cert.rate,
            delta_sq=cert.delta_l**2, tau=cert.tau, a=cert.a, b=cert.b, lam=cert.lam,
        )  # fmt: skip
        assert chk.passed
    assert 0.20 <= d.value <= 0.272 * (1 + 1e-3)
    assert 0.25 <= r.value <= 0.352


@pytest.mark.slow
def test_large_graph_structured_certifies_at_least_the_closed_form():
    # N = 30 (the auto path: the structured P). The corrected closed form needs a small xi on
    # graphs this size (its margin condition lambda_min(Q) > 2 xi ||P|| fails at xi_2 = 0.01
    # for every seed tried); at xi_2 = 0.001 and sigma = 1.3 sigma_min it holds, with
    # delta_l_max = 3.5e-5. The LMI's certificate passes the numpy check and certifies more
    # (the family holds the closed form's P; its fixed multiplier ratios per head node do not
    # hold the closed form's uniform multipliers, so this is measured, not implied).
    rng = np.random.default_rng(0)
    g, tree = random_qsc_digraph(rng, 30, 15, weight_range=(0.3, 1.5))
    es, xi = decompose(g, tree_edges=tree), (0.0, 0.001)
    sigma = 1.3 * max(analyze(es, 2.0, xi).corrected.sigma_min, 1.0)
    cf = analyze(es, sigma, xi, delta_l=0.001).corrected
    assert cf.hypotheses_hold and cf.delta_l_max == pytest.approx(3.516e-5, rel=1e-3)
    d = 0.5 * cf.delta_l_max
    cf_rate = analyze(es, sigma, xi, delta_l=d).corrected.decay_rate
    res = lmi.max_rate(es, xi, d, sigma=sigma, rtol=1e-2)
    cert = res.certificate
    assert cert is not None and cert.certified and cert.p_family.startswith("structured")
    assert res.value >= cf_rate
    dres = lmi.max_delta_l(es, xi, sigma=sigma, rtol=1e-2)
    assert dres.certificate is not None and dres.certificate.certified
    assert dres.value >= cf.delta_l_max


@pytest.mark.slow
def test_scenario_summary_side_by_side():
    d = lmi.scenario_summary("paper-logarithmic")
    json.dumps(d, allow_nan=False)
    # docs/errata.md, summary table (printed with the published xi, corrected with the computed)
    assert d["printed"]["delta_l_max"] == pytest.approx(0.030065, abs=1e-6)
    assert d["corrected"]["delta_l_max"] == pytest.approx(0.020239, abs=1e-6)
    assert d["printed"]["uniform_bound"] == pytest.approx(91.09, abs=0.01)
    assert d["corrected"]["uniform_bound"] == pytest.approx(490.75, abs=0.01)
    assert d["corrected"]["convergence_time"] == pytest.approx(500.5, abs=0.1)
    lmi_ = d["lmi"]
    assert lmi_["delta_l_max"] > 10 * d["corrected"]["delta_l_max"]
    assert lmi_["rate"] > 20 * d["corrected"]["rate"]
    assert lmi_["uniform_bound"] < d["printed"]["uniform_bound"] / 5
    assert lmi_["convergence_time"] < d["corrected"]["convergence_time"] / 10


def test_analyze_method_lmi_prints_the_checked_certificate_as_strict_json(capsys) -> None:
    """``edgeagree analyze --method lmi --json``: the issue's keys, 1-based tree edges, P."""
    from edgeagree.cli import main

    code = main(["analyze", "paper-logarithmic", "--method", "lmi", "--delta-l", "0.01", "--json"])
    out = capsys.readouterr().out
    assert code == 0
    d = json.loads(out)  # strict JSON: json.loads refuses NaN only if asked; check the text
    assert "NaN" not in out and "Infinity" not in out
    assert d["method"] == "lmi" and d["certified"] is True
    assert d["delta_l_max"] >= 0.26 and d["rate"] >= 0.34
    c = d["certificate"]
    assert np.shape(c["P"]) == (8, 8) and c["tree_edges"] == d["tree_edges"] == [1, 2, 3, 4]
    for key in ("rate", "delta_l", "xi", "multipliers", "solver", "check_margin"):
        assert key in c
    assert c["check_margin"] > c["check_tol"] >= 0


def test_analyze_method_lmi_gives_the_uniform_ultimate_bound(capsys) -> None:
    from edgeagree.cli import main

    assert main(["analyze", "paper-uniform", "--method", "lmi", "--json"]) == 0
    d = json.loads(capsys.readouterr().out)
    # far below the paper's radius, 91 printed and 491 corrected (errata E3) at delta_u = 1
    assert 0 < d["uniform_bound"] < 91 / 5
    assert d["certificate"]["delta_u"] == pytest.approx(1.0)
