"""Tests of edgeagree.theory.design: choosing sigma for Theorem 1.

Every designed gain is cross-checked against :func:`edgeagree.theory.analyze` (built from the
dense matrices' closed forms) and against a brute-force scan on a fine grid.
"""

from __future__ import annotations

import numpy as np
import pytest

from edgeagree.edgespace import decompose
from edgeagree.errors import ConfigError, UnknownChoiceError
from edgeagree.graph import Digraph
from edgeagree.scenario import load_scenario
from edgeagree.theory import analyze, design_gain, design_scenario

XI_PUB = (0.0, 4.3871e-3)  # Sec. 4 of the paper
XI_CHUA = (0.0, 0.02067652450291105)  # exact (docs/errata.md, E6)


@pytest.fixture(scope="module")
def es():
    g = Digraph.from_edges(
        [(1, 2), (2, 3), (3, 4), (3, 5), (5, 1)], weights=[0.12, 0.24, 0.44, 0.43, 0.09]
    )
    return decompose(g, tree_edges=[0, 1, 2, 3])


@pytest.mark.parametrize("variant", ["printed", "corrected"])
def test_smallest_sigma_is_the_boundary(es, variant):
    d = design_gain(es, XI_CHUA, variant=variant)
    assert d.feasible and d.sigma is not None
    # just above: admissible; just below: not
    above = getattr(analyze(es, d.sigma * (1 + 1e-7), XI_CHUA), variant)
    below = getattr(analyze(es, d.sigma * (1 - 1e-7), XI_CHUA), variant)
    assert above.hypotheses_hold and not below.hypotheses_hold
    assert d.sigma > d.sigma_min == pytest.approx(1.5917622, abs=1e-7)
    # 1.64, the paper's choice, lies in the admissible interval
    lo, hi = d.admissible_interval
    assert lo < 1.64 < hi


def test_upper_end_of_interval(es):
    d = design_gain(es, XI_PUB, variant="printed")
    hi = d.admissible_interval[1]
    assert analyze(es, hi * (1 - 1e-7), XI_PUB).printed.hypotheses_hold
    assert not analyze(es, hi * (1 + 1e-7), XI_PUB).printed.hypotheses_hold


def test_max_pi_beats_a_fine_scan(es):
    d = design_gain(es, XI_CHUA, n=3, objective="max_pi", delta_l=0.01)
    assert d.feasible
    a = analyze(es, d.sigma, XI_CHUA, n=3, delta_l=0.01).corrected
    assert a.pi == pytest.approx(d.value, rel=1e-12)
    scan = [
        analyze(es, s, XI_CHUA, n=3, delta_l=0.01).corrected.pi for s in np.linspace(1.6, 3, 300)
    ]
    assert d.value >= max(scan) - 1e-12
    # higher than at the paper's sigma = 1.64 (pi = 0.2749, docs/errata.md)
    assert d.value > 0.2749


def test_min_radius_beats_a_fine_scan(es):
    d = design_gain(es, XI_CHUA, n=3, objective="min_radius", delta_u=1.0, variant="printed")
    assert d.feasible
    r = analyze(es, d.sigma, XI_CHUA, n=3, quantizer="uniform", delta=1.0).printed.uniform_radius
    assert r == pytest.approx(d.value, rel=1e-12)
    grid = np.linspace(1.6, 3.0, 300)
    scan = [
        analyze(es, s, XI_CHUA, n=3, quantizer="uniform", delta=1.0).printed.uniform_radius
        for s in grid
    ]
    assert d.value <= min(x for x in scan if x is not None) + 1e-9


def test_infeasible_xi_says_what_to_change(es):
    d = design_gain(es, (0.0, 0.2))
    assert not d.feasible and d.sigma is None
    assert d.failing == "margin_positive" and d.shortfall > 0
    assert 0 < d.max_xi < 0.2
    assert "must fall below" in d.advice
    # max_xi is the threshold: just below it some sigma works, just above none does
    assert design_gain(es, (0.0, d.max_xi * 0.999)).feasible
    assert not design_gain(es, (0.0, d.max_xi * 1.001)).feasible


def test_too_coarse_delta_l(es):
    d = design_gain(es, XI_CHUA, objective="max_pi", delta_l=0.05)
    assert not d.feasible
    assert d.failing == "delta_l_below_max"
    assert d.max_delta_l == pytest.approx(0.02024, abs=1e-5)
    assert design_gain(es, XI_CHUA, objective="max_pi", delta_l=d.max_delta_l * 0.99).feasible


def test_design_scenario_shapes():
    out = design_scenario(load_scenario("paper-logarithmic"))
    assert set(out) == {"printed", "corrected"}
    assert set(out["corrected"]) == {"smallest_sigma", "max_pi", "max_rate"}
    assert out["corrected"]["max_pi"].feasible
    u = design_scenario(load_scenario("paper-uniform"))
    assert "min_radius" in u["printed"]


def test_errors(es):
    with pytest.raises(UnknownChoiceError, match=r"objective: expected one of"):
        design_gain(es, XI_PUB, objective="fastest")
    with pytest.raises(ConfigError, match=r"delta_l"):
        design_gain(es, XI_PUB, objective="max_pi")
    with pytest.raises(ConfigError, match=r"delta_l"):
        design_gain(es, XI_PUB, objective="max_rate")
    with pytest.raises(ConfigError, match=r"delta_u"):
        design_gain(es, XI_PUB, objective="min_radius")


# ------------------------------------------------------------------ review fixes
def _random_graph(num_nodes: int, seed: int):
    from edgeagree.theory import random_qsc_digraph

    g, _ = random_qsc_digraph(np.random.default_rng(seed), num_nodes, extra_edges=num_nodes)
    return decompose(g)


@pytest.mark.parametrize("graph", ["paper", "random20"])
def test_no_upper_end_when_xi_is_zero(es, graph):
    # xi = 0 (double integrator): det of each 2 x 2 block of Q is s^2 h (2 s^2 - 2 - h) > 0
    # for every s > sigma_min, so there is no upper end (it used to be the search cap 20 lo)
    space = es if graph == "paper" else _random_graph(20, 3)
    d = design_gain(space, (0.0, 0.0))
    lo, hi = d.admissible_interval
    assert hi == float("inf") and "no upper end" in d.advice
    assert d.to_dict()["admissible_interval"] == [lo, None]
    for s in (40.0, 1e3, 1e5):
        assert analyze(space, s, (0.0, 0.0)).corrected.hypotheses_hold


def test_upper_end_beyond_the_old_cap(es):
    # a tiny xi puts the end of the margin near 2 h_min / (xi lambda_max(H)) >> 1e4 (the old cap)
    xi = (0.0, 1e-7)
    d = design_gain(es, xi)
    hi = d.admissible_interval[1]
    assert 1e4 < hi < float("inf")
    assert analyze(es, hi * (1 - 1e-7), xi).corrected.hypotheses_hold
    assert not analyze(es, hi * (1 + 1e-7), xi).corrected.hypotheses_hold


@pytest.mark.parametrize("variant", ["printed", "corrected"])
def test_max_rate_beats_a_fine_scan(es, variant):
    # the certified decay rate of Eq. (esm): pi / lmax(P) printed, pi / (2 lmax(P)) corrected
    xi, dl = (XI_PUB, 1 - np.exp(-0.01)) if variant == "printed" else (XI_CHUA, np.expm1(0.005))
    d = design_gain(es, xi, n=3, objective="max_rate", delta_l=dl, variant=variant)
    cert = getattr(analyze(es, d.sigma, xi, n=3, delta_l=dl), variant)
    assert d.feasible and cert.decay_rate == pytest.approx(d.value, rel=1e-12)
    scan = [getattr(analyze(es, s, xi, n=3, delta_l=dl), variant).decay_rate
            for s in np.linspace(1.6, 3.0, 300)]  # fmt: skip
    assert d.value >= max(r for r in scan if r is not None) - 1e-12
    # the fastest decay is not where pi is largest (paper-logarithmic: printed 1.711 vs 1.797,
    # corrected 1.850 vs 1.965)
    p = design_gain(es, xi, n=3, objective="max_pi", delta_l=dl, variant=variant)
    expected = {"printed": (1.711, 1.797), "corrected": (1.850, 1.965)}[variant]
    assert (round(d.sigma, 3), round(p.sigma, 3)) == expected
    assert getattr(analyze(es, p.sigma, xi, n=3, delta_l=dl), variant).decay_rate < d.value


def test_objectives_say_what_they_maximise():
    from edgeagree.theory import OBJECTIVES

    assert "largest pi" in OBJECTIVES["max_pi"] and "fastest" not in OBJECTIVES["max_pi"]
    assert "fastest certified decay" in OBJECTIVES["max_rate"]


def test_design_scenario_with_estimated_xi_is_not_certified(tmp_path, monkeypatch):
    (tmp_path / "review_agents2.py").write_text(
        "import numpy as np\n\ndef pend(x, v, t):\n    return -0.02 * np.sin(x) - 0.01 * v\n"
    )
    monkeypatch.syspath_prepend(str(tmp_path))
    sc = load_scenario("paper-logarithmic").with_overrides(
        {"agents.model": "review_agents2:pend", "agents.params": {}, "agents.lipschitz": None}
    )
    out = design_scenario(sc)
    for designs in out.values():
        for d in designs.values():
            assert not d.feasible and d.failing == "xi_is_a_bound"
            assert "agents.lipschitz" in d.advice and d.sigma is not None
