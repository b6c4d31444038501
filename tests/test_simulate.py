"""Tests of edgeagree.simulate: closed forms, batches, the paper's claims, errors, netCDF."""

from __future__ import annotations

import numpy as np
import pytest
from scipy.linalg import expm

import edgeagree.kernel as kernel
import edgeagree.simulate as S
from edgeagree.errors import ConfigError
from edgeagree.graph import Digraph, laplacian
from edgeagree.models import resolve_model
from edgeagree.quantizers import make_quantizer
from edgeagree.scenario import load_scenario

G = Digraph.from_edges([(1, 2), (2, 3), (3, 4), (3, 5), (5, 1)], [0.12, 0.24, 0.44, 0.43, 0.09])


def _x0(dim=2, seed=0):
    rng = np.random.default_rng(seed)
    return rng.uniform(-3, 3, (5, dim)), rng.uniform(-3, 3, (5, dim))


def test_unquantized_double_integrator_matches_expm_of_the_closed_loop():
    # x' = v, v' = -alpha L_G x - beta L_G v  (Eq. (dyn1) with Q = identity, f = 0)
    sigma, dim, t_end = 1.64, 2, 5.0
    x0, v0 = _x0(dim)
    r = S.simulate_system(G, resolve_model("double-integrator", {}, dim),
                          make_quantizer("none", 1.0), x0, v0, t_end=t_end, dt=0.01,
                          sigma=sigma, save_every=500)  # fmt: skip
    L = np.asarray(laplacian(G))
    N = G.num_nodes
    M = np.block([[np.zeros((N, N)), np.eye(N)], [-(sigma**2) * L, -(sigma**3) * L]])
    y = np.kron(expm(M * t_end), np.eye(dim)) @ np.concatenate([x0.ravel(), v0.ravel()])
    assert np.allclose(r["x"][-1].values.ravel(), y[: N * dim], rtol=0, atol=1e-9)
    assert np.allclose(r["v"][-1].values.ravel(), y[N * dim :], rtol=0, atol=1e-9)


def test_compiled_rk4_shows_order_4_on_a_linear_agent_model():
    m = resolve_model("linear", {"Ax_1_1": -1.0, "Av_1_1": -0.2}, 1)
    x0, v0 = _x0(1)
    run = lambda h: S.simulate_system(G, m, make_quantizer("none", 1), x0, v0, t_end=2.0,  # noqa: E731
                                      dt=h, sigma=1.0)["x"][-1].values  # fmt: skip
    exact = run(0.0025)
    e1, e2 = np.abs(run(0.04) - exact).max(), np.abs(run(0.02) - exact).max()
    assert np.log2(e1 / e2) == pytest.approx(4.0, abs=0.3)


def test_batch_equals_runs_one_by_one_bitwise():
    sc = load_scenario("paper-uniform").with_overrides({"simulation.t_end": 10.0})
    deltas, sigmas, seeds = [1.0, 0.3, 0.05], [1.64, 2.0, 1.5], [0, 1, 2]
    rb = S.simulate_batch(sc, seeds=seeds, delta=deltas, sigma=sigmas)
    assert rb.ds.sizes["run"] == 3
    for b in range(3):
        r = S.simulate(sc, seed=seeds[b], delta=deltas[b], sigma=sigmas[b])
        for name in ("x", "v", "z_T"):
            assert np.array_equal(rb[name].isel(run=b).values, r[name].values)


def test_logarithmic_paper_case_decays_exponentially():
    # Sec. 4.2: delta_u = 0.01, |z_T(t)| -> 0 exponentially (Theorem 1 (2), Fig. 4)
    r = S.simulate("paper-logarithmic", t_end=150.0)
    t, z = r["time"].values, r["z_T_norm"].values
    # below ~1e-11 the edge states hit the round-off of x_j - x_i (|x| grows to ~100s)
    keep = (t > 5) & (z > 1e-11)
    slope, icept = np.polyfit(t[keep], np.log(z[keep]), 1)
    resid = np.log(z[keep]) - (slope * t[keep] + icept)
    assert slope < -0.1 and np.max(np.abs(resid)) < 5.0
    assert z[keep][-1] < 1e-11 * z[0] and t[keep][-1] > 60


def test_uniform_neighbourhood_shrinks_with_delta():
    # Theorem 1 (1) / Table 1: the steady agreement error shrinks as delta_u does
    sc = load_scenario("paper-uniform").with_overrides({"simulation.t_end": 150.0})
    rb = S.simulate_batch(sc, delta=[2.0, 1.0, 0.1, 0.01])
    tail = rb["z_norm"].where(rb["time"] > 100).max("time").values
    assert np.all(np.diff(tail) < 0), tail
    assert tail[-1] < 0.05 * tail[0]


def test_divergence_stops_with_status_time_and_agent():
    sc = load_scenario("paper-uniform").with_overrides({"simulation.t_end": 30.0})
    r = S.simulate(sc, sigma=0.05, threshold=5.0)  # the positions leave |x| <= 5
    assert str(r["status"].values) == "diverged"
    stop = float(r["stop_time"])
    assert 0 < stop < 30 and str(r["stop_agent"].values) in {"1", "2", "3", "4", "5"}
    assert np.abs(r["x"].values).max() <= 5.0
    assert float(r["time"][-1]) <= stop and not np.isnan(r["x"].values).any()


def test_batch_with_one_diverging_run_masks_only_that_run():
    # f = +x is unstable; run 0 starts at the origin and stays there, run 1 grows like e^t
    m = resolve_model("linear", {"Ax_1_1": 1.0}, 1)
    x0 = np.zeros((2, 5, 1))
    x0[1, 0, 0] = 1.0
    rb = S.simulate_system(G, m, make_quantizer("none", 1.0), x0, np.zeros((2, 5, 1)),
                           t_end=20.0, dt=0.01, threshold=1e3, save_every=10)  # fmt: skip
    assert rb["status"].values.tolist() == ["ok", "diverged"]
    assert 5.0 < float(rb["stop_time"][1]) < 12.0
    assert not np.isnan(rb["x"].isel(run=0).values).any()
    late = rb["time"] > float(rb["stop_time"][1])
    assert np.isnan(rb["x"].isel(run=1).where(late, drop=True).values).all()


def test_save_every_thins_and_keeps_the_last_step():
    x0, v0 = _x0()
    r = S.simulate_system(G, resolve_model("double-integrator", {}, 2),
                          make_quantizer("uniform", 0.5), x0, v0, t_end=1.05, dt=0.01,
                          save_every=50)  # fmt: skip
    assert np.allclose(r["time"].values, [0.0, 0.5, 1.0, 1.05])


def test_netcdf_round_trip(tmp_path):
    r = S.simulate("paper-uniform", t_end=2.0)
    path = tmp_path / "run.nc"
    r.to_netcdf(str(path))
    back = S.load_result(str(path))
    assert np.array_equal(back["x"].values, r["x"].values)
    assert back.ds.attrs["scenario_name"] == "paper-uniform"
    assert '"kind": "uniform"' in back.ds.attrs["scenario"]


def test_step_refinement_check_reports_the_change():
    rep = S.step_refinement_check(lambda h: S.simulate("paper-uniform", t_end=20.0, dt=h), 0.02)
    assert rep.dt == 0.02 and len(rep.z_norm) == 2 and rep.rel_change >= 0.0
    assert rep.x_e_change == pytest.approx(rep.x_e_change)  # finite


@pytest.fixture
def no_integration(monkeypatch):
    def boom(*a, **k):
        raise AssertionError("integration started")

    monkeypatch.setattr(kernel, "integrate_batch", boom)


@pytest.mark.parametrize(
    ("kw", "match"),
    [
        ({"dt": 0.0}, r"simulation\.dt"),
        ({"dt": -0.1}, r"simulation\.dt"),
        ({"t_end": 0.001}, r"simulation\.t_end.*t_end >= dt"),
        ({"x0": np.full((5, 2), np.nan)}, r"initial\.x.*must be finite"),
        ({"x0": np.zeros((4, 2))}, r"initial\.x.*\(5, 2\)"),
        ({"method": "rk45"}, "valid methods are euler, heun, rk4"),
        ({"sample_period": 0.015}, "multiple of dt"),
        ({"delta": -1.0}, r"quantizer\.delta"),
        ({"measurement": "absolute"}, r"protocol\.measurement"),
    ],
)
def test_bad_input_is_refused_before_integration(no_integration, kw, match):
    x0, v0 = _x0()
    args = {"x0": x0, "v0": v0, "t_end": 1.0, "dt": 0.01, **kw}
    with pytest.raises(ConfigError, match=match):
        S.simulate_system(G, resolve_model("double-integrator", {}, 2),
                          make_quantizer("uniform", 1.0), **args)  # fmt: skip
