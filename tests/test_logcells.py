"""The table lookup of edgeagree.kernels.logcells against the logarithmic map of quantizers.

The claim (module docstring of edgeagree.kernels.logcells): for every double the lookup, with its
guard-band fallback, returns the map's value bit for bit; and the raw lookup (no fallback)
differs from the map only within ``GUARD`` keys of a transition. Checked here at every
transition's neighbourhood for several steps, at special values and at random bit patterns.
"""

from __future__ import annotations

import numpy as np
import pytest

from edgeagree.kernels import logcells
from edgeagree.kernels.logcells import GUARD, batch_cells, cells_for, quantize_cells
from edgeagree.quantizers import make_quantizer

_RNG = np.random.default_rng(15)
DELTAS = [0.01, 0.1, 1.0, 3.0, *(float(d) for d in _RNG.uniform(0.004, 5.0, 3))]
SPECIAL = np.array([
    0.0, -0.0, np.inf, -np.inf, np.nan, -np.nan, 5e-324, -5e-324, 1e-323,
    2.225073858507201e-308, 2.2250738585072014e-308, -2.2250738585072014e-308,
    1.7976931348623157e308, -1.7976931348623157e308, 1.0, -1.0, np.nextafter(1.0, 0.0),
    np.nextafter(1.0, 2.0),
])  # fmt: skip


def _same(out, ref):
    """Bit for bit (any nan for nan: the map returns its input's nan)."""
    return (out.view(np.int64) == ref.view(np.int64)) | (np.isnan(out) & np.isnan(ref))


def _raw(a, c):
    """The lookup without the guard's fallback: ``(q, near)``."""
    out, near = np.empty_like(a), np.empty(a.size, dtype=np.bool_)
    logcells._quantize_cells(a, out, near, c.bucket, c.bound, c.level, c.offset, c.shift)
    return out, near


def _double_bits(keys):
    """Bits of the doubles whose keys are ``keys`` (each the key of a double)."""
    sub = keys < (1 << 52)
    x = np.where(sub, keys + (54 << 52), 0).view(np.float64) * 2.0**-54
    return np.where(sub, x.view(np.int64), keys)


def _around(keys, steps):
    """The doubles of ``keys`` (transitions) ``+- steps`` neighbouring doubles (``nextafter``
    apart), both signs; positive finite ones only."""
    u = (_double_bits(keys)[:, None] + np.asarray(steps)[None, :]).ravel()
    u = u[(u > 0) & (u < np.float64(np.inf).view(np.int64))]
    a = u.view(np.float64)
    return np.concatenate([a, -a])


@pytest.mark.parametrize(
    "delta",
    # 0.01: 145,061 transitions x 194 neighbours through the reference map, about a minute
    [pytest.param(DELTAS[0], marks=pytest.mark.slow), *DELTAS[1:]],
)
def test_every_transition_neighbourhood_equals_the_map_bitwise(delta):
    c = cells_for(delta)
    assert c is not None
    a = _around(c.bound[1:-1], np.arange(-48, 49))
    ref = make_quantizer("logarithmic", delta)(a)
    assert _same(quantize_cells(a, c), ref).all()
    raw, near = _raw(a, c)
    assert near[np.abs(a) >= 2.0**-1022].all()  # normal: every one within a guard
    # the computed map is monotone there: the table is right even inside the guard
    assert _same(raw, ref).all()


@pytest.mark.parametrize("delta", [0.01, 1.0, DELTAS[-1]])
def test_whole_guard_bands_of_sampled_transitions_equal_the_map(delta):
    c = cells_for(delta)
    pick = np.random.default_rng(1).choice(c.bound.size - 2, 60, replace=False)
    keys = c.bound[1:-1][pick]
    a = _around(keys, np.arange(-GUARD - 2, GUARD + 3))
    ref = make_quantizer("logarithmic", delta)(a)
    raw, _ = _raw(a, c)
    assert _same(quantize_cells(a, c), ref).all()
    assert _same(raw, ref).all()  # the guard is not even needed here
    # just beyond GUARD keys from a (normal) transition the lookup is trusted: not near
    normal = keys[keys >= (1 << 52)]
    assert not _raw(_around(normal, np.array([-GUARD - 2, GUARD + 2])), c)[1].any()


@pytest.mark.parametrize("delta", DELTAS)
def test_special_values_and_random_bit_patterns_equal_the_map(delta):
    c = cells_for(delta)
    rng = np.random.default_rng(int(delta * 1000))
    bits = rng.integers(-(2**63), 2**63 - 1, 1_000_000, dtype=np.int64)
    subn = rng.integers(1, 1 << 52, 100_000, dtype=np.int64)  # subnormals
    a = np.concatenate([SPECIAL, bits.view(np.float64), subn.view(np.float64),
                        -subn.view(np.float64), rng.uniform(-10, 10, 100_000)])  # fmt: skip
    ref = make_quantizer("logarithmic", delta)(a)
    assert _same(quantize_cells(a, c), ref).all()
    assert _same(_raw(a, c)[0], ref).all()


def test_small_steps_have_no_tables_and_batches_stack_each_runs_tables():
    assert cells_for(2.0 ** -(logcells.MAX_BITS - 2)) is not None
    assert cells_for(0.001) is None
    de = np.array([0.1, 0.01, 0.1, 0.001, 3.0])
    entry, soff, level, boff, shift = batch_cells(de)
    assert shift[3] == -1 and (shift[[0, 1, 2, 4]] >= 0).all()
    assert boff[0] == boff[2] != boff[1] and soff[0] == soff[2] != soff[1]
    a = np.concatenate([SPECIAL, np.random.default_rng(2).normal(0, 3, 5000)])
    for r in (0, 1, 4):
        out, near = np.empty_like(a), np.empty(a.size, dtype=np.bool_)
        logcells._quantize_packed(a, out, near, entry, soff[r], level, boff[r], shift[r])
        ref = make_quantizer("logarithmic", de[r])(a)
        assert _same(out, ref).all()
        # and the packed lookup is the two-table one, value and verdict, near entries too
        c = cells_for(float(de[r]))
        o2, n2 = np.empty_like(a), np.empty(a.size, dtype=np.bool_)
        logcells._quantize_cells(a, o2, n2, c.bucket, c.bound, c.level, c.offset, c.shift)
        assert _same(out, o2).all() and (near == n2).all()


@pytest.mark.parametrize("delta", [0.01, 0.1, 1.0, 3.0, 2.0 ** -(logcells.MAX_BITS - 2)])
def test_packed_entries_give_each_buckets_transition_and_its_key(delta):
    # pack_entries: one int64 per bucket holds s and the key of bound[s] (or, where that
    # transition lies beyond the bucket's reach, a key more than GUARD above the bucket):
    # every key of the bucket compares with it as with the true key, within GUARD or not
    c = cells_for(delta)
    m = 52 - c.shift
    P = c.shift + 1
    s = c.entry >> P
    assert (s == c.bucket).all()
    first = logcells._firsts(m)
    b = first + (c.entry & ((1 << P) - 1)) - GUARD
    true = c.bound[c.bucket]
    exact = b == true
    last = first + (1 << c.shift) - 1
    assert (exact | ((b > last + GUARD) & (true >= b))).all()
    assert exact.mean() > 0.0  # the buckets with a transition in reach keep its key
    # keys at both ends of every bucket, and at b and its guard: the same verdicts
    for key in (first, last, np.clip(b, first, last), np.clip(b - GUARD, first, last)):
        assert ((key >= b) == (key >= true)).all()
        assert ((np.abs(key - b) <= GUARD) == (np.abs(key - true) <= GUARD)).all()


@pytest.mark.parametrize("hw", [False, logcells._GATHER])
def test_eight_run_edge_term_equals_the_scalar_term_bitwise(hw):
    # term8 with AVX-512 gathers (where the host has them) and with eight scalar loads per
    # table (the portable path): kv + wk (al Q(xj - xi) + be Q(vj - vi)), every lane
    from numba import njit
    from numba.extending import intrinsic

    t8 = intrinsic(logcells._term8(hw))

    @njit
    def run(kv, xj, xi, vj, vi, wk, al, be, entry, soff, level, boff, shift):
        near = False
        for b in range(0, kv.size, 8):
            near |= t8(kv, xj, xi, vj, vi, b, wk, al, be, entry, soff, level, boff, shift)
        return near

    rng = np.random.default_rng(5)
    n = 64
    de = rng.choice([0.01, 0.1, 3.0], n)
    cells = batch_cells(de)
    xj, xi, vj, vi = (rng.normal(0, 3, n) for _ in range(4))
    xi[:8] = xj[:8]  # zero differences
    vj[8:16] = np.array([5e-324, -1e-310, 1e300, -1e-300, 7.0, -7.0, 2.5, -0.3])
    vi[8:16] = 0.0
    kv, al, be = rng.normal(0, 1, n), rng.uniform(1, 3, n), rng.uniform(1, 5, n)
    want = kv.copy()
    for d in np.unique(de):
        r, q = de == d, make_quantizer("logarithmic", d)
        want[r] = kv[r] + 0.37 * (al[r] * q(xj[r] - xi[r]) + be[r] * q(vj[r] - vi[r]))
    got = kv.copy()
    assert not run(got, xj, xi, vj, vi, 0.37, al, be, *cells)
    assert got.tobytes() == want.tobytes()
    got[:] = kv
    xj[20] = xi[20] + 1.0  # exactly on the transition at ln 1 = 0: near, that group untouched
    assert run(got, xj, xi, vj, vi, 0.37, al, be, *cells)
    assert got[16:24].tobytes() == kv[16:24].tobytes()
    assert got[24:].tobytes() == want[24:].tobytes()


@pytest.mark.parametrize("hw", [False, logcells._GATHER])
def test_eight_entry_lookup_in_place_equals_the_map_bitwise(hw):
    # cells8 (the single-run loop's lookup, one run's entries eight at a time): the map's bits
    # for every lane, special values included; a group with a lane near a transition is left
    # as it was and reported
    from numba import njit
    from numba.extending import intrinsic

    c8 = intrinsic(logcells._cells8(hw))

    @njit
    def run(g, entry, level, boff, shift):
        near = np.zeros(g.size // 8, dtype=np.bool_)
        for t in range(0, g.size, 8):
            near[t // 8] = c8(g, t, entry, level, boff, shift)
        return near

    c = cells_for(0.01)
    rng = np.random.default_rng(8)
    a = np.concatenate([SPECIAL[:14], rng.normal(0, 3, 42), [1.0] + [2.5] * 7])  # 1.0: on ln 1
    g = a.copy()
    near = run(g, c.entry, c.level, c.offset, c.shift)
    ref = make_quantizer("logarithmic", 0.01)(a)
    _, lane_near = _raw(a, c)  # the scalar lookup's verdict, entry by entry
    assert near.tolist() == lane_near.reshape(-1, 8).any(axis=1).tolist()
    assert near[-1] and not near[2:-1].any()
    for k in range(near.size):
        r = slice(8 * k, 8 * k + 8)
        assert (g[r].tobytes() == a[r].tobytes()) if near[k] else _same(g[r], ref[r]).all()
