"""In-process tests of ``edgeagree analyze`` and ``edgeagree design``.

Reference figures: Sec. 4.2 of the paper (``delta_l < 0.0301``, ``pi = 0.5387`` at
``delta_l = 0.01``) and docs/errata.md (corrected ``delta_l`` max ``0.020239``).
"""

from __future__ import annotations

import json

import pytest

from edgeagree.cli import main

REQUIRED = {
    "sigma", "sigma_min", "xi", "xi_source", "lambda_min_Q", "norm_P", "norm_P_LT1", "norm_RT",
    "stability_margin", "feasible", "delta_l_max",
}  # fmt: skip


def run(capsys: pytest.CaptureFixture[str], *args: str) -> tuple[int, str, str]:
    code = main(list(args))
    out, err = capsys.readouterr()
    return code, out, err


def test_analyze_json_logarithmic(capsys):
    code, out, _ = run(capsys, "analyze", "paper-logarithmic", "--json", "--delta-l", "0.01")
    assert code == 0
    d = json.loads(out)
    keys = REQUIRED | {"pi", "decay_rate", "convergence_time"}
    assert keys <= d.keys() and keys <= d["corrected"].keys()
    assert round(d["delta_l_max"], 4) == 0.0301  # Sec. 4.2
    assert round(d["pi"], 4) == 0.5387  # Sec. 4.2
    assert d["feasible"] is True
    assert d["corrected"]["delta_l_max"] == pytest.approx(0.020239, abs=1e-6)
    assert d["xi_source"] == "scenario (published)"
    assert d["corrected"]["xi_source"] == "computed exactly"


def test_analyze_json_uniform_with_overrides(capsys):
    code, out, _ = run(capsys, "analyze", "paper-uniform", "--json", "--delta", "0.5")
    assert code == 0
    d = json.loads(out)
    assert REQUIRED | {"uniform_radius"} <= d.keys()
    assert "pi" not in d
    code, out2, _ = run(capsys, "analyze", "paper-uniform", "--json", "--delta", "1.0")
    # Eq. (uccond) is linear in delta_u
    assert json.loads(out2)["uniform_radius"] == pytest.approx(2 * d["uniform_radius"])
    code, out3, _ = run(capsys, "analyze", "paper-uniform", "--json", "--sigma", "1.2")
    assert json.loads(out3)["feasible"] is False


def test_analyze_table_says_which_lyapunov_equation(capsys):
    code, out, _ = run(capsys, "analyze", "paper-logarithmic")
    assert code == 0
    out = " ".join(out.split())  # rich wraps to the terminal width
    assert "no positive definite solution" in out
    assert "+I" in out
    assert "scenario (published)" in out and "computed exactly" in out


def test_analyze_infeasible_table_names_condition(capsys):
    code, out, _ = run(capsys, "analyze", "paper-uniform", "--sigma", "1.2")
    assert code == 0
    out = " ".join(out.split())
    assert "Q positive definite" in out and "short by" in out


@pytest.mark.parametrize(
    ("args", "match"),
    [
        (("--sigma", "-1"), "protocol.sigma"),
        (("--delta-l", "1.5"), "delta_l: expected"),
    ],
)
def test_analyze_bad_input_one_line_exit_2(capsys, args, match):
    code, _, err = run(capsys, "analyze", "paper-uniform", *args)
    assert code == 2
    assert match in err and err.count("\n") == 1 and "Traceback" not in err


def test_design_json(capsys):
    code, out, _ = run(capsys, "design", "paper-logarithmic", "--json")
    assert code == 0
    d = json.loads(out)
    assert set(d) == {"printed", "corrected"}
    assert d["corrected"]["smallest_sigma"]["feasible"] is True
    assert d["corrected"]["max_pi"]["sigma"] > d["corrected"]["smallest_sigma"]["sigma"]


def test_design_table_and_coarse_delta_l(capsys):
    code, out, _ = run(capsys, "design", "paper-logarithmic", "--delta-l", "0.05")
    assert code == 0
    out = " ".join(out.split())
    assert "too coarse" in out
