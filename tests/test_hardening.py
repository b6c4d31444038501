"""Issue 12, hardening: every bad input refused before any big allocation, in one line.

CLI cases run the real command in a subprocess (``python -m edgeagree.cli``) and assert exit
status 2, one line on stderr naming the file or the option and the field, and no traceback.
Python API cases assert the exception type and its message.
"""

from __future__ import annotations

import json
import os
import subprocess
import sys
import textwrap
from pathlib import Path

import networkx as nx
import numpy as np
import pytest

from edgeagree.errors import ArgumentTypeError, ConfigError, TooLargeError

SRC = str(Path(__file__).resolve().parents[1] / "src")

TRIANGLE = """
[graph]
edges = [[1, 2], [2, 3], [3, 1]]
"""


def _env() -> dict[str, str]:
    return {**os.environ, "PYTHONPATH": SRC, "COLUMNS": "200"}


def cli(*argv: str, cwd: Path, timeout: float = 300) -> subprocess.CompletedProcess[str]:
    """Run ``edgeagree ARGV`` in a subprocess."""
    return subprocess.run(
        [sys.executable, "-m", "edgeagree.cli", *argv],
        cwd=cwd, env=_env(), capture_output=True, text=True, timeout=timeout,
    )  # fmt: skip


def refused(res: subprocess.CompletedProcess[str], *words: str) -> str:
    """Assert a clean refusal: status 2, one line on stderr, no traceback; return the line."""
    err = res.stderr.strip()
    assert res.returncode == 2, (res.returncode, err[-3000:])
    assert "Traceback" not in err, err
    assert len(err.splitlines()) == 1, err
    for w in words:
        assert w in err, (w, err)
    return err


def scenario(tmp: Path, body: str, name: str = "s.toml") -> Path:
    path = tmp / name
    path.write_text(TRIANGLE + textwrap.dedent(body))
    return path


# ============================================================================ size estimates
@pytest.mark.parametrize(
    ("body", "words"),
    [
        ("[simulation]\nt_end = 1e12\n", ["PiB", "simulation.max_bytes", "save less often"]),
        ("[simulation]\nt_end = 1e6\nsave_every = 1\n", ["GiB", "1e+08 steps"]),
        ("[agents]\ndim = 10000000\nmodel = 'double-integrator'\n", ["GiB", "limit of 4 GiB"]),
    ],
)
def test_too_large_scenarios_are_refused_at_validation(tmp_path, body, words) -> None:
    """The estimate (steps, saved samples, bytes), the limit and the ways to change it, at
    validation: nothing of the size is allocated."""
    from edgeagree.scenario import load_scenario

    path = scenario(tmp_path, body)
    with pytest.raises(ConfigError) as info:
        load_scenario(path)
    msg = str(info.value)
    assert msg.startswith(str(path)) and "simulation" in msg
    for w in words:
        assert w in msg


def test_a_horizon_that_is_not_a_whole_number_of_steps_is_refused(tmp_path) -> None:
    """``t_end = 1``, ``dt = 0.3`` ran 3 steps and reported ``t_end = 0.9`` without a word:
    the API, the scenario and the CLI refuse it, naming both ends the user can choose; a
    decimal horizon that is a whole number of steps up to rounding (``0.3 / 0.1``) runs."""
    from edgeagree.graph import Digraph
    from edgeagree.models import resolve_model
    from edgeagree.quantizers import make_quantizer
    from edgeagree.scenario import load_scenario
    from edgeagree.simulation import simulate_system

    g = Digraph.from_edges([(0, 1), (1, 0)])
    m, q = resolve_model("double-integrator", {}, 1), make_quantizer("uniform", 0.1)
    x = np.array([[1.0], [0.0]])
    with pytest.raises(ConfigError, match=r"whole number of steps .* t_end = 0.9 or 1.2") as info:
        simulate_system(g, m, q, x, x, t_end=1.0, dt=0.3)
    assert info.value.field == "simulation.t_end"
    assert simulate_system(g, m, q, x, x, t_end=0.3, dt=0.1)["time"].values[-1] == pytest.approx(
        0.3
    )
    sc = load_scenario("paper-uniform")
    with pytest.raises(ConfigError, match="t_end: expected a whole number of steps"):
        sc.with_overrides({"simulation.t_end": 1.0, "simulation.dt": 0.3})
    refused(
        cli("simulate", "paper-uniform", "--t-end", "1", "--dt", "0.3", "--out", "x.nc",
            cwd=tmp_path),
        "paper-uniform", "simulation", "t_end = 0.9 or 1.2",
    )  # fmt: skip
    assert not (tmp_path / "x.nc").exists()


def test_too_large_cli_runs_are_refused(tmp_path) -> None:
    path = scenario(tmp_path, "[simulation]\nt_end = 1e12\n")
    refused(cli("simulate", str(path), "--out", "x.nc", cwd=tmp_path), str(path), "PiB")
    refused(
        cli("simulate", "paper-uniform", "--dt", "1e-300", "--out", "x.nc", cwd=tmp_path),
        "paper-uniform", "simulation.t_end", "steps",
    )  # fmt: skip
    assert not (tmp_path / "x.nc").exists()


def test_max_bytes_raises_the_limit() -> None:
    """simulation.max_bytes (and --max-bytes) move the limit both ways."""
    from edgeagree.scenario import load_scenario

    sc = load_scenario("paper-uniform")
    with pytest.raises(ConfigError, match="limit of 1 KiB"):
        sc.with_overrides({"simulation.max_bytes": 1024.0})
    big = sc.with_overrides({"simulation.t_end": 1e6, "simulation.save_every": 1,
                             "simulation.max_bytes": 1e12})  # fmt: skip
    assert big.simulation.max_bytes == 1e12


def test_simulate_system_estimates_the_batch() -> None:
    from edgeagree.graph import Digraph
    from edgeagree.models import resolve_model
    from edgeagree.quantizers import make_quantizer
    from edgeagree.simulation import simulate_system

    g = Digraph.from_edges([(0, 1), (1, 2), (2, 0)])
    m, q = resolve_model("double-integrator", {}, 1), make_quantizer("none", 1.0)
    x = np.zeros((1000, 3, 1))
    with pytest.raises(TooLargeError, match="max_bytes"):
        simulate_system(g, m, q, x, x, t_end=1e4, dt=0.01, max_bytes=1e9)


@pytest.mark.parametrize(
    ("N", "extra", "dim", "B"), [(600, 1200, 3, 1), (3000, 0, 1, 1), (40, 20, 2, 30)]
)
def test_the_size_estimate_is_the_measured_peak(N: int, extra: int, dim: int, B: int) -> None:
    """`RunSize.of` is within 15 % of the peak memory ``simulate_system`` allocates for its
    result (tracemalloc sees numpy's buffers): the former estimate fell a third short where
    ``L`` is about ``N``, so a run over the limit passed the check."""
    import tracemalloc

    from edgeagree._sizes import RunSize
    from edgeagree.graph import Digraph
    from edgeagree.models import resolve_model
    from edgeagree.quantizers import make_quantizer
    from edgeagree.simulation import simulate_system

    rng = np.random.default_rng(N)
    pairs = {(i, (i + 1) % N) for i in range(N)}  # a cycle, and random chords
    while len(pairs) < N + extra:
        a, b = (int(c) for c in rng.integers(0, N, 2))
        if a != b:
            pairs.add((a, b))
    g = Digraph.from_edges(sorted(pairs))
    m, q = resolve_model("double-integrator", {}, dim), make_quantizer("uniform", 0.1)
    shape = (B, N, dim) if B > 1 else (N, dim)
    x0, v0 = rng.uniform(-1, 1, shape), rng.uniform(-1, 1, shape)
    steps = 200
    run = lambda: simulate_system(g, m, q, x0, v0, t_end=steps * 0.01, dt=0.01)  # noqa: E731
    run()  # compiled, cached: the measured call allocates only its own arrays
    tracemalloc.start()
    try:
        ds = run()
        peak = tracemalloc.get_traced_memory()[1]
    finally:
        tracemalloc.stop()
    del ds
    est = RunSize.of(steps, 1, N, g.num_edges, dim, B).n_bytes
    assert 0.85 * peak <= est <= 1.15 * peak, (est, peak)


def _cycle(n: int) -> str:
    """A TOML graph section: the directed cycle on ``n`` agents (cheap to build and check)."""
    return "[graph]\nedges = [" + ", ".join(f"[{i}, {i % n + 1}]" for i in range(1, n + 1)) + "]\n"


def test_event_engine_refuses_a_graph_too_large_for_its_dense_matrices() -> None:
    """The event engine holds ``8 (2 n^2 + 5 m n)`` bytes of dense matrices: a cycle of 3000
    agents of dim 3 (n = m = 18000) needs about 16.9 GiB and is refused before anything is
    allocated (unfixed: ``np.zeros((m, n))`` in ``build_system`` and a process of 20 GB+);
    ``max_bytes`` moves the limit, and ``workers`` processes each hold one run."""
    from edgeagree.graph import Digraph
    from edgeagree.models import resolve_model
    from edgeagree.quantizers import make_quantizer
    from edgeagree.simulation import simulate_system

    m, q = resolve_model("double-integrator", {}, 3), make_quantizer("uniform", 1.0)
    big = Digraph.from_edges([(i, (i + 1) % 3000) for i in range(3000)])
    x = np.zeros((3000, 3))
    with pytest.raises(TooLargeError) as info:
        simulate_system(big, m, q, x, x, t_end=0.1, dt=0.01, method="events")
    msg = str(info.value)
    for w in ("event engine", "3000 agents", "n = 18000", "16.9 GiB", "limit of 4 GiB",
              "--method rk4", "max_bytes"):  # fmt: skip
        assert w in msg, (w, msg)
    small = Digraph.from_edges([(0, 1), (1, 2), (2, 0)])  # n = m = 18: 18144 bytes
    xs = np.zeros((2, 3, 3))
    with pytest.raises(TooLargeError, match=r"17\.7 KiB .* limit of 17\.6 KiB"):
        simulate_system(small, m, q, xs[0], xs[0], t_end=0.1, dt=0.01, method="events",
                        max_bytes=18000)  # fmt: skip
    with pytest.raises(TooLargeError, match=r"35\.4 KiB .* each of 2 processes"):
        simulate_system(small, m, q, xs, xs, t_end=0.1, dt=0.01, method="events",
                        max_bytes=30000, workers=2)  # fmt: skip
    ok = simulate_system(small, m, q, xs[0], xs[0], t_end=0.1, dt=0.01, method="events",
                         max_bytes=30000)  # fmt: skip
    assert str(ok.ds["status"].values) == "ok"


def test_event_engine_size_refused_by_the_cli(tmp_path) -> None:
    """`simulate --method events` on a too-large graph: one line, exit status 2, no traceback,
    no file; the scenario is refused at validation, before the progress bar."""
    path = tmp_path / "big.toml"
    path.write_text(_cycle(3000) + "[agents]\ndim = 3\nmodel = 'double-integrator'\n")
    res = cli("simulate", str(path), "--out", "b.nc", "--method", "events", "--t-end", "0.1",
              cwd=tmp_path)  # fmt: skip
    refused(res, str(path), "event engine", "16.9 GiB", "limit of 4 GiB", "--method rk4",
            "--max-bytes")  # fmt: skip
    assert not (tmp_path / "b.nc").exists()


def test_huge_grid_axis_refused_before_expanding() -> None:
    from edgeagree.sweep import parse_values

    with pytest.raises(ConfigError, match="100000000 values"):
        parse_values("0.1:1:100000000", "quantizer.delta")


def test_grid_values_checked_at_planning(tmp_path) -> None:
    """`--grid simulation.t_end=5,1e12` fails at planning: nothing runs, no folder."""
    res = cli("sweep", "paper-uniform", "--grid", "simulation.t_end=5,1e12", "--out", "sw",
              "--scheduler", "synchronous", cwd=tmp_path)  # fmt: skip
    refused(res, "simulation.t_end", "1000000000000.0", "PiB")
    assert not (tmp_path / "sw").exists()


def test_chunk_memory_checked_at_planning() -> None:
    from edgeagree.sweep import plan_sweep

    sc = "paper-uniform"
    with pytest.raises(ConfigError, match="a chunk of 64 runs"):
        plan_sweep(sc, ["simulation.max_bytes=5e7", "protocol.sigma=1.6,1.7"], 32)


# ============================================================================ clean refusals
@pytest.mark.parametrize(
    ("body", "words"),
    [
        ("[simulation]\nsave_every = 100000000000000000000000\n", ["simulation.save_every"]),
        ("[initial]\nlow = -1e308\nhigh = 1e308\n", ["initial", "float range"]),
        ("[quantizer]\ndelta = '1.0'\n", ["quantizer.delta", "without quotes"]),
        ("[protocol]\nsigma = 1e120\n", ["protocol", "float range"]),
    ],
)
def test_scenario_refusals(tmp_path, body, words) -> None:
    from edgeagree.scenario import load_scenario

    path = scenario(tmp_path, body)
    with pytest.raises(ConfigError) as info:
        load_scenario(path)
    for w in [str(path), *words]:
        assert w in str(info.value)


def test_sigma_overflow_from_the_cli(tmp_path) -> None:
    res = cli("simulate", "paper-uniform", "--sigma", "1e120", "--out", "x.nc", cwd=tmp_path)
    refused(res, "paper-uniform", "sigma", "float range")


USER_MODULE = """
import numpy as np

def ok(x, v, t):
    return -np.asarray(x)

def later(x, v, t):
    x = np.asarray(x)
    return -x if x.shape[0] == 2 else np.zeros(3)

def nan(x, v, t):
    return np.full(np.shape(x), np.nan)
"""


def _user_scenario(tmp: Path, model: str, name: str = "u.toml") -> Path:
    (tmp / "umod.py").write_text(USER_MODULE)
    (tmp / "usyntax.py").write_text("def f(x v t):\n    pass\n")
    (tmp / "uraise.py").write_text("raise RuntimeError('boom on import')\n")
    return scenario(tmp, f"[agents]\ndim = 2\nmodel = '{model}'\n[simulation]\nt_end = 1\n", name)


@pytest.mark.parametrize(
    ("model", "words"),
    [
        ("usyntax:f", ["agents.model", "SyntaxError", "line 1"]),
        ("uraise:f", ["agents.model", "RuntimeError", "boom on import"]),
        ("umod:later", ["agents.model", "returned shape (3,)"]),
    ],
)
def test_user_model_refusals(tmp_path, model, words) -> None:
    path = _user_scenario(tmp_path, model)
    refused(cli("simulate", str(path), "--out", "x.nc", cwd="/"), str(path), *words)


@pytest.mark.slow  # subprocesses with a sweep each
def test_user_model_wrong_shape_inside_a_sweep_worker(tmp_path) -> None:
    path = _user_scenario(tmp_path, "umod:later")
    out = str(tmp_path / "sw")
    res = cli("sweep", str(path), "--out", out, "--workers", "1", "--no-progress", cwd="/")
    refused(res, str(path), "agents.model", "returned shape")


@pytest.mark.slow  # subprocesses with a sweep each
def test_user_module_found_beside_the_scenario_and_in_cwd(tmp_path) -> None:
    """No PYTHONPATH entry for the folder: the scenario's folder is searched, then cwd."""
    path = _user_scenario(tmp_path, "umod:ok")
    res = cli("simulate", str(path), "--out", str(tmp_path / "a.nc"), "--no-progress", cwd="/")
    assert res.returncode == 0, res.stderr
    other = tmp_path / "elsewhere"
    other.mkdir()
    (tmp_path / "umod.py").rename(other / "umod.py")
    res = cli("simulate", str(path), "--out", "b.nc", "--no-progress", cwd=other)
    assert res.returncode == 0, res.stderr


def test_nan_user_model_hint_is_not_max_state(tmp_path) -> None:
    path = _user_scenario(tmp_path, "umod:nan")
    res = cli("simulate", str(path), "--out", "n.nc", "--no-progress", cwd=tmp_path)
    assert res.returncode == 0, res.stderr
    assert "NaN or inf" in res.stdout and "raise simulation.max_state" not in res.stdout


@pytest.mark.parametrize("sigma", ["1e-8", "1e100"])
def test_analyze_json_is_strict(tmp_path, sigma) -> None:
    res = cli("analyze", "paper-uniform", "--json", "--sigma", sigma, cwd=tmp_path)
    if res.returncode == 2:
        refused(res)
        return
    assert res.returncode == 0, res.stderr

    def no_constants(name: str) -> None:
        raise AssertionError(f"{name} in strict JSON")

    json.loads(res.stdout, parse_constant=no_constants)


@pytest.mark.parametrize(
    ("address", "words"),
    [("tcp://127.0.0.1", ["--scheduler", "no port"]), ("inproc://nothing", ["--scheduler"])],
)
def test_scheduler_addresses_fail_fast(tmp_path, address, words) -> None:
    res = cli("sweep", "paper-uniform", "--set", "simulation.t_end=1", "--out", "sw",
              "--scheduler", address, cwd=tmp_path, timeout=15)  # fmt: skip
    refused(res, *words)
    assert not (tmp_path / "sw").exists()


@pytest.mark.parametrize("meta", ["[1, 2]", '{"identity": 3}', '{"identity": {}}', '"x"'])
def test_sweep_json_of_the_wrong_shape(tmp_path, meta) -> None:
    from edgeagree.sweep import run_sweep

    (tmp_path / "sw").mkdir()
    (tmp_path / "sw" / "sweep.json").write_text(meta)
    with pytest.raises(ConfigError, match=r"is not a sweep's sweep\.json"):
        run_sweep("paper-uniform", [], 1, tmp_path / "sw", resume=True, scheduler="synchronous")


def test_reproduce_refuses_the_current_folder(tmp_path) -> None:
    res = cli("reproduce", "--out", ".", "--force", "--quick", cwd=tmp_path, timeout=60)
    refused(res, "--out", "current folder")


# ============================================================================ sweep folders
def _sweep(tmp: Path, *extra: str) -> subprocess.CompletedProcess[str]:
    return cli("sweep", "paper-uniform", "--set", "simulation.t_end=1", "--scheduler",
               "synchronous", "--no-plots", "--no-progress", *extra, cwd=tmp)  # fmt: skip


@pytest.mark.slow  # subprocesses with a sweep each
def test_sweep_refuses_a_foreign_folder_unless_force(tmp_path) -> None:
    (tmp_path / "data").mkdir()
    (tmp_path / "data" / "runs.csv").write_text("someone's data\n")
    refused(_sweep(tmp_path, "--out", "data"), "--out", "runs.csv", "--force")
    assert (tmp_path / "data" / "runs.csv").read_text() == "someone's data\n"
    assert _sweep(tmp_path, "--out", "data", "--force").returncode == 0
    assert (tmp_path / "data" / "sweep.json").is_file()
    refused(_sweep(tmp_path, "--out", ""), "--out", "folder name")


def test_sweep_new_or_empty_folder_accepted(tmp_path) -> None:
    from edgeagree.sweep import SweepStore

    SweepStore(tmp_path / "new").check({}, resume=False)
    (tmp_path / "empty").mkdir()
    SweepStore(tmp_path / "empty").check({}, resume=False)
    with pytest.raises(ConfigError, match="folder name"):
        SweepStore("  ")


@pytest.mark.slow  # subprocesses with a sweep each
def test_second_resume_exits_at_once_naming_the_holder(tmp_path) -> None:
    """A sweep holds the folder's filelock; a second one exits 2 naming pid and host."""
    import filelock

    from edgeagree.sweep import SweepStore

    assert _sweep(tmp_path, "--out", "sw").returncode == 0
    store = SweepStore(tmp_path / "sw")
    with store.lock():
        res = _sweep(tmp_path, "--out", "sw", "--resume")
        err = refused(res, "--out", "in use by another sweep", f"pid {os.getpid()}")
        assert "host" in err
    assert filelock.FileLock(store.lock_path, timeout=0).acquire()  # released afterwards


# ============================================================================ silently wrong
def test_edge_list_labels_beyond_int64_stay_exact(tmp_path) -> None:
    (tmp_path / "e.csv").write_text(
        "99999999999999999999,1\n1,2\n2,99999999999999999999\n-9223372036854775808,1\n"
    )
    from edgeagree.graph import Digraph

    g = Digraph.from_csv(tmp_path / "e.csv")
    assert g.nodes == (-9223372036854775808, 1, 2, 99999999999999999999)
    assert g.edges[0] == (99999999999999999999, 1)
    assert g.num_nodes == 4 and all(u != v for u, v in g.edges)


def test_nan_csv_weight_is_not_called_missing(tmp_path) -> None:
    from edgeagree.graph import Digraph

    (tmp_path / "e.csv").write_text("1,2,0.5\n2,3,nan\n3,1,1\n")
    with pytest.raises(ConfigError, match="data row 2: weight 'nan' is not a finite number"):
        Digraph.from_csv(tmp_path / "e.csv")


def test_binary_edge_list_reported_against_the_csv(tmp_path) -> None:
    from edgeagree.scenario import load_scenario

    (tmp_path / "e.csv").write_bytes(b"1,2\n\xff\xfe\x00\x01,3\n")
    path = tmp_path / "s.toml"
    path.write_text('[graph]\nedge_list = "e.csv"\n')
    with pytest.raises(ConfigError) as info:
        load_scenario(path)
    assert f"{tmp_path / 'e.csv'}: not a text edge list" in str(info.value)


def test_sample_period_error_names_the_file(tmp_path) -> None:
    from edgeagree.simulation import simulate

    path = scenario(tmp_path, "[simulation]\nt_end = 1\ndt = 0.01\nsample_period = 0.015\n")
    with pytest.raises(ConfigError) as info:
        simulate(path)
    assert str(info.value).startswith(f"{path}: simulation.sample_period")


def test_bad_counts_refused_before_the_folder(tmp_path) -> None:
    from edgeagree.sweep import run_sweep

    out = tmp_path / "sw"
    for kwargs, word in (({"chunk_size": 2.5}, "chunk_size"), ({"tail": 5}, "tail"),
                         ({"save_trajectories": -1}, "save_trajectories")):  # fmt: skip
        with pytest.raises(ConfigError, match=word):
            run_sweep("paper-uniform", [], 1, out, scheduler="synchronous", **kwargs)
        assert not out.exists()


def test_save_trajectories_negative_from_the_cli(tmp_path) -> None:
    refused(_sweep(tmp_path, "--out", "sw", "--save-trajectories", "-1"), "--save-trajectories")
    refused(_sweep(tmp_path, "--out", "sw", "--workers", "1", "--scheduler", "x"), "--workers")


def test_check_lemmas_rtol() -> None:
    from edgeagree.edgespace import check_lemmas
    from edgeagree.graph import Digraph

    with pytest.raises(ConfigError, match="rtol: expected a positive finite number, got -1"):
        check_lemmas(Digraph.from_edges([(1, 2), (2, 1)]), rtol=-1)


# ============================================================================ Python API types
def _graph():
    from edgeagree.graph import Digraph

    return Digraph.from_edges([(1, 2), (2, 3), (3, 1)])


@pytest.mark.parametrize(
    ("call", "param", "got"),
    [
        (lambda: __import__("edgeagree.graph").graph.incidence("foo"), "g", "str"),
        (lambda: __import__("edgeagree.graph").graph.laplacian(None), "g", "NoneType"),
        (lambda: __import__("edgeagree.graph").graph.Digraph.from_adjacency("abc"), "A", "str"),
        (lambda: __import__("edgeagree.scenario").scenario.scenario_from_dict("abc"), "data",
         "str"),
        (lambda: __import__("edgeagree.sweep").sweep.plan_sweep(
            "paper-uniform", [("quantizer.delta", "abc")], 1), "quantizer.delta", "str"),
        (lambda: __import__("edgeagree.sweep").sweep.run_sweep(
            "paper-uniform", 123, 1, "never-written"), "grid", "int"),
    ],
)  # fmt: skip
def test_wrong_kinds_of_object(call, param, got) -> None:
    with pytest.raises(ArgumentTypeError) as info:
        call()
    assert isinstance(info.value, TypeError) and isinstance(info.value, ConfigError)
    assert info.value.field == param and f"got {got}" in str(info.value)
    assert "expected" in str(info.value)
    assert not Path("never-written").exists()


def test_a_failed_write_names_the_output_not_its_temporary_file(tmp_path) -> None:
    from edgeagree._files import write_with

    def h5py_like(tmp):  # h5py's message names the temporary file
        raise FileNotFoundError(2, f"Unable to synchronously create file (name = '{tmp}')")

    with pytest.raises(FileNotFoundError) as info:
        write_with(tmp_path / "o.nc", h5py_like)
    text = str(info.value)
    assert text.endswith(f"cannot write the output file (No such file or directory): "
                         f"'{tmp_path / 'o.nc'}'")  # fmt: skip
    assert ".tmp-" not in text and info.value.filename == str(tmp_path / "o.nc")


def test_simulate_system_model_type() -> None:
    from edgeagree.quantizers import make_quantizer
    from edgeagree.simulation import simulate_system

    x = np.zeros((3, 3))
    with pytest.raises(ArgumentTypeError, match="model: expected an AgentModel, got str"):
        simulate_system(_graph(), "chua", make_quantizer("none", 1.0), x, x, t_end=1, dt=0.1)


def test_networkx_digraph_is_converted_and_graph_refused() -> None:
    from edgeagree.graph import laplacian

    G = nx.DiGraph([(1, 2), (2, 3), (3, 1)])
    assert np.array_equal(laplacian(G), laplacian(_graph()))
    with pytest.raises(ArgumentTypeError, match="orient it first"):
        laplacian(nx.Graph([(1, 2)]))


def test_refusals_page_runs() -> None:
    """The Python block of docs/howto/refusals.md runs and prints what the page says."""
    import re

    page = (Path(__file__).resolve().parents[1] / "docs" / "howto" / "refusals.md").read_text()
    code = "\n".join(re.findall(r"```python\n(.*?)```", page, re.S))
    res = subprocess.run([sys.executable, "-c", code], env=_env(), capture_output=True,
                         text=True, timeout=120)  # fmt: skip
    assert res.returncode == 0, res.stderr
    assert res.stdout.split("\n")[:4] == [
        "refused: True", "allowed with a higher limit: 100000000000.0",
        "strings are not numbers: True", "True",
    ]  # fmt: skip


def test_analyze_size_limit_names_the_file(tmp_path) -> None:
    """The analysis' size limit (N - 1 > THEORY_MAX) is refused naming the scenario file."""
    n = 1600
    (tmp_path / "ring.csv").write_text("".join(f"{i},{(i + 1) % n}\n" for i in range(n)))
    path = tmp_path / "ring.toml"
    path.write_text('[graph]\nedge_list = "ring.csv"\n[simulation]\nt_end = 1\n')
    res = cli("analyze", str(path), cwd=tmp_path, timeout=120)
    refused(res, f"{path}: graph", "over the limit of 1500")


def test_decompose_converts_a_networkx_digraph() -> None:
    from edgeagree.edgespace import decompose

    es = decompose(nx.DiGraph([(1, 2), (2, 3), (3, 1)]))
    assert es.graph.edges == [(1, 2), (2, 3), (3, 1)] and es.n_tree == 2
    with pytest.raises(ArgumentTypeError, match="g: expected a Digraph, got str"):
        decompose("abc")
