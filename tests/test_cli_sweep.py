"""In-process tests of ``edgeagree sweep``: outputs, resume, and one-line errors (status 2)."""

from __future__ import annotations

import json
from importlib import resources
from pathlib import Path

import pandas as pd
import pytest

from edgeagree.cli import main


def run(capsys: pytest.CaptureFixture[str], *args: str) -> tuple[int, str, str]:
    code = main(list(args))
    out, err = capsys.readouterr()
    return code, out, err


@pytest.fixture
def short(tmp_path: Path) -> str:
    """The paper's uniform scenario with a 2 s horizon."""
    text = resources.files("edgeagree.scenarios").joinpath("paper-uniform.toml").read_text()
    path = tmp_path / "short.toml"
    path.write_text(text.replace("t_end = 300.0", "t_end = 2.0"))
    return str(path)


def test_sweep_writes_the_results(capsys, short: str, tmp_path: Path) -> None:
    out = tmp_path / "o"
    code, text, err = run(
        capsys, "sweep", short, "--grid", "quantizer.delta=0.5,2", "--grid",
        "protocol.sigma=1.6:2.0:2", "--seeds", "2", "--out", str(out),
        "--scheduler", "synchronous", "--no-progress",
    )  # fmt: skip
    assert code == 0, err
    assert "8 runs in" in text and "runs.csv" in text
    for name in ("runs.parquet", "runs.csv", "summary.csv", "results.nc", "manifest.jsonl"):
        assert (out / name).is_file()
    assert len(list(out.glob("plot_ss_z_tail_mean_vs_quantizer_delta*.png"))) == 1
    runs = pd.read_csv(out / "runs.csv")
    assert sorted(set(runs["quantizer_delta"])) == [0.5, 2.0]
    assert sorted(set(runs["protocol_sigma"])) == [1.6, 2.0]
    # a resume of a finished sweep computes nothing
    code, text, _ = run(
        capsys, "sweep", short, "--grid", "quantizer.delta=0.5,2", "--grid",
        "protocol.sigma=1.6:2.0:2", "--seeds", "2", "--out", str(out),
        "--scheduler", "synchronous", "--no-progress", "--resume",
    )  # fmt: skip
    assert code == 0 and "(0 computed, 1 reused)" in text


def test_sweep_counts_are_pluralised(capsys, short: str, tmp_path: Path) -> None:
    """One run in one chunk is said so (it said "1 runs in 1 chunks")."""
    code, text, err = run(
        capsys, "sweep", short, "--grid", "quantizer.delta=1", "--out", str(tmp_path / "o"),
        "--scheduler", "synchronous", "--no-plots",
    )  # fmt: skip
    assert code == 0, err
    assert "sweep: 1 run in 1 chunk (1 computed, 0 reused)" in text, text
    assert "edgeagree sweep: 1 run on synchronous" in err, err


def test_sweep_json(capsys, short: str, tmp_path: Path) -> None:
    code, text, _ = run(
        capsys, "sweep", short, "--grid", "quantizer.delta=1", "--seeds", "2",
        "--out", str(tmp_path / "o"), "--scheduler", "synchronous", "--json", "--no-plots",
    )  # fmt: skip
    assert code == 0
    rows = json.loads(text)
    assert len(rows) == 1 and rows[0]["n_runs"] == 2 and rows[0]["quantizer_delta"] == 1.0


@pytest.mark.parametrize(
    ("args", "match"),
    [
        (["--grid", "quantizer.step=1"], "quantizer.step: unknown grid field"),
        (["--grid", "quantizer.kind=1"], "grid axes must be numeric"),
        (["--grid", "quantizer.delta="], "the grid axis has no values"),
        (["--seeds", "200000"], "more than the limit of 100000; confirm with --yes"),
        (["--scheduler", "tcp://127.0.0.1:1", "--workers", "2"], "--scheduler or --workers"),
        (["--scheduler", "localhost"], "expected a Dask scheduler address"),
        (["--metric", "nope"], "unknown metric 'nope'"),
    ],
)
def test_bad_input_is_one_line_and_status_2(
    capsys, short: str, tmp_path: Path, args: list[str], match: str
) -> None:
    code, _, err = run(capsys, "sweep", short, "--out", str(tmp_path / "o"), *args)
    assert code == 2
    assert err.count("\n") == 1 and err.startswith("edgeagree: error:") and match in err
    assert not (tmp_path / "o").exists()


# ============================================================================ review fixes
def test_messages_name_options_not_parameters(capsys, short: str, tmp_path: Path) -> None:
    out = tmp_path / "o"
    code, _, err = run(capsys, "sweep", short, "--out", str(out), "--metric", "nosuch")
    assert code == 2 and "metric: unknown metric 'nosuch'" in err and "metric: metric:" not in err
    code, _, err = run(capsys, "sweep", short, "--out", str(out), "--grid",
                       "quantizer.delta=0.5,2", "--max-runs", "1")  # fmt: skip
    assert code == 2 and "--max-runs: the sweep has 2 runs" in err
    assert "confirm with --yes" in err and "yes=True" not in err
    base = ["sweep", short, "--grid", "quantizer.delta=1", "--out", str(out),
            "--scheduler", "synchronous", "--no-progress", "--no-plots"]  # fmt: skip
    assert run(capsys, *base)[0] == 0
    code, _, err = run(capsys, *base)
    assert code == 2 and "complete it with --resume" in err and "resume=True" not in err


@pytest.mark.parametrize("exists", [False, True])
def test_resume_of_a_stored_sweep_needs_one(capsys, tmp_path: Path, exists: bool) -> None:
    """`sweep --resume --out OUT` (the arguments read from OUT/sweep.json) without a sweep in
    OUT: the option names and the command that starts one (it said "out: ... run without
    resume", the Python parameter's words, and "holds no sweep.json" of a missing folder)."""
    out = tmp_path / "o"
    if exists:
        out.mkdir()
    code, _, err = run(capsys, "sweep", "--resume", "--out", str(out))
    what = "holds no sweep.json" if exists else "is not there"
    assert code == 2 and err.count("\n") == 1, err
    assert err == (
        f"edgeagree: error: --out: nothing to resume in {out}: it {what}; start the sweep with "
        f"'edgeagree sweep SCENARIO --grid FIELD=VALUES --out {out}' (without --resume)\n"
    )
    assert out.exists() == exists


def test_resume_needs_a_stored_sweep(capsys, short: str, tmp_path: Path) -> None:
    empty = tmp_path / "empty"
    empty.mkdir()
    code, _, err = run(capsys, "sweep", short, "--grid", "quantizer.delta=1", "--out", str(empty),
                       "--scheduler", "synchronous", "--resume")  # fmt: skip
    assert code == 2 and err.count("\n") == 1
    assert "--resume: nothing to resume in" in err and "run without --resume" in err
    assert list(empty.iterdir()) == []


def test_table_shows_both_radii_untruncated(capsys, short: str, tmp_path: Path) -> None:
    code, text, err = run(
        capsys, "sweep", short, "--grid", "quantizer.delta=0.5,2", "--grid",
        "protocol.sigma=1.7", "--grid", "initial.high=3", "--seeds", "1",
        "--out", str(tmp_path / "o"), "--scheduler", "synchronous", "--no-progress", "--no-plots",
    )  # fmt: skip
    assert code == 0, err
    # stdout is not a terminal here: every header and cell in full, one line per row
    for word in ("quantizer_delta", "protocol_sigma", "initial_high", "printed radius",
                 "corrected bound", "paper-uniform"):  # fmt: skip
        assert word in text, word
    assert "…" not in text and "quantiz…" not in text
    flat = " ".join(text.split())
    assert "not a valid bound (errata E3, https://edgeagree.readthedocs.io/errata/)" in flat
    # the default metric is on |z|: the footnote says these bounds are ||R^T|| times the radius
    # on |z_T| that `edgeagree analyze` prints (it read as if they were analyze's figures)
    assert "bounds on |z| (the radius on |z_T| that edgeagree analyze prints, times" in flat
    summary = pd.read_csv(tmp_path / "o" / "summary.csv")
    row = next(ln for ln in text.splitlines() if "paper-uniform" in ln and " 2 " in ln)
    assert f"{summary['bound_z'].iloc[1]:.4g}" in row
    assert f"{summary['bound_z_corrected'].iloc[1]:.4g}" in row


def test_set_overrides_every_scenario_of_the_sweep(tmp_path) -> None:
    from importlib import resources

    import pandas as pd

    from edgeagree.cli import main
    from edgeagree.scenario import load_scenario

    text = resources.files("edgeagree.scenarios").joinpath("paper-uniform.toml").read_text()
    assert "t_end = 300.0" in text
    path = tmp_path / "short.toml"
    path.write_text(text.replace("t_end = 300.0", "t_end = 5.0"))
    assert load_scenario(path).simulation.t_end == 5.0
    common = [
        "--grid",
        "quantizer.delta=0.5",
        "--seeds",
        "2",
        "--scheduler",
        "synchronous",
        "--no-plots",
        "--no-progress",
    ]
    assert (
        main(
            [
                "sweep",
                "paper-uniform",
                "--set",
                "simulation.t_end=5",
                *common,
                "--out",
                str(tmp_path / "a"),
            ]
        )
        == 0
    )
    assert main(["sweep", str(path), *common, "--out", str(tmp_path / "b")]) == 0
    a = pd.read_csv(tmp_path / "a" / "runs.csv")
    b = pd.read_csv(tmp_path / "b" / "runs.csv")
    assert len(a) == len(b) == 2
    assert list(a["ss_z_final"]) == list(b["ss_z_final"])  # the override took effect


def test_set_errors_are_one_line(tmp_path, capsys) -> None:
    from edgeagree.cli import main

    for setting, match in (
        ("nothing", "--set: expected FIELD=VALUE"),
        ("simulation.tend=2", "no field 'tend' in simulation"),
        ("simulation.t_end=0.001", "expected t_end >= dt"),
    ):
        code = main(
            [
                "sweep",
                "paper-uniform",
                "--grid",
                "quantizer.delta=0.5",
                "--set",
                setting,
                "--out",
                str(tmp_path / "x"),
            ]
        )
        err = capsys.readouterr().err
        assert code == 2
        assert match in err
        assert err.count("\n") == 1
