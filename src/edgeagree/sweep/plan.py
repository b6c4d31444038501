"""The plan of a sweep: its runs, their identity and seeds, and their chunks; nothing runs.

Run identity
    A run is ``(scenario, point, seed index s)``. Its id is the SHA-256 of the point's scenario
    content (JSON, which carries the point's values), ``s`` and the stream mode; it does not
    depend on the number of workers, the chunk size or the order of execution.
Seeds
    Run ``s`` of a point starts from
    [initial_states][edgeagree.scenario.initial_states]``(point_scenario, [seed])``, the one
    seeding rule of the package, with the integer ``seed`` of [run_seed][edgeagree.sweep.run_seed]:
    ``initial.seed + s`` by default (``streams="common"``: seed ``s`` gives the same initial
    state at every grid point, common random numbers, so differences between points are not
    blurred by different draws, and a point's runs do not change when the grid grows);
    with ``streams="independent"``, the first 15 hex digits (60 bits) of the SHA-256 of
    ``"edgeagree-seed/<point digest>/<s>"``, a non-negative integer that differs between
    points. The seed is the run table's ``seed`` column: ``edgeagree simulate SCENARIO --seed
    SEED`` with the run's grid values set reruns the run's trajectory bit for bit (its norms
    ``|z|``, ``|z_T|`` computed in a batch may differ from a lone run's in the last bit).
Chunks
    The runs that differ only in ``quantizer.delta``, ``protocol.sigma`` and the initial state
    go through one call of the batched kernel ([BATCHED_FIELDS][edgeagree.sweep.BATCHED_FIELDS]);
    they are cut, in (scenario, point, seed) order, into chunks of ``chunk_size`` runs. A chunk
    is one Dask task. Its key is the hash of its run ids, so the same settings map runs to the
    same chunks.
"""

from __future__ import annotations

import itertools
import json
import math
from collections.abc import Mapping, Sequence
from dataclasses import dataclass, field
from os import PathLike
from typing import Any, Literal

import numpy as np
import pandas as pd

from .._files import dump_json, sha256_text
from .._sizes import RunSize, check_run_size
from .._validate import nonnegative_int, positive_int
from ..errors import ConfigError, EdgeAgreeError, UnknownChoiceError
from ..metrics import DEFAULT_TAIL, DEFAULT_WINDOW, validate_fraction
from ..scenario import Scenario, ScenarioLike, as_scenario
from .grid import GridAxis, GridSpec, grid_items, parse_axis, typed_axis

__all__ = [
    "BATCHED_FIELDS",
    "DEFAULT_CHUNK_SIZE",
    "DEFAULT_MAX_RUNS",
    "FORMAT_VERSION",
    "ChunkTask",
    "ScenarioSpec",
    "Streams",
    "SweepPlan",
    "option_error",
    "plan_sweep",
    "run_id",
    "run_seed",
]

#: Fields the batched kernel takes per run; runs differing only in these share a chunk.
BATCHED_FIELDS = ("quantizer.delta", "protocol.sigma")
#: Runs per chunk (one Dask task, one call of the batched kernel) unless told otherwise.
DEFAULT_CHUNK_SIZE = 64
#: A sweep with more runs than this needs ``yes=True`` (``--yes``).
DEFAULT_MAX_RUNS = 100_000
#: Format version of the output folder (2: runs seeded through ``initial_states``).
FORMAT_VERSION = 2

Streams = Literal["common", "independent"]
#: What the sweep functions take as scenarios: one file, name or Scenario, or several.
ScenarioSpec = Sequence[ScenarioLike] | ScenarioLike
_ID_LEN = 24


def option_error(message: str, field: str, cli_message: str, cli_field: str) -> ConfigError:
    """A [ConfigError][edgeagree.errors.ConfigError] phrased for Python callers (parameter
    names) that also carries the command line's phrasing (option names) as ``cli_message`` /
    ``cli_field``, which ``edgeagree sweep`` shows instead."""
    exc = ConfigError(message, field=field)
    exc.cli_message = cli_message  # type: ignore[attr-defined]
    exc.cli_field = cli_field  # type: ignore[attr-defined]
    return exc


# ============================================================================ run identity
def run_id(point_digest: str, seed_index: int, streams: Streams = "common") -> str:
    """The identity of one run: a hash of (point, seed index, stream mode).

    ``point_digest`` is the SHA-256 of the point's scenario JSON
    ([Scenario.to_json][edgeagree.scenario.Scenario.to_json]), which holds the point's values.
    """
    text = f"edgeagree-run/{FORMAT_VERSION}\n{point_digest}\n{seed_index}\n{streams}"
    return sha256_text(text)[:_ID_LEN]


def run_seed(
    base_seed: int, seed_index: int, streams: Streams = "common", point_digest: str = ""
) -> int:
    """The seed that run ``seed_index`` of a point gives to
    [initial_states][edgeagree.scenario.initial_states].

    Parameters
    ----------
    base_seed : int
        The point's ``initial.seed``.
    seed_index : int
        ``0 <= s < seeds``.
    streams : {"common", "independent"}
        ``"common"``: ``base_seed + s``. ``"independent"``: the first 15 hex digits of
        ``sha256("edgeagree-seed/<point_digest>/<s>")`` as an integer (``0 <= seed < 2**60``).
    point_digest : str
        The SHA-256 of the point's scenario JSON (needed for independent streams).

    Examples
    --------
    >>> run_seed(7, 3)
    10
    >>> run_seed(7, 3, "independent", "ab") == run_seed(7, 3, "independent", "ab")
    True
    """
    if streams == "common":
        return int(base_seed) + int(seed_index)
    return int(sha256_text(f"edgeagree-seed/{point_digest}/{int(seed_index)}")[:15], 16)


# ============================================================================ plan
@dataclass(frozen=True)
class ChunkTask:
    """One task: a chunk of runs that share everything but the batched fields and seeds.

    Attributes
    ----------
    key : str
        Hash of the chunk's run ids (names its file).
    scenario : dict
        The shared scenario ([Scenario.to_dict][edgeagree.scenario.Scenario.to_dict]),
        rebuilt on the worker.
    run_ids : tuple of str
    delta, sigma : (B,) tuple of float
        ``quantizer.delta`` and ``protocol.sigma`` of each run.
    seeds : (B,) tuple of int
        The seed of each run ([run_seed][edgeagree.sweep.run_seed]).
    save_trajectories : int
        Keep at most this many samples of each run's trajectory (0: none).
    tail, window : metric settings (see [run_metrics][edgeagree.metrics.run_metrics]).
    source, base_dir : str, optional
        The scenario's file and folder: errors on the worker name the file, and a user
        model's module is found beside it.
    """

    key: str
    scenario: dict[str, Any]
    run_ids: tuple[str, ...]
    delta: tuple[float, ...]
    sigma: tuple[float, ...]
    seeds: tuple[int, ...]
    save_trajectories: int = 0
    tail: float = DEFAULT_TAIL
    window: tuple[float, float] = DEFAULT_WINDOW
    source: str | None = None
    base_dir: str | None = None

    @property
    def size(self) -> int:
        """Number of runs."""
        return len(self.run_ids)


@dataclass(frozen=True, eq=False)
class SweepPlan:
    """Every run of a sweep and its chunks, built and validated by
    [plan_sweep][edgeagree.sweep.plan_sweep].

    Attributes
    ----------
    scenarios : tuple of Scenario
    axes : tuple of GridAxis
    seeds : int
    streams : {"common", "independent"}
    runs : pandas.DataFrame
        One row per run, in canonical order: ``run_id``, ``scenario``, ``scenario_index``,
        ``point_index``, one column per axis (``GridAxis.dim``), ``seed_index``, ``seed``,
        ``chunk``.
    chunks : tuple of ChunkTask
    points : pandas.DataFrame
        One row per (scenario, point), with the SHA-256 of its scenario JSON in
        ``point_digest``.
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
    items: list[Any] = (
        [scenarios] if isinstance(scenarios, str | PathLike | Scenario) else list(scenarios)
    )
    if not items:
        raise ConfigError("no scenario given; name at least one", field="scenarios")
    out = [as_scenario(s, field="scenarios") for s in items]
    names = [s.name for s in out]
    dupes = sorted({n for n in names if names.count(n) > 1})
    if dupes:
        raise ConfigError(
            f"scenario names must be distinct, got {dupes} more than once; set 'name' in the files",
            field="scenarios",
        )
    return out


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
        Each through [as_scenario][edgeagree.scenario.as_scenario].
    grid : sequence of "field=values" strings, (field, values) pairs or GridAxis; or a mapping
        ``{field: values}``; or a single one of these axes. May be empty (one point: the
        scenario as it is).
    seeds : int
        Random initial states per point.
    chunk_size : int
        Runs per chunk.
    streams : {"common", "independent"}
        See the module docstring and [run_seed][edgeagree.sweep.run_seed].
    save_trajectories : int
        Keep at most this many samples of each run's trajectory (0: none).
    tail, window : metric settings (see [edgeagree.metrics][edgeagree.metrics]).
    max_runs : int, optional
        Refuse (before laying anything out) a sweep with more runs than this.

    Raises
    ------
    ConfigError
        Unknown or non-numeric field, empty or repeated axis, a value the scenario rejects,
        bad counts, more than ``max_runs`` runs.
    """
    seeds, chunk_size = positive_int("seeds", seeds), positive_int("chunk_size", chunk_size)
    save_trajectories = nonnegative_int("save_trajectories", save_trajectories)
    tail = validate_fraction(tail, "tail")
    if streams not in ("common", "independent"):
        raise UnknownChoiceError(
            f"streams: expected one of ['common', 'independent'], got {streams!r}",
            field="streams",
        )
    scs = _load_all(scenarios)
    axes = [parse_axis(a) for a in grid_items(grid)]
    fields = [a.field for a in axes]
    if len(set(fields)) != len(fields):
        raise ConfigError(f"each field may be one axis only, got {fields}", field="grid")
    axes = [typed_axis(scs[0], a) for a in axes]
    _check_limit(len(scs) * math.prod(len(a.values) for a in axes) * seeds, max_runs)
    for sc in scs:
        _check_axes_apply(sc, axes)
    points, point_scs = _points(scs, axes)
    _check_chunk_memory(point_scs, min(chunk_size, seeds * len(point_scs)))
    runs = _runs(points, point_scs, axes, seeds, streams)
    settings = {"save_trajectories": int(save_trajectories), "tail": float(tail)}
    chunks = _chunks(runs, point_scs, chunk_size, settings, window)
    runs = runs.assign(chunk=_chunk_column(runs, chunks))
    return SweepPlan(
        tuple(scs), tuple(axes), seeds, streams, runs, chunks, points, chunk_size,
        tuple(point_scs), float(tail), (float(window[0]), float(window[1])),
        int(save_trajectories),
    )  # fmt: skip


def _check_limit(n_runs: int, max_runs: int | None) -> None:
    if max_runs is not None and n_runs > max_runs:
        raise option_error(
            f"the sweep has {n_runs} runs, more than the limit of {max_runs}; confirm with "
            "yes=True, raise max_runs, or shrink the grid or seeds",
            "max_runs",
            f"the sweep has {n_runs} runs, more than the limit of {max_runs}; confirm with "
            "--yes, raise --max-runs, or shrink the grid or --seeds",
            "--max-runs",
        )


def _check_chunk_memory(point_scs: Sequence[Scenario], runs: int) -> None:
    """A chunk integrates up to ``runs`` runs at once: refuse one that would not fit."""
    for sc in point_scs:
        g, sim = sc.digraph(), sc.simulation
        size = RunSize.of(
            sim.n_steps(), sim.save_every, g.num_nodes, g.num_edges, sc.agents.dim, runs
        )
        try:
            check_run_size(
                size, sim.max_bytes, what=f"a chunk of {runs} runs of {sc.name!r}",
                raise_with="simulation.max_bytes, e.g. --set simulation.max_bytes=1e10; or a "
                "smaller chunk size",
            )  # fmt: skip
        except EdgeAgreeError as exc:
            raise ConfigError(str(exc), field="chunk_size") from None


def _check_axes_apply(sc: Scenario, axes: Sequence[GridAxis]) -> None:
    """Validate one override per axis value (other axes at the scenario's value)."""
    for axis in axes:
        typed_axis(sc, axis)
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
            row["point_digest"] = sha256_text(psc.to_json())
            rows.append(row)
    return pd.DataFrame(rows), point_scs


def _runs(
    points: pd.DataFrame,
    point_scs: Sequence[Scenario],
    axes: Sequence[GridAxis],
    seeds: int,
    streams: Streams,
) -> pd.DataFrame:
    cols = ["scenario", "scenario_index", "point_index", *[a.dim for a in axes]]
    reps = points.loc[points.index.repeat(seeds), cols].reset_index(names="point")
    reps["seed_index"] = np.tile(np.arange(seeds, dtype=np.int64), len(points))
    where = reps["point"].to_numpy()
    digests = points["point_digest"].to_numpy()[where]
    index = reps["seed_index"].to_numpy()
    reps.insert(0, "run_id", [
        run_id(d, int(s), streams) for d, s in zip(digests, index, strict=True)
    ])  # fmt: skip
    reps["seed"] = np.array([
        run_seed(point_scs[p].initial.seed, int(s), streams, d)
        for p, d, s in zip(where, digests, index, strict=True)
    ], dtype=np.int64)  # fmt: skip
    return reps[["run_id", *cols, "seed_index", "seed", "point"]]


def _batch_key(sc: Scenario) -> str:
    data = sc.model_dump()
    for path in BATCHED_FIELDS:
        section, key = path.split(".")
        data[section][key] = None
    return dump_json(data, indent=None, sort_keys=True)


def _chunks(
    runs: pd.DataFrame,
    point_scs: Sequence[Scenario],
    chunk_size: int,
    settings: Mapping[str, Any],
    window: Sequence[float],
) -> tuple[ChunkTask, ...]:
    groups: dict[str, list[int]] = {}
    for p, psc in enumerate(point_scs):
        groups.setdefault(_batch_key(psc), []).append(p)
    pos = np.arange(len(runs)).reshape(len(point_scs), -1)  # runs are point-major
    chunks = []
    for plist in groups.values():
        idx = pos[plist].ravel()
        for start in range(0, len(idx), chunk_size):
            sub = runs.iloc[idx[start : start + chunk_size]]
            chunks.append(_chunk(sub, point_scs, settings, window))
    return tuple(chunks)


def _chunk(
    sub: pd.DataFrame,
    point_scs: Sequence[Scenario],
    settings: Mapping[str, Any],
    window: Sequence[float],
) -> ChunkTask:
    pscs = [point_scs[p] for p in sub["point"]]
    ids = tuple(sub["run_id"])
    return ChunkTask(
        key=sha256_text("\n".join(ids))[:_ID_LEN],
        scenario=_portable(pscs[0]),
        run_ids=ids,
        delta=tuple(float(p.quantizer.delta) for p in pscs),
        sigma=tuple(float(p.protocol.sigma) for p in pscs),
        seeds=tuple(int(s) for s in sub["seed"]),
        save_trajectories=int(settings["save_trajectories"]),
        tail=float(settings["tail"]),
        window=(float(window[0]), float(window[1])),
        source=pscs[0].source,
        base_dir=pscs[0].base_dir,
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
