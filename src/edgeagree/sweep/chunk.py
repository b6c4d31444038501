"""One chunk of a sweep: its runs through the batched kernel, reduced to per-run metrics.

This is what a worker runs: [compute_chunk][edgeagree.sweep.compute_chunk] rebuilds the
chunk's scenario, draws each run's initial state with
[initial_states][edgeagree.scenario.initial_states] from the run's seed, calls the runner
([simulate_batch][edgeagree.simulation.simulate_batch] by default) once for the whole chunk and
returns the metrics of [edgeagree.metrics][edgeagree.metrics].
"""

from __future__ import annotations

import math
import time
from collections.abc import Callable
from dataclasses import dataclass
from typing import Any

import numpy as np
import pandas as pd
from numpy.typing import NDArray

from ..metrics import METRICS, metrics_from_result
from ..scenario import Scenario, initial_states, scenario_from_dict
from .plan import ChunkTask

__all__ = ["ChunkOutput", "Runner", "compute_chunk", "default_runner"]

#: ``runner(sc, x0, v0, delta, sigma) -> result``: see
#: [compute_chunk][edgeagree.sweep.compute_chunk].
Runner = Callable[..., Any]


def default_runner(
    sc: Scenario,
    x0: NDArray[np.float64],
    v0: NDArray[np.float64],
    delta: NDArray[np.float64],
    sigma: NDArray[np.float64],
) -> Any:
    """The batched kernel: [simulate_batch][edgeagree.simulation.simulate_batch] of the runs.

    A sweep is parallel over its chunks (Dask), so each chunk runs in its task's process:
    ``simulation.workers`` is set to 1 (worker processes of a pool cannot start pools).
    """
    from ..simulation import simulate_batch

    if sc.simulation.workers != 1:
        sc = sc.with_overrides({"simulation.workers": 1})
    return simulate_batch(sc, x0=x0, v0=v0, delta=delta, sigma=sigma)


@dataclass(frozen=True, eq=False)
class ChunkOutput:
    """What one task returns: the metrics table and, optionally, thinned trajectories."""

    key: str
    table: pd.DataFrame
    trajectories: Any = None
    seconds: float = 0.0


def compute_chunk(task: ChunkTask, runner: Runner | None = None) -> ChunkOutput:
    """Run one chunk through the batched kernel and reduce it to per-run metrics.

    Parameters
    ----------
    task : ChunkTask
    runner : callable, optional
        ``runner(sc, x0, v0, delta, sigma) -> result`` with ``x0, v0`` of shape
        ``(B, N, dim)`` and ``delta, sigma`` of shape ``(B,)``; the result is anything
        [metrics_from_result][edgeagree.metrics.metrics_from_result] reads. Default:
        [default_runner][edgeagree.sweep.default_runner].

    Returns
    -------
    ChunkOutput
        ``table`` has ``run_id``, ``status`` (``"ok"``, ``"diverged"``), ``diverged`` and one
        column per metric of [METRICS][edgeagree.metrics.METRICS], in the task's run order.
    """
    start = time.perf_counter()
    sc = scenario_from_dict(task.scenario, source=task.source, base_dir=task.base_dir)
    x0, v0 = initial_states(sc, task.seeds)
    run = runner if runner is not None else default_runner
    result = run(sc, x0, v0, np.asarray(task.delta), np.asarray(task.sigma))
    m = metrics_from_result(result, tail=task.tail, window=task.window)
    table = pd.DataFrame({"run_id": list(task.run_ids)})
    table["status"] = np.where(m["diverged"], "diverged", "ok")
    for key in ("diverged", *METRICS):
        table[key] = m[key]
    traj = _thin(result, task) if task.save_trajectories else None
    return ChunkOutput(task.key, table, traj, time.perf_counter() - start)


def _thin(result: Any, task: ChunkTask) -> Any:
    """The result's time-dependent variables, at most ``save_trajectories`` samples."""
    import xarray as xr

    ds = getattr(result, "ds", result)
    if not isinstance(ds, xr.Dataset) or "time" not in ds.dims:
        return None
    step = max(1, math.ceil(ds.sizes["time"] / task.save_trajectories))
    keep = [v for v in ds.data_vars if "time" in ds[v].dims]
    out = ds[keep].isel(time=slice(None, None, step))
    if "run" in out.dims:
        out = out.assign_coords(run=list(task.run_ids))
    out.attrs = {k: v for k, v in ds.attrs.items() if isinstance(v, str | int | float)}
    return out
