"""Property tests: every quantizer's bound over the whole float range, with explicit ulp slack.

Slack (see the module docstring of edgeagree.quantizers):

* uniform / mid-tread: ``|q(a) - a| <= delta/2 + 4 ulp(|a| + delta)`` (a/delta and the
  product are rounded; a value within an ulp of a cell boundary may land in the next cell).
* logarithmic: ``|q(a) - a| <= (rel_bound + 4 ulp(|ln|a|| + delta) + 4 eps) |a| + 2**-1075``
  (ln |a| is known to an absolute ulp; subnormal results are rounded to the subnormal grid).
"""

from __future__ import annotations

import math

import numpy as np
from hypothesis import given, settings
from hypothesis import strategies as st

from edgeagree.quantizers import make_quantizer

finite = st.floats(allow_nan=False, allow_infinity=False, allow_subnormal=True)
deltas = st.floats(min_value=1e-300, max_value=1e300, allow_nan=False)
log_deltas = st.floats(min_value=1e-6, max_value=5.0)
EPS = float(np.finfo(float).eps)


@settings(max_examples=400, deadline=None)
@given(a=finite, delta=deltas)
def test_uniform_abs_bound(a, delta):
    q = make_quantizer("uniform", delta)
    err = abs(float(q(a)) - a)
    assert err <= q.abs_bound + 4 * math.ulp(abs(a) + delta)


@settings(max_examples=400, deadline=None)
@given(a=finite, delta=deltas)
def test_midtread_abs_and_rel_bound(a, delta):
    q = make_quantizer("midtread", delta)
    err = abs(float(q(a)) - a)
    assert err <= q.abs_bound + 4 * math.ulp(abs(a) + delta)
    assert err <= q.rel_bound * abs(a) * (1 + 4 * EPS)


@settings(max_examples=400, deadline=None)
@given(a=finite, delta=log_deltas)
def test_logarithmic_rel_bound(a, delta):
    q = make_quantizer("logarithmic", delta)
    out = float(q(a))
    assert math.copysign(1.0, out) == math.copysign(1.0, a) or out == 0.0
    if a == 0.0:
        assert out == 0.0
        return
    slack = 4 * math.ulp(abs(math.log(abs(a))) + delta) + 4 * EPS
    assert abs(out - a) <= (q.rel_bound + slack) * abs(a) + 2.0**-1075


@settings(max_examples=200, deadline=None)
@given(a=finite)
def test_none_is_exact(a):
    assert float(make_quantizer("none", 1.0)(a)) == a
