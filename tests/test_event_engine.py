"""The event-driven engine behind the simulation interface (``simulation.method = "events"``):
the same dataset as the fixed-step engine, the event log, batches, netCDF, the CLI, sweeps."""

from __future__ import annotations

import json
from pathlib import Path

import numpy as np
import pytest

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


def test_the_event_log_round_trips_through_netcdf(tmp_path: Path):
    res = ea.simulate(_events(t_end=30.0))
    path = tmp_path / "run.nc"
    res.to_netcdf(path)
    back = ea.load_result(path).ds
    for var in ("event_time", "event_kind", "event_edge", "x", "sliding_channels"):
        np.testing.assert_array_equal(back[var].values, res.ds[var].values)
    assert back.attrs["engine"] == "events"


def test_the_logarithmic_quantizer_runs_to_agreement():
    sc = ea.load_scenario("paper-logarithmic").with_overrides(
        {"simulation.method": "events", "simulation.t_end": 20.0, "simulation.save_every": 100}
    )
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
