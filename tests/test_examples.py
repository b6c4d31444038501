"""The tutorial scripts in ``examples/`` and the Python snippets of the docs, run as a user would.

Each script runs in a subprocess (its own interpreter, from the repository root, with a
timeout), writes only into a temporary ``--out`` folder, and prints ``RESULT key=value`` lines;
the tests check those values against hand-worked or published references, not just the exit
status. The code blocks of the documentation pages listed in ``DOC_PAGES`` are concatenated
and run the same way, so that every snippet a reader copies works.
"""

from __future__ import annotations

import ast
import os
import re
import subprocess
import sys
from pathlib import Path

import pytest

ROOT = Path(__file__).resolve().parents[1]
EXAMPLES = ROOT / "examples"
#: Documentation pages whose ```python blocks must run, in order, as one script, and lines
#: their output must contain (values printed in the paper or on the page itself).
DOC_PAGES = {
    # Sec. 4.2: delta_l < 0.0301; Lemmas 1-3 hold on the paper's graph.
    "getting-started.md": ["lemma1 True", "lemma3 True", "simtrans True", "0.0301"],
    "tutorials/own-graph.md": [],
    "tutorials/own-model.md": [],
    "tutorials/choose-sigma.md": ["must fall below 0.0637299"],
    "howto/incidence-sign.md": ["all conversions hold"],
    "howto/fixed-step.md": ["largest relative change"],
    "howto/reproducible.md": [],
    # 3 chunks of 4 runs; one chunk file deleted, so one is recomputed and two are reused.
    "howto/resume-sweep.md": ["3 chunks: 2 reused, 1 recomputed"],
}
TIMEOUT = 120  # seconds per script; each takes well under 30 s on two cores


def _run(args: list[str], cwd: Path, timeout: float = TIMEOUT) -> str:
    env = {**os.environ, "MPLBACKEND": "Agg", "PYTHONWARNINGS": "error::DeprecationWarning"}
    proc = subprocess.run(
        [sys.executable, *args],
        cwd=cwd,
        capture_output=True,
        text=True,
        timeout=timeout,
        env=env,
        check=False,
    )
    assert proc.returncode == 0, f"{args} failed:\n{proc.stdout[-3000:]}\n{proc.stderr[-3000:]}"
    return proc.stdout


def run_example(name: str, out: Path, *extra: str) -> dict[str, object]:
    """Run ``examples/<name>`` with ``--out out``; return its RESULT values, parsed."""
    stdout = _run([str(EXAMPLES / name), "--out", str(out), *extra], cwd=ROOT)
    results: dict[str, object] = {}
    for key, text in re.findall(r"^RESULT (\w+)=(.*)$", stdout, re.M):
        try:
            results[key] = ast.literal_eval(text)
        except (ValueError, SyntaxError):
            results[key] = text
    assert results, f"{name} printed no RESULT lines:\n{stdout[-2000:]}"
    return results


def test_every_example_script_is_tested() -> None:
    scripts = sorted(p.name for p in EXAMPLES.glob("[0-9]*.py"))
    text = Path(__file__).read_text()
    assert scripts and [s for s in scripts if f'"{s}"' not in text] == []


def test_01_own_graph(tmp_path: Path) -> None:
    r = run_example("01_own_graph.py", tmp_path)
    assert all(r[k] is True for k in ("lemma1", "lemma2", "lemma3", "simtrans", "E_eq_ET_R"))
    # Hand-worked: BFS tree from A is A->B, B->C, C->D, B->E (edges 0, 1, 2, 4). The co-tree
    # edge D->E has x_D - x_E = -(x_B - x_C) - (x_C - x_D) + (x_B - x_E), E->C has
    # x_E - x_C = (x_B - x_C) - (x_B - x_E): the columns of T.
    assert r["tree"] == [0, 1, 2, 4]
    assert r["T"] == [[0.0, -1.0, -1.0, 1.0], [0.0, 1.0, 0.0, -1.0]]
    assert r["networkx_sign_converted"] is True
    assert r["not_qsc_error"] == "NotQuasiStronglyConnectedError"
    assert r["cli_status"] == 0
    assert (tmp_path / "edges.csv").is_file() and (tmp_path / "my-graph.toml").is_file()


def test_02_own_model(tmp_path: Path) -> None:
    r = run_example("02_own_model.py", tmp_path)
    # f = -g sin x - c v with g = 0.02, c = 0.01: exact constants (g, c); the sampled estimate
    # is a lower estimate that comes within 1e-4 of them.
    assert r["pendulum_xi"] == (0.02, 0.01)
    # A sampled estimate is a lower bound, no proof: not certified until agents.lipschitz
    # gives the exact constants.
    assert r["pendulum_estimate_certified"] is False
    assert r["pendulum_certified"] is True and r["cubic_certified"] is False
    # Logarithmic quantizer: both runs agree exactly (|z| from ~15 to below 1e-6 in 60 s).
    assert r["pendulum_final_z"] < 1e-6 and r["cubic_final_z"] < 1e-6
    # f = -k v^3: the difference quotient in the box |v| <= s is about 3 k s^2 (k = 0.05),
    # so the estimate grows like s^2 and has no finite limit.
    est = r["cubic_box_estimates"]
    assert isinstance(est, list)
    for s, e in zip((0.5, 1.0, 2.0, 4.0, 8.0), est, strict=True):
        assert 0.9 * 0.15 * s**2 <= e <= 0.15 * s**2 * 1.001


def test_03_choose_sigma(tmp_path: Path) -> None:
    r = run_example("03_choose_sigma.py", tmp_path)
    # docs/theory.md: with the exact xi of Chua's circuit the admissible sigma are
    # (1.6103, 13.978) and the largest workable xi is 0.06373.
    assert r["admissible"] == (1.6103, 13.978)
    assert r["infeasible_max_xi"] == 0.06373
    lo, hi = r["admissible"]  # type: ignore[misc]
    assert lo < r["min_radius_sigma"] < r["max_pi_sigma"] < hi
    # The gain that maximises the certified rate also converges faster in simulation.
    assert r["measured_rate_designed_sigma"] > r["measured_rate_paper_sigma"] > 0
    assert r["cli_status"] == 0


@pytest.mark.slow  # about 20 s: a local Dask cluster is started and stopped
def test_04_sweep(tmp_path: Path) -> None:
    r = run_example("04_sweep.py", tmp_path)
    # Table 1 of the paper: the error grows with delta_u and tends to zero with it (Theorem 1
    # (1)); with 4 runs of 40 s the means are not the paper's digits, but the smallest step
    # gives an error over a hundred times smaller than the largest, and all stay below the
    # corrected bound.
    means = r["means"]
    assert isinstance(means, list) and len(means) == 5
    assert r["increasing"] is True and means[0] < 0.05 and means[-1] / means[0] > 100
    assert r["diverged"] == 0 and r["below_bound"] is True
    # The runs do not depend on the executor: in-process and Dask give the same numbers.
    assert r["dask_equals_laptop"] is True
    for folder in ("laptop", "dask"):
        for name in ("runs.parquet", "summary.csv", "results.nc", "sweep.json"):
            assert (tmp_path / folder / name).is_file()


@pytest.mark.slow  # a sweep on a local Dask cluster (test_sweep_dask covers the path)
def test_05_xarray(tmp_path: Path) -> None:
    r = run_example("05_xarray.py", tmp_path)
    # Logarithmic quantizer, sigma = 1.64: exponential agreement; the measured rate of |z_T|
    # (about 0.39 per second) is above the corrected certified rate and below 1.
    assert r["status"] == "ok" and r["final_z"] < 1e-6
    assert 0.2 < r["fitted_rate"] < 1.0
    # Uniform quantizer: the mean error grows with the step (Table 1 of the paper).
    tail = r["tail_by_delta"]
    assert isinstance(tail, list) and tail == sorted(tail) and tail[0] < 0.3
    assert r["figures"] == ["x_e.png", "z_norm.png"]
    assert (tmp_path / "run.nc").stat().st_size > 0 and (tmp_path / "batch.nc").is_file()


@pytest.mark.slow  # about 20 s: a sweep, a thread cluster and example 5
def test_sweep_and_xarray_pages_run_in_sequence(tmp_path: Path) -> None:
    """The sweep page writes ``table1/``; the xarray page reads it and the files of example 5."""
    run_example("05_xarray.py", tmp_path)  # run.nc and batch.nc, as the page's commands do
    blocks = []
    for page in ("tutorials/sweep.md", "tutorials/xarray.md"):
        text = (ROOT / "docs" / page).read_text()
        found = re.findall(r"^```python\n(.*?)^```", text, re.S | re.M)
        blocks += [b for b in found if "--8<--" not in b]
    blocks.append('print("rate", round(rate, 2), "fig3", Path("fig3.png").is_file())')
    script = tmp_path / "snippets.py"
    script.write_text("from pathlib import Path\n" + "\n".join(blocks))
    stdout = _run([str(script)], cwd=tmp_path)
    # examples/05: the fitted rate of |z_T| on [0, 30] s is 0.39 per second
    assert "rate 0.39 fig3 True" in stdout
    assert (tmp_path / "table1" / "results.nc").is_file()


@pytest.mark.parametrize("page", DOC_PAGES)
def test_doc_snippets_run(page: str, tmp_path: Path) -> None:
    text = (ROOT / "docs" / page).read_text()
    blocks = re.findall(r"^```python\n(.*?)^```", text, re.S | re.M)
    blocks = [b for b in blocks if "--8<--" not in b]  # included scripts run on their own
    assert blocks, f"no python blocks in {page}"
    for csv in re.findall(r"^```text\n(tail,head.*?)^```", text, re.S | re.M):
        (tmp_path / "edges.csv").write_text(csv)  # the edge list the page shows
    script = tmp_path / "snippets.py"
    script.write_text("\n".join(blocks))
    stdout = _run([str(script)], cwd=tmp_path)
    for expected in DOC_PAGES[page]:
        assert expected in stdout
