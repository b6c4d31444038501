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


# ------------------------------------------------------------------ review fixes
DOUBLE_INTEGRATOR = """\
name = "di"
[graph]
edges = [[1, 2], [2, 3], [3, 4], [3, 5], [5, 1]]
weights = [0.12, 0.24, 0.44, 0.43, 0.09]
spanning_tree = [1, 2, 3, 4]
[agents]
dim = 3
model = "double-integrator"
[protocol]
sigma = 1.64
[quantizer]
kind = "logarithmic"
delta = 0.01
"""


def test_design_without_upper_end(capsys, tmp_path):
    # xi = 0: every sigma > sigma_min = 1.59176 is admissible; analyze --sigma 40 certifies
    path = tmp_path / "di.toml"
    path.write_text(DOUBLE_INTEGRATOR)
    code, out, _ = run(capsys, "design", str(path), "--json")
    assert code == 0
    iv = json.loads(out)["corrected"]["smallest_sigma"]["admissible_interval"]
    assert iv[0] == pytest.approx(1.5917622, abs=1e-6) and iv[1] is None
    code, out, _ = run(capsys, "design", str(path))
    out = " ".join(out.split())
    assert "(1.59176, inf)" in out and "31.8352" not in out and "no upper end" in out
    code, out, _ = run(capsys, "analyze", str(path), "--sigma", "40", "--json")
    assert json.loads(out)["corrected"]["stability_margin"] > 0


def test_design_help_and_rate_objective(capsys):
    code, out, _ = run(capsys, "--help")
    assert "largest pi, fastest decay" in " ".join(out.split())
    code, out, _ = run(capsys, "design", "paper-logarithmic", "--json")
    assert code == 0
    d = json.loads(out)
    # printed: the rate pi / lmax(P) peaks at 1.711, pi at 1.797 (corrected 1.850 / 1.965)
    assert round(d["printed"]["max_rate"]["sigma"], 3) == 1.711
    assert round(d["printed"]["max_pi"]["sigma"], 3) == 1.797
    assert round(d["corrected"]["max_rate"]["sigma"], 3) == 1.850
    assert "fastest certified decay" in d["corrected"]["max_rate"]["advice"]


@pytest.mark.parametrize(
    ("value", "match", "absent"),
    [
        ("0", "a relative bound must be positive", ">= 1"),
        ("-0.1", "a relative bound must be positive", ">= 1"),
        ("nan", "it is not a number", ">= 1"),
        ("1.5", "delta_l >= 1 may map", "must be positive"),
    ],
)
def test_delta_l_messages_match_the_value(capsys, value, match, absent):
    code, _, err = run(capsys, "analyze", "paper-logarithmic", "--delta-l", value)
    assert code == 2 and match in err and absent not in err


@pytest.mark.parametrize("command", ["analyze", "design"])
def test_huge_logarithmic_step_names_quantizer_delta(capsys, tmp_path, command):
    from importlib import resources

    text = resources.files("edgeagree.scenarios").joinpath("paper-logarithmic.toml").read_text()
    path = tmp_path / "coarse.toml"
    path.write_text(text.replace("delta = 0.01", "delta = 1500.0"))
    code, _, err = run(capsys, command, str(path))
    assert code == 2 and err.startswith(f"edgeagree: error: {path}: quantizer.delta:")
    assert "delta_u = 1500" in err and "delta_l: expected" not in err


def test_unsolvable_lyapunov_equation_is_exit_2(capsys, tmp_path):
    path = tmp_path / "huge.toml"
    path.write_text(
        DOUBLE_INTEGRATOR.replace("[[1, 2], [2, 3], [3, 4], [3, 5], [5, 1]]", "[[1, 2]]")
        .replace("[0.12, 0.24, 0.44, 0.43, 0.09]", "[1e308]")
        .replace("spanning_tree = [1, 2, 3, 4]\n", "")
    )
    code, out, err = run(capsys, "analyze", str(path))
    assert code == 2 and out == ""
    assert "graph.weights:" in err and "rescale" in err and err.count("\n") == 1


def test_estimated_xi_is_not_certified_in_the_table(capsys, tmp_path, monkeypatch):
    (tmp_path / "review_agents3.py").write_text(
        "import numpy as np\n\ndef pend(x, v, t):\n    return -0.02 * np.sin(x) - 0.01 * v\n"
    )
    monkeypatch.syspath_prepend(str(tmp_path))
    path = tmp_path / "pend.toml"
    path.write_text(DOUBLE_INTEGRATOR.replace('"double-integrator"', '"review_agents3:pend"'))
    code, out, _ = run(capsys, "analyze", str(path))
    out = " ".join(out.split())
    assert code == 0 and "estimated" in out
    assert "not a sampled estimate fails" in out
    assert "give proven constants as agents.lipschitz" in out
    code, out, _ = run(capsys, "analyze", str(path), "--json")
    d = json.loads(out)
    assert d["feasible"] is False and d["corrected"]["feasible"] is False
    assert d["xi_computed_source"] == "estimated"
