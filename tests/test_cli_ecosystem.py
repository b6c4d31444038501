"""The command line for scripts: ``--json`` summaries, ``--check`` exit statuses, paths,
``sweep --resume`` from ``sweep.json`` alone, and the documentation site cited as a URL."""

from __future__ import annotations

import json
import math
from importlib import resources
from pathlib import Path

import click
import pytest
from click.testing import CliRunner

from edgeagree.cli import cli, main
from edgeagree.simulation import load_result

DOCS = "https://edgeagree.readthedocs.io/"


def run(capsys: pytest.CaptureFixture[str], *args: str) -> tuple[int, str, str]:
    code = main(list(args))
    out, err = capsys.readouterr()
    return code, out, err


def test_simulate_json_is_strict_and_matches_the_file(capsys, tmp_path: Path) -> None:
    out = tmp_path / "r.nc"
    code, text, _ = run(capsys, "simulate", "paper-uniform", "--out", str(out), "--t-end", "1",
                        "--no-progress", "--json", "--check")  # fmt: skip
    assert code == 0
    d = json.loads(text, parse_constant=lambda c: pytest.fail(f"non-strict JSON {c}"))
    back = load_result(out)
    assert d["status"] == "ok" and d["output"] == str(out)
    assert d["final_z"] == float(back["z_norm"][-1])
    assert d["stop_time"] is None or math.isfinite(d["stop_time"])  # NaN became null


def test_simulate_check_exits_1_when_the_run_diverged(tmp_path: Path) -> None:
    args = ["simulate", "paper-uniform", "--t-end", "30", "--sigma", "0.05", "--no-progress",
            "--max-state", "5", "--out", str(tmp_path / "a.nc")]  # fmt: skip
    assert CliRunner().invoke(cli, args).exit_code == 0  # without --check: a result
    res = CliRunner().invoke(cli, [*args, "--force", "--check"])
    assert res.exit_code == 1 and "--check: the run stopped (diverged)" in res.output


def test_simulate_out_is_a_path_option() -> None:
    opt = next(p for p in cli.commands["simulate"].params if p.name == "out")
    assert isinstance(opt.type, click.Path)
    res = CliRunner().invoke(cli, ["simulate", "paper-uniform", "--out", "."])
    assert res.exit_code == 2 and "is a directory" in res.output


def test_analyze_check_exits_1_when_the_certificate_fails(capsys) -> None:
    code, _, err = run(capsys, "analyze", "paper-uniform", "--sigma", "1.2", "--check")
    assert code == 1 and "--check: the corrected certificate fails" in err
    code, _, _ = run(capsys, "analyze", "paper-uniform", "--check")
    assert code == 0


def test_sweep_resume_reads_grid_seeds_and_overrides_from_sweep_json(capsys, tmp_path) -> None:
    text = resources.files("edgeagree.scenarios").joinpath("paper-uniform.toml").read_text()
    short = tmp_path / "short.toml"
    short.write_text(text.replace("t_end = 300.0", "t_end = 2.0"))
    out = str(tmp_path / "o")
    first = ("sweep", str(short), "--grid", "quantizer.delta=0.5,2", "--seeds", "2",
             "--set", "protocol.sigma=1.9", "--out", out, "--scheduler", "synchronous",
             "--no-progress", "--no-plots")  # fmt: skip
    code, _, err = run(capsys, *first)
    assert code == 0, err
    code, text, err = run(capsys, "sweep", "--resume", "--out", out, "--scheduler",
                          "synchronous", "--no-progress", "--no-plots")  # fmt: skip
    assert code == 0, err
    assert "4 runs in" in text and "(0 computed, 1 reused)" in text
    code, _, err = run(capsys, "sweep", "--out", out)
    assert code == 2 and "SCENARIO" in err


def test_cli_cites_the_documentation_site(capsys) -> None:
    code, text, _ = run(capsys, "--help")
    assert code == 0 and DOCS + "errata/" in " ".join(text.split())
    assert "docs/errata.md" not in text and "_EDGEAGREE_COMPLETE" in text
