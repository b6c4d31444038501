"""Sweeps on a real Dask cluster: a ``dask scheduler`` and two ``dask worker`` processes.

Everything listens on 127.0.0.1 only; every process is started by the module fixture and
killed at its end (and the workers exit by themselves 30 s after losing the scheduler). Each
test compares the final per-run table with an uninterrupted sweep of the same runs computed
in this process without Dask (``scheduler="synchronous"``): the run identity and the seeds do
not depend on where or in which order the chunks ran, so the tables must be equal exactly.

Issue #6, "Must hold": a sweep through ``--scheduler``; a worker killed mid-sweep (the sweep
still completes with every result); the driver killed with SIGKILL mid-sweep and ``--resume``
(nothing lost, nothing that was stored computed again).
"""

from __future__ import annotations

import os
import signal
import socket
import subprocess
import sys
import threading
import time
from collections.abc import Callable, Iterator
from importlib import resources
from pathlib import Path
from typing import Any

import pandas as pd
import pytest

from edgeagree.sweep import SweepStore, plan_sweep, run_sweep

#: one worker runs the module, so its module-scoped clusters start once (``--dist loadgroup``)
pytestmark = [pytest.mark.slow, pytest.mark.xdist_group("sweep_dask")]

GRID = ["quantizer.delta=0.5,2"]
SEEDS = 16
CHUNK = 2  # 16 chunks of 2 runs: enough tasks in flight to interrupt
TIMEOUT = 60.0


def _free_port() -> int:
    with socket.socket() as s:
        s.bind(("127.0.0.1", 0))
        return int(s.getsockname()[1])


def _wait(cond: Callable[[], bool], timeout: float = TIMEOUT, what: str = "") -> None:
    end = time.monotonic() + timeout
    while not cond():
        if time.monotonic() > end:
            raise TimeoutError(f"timed out waiting for {what}")
        time.sleep(0.01)


class Cluster:
    """A scheduler and named workers as subprocesses, all killed by :meth:`close`."""

    def __init__(self, logs: Path):
        self.logs = logs
        self.port = _free_port()
        self.address = f"tcp://127.0.0.1:{self.port}"
        self.procs: dict[str, subprocess.Popen[bytes]] = {}
        self.files: dict[str, Any] = {}
        self._start("scheduler", "distributed.cli.dask_scheduler", "--host", "127.0.0.1",
                    "--port", str(self.port), "--no-dashboard")  # fmt: skip

    def _start(self, name: str, module: str, *args: str) -> None:
        log = open(self.logs / f"{name}.log", "wb")  # noqa: SIM115 - closed with the process
        self.files[name] = log
        self.procs[name] = subprocess.Popen(
            [sys.executable, "-m", module, *args], stdout=log, stderr=subprocess.STDOUT
        )

    def start_worker(self, name: str) -> None:
        self._start(name, "distributed.cli.dask_worker", self.address, "--name", name,
                    "--host", "127.0.0.1", "--nthreads", "1", "--no-nanny",
                    "--no-dashboard", "--death-timeout", "30")  # fmt: skip

    def client(self) -> Any:
        from distributed import Client

        return Client(self.address, timeout="30s", set_as_default=False)

    def wait_workers(self, n: int) -> None:
        with self.client() as c:
            c.wait_for_workers(n, timeout=TIMEOUT)
            _wait(lambda: len(c.scheduler_info()["workers"]) == n, what=f"{n} workers")

    def kill(self, name: str) -> None:
        proc = self.procs.pop(name)
        proc.send_signal(signal.SIGKILL)
        proc.wait(timeout=10)
        self.files.pop(name).close()

    def close(self) -> None:
        for name in list(self.procs):
            proc = self.procs.pop(name)
            proc.terminate()
            try:
                proc.wait(timeout=10)
            except subprocess.TimeoutExpired:
                proc.kill()
                proc.wait(timeout=10)
            self.files.pop(name).close()


@pytest.fixture(scope="module")
def cluster(tmp_path_factory: pytest.TempPathFactory) -> Iterator[Cluster]:
    c = Cluster(tmp_path_factory.mktemp("dask-logs"))
    try:
        _wait(lambda: _listening(c.port), what="the scheduler")
        c.start_worker("w1")
        c.start_worker("w2")
        c.wait_workers(2)
        yield c
    finally:
        c.close()


def _listening(port: int) -> bool:
    with socket.socket() as s:
        return s.connect_ex(("127.0.0.1", port)) == 0


@pytest.fixture(scope="module")
def scenario(tmp_path_factory: pytest.TempPathFactory) -> str:
    """The paper's uniform case with a 300 s horizon (the published one) as a TOML file."""
    text = resources.files("edgeagree.scenarios").joinpath("paper-uniform.toml").read_text()
    path = tmp_path_factory.mktemp("scenario") / "paper.toml"
    path.write_text(text)
    return str(path)


@pytest.fixture(scope="module")
def reference(scenario: str, tmp_path_factory: pytest.TempPathFactory) -> pd.DataFrame:
    out = tmp_path_factory.mktemp("ref") / "o"
    res = run_sweep(scenario, GRID, SEEDS, out, scheduler="synchronous", chunk_size=CHUNK)
    return res.runs


def _sweep(scenario: str, out: Path, address: str, **kw: Any) -> Any:
    return run_sweep(scenario, GRID, SEEDS, out, scheduler=address, chunk_size=CHUNK, **kw)


def test_sweep_through_the_scheduler(
    cluster: Cluster, scenario: str, reference: pd.DataFrame, tmp_path: Path
) -> None:
    res = _sweep(scenario, tmp_path / "o", cluster.address)
    assert res.executor == f"Dask scheduler {cluster.address} (2 workers)"
    assert res.chunks_computed == res.chunks_total == SEEDS * 2 // CHUNK
    pd.testing.assert_frame_equal(res.runs, reference)


def test_a_killed_worker_loses_nothing(
    cluster: Cluster, scenario: str, reference: pd.DataFrame, tmp_path: Path
) -> None:
    out = tmp_path / "o"
    total = SEEDS * 2 // CHUNK
    box: dict[str, Any] = {}
    thread = threading.Thread(target=lambda: box.update(res=_sweep(scenario, out, cluster.address)))
    with cluster.client() as watch:
        thread.start()
        # kill w1 while it is running a chunk and chunks are still to come
        _wait(lambda: _busy(watch, "w1") and _stored(out) < total - 4, what="w1 busy")
        cluster.kill("w1")
        stored_at_kill = _stored(out)
    thread.join(timeout=TIMEOUT * 2)
    assert not thread.is_alive(), "the sweep did not finish after the worker was killed"
    assert stored_at_kill < total  # the kill happened mid-sweep
    res = box["res"]
    assert res.chunks_computed == total
    pd.testing.assert_frame_equal(res.runs, reference)
    cluster.start_worker("w3")  # back to two workers for the next test
    cluster.wait_workers(2)


def _busy(client: Any, name: str) -> bool:
    info = client.scheduler_info()["workers"]
    addr = next((a for a, w in info.items() if w.get("name") == name), None)
    return addr is not None and bool(client.processing().get(addr))


def _stored(out: Path) -> int:
    return len(SweepStore(out).manifest())


def test_driver_sigkill_then_resume(
    cluster: Cluster, scenario: str, reference: pd.DataFrame, tmp_path: Path
) -> None:
    out = tmp_path / "o"
    total = SEEDS * 2 // CHUNK
    cmd = [sys.executable, "-m", "edgeagree.cli", "sweep", scenario, "--grid", GRID[0],
           "--seeds", str(SEEDS), "--out", str(out), "--scheduler", cluster.address,
           "--chunk-size", str(CHUNK), "--no-plots", "--no-progress"]  # fmt: skip
    driver = subprocess.Popen(cmd, stdout=subprocess.DEVNULL, stderr=subprocess.PIPE)
    try:
        _wait(lambda: _stored(out) >= 3 or driver.poll() is not None, what="3 stored chunks")
        os.kill(driver.pid, signal.SIGKILL)
    finally:
        driver.wait(timeout=10)
    assert driver.returncode == -signal.SIGKILL, driver.stderr.read() if driver.stderr else ""
    driver.stderr.close() if driver.stderr else None
    store = SweepStore(out)
    keys = [c.key for c in plan_sweep(scenario, GRID, SEEDS, chunk_size=CHUNK).chunks]
    intact = store.intact_chunks(keys)
    assert 3 <= len(intact) < total  # killed mid-sweep
    before = {k: store.chunk_path(k).stat().st_mtime_ns for k in intact}
    res = _sweep(scenario, out, cluster.address, resume=True)
    assert res.chunks_reused == len(intact)
    assert res.chunks_computed == total - len(intact)  # nothing stored computed twice
    assert {k: store.chunk_path(k).stat().st_mtime_ns for k in intact} == before
    pd.testing.assert_frame_equal(res.runs, reference)
