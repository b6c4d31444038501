"""Issue 12: nothing lost on interruption, and Ctrl-C stops a run within about a second.

Each test runs the real command in a subprocess and sends a real signal at a moment the
subprocess reports itself: a write has started (the temporary file holds bytes and is being
fsynced), or the integration is under way. No fixed sleeps decide when the signal goes.
"""

from __future__ import annotations

import os
import signal
import subprocess
import sys
import textwrap
import time
from pathlib import Path

import pytest

SRC = str(Path(__file__).resolve().parents[1] / "src")

#: Runs ``edgeagree.cli.main(argv)`` with ``os.fsync`` patched: the first fsync of a temporary
#: file (``.tmp-<name>``, the one [atomic_write][edgeagree._files.atomic_write] renames into
#: place afterwards) whose name contains ``$BLOCK_ON`` prints ``WRITING`` and blocks until a
#: signal arrives.
BLOCKING_WRITE = textwrap.dedent(
    """
    import os, sys, time
    _fsync = os.fsync

    def fsync(fd):
        name = os.readlink(f"/proc/self/fd/{fd}")
        base = os.path.basename(name)
        if base.startswith(".tmp-" + os.environ["BLOCK_ON"]) and os.path.getsize(name) > 0:
            print("WRITING", name, flush=True)
            while True:
                time.sleep(0.01)
        return _fsync(fd)

    os.fsync = fsync
    from edgeagree.cli import main
    sys.exit(main(sys.argv[1:]))
    """
)

#: Prints ``RUNNING`` when the first compiled kernel call returns (the integration is under
#: way), then runs ``edgeagree.cli.main(argv)``, or ``simulate(...)`` of the Python API with no
#: progress callback when the first argument is ``api``.
REPORT_RUNNING = textwrap.dedent(
    """
    import sys
    from edgeagree import kernels

    def reporting(kernel):
        def call(*args, **kwargs):
            out = kernel(*args, **kwargs)
            print("RUNNING", flush=True)
            return out
        return call

    kernels.integrate_csr = reporting(kernels.integrate_csr)
    kernels.integrate_batch = reporting(kernels.integrate_batch)
    if sys.argv[1] == "api":
        from edgeagree.simulation import simulate
        try:
            simulate("paper-uniform", t_end=1e8, save_every=1000000)
        except KeyboardInterrupt:
            print("interrupted", file=sys.stderr)
            sys.exit(130)
        sys.exit(0)
    from edgeagree.cli import main
    sys.exit(main(sys.argv[1:]))
    """
)


#: Runs ``edgeagree.cli.main(argv)`` (or, when the first argument is ``api``, the same run
#: through the Python API: exit 130 on KeyboardInterrupt, any other exception a traceback) with
#: the event engine's 100th step (``_roots.advance``) preceded by a compiled kernel that spins
#: for a second or more and returns a tuple holding an array, as ``advance`` does. The kernel
#: itself writes ``RUNNING`` (libc ``write`` on fd 1), so the signal lands while compiled code
#: runs; numba's boxing of the array then calls back into Python (``_numba_unpickle``), where
#: Python raises the KeyboardInterrupt, which the tuple's boxing does not check for. A real
#: step is in compiled code only part of the time, so a Ctrl-C at a random moment meets this
#: case in some runs and not others; the spin makes it every run.
REPORT_EVENTS = textwrap.dedent(
    """
    import ctypes, math, sys
    import numba
    import numpy as np
    from edgeagree.simulation.events import engine

    write = ctypes.CDLL(None).write
    write.argtypes = (ctypes.c_int, ctypes.c_void_p, ctypes.c_size_t)
    write.restype = ctypes.c_ssize_t

    @numba.njit
    def spin(n, msg):
        write(1, msg.ctypes, msg.size)
        out = np.zeros(1)
        for i in range(n):
            out[0] = math.sin(out[0] + i)
        return out[0], out

    spin(1, np.zeros(0, dtype=np.uint8))  # compiled before the run starts
    advance = engine.advance
    calls = [0]

    def step(*args):
        calls[0] += 1
        if calls[0] == 100:
            engine.advance = advance  # the later steps call the kernel itself
            spin(100_000_000, np.frombuffer(b"RUNNING\\n", dtype=np.uint8).copy())
        return advance(*args)

    engine.advance = step
    if sys.argv[1] == "api":
        from edgeagree.scenario import as_scenario
        from edgeagree.simulation import simulate
        sc = as_scenario("paper-uniform").with_overrides({"simulation.method": "events"})
        try:
            simulate(sc, t_end=1e6, save_every=1000000)
        except KeyboardInterrupt:
            print("interrupted", file=sys.stderr)
            sys.exit(130)
        sys.exit(0)
    from edgeagree.cli import main
    sys.exit(main(sys.argv[1:]))
    """
)


def _env() -> dict[str, str]:
    return {**os.environ, "PYTHONPATH": SRC, "COLUMNS": "200"}


def _default_sigint() -> None:
    """In the child before exec: SIGINT as a terminal delivers it. A test runner started as a
    background job of a shell (``cmd &``) has SIGINT ignored, its children inherit that, and a
    Python started with SIGINT ignored keeps ignoring it (no KeyboardInterrupt to test)."""
    signal.signal(signal.SIGINT, signal.SIG_DFL)


def _start(script: str, *argv: str, cwd: Path, block_on: str = "") -> subprocess.Popen[str]:
    return subprocess.Popen(
        [sys.executable, "-c", script, *argv],
        cwd=cwd,
        env={**_env(), "BLOCK_ON": block_on},
        stdout=subprocess.PIPE,
        stderr=subprocess.PIPE,
        text=True,
        preexec_fn=_default_sigint,
    )


def _wait_for(proc: subprocess.Popen[str], word: str, timeout: float = 120.0) -> str:
    """The first stdout line starting with ``word`` (the subprocess is then at that point)."""
    deadline = time.monotonic() + timeout
    assert proc.stdout is not None
    while time.monotonic() < deadline:
        line = proc.stdout.readline()
        if line.startswith(word):
            return line
        if not line and proc.poll() is not None:
            break
    proc.kill()
    raise AssertionError(f"never saw {word!r}; stderr: {proc.communicate()[1][-2000:]}")


def _simulate(tmp: Path, out: str, *extra: str) -> None:
    subprocess.run(
        [sys.executable, "-m", "edgeagree.cli", "simulate", "paper-uniform", "--out", out,
         "--t-end", "5", "--no-progress", *extra],
        cwd=tmp, env=_env(), check=True, capture_output=True,
    )  # fmt: skip


@pytest.mark.parametrize(("sig", "code"), [(signal.SIGINT, 130), (signal.SIGTERM, 143)])
def test_interrupted_simulate_force_keeps_the_old_file(tmp_path, sig, code) -> None:
    """`simulate --force` over a good result, signalled while the new netCDF is written: the
    old file is intact (same bytes) and no temporary file is left."""
    _simulate(tmp_path, "run.nc")
    before = (tmp_path / "run.nc").read_bytes()
    proc = _start(
        BLOCKING_WRITE, "simulate", "paper-uniform", "--out", "run.nc", "--t-end", "7",
        "--force", "--no-progress", cwd=tmp_path, block_on="run.nc",
    )  # fmt: skip
    line = _wait_for(proc, "WRITING")
    assert ".tmp-run.nc" in line
    proc.send_signal(sig)
    _, err = proc.communicate(timeout=60)
    assert proc.returncode == code, err
    assert "Traceback" not in err
    assert (tmp_path / "run.nc").read_bytes() == before
    assert [p.name for p in tmp_path.iterdir()] == ["run.nc"]


def test_interrupted_first_write_leaves_nothing(tmp_path) -> None:
    """Without --force and no old file: an interrupted write leaves no file that would block
    the rerun, and the rerun succeeds."""
    proc = _start(
        BLOCKING_WRITE, "simulate", "paper-uniform", "--out", "new.nc", "--t-end", "5",
        "--no-progress", cwd=tmp_path, block_on="new.nc",
    )  # fmt: skip
    _wait_for(proc, "WRITING")
    proc.send_signal(signal.SIGTERM)
    proc.communicate(timeout=60)
    assert list(tmp_path.iterdir()) == []
    _simulate(tmp_path, "new.nc")
    assert (tmp_path / "new.nc").stat().st_size > 1000


SWEEP = ["sweep", "paper-uniform", "--grid", "quantizer.delta=0.5,1", "--set",
         "simulation.t_end=2", "--scheduler", "synchronous", "--no-plots", "--no-progress",
         "--out", "sw"]  # fmt: skip


@pytest.mark.parametrize(
    "name",
    # one write in the default tier; the other three the same path, a sweep each (slow)
    [*(pytest.param(n, marks=pytest.mark.slow) for n in ("sweep.json", "runs.parquet",
                                                          "summary.csv")), "results.nc"],
)  # fmt: skip
def test_interrupted_sweep_writes_leave_no_temporary_file(tmp_path, name) -> None:
    """A sweep signalled while writing ``name``: no temporary file is left, no half file is
    there, and the sweep is then completed (``--resume``, or a fresh start when even
    ``sweep.json`` was not written)."""
    proc = _start(BLOCKING_WRITE, *SWEEP, cwd=tmp_path, block_on=name)
    _wait_for(proc, "WRITING")
    proc.send_signal(signal.SIGINT)
    _, err = proc.communicate(timeout=60)
    assert proc.returncode == 130, err
    files = (
        sorted(p.name for p in (tmp_path / "sw").rglob("*")) if (tmp_path / "sw").exists() else []
    )
    assert not [n for n in files if n.startswith(".tmp-")], files
    assert name not in files
    again = [*SWEEP, "--resume"] if "sweep.json" in files else SWEEP
    done = subprocess.run(
        [sys.executable, "-m", "edgeagree.cli", *again],
        cwd=tmp_path, env=_env(), capture_output=True, text=True, timeout=300,
    )  # fmt: skip
    assert done.returncode == 0, done.stderr
    assert (tmp_path / "sw" / name).is_file()


def test_interrupted_sweep_keeps_old_results(tmp_path) -> None:
    """`sweep --resume` over a finished sweep, signalled while rewriting ``runs.csv``: the
    old ``runs.csv`` keeps its bytes."""
    subprocess.run([sys.executable, "-m", "edgeagree.cli", *SWEEP], cwd=tmp_path, env=_env(),
                   check=True, capture_output=True)  # fmt: skip
    before = (tmp_path / "sw" / "runs.csv").read_bytes()
    proc = _start(BLOCKING_WRITE, *SWEEP, "--resume", cwd=tmp_path, block_on="runs.csv")
    _wait_for(proc, "WRITING")
    proc.send_signal(signal.SIGTERM)
    _, err = proc.communicate(timeout=60)
    assert proc.returncode == 143, err
    assert (tmp_path / "sw" / "runs.csv").read_bytes() == before
    assert not list((tmp_path / "sw").rglob(".tmp-*"))


CLI_LONG = ["simulate", "paper-uniform", "--out", "long.nc", "--t-end", "1e8",
            "--save-every", "1000000"]  # fmt: skip


@pytest.mark.parametrize("argv", [CLI_LONG, [*CLI_LONG, "--no-progress"], ["api"]])
def test_ctrl_c_stops_a_long_run_within_a_second(tmp_path, argv) -> None:
    """A 10^10-step run (hours) is stopped by a real SIGINT within about a second, with a
    progress bar, without one, and from the Python API without a progress callback: the
    kernel runs in time slices of ~0.25 s."""
    proc = _start(REPORT_RUNNING, *argv, cwd=tmp_path)
    _wait_for(proc, "RUNNING")
    sent = time.monotonic()
    proc.send_signal(signal.SIGINT)
    assert proc.stderr is not None
    seen = ""
    while "interrupted" not in seen and (line := proc.stderr.readline()):
        seen += line
    elapsed = time.monotonic() - sent  # the run stopped and said so (before the exit)
    _, err = proc.communicate(timeout=30)
    assert proc.returncode == 130, seen + err
    assert "interrupted" in seen and "Traceback" not in seen + err
    assert elapsed < 2.0, f"took {elapsed:.2f} s to stop"
    assert list(tmp_path.iterdir()) == []


def test_interrupted_figure_write_leaves_no_temporary_file(tmp_path) -> None:
    """A sweep's figure (PNG) being written when SIGTERM arrives: no temporary file, no
    half figure."""
    argv = [a for a in SWEEP if a != "--no-plots"]
    proc = _start(BLOCKING_WRITE, *argv, cwd=tmp_path, block_on="plot_")
    line = _wait_for(proc, "WRITING")
    proc.send_signal(signal.SIGTERM)
    _, err = proc.communicate(timeout=60)
    assert proc.returncode == 143, err
    assert "terminated" in err and "Traceback" not in err
    figure = Path(line.split()[1]).name.split("-")[1]
    assert not list((tmp_path / "sw").glob(".tmp-*"))
    assert not (tmp_path / "sw" / figure).exists()
    assert (tmp_path / "sw" / "results.nc").is_file()  # the results came before the figures


EVENTS_LONG = ["simulate", "paper-uniform", "--out", "ev.nc", "--method", "events",
               "--t-end", "1e6", "--save-every", "1000000", "--no-progress"]  # fmt: skip


@pytest.mark.parametrize("argv", [EVENTS_LONG, ["api"]])
def test_ctrl_c_stops_an_event_run_cleanly(tmp_path, argv) -> None:
    """SIGINT while the event engine is in a compiled kernel: exit 130 and "interrupted", no
    traceback. It used to end in ``SystemError: CPUDispatcher(<function ...>) returned a
    result with an exception set`` and exit status 1 (in about half of the plain Ctrl-Cs of
    an events run: see ``REPORT_EVENTS``)."""
    proc = _start(REPORT_EVENTS, *argv, cwd=tmp_path)
    _wait_for(proc, "RUNNING")
    proc.send_signal(signal.SIGINT)
    _, err = proc.communicate(timeout=60)
    assert proc.returncode == 130, err
    assert "Traceback" not in err and "SystemError" not in err, err
    assert err.strip().splitlines()[-1].endswith("interrupted"), err
    if argv != ["api"]:
        assert err.strip() == "edgeagree: interrupted"
    assert list(tmp_path.iterdir()) == []


def _numba_error(interrupt: bool) -> SystemError:
    """``SystemError`` as numba raises it, caused by a KeyboardInterrupt or by nothing."""
    msg = "CPUDispatcher(<function scan_rows>) returned a result with an exception set"
    try:
        raise KeyboardInterrupt
    except KeyboardInterrupt as ki:
        err = SystemError(msg)
        err.__cause__ = ki if interrupt else None
        err.__context__ = ki if interrupt else None
        return err


@pytest.mark.parametrize("interrupt", [True, False])
def test_cli_treats_an_error_caused_by_ctrl_c_as_an_interruption(
    tmp_path, monkeypatch, capsys, interrupt
) -> None:
    """Whatever kernel numba's ``SystemError`` comes from, a KeyboardInterrupt among its causes
    makes it "interrupted" and status 130 (unfixed: the traceback, status 1); without one it
    is a bug and propagates."""
    from edgeagree import simulation
    from edgeagree.cli import main

    def run(*args: object, **kwargs: object) -> None:
        raise _numba_error(interrupt)

    monkeypatch.setattr(simulation, "simulate", run)
    argv = ["simulate", "paper-uniform", "--out", str(tmp_path / "x.nc"), "--no-progress"]
    if not interrupt:
        with pytest.raises(SystemError):
            main(argv)
        return
    assert main(argv) == 130
    assert capsys.readouterr().err == "edgeagree: interrupted\n"
    assert list(tmp_path.iterdir()) == []


def _numba_error_from_sigterm() -> SystemError:
    """numba's ``SystemError`` for a SIGTERM (the CLI's `Terminated`) that lands in a compiled
    function's return, the `Terminated` as its cause."""
    from edgeagree.errors import Terminated

    try:
        raise Terminated(143)
    except Terminated as term:
        err = SystemError("CPUDispatcher(<function advance>) returned a result with an "
                          "exception set")  # fmt: skip
        err.__cause__ = err.__context__ = term
        return err


def test_cli_treats_an_error_caused_by_sigterm_as_termination(tmp_path, monkeypatch, capsys):
    """A SIGTERM inside a compiled call (numba's ``SystemError`` with the `Terminated` as its
    cause): "terminated" and status 143 for a run (unfixed: the traceback, status 1), and for
    a synchronous sweep also what it stored and how to complete it."""
    from edgeagree import simulation
    from edgeagree.cli import main
    from edgeagree.sweep import run as sweep_run

    def run(*args: object, **kwargs: object) -> None:
        raise _numba_error_from_sigterm()

    monkeypatch.setattr(simulation, "simulate", run)
    argv = ["simulate", "paper-uniform", "--out", str(tmp_path / "x.nc"), "--no-progress"]
    assert main(argv) == 143
    assert capsys.readouterr().err == "edgeagree: terminated\n"
    monkeypatch.setattr(sweep_run, "_execute", run)
    monkeypatch.chdir(tmp_path)
    sweep = ["sweep", "paper-uniform", "--grid", "quantizer.delta=0.5,1", "--seeds", "1",
             "--scheduler", "synchronous", "--no-plots", "--no-progress",
             "--out", "sw"]  # fmt: skip
    with pytest.raises(SystemExit) as stop:
        main(sweep)
    assert stop.value.code == 143
    assert capsys.readouterr().err.splitlines()[-2:] == [
        "edgeagree: terminated",
        "edgeagree: 0 of 1 chunk (0 of 2 runs) stored in sw; complete the sweep with: "
        "edgeagree sweep --resume --out sw",
    ]


#: Runs ``edgeagree.cli.main(argv)`` with the sweep's third chunk write held: it prints
#: ``STORED 2`` (two chunks are stored) and waits for a signal before writing the third.
HOLD_THIRD_CHUNK = textwrap.dedent(
    """
    import sys, time
    from edgeagree.sweep.store import SweepStore

    write_chunk = SweepStore.write_chunk
    calls = [0]

    def holding(self, output):
        calls[0] += 1
        if calls[0] == 3:
            print("STORED 2", flush=True)
            while True:
                time.sleep(0.01)
        return write_chunk(self, output)

    SweepStore.write_chunk = holding
    from edgeagree.cli import main
    sys.exit(main(sys.argv[1:]))
    """
)

DASK_SWEEP = ["sweep", "paper-uniform", "--grid", "quantizer.delta=0.5,1", "--seeds", "3",
              "--chunk-size", "1", "--set", "simulation.t_end=2", "--workers", "2",
              "--no-plots", "--no-progress", "--out", "sw"]  # fmt: skip


@pytest.mark.parametrize(
    ("sig", "code", "word"),
    [(signal.SIGINT, 130, "interrupted"), (signal.SIGTERM, 143, "terminated")],
)
def test_ctrl_c_of_a_sweep_on_worker_processes_is_one_message(tmp_path, sig, code, word) -> None:
    """SIGINT to the process group (as a terminal's Ctrl-C, or ``timeout -s INT``) during a
    sweep on the default local cluster of worker processes: exit 130, no traceback from the
    workers (unfixed: each printed its interrupted event loop's KeyboardInterrupt and
    CancelledError), the line saying what is stored and the command that completes it; that
    command then computes only the missing chunks. SIGTERM to the group (a batch system's
    time limit) the same, with exit 143 (unfixed: "terminated" alone, nothing on what was
    stored)."""
    proc = subprocess.Popen(
        [sys.executable, "-c", HOLD_THIRD_CHUNK, *DASK_SWEEP], cwd=tmp_path, env=_env(),
        stdout=subprocess.PIPE, stderr=subprocess.PIPE, text=True,
        preexec_fn=_own_group_default_sigint,
    )  # fmt: skip
    _wait_for(proc, "STORED 2")
    os.killpg(proc.pid, sig)
    _, err = proc.communicate(timeout=60)
    assert proc.returncode == code, err
    assert "Traceback" not in err and "Error" not in err, err
    assert err.strip().splitlines() == [
        f"edgeagree: {word}",
        "edgeagree: 2 of 6 chunks (2 of 6 runs) stored in sw; complete the sweep with: "
        "edgeagree sweep --resume --out sw",
    ], err
    assert len(list((tmp_path / "sw" / "chunks").glob("*.parquet"))) == 2
    done = subprocess.run(
        [sys.executable, "-m", "edgeagree.cli", "sweep", "--resume", "--out", "sw",
         "--scheduler", "synchronous", "--no-plots", "--no-progress"],
        cwd=tmp_path, env=_env(), capture_output=True, text=True, timeout=300,
    )  # fmt: skip
    assert done.returncode == 0, done.stderr
    assert "6 runs in 6 chunks (4 computed, 2 reused)" in done.stdout, done.stdout
    assert (tmp_path / "sw" / "results.nc").is_file()


def _own_group_default_sigint() -> None:
    """The child leads its own process group (its workers join it, as under a terminal),
    with SIGINT as a terminal delivers it (see `_default_sigint`)."""
    os.setpgid(0, 0)
    _default_sigint()


SLOW_MARKING = textwrap.dedent(
    """
    import os

    _seen = [False]


    def marking(x, v, t, **params):
        # -0.01 v; a file RUN-<pid> in MARK_DIR at the first evaluation in each process
        if not _seen[0]:
            _seen[0] = True
            open(os.path.join(os.environ["MARK_DIR"], f"RUN-{os.getpid()}"), "w").close()
        return -0.01 * v
    """
)

EVENTS_POOL = textwrap.dedent(
    """
    import sys
    from edgeagree.scenario import load_scenario
    from edgeagree.simulation import simulate_batch

    if __name__ == "__main__":
        sc = load_scenario("paper-uniform").with_overrides({
            "agents.model": "slowmark:marking", "agents.params": {},
            "simulation.method": "events", "simulation.t_end": 1e6,
            "simulation.save_every": 1000000, "simulation.workers": 2})
        try:
            simulate_batch(sc, seeds=range(4))
        except KeyboardInterrupt:
            print("interrupted", file=sys.stderr)
            sys.exit(130)
    """
)


def _alive(pid: int) -> bool:
    """Whether ``pid`` runs (a zombie, exited but not yet reaped, does not)."""
    try:
        os.kill(pid, 0)
    except ProcessLookupError:
        return False
    try:
        return Path(f"/proc/{pid}/stat").read_text().rsplit(")", 1)[1].split()[0] != "Z"
    except OSError:
        return True


def test_ctrl_c_of_an_events_batch_on_worker_processes_stops_them(tmp_path) -> None:
    """SIGINT to the process alone (``kill -INT``) while an events batch runs on
    ``simulation.workers = 2``: exit 130 at once, and the workers are gone (unfixed: the
    pool's shutdown waited for the runs under way and those queued behind them, hours here)."""
    (tmp_path / "slowmark.py").write_text(SLOW_MARKING)
    env = {**_env(), "PYTHONPATH": f"{tmp_path}{os.pathsep}{SRC}", "MARK_DIR": str(tmp_path)}
    proc = subprocess.Popen(
        [sys.executable, "-c", EVENTS_POOL], cwd=tmp_path, env=env, stdout=subprocess.PIPE,
        stderr=subprocess.PIPE, text=True, preexec_fn=_default_sigint,
    )  # fmt: skip
    workers: list[int] = []
    try:
        deadline = time.monotonic() + 120
        while time.monotonic() < deadline and proc.poll() is None and len(workers) < 2:
            time.sleep(0.1)  # the model marks its first call: the validation's, then a worker's
            marks = (int(p.name[4:]) for p in tmp_path.glob("RUN-*"))
            workers = [pid for pid in marks if pid != proc.pid]
        assert len(workers) == 2, proc.communicate(timeout=60)
        start = time.monotonic()
        proc.send_signal(signal.SIGINT)
        _, err = proc.communicate(timeout=60)
        assert proc.returncode == 130 and "interrupted" in err, err
        assert time.monotonic() - start < 30
        deadline = time.monotonic() + 10
        while time.monotonic() < deadline and any(_alive(pid) for pid in workers):
            time.sleep(0.1)
        assert not any(_alive(pid) for pid in workers)
    finally:
        for pid in [*workers, proc.pid]:
            if _alive(pid):
                os.kill(pid, signal.SIGKILL)
