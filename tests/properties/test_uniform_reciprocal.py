"""The uniform map by multiplications (`kernels.scalar.q_uniform_r`): where it says it is
sure, it has `q_uniform`'s bits, over the whole float range, at and beside every cell bound,
for steps on both sides of 1; it is sure almost everywhere (else it would save nothing); and
without its brackets of ``1 / d`` it would be wrong (so these tests can fail).
"""

from __future__ import annotations

import numpy as np
from hypothesis import given, settings
from hypothesis import strategies as st
from numba import njit

from edgeagree.kernels.scalar import QU_DMAX, QU_DMIN, q_uniform, q_uniform_r, qu_brackets


@njit  # not cached: a cached copy would not see a change of the maps it inlines
def _both(a, d, widen=True):
    """``(q_uniform, q_uniform_r, sure)`` of every entry of ``a`` at the step ``d``
    (``widen=False``: both factors ``fl(1 / d)``, no brackets: the map's broken variant)."""
    ref, fast, sure = np.empty(a.size), np.empty(a.size), np.empty(a.size, dtype=np.bool_)
    h, r1, r2, _ = qu_brackets(d)
    if not widen:
        r1 = r2 = 1.0 / d
    for i in range(a.size):
        ref[i] = q_uniform(a[i], d)
        fast[i], sure[i] = q_uniform_r(a[i], d, h, r1, r2)
    return ref, fast, sure


def _wrong(a, d, widen=True):
    """The entries of ``a`` where the map is sure but its bits differ from `q_uniform`'s."""
    ref, fast, sure = _both(np.asarray(a, dtype=np.float64), d, widen)
    return np.asarray(a)[sure & (ref.view(np.int64) != fast.view(np.int64))]


def _near_bounds(d, ks):
    """The cell bounds ``k d`` (as a product and as the quotient's neighbours) and the two
    doubles on each side of each: where ``a r`` and ``a / d`` can land in different cells."""
    b = np.concatenate([ks * d, ks / (1.0 / d)])
    out = [b]
    lo, hi = b.copy(), b.copy()
    for _ in range(2):
        lo, hi = np.nextafter(lo, -np.inf), np.nextafter(hi, np.inf)
        out += [lo, hi]
    return np.concatenate(out)


STEPS = (0.01, 0.1, 0.3, 0.7, 1.0, 1.5, 5.0, 1e3, QU_DMIN, QU_DMAX, 2.0**-499 * 3)


def test_sure_results_are_q_uniform_bits_at_and_beside_every_cell_bound():
    rng = np.random.default_rng(11)
    broken = 0
    for d in STEPS:
        ks = np.concatenate([np.arange(-300, 301), rng.integers(-(2**48), 2**48, 2000)])
        a = _near_bounds(d, ks.astype(np.float64))
        assert _wrong(a, d).size == 0, d
        assert _wrong(-a, d).size == 0, d
        broken += _wrong(a, d, widen=False).size
    # the same points catch the map without its brackets (one product, "sure" when its
    # floor is its own): the brackets are what makes it right
    assert broken > 100


def test_the_brackets_enclose_one_over_d():
    from fractions import Fraction

    rng = np.random.default_rng(14)
    steps = np.concatenate([STEPS, 2.0 ** rng.uniform(-500, 500, 2000), rng.uniform(0, 10, 2000)])
    for d in steps[(steps >= QU_DMIN) & (steps <= QU_DMAX)]:
        h, r1, r2, ok = qu_brackets(d)
        assert ok
        inv = 1 / Fraction(d)
        assert Fraction(r1) < inv < Fraction(r2), d
        assert Fraction(r2) - Fraction(r1) > 28 * Fraction(2) ** -53 * inv, d
        assert h == d / 2
    # outside the range of the proof the caller is told to divide
    for d in (QU_DMIN / 2, np.nextafter(QU_DMIN, 0), np.nextafter(QU_DMAX, np.inf), 1e300):
        assert not qu_brackets(d)[3], d


def test_sure_results_are_q_uniform_bits_for_tiny_zero_and_special_inputs():
    tiny = np.array([5e-324, 1e-323, 2.2250738585072014e-308, 2.2250738585072009e-308, 1e-300])
    special = np.array([0.0, -0.0, np.inf, -np.inf, np.nan, 1.7976931348623157e308])
    a = np.concatenate([tiny, -tiny, special])
    for d in STEPS:
        assert _wrong(a, d).size == 0, d
        with np.errstate(over="ignore"):
            assert _wrong(a * d, d).size == 0, d


def test_random_bit_patterns_over_the_whole_range():
    rng = np.random.default_rng(12)
    a = rng.integers(-(2**63), 2**63 - 1, 200_000).view(np.float64)
    for d in STEPS:
        assert _wrong(a, d).size == 0, d


@settings(max_examples=500, deadline=None)
@given(
    a=st.floats(allow_nan=True, allow_infinity=True, allow_subnormal=True),
    d=st.floats(min_value=QU_DMIN, max_value=QU_DMAX),
)
def test_sure_means_the_same_bits(a, d):
    assert _wrong([a], d).size == 0


@settings(max_examples=200, deadline=None)
@given(k=st.integers(-(2**40), 2**40), d=st.floats(min_value=1e-6, max_value=1e6))
def test_sure_means_the_same_bits_at_cell_bounds(k, d):
    assert _wrong(_near_bounds(d, np.array([float(k)])), d).size == 0


def test_it_is_sure_of_almost_every_measurement():
    # differences of the order of the step, as in a run: a few in 10^15 are unsure
    rng = np.random.default_rng(13)
    a = rng.uniform(-50, 50, 1_000_000)
    for d in (0.01, 0.1, 1.0, 5.0):
        _, _, sure = _both(a, d)
        assert sure.mean() > 0.999999, d
    # and exact zeros (identical agents) are sure for every step
    for d in (0.1, 3.0, QU_DMAX):
        assert _both(np.array([0.0, -0.0]), d)[2].all()
    # where it is not sure: a product on a cell bound (0.3 / 0.1 rounds below 3, 0.3 * 10 to 3)
    assert not _both(np.array([0.3]), 0.1)[2][0]
