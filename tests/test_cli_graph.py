"""In-process tests of ``edgeagree graph`` and of the CLI's error handling."""

from __future__ import annotations

import json
from pathlib import Path

import numpy as np
import pytest

from edgeagree.cli import main


def run(capsys: pytest.CaptureFixture[str], *args: str) -> tuple[int, str, str]:
    code = main(list(args))
    out, err = capsys.readouterr()
    return code, out, err


def test_graph_json_has_the_documented_keys(capsys) -> None:
    code, out, _ = run(capsys, "graph", "paper-uniform", "--json")
    assert code == 0
    data = json.loads(out)
    for key in (
        "essential_edge_laplacian",
        "L_hat_O",
        "T",
        "tree_edges",
        "cotree_edges",
        "laplacian_eigenvalues",
        "lemmas",
    ):
        assert key in data
    assert data["tree_edges"] == [1, 2, 3, 4]
    assert data["cotree_edges"] == [5]
    assert data["T"] == [[-1.0], [-1.0], [0.0], [-1.0]]
    np.testing.assert_allclose(data["essential_edge_laplacian"][0], [0.21, 0.09, 0, 0.09])
    assert all(v["holds"] for v in data["lemmas"].values())
    # L_G has a single zero eigenvalue; the others in the right half-plane (Lemma 1)
    re = sorted(e[0] for e in data["laplacian_eigenvalues"])
    assert abs(re[0]) < 1e-12 and re[1] > 0


def test_graph_text_report(capsys) -> None:
    code, out, _ = run(capsys, "graph", "paper-logarithmic")
    assert code == 0
    assert "essential edge Laplacian" in out
    assert "lemma3" in out
    assert "0.2100" in out


def test_bad_scenario_is_one_line_exit_2(capsys, tmp_path: Path) -> None:
    path = tmp_path / "bad.toml"
    path.write_text("[graph]\nedges = [[1, 1]]\n")
    code, out, err = run(capsys, "graph", str(path))
    assert code == 2
    assert out == ""
    assert err.count("\n") == 1
    assert "graph.edges[0]: self-loop at node 1" in err
    assert "Traceback" not in err


def test_not_qsc_one_line(capsys, tmp_path: Path) -> None:
    path = tmp_path / "split.toml"
    path.write_text("[graph]\nedges = [[1, 2], [3, 2]]\n")
    code, _, err = run(capsys, "graph", str(path))
    assert code == 2
    assert "not quasi-strongly connected" in err
    assert err.count("\n") == 1


def test_unknown_scenario_name(capsys) -> None:
    code, _, err = run(capsys, "graph", "paper-unifrom")
    assert code == 2
    assert "built-in names are ['paper-uniform', 'paper-logarithmic']" in err


def test_help_and_version(capsys) -> None:
    code, out, _ = run(capsys, "--help")
    assert code == 0
    assert "graph" in out
    code, out, _ = run(capsys, "--version")
    assert code == 0
    assert "edgeagree" in out


def test_large_graph_report_is_brief(capsys, tmp_path: Path) -> None:
    n = 6000  # above the spectral limit: no dense matrices, short lists
    rows = "\n".join(f"{i},{i + 1}" for i in range(n - 1))
    (tmp_path / "e.csv").write_text("tail,head\n" + rows + f"\n{n - 1},0\n")
    (tmp_path / "s.toml").write_text(
        '[graph]\nedge_list = "e.csv"\n[agents]\ndim = 1\nmodel = "double-integrator"\n'
    )
    code, out, _ = run(capsys, "graph", str(tmp_path / "s.toml"))
    assert code == 0
    assert "(5983 more)" in out.replace("\n", "")
    assert "omitted above 4000 nodes" in out.replace("\n", " ")
    assert len(out) < 2000


def test_unwritable_output_is_refused_before_running(capsys, monkeypatch) -> None:
    # root passes os.access in /proc, where h5py then failed after the run with a message
    # naming the temporary file .tmp-o.nc-...; the write is now tried first
    import edgeagree.cli.app as app

    monkeypatch.setattr(app.os, "access", lambda *a, **k: True)
    code, _, err = run(capsys, "simulate", "paper-uniform", "--out", "/proc/o.nc")
    assert code == 2 and err.count("\n") == 1
    assert err.startswith("edgeagree: error: --out: '/proc/o.nc' cannot be written (")
    assert "choose a folder you can write to" in err and ".tmp-" not in err


def test_a_folder_is_not_a_scenario(capsys, tmp_path: Path) -> None:
    code, _, err = run(capsys, "graph", str(tmp_path))
    assert code == 2
    assert err == (
        f"edgeagree: error: {tmp_path}: is a folder; expected a scenario .toml file in it, or a "
        "built-in name ['paper-uniform', 'paper-logarithmic']\n"
    )


@pytest.mark.parametrize(
    ("args", "message"),
    [
        (("simulate", "paper-uniform", "--dt", "abc", "--out", "x.nc"),
         "Invalid value for '--dt': 'abc' is not a valid float. (see edgeagree simulate --help)"),
        (("simulate", "paper-uniform"),
         "Missing option '--out'. (see edgeagree simulate --help)"),
        (("nosuch",), "No such command 'nosuch'. (see edgeagree --help)"),
    ],
)  # fmt: skip
def test_usage_errors_are_one_line(capsys, args, message) -> None:
    # click printed three lines (Usage: ..., Try ..., Error: ...)
    code, out, err = run(capsys, *args)
    assert (code, out, err) == (2, "", f"edgeagree: error: {message}\n")


def test_help_is_unchanged(capsys) -> None:
    code, out, _ = run(capsys, "simulate", "--help")
    assert code == 0 and out.startswith("Usage: edgeagree simulate [OPTIONS] SCENARIO\n")


@pytest.mark.parametrize(
    ("out", "match"),
    [
        ("/nonexistent-dir/x.nc", "--out: folder '/nonexistent-dir' does not exist"),
        ("x.txt", r"--out: expected a file name ending in \.nc"),
    ],
)
def test_simulate_refuses_bad_output_before_running(capsys, out: str, match: str) -> None:
    import re

    code, _, err = run(capsys, "simulate", "paper-uniform", "--out", out, "--no-progress")
    assert code == 2
    assert re.search(match, err)
    assert err.count("\n") == 1


def test_simulate_refuses_to_overwrite_without_force(capsys, tmp_path: Path) -> None:
    out = tmp_path / "run.nc"
    out.write_bytes(b"keep me")
    args = ["simulate", "paper-uniform", "--out", str(out), "--t-end", "0.5", "--no-progress"]
    code, _, err = run(capsys, *args)
    assert code == 2
    assert "exists; pass --force to replace it" in err
    assert out.read_bytes() == b"keep me"
    code, out_text, _ = run(capsys, *args, "--force")
    assert code == 0
    assert "final |z|" in out_text
    assert out.stat().st_size > 1000
