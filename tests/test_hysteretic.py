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
