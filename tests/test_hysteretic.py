"""The hysteretic quantizer (after Ceragioli, De Persis and Frasca 2011) in the fixed-step
engine: the closed-form update against the band-by-band rule, the compiled coupling against
numpy, and runs."""

from __future__ import annotations

import numpy as np
import pytest
from hypothesis import given, settings
from hypothesis import strategies as st

import edgeagree as ea
from edgeagree import kernels
from edgeagree.errors import ConfigError
from edgeagree.quantizers import make_quantizer


def band_by_band(delta: float, eta: float, a: float, k: int) -> int:
    """The rule as written: step one level at a time until ``a`` is inside the band."""
    w = delta * (0.5 + eta)
    while True:
        level = (k + 0.5) * delta
        if a >= level + w:
            k += 1
        elif a <= level - w:
            k -= 1
        else:
            return k


@settings(max_examples=300, deadline=None)
@given(
    delta=st.floats(1e-3, 10.0),
    eta=st.floats(1e-3, 0.5),
    k=st.integers(-1000, 1000),
    cells=st.floats(-2000.0, 2000.0),
)
def test_closed_form_update_is_the_band_by_band_rule(delta, eta, k, cells):
    q = make_quantizer("hysteretic", delta, eta)
    a = cells * delta
    level, new = q.update([a], [k])
    assert int(new[0]) == band_by_band(delta, eta, a, k)
    assert level[0] == (new[0] + 0.5) * delta
    assert abs(level[0] - a) <= q.abs_bound * (1 + 1e-12)  # inside the band: the error bound


def test_a_switch_back_needs_two_eta_delta():
    q = make_quantizer("hysteretic", 1.0, 0.25)  # band of k = 0: (-0.25, 1.25)
    _, k = q.update([1.25], [0])
    assert k.tolist() == [1]  # up at l_0 + w = 1.25; the band of k = 1 is (0.75, 2.25)
    _, k2 = q.update([1.25 - 0.49], k)
    assert k2.tolist() == [1]  # 0.49 < 2 eta delta = 0.5 back: still level 1
    _, k3 = q.update([1.25 - 0.5], k)
    assert k3.tolist() == [0]


def test_eta_is_validated_and_only_for_the_hysteretic_kind():
    with pytest.raises(ConfigError, match=r"quantizer\.eta: expected a hysteresis parameter"):
        make_quantizer("hysteretic", 1.0, 0.7)
    with pytest.raises(ConfigError, match=r"quantizer\.eta: eta is the hysteresis"):
        make_quantizer("uniform", 1.0, 0.25)
    sc = ea.load_scenario("paper-uniform")
    with pytest.raises(ConfigError, match=r"quantizer.*eta"):
        sc.with_overrides({"quantizer.eta": 0.25})
    h = sc.with_overrides({"quantizer.kind": "hysteretic", "quantizer.eta": 0.1})
    assert h.make_quantizer().abs_bound == pytest.approx(0.6)


def test_compiled_coupling_equals_the_numpy_update():
    rng = np.random.default_rng(5)
    g = ea.Digraph.from_edges([(0, 1), (1, 2), (2, 0), (2, 3)], [0.5, 1.0, 2.0, 0.3])
    N, dim, B = 4, 2, 3
    de, et = np.array([0.5, 1.0, 0.1]), np.array([0.25, 0.1, 0.5])
    al, be = np.array([1.0, 2.0, 0.5]), np.array([0.3, 1.0, 2.0])
    qs = [make_quantizer("hysteretic", d, e) for d, e in zip(de, et, strict=True)]
    SX = np.zeros((g.num_edges, dim, B), np.int64)
    SV = np.zeros_like(SX)
    ref_x = ref_v = None
    for step in range(6):
        X, V = rng.normal(0, 2, (N, dim, B)), rng.normal(0, 2, (N, dim, B))
        kv = np.zeros((N, dim, B))
        kernels.couple_hysteretic(X, V, kv, g.tails, g.heads, g.weights, al, be, de, et,
                                  SX, SV, step == 0)  # fmt: skip
        ax, av = X[g.tails] - X[g.heads], V[g.tails] - V[g.heads]  # (L, dim, B)
        if step == 0:
            ref_x = np.stack([qs[b].initial_state(ax[..., b]) for b in range(B)], -1)
            ref_v = np.stack([qs[b].initial_state(av[..., b]) for b in range(B)], -1)
        want = np.zeros((N, dim, B))
        for b in range(B):
            lx, ref_x[..., b] = qs[b].update(ax[..., b], ref_x[..., b])
            lv, ref_v[..., b] = qs[b].update(av[..., b], ref_v[..., b])
            for e in range(g.num_edges):
                want[g.heads[e], :, b] += g.weights[e] * (al[b] * lx[e] + be[b] * lv[e])
        assert np.array_equal(SX, ref_x) and np.array_equal(SV, ref_v)
        np.testing.assert_allclose(kv, want, rtol=0, atol=1e-13)


def test_hysteretic_runs_batch_equal_single_runs_and_agree():
    sc = ea.load_scenario("paper-uniform").with_overrides(
        {"quantizer.kind": "hysteretic", "simulation.t_end": 30.0, "simulation.save_every": 100}
    )
    batch = ea.simulate_batch(sc, seeds=[0, 3])
    for b, seed in enumerate((0, 3)):
        one = ea.simulate(sc, seed=seed)
        assert np.array_equal(batch.ds["x"].values[b], one.ds["x"].values)
    assert batch.ds.attrs["quantizer"] == "hysteretic"
    np.testing.assert_allclose(batch.ds["quantizer_abs_bound"].values, 0.75)
    # the edge states agree to within the quantizer's reach
    z = batch.ds["z_norm"].values
    assert np.all(z[:, -1] < z[:, 0])


def _kernel_channel(seq, delta, eta):
    """One channel ``x_0 - x_1 = a`` through `couple_hysteretic`: its levels and final state."""
    SX = np.zeros((1, 1, 1), np.int64)
    SV = np.zeros_like(SX)
    out = []
    for t, a in enumerate(seq):
        KV = np.zeros((2, 1, 1))
        kernels.couple_hysteretic(
            np.array([a, 0.0]).reshape(2, 1, 1), np.zeros((2, 1, 1)), KV, np.array([0]),
            np.array([1]), np.ones(1), np.ones(1), np.zeros(1), np.array([delta]),
            np.array([eta]), SX, SV, t == 0,
        )  # fmt: skip
        out.append(KV[1, 0, 0])  # 1 * (1 * q(a) + 0 * q(0)): the level itself
    return np.array(out), int(SX[0, 0, 0])


def _reference_channel(seq, q):
    k = q.initial_state(seq[:1])
    out = []
    for a in seq:
        lev, k = q.update([a], k)
        out.append(lev[0])
    return np.array(out), int(k[0])


@pytest.mark.parametrize("delta", [1.0, 0.1, 3.0])
def test_first_state_at_and_beyond_the_grid_is_the_reference_rule(delta):
    # the first index is floor(a / delta) clamped to [-2^52, 2^52] (quantizers docstring):
    # the kernel once set 0 from 4.5e15 delta on, and the reference overflowed int64 beyond
    # 2^63 delta; both ways a value that comes back into the grid got another level
    q = make_quantizer("hysteretic", delta, 0.25)
    edge = 2.0**52 * delta
    firsts = [4.5e15 * delta, np.nextafter(4.5e15 * delta, 0), np.nextafter(4.5e15 * delta, 1e300),
              np.nextafter(edge, 0), edge, np.nextafter(edge, np.inf), 1e17, 1e19 * delta, 1e300,
              np.inf, np.nan]  # fmt: skip
    for first in firsts + [-a for a in firsts]:
        seq = [first, 5.0 * delta, 1e300, -3.0 * delta, 2.6 * delta]  # back into the grid
        got, k = _kernel_channel(seq, delta, 0.25)
        want, k_ref = _reference_channel(seq, q)
        assert np.array_equal(got, want, equal_nan=True) and k == k_ref, first
    k0 = q.initial_state([1e300, -1e300, np.inf, np.nan, np.nextafter(edge, 0)])
    assert k0.tolist() == [2**52, -(2**52), 2**52, 0, 2**52 - 1]
    # from beyond the grid a value comes back from the grid's edge: downwards, to its band
    assert _reference_channel([1e17 * delta, 5.0 * delta], q)[1] == 5


def test_hysteretic_run_takes_the_first_cell_near_the_grid_edge():
    # 4.5e15 <= a / delta < 2^52: the engine's first state is floor(a / delta), not 0
    q = make_quantizer("hysteretic", 1.0, 0.25)
    g = ea.Digraph.from_edges([(0, 1)])
    r = ea.simulate_system(g, ea.resolve_model("double-integrator", {}, 1), q, [[4.5e15], [0.0]],
                           [[0.0], [0.0]], t_end=1.0, dt=1.0, method="euler", alpha=1.0,
                           beta=1.0, sigma=None, max_state=1e300)  # fmt: skip
    lev, _ = q.update([4.5e15], q.initial_state([4.5e15]))
    assert r["v"].values[-1, 1, 0] == lev[0] + q([0.0])[0] == 4.5e15
