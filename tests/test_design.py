"""Tests of edgeagree.design: choosing sigma for Theorem 1.

Every designed gain is cross-checked against :func:`edgeagree.theory.analyze` (built from the
dense matrices' closed forms) and against a brute-force scan on a fine grid.
"""

from __future__ import annotations

import numpy as np
import pytest

from edgeagree.design import design_gain, design_scenario
from edgeagree.edgespace import decompose
from edgeagree.errors import ConfigError, UnknownChoiceError
from edgeagree.graph import Digraph
from edgeagree.scenario import load_scenario
from edgeagree.theory import analyze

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
    assert set(out["corrected"]) == {"smallest_sigma", "max_pi"}
    assert out["corrected"]["max_pi"].feasible
    u = design_scenario(load_scenario("paper-uniform"))
    assert "min_radius" in u["printed"]


def test_errors(es):
    with pytest.raises(UnknownChoiceError, match=r"objective: expected one of"):
        design_gain(es, XI_PUB, objective="fastest")
    with pytest.raises(ConfigError, match=r"delta_l"):
        design_gain(es, XI_PUB, objective="max_pi")
    with pytest.raises(ConfigError, match=r"delta_u"):
        design_gain(es, XI_PUB, objective="min_radius")
