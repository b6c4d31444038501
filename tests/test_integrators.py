"""Tests of edgeagree.integrators: tableau invariants and convergence order against expm."""

from __future__ import annotations

import numpy as np
import pytest
from scipy.linalg import expm

from edgeagree.errors import ConfigError, UnknownChoiceError
from edgeagree.integrators import METHODS, ButcherTableau, get_method, rk_step

M = np.array([[0.0, 1.0], [-4.0, -0.4]])  # a damped oscillator, smooth and linear


@pytest.mark.parametrize("name", sorted(METHODS))
def test_registered_tableaux_satisfy_their_invariants(name):
    t = METHODS[name]
    assert np.allclose(t.a.sum(axis=1), t.c) and t.b.sum() == pytest.approx(1.0, abs=1e-15)
    assert not np.any(np.triu(t.a))
    assert not t.a.flags.writeable


def _error(tab, h, t_end=2.0):
    y = np.array([1.0, 0.0])
    for k in range(round(t_end / h)):
        y = rk_step(lambda t, z: M @ z, k * h, y, h, tab)
    return np.linalg.norm(y - expm(M * t_end) @ [1.0, 0.0])


@pytest.mark.parametrize(("name", "order"), [("euler", 1), ("heun", 2), ("rk4", 4)])
def test_observed_order_against_expm(name, order):
    e1, e2 = _error(METHODS[name], 0.02), _error(METHODS[name], 0.01)
    assert np.log2(e1 / e2) == pytest.approx(order, abs=0.15)


@pytest.mark.parametrize(
    ("a", "b", "c", "match"),
    [
        ([[0.0, 1.0], [0.0, 0.0]], [0.5, 0.5], [1.0, 0.0], "strictly lower-triangular"),
        ([[0.0, 0.0], [1.0, 0.0]], [0.5, 0.5], [0.0, 0.5], "row sums"),
        ([[0.0, 0.0], [1.0, 0.0]], [0.5, 0.6], [0.0, 1.0], "sum to 1"),
        ([[0.0]], [0.5, 0.5], [0.0], r"expected a \(s, s\)"),
    ],
)
def test_bad_tableau_is_refused(a, b, c, match):
    with pytest.raises(ConfigError, match=match):
        ButcherTableau("bad", np.array(a), np.array(b), np.array(c), 1)


def test_unknown_method_lists_the_valid_ones():
    with pytest.raises(UnknownChoiceError, match="euler, heun, rk4"):
        get_method("dopri5")
    assert get_method(METHODS["heun"]) is METHODS["heun"]
