"""The sweep: plan, check the folder, run the missing chunks, assemble and write the results.

[run_sweep][edgeagree.sweep.run_sweep] validates everything (grid, counts, limits, the output
folder, the scheduler) before anything runs, runs the chunks that are not stored yet, and
writes ``runs.parquet``, ``runs.csv``, ``summary.csv`` and ``results.nc``. It draws no figure:
the caller does, with [plot_sweep][edgeagree.plots.plot_sweep] (``edgeagree sweep`` does so
after the sweep returns).
"""

from __future__ import annotations

import contextlib
import shlex
import time
from collections.abc import Callable, Iterator, Sequence
from pathlib import Path
from typing import Any

from .._validate import positive_int
from ..errors import Terminated, interrupt_in, terminated_in
from ..integrators import METHODS
from ..kernels import logcells
from ..metrics import DEFAULT_TAIL, DEFAULT_WINDOW
from .chunk import Runner
from .executors import Executor, open_executor
from .grid import GridSpec
from .plan import (
    DEFAULT_CHUNK_SIZE,
    DEFAULT_MAX_RUNS,
    ChunkTask,
    ScenarioSpec,
    Streams,
    SweepPlan,
    option_error,
    plan_sweep,
)
from .results import SweepResult, assemble_runs, summarize, to_dataset
from .store import SweepStore, write_results

__all__ = ["SweepInterrupted", "run_sweep"]


def plural(n: int, word: str) -> str:
    """``"1 chunk"``, ``"3 chunks"``: a count and its noun, for the sweep's messages."""
    return f"{n} {word}" if n == 1 else f"{n} {word}s"


class SweepInterrupted(KeyboardInterrupt):
    """Ctrl-C stopped a sweep after its folder was set up: what is stored, and how to
    complete it.

    Every chunk written before the interruption is kept (each is written atomically), so
    ``run_sweep(..., resume=True)`` (``edgeagree sweep --resume --out OUT``) computes only the
    others.

    Attributes
    ----------
    out : Path
    chunks_kept, chunks_total, runs_kept, runs_total : int
    cli_message : str
        The same, with the command that completes the sweep.
    """

    def __init__(self, out: Path, chunks: tuple[int, int], runs: tuple[int, int]):
        self.out = out
        (self.chunks_kept, self.chunks_total), (self.runs_kept, self.runs_total) = chunks, runs
        kept = (
            f"{self.chunks_kept} of {plural(self.chunks_total, 'chunk')} "
            f"({self.runs_kept} of {plural(self.runs_total, 'run')}) stored in {out}"
        )
        super().__init__(f"sweep interrupted: {kept}; complete it with resume=True")
        self.cli_message = (
            f"{kept}; complete the sweep with: edgeagree sweep --resume --out "
            f"{shlex.quote(str(out))}"
        )


def _resolve_chunk_size(store: SweepStore, chunk_size: int | None, resume: bool) -> int:
    meta = store.stored_meta() if resume else None
    stored = None if meta is None else int(meta.get("chunk_size", DEFAULT_CHUNK_SIZE))
    if chunk_size is None:
        return stored if stored is not None else DEFAULT_CHUNK_SIZE
    chunk_size = positive_int("chunk_size", chunk_size)
    if stored is not None and chunk_size != stored:
        msg = f"{store.out} was started with chunk size {stored}, got {chunk_size}; resume with "
        raise option_error(
            msg + "the same chunk_size (or leave it out)", "chunk_size",
            msg + "the same --chunk-size (or leave it out)", "--chunk-size",
        )  # fmt: skip
    return chunk_size


def run_sweep(
    scenarios: ScenarioSpec,
    grid: GridSpec,
    seeds: int,
    out: str | Path,
    *,
    scheduler: str | None = None,
    workers: int | None = None,
    processes: bool = True,
    resume: bool = False,
    chunk_size: int | None = None,
    max_runs: int = DEFAULT_MAX_RUNS,
    yes: bool = False,
    streams: Streams = "common",
    save_trajectories: int = 0,
    tail: float = DEFAULT_TAIL,
    window: Sequence[float] = DEFAULT_WINDOW,
    progress: bool = False,
    runner: Runner | None = None,
    connect_timeout: float = 10.0,
    force: bool = False,
) -> SweepResult:
    """Run a sweep (or complete one with ``resume=True``) and write its results to ``out``.

    Parameters
    ----------
    scenarios, grid, seeds : see [plan_sweep][edgeagree.sweep.plan_sweep].
    out : path
        Output folder (see [edgeagree.sweep][edgeagree.sweep] for its contents).
    scheduler : str, optional
        ``"tcp://host:port"`` of a running Dask scheduler, ``"synchronous"`` for no Dask, or
        ``None`` (default) for an in-process ``LocalCluster``.
    workers : int, optional
        Workers of the local cluster (default: the usable CPU cores).
    processes : bool
        Local workers as processes (default: the kernel and the metrics then run in parallel
        whatever they do with the GIL, and a crashing worker cannot take the driver down).
    resume : bool
        Complete the sweep stored in ``out``: keep every intact chunk, redo the others. An
        ``out`` that holds no sweep is an error (nothing to resume).
    chunk_size : int, optional
        Runs per task (default [DEFAULT_CHUNK_SIZE][edgeagree.sweep.DEFAULT_CHUNK_SIZE], or
        the stored one on resume).
    max_runs, yes : int, bool
        A sweep of more than ``max_runs`` runs is refused unless ``yes``.
    streams : {"common", "independent"}
        See [run_seed][edgeagree.sweep.run_seed].
    save_trajectories : int
        Keep at most this many samples of each run's trajectory (0: none).
    tail, window : metric settings (see [edgeagree.metrics][edgeagree.metrics]).
    progress : bool
        Show a progress bar (runs done, runs per second, time left) on stderr.
    runner : callable, optional
        Replaces the batched kernel (see [compute_chunk][edgeagree.sweep.compute_chunk]); must
        be importable by the workers.
    connect_timeout : float
        Seconds to wait for a scheduler and its first worker.
    force : bool
        Write into ``out`` although it is neither new, nor empty, nor this sweep's folder (an
        old sweep there is replaced).

    Returns
    -------
    SweepResult

    Raises
    ------
    ConfigError
        Every check of the input (grid fields, counts, limits, the output folder, the
        scheduler) happens before anything runs.
    SweepInterrupted
        (a `KeyboardInterrupt`) on Ctrl-C once the folder is set up, saying how many chunks
        are stored; ``resume=True`` completes the sweep.
    """
    store = SweepStore(out)
    size = _resolve_chunk_size(store, chunk_size, resume)
    plan = plan_sweep(
        scenarios, grid, seeds, chunk_size=size, streams=streams,
        save_trajectories=save_trajectories, tail=tail, window=window,
        max_runs=None if yes else max_runs,
    )  # fmt: skip
    identity = plan.identity()
    store.check(identity, resume, force)
    with store.lock():
        if force and not resume:
            store.clear()
        with open_executor(scheduler, workers, processes=processes,
                           connect_timeout=connect_timeout) as ex:  # fmt: skip
            store.init(identity, size)
            done = store.intact_chunks([c.key for c in plan.chunks]) if resume else set()
            todo = [c for c in plan.chunks if c.key not in done]
            start = time.perf_counter()
            written: list[int] = []  # the sizes of the chunks stored by this call
            try:
                if runner is None:
                    prepare_log_tables(todo)
                _execute(ex, todo, runner, store, plan, progress, written)
            except BaseException as exc:  # Ctrl-C or SIGTERM, or an error that carries one
                term = terminated_in(exc)  # SIGTERM in the command line: say what is kept
                if term is not None:
                    kept = Terminated(term.code)
                    kept.cli_message = _interrupted(store, plan, todo, written).cli_message
                    raise kept from exc
                if interrupt_in(exc) is None:
                    raise
                raise _interrupted(store, plan, todo, written) from exc
            seconds = time.perf_counter() - start
        return _finish(plan, store, ex.description, seconds, todo)


def _interrupted(
    store: SweepStore, plan: SweepPlan, todo: Sequence[ChunkTask], written: Sequence[int]
) -> SweepInterrupted:
    missing = sum(c.size for c in todo) - sum(written)
    chunks = (len(plan.chunks) - len(todo) + len(written), len(plan.chunks))
    return SweepInterrupted(store.out, chunks, (plan.num_runs - missing, plan.num_runs))


def _log_evaluations(sc: dict[str, Any]) -> float:
    """Evaluations of the quantizer one run of the scenario ``sc`` (a dict) makes on the
    compiled fixed-step path: two per edge component at every stage (or every sample); 0 where
    the tables are not used (other quantizers, the event engine, user models)."""
    sim, agents = sc["simulation"], sc["agents"]
    tab = METHODS.get(sim["method"])
    if sc["quantizer"]["kind"] != "logarithmic" or tab is None or ":" in agents["model"]:
        return 0.0
    period = sim.get("sample_period")
    samples = sim["t_end"] / period if period else tab.b.size * sim["t_end"] / sim["dt"]
    return logcells.evaluations(len(sc["graph"]["edges"]), agents["dim"], samples)


def prepare_log_tables(todo: Sequence[ChunkTask]) -> list[float]:
    """Build the logarithmic map's cell tables (`edgeagree.kernels.logcells`) of every step
    whose runs, over the whole sweep, pay for them, so that the chunks load them from disk
    instead of each deciding alone (a chunk of 25 paper runs does not pay for a build; 100
    such runs do). Returns the steps built or found. Workers that do not share this machine's
    cache folder decide for themselves, as before."""
    totals: dict[float, float] = {}
    for task in todo:
        n = _log_evaluations(task.scenario)
        for d in task.delta if n else ():
            totals[d] = totals.get(d, 0.0) + n
    ready = [d for d, n in totals.items() if logcells.worth_building(d, n)]
    return [d for d in ready if logcells.cells_for(d) is not None]


def _execute(
    ex: Executor,
    todo: Sequence[ChunkTask],
    runner: Runner | None,
    store: SweepStore,
    plan: SweepPlan,
    progress: bool,
    written: list[int],
) -> None:
    """Run ``todo`` and store each chunk as it comes; ``written`` gets the size of each."""
    reused = plan.num_runs - sum(c.size for c in todo)
    with _progress(progress, plan.num_runs, reused, ex) as advance:
        for output in ex.run(todo, runner):
            store.write_chunk(output)
            written.append(len(output.table))
            advance(len(output.table))


@contextlib.contextmanager
def _progress(show: bool, total: int, reused: int, ex: Executor) -> Iterator[Callable[[int], None]]:
    if not show:
        yield lambda n: None
        return
    from rich.console import Console
    from rich.progress import (
        BarColumn,
        MofNCompleteColumn,
        Progress,
        TextColumn,
        TimeRemainingColumn,
    )

    console = Console(stderr=True, highlight=False)
    console.print(f"edgeagree sweep: {plural(total, 'run')} on {ex.description}")
    if ex.dashboard:
        console.print(f"Dask dashboard: {ex.dashboard}")
    if reused:
        console.print(f"resuming: {plural(reused, 'run')} already stored")
    columns = (
        TextColumn("runs"), BarColumn(), MofNCompleteColumn(),
        TextColumn("{task.fields[rate]}"), TextColumn("left"), TimeRemainingColumn(),
    )  # fmt: skip
    start, state = time.perf_counter(), {"n": 0}
    with Progress(*columns, console=console, transient=False) as bar:
        task = bar.add_task("runs", total=total, completed=reused, rate="")

        def advance(n: int) -> None:
            state["n"] += n
            rate = state["n"] / max(time.perf_counter() - start, 1e-9)
            bar.update(task, advance=n, rate=f"{rate:.1f} runs/s")

        yield advance


def _finish(
    plan: SweepPlan, store: SweepStore, executor: str, seconds: float, todo: Sequence[ChunkTask]
) -> SweepResult:
    runs = assemble_runs(plan, store)
    summary = summarize(runs, plan)
    ds = to_dataset(runs, plan)
    files = write_results(store.out, runs, summary, ds)
    n_computed = len(todo)
    return SweepResult(
        store.out, plan, runs, summary, ds, len(plan.chunks), n_computed,
        len(plan.chunks) - n_computed, seconds, sum(c.size for c in todo), tuple(files),
        executor,
    )  # fmt: skip
