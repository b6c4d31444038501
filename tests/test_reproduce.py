"""Tests of ``edgeagree reproduce`` (the quick variant): numbers, determinism, safe output."""

from __future__ import annotations

import json
from pathlib import Path

import pytest

from edgeagree.cli import main
from edgeagree.errors import ConfigError
from edgeagree.reproduction import ReproduceConfig, build_report, reproduce

#: one worker runs the module, so its module-scoped fixtures run once (``--dist loadgroup``)
pytestmark = pytest.mark.xdist_group("reproduce")

#: the determinism and failure tests run this three times: without the event-engine Table 1 and
#: the conservatism map (their LMI bisections and boundary sweep), which quick_out covers once
TINY = ReproduceConfig.quick(
    runs=3, t_end=40.0, rate_runs=2, delta_l_sweep=(0.01, 0.3), deltas=(0.1, 1.0, 3.0),
    events=False, conservatism=False,
)  # fmt: skip


@pytest.fixture(scope="module")
def quick_out(tmp_path_factory: pytest.TempPathFactory) -> Path:
    out = tmp_path_factory.mktemp("rq") / "out"
    assert main(["reproduce", "--quick", "--out", str(out)]) == 0
    return out


def test_files(quick_out: Path) -> None:
    names = {p.name for p in quick_out.iterdir()}
    for stem in (
        "fig1_graph",
        "fig2_states",
        "fig3_states",
        "fig4_decay",
        "table1_error",
        "rates_delta_l",
    ):
        assert {f"{stem}.png", f"{stem}.pdf"} <= names
    assert {"summary.json", "report.md", "report.html", "table1.csv"} <= names
    assert not any(p.name.startswith(".") for p in quick_out.parent.iterdir())


def test_theory_values_exact(quick_out: Path) -> None:
    s = json.loads((quick_out / "summary.json").read_text())
    pc = s["theory"]["paper_checks"]
    # Sec. 4.2 of the paper: delta_l < 0.0301 and pi = 0.5387 at delta_l = 0.01
    assert pc["delta_l_max_printed_computed"] == pytest.approx(0.030065, abs=1e-6)
    assert pc["pi_printed_computed"] == pytest.approx(0.538717, abs=1e-6)
    assert pc["delta_l_max_matches"] and pc["pi_matches"] and pc["sigma_admissible"]
    assert s["setup"]["L_hat_e"]["equal_to_printed_precision"]
    assert s["setup"]["L_hat_O"]["equal_to_printed_precision"]
    # the corrected estimate decays at half the printed rate (docs/errata.md)
    f4 = s["fig4"]
    assert f4["corrected"]["rate"] == pytest.approx(f4["printed"]["rate"] / 2, rel=1e-12)
    assert f4["printed"]["holds_along_trajectory"] and f4["corrected"]["holds_along_trajectory"]
    # computed Chua constant differs from the published one (Sec. 4)
    assert s["theory"]["xi_computed"][1] == pytest.approx(0.0206765, abs=1e-6)


def test_simulated_trends(quick_out: Path) -> None:
    s = json.loads((quick_out / "summary.json").read_text())
    rows = s["table1"]["rows"]
    assert [r["delta_u"] for r in rows] == [0.01, 0.1, 1.0, 2.0, 3.0]
    means = [r["error"]["mean"] for r in rows]
    assert means == sorted(means)  # error grows with delta_u
    assert means[0] < 0.05 * means[-1]  # and tends to zero
    assert all(r["diverged"] == 0 for r in rows)
    # the uniform radius bounds hold on every run (tail max of |z_T| below the radius)
    assert all(r["all_definitions"]["z_T:tail_max"]["q95"] < r["radius_printed"] for r in rows)
    assert s["trends"]["error_goes_to_zero"]
    rates = s["rates"]["rows"]
    assert all(r["measured_rate"]["mean"] > 0.1 for r in rates)  # exponential decay


def test_report_numbers_come_from_summary(quick_out: Path) -> None:
    s = json.loads((quick_out / "summary.json").read_text())
    doc = build_report(s)
    assert (quick_out / "report.md").read_text() == doc.to_markdown()
    md = (quick_out / "report.md").read_text()
    assert "0.5387" in md and "0.03006" in md
    html = (quick_out / "report.html").read_text()
    assert "data:image/png;base64," in html and 'src="fig' not in html
    csv_rows = (quick_out / "table1.csv").read_text().splitlines()
    assert len(csv_rows) == 6
    assert csv_rows[1].startswith("0.01,0.005,")


def test_existing_folder_not_overwritten(quick_out: Path, capsys) -> None:
    before = (quick_out / "summary.json").read_bytes()
    assert main(["reproduce", "--quick", "--out", str(quick_out)]) == 2
    err = capsys.readouterr().err
    assert "exists; pass --force" in err
    assert err.count("\n") == 1  # no blank line from the progress bar
    assert (quick_out / "summary.json").read_bytes() == before


def test_deterministic_and_force(tmp_path: Path, monkeypatch) -> None:
    import edgeagree.reproduction.outputs as rp

    # figures are tested above; here only the numbers and the folder swap matter
    monkeypatch.setattr(rp, "write_figures", lambda folder, summary, series: None)
    monkeypatch.setattr(rp, "build_report", lambda s: _NoFigures(s))
    out = tmp_path / "o"
    reproduce(out, TINY)
    first = (out / "summary.json").read_bytes()
    (out / "stale.txt").write_text("from the old run")
    reproduce(out, TINY, force=True)
    assert (out / "summary.json").read_bytes() == first  # bit for bit, same seed
    assert not (out / "stale.txt").exists()  # replaced whole, not merged
    assert sorted(p.name for p in tmp_path.iterdir()) == ["o"]


class _NoFigures:
    def __init__(self, summary: dict) -> None:
        self.summary = summary

    def to_markdown(self) -> str:
        return json.dumps(self.summary)

    def to_html(self, folder: Path) -> str:
        return "<html></html>"


def test_failure_leaves_nothing(tmp_path: Path, monkeypatch) -> None:
    import edgeagree.reproduction.outputs as rp

    def boom(*args, **kwargs):
        raise RuntimeError("disk full")

    monkeypatch.setattr(rp, "write_figures", boom)
    out = tmp_path / "o"
    with pytest.raises(RuntimeError, match="disk full"):
        reproduce(out, TINY)
    assert list(tmp_path.iterdir()) == []


@pytest.mark.parametrize(
    ("kwargs", "match"),
    [
        ({"runs": 0}, "runs: expected an integer >= 1"),
        ({"error_definition": "mean"}, "error_definition: expected one of"),
        ({"delta_l_sweep": (0.5, 1.5)}, r"delta_l_sweep: expected values in \(0, 1\)"),
        ({"t_end": -1.0}, "t_end: expected a positive finite number"),
    ],
)
def test_bad_config(kwargs, match) -> None:
    with pytest.raises(ConfigError, match=match):
        ReproduceConfig(**kwargs)


def test_cli_bad_error_definition(tmp_path: Path, capsys) -> None:
    assert main(["reproduce", "--quick", "--out", str(tmp_path / "x"), "--error", "z:avg"]) == 2
    err = capsys.readouterr().err
    assert "error_definition: expected one of" in err and err.count("\n") == 1


def test_missing_parent_is_refused(tmp_path: Path, capsys) -> None:
    out = tmp_path / "no" / "such" / "out"
    assert main(["reproduce", "--quick", "--out", str(out)]) == 2
    err = capsys.readouterr().err
    assert "does not exist; create it first" in err
    assert err.count("\n") == 1
    assert not (tmp_path / "no").exists()


def test_quick_report_says_table1_has_not_settled(quick_out: Path) -> None:
    s = json.loads((quick_out / "summary.json").read_text())
    md = (quick_out / "report.md").read_text()
    assert s["table1"]["t_end"] == 200.0
    assert "over 200 s for Table 1, 120 s for the figures" in md
    if not s["table1"]["settled"]:
        assert "Table 1 has not settled at this horizon" in md
    dist = s["table1"]["distance_to_paper"]
    assert set(dist) == {"dt", "dt/2"}
    assert all(v is None or v >= 0 for v in dist.values())


def test_monte_carlo_runs_follow_the_one_seeding_rule() -> None:
    # run r of Table 1 has the seed cfg.seed + r: `edgeagree simulate paper-uniform --seed S`
    # (same horizon, step and quantizer) reruns it, and gives the same error
    import numpy as np

    from edgeagree.metrics import steady_state_error
    from edgeagree.reproduction import compute_summary
    from edgeagree.scenario import load_scenario
    from edgeagree.simulation import simulate

    cfg = ReproduceConfig.quick(
        runs=2, seed=7, table1_t_end=40.0, t_end=40.0, checkpoints=(20.0, 40.0), deltas=(1.0,),
        delta_l_sweep=(0.01,), rate_runs=1, refinement_runs=1,
    )  # fmt: skip
    summary, _ = compute_summary(cfg)
    sc = load_scenario("paper-uniform").with_overrides(
        {"simulation.t_end": 40.0, "simulation.save_every": cfg.save_every}
    )
    errors = []
    for seed in (7, 8):
        ds = simulate(sc, delta=1.0, seed=seed).ds
        errors.append(steady_state_error(np.asarray(ds["time"]), np.asarray(ds["z_norm"])))
    row = summary["table1"]["rows"][0]
    assert row["error"]["n"] == 2
    assert row["error"]["mean"] == pytest.approx(float(np.mean(errors)), rel=1e-9)
    assert row["error"]["std"] == pytest.approx(float(np.std(errors, ddof=1)), rel=1e-9)


def test_computing_the_reproduction_does_not_import_matplotlib() -> None:
    # compute never imports plotting (STYLE.md, rule 11): only writing the figures draws them
    import subprocess
    import sys

    code = "import sys, edgeagree.reproduction; print('matplotlib' in sys.modules)"
    out = subprocess.run([sys.executable, "-c", code], capture_output=True, text=True, check=True)
    assert out.stdout.strip() == "False"


def test_terminal_summary_shows_both_table1_columns(quick_out: Path) -> None:
    """The digest printed at the end puts the event engine's continuous-time Table 1 beside
    the fixed-step one (the fixed step alone is about 100x off the printed row at small
    ``delta_u``, a property of the step), and says which is which."""
    from rich.console import Console

    from edgeagree.cli.reproduce import print_summary

    s = json.loads((quick_out / "summary.json").read_text())
    con = Console(record=True, width=160)
    print_summary(s, "out", con)
    text = con.export_text()
    assert "continuous time" in text and "fixed step" in text
    for r in s["table1_limit"]["rows"]:
        assert f"{r['error']['mean']:.4g}" in text
    for r in s["table1"]["rows"]:
        assert f"{r['error']['mean']:.4g}" in text
    # without the event engine, only the fixed-step column, and the line says why
    s.pop("table1_limit")
    con = Console(record=True, width=160)
    print_summary(s, "out", con)
    text = con.export_text()
    assert "continuous time" not in text and "--no-events" in text
