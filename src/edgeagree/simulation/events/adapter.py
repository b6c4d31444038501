"""The event-driven engine behind the simulation interface: ``simulation.method = "events"``.

[EventEngine][edgeagree.simulation.events.adapter.EventEngine] runs
[integrate_events][edgeagree.simulation.events.engine.integrate_events] once per run of a batch
(each run is a pure function of its inputs, so a batch equals a loop over single runs bit for
bit, whatever the order), at the problem's save times, and returns the same
[RawRun][edgeagree.simulation.engine.RawRun] as the fixed-step engine. It adds to the dataset:

| variable | dims | meaning |
|---|---|---|
| `sliding_channels` | (run,) time | velocity channels sliding at the save time |
| `sliding_fraction` | (run,) | fraction of the run with at least one channel sliding |
| `channel_sliding` | (run,) edge, component | fraction of the run each `v_e` channel slides |
| `event_count` | (run,) event_kind | events of each kind |
| `event_time`, `event_edge`, `event_component`, `event_variable`, `event_kind`, `event_where` | event | the event log (with `event_run` in a batch) |

The fixed step ``dt`` is not used for integrating; it is the unit of the save grid. With
``workers > 1`` (``simulation.workers``) the runs of a batch go to a pool of that many spawned
processes, in contiguous chunks, and come back in order: the same bits as in this process.
"""

from __future__ import annotations

import pickle
from collections.abc import Mapping, Sequence
from concurrent.futures import Future, ProcessPoolExecutor
from concurrent.futures.process import BrokenProcessPool
from multiprocessing import get_context
from typing import Any, ClassVar

import numpy as np
from numpy.typing import NDArray

from ..._sizes import check_event_size
from ...errors import ConfigError
from ..engine import ENGINES, Engine, Progress, RawRun
from ..problem import Gains, Problem
from .engine import integrate_events
from .result import EVENT_KINDS, EventRun

__all__ = ["STATUS_CODES", "EventEngine"]

Array = NDArray[np.float64]

#: The engine's ``status`` codes (0 is ``"ok"``; the divergence codes 1-3 are the kernels').
STATUS_CODES = {"zeno": 20, "interrupted": 21, "diverged": 22}


class EventEngine(Engine):
    """Filippov solutions: exact between switching events, sliding modes computed."""

    name = "events"
    status_names: ClassVar[Mapping[int, str]] = {c: n for n, c in STATUS_CODES.items()}

    def run(
        self, problem: Problem, X: Array, V: Array, gains: Gains, progress: Progress = None
    ) -> RawRun:
        """Integrate each run with [integrate_events][edgeagree.simulation.events.engine.integrate_events]."""
        t_save = problem.save_times()
        tol = float(problem.options.get("event_tol", 1e-10))
        B = X.shape[0]
        kw: list[dict[str, Any]] = [
            {
                "alpha": float(gains.alpha[b]),
                "beta": float(gains.beta[b]),
                "t_save": t_save,
                "event_tol": (tol, tol),
                "sample_period": problem.sample_period or None,
                "max_state": problem.max_state,
                "log_floor": float(problem.options.get("log_floor", 1e-6)),
            }
            for b in range(B)
        ]
        jobs = [(gains.quantizers[b], X[b], V[b], kw[b]) for b in range(B)]
        workers = min(int(problem.options.get("workers", 1)), B)
        if workers > 1:
            runs = _in_pool(problem, jobs, workers, progress)
        else:
            runs = []
            for b, (q, x, v, k) in enumerate(jobs):
                tick = None if progress is None else _scaled(progress, b, B)
                runs.append(integrate_events(problem.graph, problem.model, q, x, v, **k,
                                             progress=tick))  # fmt: skip
        return _raw(runs, t_save, problem, B)

    def check_size(
        self, nodes: int, edges: int, dim: int, processes: int, max_bytes: float | None
    ) -> None:
        """The loop's dense matrices, ``8 (2 n^2 + 5 m n)`` bytes per process (see
        ``edgeagree._sizes.event_bytes``), against ``max_bytes``."""
        check_event_size(
            nodes, edges, dim, max_bytes, processes=processes,
            raise_with="max_bytes, simulation.max_bytes in a scenario, --max-bytes",
        )  # fmt: skip

    def attrs(self, problem: Problem) -> dict[str, Any]:
        """The event tolerance and the save grid's unit."""
        return {
            "method": "events",
            "event_tol": float(problem.options.get("event_tol", 1e-10)),
            "log_floor": float(problem.options.get("log_floor", 1e-6)),
            "dt": problem.dt,
            "integration": "event-driven Filippov solution (exact between events)",
        }


ENGINES["events"] = EventEngine()


def _chunk(graph: Any, model: Any, jobs: Sequence[tuple[Any, ...]]) -> list[EventRun]:
    """One pool task: consecutive runs of a batch (module level, so that it pickles)."""
    return [integrate_events(graph, model, q, x, v, **k) for q, x, v, k in jobs]


def _in_pool(
    problem: Problem, jobs: list[tuple[Any, ...]], workers: int, progress: Progress
) -> list[EventRun]:
    """The runs in ``workers`` spawned processes, about four chunks per process, in order."""
    try:
        pickle.dumps((problem.graph, problem.model, jobs[0]))
    except Exception as exc:  # a lambda, a class in __main__, an open file...
        raise ConfigError(
            f"simulation.workers = {workers} sends the runs to other processes, but the model "
            f"or graph does not pickle ({type(exc).__name__}: {exc}); define the model in an "
            "importable module, or set simulation.workers = 1",
            field="simulation.workers",
        ) from exc
    B = len(jobs)
    size = max(1, -(-B // (4 * workers)))
    parts = [jobs[i : i + size] for i in range(0, B, size)]
    pool = ProcessPoolExecutor(max_workers=workers, mp_context=get_context("spawn"))
    try:
        futures: list[Future[list[EventRun]]] = [
            pool.submit(_chunk, problem.graph, problem.model, part) for part in parts
        ]
        out: list[EventRun] = []
        for i, fut in enumerate(futures):
            try:
                out.extend(fut.result())
            except BrokenProcessPool as exc:
                raise ConfigError(
                    f"a process of the pool of simulation.workers = {workers} died ({exc}); "
                    "rerun with simulation.workers = 1 to see the error in this process",
                    field="simulation.workers",
                ) from exc
            if progress is not None:
                progress(min(1.0, (i + 1) * size / B))
        return out
    except BaseException:  # Ctrl-C, an error: the runs under way are not waited for
        _stop_workers(pool)
        raise
    finally:
        pool.shutdown(wait=True, cancel_futures=True)


def _stop_workers(pool: ProcessPoolExecutor) -> None:
    """Terminate the pool's processes. ``shutdown(cancel_futures=True)`` cancels the tasks
    not yet sent, but a worker whose own run a Ctrl-C of the whole process group did not reach
    (or a Ctrl-C sent to this process alone) went on with its run, and its queued ones, for
    as long as they took: hours for a long horizon. ``terminate_workers`` from Python 3.14."""
    stop = getattr(pool, "terminate_workers", None)
    if stop is not None:
        stop()
        return
    for proc in list((getattr(pool, "_processes", None) or {}).values()):
        proc.terminate()


def _scaled(progress: Any, b: int, B: int) -> Any:
    return lambda f: progress((b + f) / B)


def _raw(runs: list[EventRun], t_save: Array, p: Problem, B: int) -> RawRun:
    xs = np.stack([r.x for r in runs], axis=1)
    vs = np.stack([r.v for r in runs], axis=1)
    status = np.array([STATUS_CODES.get(r.status, 0) for r in runs], dtype=np.int64)
    stop_time = np.array([np.nan if r.ok else r.stop_time for r in runs])
    last = np.array(
        [len(t_save) - 1 if r.ok else max(0, int(np.searchsorted(t_save, r.stop_time, "right")) - 1)
         for r in runs],
        dtype=np.int64,
    )  # fmt: skip
    g = p.graph
    dim = p.model.dim
    extra = {
        "sliding_channels": (
            ("time",),
            np.stack([_sliding_count(r, t_save) for r in runs]),
            {"long_name": "velocity channels sliding (Filippov) at the save time", "units": "1"},
        ),
        "sliding_fraction": (
            (),
            np.array([r.sliding_fraction for r in runs]),
            {"long_name": "fraction of the run with a channel sliding", "units": "1"},
        ),
        "channel_sliding": (
            ("edge", "component"),
            np.stack([_channels(r, g.num_edges, dim) for r in runs]),
            {"long_name": "fraction of the run each v_e channel slides", "units": "1"},
        ),
        "event_count": (
            ("event_kind",),
            np.array([[r.counts.get(k, 0) for k in EVENT_KINDS] for r in runs], dtype=np.int64),
            {"long_name": "number of events of each kind", "units": "1"},
        ),
    }
    return RawRun(
        xs,
        vs,
        status,
        stop_time,
        np.full(B, -1, dtype=np.int64),
        last,
        extra=extra,
        tables=_event_log(runs, B > 1),
        stop_messages=tuple(r.message for r in runs),
    )


def _channels(r: EventRun, L: int, dim: int) -> Array:
    cs = np.asarray(r.channel_sliding, dtype=np.float64)
    return cs if cs.shape == (L, dim) else np.zeros((L, dim))


def _sliding_count(r: EventRun, t_save: Array) -> Array:
    """How many channels slide at each save time, from the log's slide starts and ends."""
    ev = r.events
    mark = ev[np.isin(ev["kind"], ("slide_start", "slide_end"))]
    if mark.size == 0:
        return np.zeros(t_save.shape)
    step = np.where(mark["kind"] == "slide_start", 1.0, -1.0)
    level = np.cumsum(step)
    idx = np.searchsorted(mark["time"], t_save, side="right") - 1
    return np.where(idx >= 0, level[np.maximum(idx, 0)], 0.0)


def _event_log(runs: list[EventRun], batch: bool) -> dict[str, Any]:
    ev: Any = np.concatenate([r.events for r in runs])
    attrs = {
        "time": ("event time", "s"),
        "edge": ("edge of the event (agent for a kink; -1 for a sample)", "1"),
        "component": ("component of the event (-1 for a sample)", "1"),
        "variable": ("measured variable: x or v (a: a kink of the model)", None),
        "kind": (f"event kind: one of {', '.join(EVENT_KINDS)}", None),
        "where": ("value of the switching surface", "1"),
    }
    out: dict[str, Any] = {}
    for col, (name, units) in attrs.items():
        meta = {"long_name": name} if units is None else {"long_name": name, "units": units}
        out[f"event_{col}"] = (("event",), np.asarray(ev[col]), meta)
    out["event_kind_name"] = (("event_kind",), np.array(EVENT_KINDS),
                              {"long_name": "the kinds counted by event_count"})  # fmt: skip
    if batch:
        owner = np.concatenate([np.full(r.events.shape[0], b) for b, r in enumerate(runs)])
        out["event_run"] = (("event",), owner.astype(np.int64),
                            {"long_name": "run of the event", "units": "1"})  # fmt: skip
    return out
