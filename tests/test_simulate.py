"""Tests of edgeagree.simulation: closed forms, batches, the paper's claims, errors, netCDF."""

from __future__ import annotations

import numpy as np
import pytest
import xarray as xr
from scipy.linalg import expm

import edgeagree.kernels as kernel
import edgeagree.simulation as S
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
        for name in ("x", "v", "z_T", "z_norm", "z_T_norm"):  # the norms too: run by run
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
    r = S.simulate(sc, sigma=0.05, max_state=5.0)  # the positions leave |x| <= 5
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
                           t_end=20.0, dt=0.01, max_state=1e3, save_every=10)  # fmt: skip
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
        ({"method": "rk45"}, "valid methods are euler, events, heun, rk4"),
        ({"sample_period": 0.015}, "multiple of dt"),
        ({"quantizer": "uniform"}, r"quantizer: expected a Quantizer or a sequence of 1"),
        ({"quantizer": [make_quantizer("uniform", 1.0)] * 2}, r"sequence of 1 Quantizers"),
        (
            {
                "x0": np.zeros((2, 5, 2)),
                "v0": np.zeros((2, 5, 2)),
                "quantizer": [make_quantizer("uniform", 1.0), make_quantizer("midtread", 1.0)],
            },
            r"share one quantizer kind, got \['midtread', 'uniform'\]",
        ),
        ({"sigma": 1e200}, r"protocol\.sigma.*beyond the float range"),
    ],
)
def test_bad_input_is_refused_before_integration(no_integration, kw, match):
    x0, v0 = _x0()
    args = {"x0": x0, "v0": v0, "t_end": 1.0, "dt": 0.01,
            "quantizer": make_quantizer("uniform", 1.0), **kw}  # fmt: skip
    with pytest.raises(ConfigError, match=match):
        S.simulate_system(G, resolve_model("double-integrator", {}, 2), **args)


# ---------------------------------------------------------------- simulate_batch sizes (review)
@pytest.mark.parametrize(
    ("kw", "match"),
    [
        ({"seeds": []}, r"seeds: expected at least one seed, got \[\]"),
        ({"n_runs": 0}, r"n_runs: expected an integer >= 1, got 0"),
        ({"n_runs": -2}, r"n_runs: expected an integer >= 1, got -2"),
        ({"n_runs": 2.5}, r"n_runs: expected an integer >= 1, got 2\.5"),
        ({"n_runs": True}, r"n_runs: expected an integer >= 1, got True"),
        ({"seeds": range(3), "n_runs": 2}, r"n_runs.*2.*seeds.*3"),
        ({"seeds": [0, 1], "delta": [1.0, 0.5, 0.1]}, r"delta.*3.*seeds.*2"),
        ({"x0": np.zeros((2, 5, 3))}, r"v0: .*give both x0 and v0 or neither"),
        ({"v0": np.zeros((2, 5, 3))}, r"x0: .*give both x0 and v0 or neither"),
        ({"x0": np.zeros((5, 3)), "v0": np.zeros((5, 3))},
         r"x0: expected a \(B, N, dim\) = \(B, 5, 3\) array.*got shape \(5, 3\).*simulate\(\)"),
        ({"x0": np.zeros((2, 4, 3)), "v0": np.zeros((2, 4, 3))},
         r"x0: expected a \(B, N, dim\) = \(B, 5, 3\) array.*got shape \(2, 4, 3\)"),
        ({"x0": np.zeros((2, 5, 3)), "v0": np.zeros((3, 5, 3))}, r"v0.*3.*x0.*2"),
        ({"x0": np.zeros((2, 5, 3)), "v0": np.zeros((2, 5, 3)), "seeds": [0, 1]},
         r"seeds.*x0"),
        ({"seeds": 3}, r"seeds: expected a sequence of integers"),
        ({"seeds": [0, 1.5]}, r"seeds: expected integers, got \[0, 1\.5\]"),
        ({"seeds": [True, 1]}, r"seeds: expected integers"),
        ({"seeds": [-1, 2]}, r"seeds: expected integers >= 0 .*got \[-1, 2\]; give non-negative"),
    ],
)  # fmt: skip
def test_simulate_batch_refuses_bad_or_conflicting_sizes(no_integration, kw, match):
    with pytest.raises(ConfigError, match=match):
        S.simulate_batch("paper-uniform", **kw)


def test_simulate_batch_sizes_that_agree_are_accepted():
    sc = load_scenario("paper-uniform").with_overrides({"simulation.t_end": 0.05})
    rb = S.simulate_batch(sc, seeds=range(3), n_runs=3, delta=[1.0, 0.5, 0.1], sigma=2.0)
    assert rb.ds.sizes["run"] == 3
    assert rb["delta"].values.tolist() == [1.0, 0.5, 0.1]


# ------------------------------------------------------------------- booleans (review)
@pytest.mark.parametrize(
    "kw",
    [{"dt": True}, {"t_end": True}, {"delta": True}, {"sigma": True}, {"seed": True},
     {"save_every": True}, {"max_state": True}],
)  # fmt: skip
def test_simulate_refuses_booleans_for_numbers(no_integration, kw):
    name = next(iter(kw))
    with pytest.raises(ConfigError, match=rf"{name}: expected (a number|an integer), got True "):
        S.simulate("paper-uniform", **kw)


@pytest.mark.parametrize(
    "kw",
    [{"dt": True}, {"t_end": True}, {"alpha": True}, {"sigma": np.True_},
     {"max_state": True}, {"beta": [True, False]}],
)  # fmt: skip
def test_simulate_system_refuses_booleans_for_numbers(no_integration, kw):
    x0, v0 = _x0()
    args = {"t_end": 1.0, "dt": 0.01, **kw}
    name = next(iter(kw))
    with pytest.raises(ConfigError, match=rf"{name}: expected a number"):
        S.simulate_system(G, resolve_model("double-integrator", {}, 2),
                          make_quantizer("uniform", 1.0), x0, v0, **args)  # fmt: skip


def test_simulate_batch_refuses_boolean_gains(no_integration):
    with pytest.raises(ConfigError, match=r"sigma: expected a number"):
        S.simulate_batch("paper-uniform", sigma=[True, 2.0])
    with pytest.raises(ConfigError, match=r"max_state: expected a number"):
        S.simulate_batch("paper-uniform", n_runs=2, max_state=True)
    with pytest.raises(ConfigError, match=r"quantizer\.delta: expected a number"):
        S.simulate_batch("paper-uniform", delta=[True, 2.0])


# ------------------------------------------------- non-real state arrays and strings (review)
@pytest.mark.parametrize(
    ("kw", "match"),
    [
        ({"x0": _x0()[0] + 1j}, r"initial\.x: expected real numbers, got a complex number "
         r"\(.*\) at index \[0, 0\]; give real values .*\.real"),
        ({"x0": _x0()[0].astype(str)}, r"initial\.x: expected real numbers, got a string '.*' "
         r"at index \[0, 0\]; give numbers, not text"),
        ({"v0": np.zeros((5, 2), bool)}, r"initial\.v: expected real numbers, got a boolean False "
         r"at index \[0, 0\]"),
        ({"x0": [[0.0, 1.0]] * 4 + [[True, 0.0]]}, r"initial\.x: .*boolean True at index \[4, 0\]"),
        ({"x0": [[0.0, 1.0]] * 4 + [[0.0]]}, r"initial\.x: expected a rectangular array"),
        ({"sigma": "2.0"}, r"protocol\.sigma: expected a number, got the string '2\.0'; write it "
         r"without quotes"),
        ({"alpha": ["2.0"], "beta": 1.0}, r"protocol\.alpha: expected positive numbers, got a "
         r"string '2\.0' at index \[0\]"),
    ],
)  # fmt: skip
def test_simulate_system_refuses_non_real_numbers(no_integration, kw, match):
    # complex states were cast with a ComplexWarning (imaginary part dropped), strings and
    # booleans converted to floats without a word, a ragged list raised numpy's ValueError
    x0, v0 = _x0()
    args = {"x0": x0, "v0": v0, "t_end": 1.0, "dt": 0.01, **kw}
    with pytest.raises(ConfigError, match=match):
        S.simulate_system(G, resolve_model("double-integrator", {}, 2),
                          make_quantizer("uniform", 1.0), **args)  # fmt: skip


@pytest.mark.parametrize(
    ("kw", "match"),
    [
        ({"x0": np.zeros((1, 5, 3)).astype(str), "v0": np.zeros((1, 5, 3))},
         r"x0: expected real numbers, got a string '0\.0' at index \[0, 0, 0\]"),
        ({"delta": ["0.1", "0.2"]}, r"quantizer\.delta: .*a string '0\.1' at index \[0\]"),
        ({"sigma": "2.0", "n_runs": 1}, r"protocol\.sigma: expected a number, got the string"),
    ],
)  # fmt: skip
def test_simulate_batch_refuses_strings_for_numbers(no_integration, kw, match):
    with pytest.raises(ConfigError, match=match):
        S.simulate_batch("paper-uniform", **kw)


# ------------------------------------------------------------ divergence reasons (review)
TRIANGLE = Digraph.from_edges([(0, 1), (1, 2), (2, 0)])


@pytest.mark.parametrize("save_every", [1, 2])
@pytest.mark.parametrize("kind", ["uniform", "hysteretic"])  # compiled, numpy path
def test_a_run_stopping_on_a_save_step_ends_at_the_saved_step_before(monkeypatch, kind, save_every):
    # the review's case: run 0 leaves |v| <= 1e3 at step 2, a save step; the kernels save no
    # state of the step a run stops at, so last_index (and a single run's time axis) must
    # end at the saved step before it, t = 1 (save_every 2: t = 0), not on a row of NaN
    g = Digraph.from_edges([(0, 1), (1, 0)])
    m, q = resolve_model("double-integrator", {}, 1), make_quantizer(kind, 0.1)
    x0 = np.array([[[1.0], [0.0]], [[0.0], [0.0]]])  # run 1 stays at rest
    kw = {"t_end": 10.0, "dt": 1.0, "method": "euler", "alpha": 100.0, "beta": 100.0,
          "sigma": None, "max_state": 1e3, "save_every": save_every}  # fmt: skip
    t_last = 2.0 - save_every
    rb = S.simulate_system(g, m, q, x0, np.zeros_like(x0), **kw)
    assert rb["status"].values.tolist() == ["diverged", "ok"]
    assert float(rb["stop_time"][0]) == 2.0
    li = rb["last_index"].values
    assert li.tolist() == [int(t_last / save_every), rb.ds.sizes["time"] - 1]
    assert float(rb["time"][li[0]]) == t_last
    want_x, want_v = rb["x"].values[0, li[0]], rb["v"].values[0, li[0]]
    assert np.isfinite(want_v).all() and rb.final("x")[0].tolist() == want_x.tolist()
    if save_every == 1:
        assert want_x[:, 0].tolist() == [1.0, 0.0]  # x(1) = x(0) + dt v(0)
    serial = S.simulate_system(g, m, q, x0[0], np.zeros_like(x0[0]), **kw)
    monkeypatch.setattr(S, "CSR_MIN_NODES", 1)
    threaded = S.simulate_system(g, m, q, x0[0], np.zeros_like(x0[0]), **kw)
    for r in (serial, threaded):
        assert int(r["last_index"]) == li[0] and float(r["time"][-1]) == t_last
        assert np.array_equal(r.final("x"), want_x) and np.array_equal(r.final("v"), want_v)
        assert not np.isnan(r["x"].values).any()


def _unstable_agreeing(**kw):
    # f = +x (Ax_1_1 = 1): the node states grow like e^t while the edge states converge
    m = resolve_model("linear", {"Ax_1_1": 1.0}, 1)
    x0, v0 = np.array([[1.0], [4.0], [-3.0]]), np.zeros((3, 1))
    return S.simulate_system(TRIANGLE, m, make_quantizer("none", 1.0), x0, v0, t_end=25.0,
                             dt=0.01, sigma=3.0, save_every=10, **kw)  # fmt: skip


def test_divergence_says_which_bound_was_exceeded():
    # the review's case: |z| falls from 8.5 to about 0.1, but |x| passes 1e8 near t = 19.6 s
    r = _unstable_agreeing()
    assert str(r["status"].values) == "diverged"
    assert 19.0 < float(r["stop_time"]) < 20.5
    reason = str(r["stop_reason"].values)
    assert "node state" in reason and "> max_state = 1e+08" in reason, reason
    assert float(r["z_norm"][0]) == pytest.approx(np.sqrt(9 + 49 + 16))  # x_e = (-3, 7, -4)
    assert float(r["z_norm"][-1]) < 0.5  # the agents agree
    assert "max_state" in r.ds.attrs["divergence_rule"]


def test_a_higher_threshold_lets_the_agreeing_run_finish():
    r = _unstable_agreeing(max_state=1e15)
    assert str(r["status"].values) == "ok" and str(r["stop_reason"].values) == ""
    assert float(r["time"][-1]) == 25.0 and float(r["z_norm"][-1]) < 0.01


def test_overflow_is_reported_as_non_finite():
    # threshold at the largest double: only an overflow to inf (then NaN) can stop the run
    m = resolve_model("linear", {"Ax_1_1": 1e6}, 1)
    x0 = np.array([[1.0], [2.0], [3.0]])
    for xs, vs in ((x0, np.zeros((3, 1))), (np.stack([x0, 0 * x0]), np.zeros((2, 3, 1)))):
        r = S.simulate_system(TRIANGLE, m, make_quantizer("uniform", 0.1), xs, vs, t_end=5.0,
                              dt=0.01, max_state=1.7976931348623157e308)  # fmt: skip
        reasons = np.atleast_1d(r["stop_reason"].values).tolist()
        assert reasons[0].startswith("non-finite node state"), reasons


def test_scenario_max_state_is_the_default_threshold():
    sc = load_scenario("paper-uniform").with_overrides(
        {"simulation.t_end": 30.0, "simulation.max_state": 5.0}
    )
    r = S.simulate(sc, sigma=0.05)  # as test_divergence_stops_with_status_time_and_agent
    assert str(r["status"].values) == "diverged" and r.ds.attrs["max_state"] == 5.0
    assert "> max_state = 5" in str(r["stop_reason"].values)
    rb = S.simulate_batch(sc, sigma=[0.05, 0.05])
    assert rb["status"].values.tolist() == ["diverged", "diverged"]
    assert S.simulate(sc, sigma=0.05, max_state=1e8).ok  # an explicit max_state wins


def _same_structure(a, b):
    """``a.identical(b)``, and the same variable order, wrappers, dtypes and indexes."""
    assert a.identical(b)
    assert list(a.variables) == list(b.variables) and list(a.coords) == list(b.coords)
    assert list(a.dims) == list(b.dims)
    for k in a.variables:
        va, vb = a.variables[k], b.variables[k]
        assert (type(va), type(va._data), va.dtype) == (type(vb), type(vb._data), vb.dtype), k
    assert list(a.xindexes) == list(b.xindexes)
    for k in a.xindexes:
        ia, ib = a.xindexes[k], b.xindexes[k]
        assert type(ia) is type(ib) and ia.equals(ib), k
        assert (ia.index.dtype, ia.coord_dtype) == (ib.index.dtype, ib.coord_dtype), k


@pytest.mark.parametrize(
    "kw",
    [
        {},
        {"delta": [0.5, 1.0]},
        {"method": "events"},
    ],
    ids=["single", "batch", "events"],
)
def test_the_direct_dataset_equals_the_public_constructors(monkeypatch, kw):
    # build_dataset skips xr.Dataset's merge through private xarray API; the public
    # constructor is the reference (and the fallback where that API changes)
    import edgeagree.simulation.result as R

    sc = load_scenario("paper-uniform").with_overrides(
        {"simulation.t_end": 0.5, "simulation.method": kw.get("method", "rk4")}
    )
    if "delta" in kw:
        x0, v0 = sc.initial_state()
        run = lambda: S.simulate_batch(sc, x0=[x0, x0], v0=[v0, v0], delta=kw["delta"]).ds  # noqa: E731
    else:
        run = lambda: S.simulate(sc).ds  # noqa: E731

    def refuse(*args, **kwargs):
        raise AssertionError("build_dataset called the public constructor")

    assert R._direct_available()
    with monkeypatch.context() as m:
        m.setattr(xr.Dataset, "__init__", refuse)
        direct = run()
    again = run()  # shares the small indexes, not the variables
    direct["agent"].attrs["long_name"] = "changed"
    assert again["agent"].attrs["long_name"] == "agent (node label)"
    monkeypatch.setattr(R, "_direct_available", lambda: False)
    _same_structure(again, run())


def test_the_direct_dataset_is_refused_where_xarray_changed(monkeypatch):
    # build_dataset falls back to the public constructor when the private API it uses is
    # missing or has another signature (xarray may change it in any release)
    import edgeagree.simulation.result as R

    check = R._direct_available.__wrapped__  # the cached answer is left alone
    assert check() is True
    other = classmethod(lambda cls, variables, coord_names, attrs=None: None)
    monkeypatch.setattr(xr.Dataset, "_construct_direct", other)
    assert check() is False
    monkeypatch.delattr(xr.Dataset, "_construct_direct")
    assert check() is False


def test_the_dask_stand_in_is_not_installed_where_xarray_changed(monkeypatch):
    from xarray.namedarray import pycompat

    from edgeagree._xarray import defer_dask_array

    monkeypatch.setattr(pycompat, "_cached_duck_array_modules", None)
    assert defer_dask_array() is False
    monkeypatch.delattr(pycompat, "DuckArrayModule")
    monkeypatch.setattr(pycompat, "_cached_duck_array_modules", {})
    assert defer_dask_array() is False


def test_a_batch_keeps_each_quantizer_s_own_step_bits():
    # equal quantizers that are not the same object are read one by one: "none" with
    # delta 0.0 and -0.0 compare equal, and the shared-value shortcut gave [0.0, 0.0]
    from edgeagree.models import resolve_model
    from edgeagree.quantizers import make_quantizer

    g = load_scenario("paper-uniform").digraph()
    qs = [make_quantizer("none", 0.0), make_quantizer("none", -0.0)]
    x0 = np.zeros((2, g.num_nodes, 3))
    r = S.simulate_system(g, resolve_model("chua", {}, 3), qs, x0, x0, t_end=0.02, dt=0.01)
    assert np.signbit(r["delta"].values).tolist() == [False, True]
