"""Parameter sweeps and Monte-Carlo runs at scale: grids, run identity, chunks, Dask, resume.

A *sweep* runs every scenario at every point of a grid (the product of its axes) for ``seeds``
random initial states, and records the per-run metrics of :mod:`edgeagree.metrics`.

Grid
    An axis is a dotted numeric scenario field and its values, ``"quantizer.delta=0.01,0.1,1"``
    or ``"protocol.sigma=1.6:2.4:5"`` (``a:b:n`` is ``numpy.linspace(a, b, n)``). A *point* is
    one value per axis; each point is validated with :meth:`Scenario.with_overrides` before
    anything runs.
Run identity
    A run is ``(scenario, point, seed index)``. Its id is the SHA-256 of the point's scenario
    content (JSON, which carries the point's values), the seed index and the stream mode; it
    does not depend on the number of workers, the chunk size or the order of execution.
Seeds
    Run ``s`` of a point draws its initial state from
    ``numpy.random.default_rng(SeedSequence(initial.seed, spawn_key=(s,)))``: ``x0`` then
    ``v0``, each ``uniform(initial.low, initial.high, (N, dim))``. By default (``streams=
    "common"``) seed ``s`` gives the same initial state at every grid point (common random
    numbers: differences between points are not blurred by different draws, and a point's
    streams do not change when the grid grows). ``streams="independent"`` adds a key derived
    from the point's content, ``spawn_key=(k_point, s)``. Explicit ``initial.x``/``initial.v``
    are used as given by every run.
Chunks
    The runs that differ only in ``quantizer.delta``, ``protocol.sigma`` and the initial state
    go through one call of the batched kernel (:data:`BATCHED_FIELDS`); they are cut, in
    (scenario, point, seed) order, into chunks of ``chunk_size`` runs. A chunk is one Dask task.
    Its key is the hash of its run ids, so the same settings map runs to the same chunks.
Persistence
    In the output folder: ``sweep.json`` (what is swept), ``chunks/<key>.parquet`` (the metrics
    of one chunk, written to a temporary file in the same folder and renamed with
    :func:`os.replace`), and ``manifest.jsonl``, one JSON line per stored chunk with its SHA-256,
    appended and fsync'ed after the rename. ``resume=True`` keeps every chunk whose file is
    present and matches its checksum and recomputes the rest; the assembled results (sorted by
    run identity) are identical to those of an uninterrupted sweep.
Results
    ``runs.parquet`` / ``runs.csv`` (one row per run), ``results.nc`` (xarray over
    ``scenario x axes x seed``), ``summary.csv`` (per point: mean, std, quantiles, fraction
    diverged, the Theorem 1 bound) and, from :mod:`edgeagree.sweepplot`, plots.

Execution is Dask distributed (:func:`run_sweep`): an in-process ``LocalCluster`` by default,
an existing cluster with ``scheduler="tcp://host:port"``, or ``scheduler="synchronous"`` (no
Dask, the chunks run one after another in this process: for debugging and baselines).
"""

from __future__ import annotations

import contextlib
import hashlib
import itertools
import json
import math
import os
import time
from collections.abc import Callable, Iterator, Mapping, Sequence
from dataclasses import dataclass, field
from pathlib import Path
from typing import Any, Literal

import numpy as np
import pandas as pd
from numpy.typing import NDArray

from .errors import ConfigError, EdgeAgreeError, UnknownChoiceError
from .metrics import DEFAULT_TAIL, DEFAULT_WINDOW, METRICS, metrics_from_result
from .scenario import Scenario, load_scenario, scenario_from_dict

__all__ = [
    "BATCHED_FIELDS",
    "DEFAULT_CHUNK_SIZE",
    "DEFAULT_MAX_RUNS",
    "ChunkTask",
    "GridAxis",
    "SweepPlan",
    "SweepResult",
    "compute_chunk",
    "parse_axis",
    "plan_sweep",
    "run_seed_sequence",
    "run_sweep",
]

#: Fields the batched kernel takes per run; runs differing only in these share a chunk.
BATCHED_FIELDS = ("quantizer.delta", "protocol.sigma")
#: Runs per chunk (one Dask task, one call of the batched kernel) unless told otherwise.
DEFAULT_CHUNK_SIZE = 64
#: A sweep with more runs than this needs ``yes=True`` (``--yes``).
DEFAULT_MAX_RUNS = 100_000
#: Format version of the output folder.
FORMAT_VERSION = 1

Streams = Literal["common", "independent"]
Runner = Callable[..., Any]
_ID_LEN = 24


# ============================================================================ grid
@dataclass(frozen=True)
class GridAxis:
    """One grid axis: a dotted scenario field and its values.

    Attributes
    ----------
    field : str
        Dotted path, e.g. ``"quantizer.delta"``.
    values : tuple of float or int
        Distinct values, in the order given.
    """

    field: str
    values: tuple[float | int, ...]

    @property
    def dim(self) -> str:
        """Name of the axis in tables and datasets: the field with ``_`` for ``.``."""
        return self.field.replace(".", "_")


#: What the sweep functions take as scenarios: one file, name or :class:`Scenario`, or several.
ScenarioSpec = Sequence[str | Path | Scenario] | str | Path | Scenario
#: What they take as a grid: ``"FIELD=VALUES"`` strings, ``(field, values)`` pairs,
#: :class:`GridAxis` objects, a mapping of fields to values, or one string or axis.
GridSpec = (
    Sequence[str | tuple[str, Sequence[float]] | GridAxis]
    | Mapping[str, Sequence[float]]
    | str
    | GridAxis
)


def parse_values(text: str, field: str = "grid") -> tuple[float, ...]:
    """Parse ``"0.01,0.1,1"`` or ``"a:b:n"`` (``linspace(a, b, n)``) into floats.

    Examples
    --------
    >>> parse_values("1.6:2.4:5")
    (1.6, 1.8, 2.0, 2.2, 2.4)
    >>> parse_values("0.01, 0.1,1")
    (0.01, 0.1, 1.0)
    """
    text = text.strip()
    try:
        if ":" in text:
            a, b, n = text.split(":")
            count = int(n)
            if count < 1:
                raise ValueError
            vals = np.linspace(float(a), float(b), count)
            out = tuple(round(float(v), 12) for v in vals)
        else:
            out = tuple(float(v) for v in text.split(",") if v.strip())
    except ValueError:
        raise ConfigError(
            f"expected comma-separated numbers or 'start:stop:count', got {text!r}", field=field
        ) from None
    return _check_values(out, field)


def _check_values(values: tuple[float, ...], field: str) -> tuple[float, ...]:
    if not values:
        raise ConfigError("the grid axis has no values; give at least one", field=field)
    if not all(math.isfinite(v) for v in values):
        raise ConfigError(f"expected finite numbers, got {list(values)}", field=field)
    if len(set(values)) != len(values):
        raise ConfigError(f"values must be distinct, got {list(values)}", field=field)
    return values


def parse_axis(spec: str | tuple[str, Sequence[float]] | GridAxis) -> GridAxis:
    """Parse ``"field=values"`` (or ``(field, values)``) into a :class:`GridAxis`.

    Examples
    --------
    >>> parse_axis("quantizer.delta=0.01,0.1,1")
    GridAxis(field='quantizer.delta', values=(0.01, 0.1, 1.0))
    """
    if isinstance(spec, GridAxis):
        return spec
    if isinstance(spec, str):
        name, sep, text = spec.partition("=")
        if not sep or not name.strip():
            raise ConfigError(
                f"expected FIELD=VALUES such as 'quantizer.delta=0.01,0.1,1', got {spec!r}",
                field="grid",
            )
        return GridAxis(name.strip(), parse_values(text, name.strip()))
    name, values = spec
    vals = tuple(float(v) for v in np.atleast_1d(np.asarray(values, dtype=float)))
    return GridAxis(str(name), _check_values(vals, str(name)))


def _field_value(sc: Scenario, path: str) -> Any:
    node: Any = sc.model_dump()
    for i, key in enumerate(path.split(".")):
        if not isinstance(node, dict) or key not in node:
            where = ".".join(path.split(".")[:i]) or "the scenario"
            valid = sorted(node) if isinstance(node, dict) else []
            raise ConfigError(
                f"unknown grid field: no {key!r} in {where}; valid fields are {valid}",
                field=path,
            )
        node = node[key]
    return node


def _typed_axis(sc: Scenario, axis: GridAxis) -> GridAxis:
    """Check that ``axis.field`` is a numeric field of ``sc``; cast values to its type."""
    current = _field_value(sc, axis.field)
    if isinstance(current, bool) or not isinstance(current, (int, float, type(None))):
        raise ConfigError(
            f"grid axes must be numeric fields; {axis.field!r} holds "
            f"{type(current).__name__} {current!r}",
            field=axis.field,
        )
    if isinstance(current, int):
        if not all(float(v).is_integer() for v in axis.values):
            raise ConfigError(
                f"{axis.field!r} is an integer field; got non-integer values {list(axis.values)}",
                field=axis.field,
            )
        return GridAxis(axis.field, tuple(int(v) for v in axis.values))
    return GridAxis(axis.field, tuple(float(v) for v in axis.values))


# ============================================================================ run identity
def _sha(text: str) -> str:
    return hashlib.sha256(text.encode()).hexdigest()


def run_id(point_digest: str, seed_index: int, streams: Streams = "common") -> str:
    """The identity of one run: a hash of (point, seed index, stream mode).

    ``point_digest`` is the SHA-256 of the point's scenario JSON (:meth:`Scenario.to_json`),
    which holds the point's grid values.
    """
    return _sha(f"edgeagree-run/{FORMAT_VERSION}\n{point_digest}\n{seed_index}\n{streams}")[
        :_ID_LEN
    ]


def run_seed_sequence(
    base_seed: int, seed_index: int, point_key: int | None = None
) -> np.random.SeedSequence:
    """The stream of run ``seed_index``: ``SeedSequence(base_seed, spawn_key=...)``.

    Parameters
    ----------
    base_seed : int
        The point's ``initial.seed``.
    seed_index : int
        ``0 <= s < seeds``.
    point_key : int, optional
        For independent streams per point (see the module docstring).
    """
    key = (seed_index,) if point_key is None else (point_key, seed_index)
    return np.random.SeedSequence(base_seed, spawn_key=key)


def draw_initial_states(
    sc: Scenario, seed_seqs: Sequence[np.random.SeedSequence]
) -> tuple[NDArray[np.float64], NDArray[np.float64]]:
    """Initial states of a batch of runs, each from its own stream.

    Returns
    -------
    x0, v0 : (B, N, dim) ndarray of float
        ``x0`` then ``v0`` drawn as ``uniform(low, high, (N, dim))``; explicit
        ``initial.x``/``initial.v`` are repeated.
    """
    if sc.initial.x is not None:
        x, v = sc.initial_state()
        B = len(seed_seqs)
        return np.repeat(x[None], B, axis=0), np.repeat(v[None], B, axis=0)
    shape = (sc.digraph().num_nodes, sc.agents.dim)
    lo, hi = sc.initial.low, sc.initial.high
    xs, vs = [], []
    for ss in seed_seqs:
        rng = np.random.default_rng(ss)
        xs.append(rng.uniform(lo, hi, shape))
        vs.append(rng.uniform(lo, hi, shape))
    return np.stack(xs), np.stack(vs)


# ============================================================================ plan
@dataclass(frozen=True)
class ChunkTask:
    """One task: a chunk of runs that share everything but the batched fields and seeds.

    Attributes
    ----------
    key : str
        Hash of the chunk's run ids (names its file).
    scenario : dict
        The shared scenario (:meth:`Scenario.to_dict`), rebuilt on the worker.
    run_ids : tuple of str
    delta, sigma : (B,) tuple of float
        ``quantizer.delta`` and ``protocol.sigma`` of each run.
    base_seed : int
    spawn_keys : tuple of tuple of int
        ``spawn_key`` of each run's :class:`numpy.random.SeedSequence`.
    save_trajectories : int
        Keep at most this many samples of each run's trajectory (0: none).
    tail, window : metric settings (see :func:`edgeagree.metrics.run_metrics`).
    """

    key: str
    scenario: dict[str, Any]
    run_ids: tuple[str, ...]
    delta: tuple[float, ...]
    sigma: tuple[float, ...]
    base_seed: int
    spawn_keys: tuple[tuple[int, ...], ...]
    save_trajectories: int = 0
    tail: float = DEFAULT_TAIL
    window: tuple[float, float] = DEFAULT_WINDOW

    @property
    def size(self) -> int:
        """Number of runs."""
        return len(self.run_ids)


@dataclass(frozen=True, eq=False)
class SweepPlan:
    """Every run of a sweep and its chunks, built and validated by :func:`plan_sweep`.

    Attributes
    ----------
    scenarios : tuple of Scenario
    axes : tuple of GridAxis
    seeds : int
    streams : {"common", "independent"}
    runs : pandas.DataFrame
        One row per run, in canonical order: ``run_id``, ``scenario``, ``scenario_index``,
        ``point_index``, one column per axis (``GridAxis.dim``), ``seed_index``, ``chunk``.
    chunks : tuple of ChunkTask
    points : pandas.DataFrame
        One row per (scenario, point), with the point's scenario JSON in ``scenario_json``.
    """

    scenarios: tuple[Scenario, ...]
    axes: tuple[GridAxis, ...]
    seeds: int
    streams: Streams
    runs: pd.DataFrame
    chunks: tuple[ChunkTask, ...]
    points: pd.DataFrame
    chunk_size: int
    point_scenarios: tuple[Scenario, ...] = field(repr=False, default=())
    tail: float = DEFAULT_TAIL
    window: tuple[float, float] = DEFAULT_WINDOW
    save_trajectories: int = 0

    @property
    def num_runs(self) -> int:
        """Total number of runs."""
        return len(self.runs)

    def identity(self) -> dict[str, Any]:
        """What the sweep computes (not how): stored in ``sweep.json`` and checked on resume."""
        return {
            "format": FORMAT_VERSION,
            "scenarios": [json.loads(sc.to_json()) for sc in self.scenarios],
            "grid": {a.field: list(a.values) for a in self.axes},
            "seeds": self.seeds,
            "streams": self.streams,
            "tail": self.tail,
            "window": list(self.window),
            "save_trajectories": self.save_trajectories,
        }


def _load_all(scenarios: ScenarioSpec) -> list[Scenario]:
    items = [scenarios] if isinstance(scenarios, (str, Path, Scenario)) else list(scenarios)
    if not items:
        raise ConfigError("no scenario given; name at least one", field="scenarios")
    out = [s if isinstance(s, Scenario) else load_scenario(s) for s in items]
    names = [s.name for s in out]
    dupes = sorted({n for n in names if names.count(n) > 1})
    if dupes:
        raise ConfigError(
            f"scenario names must be distinct, got {dupes} more than once; set 'name' in the files",
            field="scenarios",
        )
    return out


def _validate_counts(seeds: int, chunk_size: int) -> None:
    if isinstance(seeds, bool) or not isinstance(seeds, (int, np.integer)) or seeds < 1:
        raise ConfigError(f"expected a positive number of seeds, got {seeds!r}", field="seeds")
    if isinstance(chunk_size, bool) or not isinstance(chunk_size, (int, np.integer)):
        raise ConfigError(f"expected a positive integer, got {chunk_size!r}", field="chunk_size")
    if chunk_size < 1:
        raise ConfigError(f"expected a positive integer, got {chunk_size}", field="chunk_size")


def plan_sweep(
    scenarios: ScenarioSpec,
    grid: GridSpec,
    seeds: int,
    *,
    chunk_size: int = DEFAULT_CHUNK_SIZE,
    streams: Streams = "common",
    save_trajectories: int = 0,
    tail: float = DEFAULT_TAIL,
    window: Sequence[float] = DEFAULT_WINDOW,
    max_runs: int | None = None,
) -> SweepPlan:
    """Validate a sweep and lay out its runs and chunks; nothing runs.

    Parameters
    ----------
    scenarios : scenario, path or name, or a sequence of them
    grid : sequence of "field=values" strings, (field, values) pairs or GridAxis; or a mapping
        ``{field: values}``; or a single one of these axes. May be empty (one point: the
        scenario as it is).
    seeds : int
        Random initial states per point.
    chunk_size : int
        Runs per chunk.
    streams : {"common", "independent"}
        See the module docstring.
    save_trajectories : int
        Keep at most this many samples of each run's trajectory (0: none).
    tail, window : metric settings (see :mod:`edgeagree.metrics`).
    max_runs : int, optional
        Refuse (before laying anything out) a sweep with more runs than this.

    Raises
    ------
    ConfigError
        Unknown or non-numeric field, empty or repeated axis, a value the scenario rejects,
        bad counts, more than ``max_runs`` runs.
    """
    _validate_counts(seeds, chunk_size)
    if streams not in ("common", "independent"):
        raise UnknownChoiceError(
            f"streams: expected one of ['common', 'independent'], got {streams!r}",
            field="streams",
        )
    scs = _load_all(scenarios)
    items = _grid_items(grid)
    axes = [parse_axis(a) for a in items]
    fields = [a.field for a in axes]
    if len(set(fields)) != len(fields):
        raise ConfigError(f"each field may be one axis only, got {fields}", field="grid")
    axes = [_typed_axis(scs[0], a) for a in axes]
    _check_limit(len(scs) * math.prod(len(a.values) for a in axes) * int(seeds), max_runs)
    for sc in scs:
        _check_axes_apply(sc, axes)
    points, point_scs = _points(scs, axes)
    runs = _runs(points, axes, int(seeds), streams)
    settings = {"save_trajectories": int(save_trajectories), "tail": float(tail)}
    chunks = _chunks(runs, points, point_scs, int(chunk_size), streams, settings, window)
    runs = runs.assign(chunk=_chunk_column(runs, chunks))
    return SweepPlan(
        tuple(scs), tuple(axes), int(seeds), streams, runs, chunks, points, int(chunk_size),
        tuple(point_scs), float(tail), (float(window[0]), float(window[1])),
        int(save_trajectories),
    )  # fmt: skip


def _grid_items(grid: Any) -> list[Any]:
    """The axes of ``grid``: a single ``"field=values"`` string, :class:`GridAxis` or
    ``(field, values)`` pair is one axis (not a sequence of characters or of two items)."""
    if isinstance(grid, Mapping):
        return list(grid.items())
    if isinstance(grid, (str, GridAxis)):
        return [grid]
    if (
        isinstance(grid, tuple)
        and len(grid) == 2
        and isinstance(grid[0], str)
        and "=" not in grid[0]
        and not isinstance(grid[1], str)
    ):
        return [grid]
    return list(grid)


def _check_limit(n_runs: int, max_runs: int | None) -> None:
    if max_runs is not None and n_runs > max_runs:
        raise _error(
            f"the sweep has {n_runs} runs, more than the limit of {max_runs}; confirm with "
            "yes=True, raise max_runs, or shrink the grid or seeds",
            "max_runs",
            f"the sweep has {n_runs} runs, more than the limit of {max_runs}; confirm with "
            "--yes, raise --max-runs, or shrink the grid or --seeds",
            "--max-runs",
        )


def _error(message: str, field: str, cli_message: str, cli_field: str) -> ConfigError:
    """A :class:`ConfigError` phrased for Python callers (parameter names) that also carries
    the command line's phrasing (option names) as ``cli_message`` / ``cli_field``, which
    ``edgeagree sweep`` shows instead."""
    exc = ConfigError(message, field=field)
    exc.cli_message = cli_message  # type: ignore[attr-defined]
    exc.cli_field = cli_field  # type: ignore[attr-defined]
    return exc


def _check_axes_apply(sc: Scenario, axes: Sequence[GridAxis]) -> None:
    """Validate one override per axis value (other axes at the scenario's value)."""
    for axis in axes:
        _typed_axis(sc, axis)
        for v in axis.values:
            try:
                sc.with_overrides({axis.field: v})
            except ConfigError as exc:
                raise ConfigError(
                    f"value {v!r} is rejected by scenario {sc.name!r}: {exc}", field=axis.field
                ) from None


def _points(scs: Sequence[Scenario], axes: Sequence[GridAxis]) -> tuple[pd.DataFrame, list[Any]]:
    rows, point_scs = [], []
    for si, sc in enumerate(scs):
        for pi, combo in enumerate(itertools.product(*(a.values for a in axes))):
            overrides = {a.field: v for a, v in zip(axes, combo, strict=True)}
            psc = sc.with_overrides(overrides) if overrides else sc
            point_scs.append(psc)
            row = {"scenario": sc.name, "scenario_index": si, "point_index": pi}
            row.update({a.dim: v for a, v in zip(axes, combo, strict=True)})
            row["point_digest"] = _sha(psc.to_json())
            rows.append(row)
    return pd.DataFrame(rows), point_scs


def _runs(points: pd.DataFrame, axes: Sequence[GridAxis], seeds: int, streams: str) -> pd.DataFrame:
    cols = ["scenario", "scenario_index", "point_index", *[a.dim for a in axes]]
    reps = points.loc[points.index.repeat(seeds), cols].reset_index(names="point")
    reps["seed_index"] = np.tile(np.arange(seeds, dtype=np.int64), len(points))
    digests = points["point_digest"].to_numpy()[reps["point"].to_numpy()]
    reps.insert(0, "run_id", [
        run_id(d, int(s), streams)  # type: ignore[arg-type]
        for d, s in zip(digests, reps["seed_index"], strict=True)
    ])  # fmt: skip
    return reps[["run_id", *cols, "seed_index", "point"]]


def _batch_key(sc: Scenario) -> str:
    data = sc.model_dump()
    for path in BATCHED_FIELDS:
        section, key = path.split(".")
        data[section][key] = None
    return json.dumps(data, sort_keys=True)


def _point_key(point_digest: str) -> int:
    return int(point_digest[:8], 16)


def _chunks(
    runs: pd.DataFrame,
    points: pd.DataFrame,
    point_scs: Sequence[Scenario],
    chunk_size: int,
    streams: str,
    settings: Mapping[str, Any],
    window: Sequence[float],
) -> tuple[ChunkTask, ...]:
    groups: dict[str, list[int]] = {}
    for p, psc in enumerate(point_scs):
        groups.setdefault(_batch_key(psc), []).append(p)
    pos = np.arange(len(runs)).reshape(len(points), -1)  # runs are point-major
    chunks = []
    for plist in groups.values():
        idx = pos[plist].ravel()
        for start in range(0, len(idx), chunk_size):
            sub = runs.iloc[idx[start : start + chunk_size]]
            chunks.append(_chunk(sub, points, point_scs, streams, settings, window))
    return tuple(chunks)


def _chunk(
    sub: pd.DataFrame,
    points: pd.DataFrame,
    point_scs: Sequence[Scenario],
    streams: str,
    settings: Mapping[str, Any],
    window: Sequence[float],
) -> ChunkTask:
    pscs = [point_scs[p] for p in sub["point"]]
    digests = points["point_digest"].to_numpy()[sub["point"].to_numpy()]
    ids = tuple(sub["run_id"])
    keys = tuple(
        (int(s),) if streams == "common" else (_point_key(d), int(s))
        for d, s in zip(digests, sub["seed_index"], strict=True)
    )
    return ChunkTask(
        key=_sha("\n".join(ids))[:_ID_LEN],
        scenario=_portable(pscs[0]),
        run_ids=ids,
        delta=tuple(float(p.quantizer.delta) for p in pscs),
        sigma=tuple(float(p.protocol.sigma) for p in pscs),
        base_seed=int(pscs[0].initial.seed),
        spawn_keys=keys,
        save_trajectories=int(settings["save_trajectories"]),
        tail=float(settings["tail"]),
        window=(float(window[0]), float(window[1])),
    )


def _portable(sc: Scenario) -> dict[str, Any]:
    """The scenario as data a remote worker can rebuild: an edge-list file is inlined."""
    data = sc.to_dict()
    if data["graph"].get("edge_list") is not None:
        g = sc.digraph()
        inline = {"edges": [list(e) for e in g.edges], "weights": g.weights.tolist(),
                  "nodes": list(g.nodes)}  # fmt: skip
        keep = {k: v for k, v in data["graph"].items() if k in ("spanning_tree", "root")}
        data["graph"] = {**inline, **keep}
    return data


def _chunk_column(runs: pd.DataFrame, chunks: Sequence[ChunkTask]) -> list[str]:
    owner = {rid: c.key for c in chunks for rid in c.run_ids}
    return [owner[r] for r in runs["run_id"]]


# ============================================================================ one chunk
def _default_runner(
    sc: Scenario,
    x0: NDArray[np.float64],
    v0: NDArray[np.float64],
    delta: NDArray[np.float64],
    sigma: NDArray[np.float64],
) -> Any:
    from .simulation import simulate_batch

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
        :func:`edgeagree.metrics.metrics_from_result` reads. Default: ``simulate_batch``.

    Returns
    -------
    ChunkOutput
        ``table`` has ``run_id``, ``status`` (``"ok"``, ``"diverged"``), ``diverged`` and one
        column per metric of :data:`edgeagree.metrics.METRICS`, in the task's run order.
    """
    start = time.perf_counter()

    sc = scenario_from_dict(task.scenario)
    seqs = [np.random.SeedSequence(task.base_seed, spawn_key=k) for k in task.spawn_keys]
    x0, v0 = draw_initial_states(sc, seqs)
    run = runner if runner is not None else _default_runner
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
    out.attrs = {k: v for k, v in ds.attrs.items() if isinstance(v, (str, int, float))}
    return out


# ============================================================================ persistence
def _fsync_dir(path: Path) -> None:
    with contextlib.suppress(OSError):
        fd = os.open(path, os.O_RDONLY)
        try:
            os.fsync(fd)
        finally:
            os.close(fd)


def atomic_write_bytes(path: Path, data: bytes) -> None:
    """Write ``data`` to ``path`` atomically: a temporary file in the same folder, fsync,
    then :func:`os.replace` (a reader sees the old file or the whole new one)."""
    tmp = path.with_name(f".tmp-{path.name}-{os.getpid()}-{time.monotonic_ns()}")
    with open(tmp, "wb") as fh:
        fh.write(data)
        fh.flush()
        os.fsync(fh.fileno())
    os.replace(tmp, path)
    _fsync_dir(path.parent)


class SweepStore:
    """The output folder of a sweep: ``sweep.json``, ``manifest.jsonl`` and ``chunks/``.

    Parameters
    ----------
    out : path
        The folder (created by :meth:`init`).
    """

    def __init__(self, out: str | Path):
        self.out = Path(out)
        self.meta_path = self.out / "sweep.json"
        self.manifest_path = self.out / "manifest.jsonl"
        self.chunk_dir = self.out / "chunks"
        self.traj_dir = self.out / "trajectories"

    # ------------------------------------------------------------------ sweep.json
    def stored_meta(self) -> dict[str, Any] | None:
        """The stored ``sweep.json``, or ``None`` if there is none."""
        if not self.meta_path.is_file():
            return None
        try:
            meta: dict[str, Any] = json.loads(self.meta_path.read_text())
        except (OSError, json.JSONDecodeError) as exc:
            raise _error(
                f"cannot read {self.meta_path}: {exc}; remove the folder or choose another out",
                "out",
                f"cannot read {self.meta_path}: {exc}; remove the folder or choose another --out",
                "--out",
            ) from None
        return meta

    def check(self, identity: Mapping[str, Any], resume: bool) -> None:
        """Refuse to overwrite another sweep, or to resume a different one (read-only)."""
        meta = self.stored_meta()
        if meta is None:
            if self.out.exists() and not self.out.is_dir():
                raise ConfigError(f"{self.out} exists and is not a folder", field="out")
            if resume:
                what = "is not there" if not self.out.exists() else "holds no sweep.json"
                raise _error(
                    f"nothing to resume in {self.out}: it {what}; run without resume=True to "
                    "start the sweep there",
                    "resume",
                    f"nothing to resume in {self.out}: it {what}; run without --resume to "
                    "start the sweep there",
                    "--resume",
                )
            return
        if not resume:
            raise _error(
                f"{self.out} already holds a sweep; pass resume=True to complete it, or choose "
                "another out",
                "out",
                f"{self.out} already holds a sweep; complete it with --resume, or choose another "
                "--out",
                "--out",
            )
        if meta.get("identity") != json.loads(json.dumps(identity)):
            diff = _diff_keys(meta.get("identity", {}), identity)
            same = "same scenarios, grid, seeds and metric settings"
            raise _error(
                f"{self.out} holds a different sweep (differs in {diff}); resume it with the "
                f"{same}, or choose another out",
                "out",
                f"{self.out} holds a different sweep (differs in {diff}); resume it with the "
                f"{same}, or choose another --out",
                "--out",
            )

    def init(self, identity: Mapping[str, Any], chunk_size: int) -> None:
        """Create the folder and write ``sweep.json`` (kept if it is already there)."""
        self.chunk_dir.mkdir(parents=True, exist_ok=True)
        for stale in self.chunk_dir.glob(".tmp-*"):
            stale.unlink(missing_ok=True)
        if not self.meta_path.is_file():
            meta = {"identity": identity, "chunk_size": chunk_size}
            atomic_write_bytes(self.meta_path, json.dumps(meta, indent=1).encode())

    # ------------------------------------------------------------------ chunks
    def chunk_path(self, key: str) -> Path:
        """File of chunk ``key``."""
        return self.chunk_dir / f"{key}.parquet"

    def manifest(self) -> dict[str, dict[str, Any]]:
        """The last manifest entry of each chunk (a torn last line is ignored)."""
        entries: dict[str, dict[str, Any]] = {}
        if not self.manifest_path.is_file():
            return entries
        for line in self.manifest_path.read_text(errors="replace").splitlines():
            with contextlib.suppress(json.JSONDecodeError, KeyError, TypeError):
                entry = json.loads(line)
                entries[entry["chunk"]] = entry
        return entries

    def intact_chunks(self, keys: Sequence[str]) -> set[str]:
        """The chunks of ``keys`` whose files exist and match the manifest's SHA-256."""
        manifest, ok = self.manifest(), set()
        for key in keys:
            entry = manifest.get(key)
            if entry is None or not _matches(self.out / entry["file"], entry["sha256"]):
                continue
            traj = entry.get("trajectories")
            if traj is not None and not _matches(self.out / traj["file"], traj["sha256"]):
                continue
            ok.add(key)
        return ok

    def write_chunk(self, output: ChunkOutput) -> dict[str, Any]:
        """Store one chunk atomically, then append its manifest entry (fsync'ed)."""
        data = _parquet_bytes(output.table)
        path = self.chunk_path(output.key)
        atomic_write_bytes(path, data)
        entry: dict[str, Any] = {
            "chunk": output.key,
            "file": str(path.relative_to(self.out)),
            "sha256": hashlib.sha256(data).hexdigest(),
            "runs": len(output.table),
            "seconds": round(output.seconds, 4),
        }
        if output.trajectories is not None:
            entry["trajectories"] = self._write_traj(output)
        self._append(entry)
        return entry

    def _write_traj(self, output: ChunkOutput) -> dict[str, str]:
        self.traj_dir.mkdir(exist_ok=True)
        data = output.trajectories.to_netcdf(engine="h5netcdf")
        path = self.traj_dir / f"{output.key}.nc"
        atomic_write_bytes(path, bytes(data))
        return {"file": str(path.relative_to(self.out)), "sha256": _sha_bytes(bytes(data))}

    def _append(self, entry: Mapping[str, Any]) -> None:
        with open(self.manifest_path, "a") as fh:
            fh.write(json.dumps(entry, sort_keys=True) + "\n")
            fh.flush()
            os.fsync(fh.fileno())

    def read_chunk(self, key: str) -> pd.DataFrame:
        """The metrics table of a stored chunk."""
        return pd.read_parquet(self.chunk_path(key))


def _sha_bytes(data: bytes) -> str:
    return hashlib.sha256(data).hexdigest()


def _matches(path: Path, sha: str) -> bool:
    try:
        return _sha_bytes(path.read_bytes()) == sha
    except OSError:
        return False


def _parquet_bytes(table: pd.DataFrame) -> bytes:
    import io

    buf = io.BytesIO()
    table.to_parquet(buf, index=False)
    return buf.getvalue()


def _diff_keys(a: Mapping[str, Any], b: Mapping[str, Any]) -> list[str]:
    b = json.loads(json.dumps(b))
    return sorted(k for k in set(a) | set(b) if a.get(k) != b.get(k))


# ============================================================================ execution
class _Executor:
    """Runs chunk tasks and yields their outputs as they finish."""

    dashboard: str | None = None
    description: str = ""

    def run(self, tasks: Sequence[ChunkTask], runner: Runner | None) -> Iterator[ChunkOutput]:
        raise NotImplementedError


class _Synchronous(_Executor):
    description = "synchronous (no Dask, this process)"

    def run(self, tasks: Sequence[ChunkTask], runner: Runner | None) -> Iterator[ChunkOutput]:
        for task in tasks:
            yield compute_chunk(task, runner)


class _Dask(_Executor):
    def __init__(self, client: Any, description: str):
        self.client = client
        self.description = description
        self.dashboard = _dashboard_link(client)

    def run(self, tasks: Sequence[ChunkTask], runner: Runner | None) -> Iterator[ChunkOutput]:
        from distributed import as_completed

        futures = [
            self.client.submit(compute_chunk, t, runner, key=f"edgeagree-chunk-{t.key}", pure=False)
            for t in tasks
        ]
        with self.client.as_current():  # as_completed looks up the current client
            pending = as_completed(futures)
        for future in pending:
            output = future.result()
            future.release()
            yield output


def _dashboard_link(client: Any) -> str | None:
    if not _has_bokeh():
        return None
    with contextlib.suppress(Exception):
        return str(client.dashboard_link)
    return None


def _check_address(address: str) -> str:
    scheme, sep, rest = address.partition("://")
    if not sep or scheme not in ("tcp", "tls", "inproc", "ucx", "ws", "wss") or not rest:
        raise ConfigError(
            f"expected a Dask scheduler address such as 'tcp://127.0.0.1:8786', got {address!r}",
            field="scheduler",
        )
    return address


def default_workers() -> int:
    """Workers of the default local cluster: the CPU cores this process may use."""
    try:
        return max(1, len(os.sched_getaffinity(0)))
    except AttributeError:  # pragma: no cover - not on Linux
        return max(1, os.cpu_count() or 1)


def numba_threads(workers: int) -> int:
    """Threads of the numba kernel in each of ``workers`` local workers: the cores shared."""
    return max(1, default_workers() // max(1, int(workers)))


@contextlib.contextmanager
def open_executor(
    scheduler: str | None = None,
    workers: int | None = None,
    *,
    processes: bool = True,
    connect_timeout: float = 10.0,
) -> Iterator[_Executor]:
    """Connect to (or start) what runs the chunks; raise before anything runs if it cannot.

    Parameters
    ----------
    scheduler : str, optional
        ``"tcp://host:port"`` of a running Dask scheduler; ``"synchronous"`` for no Dask;
        ``None`` for a new in-process ``LocalCluster``.
    workers : int, optional
        Workers of the local cluster (default: :func:`default_workers`), one thread each.
    processes : bool
        Local workers as processes (default) or threads of this process.
    connect_timeout : float
        Seconds to wait for the scheduler and for its first worker.

    Raises
    ------
    ConfigError
        Unreachable scheduler, a scheduler without workers, a bad address or worker count.
    """
    if scheduler == "synchronous":
        yield _Synchronous()
        return
    if workers is not None and (isinstance(workers, bool) or int(workers) < 1):
        raise ConfigError(
            f"expected a positive number of workers, got {workers!r}", field="workers"
        )
    if scheduler is not None:
        with _remote_client(_check_address(scheduler), connect_timeout) as client:
            n = len(client.scheduler_info().get("workers", {}))
            yield _Dask(client, f"Dask scheduler {scheduler} ({n} workers)")
        return
    with _local_client(workers or default_workers(), processes) as (client, n):
        kind = "processes" if processes else "threads"
        yield _Dask(client, f"local Dask cluster ({n} worker {kind}, 1 thread each)")


@contextlib.contextmanager
def _remote_client(address: str, timeout: float) -> Iterator[Any]:
    from distributed import Client

    try:
        client = Client(address, timeout=f"{timeout}s", set_as_default=False)
    except (OSError, TimeoutError) as exc:
        raise ConfigError(
            f"cannot reach the Dask scheduler at {address!r} ({_one_line(exc)}); start one with "
            "'dask scheduler' and 'dask worker ADDRESS', or leave out --scheduler for a local "
            "cluster",
            field="scheduler",
        ) from None
    try:
        try:
            client.wait_for_workers(1, timeout=timeout)
        except (TimeoutError, OSError):
            raise ConfigError(
                f"the Dask scheduler at {address!r} has no workers after {timeout:g} s; start "
                "some with 'dask worker " + address + "'",
                field="scheduler",
            ) from None
        yield client
    finally:
        client.close()


@contextlib.contextmanager
def _local_client(workers: int, processes: bool) -> Iterator[tuple[Any, int]]:
    import logging

    from distributed import Client, LocalCluster

    dashboard = ":0"  # a free port: never the 'port 8787 in use' warning of a second cluster
    # the kernel is parallel over runs (numba prange): share the cores between the workers
    # instead of running workers x cores threads
    extra = {"env": {"NUMBA_NUM_THREADS": str(numba_threads(workers))}} if processes else {}
    cluster = LocalCluster(
        n_workers=int(workers), threads_per_worker=1, processes=processes,
        dashboard_address=dashboard, silence_logs=logging.ERROR, **extra,
    )  # fmt: skip
    client = Client(cluster, set_as_default=False)
    try:
        yield client, int(workers)
    finally:
        client.close()
        cluster.close()


def _has_bokeh() -> bool:
    """Whether the Dask dashboard can be served (it needs bokeh)."""
    import importlib.util

    return importlib.util.find_spec("bokeh") is not None


def _one_line(exc: BaseException) -> str:
    return " ".join(str(exc).split()) or type(exc).__name__


# ============================================================================ results
@dataclass(frozen=True, eq=False)
class SweepResult:
    """The outcome of :func:`run_sweep`.

    Attributes
    ----------
    out : Path
        The output folder.
    plan : SweepPlan
    runs : pandas.DataFrame
        One row per run, sorted by run identity (scenario, point, seed index): the plan's
        columns, ``status``, ``diverged`` and every metric of :data:`edgeagree.metrics.METRICS`.
    summary : pandas.DataFrame
        One row per (scenario, point): ``n_runs``, ``n_diverged``, ``fraction_diverged``,
        ``<metric>_{mean,std,q05,q25,median,q75,q95}`` over the runs that did not diverge,
        and the Theorem 1 bounds ``bound_zT``, ``bound_z`` (printed) and ``*_corrected``.
    dataset : xarray.Dataset
        The metrics over ``(scenario, <axes>, seed)``.
    chunks_total, chunks_computed, chunks_reused : int
    seconds : float
    runs_computed : int
        Runs computed in this call (not reused from the folder).
        Wall time of the computing phase.
    files : tuple of Path
        Everything written at the end (tables, dataset, plots).
    executor : str
    """

    out: Path
    plan: SweepPlan
    runs: pd.DataFrame
    summary: pd.DataFrame
    dataset: Any
    chunks_total: int
    chunks_computed: int
    chunks_reused: int
    seconds: float
    runs_computed: int = 0
    files: tuple[Path, ...] = ()
    executor: str = ""

    @property
    def diverged(self) -> pd.DataFrame:
        """The diverged runs with their grid point and seed."""
        cols = ["scenario", *[a.dim for a in self.plan.axes], "seed_index", "run_id"]
        return self.runs.loc[self.runs["diverged"], cols].reset_index(drop=True)

    @property
    def runs_per_second(self) -> float:
        """Runs computed in this call per second of the computing phase."""
        if self.seconds <= 0 or self.runs_computed == 0:
            return float("nan")
        return self.runs_computed / self.seconds


QUANTILES = {"q05": 0.05, "q25": 0.25, "median": 0.5, "q75": 0.75, "q95": 0.95}


def assemble_runs(plan: SweepPlan, store: SweepStore) -> pd.DataFrame:
    """Join the stored chunk tables with the plan, in the plan's (canonical) order."""
    tables = [store.read_chunk(c.key) for c in plan.chunks]
    metrics = pd.concat(tables, ignore_index=True) if tables else pd.DataFrame()
    runs = plan.runs.drop(columns=["point"]).merge(
        metrics, on="run_id", how="left", validate="one_to_one", sort=False
    )
    missing = int(runs["status"].isna().sum())
    if missing:
        raise _error(
            f"{missing} runs have no stored result; run again with resume=True", "out",
            f"{missing} runs have no stored result; run again with --resume", "--out",
        )  # fmt: skip
    runs["diverged"] = runs["diverged"].astype(bool)
    return runs


def summarize(runs: pd.DataFrame, plan: SweepPlan, bounds: bool = True) -> pd.DataFrame:
    """Per (scenario, point): counts, fraction diverged, mean/std/quantiles, bounds."""
    keys = ["scenario", *[a.dim for a in plan.axes]]
    rows = []
    for _, grp in runs.groupby(["scenario_index", "point_index"], sort=True):
        ok = grp.loc[~grp["diverged"]]
        row: dict[str, Any] = {k: grp[k].iloc[0] for k in keys}
        row.update(n_runs=len(grp), n_diverged=int(grp["diverged"].sum()))
        row["fraction_diverged"] = row["n_diverged"] / len(grp)
        for m in METRICS:
            row.update(_stats(ok[m].to_numpy(dtype=float), m))
        rows.append(row)
    summary = pd.DataFrame(rows)
    if bounds:
        extra = [theorem_bounds(psc) for psc in plan.point_scenarios]
        summary = pd.concat([summary, pd.DataFrame(extra)], axis=1)
    return summary


def _stats(values: NDArray[np.float64], name: str) -> dict[str, float]:
    vals = values[np.isfinite(values)]
    if vals.size == 0:
        return {f"{name}_{s}": float("nan") for s in ("mean", "std", *QUANTILES)}
    out = {f"{name}_mean": float(vals.mean()), f"{name}_std": float(vals.std(ddof=0))}
    qs = np.quantile(vals, list(QUANTILES.values()))
    out.update({f"{name}_{k}": float(q) for k, q in zip(QUANTILES, qs, strict=True)})
    return out


def theorem_bounds(sc: Scenario) -> dict[str, float]:
    """Theorem 1 (1)'s radius for the point's uniform quantizer, printed and corrected.

    Returns
    -------
    dict
        ``bound_zT``: Eq. (uccond), on ``|z_T|``, as printed (not a valid bound: docs/errata.md,
        E3); ``bound_z``: times ``||R^T||`` (Eq. (xext) gives ``|z| <= ||R^T|| |z_T|``); the
        same with ``_corrected`` from :mod:`edgeagree.theory` (the valid bound). ``nan`` where
        the theorem gives no radius (logarithmic quantizer, hypotheses failing, no Lipschitz
        constant or only a sampled estimate of it).
    """
    out = dict.fromkeys(("bound_zT", "bound_z", "bound_zT_corrected", "bound_z_corrected"),
                        float("nan"))  # fmt: skip
    try:
        from .theory import analyze_scenario

        an = analyze_scenario(sc)
    except (ImportError, ArithmeticError, ValueError, EdgeAgreeError):
        return out
    for cert, suffix in ((an.printed, ""), (an.corrected, "_corrected")):
        r = cert.uniform_radius
        if r is not None and math.isfinite(r) and cert.xi_is_a_bound:
            out[f"bound_zT{suffix}"] = float(r)
            out[f"bound_z{suffix}"] = float(r) * float(cert.norm_RT)
    return out


def to_dataset(runs: pd.DataFrame, plan: SweepPlan) -> Any:
    """The per-run metrics as an ``xarray.Dataset`` over ``(scenario, <axes>, seed)``."""
    dims = ["scenario", *[a.dim for a in plan.axes], "seed_index"]
    cols = [*METRICS, "diverged", "status", "run_id"]
    ds = runs.set_index(dims)[cols].to_xarray().rename({"seed_index": "seed"})
    ds["diverged"] = ds["diverged"].astype("int8")
    ds["diverged"].attrs["meaning"] = "1: the run diverged (its metrics are NaN)"
    for m, desc in METRICS.items():
        ds[m].attrs["description"] = desc
    for a in plan.axes:
        ds[a.dim].attrs["field"] = a.field
    ds.attrs["sweep"] = json.dumps(plan.identity(), sort_keys=True)
    ds.attrs["conventions"] = "edgeagree sweep; z = [x_e; v_e], z_T of Eq. (STsubsys)"
    return ds


# ============================================================================ the sweep
def _check_metric(metric: str) -> str:
    if metric not in METRICS:
        raise UnknownChoiceError(
            f"unknown metric {metric!r}; valid names are {sorted(METRICS)}", field="metric"
        )
    return metric


def _resolve_chunk_size(store: SweepStore, chunk_size: int | None, resume: bool) -> int:
    meta = store.stored_meta() if resume else None
    stored = None if meta is None else int(meta.get("chunk_size", DEFAULT_CHUNK_SIZE))
    if chunk_size is None:
        return stored if stored is not None else DEFAULT_CHUNK_SIZE
    if stored is not None and int(chunk_size) != stored:
        msg = f"{store.out} was started with chunk size {stored}, got {chunk_size}; resume with "
        raise _error(
            msg + "the same chunk_size (or leave it out)", "chunk_size",
            msg + "the same --chunk-size (or leave it out)", "--chunk-size",
        )  # fmt: skip
    return int(chunk_size)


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
    metric: str = "ss_z_tail_mean",
    plot_axis: str | None = None,
    plots: bool = True,
    streams: Streams = "common",
    save_trajectories: int = 0,
    tail: float = DEFAULT_TAIL,
    window: Sequence[float] = DEFAULT_WINDOW,
    progress: bool = False,
    runner: Runner | None = None,
    connect_timeout: float = 10.0,
) -> SweepResult:
    """Run a sweep (or complete one with ``resume=True``) and write its results to ``out``.

    Parameters
    ----------
    scenarios, grid, seeds : see :func:`plan_sweep`.
    out : path
        Output folder (see the module docstring for its contents).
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
        Runs per task (default :data:`DEFAULT_CHUNK_SIZE`, or the stored one on resume).
    max_runs, yes : int, bool
        A sweep of more than ``max_runs`` runs is refused unless ``yes``.
    metric : str
        The metric of the plots (one of :data:`edgeagree.metrics.METRICS`).
    plot_axis : str, optional
        The grid field on the plots' x axis (default: the first axis).
    plots : bool
        Write the plots (PNG and PDF).
    streams : {"common", "independent"}
        See the module docstring.
    save_trajectories : int
        Keep at most this many samples of each run's trajectory (0: none).
    tail, window : metric settings (see :mod:`edgeagree.metrics`).
    progress : bool
        Show a progress bar (runs done, runs per second, time left) on stderr.
    runner : callable, optional
        Replaces the batched kernel (see :func:`compute_chunk`); must be importable by the
        workers.
    connect_timeout : float
        Seconds to wait for a scheduler and its first worker.

    Returns
    -------
    SweepResult

    Raises
    ------
    ConfigError
        Every check of the input (grid fields, counts, limits, the output folder, the
        scheduler) happens before anything runs.
    """
    _check_metric(metric)
    store = SweepStore(out)
    size = _resolve_chunk_size(store, chunk_size, resume)
    plan = plan_sweep(
        scenarios, grid, seeds, chunk_size=size, streams=streams,
        save_trajectories=save_trajectories, tail=tail, window=window,
        max_runs=None if yes else max_runs,
    )  # fmt: skip
    axis = _plot_axis(plan, plot_axis)
    identity = plan.identity()
    store.check(identity, resume)
    with open_executor(scheduler, workers, processes=processes,
                       connect_timeout=connect_timeout) as ex:  # fmt: skip
        store.init(identity, size)
        done = store.intact_chunks([c.key for c in plan.chunks]) if resume else set()
        todo = [c for c in plan.chunks if c.key not in done]
        start = time.perf_counter()
        _execute(ex, todo, runner, store, plan, progress)
        seconds = time.perf_counter() - start
    return _finish(plan, store, ex.description, seconds, len(todo), todo, metric, axis, plots)


def _plot_axis(plan: SweepPlan, plot_axis: str | None) -> GridAxis | None:
    if plot_axis is None:
        return plan.axes[0] if plan.axes else None
    for a in plan.axes:
        if plot_axis in (a.field, a.dim):
            return a
    raise ConfigError(
        f"expected one of the grid fields {[a.field for a in plan.axes]}, got {plot_axis!r}",
        field="plot_axis",
    )


def _execute(
    ex: _Executor,
    todo: Sequence[ChunkTask],
    runner: Runner | None,
    store: SweepStore,
    plan: SweepPlan,
    progress: bool,
) -> None:
    reused = plan.num_runs - sum(c.size for c in todo)
    with _progress(progress, plan.num_runs, reused, ex) as advance:
        for output in ex.run(todo, runner):
            store.write_chunk(output)
            advance(len(output.table))


@contextlib.contextmanager
def _progress(
    show: bool, total: int, reused: int, ex: _Executor
) -> Iterator[Callable[[int], None]]:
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
    console.print(f"edgeagree sweep: {total} runs on {ex.description}")
    if ex.dashboard:
        console.print(f"Dask dashboard: {ex.dashboard}")
    if reused:
        console.print(f"resuming: {reused} runs already stored")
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
    plan: SweepPlan,
    store: SweepStore,
    executor: str,
    seconds: float,
    n_computed: int,
    todo: Sequence[ChunkTask],
    metric: str,
    axis: GridAxis | None,
    plots: bool,
) -> SweepResult:
    runs = assemble_runs(plan, store)
    summary = summarize(runs, plan)
    ds = to_dataset(runs, plan)
    files = write_results(store.out, runs, summary, ds)
    if plots and axis is not None:
        from .sweepplot import plot_sweep

        files += plot_sweep(summary, axis.dim, metric, store.out, field=axis.field)
    return SweepResult(
        store.out, plan, runs, summary, ds, len(plan.chunks), n_computed,
        len(plan.chunks) - n_computed, seconds, sum(c.size for c in todo), tuple(files),
        executor,
    )  # fmt: skip


def write_results(out: Path, runs: pd.DataFrame, summary: pd.DataFrame, ds: Any) -> list[Path]:
    """Write ``runs.parquet``, ``runs.csv``, ``summary.csv`` and ``results.nc`` atomically."""
    files = {
        "runs.parquet": _parquet_bytes(runs),
        "runs.csv": runs.to_csv(index=False).encode(),
        "summary.csv": summary.to_csv(index=False).encode(),
        "results.nc": bytes(ds.to_netcdf(engine="h5netcdf")),
    }
    for name, data in files.items():
        atomic_write_bytes(out / name, data)
    return [out / name for name in files]
