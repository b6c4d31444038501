"""Scenario files: one validated description of a graph, agents, protocol and simulation.

A scenario is a TOML file shared by the command line and the Python API::

    [graph]
    edges = [[1, 2], [2, 3], [3, 4], [3, 5], [5, 1]]   # [tail, head]
    weights = [0.12, 0.24, 0.44, 0.43, 0.09]
    # edge_list = "edges.csv"      # alternative to edges/weights, relative to the file
    # spanning_tree = [1, 2, 3, 4] # optional, 1-based edge positions

    [agents]
    dim = 3
    model = "chua"
    params = { zeta = 0.01, tau = 0.001, chi = 0.018, a = -1.3333333333333333, b = -0.75 }
    # lipschitz = [0.0, 4.3871e-3] # optional (xi_1, xi_2)

    [protocol]
    sigma = 1.64                   # alpha = sigma^2, beta = sigma^3 unless given

    [quantizer]
    kind = "uniform"               # "uniform" | "midtread" | "logarithmic" | "hysteretic" | "none"
    delta = 1.0

    [initial]
    low = -3.0                     # or explicit x = [[...]], v = [[...]] (N rows, dim columns)
    high = 3.0
    seed = 0

    [simulation]
    t_end = 300.0
    dt = 0.01
    method = "rk4"

Validation is strict and happens once, here: unknown keys, NaN or infinite numbers,
non-positive weights or steps, shapes that do not match the graph, self-loops, duplicate edges,
unknown node labels and malformed TOML each raise [`ConfigError`][edgeagree.errors.ConfigError]
naming
the file, the dotted field, what is expected and what was found. Inside the library a
[`Scenario`][edgeagree.scenario.Scenario] is trusted.

The paper's scenarios ship with the package: ``load_scenario("paper-uniform")`` and
``load_scenario("paper-logarithmic")`` (see
[`BUILTIN_SCENARIOS`][edgeagree.scenario.BUILTIN_SCENARIOS]).
"""

from __future__ import annotations

import difflib
import json
import math
import re
import tomllib
from collections.abc import Mapping, Sequence
from importlib import resources
from os import PathLike
from pathlib import Path
from typing import Annotated, Any

import numpy as np
from numpy.typing import NDArray
from pydantic import (
    BaseModel,
    BeforeValidator,
    ConfigDict,
    Field,
    PrivateAttr,
    StrictInt,
    ValidationError,
    ValidationInfo,
    field_validator,
    model_validator,
)

from ._sizes import MAX_STEPS, RunSize, check_event_size, check_run_size, whole_steps
from .edgespace import EdgeSpace, decompose
from .errors import ArgumentTypeError, ConfigError, EdgeAgreeError, GraphError
from .graph import Digraph
from .integrators import METHODS
from .models import AgentModel, resolve_model
from .quantizers import Quantizer, make_quantizer
from .reorder import ORDERINGS

__all__ = [
    "BUILTIN_SCENARIOS",
    "SIMULATION_METHODS",
    "AgentsConfig",
    "GraphConfig",
    "InitialConfig",
    "ProtocolConfig",
    "QuantizerConfig",
    "Scenario",
    "ScenarioLike",
    "SimulationConfig",
    "as_scenario",
    "field_value",
    "initial_states",
    "load_scenario",
    "scenario_from_dict",
]

#: Every ``simulation.method``: the fixed-step tableaux and the event-driven engine.
SIMULATION_METHODS = (*METHODS, "events")

#: Names of the scenarios shipped with the package, usable wherever a path is accepted.
BUILTIN_SCENARIOS = ("paper-uniform", "paper-logarithmic")

Label = StrictInt | str


def _no_bool(value: Any) -> Any:
    """Numbers are numbers: TOML's ``true`` would otherwise pass as 1.0, and ``"1.0"`` as
    1.0 (pydantic's lax mode parses strings)."""
    if isinstance(value, bool):
        raise ValueError(f"expected a number, got {str(value).lower()}")
    if isinstance(value, str | bytes):
        raise ValueError(f"expected a number, got the string {value!r}; write it without quotes")
    return value


Num = Annotated[float, BeforeValidator(_no_bool)]
PosFloat = Annotated[float, BeforeValidator(_no_bool), Field(gt=0)]
NonNegFloat = Annotated[float, BeforeValidator(_no_bool), Field(ge=0)]


class _Section(BaseModel):
    model_config = ConfigDict(extra="forbid", frozen=True, allow_inf_nan=False)


class GraphConfig(_Section):
    """``[graph]``: the communication digraph, inline or from a CSV edge list."""

    edges: list[tuple[Label, Label]] | None = None
    weights: list[PosFloat] | None = None
    nodes: list[Label] | None = None
    edge_list: str | None = None
    spanning_tree: list[StrictInt] | None = None
    root: Label | None = None

    @field_validator("edge_list")
    @classmethod
    def _resolve(cls, v: str | None, info: ValidationInfo) -> str | None:
        if v is None:
            return None
        base = (info.context or {}).get("base_dir")
        path = Path(v)
        if not path.is_absolute() and base is not None:
            path = Path(base) / path
        if path.is_dir():
            raise ValueError(f"edge list {str(path)!r} is a folder; name a CSV file")
        if not path.is_file():
            rule = (
                f"relative to the scenario file's folder {str(base)!r}"
                if base is not None
                else "relative to the current folder (the scenario has no file)"
            )
            where = "" if Path(v).is_absolute() else f", {rule}"
            raise ValueError(
                f"edge list file {v!r} does not exist: looked for {str(path.absolute())!r}"
                f"{where}; check the name, or give an absolute path"
            )
        return str(path)

    @model_validator(mode="after")
    def _check(self) -> GraphConfig:
        if (self.edges is None) == (self.edge_list is None):
            raise ValueError("give exactly one of 'edges' (with optional 'weights') or 'edge_list'")
        if self.edge_list is not None and self.weights is not None:
            raise ValueError("'weights' goes with 'edges'; an edge list carries its own weights")
        _same_label_kind(self)
        n_edges = len(self.edges) if self.edges is not None else None
        if self.weights is not None and n_edges is not None and len(self.weights) != n_edges:
            raise ValueError(
                f"weights: expected {n_edges} values (one per edge), got {len(self.weights)}"
            )
        return self

    def digraph(self) -> Digraph:
        """Build the [`Digraph`][edgeagree.graph.Digraph] this section describes."""
        if self.edge_list is not None:
            return Digraph.from_csv(self.edge_list)
        assert self.edges is not None
        if not self.edges and not self.nodes:  # else "nodes: ... at least one node"
            raise GraphError(
                "edges: expected at least one [tail, head] pair, got []; list the edges, e.g. "
                "edges = [[1, 2], [2, 1]]"
            )
        return Digraph.from_edges(self.edges, self.weights, nodes=self.nodes)


def _same_label_kind(graph: GraphConfig) -> None:
    """Refuse labels that mix integers and strings: ``1`` and ``"1"`` would be two nodes.

    An edge-list CSV cannot mix them (its labels are all integers or all strings)."""
    first: dict[type, tuple[str, Any]] = {}
    labelled = [
        (f"edges[{k}][{e}]", x)
        for k, pair in enumerate(graph.edges or ())
        for e, x in enumerate(pair)
    ]
    labelled += [(f"nodes[{n}]", x) for n, x in enumerate(graph.nodes or ())]
    labelled += [("root", graph.root)] if graph.root is not None else []
    for where, label in labelled:
        first.setdefault(type(label), (where, label))
    if len(first) > 1:
        (wi, i), (ws, s) = first[int], first[str]
        twin = f" ({s!r} is not the node {int(s)})" if re.fullmatch(r"[+-]?\d+", s) else ""
        raise ValueError(
            f"node labels mix integers and strings: {wi} = {i!r} and {ws} = {s!r}{twin}; "
            "write every label the same way (all integers, or all quoted strings)"
        )


class AgentsConfig(_Section):
    """``[agents]``: the agent dynamics ``x' = v, v' = f(x, v, t) + u`` (Eqs. (5)-(6))."""

    dim: Annotated[StrictInt, Field(ge=1)] = 3
    model: str = "chua"
    params: dict[str, Num] = Field(default_factory=dict)
    lipschitz: tuple[NonNegFloat, NonNegFloat] | None = None


class ProtocolConfig(_Section):
    """``[protocol]``: the quantized protocol (Eq. (quantizedpro)) with its gains."""

    sigma: PosFloat = 1.64
    alpha: PosFloat | None = None
    beta: PosFloat | None = None

    @model_validator(mode="after")
    def _check(self) -> ProtocolConfig:
        for name, power, given in (("alpha", 2, self.alpha), ("beta", 3, self.beta)):
            if given is None and not math.isfinite(_power(self.sigma, power)):
                raise ValueError(
                    f"sigma = {self.sigma:g} gives {name} = sigma^{power} beyond "
                    "the float range; give a smaller sigma"
                )
        return self

    @property
    def alpha_value(self) -> float:
        """``alpha``; ``sigma^2`` unless given."""
        return self.sigma**2 if self.alpha is None else self.alpha

    @property
    def beta_value(self) -> float:
        """``beta``; ``sigma^3`` unless given."""
        return self.sigma**3 if self.beta is None else self.beta


def _power(x: float, n: int) -> float:
    try:
        return float(x**n)
    except OverflowError:
        return math.inf


class QuantizerConfig(_Section):
    """``[quantizer]``: the quantizer kind and its step ``delta``.

    For ``logarithmic``, ``delta`` is the step ``delta_u`` of the uniform quantizer applied
    to ``ln|x|`` (Sec. 4.2 of the paper). ``eta`` is the hysteresis of ``hysteretic`` (in
    ``(0, 1/2]``, default 0.25) and is refused for the other kinds.
    """

    kind: str = "uniform"
    delta: PosFloat = 1.0
    eta: PosFloat | None = None


class InitialConfig(_Section):
    """``[initial]``: uniform random initial states in ``[low, high)`` or explicit ones."""

    low: Num = -3.0
    high: Num = 3.0
    seed: Annotated[StrictInt, Field(ge=0)] = 0
    x: list[list[Num]] | None = None
    v: list[list[Num]] | None = None

    @model_validator(mode="after")
    def _check(self) -> InitialConfig:
        if not self.low < self.high:
            raise ValueError(f"expected low < high, got low={self.low}, high={self.high}")
        if not math.isfinite(self.high - self.low):
            raise ValueError(
                f"high - low = {self.high} - ({self.low}) is beyond the float range; the "
                "uniform draw needs a finite width: narrow the interval"
            )
        if (self.x is None) != (self.v is None):
            raise ValueError("give both 'x' and 'v' or neither")
        return self


class SimulationConfig(_Section):
    """``[simulation]``: horizon, step, engine and output thinning.

    ``method``: a fixed-step tableau (``"euler"``, ``"heun"``, ``"rk4"``) or ``"events"``, the
    event-driven Filippov engine (exact between switching events, sliding modes computed; ``dt``
    is then only the unit of the save grid, ``dt * save_every``). ``event_tol``: the events
    engine locates every switching time to ``max(event_tol, event_tol |t|)``. ``log_floor``: the
    events engine's fine zone of the logarithmic quantizer, ``q(a) = a`` for
    ``|a| < r_0 <= log_floor``, ``0 < log_floor < 1`` (see
    [integrate_events][edgeagree.simulation.events.engine.integrate_events]). ``workers``: the
    events engine runs the runs of a batch in this many processes (default 1: in this process;
    the fixed-step engine batches with numba's threads instead; a sweep is parallel through
    Dask and runs each of its tasks with one). ``max_state``: a
    run stops, marked diverged, when a node state's magnitude exceeds it or is not finite (edge
    agreement does not need bounded node states, but states near the float range make the edge
    states meaningless).

    ``max_bytes``: the limit on the estimated memory of one run (its result, and with
    ``method = "events"`` the engine's dense matrices; default 4 GiB, see
    `edgeagree._sizes`); a scenario whose run would need more is refused
    at validation, before anything is allocated.

    ``reorder``: ``"none"`` (default) or ``"rcm"``, the fixed-step engine integrates on the
    agents renumbered by reverse Cuthill-McKee (memory locality on large graphs, see
    [edgeagree.reorder][]); the results are mapped back to the user's numbering, bit for bit
    the unreordered run's states.
    """

    t_end: PosFloat = 300.0
    dt: PosFloat = 0.01
    method: str = "rk4"
    save_every: Annotated[StrictInt, Field(ge=1, le=MAX_STEPS)] = 10
    sample_period: PosFloat | None = None
    max_state: PosFloat = 1e8
    event_tol: Annotated[float, BeforeValidator(_no_bool), Field(gt=0, lt=1e-2)] = 1e-10
    log_floor: Annotated[float, BeforeValidator(_no_bool), Field(gt=0, lt=1)] = 1e-6
    workers: Annotated[StrictInt, Field(ge=1, le=1024)] = 1
    max_bytes: PosFloat | None = None
    reorder: str = "none"

    def n_steps(self) -> int:
        """``t_end / dt``, a whole number of steps, refused beyond what the kernels can count."""
        ratio = self.t_end / self.dt
        if not ratio < MAX_STEPS:
            raise ValueError(
                f"simulation.t_end: t_end / dt = {ratio:.3g} steps, more than the "
                f"{MAX_STEPS:.3g} the kernels can count; shorten the horizon or lengthen "
                "the step (simulation.dt)"
            )
        return whole_steps(self.t_end, self.dt)  # (a whole number: the validator checked)

    @model_validator(mode="after")
    def _check(self) -> SimulationConfig:
        if self.t_end < self.dt:
            raise ValueError(
                f"expected t_end >= dt, got t_end={self.t_end}, dt={self.dt}; lengthen the "
                "horizon or shorten the step"
            )
        if self.sample_period is not None and self.sample_period < self.dt:
            raise ValueError(f"sample_period: expected >= dt={self.dt}, got {self.sample_period}")
        if self.t_end / self.dt < MAX_STEPS:  # (beyond: n_steps refuses it)
            try:
                whole_steps(self.t_end, self.dt)
            except ValueError as exc:
                raise ValueError(f"t_end: {exc}") from None
        return self


class Scenario(_Section):
    """A validated scenario. Build it with [`load_scenario()`][edgeagree.scenario.load_scenario] or
    [`scenario_from_dict()`][edgeagree.scenario.scenario_from_dict].

    Examples
    --------
    >>> sc = load_scenario("paper-uniform")
    >>> sc.digraph().num_nodes, sc.protocol.sigma, sc.quantizer.kind
    (5, 1.64, 'uniform')
    >>> sc.with_overrides({"quantizer.delta": 0.1}).quantizer.delta
    0.1
    """

    name: str = "scenario"
    description: str = ""
    graph: GraphConfig
    agents: AgentsConfig = Field(default_factory=AgentsConfig)
    protocol: ProtocolConfig = Field(default_factory=ProtocolConfig)
    quantizer: QuantizerConfig = Field(default_factory=QuantizerConfig)
    initial: InitialConfig = Field(default_factory=InitialConfig)
    simulation: SimulationConfig = Field(default_factory=SimulationConfig)

    _digraph: Digraph | None = PrivateAttr(default=None)
    _edge_space: EdgeSpace | None = PrivateAttr(default=None)
    _base_dir: str | None = PrivateAttr(default=None)
    _source: str | None = PrivateAttr(default=None)

    @model_validator(mode="after")
    def _check(self, info: ValidationInfo) -> Scenario:
        self._base_dir = (info.context or {}).get("base_dir")  # user models are found there
        g = _wrap("graph", self.graph.digraph)
        self._digraph = g
        self._check_size(g)
        if self.graph.spanning_tree is not None:
            tree = _tree_positions(self.graph.spanning_tree, g)
            self._edge_space = _wrap("graph.spanning_tree", lambda: decompose(g, tree))
        elif self.graph.root is not None:
            self._edge_space = _wrap("graph.root", lambda: decompose(g, root=self.graph.root))
        self._check_initial(g.num_nodes)
        self._check_registries()
        return self

    def _check_size(self, g: Digraph) -> None:
        """Refuse, before anything is allocated, a run too large for ``simulation.max_bytes``."""
        sim = self.simulation
        size = RunSize.of(sim.n_steps(), sim.save_every, g.num_nodes, g.num_edges, self.agents.dim)
        _wrap(
            "simulation",
            lambda: check_run_size(size, sim.max_bytes, raise_with="simulation.max_bytes"),
        )
        if sim.method == "events":  # and the engine's dense matrices, one run in this process
            _wrap(
                "simulation",
                lambda: check_event_size(
                    g.num_nodes, g.num_edges, self.agents.dim, sim.max_bytes,
                    raise_with="simulation.max_bytes, --max-bytes",
                ),
            )  # fmt: skip

    def _check_initial(self, N: int) -> None:
        for key in ("x", "v"):
            value = getattr(self.initial, key)
            if value is None:
                continue
            shape = np.shape(value) if all(len(r) == len(value[0]) for r in value) else None
            if shape != (N, self.agents.dim):
                raise ValueError(
                    f"initial.{key}: expected {N} rows (one per agent) of {self.agents.dim} "
                    f"numbers (agents.dim), got shape {shape if shape else 'ragged'}"
                )

    def _check_registries(self) -> None:
        _wrap("agents", self.model)
        q = self.quantizer
        _wrap("quantizer", lambda: make_quantizer(q.kind, q.delta, q.eta))
        if self.simulation.method not in SIMULATION_METHODS:
            raise ValueError(
                f"simulation.method: expected one of {sorted(SIMULATION_METHODS)}, got "
                f"{self.simulation.method!r}"
            )
        self._check_reorder()

    def _check_reorder(self) -> None:
        sim = self.simulation
        if sim.reorder not in ORDERINGS:
            raise ValueError(
                f"simulation.reorder: expected one of {list(ORDERINGS)}, got {sim.reorder!r}; "
                'write reorder = "rcm" for a locality ordering of a large graph, or leave it '
                'out ("none", the graph\'s own numbering)'
            )
        if sim.reorder != "none" and sim.method == "events":
            raise ValueError(
                f"simulation.reorder: expected 'none' with method = 'events', got "
                f"{sim.reorder!r}; the event engine runs in the graph's own numbering: drop "
                "reorder or use a fixed-step method (rk4)"
            )

    # ------------------------------------------------------------------ derived objects
    def digraph(self) -> Digraph:
        """The scenario's [`Digraph`][edgeagree.graph.Digraph] (built once, at validation)."""
        assert self._digraph is not None
        return self._digraph

    def edge_space(self) -> EdgeSpace:
        """The spanning-tree decomposition (the given tree, or an automatic one)."""
        if self._edge_space is None:
            try:
                self._edge_space = decompose(self.digraph())
            except EdgeAgreeError as exc:
                raise ConfigError(str(exc), field="graph", source=self._source) from None
        return self._edge_space

    def initial_state(
        self, seed: int | None = None
    ) -> tuple[NDArray[np.float64], NDArray[np.float64]]:
        """Initial positions and velocities, each of shape ``(N, dim)``.

        Parameters
        ----------
        seed : int, optional
            The seed of the draw (default: ``initial.seed``); see
            [`initial_states()`][edgeagree.scenario.initial_states] for
            the one rule every command uses.
        """
        x, v = initial_states(self, [self.initial.seed if seed is None else seed])
        return x[0], v[0]

    def model(self) -> AgentModel:
        """The agent model (see [resolve_model][edgeagree.models.resolve_model]); the module
        of a ``"module:function"`` model is looked for in the scenario file's folder first,
        then in the current folder, then on ``sys.path``."""
        search = [self._base_dir] if self._base_dir else []
        return resolve_model(self.agents.model, self.agents.params, self.agents.dim, search)

    @property
    def base_dir(self) -> str | None:
        """The folder of the scenario file (relative paths and user modules are found there)."""
        return self._base_dir

    @property
    def source(self) -> str | None:
        """The file (or built-in name) the scenario was read from, named in errors."""
        return self._source

    def make_quantizer(self) -> Quantizer:
        """The quantizer (see [make_quantizer][edgeagree.quantizers.make_quantizer])."""
        return make_quantizer(self.quantizer.kind, self.quantizer.delta, self.quantizer.eta)

    # ------------------------------------------------------------------ copies and export
    def with_overrides(self, overrides: Mapping[str, Any]) -> Scenario:
        """Return a validated copy with dotted fields replaced.

        Parameters
        ----------
        overrides : mapping of str to value
            ``{"quantizer.delta": 0.1, "protocol.sigma": 2.0, "initial.seed": 3}``.

        Raises
        ------
        ConfigError
            If a path names no field, or the new value is invalid.
        """
        data = self.model_dump()
        for path, value in overrides.items():
            _set_path(data, path, value)
        return scenario_from_dict(data, source=self._source or self.name, base_dir=self._base_dir)

    def to_dict(self) -> dict[str, Any]:
        """The scenario as plain data (the TOML structure; ``None`` fields dropped)."""
        return self.model_dump(exclude_none=True)

    def to_json(self) -> str:
        """The scenario as a JSON string (sorted keys), e.g. for dataset metadata."""
        return json.dumps(self.to_dict(), sort_keys=True)


def _tree_positions(numbers: list[int], g: Digraph) -> list[int]:
    """0-based tree edge positions from the file's 1-based edge numbers, checked here so that
    the messages speak of the numbers the user wrote."""
    L, N = g.num_edges, g.num_nodes
    bad = [k for k in numbers if not 1 <= k <= L]
    if bad:
        raise ValueError(
            f"graph.spanning_tree: edge numbers are 1-based, in [1, {L}]; got {bad} in {numbers}"
        )
    if len(set(numbers)) != len(numbers):
        raise ValueError(f"graph.spanning_tree: edge numbers repeat in {numbers}")
    if len(numbers) != N - 1:
        raise ValueError(
            f"graph.spanning_tree: a spanning tree of {N} nodes has {N - 1} "
            f"edges, got {len(numbers)}: {numbers}"
        )
    return [k - 1 for k in numbers]


def _wrap(field: str, build: Any) -> Any:
    """Run ``build()``, turning library errors into ValueErrors located at ``field``."""
    try:
        return build()
    except ConfigError as exc:
        if exc.source and exc.source != field:  # e.g. the edge-list CSV: name that file too
            raise ValueError(f"{field}: {exc}") from None
        inner = exc.field or ""
        # an inner field under this section is kept; a Python parameter name is dropped
        inner = inner[len(field) :].lstrip(".") if inner.startswith(field) else ""
        loc = f"{field}.{inner}" if inner else field
        raise ValueError(f"{loc}: {exc.message}") from None
    except EdgeAgreeError as exc:
        msg = str(exc)
        sep = "." if msg[:1].isalpha() and ":" in msg.split(" ")[0] else ": "
        raise ValueError(f"{field}{sep}{msg}") from None


def _walk(data: dict[str, Any], path: str, what: str = "field") -> tuple[dict[str, Any], str]:
    """The mapping that holds the last key of dotted ``path``, and that key (the one walker
    behind reading and overriding a field)."""
    parts = path.split(".")
    node: Any = data
    for i, key in enumerate(parts):
        if not isinstance(node, dict) or key not in node:
            where = ".".join(parts[:i]) or "the scenario"
            valid = sorted(node) if isinstance(node, dict) else []
            raise ConfigError(f"no {what} {key!r} in {where}; valid fields are {valid}", field=path)
        if i == len(parts) - 1:
            return node, key
        node = node[key]
    raise ConfigError("expected a dotted field name, got ''", field=path)  # pragma: no cover


def _set_path(data: dict[str, Any], path: str, value: Any) -> None:
    node, key = _walk(data, path)
    node[key] = value


def field_value(scenario: Scenario, path: str, what: str = "field") -> Any:
    """The value of dotted field ``path`` of ``scenario`` (``"quantizer.delta"``).

    Raises
    ------
    ConfigError
        If ``path`` names no field; the message lists the valid ones.
    """
    node, key = _walk(scenario.model_dump(), path, what)
    return node[key]


# ---------------------------------------------------------------------- loading
def scenario_from_dict(
    data: Mapping[str, Any], source: str | None = None, base_dir: str | Path | None = None
) -> Scenario:
    """Validate plain data (the TOML structure) into a [`Scenario`][edgeagree.scenario.Scenario].

    Parameters
    ----------
    data : mapping
        The scenario's sections.
    source : str, optional
        Where the data came from, named in errors.
    base_dir : path, optional
        Folder against which a relative ``graph.edge_list`` is resolved.
    """
    if not isinstance(data, Mapping):
        raise ArgumentTypeError(
            f"expected a mapping of sections (the TOML structure), got {type(data).__name__} "
            f"{_short_repr(data)}",
            field="data",
            source=source,
        )
    ctx = {"base_dir": str(base_dir) if base_dir is not None else None}
    try:
        sc = Scenario.model_validate(dict(data), context=ctx)
    except ValidationError as exc:
        raise _config_error(exc, source) from None
    sc._base_dir = ctx["base_dir"]
    sc._source = source
    return sc


#: Pydantic's union branches, dropped from error locations ("edges[0][0].int" -> "edges[0][0]").
_BRANCHES = {"int", "str", "float", "list[float]", "tuple[float, float]"}

#: What each kind of field expects, for messages that pydantic words for programmers.
_EXPECT = {
    "graph.edges[]": "a [tail, head] pair of node labels",
    "graph.edges[][]": "a node label (an integer or a string)",
    "agents.lipschitz": "two numbers [xi_1, xi_2] >= 0",
    "graph.nodes[]": "a node label (an integer or a string)",
}


def _config_error(exc: ValidationError, source: str | None) -> ConfigError:
    seen: dict[str, str] = {}
    for err in exc.errors():
        loc = _dotted(tuple(p for p in err["loc"] if p not in _BRANCHES))
        seen.setdefault(loc, _explain(loc, err))
    msgs = [f"{loc}: {text}" if loc else text for loc, text in list(seen.items())[:3]]
    more = f" (and {len(seen) - 3} more errors)" if len(seen) > 3 else ""
    return ConfigError("; ".join(msgs) + more, source=source)


def _explain(loc: str, err: Any) -> str:
    """One error in the words of the scenario format: expected, got, and what to do."""
    kind, value = err["type"], err.get("input")
    generic = _EXPECT.get(_shape(loc)) or _EXPECT.get(_shape(loc.rsplit("[", 1)[0]))
    if kind == "extra_forbidden":
        return _unknown_key(loc)
    if kind == "missing":
        if loc.endswith("]") and generic:  # a tuple with too few items
            return f"expected {generic}, got too few values"
        section = loc.split(".")[0]
        return (
            "required; add it"
            if "." in loc or loc == ""
            else f"the [{section}] section is required"
        )
    if kind in ("too_long", "too_short") and generic:
        return f"expected {generic}, got {_short_repr(value)}"
    if kind in ("model_type", "dict_type", "model_attributes_type"):
        return f"expected a table (a [section] or {{ key = value }}), got {_short_repr(value)}"
    if kind == "finite_number":
        return f"expected a finite number, got {_short_repr(value)}; NaN and inf are not allowed"
    bound = err.get("ctx", {})
    for key, words in (("gt", ">"), ("ge", ">="), ("lt", "<"), ("le", "<=")):
        if (
            kind in ("greater_than", "greater_than_equal", "less_than", "less_than_equal")
            and key in bound
        ):
            limit = bound[key]
            limit = f"{limit:g}" if isinstance(limit, (int, float)) else limit
            return (
                f"expected a number {words} {limit}, got {_short_repr(value)}; "
                f"{_bound_fix(loc, f'{words} {limit}')}"
            )
    if kind.endswith(("_type", "_parsing", "_from_float")):
        want = generic or err["msg"].removeprefix("Input should be ")
        return f"expected {want}, got {_short_repr(value)}"
    text = err["msg"].removeprefix("Value error, ")
    if kind not in ("value_error", "assertion_error") and "input" in err:
        text += f" (got {_short_repr(value)})"
    return text


#: Fixes for a number out of bounds where "give a number > 0" would not say enough.
_BOUND_FIXES = {"graph.weights[]": "an edge of weight 0 is no edge: remove it instead"}


def _bound_fix(loc: str, rule: str) -> str:
    """What to write instead of a number out of bounds: one within them, or the default."""
    if _shape(loc) in _BOUND_FIXES:
        return f"give a number {rule}; {_BOUND_FIXES[_shape(loc)]}"
    section, _, key = loc.rpartition(".")
    model = _section_model(section)
    field = model.model_fields.get(key) if model is not None else None
    default = field.default if field is not None else None
    if isinstance(default, int | float) and not isinstance(default, bool):
        return f"give a number {rule}, or leave {key} out for its default {default:g}"
    return f"give a number {rule}"


def _unknown_key(loc: str) -> str:
    """``unknown key; did you mean 'sigma'?``, or the valid fields where none is close."""
    parent, _, key = loc.rpartition(".")
    model = _section_model(parent)
    fields = sorted(model.model_fields) if model is not None else []
    close = difflib.get_close_matches(key, fields, n=1)
    if close:
        return f"unknown key; did you mean {close[0]!r}?"
    if fields:
        where = f"of [{parent}]" if parent else "at the top level"
        return f"unknown key; the fields {where} are {', '.join(fields)}"
    return "unknown key; check its spelling against the documented fields"


def _section_model(section: str) -> type[BaseModel] | None:
    """The model of ``section`` (``""``: the whole scenario), or None if it is not a section."""
    if not section:
        return Scenario
    info = Scenario.model_fields.get(section)
    model = info.annotation if info is not None else None
    return model if isinstance(model, type) and issubclass(model, BaseModel) else None


def _shape(loc: str) -> str:
    """``graph.edges[3][0]`` -> ``graph.edges[][]``: the location without its indices."""
    return re.sub(r"\[\d+\]", "[]", loc)


def _dotted(loc: tuple[Any, ...]) -> str:
    out = ""
    for part in loc:
        if isinstance(part, int):
            out += f"[{part}]"
        else:
            out += ("." if out else "") + str(part)
    return out


def _short_repr(value: Any) -> str:
    text = repr(value)
    if isinstance(value, float) and not math.isfinite(value):
        return text
    return text if len(text) <= 60 else text[:57] + "..."


def load_scenario(path_or_name: str | PathLike[str]) -> Scenario:
    """Load a scenario from a TOML file, or a built-in one by name.

    Parameters
    ----------
    path_or_name : str or path
        A TOML file, or one of [`BUILTIN_SCENARIOS`][edgeagree.scenario.BUILTIN_SCENARIOS].

    Raises
    ------
    ConfigError
        If the file is missing, is not valid TOML, or fails validation; the message names the
        file and the dotted field.
    """
    if isinstance(path_or_name, Scenario):
        return path_or_name
    key = str(path_or_name)
    path = Path(key)
    if not path.is_file() and key in BUILTIN_SCENARIOS:
        text = resources.files("edgeagree.scenarios").joinpath(f"{key}.toml").read_text()
        return _parse(text, source=key, base_dir=None)
    if path.is_dir():
        raise ConfigError(
            "is a folder; expected a scenario .toml file in it, or a built-in name "
            f"{list(BUILTIN_SCENARIOS)}",
            source=key,
        )
    if not path.is_file():
        raise ConfigError(
            f"no such scenario file, and not a built-in scenario name; built-in names are "
            f"{list(BUILTIN_SCENARIOS)}",
            source=key,
        )
    try:
        text = path.read_text()
    except (OSError, UnicodeDecodeError) as exc:
        raise ConfigError(f"cannot read the file: {exc}", source=key) from exc
    return _parse(text, source=key, base_dir=path.parent)


def _parse(text: str, source: str, base_dir: str | Path | None) -> Scenario:
    try:
        data = tomllib.loads(text)
    except tomllib.TOMLDecodeError as exc:
        raise ConfigError(f"malformed TOML: {exc}", source=source) from None
    data.setdefault("name", Path(source).stem if source not in BUILTIN_SCENARIOS else source)
    return scenario_from_dict(data, source=source, base_dir=base_dir)


#: Anything that names a scenario: a [Scenario][edgeagree.scenario.Scenario], a path to a TOML
#: file, or the name of a built-in scenario.
ScenarioLike = Scenario | str | PathLike[str]


def as_scenario(scenario: ScenarioLike, *, field: str = "scenario") -> Scenario:
    """The one way in: a [Scenario][edgeagree.scenario.Scenario] as it is, a path or a
    built-in name through [load_scenario][edgeagree.scenario.load_scenario].

    Parameters
    ----------
    scenario : Scenario, str or path
    field : str
        The parameter name used in the error for any other type.

    Raises
    ------
    ArgumentTypeError
        (a `TypeError` and a [ConfigError][edgeagree.errors.ConfigError]) for anything else,
        naming what was given.

    Examples
    --------
    >>> as_scenario("paper-uniform").name
    'paper-uniform'
    """
    if isinstance(scenario, Scenario):
        return scenario
    if isinstance(scenario, str | PathLike):
        return load_scenario(scenario)
    raise ArgumentTypeError(
        f"expected a Scenario, a path to a TOML file or a built-in name "
        f"{list(BUILTIN_SCENARIOS)}, got {type(scenario).__name__} {_short_repr(scenario)}",
        field=field,
    )


def initial_states(
    scenario: Scenario, seeds: Sequence[int]
) -> tuple[NDArray[np.float64], NDArray[np.float64]]:
    """The one seeding rule: the initial states of runs with the given seeds.

    Run ``b`` draws ``x0`` then ``v0``, each ``rng.uniform(initial.low, initial.high,
    (N, dim))``, with ``rng = numpy.random.default_rng(seeds[b])``; explicit ``initial.x`` and
    ``initial.v`` are used as given by every run. The state depends on ``(scenario.initial,
    seed)`` (and the graph's size) only, identically in ``simulate``, ``simulate_batch``,
    ``sweep`` and ``reproduce``, so ``edgeagree simulate SCENARIO --seed S`` reruns any run
    whose seed is ``S``.

    Parameters
    ----------
    scenario : Scenario
    seeds : (B,) sequence of int >= 0

    Returns
    -------
    x0, v0 : (B, N, dim) ndarray of float64

    Examples
    --------
    >>> sc = load_scenario("paper-uniform")
    >>> x, v = initial_states(sc, [0, 1])
    >>> x.shape, bool((x[0] == sc.initial_state()[0]).all())
    ((2, 5, 3), True)
    """
    ini = scenario.initial
    B = len(seeds)
    if ini.x is not None and ini.v is not None:
        x = np.array(ini.x, dtype=np.float64)
        v = np.array(ini.v, dtype=np.float64)
        return np.repeat(x[None], B, axis=0), np.repeat(v[None], B, axis=0)
    shape = (scenario.digraph().num_nodes, scenario.agents.dim)
    xs = np.empty((B, *shape))
    vs = np.empty((B, *shape))
    for b, seed in enumerate(seeds):
        rng = np.random.default_rng(int(seed))
        xs[b] = rng.uniform(ini.low, ini.high, shape)
        vs[b] = rng.uniform(ini.low, ini.high, shape)
    return xs, vs
