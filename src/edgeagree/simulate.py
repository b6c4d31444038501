"""Simulation of the quantized closed loop, Eq. (dyn1) of the paper, and its result dataset.

Three entry points, from the most to the least convenient:

* :func:`simulate` - one run of a :class:`~edgeagree.scenario.Scenario`;
* :func:`simulate_batch` - ``B`` runs of a scenario sharing its graph and model, differing in
  initial state, quantizer step and/or gains;
* :func:`simulate_system` - the same without a scenario: a graph, a model, a quantizer, gains
  and initial states (what the theory, sweep and reproduce code call).

Each returns a :class:`SimulationResult` wrapping an ``xarray.Dataset``:

======================  ==========================================  ============================
variable                dims                                        meaning
======================  ==========================================  ============================
``x``, ``v``            (run,) time, agent, component               node states
``x_e``, ``v_e``        (run,) time, edge, component                ``E^T x``: ``x_tail - x_head``
``z_T``                 (run,) time, part, tree_edge, component     ``[x_T; v_T]`` (Sec. 3.2)
``z_norm``              (run,) time                                 ``|z| = |[x_e; v_e]|``
``z_T_norm``            (run,) time                                 ``|z_T|``
``x_e_norm, v_e_norm``  (run,) time                                 ``|x_e|``, ``|v_e|``
``disagreement``        (run,) time                                 ``|[x - 1 xbar; v - 1 vbar]|``
``status``              (run,)                                      ``"ok"`` or ``"diverged"``
``stop_time``           (run,)                                      time of the stop (NaN if ok)
``stop_agent``          (run,)                                      agent that left the bounds
``stop_reason``         (run,)                                      what it exceeded (``""``: ok)
======================  ==========================================  ============================

The ``run`` dimension is present for batches only. ``edge`` follows the graph's edge order;
``tree_edge`` lists the graph positions of the spanning-tree edges (coordinate
``tree_edge``), in the order of :class:`~edgeagree.edgespace.EdgeSpace`.

Fixed steps on a discontinuous right-hand side
----------------------------------------------
The quantized vector field jumps where a measured difference crosses a cell boundary. A fixed
step integrates the field *as sampled by the stages*: between switches the method keeps its
order, across a switch the local error is ``O(dt)``, and where the exact solution would slide
along a switching surface the numerical one chatters with amplitude ``O(dt)``. The trajectory
is therefore the one of a digital implementation that measures at the stage times, not the
Filippov solution. :func:`step_refinement_check` reruns at ``dt/2`` and reports how much the
quantities of interest moved; use it before trusting small differences.

Sampled-data mode (``sample_period = h``): each agent measures and quantizes at ``t = m h`` and
holds ``u_i`` constant until the next sample (zero-order hold); ``h`` must be a multiple of
``dt``.

Divergence: a run with a node state entry (of ``x_i`` or ``v_i``) above ``threshold`` in
magnitude or not finite is stopped at that step (``status = "diverged"``, ``stop_time``,
``stop_agent``, ``stop_reason`` saying which; attribute ``divergence_rule``). The bound is on the
node states, so a run can stop while its edge states still converge (node states near the
float range make ``x_j - x_i`` meaningless); for a scenario it defaults to
``simulation.max_state``. A single run's dataset ends at the last saved time before the stop;
in a batch, saved times after a run's stop hold NaN for that run only, and the time axis ends
when the last run stops.
"""

from __future__ import annotations

import json
import math
from collections.abc import Callable, Mapping
from dataclasses import dataclass
from typing import Any

import numpy as np
import xarray as xr
from numpy.typing import ArrayLike, NDArray

from . import kernel
from .edgespace import EdgeSpace, decompose
from .errors import ConfigError, SimulationError
from .graph import Digraph
from .integrators import ButcherTableau, get_method
from .kernel import STOP_REASONS
from .models import AgentModel
from .quantizers import Quantizer

__all__ = [
    "CSR_MIN_NODES",
    "RefinementReport",
    "SimulationResult",
    "load_result",
    "simulate",
    "simulate_batch",
    "simulate_system",
    "step_refinement_check",
]

Array = NDArray[np.float64]

#: Single runs on graphs with at least this many agents split each stage over the threads
#: (measured on 2 cores, random digraphs with 2 edges per agent, one chunk per thread at
#: least: the threaded step breaks even with the serial loop at 300-600 agents for the uniform
#: quantizer and is 1.6-1.8x faster from 2,000; for the logarithmic one it is faster from 100,
#: 2.3-2.7x from 600).
CSR_MIN_NODES = 500


# ============================================================================ result
@dataclass(frozen=True, eq=False)
class SimulationResult:
    """The outcome of a simulation: a labelled dataset (see the module docstring).

    Attributes
    ----------
    ds : xarray.Dataset
    """

    ds: xr.Dataset

    def __getitem__(self, key: str) -> xr.DataArray:
        return self.ds[key]

    @property
    def ok(self) -> bool:
        """True when every run finished without diverging."""
        return bool(np.all(np.asarray(self.ds["status"]) == "ok"))

    def final(self, name: str) -> NDArray[Any]:
        """Last valid value of variable ``name`` of each run (``(run, ...)`` or ``(...)``)."""
        da = self.ds[name]
        if "run" not in da.dims:
            return np.asarray(da.isel(time=-1))
        last = self.ds["last_index"].values
        return np.stack([da.isel(run=r, time=int(last[r])).values for r in range(last.size)])

    def to_netcdf(self, path: str) -> None:
        """Write the dataset to netCDF-4 (engine ``h5netcdf``)."""
        self.ds.to_netcdf(path, engine="h5netcdf")


def load_result(path: str) -> SimulationResult:
    """Read a result written by :meth:`SimulationResult.to_netcdf`."""
    with xr.open_dataset(path, engine="h5netcdf") as ds:
        return SimulationResult(ds.load())


# ============================================================================ validation
def _not_bool(name: str, value: Any, kind: str = "a number") -> None:
    """Refuse ``True``/``False`` (and boolean arrays) where a number is meant: Python would
    otherwise take ``dt=True`` as ``dt = 1.0`` without a word."""
    is_bool = isinstance(value, bool | np.bool_)
    if not is_bool and isinstance(value, list | tuple | np.ndarray):
        is_bool = any(isinstance(a, bool | np.bool_) for a in np.asarray(value, object).flat)
    if is_bool:
        raise ConfigError(
            f"expected {kind}, got {value!r} (a boolean); give the value itself", field=name
        )


def _positive(name: str, value: Any) -> float:
    _not_bool(name, value)
    try:
        x = float(value)
    except (TypeError, ValueError):
        x = math.nan
    if not (math.isfinite(x) and x > 0):
        raise ConfigError(f"expected a positive finite number, got {value!r}", field=name)
    return x


def _states(name: str, a: ArrayLike, N: int, dim: int) -> Array:
    arr = np.asarray(a, dtype=np.float64)
    if arr.ndim == 2:
        arr = arr[None]
    if arr.ndim != 3 or arr.shape[1:] != (N, dim):
        raise ConfigError(
            f"expected shape (N, dim) = ({N}, {dim}) or (B, {N}, {dim}), got {np.shape(a)}",
            field=name,
        )
    if not np.all(np.isfinite(arr)):
        bad = np.argwhere(~np.isfinite(arr))[0].tolist()
        raise ConfigError(
            f"entry {bad} is {arr[tuple(bad)]}; initial states must be finite", field=name
        )
    return arr


def _per_run(name: str, value: ArrayLike, B: int) -> Array:
    _not_bool(name, value)
    arr = np.asarray(value, dtype=np.float64)
    if arr.ndim == 0:
        arr = np.full(B, float(arr))
    if arr.shape != (B,):
        raise ConfigError(f"expected a scalar or shape ({B},), got {np.shape(value)}", field=name)
    if not np.all(np.isfinite(arr) & (arr > 0)):
        raise ConfigError(f"expected positive finite values, got {arr.tolist()}", field=name)
    return arr


def _steps(t_end: float, dt: float) -> int:
    if t_end < dt:
        raise ConfigError(
            f"expected t_end >= dt = {dt}, got {t_end}; lengthen the horizon or shorten the step",
            field="simulation.t_end",
        )
    return math.floor(t_end / dt + 1e-9)


def _sample_steps(sample_period: float | None, dt: float) -> int:
    if sample_period is None:
        return 0
    h = _positive("simulation.sample_period", sample_period)
    m = round(h / dt)
    if m < 1 or abs(h / dt - m) > 1e-9 * max(1.0, h / dt):
        raise ConfigError(
            f"expected a multiple of dt = {dt}, got {h}; choose dt so that sample_period/dt "
            "is an integer",
            field="simulation.sample_period",
        )
    return int(m)


# ============================================================================ engine
@dataclass(frozen=True)
class _Problem:
    graph: Digraph
    model: AgentModel
    quantizer: Quantizer
    tableau: ButcherTableau
    dt: float
    n_steps: int
    save_every: int
    sample_steps: int
    threshold: float


def _is_subdiagonal(tab: ButcherTableau) -> bool:
    return bool(np.all(np.tril(tab.a, -2) == 0))


def _integrate(
    p: _Problem,
    X: Array,
    V: Array,
    al: Array,
    be: Array,
    de: Array,
    progress: Callable[[float], None] | None,
) -> tuple[Array, Array, NDArray[np.int64], NDArray[np.int64], NDArray[np.int64], int]:
    """Run the kernel. ``X``, ``V`` are (B, N, dim). Returns saved (S, B, N, dim) and status."""
    B, N, dim = X.shape
    S = p.n_steps // p.save_every + 1 + (1 if p.n_steps % p.save_every else 0)
    status = np.zeros(B, dtype=np.int64)
    stop_step = np.full(B, -1, dtype=np.int64)
    stop_agent = np.full(B, -1, dtype=np.int64)
    g = p.graph
    if not p.model.compiled:
        return _integrate_numpy(p, X, V, al, be, de, S, status, stop_step, stop_agent)
    if B == 1 and p.sample_steps == 0 and _is_subdiagonal(p.tableau):
        return _integrate_csr(p, X, V, al, be, de, S, status, stop_step, stop_agent, progress)
    out_x = np.full((S, N, dim, B), np.nan)
    out_v = np.full((S, N, dim, B), np.nan)
    X0 = np.moveaxis(X, 0, -1).copy(order="C")  # the kernel overwrites it: never the caller's
    V0 = np.moveaxis(V, 0, -1).copy(order="C")
    block = max(1, min(64, -(-B // 2)))
    chunk = p.n_steps if progress is None else _chunk_steps(p)
    done, s0 = 0, 0
    while done < p.n_steps:
        n = min(chunk, p.n_steps - done)
        n_saved = n // p.save_every + (1 if n % p.save_every else 0) + (1 if done == 0 else 0)
        ox, ov = out_x[s0 : s0 + n_saved], out_v[s0 : s0 + n_saved]
        before = status.copy()
        kernel.integrate_batch(
            X0,
            V0,
            g.tails,
            g.heads,
            g.weights,
            al,
            be,
            de,
            p.quantizer.code,
            p.model.code,
            p.model.param_vector,
            p.tableau.a,
            p.tableau.b,
            p.dt,
            n,
            p.save_every,
            p.sample_steps,
            p.threshold,
            block,
            ox,
            ov,
            status,
            stop_step,
            stop_agent,
            1 if done else 0,
        )
        stop_step[(status != 0) & (before == 0)] += done  # the kernel counts from the chunk
        done += n
        s0 += n_saved
        if progress is not None:
            progress(done / p.n_steps)
    return (
        np.moveaxis(out_x, -1, 1),
        np.moveaxis(out_v, -1, 1),
        status,
        stop_step,
        stop_agent,
        S,
    )


def _chunk_steps(p: _Problem) -> int:
    unit = math.lcm(p.save_every, max(p.sample_steps, 1))
    target = max(1, p.n_steps // 50)
    return max(unit, (target // unit) * unit)


def _integrate_csr(
    p: _Problem,
    X: Array,
    V: Array,
    al: Array,
    be: Array,
    de: Array,
    S: int,
    status: NDArray[np.int64],
    stop_step: NDArray[np.int64],
    stop_agent: NDArray[np.int64],
    progress: Callable[[float], None] | None = None,
) -> tuple[Array, Array, NDArray[np.int64], NDArray[np.int64], NDArray[np.int64], int]:
    """One run: the CSR kernel (serial for small graphs, threads over nodes from
    ``CSR_MIN_NODES`` agents on)."""
    g = p.graph
    indptr, tails, heads, w = kernel.csr_by_head(g.tails, g.heads, g.weights, g.num_nodes)
    x, v = X[0].copy(), V[0].copy()
    N, dim = x.shape
    out_x, out_v = np.full((S, N, dim), np.nan), np.full((S, N, dim), np.nan)
    chunk = p.n_steps if progress is None else _chunk_steps(p)
    done, s_idx = 0, 1
    while done < p.n_steps:
        n = min(chunk, p.n_steps - done)
        st, step, agent, s_idx = kernel.integrate_csr(
            x,
            v,
            indptr,
            tails,
            heads,
            w,
            float(al[0]),
            float(be[0]),
            float(de[0]),
            p.quantizer.code,
            p.model.code,
            p.model.param_vector,
            p.tableau.a,
            p.tableau.b,
            p.dt,
            n,
            p.save_every,
            p.threshold,
            out_x,
            out_v,
            parallel=N >= CSR_MIN_NODES,
            s_idx=s_idx,
            save_initial=done == 0,
        )
        if st:
            status[0], stop_step[0], stop_agent[0] = st, step + done, agent
            break
        done += n
        if progress is not None:
            progress(done / p.n_steps)
    return out_x[:, None], out_v[:, None], status, stop_step, stop_agent, S


def _integrate_numpy(
    p: _Problem,
    X: Array,
    V: Array,
    al: Array,
    be: Array,
    de: Array,
    S: int,
    status: NDArray[np.int64],
    stop_step: NDArray[np.int64],
    stop_agent: NDArray[np.int64],
) -> tuple[Array, Array, NDArray[np.int64], NDArray[np.int64], NDArray[np.int64], int]:
    """User models: numpy ``f`` once per stage, compiled coupling (layout (N, dim, B))."""
    g, tab, dt = p.graph, p.tableau, p.dt
    x = np.moveaxis(X, 0, -1).copy(order="C")
    v = np.moveaxis(V, 0, -1).copy(order="C")
    B = x.shape[2]
    out_x, out_v = np.full((S, *X.shape), np.nan), np.full((S, *X.shape), np.nan)
    out_x[0], out_v[0] = X, V
    alive = np.ones(B, dtype=bool)

    def rhs(t: float, xs: Array, vs: Array) -> Array:
        if p.sample_steps:
            return f_of(t, xs, vs) + held
        kv = f_of(t, xs, vs)
        kernel.couple_block(xs, vs, kv, g.tails, g.heads, g.weights, al, be, de, p.quantizer.code)
        return kv

    def f_of(t: float, xs: Array, vs: Array) -> Array:
        out = p.model.f(np.moveaxis(xs, -1, 0), np.moveaxis(vs, -1, 0), t)
        return np.ascontiguousarray(np.moveaxis(out, 0, -1))

    held = np.zeros_like(v)
    s_idx = 1
    for step in range(p.n_steps):
        t = step * dt
        if p.sample_steps and step % p.sample_steps == 0:
            held = np.zeros_like(v)
            kernel.couple_block(
                x, v, held, g.tails, g.heads, g.weights, al, be, de, p.quantizer.code
            )
        kx: list[Array] = []
        kv: list[Array] = []
        for i in range(tab.stages):
            xs, vs = x.copy(), v.copy()
            for j in range(i):
                if tab.a[i, j] != 0.0:
                    xs += (dt * tab.a[i, j]) * kx[j]
                    vs += (dt * tab.a[i, j]) * kv[j]
            kx.append(vs)
            kv.append(rhs(t + tab.c[i] * dt, xs, vs))
        x = x + dt * sum((tab.b[i] * kx[i] for i in range(tab.stages)), np.zeros_like(x))
        v = v + dt * sum((tab.b[i] * kv[i] for i in range(tab.stages)), np.zeros_like(v))
        bad = ~(
            np.all(np.abs(x) <= p.threshold, axis=(0, 1))
            & np.all(np.abs(v) <= p.threshold, axis=(0, 1))
        )
        for b in np.flatnonzero(bad & alive):
            alive[b] = False
            rows = ~(
                np.all(np.abs(x[:, :, b]) <= p.threshold, axis=1)
                & np.all(np.abs(v[:, :, b]) <= p.threshold, axis=1)
            )
            n = int(np.flatnonzero(rows)[0])
            code = kernel.agent_stop_code(x[n, :, b].copy(), v[n, :, b].copy(), p.threshold)
            status[b], stop_step[b], stop_agent[b] = code, step + 1, n
        x[:, :, ~alive] = 0.0
        v[:, :, ~alive] = 0.0
        if (step + 1) % p.save_every == 0 or step + 1 == p.n_steps:
            out_x[s_idx][alive], out_v[s_idx][alive] = (
                np.moveaxis(x, -1, 0)[alive],
                np.moveaxis(v, -1, 0)[alive],
            )
            s_idx += 1
        if not alive.any():
            break
    return out_x, out_v, status, stop_step, stop_agent, S


# ============================================================================ dataset
def _save_steps(n_steps: int, save_every: int) -> NDArray[np.int64]:
    steps = np.arange(0, n_steps + 1, save_every, dtype=np.int64)
    if steps[-1] != n_steps:
        steps = np.append(steps, n_steps)
    return steps


def _quiet_norm(a: Array, axis: tuple[int, ...]) -> Array:
    with np.errstate(over="ignore"):
        return np.asarray(np.sqrt(np.sum(a * a, axis=axis)))


def _dataset(
    p: _Problem,
    es: EdgeSpace,
    xs: Array,
    vs: Array,
    status: NDArray[np.int64],
    stop_step: NDArray[np.int64],
    stop_agent: NDArray[np.int64],
    gains: tuple[Array, Array, Array, Array],
    batch: bool,
    attrs: Mapping[str, Any],
) -> xr.Dataset:
    g = p.graph
    steps = _save_steps(p.n_steps, p.save_every)
    last = np.array(
        [
            len(steps) - 1 if s == 0 else int(np.searchsorted(steps, st, "right")) - 1
            for s, st in zip(status, stop_step, strict=True)
        ]
    )
    keep = int(last.max()) + 1
    xs, vs, steps = xs[:keep], vs[:keep], steps[:keep]
    time = steps * p.dt
    x_e = xs[:, :, g.tails] - xs[:, :, g.heads]
    v_e = vs[:, :, g.tails] - vs[:, :, g.heads]
    tree = es.tree_edges
    z_T = np.stack([x_e[:, :, tree], v_e[:, :, tree]], axis=2)
    # norms of states near the float range overflow to inf: that is the answer, not a fault
    nrm = lambda a, ax: _quiet_norm(a, ax)  # noqa: E731 - a one-line helper
    dis = np.concatenate(
        [xs - xs.mean(axis=2, keepdims=True), vs - vs.mean(axis=2, keepdims=True)], axis=2
    )
    T, R = ("time", "run")
    data = {
        "x": ((T, R, "agent", "component"), xs, {"long_name": "position x_i", "units": "1"}),
        "v": ((T, R, "agent", "component"), vs, {"long_name": "velocity v_i", "units": "1/s"}),
        "x_e": ((T, R, "edge", "component"), x_e, {"long_name": "edge state x_tail - x_head"}),
        "v_e": ((T, R, "edge", "component"), v_e, {"long_name": "edge state v_tail - v_head"}),
        "z_T": (
            (T, R, "part", "tree_edge", "component"),
            z_T,
            {"long_name": "spanning-tree states [x_T; v_T]"},
        ),
        "z_norm": (
            (T, R),
            np.sqrt(nrm(x_e, (2, 3)) ** 2 + nrm(v_e, (2, 3)) ** 2),
            {"long_name": "|z| = |[x_e; v_e]|"},
        ),
        "z_T_norm": ((T, R), nrm(z_T, (2, 3, 4)), {"long_name": "|z_T|"}),
        "x_e_norm": ((T, R), nrm(x_e, (2, 3)), {"long_name": "|x_e|"}),
        "v_e_norm": ((T, R), nrm(v_e, (2, 3)), {"long_name": "|v_e|"}),
        "disagreement": ((T, R), nrm(dis, (2, 3)), {"long_name": "|[x - 1 xbar; v - 1 vbar]|"}),
    }
    alpha, beta, delta, sigma = gains
    stop_time = np.where(status != 0, stop_step * p.dt, np.nan)
    per_run: dict[str, tuple[Any, dict[str, str]]] = {
        "status": (np.where(status != 0, "diverged", "ok").astype(str), {}),
        "stop_reason": (_stop_reasons(status, p.threshold), {}),
        "stop_time": (stop_time, {"units": "s"}),
        "stop_agent": (np.array([str(g.nodes[a]) if a >= 0 else "" for a in stop_agent]), {}),
        "last_index": (last, {}),
        "alpha": (alpha, {}),
        "beta": (beta, {}),
        "delta": (delta, {}),
        "sigma": (sigma, {}),
    }
    # One constructor call (each later assignment would re-merge and re-align the whole
    # dataset: milliseconds per variable), run axis first; a single run drops it here.
    variables: dict[str, Any] = {}
    for k, (d, a, at) in data.items():
        a = np.moveaxis(a, 1, 0)
        variables[k] = ((R, *d[:1], *d[2:]), a, at) if batch else ((*d[:1], *d[2:]), a[0], at)
    for k, (a, at) in per_run.items():
        variables[k] = ((R,), a, at) if batch else ((), a[0], at)
    ds = xr.Dataset(
        variables,
        coords={
            "time": ("time", time, {"units": "s"}),
            "agent": ("agent", [str(n) for n in g.nodes]),
            "component": ("component", np.arange(xs.shape[3])),
            "edge": ("edge", np.arange(g.num_edges)),
            "edge_tail": ("edge", [str(g.nodes[j]) for j in g.tails]),
            "edge_head": ("edge", [str(g.nodes[i]) for i in g.heads]),
            "edge_weight": ("edge", np.asarray(g.weights)),
            "tree_edge": ("tree_edge", np.asarray(tree)),
            "part": ("part", ["x", "v"]),
        },
        attrs={**attrs, **_problem_attrs(p)},
    )
    return ds


def _stop_reasons(status: NDArray[np.int64], thr: float) -> NDArray[np.str_]:
    """Per run: ``""`` if it finished, else what stopped it (``kernel.STOP_REASONS``)."""
    text = {c: r.replace("threshold", f"threshold = {thr:g}") for c, r in STOP_REASONS.items()}
    return np.array([text.get(int(c), "") for c in status], dtype=str)


_DIVERGENCE_RULE = (
    "a run stops, status 'diverged', at the first step where an entry of a node state x_i or "
    "v_i exceeds threshold in magnitude or is not finite (see stop_reason); the edge states "
    "may still converge: raise simulation.max_state (or threshold) if the node states "
    "legitimately grow"
)


def _problem_attrs(p: _Problem) -> dict[str, Any]:
    q = p.quantizer
    return {
        "quantizer": q.kind,
        "quantizer_abs_bound": q.abs_bound,
        "quantizer_rel_bound": q.rel_bound,
        "model": p.model.name,
        "model_params": json.dumps(dict(p.model.params)),
        "method": p.tableau.name,
        "dt": p.dt,
        "t_end": p.n_steps * p.dt,
        "save_every": p.save_every,
        "sample_period": p.sample_steps * p.dt if p.sample_steps else 0.0,
        "threshold": p.threshold,
        "divergence_rule": _DIVERGENCE_RULE,
        "equation": "Eq. (dyn1) / (quantizedpro) of Zeng, Wang, Zheng",
    }


# ============================================================================ public API
def simulate_system(
    graph: Digraph,
    model: AgentModel,
    quantizer: Quantizer,
    x0: ArrayLike,
    v0: ArrayLike,
    *,
    t_end: float,
    dt: float,
    sigma: ArrayLike | None = 1.0,
    alpha: ArrayLike | None = None,
    beta: ArrayLike | None = None,
    delta: ArrayLike | None = None,
    method: str | ButcherTableau = "rk4",
    save_every: int = 1,
    sample_period: float | None = None,
    edge_space: EdgeSpace | None = None,
    threshold: float = 1e8,
    attrs: Mapping[str, Any] | None = None,
    progress: Callable[[float], None] | None = None,
) -> SimulationResult:
    """Integrate the quantized closed loop, Eq. (dyn1), for one run or a batch.

    Parameters
    ----------
    graph : Digraph
    model : AgentModel
        From :func:`edgeagree.models.resolve_model`.
    quantizer : Quantizer
        From :func:`edgeagree.quantizers.make_quantizer`; its kind is shared by the batch.
    x0, v0 : (N, dim) or (B, N, dim) array_like of float
        Initial states; a leading axis makes a batch of ``B`` runs.
    t_end, dt : float
        Horizon and fixed step; ``round(t_end / dt)`` steps are taken.
    sigma : float or (B,) array_like, optional
        ``alpha = sigma^2``, ``beta = sigma^3`` unless given.
    alpha, beta : float or (B,) array_like, optional
        Coupling gains of Eq. (quantizedpro).
    delta : float or (B,) array_like, optional
        Per-run quantizer steps (default: ``quantizer.delta``).
    method : {"euler", "heun", "rk4"} or ButcherTableau
    save_every : int
        Keep every ``save_every``-th step (and the last).
    sample_period : float, optional
        Zero-order-hold period ``h`` (a multiple of ``dt``); ``None`` measures at every stage.
    edge_space : EdgeSpace, optional
        Spanning tree for ``z_T`` (default: :func:`~edgeagree.edgespace.decompose`).
    threshold : float
        Divergence bound on every entry of ``x_i`` and ``v_i`` (see the module docstring).
    attrs : mapping, optional
        Extra dataset attributes (a scenario's JSON goes here).
    progress : callable, optional
        Called with the finished fraction after each chunk of steps.

    Returns
    -------
    SimulationResult

    Raises
    ------
    ConfigError
        Before any integration, for a non-positive ``dt``, ``t_end < dt``, initial states of
        the wrong shape or with NaN, bad gains or steps, booleans given as numbers, or an
        unknown method.

    Notes
    -----
    .. math::

        \\dot v_i = f(x_i, v_i, t) + \\alpha \\sum_j a_{ij} Q(x_j - x_i)
                  + \\beta \\sum_j a_{ij} Q(v_j - v_i).

    A fixed step on this discontinuous field: see the module docstring.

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
    dt = _positive("simulation.dt", dt)
    t_end = _positive("simulation.t_end", t_end)
    n_steps = _steps(t_end, dt)
    if (
        isinstance(save_every, bool)
        or not isinstance(save_every, int | np.integer)
        or (save_every < 1)
    ):
        raise ConfigError(
            f"expected an integer >= 1, got {save_every!r}", field="simulation.save_every"
        )
    N, dim = graph.num_nodes, model.dim
    X = _states("initial.x", x0, N, dim)
    V = _states("initial.v", v0, N, dim)
    if X.shape != V.shape:
        raise ConfigError(f"x0 has shape {X.shape} but v0 {V.shape}", field="initial.v")
    batch = np.ndim(x0) == 3
    B = X.shape[0]
    al, be, sg = _gains(sigma, alpha, beta, B)
    de = _per_run("quantizer.delta", quantizer.delta if delta is None else delta, B)
    p = _Problem(
        graph,
        model,
        quantizer,
        get_method(method),
        dt,
        n_steps,
        int(save_every),
        _sample_steps(sample_period, dt),
        _positive("threshold", threshold),
    )
    es = edge_space if edge_space is not None else decompose(graph)
    xs, vs, st, stop, agent, _ = _integrate(p, X, V, al, be, de, progress)
    ds = _dataset(p, es, xs, vs, st, stop, agent, (al, be, de, sg), batch, attrs or {})
    return SimulationResult(ds)


def _gains(
    sigma: ArrayLike | None, alpha: ArrayLike | None, beta: ArrayLike | None, B: int
) -> tuple[Array, Array, Array]:
    if sigma is None and (alpha is None or beta is None):
        raise ConfigError("give sigma, or both alpha and beta", field="protocol.sigma")
    sg = np.full(B, np.nan) if sigma is None else _per_run("protocol.sigma", sigma, B)
    al = sg**2 if alpha is None else _per_run("protocol.alpha", alpha, B)
    be = sg**3 if beta is None else _per_run("protocol.beta", beta, B)
    return np.ascontiguousarray(al), np.ascontiguousarray(be), sg


def _scenario_args(sc: Any, overrides: Mapping[str, Any]) -> Any:
    clean = {k: v for k, v in overrides.items() if v is not None}
    for k, v in clean.items():
        _not_bool(k, v, "an integer" if k in _INT_FIELDS else "a number")
    return sc.with_overrides(clean) if clean else sc


_INT_FIELDS = ("initial.seed", "simulation.save_every")


def _threshold(sc: Any, threshold: float | None) -> float:
    """The divergence bound: ``threshold`` if given, else the scenario's
    ``simulation.max_state`` (``1e8`` when the scenario has no such field)."""
    if threshold is None:
        return float(getattr(sc.simulation, "max_state", 1e8))
    return _positive("threshold", threshold)


def simulate(
    scenario: Any,
    *,
    delta: float | None = None,
    sigma: float | None = None,
    t_end: float | None = None,
    dt: float | None = None,
    seed: int | None = None,
    save_every: int | None = None,
    threshold: float | None = None,
    progress: Callable[[float], None] | None = None,
) -> SimulationResult:
    """Simulate one run of a scenario (overrides are validated through the scenario).

    Parameters
    ----------
    scenario : Scenario or str
        A :class:`~edgeagree.scenario.Scenario`, a path, or a built-in name such as
        ``"paper-uniform"``.
    delta, sigma, t_end, dt, seed, save_every : optional
        Override ``quantizer.delta``, ``protocol.sigma`` (and drop explicit ``alpha``/``beta``
        only if they were not given), ``simulation.t_end``, ``simulation.dt``,
        ``initial.seed``, ``simulation.save_every``. Booleans are refused.
    threshold : float, optional
        Divergence bound on every node state entry (default: the scenario's
        ``simulation.max_state``).
    progress : callable, optional
        See :func:`simulate_system`.

    Returns
    -------
    SimulationResult
        Its ``scenario`` attribute holds the scenario as JSON.
    """
    from .scenario import Scenario, load_scenario

    _not_bool("threshold", threshold)
    sc = scenario if isinstance(scenario, Scenario) else load_scenario(scenario)
    sc = _scenario_args(
        sc,
        {
            "quantizer.delta": delta,
            "protocol.sigma": sigma,
            "simulation.t_end": t_end,
            "simulation.dt": dt,
            "initial.seed": seed,
            "simulation.save_every": save_every,
        },
    )
    x0, v0 = sc.initial_state()
    return _run_scenario(sc, x0, v0, None, None, _threshold(sc, threshold), progress)


def _run_scenario(
    sc: Any,
    x0: ArrayLike,
    v0: ArrayLike,
    delta: ArrayLike | None,
    sigma: ArrayLike | None,
    threshold: float,
    progress: Callable[[float], None] | None,
) -> SimulationResult:
    pr, sim = sc.protocol, sc.simulation
    if sigma is None:
        sigma, alpha, beta = pr.sigma, pr.alpha_value, pr.beta_value
    else:
        alpha, beta = pr.alpha, pr.beta
    return simulate_system(
        sc.digraph(),
        sc.model(),
        sc.make_quantizer(),
        x0,
        v0,
        t_end=sim.t_end,
        dt=sim.dt,
        sigma=sigma,
        alpha=alpha,
        beta=beta,
        delta=delta,
        method=sim.method,
        save_every=sim.save_every,
        sample_period=sim.sample_period,
        edge_space=sc.edge_space(),
        threshold=threshold,
        attrs={"scenario": json.dumps(sc.to_dict()), "scenario_name": sc.name},
        progress=progress,
    )


def simulate_batch(
    scenario: Any,
    *,
    x0: ArrayLike | None = None,
    v0: ArrayLike | None = None,
    delta: ArrayLike | None = None,
    sigma: ArrayLike | None = None,
    seeds: ArrayLike | None = None,
    n_runs: int | None = None,
    threshold: float | None = None,
    progress: Callable[[float], None] | None = None,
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
    threshold : float, optional
        Divergence bound (default: the scenario's ``simulation.max_state``).
    progress : callable, optional
        See :func:`simulate_system`.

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
    from .scenario import Scenario, load_scenario

    _not_bool("threshold", threshold)
    sc = scenario if isinstance(scenario, Scenario) else load_scenario(scenario)
    X, V = _batch_states(sc, x0, v0, delta, sigma, seeds, n_runs)
    return _run_scenario(sc, X, V, delta, sigma, _threshold(sc, threshold), progress)


def _batch_states(sc: Any, *args: Any) -> tuple[Array, Array]:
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
    arr = np.asarray(a, dtype=np.float64)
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
    return vals


def _n_runs(n_runs: Any) -> int:
    if isinstance(n_runs, bool | np.bool_) or not isinstance(n_runs, int | np.integer):
        raise ConfigError(f"expected an integer >= 1, got {n_runs!r}", field="n_runs")
    if n_runs < 1:
        raise ConfigError(f"expected an integer >= 1, got {int(n_runs)}", field="n_runs")
    return int(n_runs)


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


def _scenario_states(sc: Any, seeds: list[int] | None, B: int) -> tuple[Array, Array]:
    if seeds is None:
        a, b = sc.initial_state()
        return np.repeat(a[None], B, 0), np.repeat(b[None], B, 0)
    pairs = [sc.with_overrides({"initial.seed": s}).initial_state() for s in seeds]
    return np.stack([p[0] for p in pairs]), np.stack([p[1] for p in pairs])


# ============================================================================ refinement
@dataclass(frozen=True)
class RefinementReport:
    """How much the quantities of interest moved when ``dt`` was halved.

    Attributes
    ----------
    dt : float
        The original step (the rerun used ``dt / 2``).
    z_norm, z_T_norm : tuple of float
        Final ``|z|`` and ``|z_T|`` at ``dt`` and at ``dt / 2``.
    x_e_change : float
        ``max |x_e(dt) - x_e(dt/2)|`` at the final time.
    rel_change : float
        ``max`` of the relative changes of ``|z|``, ``|z_T|`` and of ``x_e``.
    """

    dt: float
    z_norm: tuple[float, float]
    z_T_norm: tuple[float, float]
    x_e_change: float
    rel_change: float


def step_refinement_check(run: Callable[[float], SimulationResult], dt: float) -> RefinementReport:
    """Rerun at ``dt / 2`` and report how much the final ``|z|``, ``|z_T|``, ``x_e`` moved.

    Parameters
    ----------
    run : callable ``dt -> SimulationResult``
        A single-run simulation as a function of the step, e.g.
        ``lambda h: simulate(sc, dt=h)``.
    dt : float
        The step to check.

    Examples
    --------
    >>> from edgeagree.models import resolve_model
    >>> from edgeagree.quantizers import make_quantizer
    >>> g = Digraph.from_edges([(0, 1), (1, 2), (2, 0)])
    >>> m, q = resolve_model("double-integrator", {}, 1), make_quantizer("none", 1.0)
    >>> f = lambda h: simulate_system(g, m, q, [[1.0], [0.0], [-1.0]], np.zeros((3, 1)),
    ...                               t_end=2.0, dt=h)
    >>> step_refinement_check(f, 0.1).rel_change < 1e-3  # RK4 at dt = 0.1: about 1e-4
    True
    """
    a, b = run(dt), run(dt / 2)
    if "run" in a.ds.dims:
        raise SimulationError("step_refinement_check expects single runs, got a batch")
    za, zb = (float(r["z_norm"][-1]) for r in (a, b))
    ta, tb = (float(r["z_T_norm"][-1]) for r in (a, b))
    xa, xb = (np.asarray(r["x_e"][-1]) for r in (a, b))
    change = float(np.max(np.abs(xa - xb)))
    rel = max(
        abs(za - zb) / max(abs(zb), 1e-300),
        abs(ta - tb) / max(abs(tb), 1e-300),
        change / max(float(np.max(np.abs(xb))), 1e-300),
    )
    return RefinementReport(dt, (za, zb), (ta, tb), change, rel)
