"""The entry points: one run of a scenario, a batch of runs, or a system without a scenario.

* [simulate][edgeagree.simulation.simulate] - one run of a scenario;
* [simulate_batch][edgeagree.simulation.simulate_batch] - ``B`` runs sharing the graph and the
  model, differing in initial state, quantizer step and/or gains;
* [simulate_system][edgeagree.simulation.simulate_system] - the same without a scenario: a
  graph, a model, a quantizer, gains and initial states.

Every one validates its arguments once, picks the engine from the method
([engine_for][edgeagree.simulation.engine.engine_for]) and builds the dataset of
[edgeagree.simulation.result][].
"""

from __future__ import annotations

import dataclasses
import json
from collections.abc import Callable, Mapping, Sequence
from typing import Any

import numpy as np
from numpy.typing import ArrayLike, NDArray

from .._sizes import RunSize, check_run_size
from .._validate import not_bool, one_of, positive_int, positive_number, real_array
from ..edgespace import EdgeSpace, decompose
from ..errors import ArgumentTypeError, ConfigError
from ..graph import Digraph, as_digraph
from ..integrators import METHODS, ButcherTableau, get_method
from ..models import AgentModel
from ..quantizers import Quantizer, make_quantizer
from ..reorder import ORDERINGS, permute_graph, rcm_order
from ..scenario import Scenario, ScenarioLike, as_scenario, initial_states
from .engine import ENGINES, Engine, RawRun, engine_for
from .problem import (
    Gains,
    Problem,
    per_run,
    quantizers_per_run,
    sample_steps,
    states,
    steps,
)
from .result import SimulationResult, build_dataset

__all__ = ["run_scenario", "simulate", "simulate_batch", "simulate_system"]

Array = NDArray[np.float64]


def simulate_system(
    graph: Digraph,
    model: AgentModel,
    quantizer: Quantizer | Sequence[Quantizer],
    x0: ArrayLike,
    v0: ArrayLike,
    *,
    t_end: float,
    dt: float,
    sigma: ArrayLike | None = 1.0,
    alpha: ArrayLike | None = None,
    beta: ArrayLike | None = None,
    method: str | ButcherTableau = "rk4",
    save_every: int = 1,
    sample_period: float | None = None,
    event_tol: float = 1e-10,
    log_floor: float = 1e-6,
    workers: int = 1,
    edge_space: EdgeSpace | None = None,
    max_state: float = 1e8,
    attrs: Mapping[str, Any] | None = None,
    progress: Callable[[float], None] | None = None,
    max_bytes: float | None = None,
    reorder: str = "none",
) -> SimulationResult:
    """Integrate the quantized closed loop, Eq. (dyn1), for one run or a batch.

    Parameters
    ----------
    graph : Digraph
    model : AgentModel
        From [`edgeagree.models.resolve_model()`][edgeagree.models.resolve_model].
    quantizer : Quantizer or (B,) sequence of Quantizer
        From [make_quantizer][edgeagree.quantizers.make_quantizer]; one per run where the
        steps differ (all of one kind).
    x0, v0 : (N, dim) or (B, N, dim) array_like of float
        Initial states; a leading axis makes a batch of ``B`` runs.
    t_end, dt : float
        Horizon and fixed step: ``t_end / dt`` steps, a whole number of them (else
        ``ConfigError``).
    sigma : float or (B,) array_like, optional
        ``alpha = sigma^2``, ``beta = sigma^3`` unless given.
    alpha, beta : float or (B,) array_like, optional
        Coupling gains of Eq. (quantizedpro).
    method : {"euler", "heun", "rk4", "events"} or ButcherTableau
        A fixed-step tableau, or an engine name (see
        [engine_for][edgeagree.simulation.engine.engine_for]).
    save_every : int
        Keep every ``save_every``-th step (and the last).
    sample_period : float, optional
        Zero-order-hold period ``h`` (a multiple of ``dt``); ``None`` measures at every stage.
    event_tol : float
        ``method = "events"``: every switching time is located to
        ``max(event_tol, event_tol |t|)`` (relative and absolute).
    log_floor : float
        ``method = "events"`` with the logarithmic quantizer: its fine zone, ``q(a) = a`` for
        ``|a| < r_0 <= log_floor`` (``0 < log_floor < 1``; the fixed-step engines use the
        map down to the smallest subnormal).
    workers : int
        ``method = "events"``: processes over which the runs of a batch are spread (1: this
        process). Each run is a pure function of its inputs, so the result is the same bit for
        bit; the graph and model must pickle (a model defined in ``__main__`` of a script
        does not: define it in a module). The fixed-step engine ignores it (its batches use
        numba's threads).
    edge_space : EdgeSpace, optional
        Spanning tree for ``z_T`` (default: [`decompose()`][edgeagree.edgespace.decompose]).
    max_state : float
        Divergence bound on every entry of ``x_i`` and ``v_i`` (see the module docstring).
    attrs : mapping, optional
        Extra dataset attributes (a scenario's JSON goes here).
    progress : callable, optional
        Called with the finished fraction after each chunk of steps.
    max_bytes : float, optional
        Limit on the estimated memory of the result, and with ``method="events"`` of the
        engine's dense matrices (default 4 GiB, see `edgeagree._sizes`); a larger call is
        refused before anything is allocated.
    reorder : {"none", "rcm"}
        ``"rcm"``: integrate on the agents renumbered by reverse Cuthill-McKee
        ([rcm_order][edgeagree.reorder.rcm_order], memory locality on large graphs) and map
        the states back; the dataset is in the user's numbering, its ``reorder`` attribute
        says which order was integrated. Fixed-step methods only.

    Returns
    -------
    SimulationResult

    Raises
    ------
    ConfigError
        Before any integration, for a non-positive ``dt``, ``t_end < dt``, initial states of
        the wrong shape or with NaN, bad gains or steps, booleans given as numbers, an
        unknown method or ordering, or ``reorder="rcm"`` with ``method="events"``.
    TooLargeError
        Before anything is allocated, when the estimated result exceeds ``max_bytes``, or
        with ``method="events"`` the loop's dense matrices do (about ``8 (2 n^2 + 5 m n)``
        bytes per process, ``n = 2 N dim``, ``m = 2 L dim``; see `edgeagree._sizes`).

    Notes
    -----
    $$
    \\dot v_i = f(x_i, v_i, t) + \\alpha \\sum_j a_{ij} Q(x_j - x_i)
              + \\beta \\sum_j a_{ij} Q(v_j - v_i).
    $$

    A fixed step on this discontinuous field: see the module docstring.

    With ``reorder="rcm"`` the edge list keeps its order (only the endpoints are renamed), so
    each head sums its in-edges in the same order and every agent's right-hand side is the same
    floating-point expressions on the same numbers: the states are bit for bit those of the
    unreordered run (a user model must treat the agents alike, as Eq. (dyn1)'s $f$ does). Only
    ``stop_agent`` may differ, where several agents cross ``max_state`` in the same step.

    Examples
    --------
    >>> from edgeagree.models import resolve_model
    >>> from edgeagree.quantizers import make_quantizer
    >>> g = Digraph.from_edges([(0, 1), (1, 2), (2, 0)])
    >>> r = simulate_system(g, resolve_model("double-integrator", {}, 1),
    ...                     make_quantizer("none", 1.0), [[1.0], [0.0], [-1.0]],
    ...                     np.zeros((3, 1)), t_end=20.0, dt=0.01, save_every=100)
    >>> bool(r["z_norm"][-1] < 1e-3), str(r["status"].values)
    (True, 'ok')
    """
    graph = as_digraph(graph, "graph")
    if not isinstance(model, AgentModel):
        raise ArgumentTypeError(
            f"expected an AgentModel, got {type(model).__name__} {model!r:.60}; build one with "
            "edgeagree.models.resolve_model(name, params, dim)",
            field="model",
        )
    dt = positive_number("simulation.dt", dt)
    t_end = positive_number("simulation.t_end", t_end)
    n_steps = steps(t_end, dt)
    every = positive_int("simulation.save_every", save_every)
    N, dim = graph.num_nodes, model.dim
    X = states("initial.x", x0, N, dim)  # checked first: np.shape of a ragged list raises
    V = states("initial.v", v0, N, dim)
    B = X.shape[0]
    size = RunSize.of(n_steps, every, N, graph.num_edges, dim, B)
    check_run_size(size, max_bytes, raise_with="max_bytes, simulation.max_bytes in a scenario")
    if X.shape != V.shape:
        raise ConfigError(f"x0 has shape {X.shape} but v0 {V.shape}", field="initial.v")
    batch = np.ndim(x0) == 3
    al, be, sg = _gains(sigma, alpha, beta, B)
    qs = quantizers_per_run(quantizer, B)
    tableau = method if isinstance(method, ButcherTableau) else None
    name = tableau.name if tableau is not None else str(method)
    engine = engine_for(name) if tableau is None else ENGINES["fixed-step"]
    if tableau is None and name in METHODS:
        tableau = get_method(name)
    n_workers = positive_int("simulation.workers", workers)
    engine.check_size(N, graph.num_edges, dim, min(n_workers, B), max_bytes)
    order = _ordering(reorder, engine)
    perm = rcm_order(graph)[0] if order == "rcm" else None
    p = Problem(
        graph if perm is None else permute_graph(graph, perm),
        model,
        qs[0].kind,
        name,
        tableau,
        dt,
        n_steps,
        every,
        sample_steps(sample_period, dt),
        positive_number("max_state", max_state),
        {
            "event_tol": positive_number("simulation.event_tol", event_tol),
            "log_floor": positive_number("simulation.log_floor", log_floor),
            "workers": n_workers,
        },
    )
    es = edge_space if edge_space is not None else decompose(graph)
    gains = Gains(al, be, sg, qs)
    if perm is None:
        raw = engine.run(p, X, V, gains, progress)
    else:
        raw = _unpermuted(engine.run(p, X[:, perm], V[:, perm], gains, progress), perm)
        p = dataclasses.replace(p, graph=graph)
    extra = {**(attrs or {}), "reorder": order}
    return SimulationResult(build_dataset(p, engine, es, raw, gains, batch, extra))


def _ordering(reorder: Any, engine: Engine) -> str:
    """``reorder`` checked: one of ``ORDERINGS``, and ``"none"`` for the event engine."""
    order = one_of("reorder", reorder, ORDERINGS, 'give "rcm" or "none" (the default)')
    if order != "none" and engine.name != "fixed-step":
        raise ConfigError(
            f"expected 'none' with the {engine.name!r} engine, got {order!r}; it runs in the "
            "graph's own numbering: drop reorder or use a fixed-step method (rk4)",
            field="reorder",
        )
    return order


def _unpermuted(raw: RawRun, perm: NDArray[np.int64]) -> RawRun:
    """``raw`` of a run on ``permute_graph(graph, perm)`` in the numbering of ``graph``."""
    inverse = np.empty_like(perm)
    inverse[perm] = np.arange(perm.size, dtype=np.int64)
    agent = np.where(raw.stop_agent >= 0, perm[np.maximum(raw.stop_agent, 0)], -1)
    return dataclasses.replace(
        raw, x=raw.x[:, :, inverse], v=raw.v[:, :, inverse], stop_agent=agent
    )


def _gains(
    sigma: ArrayLike | None, alpha: ArrayLike | None, beta: ArrayLike | None, B: int
) -> tuple[Array, Array, Array]:
    if sigma is None and (alpha is None or beta is None):
        raise ConfigError("give sigma, or both alpha and beta", field="protocol.sigma")
    sg = np.full(B, np.nan) if sigma is None else per_run("protocol.sigma", sigma, B)
    with np.errstate(over="ignore"):
        al = sg**2 if alpha is None else per_run("protocol.alpha", alpha, B)
        be = sg**3 if beta is None else per_run("protocol.beta", beta, B)
    for name, g in (("protocol.alpha", al), ("protocol.beta", be)):
        if not np.all(np.isfinite(g) | np.isnan(sg)):
            raise ConfigError(
                f"sigma = {sg.tolist()} gives {name.split('.')[1]} = {g.tolist()}, beyond the "
                "float range; give a smaller sigma",
                field="protocol.sigma",
            )
    return np.ascontiguousarray(al), np.ascontiguousarray(be), sg


def _scenario_args(sc: Scenario, overrides: Mapping[str, Any]) -> Scenario:
    clean = {k: v for k, v in overrides.items() if v is not None}
    for k, v in clean.items():
        if k not in _STR_FIELDS:  # a string field refuses True itself, naming a string
            not_bool(k, v, "an integer" if k in _INT_FIELDS else "a number")
    return sc.with_overrides(clean) if clean else sc


_INT_FIELDS = ("initial.seed", "simulation.save_every")
_STR_FIELDS = ("simulation.reorder",)


def _max_state(sc: Scenario, max_state: float | None) -> float:
    """The divergence bound: ``max_state`` if given, else ``simulation.max_state``."""
    if max_state is None:
        return float(sc.simulation.max_state)
    return positive_number("max_state", max_state)


def simulate(
    scenario: ScenarioLike,
    *,
    delta: float | None = None,
    sigma: float | None = None,
    t_end: float | None = None,
    dt: float | None = None,
    seed: int | None = None,
    save_every: int | None = None,
    max_state: float | None = None,
    progress: Callable[[float], None] | None = None,
    reorder: str | None = None,
) -> SimulationResult:
    """Simulate one run of a scenario (overrides are validated through the scenario).

    Parameters
    ----------
    scenario : Scenario or str
        A [`Scenario`][edgeagree.scenario.Scenario], a path, or a built-in name such as
        ``"paper-uniform"``.
    delta, sigma, t_end, dt, seed, save_every : optional
        Override ``quantizer.delta``, ``protocol.sigma`` (and drop explicit ``alpha``/``beta``
        only if they were not given), ``simulation.t_end``, ``simulation.dt``,
        ``initial.seed``, ``simulation.save_every``. Booleans are refused.
    max_state : float, optional
        Divergence bound on every node state entry (default: the scenario's
        ``simulation.max_state``).
    progress : callable, optional
        See [`simulate_system()`][edgeagree.simulation.runs.simulate_system].
    reorder : {"none", "rcm"}, optional
        Override ``simulation.reorder`` (the result is in the scenario's numbering either way).

    Returns
    -------
    SimulationResult
        Its ``scenario`` attribute holds the scenario as JSON.
    """
    not_bool("max_state", max_state)
    sc = as_scenario(scenario)
    sc = _scenario_args(
        sc,
        {
            "quantizer.delta": delta,
            "protocol.sigma": sigma,
            "simulation.t_end": t_end,
            "simulation.dt": dt,
            "initial.seed": seed,
            "simulation.save_every": save_every,
            "simulation.reorder": reorder,
        },
    )
    x0, v0 = sc.initial_state()
    return run_scenario(sc, x0, v0, max_state=_max_state(sc, max_state), progress=progress)


def run_scenario(
    sc: Scenario,
    x0: ArrayLike,
    v0: ArrayLike,
    *,
    delta: ArrayLike | None = None,
    sigma: ArrayLike | None = None,
    max_state: float | None = None,
    progress: Callable[[float], None] | None = None,
) -> SimulationResult:
    """The one scenario-to-arguments adapter: run ``sc`` from the given initial states.

    Parameters
    ----------
    sc : Scenario
    x0, v0 : (N, dim) or (B, N, dim) array_like
    delta, sigma : float or (B,) array_like, optional
        Per-run quantizer steps and ``sigma`` (default: the scenario's).
    max_state : float, optional
        Default: ``simulation.max_state``.
    progress : callable, optional
    """
    pr = sc.protocol
    alpha: float | None = pr.alpha_value if sigma is None else pr.alpha
    beta: float | None = pr.beta_value if sigma is None else pr.beta
    if sigma is None:
        sigma = pr.sigma
    B = np.shape(x0)[0] if np.ndim(x0) == 3 else 1
    try:
        return _run_scenario(sc, x0, v0, delta, sigma, alpha, beta, max_state, B, progress)
    except ConfigError as exc:
        if exc.source is not None or sc.source is None:
            raise
        raise ConfigError(exc.message, field=exc.field, source=sc.source) from None


def _run_scenario(
    sc: Scenario,
    x0: ArrayLike,
    v0: ArrayLike,
    delta: ArrayLike | None,
    sigma: ArrayLike | None,
    alpha: float | None,
    beta: float | None,
    max_state: float | None,
    B: int,
    progress: Callable[[float], None] | None,
) -> SimulationResult:
    sim = sc.simulation
    return simulate_system(
        sc.digraph(),
        sc.model(),
        _quantizers(sc, delta, B),
        x0,
        v0,
        t_end=sim.t_end,
        dt=sim.dt,
        sigma=sigma,
        alpha=alpha,
        beta=beta,
        method=sim.method,
        save_every=sim.save_every,
        sample_period=sim.sample_period,
        event_tol=sim.event_tol,
        log_floor=sim.log_floor,
        workers=sim.workers,
        edge_space=sc.edge_space(),
        max_state=_max_state(sc, max_state),
        attrs={"scenario": json.dumps(sc.to_dict()), "scenario_name": sc.name},
        progress=progress,
        max_bytes=sim.max_bytes,
        reorder=sim.reorder,
    )


def _quantizers(sc: Scenario, delta: ArrayLike | None, B: int) -> list[Quantizer]:
    """The scenario's quantizer, or one per run with the given steps (validated here, once)."""
    if delta is None:
        return [sc.make_quantizer()] * B
    steps_ = per_run("quantizer.delta", delta, B)
    return [make_quantizer(sc.quantizer.kind, float(d), sc.quantizer.eta) for d in steps_]


def simulate_batch(
    scenario: ScenarioLike,
    *,
    x0: ArrayLike | None = None,
    v0: ArrayLike | None = None,
    delta: ArrayLike | None = None,
    sigma: ArrayLike | None = None,
    seeds: ArrayLike | None = None,
    n_runs: int | None = None,
    max_state: float | None = None,
    progress: Callable[[float], None] | None = None,
    reorder: str | None = None,
) -> SimulationResult:
    """Simulate ``B`` runs of a scenario that share its graph, model and quantizer kind.

    Every argument that has a run axis fixes ``B``; they must agree (a conflict is refused,
    naming both).

    Parameters
    ----------
    scenario : Scenario or str
    x0, v0 : (B, N, dim) array_like, optional
        Initial states, both or neither (one run is ``simulate``'s job: a 2-D array is
        refused); default: the scenario's, repeated, or drawn per seed in ``seeds``.
    delta : float or (B,) array_like, optional
        Per-run quantizer steps.
    sigma : float or (B,) array_like, optional
        Per-run ``sigma`` (``alpha = sigma^2``, ``beta = sigma^3`` unless the scenario fixes
        them).
    seeds : (B,) sequence of int, optional
        Draw run ``b``'s initial state as the scenario would with ``initial.seed = seeds[b]``
        (not together with ``x0``, ``v0``).
    n_runs : int, optional
        ``B``, an integer >= 1.
    max_state : float, optional
        Divergence bound (default: the scenario's ``simulation.max_state``).
    progress : callable, optional
        See [`simulate_system()`][edgeagree.simulation.runs.simulate_system].
    reorder : {"none", "rcm"}, optional
        Override ``simulation.reorder``.

    Returns
    -------
    SimulationResult
        With a ``run`` dimension.

    Raises
    ------
    ConfigError
        Before any integration: no size given, sizes that disagree, an empty ``seeds``,
        ``n_runs < 1``, only one of ``x0``/``v0``, ``x0``/``v0`` not ``(B, N, dim)``, or
        ``seeds`` together with ``x0``/``v0``.
    """
    not_bool("max_state", max_state)
    sc = _scenario_args(as_scenario(scenario), {"simulation.reorder": reorder})
    X, V = _batch_states(sc, x0, v0, delta, sigma, seeds, n_runs)
    return run_scenario(
        sc, X, V, delta=delta, sigma=sigma, max_state=_max_state(sc, max_state), progress=progress
    )


def _batch_states(sc: Scenario, *args: Any) -> tuple[Array, Array]:
    """Check ``simulate_batch``'s sizes; return the ``(B, N, dim)`` initial states."""
    x0, v0, delta, sigma, seeds, n_runs = args
    N, dim = len(sc.digraph().nodes), sc.agents.dim
    if (x0 is None) != (v0 is None):
        raise ConfigError(
            "got only one of x0 and v0; give both x0 and v0 or neither (then the initial "
            "states are the scenario's)",
            field="x0" if x0 is None else "v0",
        )
    sizes: dict[str, int] = {}
    X = V = None
    if x0 is not None:
        X, V = _batch_array("x0", x0, N, dim), _batch_array("v0", v0, N, dim)
        sizes["x0"], sizes["v0"] = X.shape[0], V.shape[0]
    seed_list = None if seeds is None else _seed_list(seeds)
    if seed_list is not None:
        if X is not None:
            raise ConfigError(
                "seeds draw the initial states, but x0 and v0 give them too; give one of them",
                field="seeds",
            )
        sizes["seeds"] = len(seed_list)
    for name, a in (("delta", delta), ("sigma", sigma)):
        if a is not None and np.ndim(a) >= 1:
            sizes[name] = int(np.shape(a)[0])
    if n_runs is not None:
        sizes["n_runs"] = _n_runs(n_runs)
    _sizes_agree(sizes)
    if X is not None and V is not None:
        return X, V
    return _scenario_states(sc, seed_list, next(iter(sizes.values())))


def _batch_array(name: str, a: ArrayLike, N: int, dim: int) -> Array:
    arr = real_array(name, a)
    if arr.ndim != 3 or arr.shape[1:] != (N, dim) or arr.shape[0] < 1:
        raise ConfigError(
            f"expected a (B, N, dim) = (B, {N}, {dim}) array with B >= 1 for a batch, got "
            f"shape {arr.shape}; for one run use simulate()",
            field=name,
        )
    return arr


def _seed_list(seeds: Any) -> list[int]:
    try:
        if isinstance(seeds, str | bytes):
            raise TypeError
        vals = [s.item() if isinstance(s, np.generic) else s for s in seeds]
    except TypeError:
        raise ConfigError(
            f"expected a sequence of integers (one seed per run), got {seeds!r}", field="seeds"
        ) from None
    if not vals:
        raise ConfigError(f"expected at least one seed, got {vals}", field="seeds")
    if any(isinstance(s, bool) or not isinstance(s, int) for s in vals):
        raise ConfigError(f"expected integers, got {vals}", field="seeds")
    if any(s < 0 for s in vals):
        raise ConfigError(
            f"expected integers >= 0 (numpy.random.default_rng's seeds), got {vals}; give "
            "non-negative seeds, e.g. range(B)",
            field="seeds",
        )
    return vals


def _n_runs(n_runs: Any) -> int:
    return positive_int("n_runs", n_runs)


def _sizes_agree(sizes: Mapping[str, int]) -> None:
    if not sizes:
        raise ConfigError(
            "give x0 and v0, delta, sigma, seeds or n_runs to size the batch", field="n_runs"
        )
    (first, b), *rest = sizes.items()
    for name, n in rest:
        if n != b:
            raise ConfigError(
                f"got {n} runs but {first} has {b}; give sizes that agree, or only one of them",
                field=name,
            )


def _scenario_states(sc: Scenario, seeds: list[int] | None, B: int) -> tuple[Array, Array]:
    return initial_states(sc, [sc.initial.seed] * B if seeds is None else seeds)
