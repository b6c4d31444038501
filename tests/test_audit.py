"""Tests of edgeagree.theory.audit: the step-by-step numerical audit of the proof of Theorem 1.

The expected verdicts are derived in docs/errata.md; the numbers checked here are those of
closed-form counterexamples (``sqrt(2)`` for Eq. (normf), ``e^5`` for Eq. (esm) at ``t = 20``,
``0.0206765 / 0.0043871`` for the Chua constant of Sec. 4).
"""

from __future__ import annotations

import json
import math

import numpy as np
import pytest

from edgeagree.edgespace import decompose
from edgeagree.graph import Digraph, is_quasi_strongly_connected
from edgeagree.scenario import load_scenario
from edgeagree.theory import STEPS, AuditCase, audit_proof, random_qsc_digraph

FAILING = {
    "edgelyap_sign",
    "normf",
    "delta_l_relation",
    "uccond_ball",
    "esm_estimate",
    "chua_lipschitz",
}


@pytest.fixture(scope="module")
def findings():
    sc = load_scenario("paper-uniform")
    fs = audit_proof(sc, np.random.default_rng(7), samples=60, random_graphs=4)
    return {f.step: f for f in fs}


def test_every_step_is_reported_in_order(findings):
    assert tuple(findings) == STEPS


def test_verdicts(findings):
    failing = {k for k, f in findings.items() if not f.holds}
    assert failing == FAILING
    for k in FAILING:
        assert findings[k].counterexample is not None
        assert findings[k].correction


def test_identities_hold_to_rounding(findings):
    for k in ("q_closed_form", "schur_identity", "stsubsys"):
        assert findings[k].worst_ratio < 1e-12, k
    assert "printed -I sign" in findings["q_closed_form"].measure


def test_normf_counterexample_is_sqrt2(findings):
    # f(x, v) = x + v (xi1 = xi2 = 1) and x_T = v_T: |F_T| = 2|x_T| = sqrt(2) |z_T|
    f = findings["normf"]
    assert f.worst_ratio == pytest.approx(math.sqrt(2), rel=1e-12)
    assert f.counterexample["x_T_equals_v_T"] is True
    assert f.measure.endswith("worst ratio 1")  # the corrected bound is tight, never exceeded


def test_quantization_bounds_hold(findings):
    # mid-rise errors are <= delta/2: the ratio to sqrt(2nL) delta_u stays <= 1/2
    assert 0.2 < findings["normque"].worst_ratio <= 0.5
    assert findings["normqle"].worst_ratio <= 1.0
    for k in ("vdot_uniform", "vdot_logarithmic"):
        assert 0.0 < findings[k].worst_ratio <= 1.0


def test_delta_l_relation_threshold():
    # exp(d/2) - 1 <= 1 - exp(-d)  iff  d <= 2 ln(golden ratio)
    d_star = 2 * math.log((1 + math.sqrt(5)) / 2)
    assert d_star == pytest.approx(0.9624236501, abs=1e-9)
    for d in (0.5, d_star * 0.999):
        assert math.expm1(d / 2) <= -math.expm1(-d)
    for d in (d_star * 1.001, 1.5):
        assert math.expm1(d / 2) > -math.expm1(-d)


def test_delta_l_relation_counterexample(findings):
    ce = findings["delta_l_relation"].counterexample
    assert ce["delta_u"] > 0.962
    assert ce["relative_error"] == pytest.approx(math.expm1(ce["delta_u"] / 2), rel=1e-9)


def test_esm_counterexample(findings):
    # z' = -(pi/(2 lam)) z, P = lam I: |z(20)| / (e^{-pi 20/lam}) = e^{pi 20/(2 lam)} = e^5
    assert findings["esm_estimate"].worst_ratio == pytest.approx(math.exp(5.0), rel=1e-12)


def test_uccond_counterexample_leaves_ball_but_not_sqrt_kappa_ball(findings):
    ce = findings["uccond_ball"].counterexample
    assert 1.0 < ce["limsup_norm_z"] < ce["sqrt_kappa_r0"]


def test_uccond_counterexample_meets_hypothesis():
    # V = z^T P z, P = diag(1, 4); V' = -2 g (|z|^2 - 1) V < 0 outside the unit ball
    P = np.diag([1.0, 4.0])
    A = np.array([[0.0, 1.0], [-0.25, 0.0]])
    rng = np.random.default_rng(0)
    z = rng.standard_normal((500, 2)) * 3
    z = z[np.linalg.norm(z, axis=1) > 1.0]
    zdot = z @ A.T - 0.05 * ((z * z).sum(1) - 1.0)[:, None] * z
    Vdot = 2 * np.einsum("ki,ij,kj->k", z, P, zdot)
    assert (Vdot < 0).all()


def test_chua_constant(findings):
    assert findings["chua_lipschitz"].worst_ratio == pytest.approx(
        0.02067652450291105 / 4.3871e-3, rel=1e-9
    )


def test_json_ready(findings):
    text = json.dumps([f.to_dict() for f in findings.values()])
    assert "normf" in text


def test_random_qsc_digraph_is_qsc_with_tree():
    rng = np.random.default_rng(3)
    for _ in range(20):
        N = int(rng.integers(2, 12))
        g, tree = random_qsc_digraph(rng, N, int(rng.integers(0, 10)))
        assert is_quasi_strongly_connected(g)
        es = decompose(g, tree_edges=tree)  # raises if the first N-1 edges are no tree
        assert es.n_tree == N - 1
        assert ((g.weights >= 0.05) & (g.weights <= 2.0)).all()


def test_accepts_parts_tuple_and_case():
    g = Digraph.from_edges([(1, 2), (2, 3), (3, 1)], weights=[1.0, 0.5, 0.7])
    fs1 = audit_proof((g, 3.0, (0.01, 0.02), 2), np.random.default_rng(0), samples=5)
    es = decompose(g)
    fs2 = audit_proof(AuditCase(es, 3.0, (0.01, 0.02), 2), np.random.default_rng(0), samples=5)
    assert [f.holds for f in fs1] == [f.holds for f in fs2]
    assert {f.step for f in fs1 if not f.holds} == FAILING


def test_a_scenario_name_is_the_same_case_as_the_scenario():
    # one way in (scenario.as_scenario): a built-in name, a path or a Scenario
    import numpy as np

    by_name = audit_proof("paper-uniform", np.random.default_rng(1), samples=3)
    by_object = audit_proof(load_scenario("paper-uniform"), np.random.default_rng(1), samples=3)
    assert [(f.step, f.holds, f.worst_ratio) for f in by_name] == [
        (f.step, f.holds, f.worst_ratio) for f in by_object
    ]
    with pytest.raises(TypeError, match="target: expected a Scenario"):
        audit_proof(3.5)
