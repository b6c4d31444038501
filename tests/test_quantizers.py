"""Tests of edgeagree.quantizers: the maps of Eq. (qus) and Sec. 4.2 and their exact bounds."""

from __future__ import annotations

import math

import numpy as np
import pytest

from edgeagree.errors import ConfigError, UnknownChoiceError
from edgeagree.kernels import quantize
from edgeagree.quantizers import GRID_LIMIT, QUANTIZERS, make_quantizer

FMAX = float(np.finfo(float).max)
SUB = 5e-324  # smallest subnormal


def test_uniform_is_the_mid_rise_map_of_eq_qus():
    # q_u(x) = delta (floor(x/delta) + 1/2), worked by hand for delta = 0.5
    q = make_quantizer("uniform", 0.5)
    a = np.array([0.0, 0.1, 0.49, 0.5, -0.1, -0.5, -0.51, 1.26])
    assert q(a).tolist() == [0.25, 0.25, 0.25, 0.75, -0.25, -0.25, -0.75, 1.25]
    assert q.abs_bound == 0.25 and q.rel_bound == math.inf


def test_uniform_is_not_odd():
    q = make_quantizer("uniform", 1.0)
    assert q(0.3) == 0.5 and q(-0.3) == -0.5  # odd here ...
    assert q(1.0) == 1.5 and q(-1.0) == -0.5  # ... but not at a cell boundary


def test_midtread_rounds_half_away_from_zero_and_is_odd():
    q = make_quantizer("midtread", 1.0)
    a = np.array([0.0, 0.49, 0.5, 1.5, 2.5, -0.5, -2.5, -0.2])
    assert q(a).tolist() == [0.0, 0.0, 1.0, 2.0, 3.0, -1.0, -3.0, -0.0]
    assert (q.abs_bound, q.rel_bound) == (0.5, 1.0)


@pytest.mark.parametrize("delta", [0.01, 0.1, 0.5, 2.0])
def test_logarithmic_exact_rel_bound_is_expm1_half_delta(delta):
    # ln|a| = k delta (cell's lower edge) gives q_l(a)/a = exp(delta/2): the supremum.
    q = make_quantizer("logarithmic", delta)
    assert q.rel_bound == pytest.approx(math.exp(delta / 2) - 1, rel=1e-15)
    a = np.exp(np.linspace(-5, 5, 200_001))
    err = np.max(np.abs(q(a) - a) / a)
    assert err <= q.rel_bound * (1 + 1e-9)
    assert err >= q.rel_bound * (1 - 1e-3)  # attained up to the sampling


def test_paper_delta_l_relation_of_sec_4_2():
    # delta_l = 1 - exp(-delta_u); the paper prints 0.01 for delta_u = 0.01 (Sec. 4.2)
    q = make_quantizer("logarithmic", 0.01)
    assert q.paper_delta_l == pytest.approx(1 - math.exp(-0.01), rel=1e-15)
    assert round(q.paper_delta_l, 2) == 0.01
    assert q.rel_bound == pytest.approx(0.00501252086, rel=1e-9)


def test_paper_delta_l_bounds_the_true_one_only_below_2_ln_golden_ratio():
    crossing = 2 * math.log((1 + math.sqrt(5)) / 2)  # 0.9624...
    below, above = make_quantizer("logarithmic", 0.95), make_quantizer("logarithmic", 0.98)
    assert below.rel_bound < below.paper_delta_l
    assert above.rel_bound > above.paper_delta_l
    at = make_quantizer("logarithmic", crossing)
    assert at.rel_bound == pytest.approx(at.paper_delta_l, rel=1e-12)


def test_logarithmic_is_odd_and_maps_zero_to_zero():
    q = make_quantizer("logarithmic", 0.1)
    a = np.array([1e-3, 0.7, 3.0, 1e5])
    assert np.array_equal(q(-a), -q(a))
    assert q(0.0) == 0.0


@pytest.mark.parametrize("kind", sorted(QUANTIZERS))
def test_nan_and_inf_propagate(kind):
    q = make_quantizer(kind, 0.5)
    out = q([np.nan, np.inf, -np.inf])
    assert np.isnan(out[0]) and out[1] == np.inf and out[2] == -np.inf


@pytest.mark.parametrize("kind", ["uniform", "midtread"])
def test_uniform_grids_beyond_float_resolution_return_the_input(kind):
    q = make_quantizer(kind, 1e-3)
    big = np.array([GRID_LIMIT * 1e-3 * 1.5, -FMAX, FMAX])
    assert np.array_equal(q(big), big)


def test_uniform_result_near_float_max_is_clipped_towards_the_input():
    q = make_quantizer("uniform", 1.5e308)
    a = 1.7e308  # q would be 1.5 * 1.5e308 = inf without the clip
    assert q(a) == FMAX and abs(q(a) - a) <= q.abs_bound


def test_logarithmic_near_float_max_and_subnormals():
    q = make_quantizer("logarithmic", 0.4)
    # ln(FMAX) = 709.78 lies in [709.6, 710.0): exp(709.8) overflows and is clipped
    assert q(FMAX) == FMAX
    assert abs(q(FMAX) - FMAX) <= q.rel_bound * FMAX
    s = q(SUB)
    assert s >= 0.0 and abs(s - SUB) <= q.rel_bound * SUB + 2.0**-1075


@pytest.mark.parametrize("kind", sorted(QUANTIZERS))
def test_compiled_scalar_quantizer_equals_numpy_bitwise(kind):
    rng = np.random.default_rng(1)
    a = np.concatenate([rng.normal(0, 3, 2000), [0.0, -0.0, SUB, -SUB, FMAX, -FMAX, 1.0, -1.0]])
    q = make_quantizer(kind, 0.37)
    compiled = np.array([quantize(q.code, q.delta, x) for x in a])
    assert np.array_equal(compiled, q(a))


def test_error_bound_is_pointwise_min_of_abs_and_rel():
    q = make_quantizer("midtread", 1.0)
    assert q.error_bound([0.0, 0.2, 3.0]).tolist() == [0.0, 0.2, 0.5]


def test_unknown_kind_lists_the_valid_ones():
    with pytest.raises(UnknownChoiceError, match=r"'cubic'.*logarithmic, midtread, none, uniform"):
        make_quantizer("cubic", 1.0)


@pytest.mark.parametrize("delta", [0.0, -1.0, math.nan, math.inf, "x", 1e-320])
def test_bad_delta_names_the_field(delta):
    with pytest.raises(ConfigError, match=r"quantizer\.delta") as info:
        make_quantizer("uniform", delta)
    assert info.value.field == "quantizer.delta"


@pytest.mark.parametrize("delta", ["0.1", True])
def test_delta_refuses_strings_and_booleans(delta):
    # float() parsed "0.1" and took True as a step of 1.0
    with pytest.raises(ConfigError, match=r"^quantizer\.delta: expected a number, got the "):
        make_quantizer("uniform", delta)


def test_none_ignores_delta():
    q = make_quantizer("none", 0.0)
    assert q(0.3) == 0.3 and q.abs_bound == 0.0
