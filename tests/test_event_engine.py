"""The event-driven engine behind the simulation interface (``simulation.method = "events"``):
the same dataset as the fixed-step engine, the event log, batches, netCDF, the CLI, sweeps."""

from __future__ import annotations

import json
from pathlib import Path

import numpy as np
import pytest
from hypothesis import given, settings
from hypothesis import strategies as st

import edgeagree as ea
from edgeagree.cli import main
from edgeagree.simulation.events import integrate_events
from edgeagree.sweep import run_sweep

#: The initial state of issue 13 (what paper-uniform draws with seed 0).
X0 = np.array(ea.load_scenario("paper-uniform").initial_state(0)[0])
V0 = np.array(ea.load_scenario("paper-uniform").initial_state(0)[1])


def _events(t_end: float = 300.0, **over: object) -> ea.Scenario:
    base = {"simulation.method": "events", "simulation.t_end": t_end, "simulation.save_every": 100}
    return ea.load_scenario("paper-uniform").with_overrides({**base, **over})


def test_the_dataset_is_the_engine_s_run_at_the_save_times():
    sc = _events()
    res = ea.simulate(sc)
    ds = res.ds
    assert ds.attrs["engine"] == "events" and ds.attrs["method"] == "events"
    assert str(ds["status"].values) == "ok"
    np.testing.assert_array_equal(ds["time"].values, np.arange(0, 301, 1.0))
    g, m = sc.digraph(), sc.model()
    s = 1.64
    direct = integrate_events(g, m, sc.make_quantizer(), X0, V0, alpha=s**2, beta=s**3,
                              t_save=ds["time"].values, event_tol=(1e-10, 1e-10))  # fmt: skip
    assert np.array_equal(ds["x"].values, direct.x) and np.array_equal(ds["v"].values, direct.v)
    # issue 13: the velocities slide on v_e = 0 and the positions freeze
    xe = ds["x_e_norm"].values
    assert abs(xe[20] - 1.5737) < 1e-3 and abs(xe[300] - xe[20]) < 1e-9
    assert float(ds["sliding_fraction"]) > 0.9
    assert int(ds["sliding_channels"].values[-1]) == 15  # every v_e channel of 5 edges x 3
    kinds = dict(zip(ds["event_kind_name"].values, ds["event_count"].values, strict=True))
    assert kinds["slide_start"] >= 15 and kinds["crossing"] > 0
    assert ds["event_time"].size == sum(kinds.values())
    assert np.all(np.diff(ds["event_time"].values) >= 0)


def test_a_batch_equals_single_runs_bit_for_bit():
    sc = _events(t_end=40.0)
    batch = ea.simulate_batch(sc, seeds=[0, 4], delta=[1.0, 0.5])
    for b, (seed, delta) in enumerate(((0, 1.0), (4, 0.5))):
        one = ea.simulate(sc, seed=seed, delta=delta)
        assert np.array_equal(batch.ds["x"].values[b], one.ds["x"].values)
        owned = batch.ds["event_run"].values == b
        assert np.array_equal(batch.ds["event_time"].values[owned], one.ds["event_time"].values)


def test_a_batch_in_worker_processes_is_the_same_bit_for_bit():
    sc = _events(t_end=10.0)
    seeds, deltas = [0, 4, 7], [1.0, 0.5, 3.0]
    here = ea.simulate_batch(sc, seeds=seeds, delta=deltas).ds
    seen: list[float] = []
    pooled = ea.simulate_batch(
        sc.with_overrides({"simulation.workers": 2}), seeds=seeds, delta=deltas,
        progress=seen.append,
    ).ds  # fmt: skip
    for var in ("x", "v", "event_time", "event_run", "event_kind", "sliding_channels"):
        np.testing.assert_array_equal(pooled[var].values, here[var].values)
    assert seen and seen[-1] == 1.0 and seen == sorted(seen)


def test_workers_is_validated_and_a_model_that_does_not_pickle_is_refused():
    from edgeagree.models import AgentModel
    from edgeagree.quantizers import make_quantizer
    from edgeagree.simulation.runs import simulate_system

    with pytest.raises(ea.ConfigError, match=r"simulation\.workers"):
        _events(t_end=5.0).with_overrides({"simulation.workers": 0})
    closure = AgentModel("local", 1, {}, -1, np.zeros(0), lambda x, v, t: 0.0 * v)
    g = ea.Digraph.from_edges([(0, 1), (1, 2), (2, 0)])
    x0 = np.array([[[1.0], [0.0], [-1.0]]] * 2)
    with pytest.raises(ea.ConfigError, match="does not pickle"):
        simulate_system(g, closure, make_quantizer("uniform", 0.5), x0, np.zeros_like(x0),
                        t_end=1.0, dt=0.01, method="events", workers=2)  # fmt: skip


def test_the_event_log_round_trips_through_netcdf(tmp_path: Path):
    res = ea.simulate(_events(t_end=30.0))
    path = tmp_path / "run.nc"
    res.to_netcdf(path)
    back = ea.load_result(path).ds
    for var in ("event_time", "event_kind", "event_edge", "x", "sliding_channels"):
        np.testing.assert_array_equal(back[var].values, res.ds[var].values)
    assert back.attrs["engine"] == "events"


def test_the_logarithmic_quantizer_runs_to_agreement():
    # delta_l = 0.3, not the scenario's 0.01: the map switches about lambda / delta times per
    # unit time and channel, so 0.01 means ~4e5 events in 20 s (minutes); 0.3 means ~1.4e4
    sc = ea.load_scenario("paper-logarithmic").with_overrides(
        {"simulation.method": "events", "simulation.t_end": 20.0, "simulation.save_every": 100,
         "quantizer.delta": 0.3}
    )  # fmt: skip
    ds = ea.simulate(sc).ds
    assert str(ds["status"].values) == "ok" and str(ds["stop_reason"].values) == ""
    assert ds["z_T_norm"].values[-1] < 0.1 * ds["z_T_norm"].values[0]
    # the logarithmic map is continuous at 0: no channel slides on v_e = 0
    on_zero = (ds["event_kind"].values == "slide_start") & (ds["event_where"].values == 0.0)
    assert not on_zero.any()


def test_cli_simulate_method_events_json(tmp_path: Path, capsys):
    out = tmp_path / "e.nc"
    code = main(["simulate", "paper-uniform", "--method", "events", "--t-end", "50",
                 "--out", str(out), "--json", "--no-progress"])  # fmt: skip
    assert code == 0
    summary = json.loads(capsys.readouterr().out)
    assert summary["status"] == "ok"
    assert ea.load_result(out).ds.attrs["engine"] == "events"


def test_a_sweep_runs_the_event_engine(tmp_path: Path):
    sc = _events(t_end=20.0)
    res = run_sweep(sc, ["quantizer.delta=0.5,1"], 2, tmp_path / "s", scheduler="synchronous")
    assert len(res.runs) == 4 and not res.runs["diverged"].any()
    one = ea.simulate(sc, seed=int(res.runs.iloc[3]["seed"]), delta=1.0)
    assert res.runs.iloc[3]["quantizer_delta"] == 1.0
    key = "ss_zT_tail_max"
    if key in res.runs:
        from edgeagree.metrics import metrics_from_result

        assert metrics_from_result(one)[key] == pytest.approx(res.runs.iloc[3][key], rel=0, abs=0)


# ------------------------------------------------------------- the logarithmic fine zone
def test_log_floor_is_validated_and_names_the_field():
    sc = ea.load_scenario("paper-logarithmic")
    g, m, q = sc.digraph(), sc.model(), sc.make_quantizer()
    for bad in (0.0, -1e-6, 1.0, 2.0, float("nan"), float("inf"), True, "1e-6"):
        with pytest.raises(ea.ConfigError, match="log_floor") as err:
            integrate_events(
                g,
                m,
                q,
                X0,
                V0,
                alpha=1.0,
                beta=1.0,
                t_save=[1.0],
                log_floor=bad,  # type: ignore[arg-type]
            )
        assert err.value.field == "log_floor"
    with pytest.raises(ea.ConfigError, match="log_floor"):
        sc.with_overrides({"simulation.log_floor": 2.0})


def test_the_fine_zone_is_the_only_difference_from_the_exact_map():
    """Outside |a| < r_0 the engine's cells give edgeagree.quantizers' logarithmic map (that
    of the fixed-step engines); inside, q(a) = a, within rel_bound |a| < rel_bound r_0 of it."""
    from edgeagree.quantizers import make_quantizer
    from edgeagree.simulation.events.cells import CellGrid

    rng = np.random.default_rng(3)
    for delta, floor in ((0.1, 1e-6), (1.0, 1e-4), (3.0, 1e-6)):
        q = make_quantizer("logarithmic", delta)
        grid = CellGrid("logarithmic", delta, 0.0, floor)
        r0 = float(np.exp(grid.k0 * delta))
        assert floor * np.exp(-delta) < r0 <= floor
        # outside the fine zone, away from the cell bounds (where the two logarithms may round
        # to different sides): the same level
        t = rng.uniform(grid.k0 + 0.01, 3.0 / delta, 2000)
        t = t[np.abs(t - np.round(t)) > 1e-6]
        a = np.exp(t * delta) * rng.choice([-1.0, 1.0], t.size)
        np.testing.assert_allclose(grid.quantize(a), q(a), rtol=1e-12)
        # inside: the identity, within the stated bound of the exact map
        a = rng.uniform(-r0, r0, 2000)
        a = a[np.abs(a) < r0]
        assert np.array_equal(grid.quantize(a), a)
        assert np.all(np.abs(grid.quantize(a) - q(a)) <= q.rel_bound * np.abs(a) * (1 + 1e-12))


def test_the_scenario_carries_log_floor_to_the_engine():
    sc = ea.load_scenario("paper-logarithmic").with_overrides(
        {"simulation.method": "events", "simulation.t_end": 2.0, "simulation.save_every": 100}
    )
    coarse = ea.simulate(sc.with_overrides({"simulation.log_floor": 1e-2})).ds
    fine = ea.simulate(sc).ds
    assert float(coarse.attrs["log_floor"]) == 1e-2 and float(fine.attrs["log_floor"]) == 1e-6
    # a larger fine zone: fewer cells near 0, so fewer crossings
    assert coarse["event_kind"].size < fine["event_kind"].size


@settings(deadline=None)  # the first example loads the compiled rows_of
@given(
    st.integers(1, 12),
    st.integers(2, 9),
    st.integers(0, 2**32 - 1),
    st.booleans(),
)
def test_switching_rows_compressed_from_their_pairs_equal_rows_of(rows, cols, seed, dense_row):
    # the compressed rows of G the scan uses: from its +-1 pairs, as rows_of(G) gives them;
    # a row with other entries (a sliding set's) has no pairs, and rows_of(G) is taken
    from edgeagree.simulation.events._roots import rows_of, rows_of_pairs, rows_pairs

    rng = np.random.default_rng(seed)
    G = np.zeros((rows, cols))
    for r in range(rows):
        j = rng.choice(cols, int(rng.integers(1, 3)), replace=False)
        G[r, j] = rng.choice([-1.0, 1.0], j.size)
    if dense_row:
        G[0] = rng.uniform(-2, 2, cols)
    pairs = rows_pairs(G)
    assert (pairs[0].shape[0] == rows) is not dense_row
    (ptr, col, val), (ptr0, col0, val0) = rows_of_pairs(G, pairs), rows_of(G)
    nnz = int(ptr0[-1])  # rows_of's column and value arrays hold rows x cols slots
    assert np.array_equal(ptr, ptr0) and ptr.dtype == ptr0.dtype
    assert np.array_equal(col[:nnz], col0[:nnz]) and col.dtype == np.int64
    assert np.array_equal(val[:nnz], val0[:nnz]) and val.dtype == np.float64


@pytest.mark.parametrize("bad", [np.inf, np.nan, 0.0, -1.0])
def test_integrate_events_refuses_a_max_state_that_is_not_positive_and_finite(bad):
    # the switching scans assume finite states: an infinite bound let inf reach them
    g = ea.Digraph.from_edges([(0, 1)])
    model = ea.resolve_model("double-integrator", {}, 1)
    with pytest.raises(ea.ConfigError, match="max_state"):
        integrate_events(g, model, ea.make_quantizer("uniform", 1.0), [[0.0], [1.0]],
                         [[0.0], [0.0]], alpha=0.5, beta=1.0, t_save=[1.0],
                         max_state=bad)  # fmt: skip
