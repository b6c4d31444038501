"""Parameter sweeps and Monte-Carlo runs at scale: grids, run identity, chunks, Dask, resume.

A *sweep* runs every scenario at every point of a grid (the product of its axes) for ``seeds``
random initial states, and records the per-run metrics of [edgeagree.metrics][edgeagree.metrics].
The package reads in the order the data flows:

1. [grid][edgeagree.sweep.grid] - axes: a dotted numeric scenario field and its values,
   ``"quantizer.delta=0.01,0.1,1"`` or ``"protocol.sigma=1.6:2.4:5"`` (``a:b:n`` is
   ``numpy.linspace(a, b, n)``). Each point is validated with
   [Scenario.with_overrides][edgeagree.scenario.Scenario.with_overrides] before anything runs.
2. [plan][edgeagree.sweep.plan] - the runs, their identity, their seeds and their chunks.
   Run ``s`` of a point starts from
   [initial_states][edgeagree.scenario.initial_states]``(point_scenario, [seed])``, the one
   seeding rule of the package, with ``seed = initial.seed + s`` (``streams="common"``, the
   default: common random numbers across points) or, with ``streams="independent"``, a
   non-negative integer derived from the SHA-256 of the point's content and ``s``
   ([run_seed][edgeagree.sweep.run_seed]). The run table's ``seed`` column is that integer:
   ``edgeagree simulate SCENARIO --seed SEED`` with the run's grid values set reruns the run's
   trajectory bit for bit. Explicit ``initial.x``/``initial.v`` are used as given by every run.
3. [chunk][edgeagree.sweep.chunk] - one chunk (one Dask task): its runs through one call of
   the batched kernel, reduced to per-run metrics.
4. [store][edgeagree.sweep.store] - the output folder: ``sweep.json`` (what is swept),
   ``chunks/<key>.parquet`` (written atomically) and ``manifest.jsonl`` (one line per stored
   chunk with its SHA-256). ``resume=True`` keeps every chunk whose file matches its checksum
   and recomputes the rest; the assembled results (sorted by run identity) are identical to
   those of an uninterrupted sweep.
5. [executors][edgeagree.sweep.executors] - an in-process Dask ``LocalCluster`` by default, an
   existing cluster with ``scheduler="tcp://host:port"``, or ``scheduler="synchronous"`` (no
   Dask: the chunks one after another in this process, for debugging and baselines).
6. [results][edgeagree.sweep.results] - ``runs.parquet`` / ``runs.csv`` (one row per run),
   ``results.nc`` (xarray over ``scenario x axes x seed_index``), ``summary.csv`` (per point: the
   statistics of [describe][edgeagree.metrics.describe], fraction diverged, the Theorem 1
   bound).
7. [run][edgeagree.sweep.run] - [run_sweep][edgeagree.sweep.run_sweep], all of the above.

Computing only: nothing here imports matplotlib. The figures of a sweep are drawn by the
caller from its summary with [plot_sweep][edgeagree.plots.plot_sweep].
"""

from __future__ import annotations

from .chunk import ChunkOutput, Runner, compute_chunk, default_runner
from .executors import (
    DaskExecutor,
    Executor,
    Synchronous,
    default_workers,
    numba_threads,
    open_executor,
)
from .grid import GridAxis, GridSpec, find_axis, grid_items, parse_axis, parse_values, typed_axis
from .plan import (
    BATCHED_FIELDS,
    DEFAULT_CHUNK_SIZE,
    DEFAULT_MAX_RUNS,
    FORMAT_VERSION,
    ChunkTask,
    ScenarioSpec,
    Streams,
    SweepPlan,
    option_error,
    plan_sweep,
    run_id,
    run_seed,
)
from .results import (
    SweepResult,
    assemble_runs,
    check_metric,
    summarize,
    theorem_bounds,
    to_dataset,
)
from .run import SweepInterrupted, run_sweep
from .store import SweepStore, parquet_bytes, write_results

__all__ = [
    "BATCHED_FIELDS",
    "DEFAULT_CHUNK_SIZE",
    "DEFAULT_MAX_RUNS",
    "FORMAT_VERSION",
    "ChunkOutput",
    "ChunkTask",
    "DaskExecutor",
    "Executor",
    "GridAxis",
    "GridSpec",
    "Runner",
    "ScenarioSpec",
    "Streams",
    "SweepInterrupted",
    "SweepPlan",
    "SweepResult",
    "SweepStore",
    "Synchronous",
    "assemble_runs",
    "check_metric",
    "compute_chunk",
    "default_runner",
    "default_workers",
    "find_axis",
    "grid_items",
    "numba_threads",
    "open_executor",
    "option_error",
    "parquet_bytes",
    "parse_axis",
    "parse_values",
    "plan_sweep",
    "run_id",
    "run_seed",
    "run_sweep",
    "summarize",
    "theorem_bounds",
    "to_dataset",
    "typed_axis",
    "write_results",
]
