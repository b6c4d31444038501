"""Tests of edgeagree.sweep: grid parsing, run identity, seeds, chunking, persistence, resume.

Most tests use a stand-in runner (``fake_runner``, below) with a closed-form "trajectory"
``|z(t)| = |x0| e^{-sigma t} + delta``, so every metric is known by hand and a sweep takes
milliseconds; the batched kernel itself is used in ``test_real_kernel_*`` and in
``tests/test_sweep_dask.py``.
"""

from __future__ import annotations

import json
import math
from pathlib import Path
from typing import Any

import numpy as np
import pandas as pd
import pytest
import xarray as xr

from edgeagree.errors import ConfigError, UnknownChoiceError
from edgeagree.scenario import load_scenario
from edgeagree.sweep import (
    GridAxis,
    SweepStore,
    check_metric,
    compute_chunk,
    parse_axis,
    parse_values,
    plan_sweep,
    run_seed,
    run_sweep,
)

T = np.linspace(0.0, 10.0, 51)
CALLS: list[int] = []


def fake_runner(sc: Any, x0: Any, v0: Any, delta: Any, sigma: Any) -> xr.Dataset:
    """``|z| = |x0| e^{-sigma t} + delta``, ``|z_T| = |z| / 2``; diverged when delta > 5."""
    CALLS.append(len(delta))
    amp = np.linalg.norm(x0.reshape(len(x0), -1), axis=1)
    z = amp[:, None] * np.exp(-sigma[:, None] * T) + delta[:, None]
    status = np.where(delta > 5, "diverged", "ok")
    return xr.Dataset(
        {
            "z_norm": (("run", "time"), z),
            "z_T_norm": (("run", "time"), z / 2),
            "status": (("run",), status),
        },
        coords={"time": T},
    )


class Boom(RuntimeError):
    """Stands for the driver dying mid-sweep."""


def dying_runner_after(n: int) -> Any:
    def runner(*args: Any) -> xr.Dataset:
        if len(CALLS) >= n:
            raise Boom("driver killed")
        return fake_runner(*args)

    return runner


@pytest.fixture
def sc() -> Any:
    return load_scenario("paper-uniform").with_overrides({"simulation.t_end": 1.0})


GRID = ["quantizer.delta=0.1,1,6", "protocol.sigma=1.6:2.0:2"]


def sweep(sc: Any, out: Path, **kw: Any) -> Any:
    kw.setdefault("scheduler", "synchronous")
    return run_sweep(sc, kw.pop("grid", GRID), kw.pop("seeds", 5), out, **kw)


@pytest.fixture(autouse=True)
def _reset_calls() -> None:
    CALLS.clear()


# ============================================================================ grid
def test_linspace_and_lists() -> None:
    assert parse_values("1.6:2.4:5") == (1.6, 1.8, 2.0, 2.2, 2.4)  # numpy.linspace
    assert parse_values("0.01,0.1,1,2,3") == (0.01, 0.1, 1.0, 2.0, 3.0)  # Table 1's delta_u
    assert parse_axis(("protocol.sigma", [2.0])) == GridAxis("protocol.sigma", (2.0,))


@pytest.mark.parametrize(
    ("spec", "match"),
    [
        ("quantizer.delta=", r"quantizer.delta: the grid axis has no values"),
        ("quantizer.delta=1,x", r"quantizer.delta: expected comma-separated numbers"),
        ("quantizer.delta=1:2:0", r"expected comma-separated numbers or 'start:stop:count'"),
        ("quantizer.delta=1,1", r"values must be distinct"),
        ("quantizer.delta", r"grid: expected FIELD=VALUES"),
        ("quantizer.delta=1,nan", r"expected finite numbers"),
    ],
)
def test_bad_axis_specs(spec: str, match: str) -> None:
    with pytest.raises(ConfigError, match=match):
        parse_axis(spec)


def test_unknown_field_lists_valid_ones(sc: Any, tmp_path: Path) -> None:
    with pytest.raises(
        ConfigError, match=r"quantizer.step: unknown grid field.*\['delta', 'eta', 'kind'\]"
    ):
        sweep(sc, tmp_path / "o", grid=["quantizer.step=1,2"])
    assert not (tmp_path / "o").exists()  # nothing ran


def test_non_numeric_field_is_refused(sc: Any, tmp_path: Path) -> None:
    with pytest.raises(ConfigError, match=r"quantizer.kind: grid axes must be numeric.*'uniform'"):
        sweep(sc, tmp_path / "o", grid=["quantizer.kind=1,2"])


def test_integer_field_takes_integers_only(sc: Any) -> None:
    plan = plan_sweep(sc, ["simulation.save_every=1,2"], 1)
    assert plan.axes[0].values == (1, 2) and isinstance(plan.axes[0].values[0], int)
    with pytest.raises(ConfigError, match=r"simulation.save_every.*integer field"):
        plan_sweep(sc, ["simulation.save_every=1.5"], 1)


def test_value_rejected_by_the_scenario_before_running(sc: Any, tmp_path: Path) -> None:
    with pytest.raises(ConfigError, match=r"quantizer.delta: value -1.0 is rejected"):
        sweep(sc, tmp_path / "o", grid=["quantizer.delta=1,-1"])
    assert CALLS == [] and not (tmp_path / "o").exists()


def test_too_many_runs_needs_yes(sc: Any, tmp_path: Path) -> None:
    with pytest.raises(ConfigError, match=r"max_runs: the sweep has 30 runs, more than .* 29"):
        sweep(sc, tmp_path / "o", max_runs=29, runner=fake_runner)
    assert CALLS == []
    res = sweep(sc, tmp_path / "o", max_runs=29, yes=True, runner=fake_runner)
    assert len(res.runs) == 30  # 3 deltas x 2 sigmas x 5 seeds


def test_bad_counts_and_names(sc: Any, tmp_path: Path) -> None:
    with pytest.raises(ConfigError, match=r"seeds: expected an integer >= 1, got 0"):
        plan_sweep(sc, GRID, 0)
    with pytest.raises(ConfigError, match=r"chunk_size: expected an integer >= 1, got 0"):
        plan_sweep(sc, GRID, 2, chunk_size=0)
    with pytest.raises(UnknownChoiceError, match=r"metric: unknown metric 'error'.*'ss_z_final'"):
        check_metric("error")
    with pytest.raises(ConfigError, match=r"each field may be one axis only"):
        plan_sweep(sc, ["quantizer.delta=1", "quantizer.delta=2"], 1)


# ============================================================================ identity, seeds
def test_run_identity_does_not_depend_on_chunking(sc: Any) -> None:
    a = plan_sweep(sc, GRID, 5, chunk_size=3)
    b = plan_sweep(sc, GRID, 5, chunk_size=64)
    assert a.runs["run_id"].tolist() == b.runs["run_id"].tolist()
    assert a.runs["run_id"].is_unique and len(a.runs) == 30
    # runs differing only in delta/sigma are batched together: one group, 30 runs
    assert [c.size for c in b.chunks] == [30]
    assert sum(c.size for c in a.chunks) == 30 and len(a.chunks) == 10


def test_run_identity_depends_on_content(sc: Any) -> None:
    base = plan_sweep(sc, ["quantizer.delta=1"], 2).runs["run_id"].tolist()
    other = sc.with_overrides({"initial.seed": 1})
    assert plan_sweep(other, ["quantizer.delta=1"], 2).runs["run_id"].tolist() != base
    # the same point reached as an override or as the scenario's own value: same identity
    direct = sc.with_overrides({"quantizer.delta": 1.0})
    assert plan_sweep(direct, [], 2).runs["run_id"].tolist() == base


def test_initial_states_come_from_the_one_seeding_rule(sc: Any) -> None:
    plan = plan_sweep(sc, GRID, 3)
    task = plan.chunks[0]
    seen: dict[str, Any] = {}

    def spy(sc_: Any, x0: Any, v0: Any, delta: Any, sigma: Any) -> Any:
        seen.update(x0=x0, v0=v0, delta=delta)
        return fake_runner(sc_, x0, v0, delta, sigma)

    compute_chunk(task, spy)
    # run s = 2 of a point draws with seed initial.seed + 2: x0 then v0 from default_rng(seed)
    assert plan.runs["seed"].tolist()[:3] == [sc.initial.seed + s for s in range(3)]
    rng = np.random.default_rng(sc.initial.seed + 2)
    x_expected = rng.uniform(-3.0, 3.0, (5, 3))
    v_expected = rng.uniform(-3.0, 3.0, (5, 3))
    np.testing.assert_array_equal(seen["x0"][2], x_expected)  # run (point 0, seed 2)
    np.testing.assert_array_equal(seen["v0"][2], v_expected)
    # common random numbers: seed 2 of point 1 (delta = 0.1, sigma = 2.0) starts there too
    np.testing.assert_array_equal(seen["x0"][3 + 2], x_expected)
    assert seen["delta"].tolist()[:6] == [0.1, 0.1, 0.1, 0.1, 0.1, 0.1]


def test_independent_streams_differ_between_points(sc: Any) -> None:
    plan = plan_sweep(sc, GRID, 2, streams="independent")
    seeds = plan.chunks[0].seeds
    assert len(set(seeds)) == len(seeds)  # (point 0, s = 0, 1), (point 1, s = 0, 1): all differ
    assert all(0 <= s < 2**60 for s in seeds)
    assert seeds == tuple(plan.runs["seed"][: len(seeds)])
    digest = plan.points["point_digest"][0]
    # the documented rule: the first 15 hex digits of sha256("edgeagree-seed/<digest>/<s>")
    import hashlib

    text = f"edgeagree-seed/{digest}/1".encode()
    assert seeds[1] == int(hashlib.sha256(text).hexdigest()[:15], 16)
    assert run_seed(0, 3) == 3 and run_seed(5, 3) == 8
    again = plan_sweep(sc, GRID, 2, streams="independent")
    assert again.runs["seed"].tolist() == plan.runs["seed"].tolist()  # deterministic


# ============================================================================ results
def test_metrics_hand_worked_and_diverged_recorded(sc: Any, tmp_path: Path) -> None:
    res = sweep(sc, tmp_path / "o", runner=fake_runner)
    runs = res.runs
    row = runs.iloc[0]
    # |z(10)| = |x0| e^{-16} + 0.1 for sigma = 1.6, delta = 0.1
    assert row["ss_z_final"] == pytest.approx(0.1, abs=1e-5)
    assert row["final_zT"] == pytest.approx(row["final_z"] / 2, rel=1e-15)
    assert row["decay_rate_zT"] > 0
    div = res.diverged
    assert len(div) == 10 and set(div["quantizer_delta"]) == {6.0}  # delta = 6 > 5
    assert set(div["seed_index"]) == set(range(5))
    summ = res.summary.set_index(["quantizer_delta", "protocol_sigma"])
    assert summ.loc[(6.0, 2.0), "fraction_diverged"] == 1.0
    assert summ.loc[(1.0, 2.0), "fraction_diverged"] == 0.0
    vals = runs.query("quantizer_delta == 1 and protocol_sigma == 2")["ss_z_tail_mean"]
    assert summ.loc[(1.0, 2.0), "ss_z_tail_mean_median"] == pytest.approx(np.median(vals))
    assert summ.loc[(1.0, 2.0), "ss_z_tail_mean_q95"] == pytest.approx(np.quantile(vals, 0.95))


def test_output_files_agree(sc: Any, tmp_path: Path) -> None:
    res = sweep(sc, tmp_path / "o", runner=fake_runner)
    out = tmp_path / "o"
    parquet = pd.read_parquet(out / "runs.parquet")
    csv = pd.read_csv(out / "runs.csv")
    pd.testing.assert_frame_equal(parquet, res.runs)
    np.testing.assert_allclose(csv["ss_z_tail_mean"], parquet["ss_z_tail_mean"], rtol=1e-14)
    with xr.open_dataset(out / "results.nc", engine="h5netcdf") as ds:
        assert dict(ds.sizes) == {
            "scenario": 1,
            "quantizer_delta": 3,
            "protocol_sigma": 2,
            "seed_index": 5,
        }
        assert ds["quantizer_delta"].attrs["field"] == "quantizer.delta"
        sel = {"scenario": "paper-uniform", "quantizer_delta": 1.0, "protocol_sigma": 2.0}
        v = float(ds["ss_z_final"].sel({**sel, "seed_index": 3}))
    expected = res.runs.query("quantizer_delta == 1 and protocol_sigma == 2 and seed_index == 3")
    assert v == expected["ss_z_final"].item()
    assert len(pd.read_csv(out / "summary.csv")) == 6


def test_results_do_not_depend_on_chunk_size(sc: Any, tmp_path: Path) -> None:
    a = sweep(sc, tmp_path / "a", runner=fake_runner, chunk_size=4)
    b = sweep(sc, tmp_path / "b", runner=fake_runner, chunk_size=30)
    pd.testing.assert_frame_equal(a.runs.drop(columns="chunk"), b.runs.drop(columns="chunk"))


def test_several_scenarios_are_swept_together(sc: Any, tmp_path: Path) -> None:
    other = sc.with_overrides({"name": "other", "graph.weights": [1.0, 1.0, 1.0, 1.0, 1.0]})
    res = sweep([sc, other], tmp_path / "o", runner=fake_runner, seeds=2)
    assert res.runs.groupby("scenario").size().to_dict() == {"other": 12, "paper-uniform": 12}
    with pytest.raises(ConfigError, match=r"scenario names must be distinct"):
        plan_sweep([sc, sc], GRID, 1)


def test_trajectories_are_thinned(sc: Any, tmp_path: Path) -> None:
    res = sweep(sc, tmp_path / "o", runner=fake_runner, save_trajectories=10)
    files = sorted((tmp_path / "o" / "trajectories").glob("*.nc"))
    assert len(files) == res.chunks_total
    with xr.open_dataset(files[0], engine="h5netcdf") as ds:
        assert ds.sizes["time"] == 9  # 51 samples, every 6th: ceil(51 / 10) = 6
        assert set(ds["run"].values) <= set(res.runs["run_id"])


# ============================================================================ persistence
def _kill_after(sc: Any, out: Path, n: int, **kw: Any) -> None:
    with pytest.raises(Boom):
        sweep(sc, out, runner=dying_runner_after(n), chunk_size=4, **kw)


def test_resume_completes_with_nothing_recomputed(sc: Any, tmp_path: Path) -> None:
    ref = sweep(sc, tmp_path / "ref", runner=fake_runner, chunk_size=4)
    CALLS.clear()
    _kill_after(sc, tmp_path / "o", 3)
    stored = SweepStore(tmp_path / "o").manifest()
    assert len(stored) == 3
    CALLS.clear()
    res = sweep(sc, tmp_path / "o", runner=fake_runner, resume=True)  # chunk size read back
    assert res.chunks_computed == len(CALLS) == ref.chunks_total - 3
    assert res.chunks_reused == 3
    pd.testing.assert_frame_equal(res.runs, ref.runs)
    CALLS.clear()
    again = sweep(sc, tmp_path / "o", runner=fake_runner, resume=True)
    assert CALLS == [] and again.chunks_computed == 0


def test_ctrl_c_says_what_is_stored_and_resume_completes(sc: Any, tmp_path: Path) -> None:
    """A KeyboardInterrupt in the fourth chunk: `SweepInterrupted` (still a
    KeyboardInterrupt) counts the three chunks stored, and resume computes the others."""
    from edgeagree.sweep import SweepInterrupted

    def interrupted_runner(*args: Any) -> xr.Dataset:
        if len(CALLS) >= 3:
            raise KeyboardInterrupt
        return fake_runner(*args)

    CALLS.clear()
    with pytest.raises(SweepInterrupted) as info:
        sweep(sc, tmp_path / "o", runner=interrupted_runner, chunk_size=4)
    exc = info.value
    assert isinstance(exc, KeyboardInterrupt)
    total = -(-30 // 4)  # 6 points x 5 seeds, in chunks of 4 runs
    assert (exc.chunks_kept, exc.chunks_total, exc.runs_kept, exc.runs_total) == (3, total, 12, 30)
    assert str(exc) == (
        f"sweep interrupted: 3 of {total} chunks (12 of 30 runs) stored in {tmp_path / 'o'}; "
        "complete it with resume=True"
    )
    assert exc.cli_message.endswith(f"edgeagree sweep --resume --out {tmp_path / 'o'}")
    assert len(SweepStore(tmp_path / "o").manifest()) == 3
    res = sweep(sc, tmp_path / "o", runner=fake_runner, resume=True)
    assert (res.chunks_reused, res.chunks_computed) == (3, total - 3)


def test_corrupt_and_missing_chunks_are_recomputed(sc: Any, tmp_path: Path) -> None:
    ref = sweep(sc, tmp_path / "ref", runner=fake_runner, chunk_size=4)
    out = tmp_path / "o"
    sweep(sc, out, runner=fake_runner, chunk_size=4)
    chunks = sorted((out / "chunks").glob("*.parquet"))
    data = chunks[0].read_bytes()
    chunks[0].write_bytes(data[: len(data) // 2])  # truncated
    raw = bytearray(chunks[1].read_bytes())
    raw[len(raw) // 2] ^= 0xFF  # one flipped byte, same length
    chunks[1].write_bytes(bytes(raw))
    chunks[2].unlink()  # missing
    with open(out / "manifest.jsonl", "a") as fh:
        fh.write('{"chunk": "torn')  # a driver killed mid-line
    CALLS.clear()
    res = sweep(sc, out, runner=fake_runner, resume=True)
    assert res.chunks_computed == len(CALLS) == 3
    pd.testing.assert_frame_equal(res.runs, ref.runs)


def test_manifest_entries_carry_the_checksum(sc: Any, tmp_path: Path) -> None:
    sweep(sc, tmp_path / "o", runner=fake_runner, chunk_size=8)
    import hashlib

    for line in (tmp_path / "o" / "manifest.jsonl").read_text().splitlines():
        entry = json.loads(line)
        digest = hashlib.sha256((tmp_path / "o" / entry["file"]).read_bytes()).hexdigest()
        assert digest == entry["sha256"]
    assert not list((tmp_path / "o" / "chunks").glob(".tmp-*"))


def test_folder_guards(sc: Any, tmp_path: Path) -> None:
    out = tmp_path / "o"
    sweep(sc, out, runner=fake_runner, chunk_size=4)
    with pytest.raises(ConfigError, match=r"out: .* already holds a sweep; pass resume=True"):
        sweep(sc, out, runner=fake_runner)
    with pytest.raises(
        ConfigError, match=r"out: .*holds a different sweep \(differs in \['grid'\]\)"
    ):
        sweep(sc, out, runner=fake_runner, resume=True, grid=["quantizer.delta=1"])
    with pytest.raises(ConfigError, match=r"chunk_size: .* started with chunk size 4, got 5"):
        sweep(sc, out, runner=fake_runner, resume=True, chunk_size=5)


# ============================================================================ execution
def test_unreachable_scheduler_fails_before_running(sc: Any, tmp_path: Path) -> None:
    import socket

    with socket.socket() as s:  # a port nobody listens on
        s.bind(("127.0.0.1", 0))
        port = s.getsockname()[1]
    with pytest.raises(ConfigError, match=r"scheduler: cannot reach the Dask scheduler"):
        sweep(sc, tmp_path / "o", scheduler=f"tcp://127.0.0.1:{port}", connect_timeout=1.0)
    with pytest.raises(ConfigError, match=r"scheduler: expected a Dask scheduler address"):
        sweep(sc, tmp_path / "o", scheduler="127.0.0.1:8786")
    assert not (tmp_path / "o").exists()


def test_a_sweep_run_is_rerun_bit_for_bit_by_simulate(tmp_path: Path) -> None:
    """``edgeagree simulate SCENARIO --seed S`` with the run's grid values reruns the run."""
    from edgeagree.metrics import METRICS, metrics_from_result
    from edgeagree.simulation import simulate

    sc = load_scenario("paper-uniform").with_overrides({"simulation.t_end": 2.0})
    grid = ["quantizer.delta=0.5,2", "protocol.sigma=1.8,2.2"]
    res = run_sweep(sc, grid, 3, tmp_path / "o", scheduler="synchronous", chunk_size=5,
                    save_trajectories=10**6)  # fmt: skip
    row = res.runs.iloc[7]  # delta = 2, sigma = 1.8, seed index 1: the 3rd run of a chunk of 5
    assert (row["quantizer_delta"], row["protocol_sigma"], row["seed_index"]) == (2.0, 1.8, 1)
    assert row["seed"] == sc.initial.seed + 1
    point = sc.with_overrides({"quantizer.delta": 2.0, "protocol.sigma": 1.8})
    one = simulate(point, seed=int(row["seed"]))
    traj = tmp_path / "o" / "trajectories" / f"{row['chunk']}.nc"
    with xr.open_dataset(traj, engine="h5netcdf") as ds:
        stored = ds.sel(run=row["run_id"])
        for var in ("x", "v"):  # the whole trajectory, bit for bit
            np.testing.assert_array_equal(stored[var].values, one[var].values)
    mine = metrics_from_result(one)
    # the norms are summed run by run, so a run in a batch of 5 has the bits it has alone
    for key in METRICS:
        assert np.array_equal(np.asarray(mine[key]).ravel(), [row[key]], equal_nan=True), key
    # a point swept alone, one run per chunk: the same bits
    alone = run_sweep(point, [], 2, tmp_path / "a", scheduler="synchronous", chunk_size=1)
    solo = alone.runs.iloc[1]
    assert solo["seed"] == row["seed"]
    for key in METRICS:
        assert np.array_equal(np.asarray(mine[key]).ravel(), [solo[key]], equal_nan=True), key


def test_importing_the_sweep_leaves_matplotlib_out() -> None:
    import subprocess
    import sys

    code = "import sys, edgeagree.sweep; print('matplotlib' in sys.modules)"
    out = subprocess.run([sys.executable, "-c", code], capture_output=True, text=True, check=True)
    assert out.stdout.strip() == "False"


def test_local_dask_cluster_gives_the_same_results(sc: Any, tmp_path: Path) -> None:
    ref = sweep(sc, tmp_path / "ref", runner=fake_runner, chunk_size=4)
    res = sweep(sc, tmp_path / "o", runner=fake_runner, chunk_size=4, scheduler=None,
                workers=2, processes=False)  # fmt: skip
    assert res.executor.startswith("local Dask cluster (2 worker threads")
    pd.testing.assert_frame_equal(res.runs, ref.runs)


def test_real_kernel_batched_equals_one_by_one(tmp_path: Path) -> None:
    sc = load_scenario("paper-uniform").with_overrides({"simulation.t_end": 2.0})
    grid = ["quantizer.delta=0.5,2"]
    a = run_sweep(sc, grid, 3, tmp_path / "a", scheduler="synchronous", chunk_size=6)
    b = run_sweep(sc, grid, 3, tmp_path / "b", scheduler="synchronous", chunk_size=1)
    assert a.chunks_total == 1 and b.chunks_total == 6
    pd.testing.assert_frame_equal(a.runs.drop(columns="chunk"), b.runs.drop(columns="chunk"))
    assert not a.runs["diverged"].any()
    # the bound of Theorem 1 (1) grows linearly with delta_u (Eq. (uccond))
    s = a.summary.set_index("quantizer_delta")
    assert s.loc[2.0, "bound_zT"] == pytest.approx(4 * s.loc[0.5, "bound_zT"], rel=1e-12)


def test_edge_list_scenarios_travel_as_data(tmp_path: Path) -> None:
    csv = tmp_path / "edges.csv"
    csv.write_text("tail,head,weight\n1,2,0.12\n2,3,0.24\n3,4,0.44\n3,5,0.43\n5,1,0.09\n")
    data = load_scenario("paper-uniform").to_dict()
    data["graph"] = {"edge_list": str(csv), "spanning_tree": [1, 2, 3, 4]}
    data["simulation"]["t_end"] = 1.0
    from edgeagree.scenario import scenario_from_dict

    plan = plan_sweep(scenario_from_dict(data), ["quantizer.delta=1"], 2)
    csv.unlink()  # a remote worker has no such file: the task carries the edges inline
    out = compute_chunk(plan.chunks[0], fake_runner)
    assert plan.chunks[0].scenario["graph"]["edges"][4] == [5, 1]
    assert out.table["run_id"].tolist() == plan.runs["run_id"].tolist()


def test_progress_bar_reports_runs_and_rate(sc: Any, tmp_path: Path, capsys) -> None:
    sweep(sc, tmp_path / "o", runner=fake_runner, progress=True, chunk_size=10)
    err = capsys.readouterr().err
    assert "edgeagree sweep: 30 runs on synchronous" in err
    assert "30/30" in err and "runs/s" in err


def test_plot_draws_median_bands_and_bound(sc: Any, tmp_path: Path) -> None:
    from matplotlib.figure import Figure

    from edgeagree.plots.sweep import plot_metric, plot_sweep

    res = sweep(sc, tmp_path / "o", runner=fake_runner)
    assert not any(p.suffix in (".png", ".pdf") for p in res.files)  # the sweep draws nothing
    files = plot_sweep(res.summary, "quantizer_delta", "ss_z_tail_mean", res.out,
                       field="quantizer.delta")  # fmt: skip
    assert sorted(p.name for p in files) == [
        "plot_ss_z_tail_mean_vs_quantizer_delta.pdf", "plot_ss_z_tail_mean_vs_quantizer_delta.png",
    ]  # fmt: skip
    first = {p.name: p.read_bytes() for p in files}
    again = plot_sweep(res.summary, "quantizer_delta", "ss_z_tail_mean", tmp_path,
                       field="quantizer.delta")  # fmt: skip
    assert {p.name: p.read_bytes() for p in again} == first  # no dates: the same bytes
    fig = Figure()
    ax = fig.add_subplot()
    plot_metric(ax, res.summary, "quantizer_delta", "ss_zT_tail_max", "protocol_sigma")
    labels = [line.get_label() for line in ax.get_lines()]
    # the printed radius is labelled as such (docs/errata.md, E3), the corrected bound beside
    assert labels.count("Eq. (uccond) as printed (not a bound, errata E3)") == 1
    assert labels.count("Theorem 1 bound, corrected") == 1
    assert not any(lb == "Theorem 1 bound (Eq. uccond)" for lb in labels)
    assert ax.get_ylabel() == "steady-state $|z_T|$ (max over the tail)"  # mathtext
    assert ax.get_xscale() == "log"  # quantizer.delta = 0.1, 1, 6: positive, over a decade
    medians = [ln for ln in ax.get_lines() if ln.get_label().startswith("protocol_sigma")]
    assert len(medians) == 2  # one line per sigma
    s = res.summary[res.summary["protocol_sigma"] == 1.6].sort_values("quantizer_delta")
    np.testing.assert_allclose(medians[0].get_ydata(), s["ss_zT_tail_max_median"])
    bound = next(ln for ln in ax.get_lines() if ln.get_linestyle() == "--")
    np.testing.assert_allclose(bound.get_ydata(), s["bound_zT"])
    corrected = next(ln for ln in ax.get_lines() if ln.get_label() == "Theorem 1 bound, corrected")
    # at sigma = 1.6 the corrected hypotheses fail (sigma < 1.61029): drawn for sigma = 2 only
    assert s["bound_zT_corrected"].isna().all()
    s2 = res.summary[res.summary["protocol_sigma"] == 2.0].sort_values("quantizer_delta")
    np.testing.assert_allclose(corrected.get_ydata(), s2["bound_zT_corrected"])


# ============================================================================ review fixes
def test_a_single_string_is_one_axis(sc: Any, tmp_path: Path) -> None:
    # it used to be iterated character by character ("got 'q'")
    for grid in ("quantizer.delta=0.1,1", ("quantizer.delta", [0.1, 1.0]),
                 GridAxis("quantizer.delta", (0.1, 1.0))):  # fmt: skip
        plan = plan_sweep(sc, grid, 2)
        assert [(a.field, a.values) for a in plan.axes] == [("quantizer.delta", (0.1, 1.0))]
    res = sweep(sc, tmp_path / "o", runner=fake_runner, grid="quantizer.delta=0.1,1", seeds=2)
    assert sorted(set(res.runs["quantizer_delta"])) == [0.1, 1.0] and len(res.runs) == 4
    # two strings are still two axes
    assert len(plan_sweep(sc, ("quantizer.delta=0.1", "protocol.sigma=2"), 1).axes) == 2


def test_resume_of_a_folder_without_a_sweep_is_an_error(sc: Any, tmp_path: Path) -> None:
    with pytest.raises(ConfigError, match=r"resume: nothing to resume in .*is not there"):
        sweep(sc, tmp_path / "new", runner=fake_runner, resume=True)
    assert not (tmp_path / "new").exists()
    (tmp_path / "empty").mkdir()
    with pytest.raises(ConfigError, match=r"nothing to resume .*holds no sweep\.json; run without"):
        sweep(sc, tmp_path / "empty", runner=fake_runner, resume=True)
    assert list((tmp_path / "empty").iterdir()) == []


def test_python_messages_name_parameters(sc: Any, tmp_path: Path) -> None:
    with pytest.raises(ConfigError, match=r"max_runs: .*confirm with yes=True") as exc:
        sweep(sc, tmp_path / "o", runner=fake_runner, max_runs=2)
    assert "--" not in str(exc.value)
    # the command line's phrasing travels with it
    assert "confirm with --yes, raise --max-runs" in exc.value.cli_message  # type: ignore[attr-defined]
    with pytest.raises(UnknownChoiceError) as exc2:
        check_metric("nosuch")
    assert str(exc2.value).startswith("metric: unknown metric 'nosuch'")
    assert str(exc2.value).count("metric:") == 1


def test_theorem_bounds_need_a_proven_xi(tmp_path: Path, monkeypatch: Any) -> None:
    from edgeagree.sweep import theorem_bounds

    (tmp_path / "review_agents4.py").write_text(
        "import numpy as np\n\ndef pend(x, v, t):\n    return -0.02 * np.sin(x) - 0.01 * v\n"
    )
    monkeypatch.syspath_prepend(str(tmp_path))
    base = load_scenario("paper-uniform")
    est = base.with_overrides(
        {"agents.model": "review_agents4:pend", "agents.params": {}, "agents.lipschitz": None}
    )
    assert all(math.isnan(v) for v in theorem_bounds(est).values())
    given = est.with_overrides({"agents.lipschitz": [0.02, 0.01]})
    assert all(v > 0 for v in theorem_bounds(given).values())


def test_log_tables_are_built_once_where_the_whole_sweep_pays_for_them(
    tmp_path: Path, monkeypatch: pytest.MonkeyPatch
) -> None:
    from edgeagree.kernels import logcells
    from edgeagree.sweep.run import _log_evaluations, prepare_log_tables

    monkeypatch.setenv(logcells.CACHE_ENV, str(tmp_path))
    d = 0.0357  # no other test builds this step's tables
    plan = plan_sweep("paper-logarithmic", {"quantizer.delta": [d]}, 20, chunk_size=4)
    per_run = _log_evaluations(plan.chunks[0].scenario)
    assert per_run == 2 * 5 * 3 * 4 * 30_000  # edges, dim, RK4 stages, steps of the paper run
    # one chunk of 4 runs would not build them, the 20 runs of the sweep do
    assert not logcells.worth_building(d, 4 * per_run)
    assert prepare_log_tables(plan.chunks) == [d]
    assert logcells._on_disk(d)  # where the chunks' processes find them
    # other quantizers, the event engine and user models make no table evaluations
    uni = plan_sweep("paper-uniform", {"quantizer.delta": [0.1]}, 20, chunk_size=4)
    assert _log_evaluations(uni.chunks[0].scenario) == 0.0
    assert prepare_log_tables(uni.chunks) == []
    ev = json.loads(json.dumps(plan.chunks[0].scenario))
    ev["simulation"]["method"] = "events"
    assert _log_evaluations(ev) == 0.0
    ev["simulation"]["method"] = "rk4"
    ev["agents"]["model"] = "mymodels:f"
    assert _log_evaluations(ev) == 0.0
    ev["agents"]["model"] = "chua"
    ev["simulation"]["sample_period"] = 0.1
    assert _log_evaluations(ev) == 2 * 5 * 3 * 3000
