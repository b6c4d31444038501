"""The ``edgeagree simulate`` command, in process (click.testing.CliRunner and main())."""

from __future__ import annotations

import numpy as np
from click.testing import CliRunner

from edgeagree.cli import cli, main
from edgeagree.simulation import load_result, simulate


def test_simulate_writes_netcdf_and_prints_a_summary(tmp_path):
    out = tmp_path / "run.nc"
    res = CliRunner().invoke(
        cli,
        ["simulate", "paper-uniform", "--out", str(out), "--t-end", "5", "--delta", "0.5",
         "--sigma", "2", "--seed", "3", "--save-every", "50", "--no-progress"],
    )  # fmt: skip
    assert res.exit_code == 0, res.output
    assert "final |z|" in res.output and "status" in res.output and "ok" in res.output
    back = load_result(str(out))
    assert float(back["delta"]) == 0.5 and float(back["sigma"]) == 2.0
    assert np.allclose(back["time"].values, np.arange(0, 5.01, 0.5))
    same = simulate("paper-uniform", t_end=5.0, delta=0.5, sigma=2.0, seed=3, save_every=50)
    assert np.array_equal(back["x"].values, same["x"].values)


def test_progress_chunks_give_the_same_result(tmp_path):
    out = tmp_path / "p.nc"
    res = CliRunner().invoke(cli, ["simulate", "paper-logarithmic", "--out", str(out),
                                   "--t-end", "3", "--save-every", "7"])  # fmt: skip
    assert res.exit_code == 0, res.output
    same = simulate("paper-logarithmic", t_end=3.0, save_every=7)
    assert np.array_equal(load_result(str(out))["v"].values, same["v"].values)


def test_bad_override_is_one_line_and_status_2(tmp_path, capsys):
    code = main(["simulate", "paper-uniform", "--out", str(tmp_path / "x.nc"), "--dt", "-1"])
    err = capsys.readouterr().err
    assert code == 2 and err.count("\n") == 1 and "simulation.dt" in err


def test_unwritable_output_is_status_2(tmp_path, capsys):
    code = main(["simulate", "paper-uniform", "--out", str(tmp_path / "no" / "x.nc"),
                 "--t-end", "1", "--no-progress"])  # fmt: skip
    assert code == 2 and "error" in capsys.readouterr().err


def test_a_stopped_run_says_what_was_exceeded_and_how_to_continue(tmp_path):
    # sigma = 0.05: the positions leave |x| <= 5 (as test_divergence_stops_with_status_...)
    args = ["simulate", "paper-uniform", "--t-end", "30", "--sigma", "0.05", "--no-progress"]
    res = CliRunner().invoke(cli, [*args, "--out", str(tmp_path / "a.nc"), "--max-state", "5"])
    assert res.exit_code == 0, res.output
    assert "diverged: node state magnitude" in res.output and "max_state = 5" in res.output
    assert "--max-state" in res.output
    back = load_result(str(tmp_path / "a.nc"))
    assert str(back["stop_reason"].values).startswith("node state magnitude")
    assert back.ds.attrs["max_state"] == 5.0
    res = CliRunner().invoke(cli, [*args, "--out", str(tmp_path / "b.nc")])  # default 1e8
    assert res.exit_code == 0 and "diverged" not in res.output and "hint" not in res.output
