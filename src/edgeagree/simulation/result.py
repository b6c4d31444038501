"""The result of a simulation: a labelled ``xarray.Dataset``, the same for every engine.

See [edgeagree.simulation][] for its variables. The per-run variables (``alpha``, ``beta``,
``sigma``, ``delta``, the quantizer's bounds) describe every run of a batch; the attributes
describe what the runs share (graph, model, quantizer kind, engine, horizon).
"""

from __future__ import annotations

import json
from collections.abc import Callable, Hashable, Mapping
from dataclasses import dataclass
from functools import cache
from os import PathLike
from typing import TYPE_CHECKING, Any

import numpy as np
import xarray as xr
from numpy.typing import NDArray

from .._cf import add_cf_attrs
from .._files import write_with
from .._html import html_table
from .._xarray import defer_dask_array
from ..edgespace import EdgeSpace
from ..kernels import STOP_REASONS
from .engine import Engine, RawRun
from .problem import Gains, Problem

if TYPE_CHECKING:
    from xarray.indexes import Index

__all__ = ["SimulationResult", "build_dataset", "load_result"]

Array = NDArray[np.float64]

defer_dask_array()  # a dataset of numpy arrays, written or read, does not import dask.array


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

    def plot(self, kind: str = "all", ax: Any = None, run: int = 0) -> Any:
        """Draw the result: states and edge states as in Figs. 2-3, or the norms.

        Parameters
        ----------
        kind : str
            ``"all"`` (four panels), ``"states"``, ``"edges"``, ``"x"``, ``"v"``, ``"x_e"``,
            ``"v_e"`` or ``"norms"`` (see [plot_result][edgeagree.plots.results.plot_result]).
        ax : matplotlib Axes or sequence of Axes, optional
            One per panel of ``kind``; a new figure when omitted.
        run : int
            The run of a batch.

        Returns
        -------
        matplotlib.figure.Figure
        """
        from ..plots.results import plot_result  # matplotlib only when a figure is asked for

        return plot_result(self, kind, ax=ax, run=run)

    def _repr_html_(self) -> str:
        ds = self.ds
        runs = int(ds.sizes.get("run", 1))
        status = np.atleast_1d(np.asarray(ds["status"]))
        rows = [
            ("runs", runs),
            ("agents x components", f"{ds.sizes['agent']} x {ds.sizes['component']}"),
            ("edges (tree)", f"{ds.sizes['edge']} ({ds.sizes['tree_edge']})"),
            ("model, quantizer", f"{ds.attrs.get('model')}, {ds.attrs.get('quantizer')}"),
            ("engine", f"{ds.attrs.get('engine')} ({ds.attrs.get('method')})"),
            ("saved times", f"{ds.sizes['time']}, t = 0 ... {float(ds['time'][-1]):g} s"),
            ("status", ", ".join(f"{s}: {int((status == s).sum())}" for s in np.unique(status))),
            ("final |z| (run 0)", float(np.atleast_1d(self.final("z_norm"))[0])),
            ("final |z_T| (run 0)", float(np.atleast_1d(self.final("z_T_norm"))[0])),
        ]
        return html_table("SimulationResult", rows)

    def to_netcdf(self, path: str | PathLike[str]) -> None:
        """Write the dataset to netCDF-4 (engine ``h5netcdf``), atomically: an interrupted
        write leaves the previous file (or none), never a partial one."""
        write_with(path, lambda tmp: _write_h5netcdf(self.ds, tmp))


def _write_h5netcdf(ds: xr.Dataset, path: str | PathLike[str]) -> None:
    """``ds.to_netcdf(path, engine="h5netcdf")``, the same bytes, without importing Dask's
    cluster for a dataset of numpy arrays.

    `xarray.Dataset.to_netcdf` asks Dask which scheduler is active, and that question imports
    ``distributed`` (about 0.9 s of the cold start of ``edgeagree simulate``); a dataset held in
    memory needs no scheduler, so it is stored through the h5netcdf store directly (the steps
    `to_netcdf` takes for it, with xarray's HDF5 lock). A Dask-backed dataset goes through
    `to_netcdf`. The files are byte-identical (tested).
    """
    if any(v.chunks is not None for v in ds.variables.values()):
        ds.to_netcdf(path, engine="h5netcdf")
        return
    from xarray.backends import H5NetCDFStore
    from xarray.backends.locks import HDF5_LOCK

    store = H5NetCDFStore.open(path, mode="w", lock=HDF5_LOCK)
    try:
        ds.dump_to_store(store)
    finally:
        store.close()


def load_result(path: str | PathLike[str]) -> SimulationResult:
    """Read a result written by
    [`SimulationResult.to_netcdf()`][edgeagree.simulation.result.SimulationResult.to_netcdf]."""
    with xr.open_dataset(path, engine="h5netcdf") as ds:
        return SimulationResult(ds.load())


def _quiet_norm(a: Array, axis: tuple[int, ...]) -> Array:
    """``sqrt(sum(a^2))`` over ``axis`` of the ``(time, run, ...)`` array ``a``, on a run-major
    contiguous copy, so that a run's norm has the same bits in a batch of any size as alone
    (numpy's pairwise sum over a strided block groups the terms by the block's layout; over
    the trailing contiguous axes it sums each run's block as it sums a single run's). One
    call for the batch: a loop over the runs cost 30 ms for 1,000 runs."""
    with np.errstate(over="ignore"):
        b = np.ascontiguousarray(np.swapaxes(a, 0, 1))
        return np.ascontiguousarray(np.sqrt(np.sum(np.square(b), axis=axis)).T)


def build_dataset(
    p: Problem,
    engine: Engine,
    es: EdgeSpace,
    raw: RawRun,
    gains: Gains,
    batch: bool,
    attrs: Mapping[str, Any],
) -> xr.Dataset:
    """The result dataset of ``raw`` (see the package docstring for its variables).

    ``batch`` keeps the ``run`` dimension; a single run drops it. The saved times are the
    problem's, whatever the engine; the time axis ends at the last saved index of any run.
    """
    g = p.graph
    last, status, stop_agent = raw.last_index, raw.status, raw.stop_agent
    keep = int(last.max()) + 1
    xs, vs = raw.x[:keep], raw.v[:keep]
    time = p.save_times()[:keep]
    x_e = xs[:, :, g.tails] - xs[:, :, g.heads]
    v_e = vs[:, :, g.tails] - vs[:, :, g.heads]
    tree = es.tree_edges
    z_T = np.stack([x_e[:, :, tree], v_e[:, :, tree]], axis=2)
    # norms of states near the float range overflow to inf: that is the answer, not a fault
    nrm = lambda a, ax: _quiet_norm(a, ax)  # noqa: E731 - a one-line helper
    dis = np.concatenate(
        [xs - xs.mean(axis=2, keepdims=True), vs - vs.mean(axis=2, keepdims=True)], axis=2
    )
    nx, nv = nrm(x_e, (2, 3)), nrm(v_e, (2, 3))
    T, R = ("time", "run")
    data = {
        "x": ((T, R, "agent", "component"), xs, {"long_name": "position x_i", "units": "1"}),
        "v": ((T, R, "agent", "component"), vs, {"long_name": "velocity v_i", "units": "1/s"}),
        "x_e": (
            (T, R, "edge", "component"),
            x_e,
            {"long_name": "edge state x_tail - x_head", "units": "1"},
        ),
        "v_e": (
            (T, R, "edge", "component"),
            v_e,
            {"long_name": "edge state v_tail - v_head", "units": "1/s"},
        ),
        "z_T": (
            (T, R, "part", "tree_edge", "component"),
            z_T,
            {"long_name": "spanning-tree states [x_T; v_T]", "units": "1"},
        ),
        "z_norm": (
            (T, R),
            np.sqrt(nx**2 + nv**2),
            {"long_name": "|z| = |[x_e; v_e]|"},
        ),
        "z_T_norm": ((T, R), nrm(z_T, (2, 3, 4)), {"long_name": "|z_T|"}),
        "x_e_norm": ((T, R), nx, {"long_name": "|x_e|"}),
        "v_e_norm": ((T, R), nv, {"long_name": "|v_e|"}),
        "disagreement": ((T, R), nrm(dis, (2, 3)), {"long_name": "|[x - 1 xbar; v - 1 vbar]|"}),
    }
    per_run: dict[str, tuple[Any, Mapping[str, Any]]] = {
        "status": (_status_names(status, engine), {"long_name": "run status"}),
        "stop_reason": (
            _stop_reasons(status, p.max_state, engine)
            if raw.stop_messages is None
            else np.array(raw.stop_messages, dtype=str),
            {"long_name": "stop reason"},
        ),
        "stop_time": (raw.stop_time, {"long_name": "time the run stopped", "units": "s"}),
        "stop_agent": (
            _per_value(stop_agent, lambda a: str(g.nodes[a]) if a >= 0 else ""),
            {"long_name": "agent that stopped the run"},
        ),
        "last_index": (last, {"long_name": "index of the last saved time", "units": "1"}),
        "alpha": (gains.alpha, {"long_name": "position coupling gain alpha", "units": "s-2"}),
        "beta": (gains.beta, {"long_name": "velocity coupling gain beta", "units": "s-1"}),
        "delta": (gains.delta, {"long_name": "quantizer step delta", "units": "1"}),
        "sigma": (
            gains.sigma,
            {"long_name": "sigma (alpha = sigma^2, beta = sigma^3)", "units": "s-1"},
        ),
        "quantizer_abs_bound": (
            gains.of_quantizers("abs_bound"),
            {"long_name": "sup |q(a) - a| of the run's quantizer"},
        ),
        "quantizer_rel_bound": (
            gains.of_quantizers("rel_bound"),
            {"long_name": "sup |q(a) - a| / |a| of the run's quantizer"},
        ),
    }
    # One constructor call (each later assignment would re-merge and re-align the whole
    # dataset: milliseconds per variable), run axis first; a single run drops it here.
    variables: dict[str, Any] = {}
    for k, (d, a, at) in data.items():
        a = np.moveaxis(a, 1, 0)
        variables[k] = ((R, *d[:1], *d[2:]), a, at) if batch else ((*d[:1], *d[2:]), a[0], at)
    for k, (vals, meta) in per_run.items():
        variables[k] = ((R,), vals, meta) if batch else ((), vals[0], meta)
    for k, (dims, vals, meta) in raw.extra.items():
        if "time" in dims:  # the time axis ends with the last run's last saved time
            vals = np.take(np.asarray(vals), np.arange(keep), axis=1 + dims.index("time"))
        variables[k] = ((R, *dims), vals, meta) if batch else (dims, vals[0], meta)
    variables.update(raw.tables)
    coords = {
        "time": ("time", time, {"long_name": "time", "units": "s"}),
        "agent": ("agent", _labels(g.nodes), {"long_name": "agent (node label)"}),
        "component": ("component", np.arange(xs.shape[3]), {"long_name": "state component"}),
        "edge": ("edge", np.arange(g.num_edges), {"long_name": "edge position in the graph"}),
        "edge_tail": ("edge", _labels(g.nodes[j] for j in g.tails), {"long_name": "tail j"}),
        "edge_head": ("edge", _labels(g.nodes[i] for i in g.heads), {"long_name": "head i"}),
        "edge_weight": ("edge", np.asarray(g.weights), {"long_name": "edge weight w_k"}),
        "tree_edge": ("tree_edge", np.asarray(tree), {"long_name": "spanning-tree edge"}),
        "part": ("part", np.array(["x", "v"]), {"long_name": "part of z_T (x_T or v_T)"}),
    }
    ds = _dataset(variables, coords, {**attrs, **_problem_attrs(p, engine)})
    title = (
        f"edgeagree simulation: {p.model.name} agents on a {g.num_nodes}-node, "
        f"{g.num_edges}-edge digraph, {p.kind} quantizer"
    )
    return add_cf_attrs(ds, title, f"edgeagree simulation, engine {engine.name} ({p.method})")


def _labels(nodes: Any) -> NDArray[Any]:
    """Node labels as the array xarray makes of their list (float for none, as it did)."""
    return np.asarray([str(n) for n in nodes])


Spec = tuple[Any, Any, Mapping[str, Any]]


def _dataset(
    variables: Mapping[str, Spec], coords: Mapping[str, Spec], attrs: dict[str, Any]
) -> xr.Dataset:
    """``xr.Dataset(variables, coords=coords, attrs=attrs)``, built without its merge.

    The constructor merges and aligns its arguments (1.2 ms of a 2 ms single run of the paper's
    system) and wraps each array through a check that imports ``dask.array`` (1-2 s of the
    cold start of ``edgeagree simulate``). These variables are numpy arrays on consistent
    dimensions, so the dataset is assembled directly, as the constructor would: each variable
    as it is, a default index for each dimension coordinate, a variable named after a
    dimension made a coordinate, then ``Dataset._construct_direct`` (0.5 ms). That is private
    xarray API: where its signature is not the one known here, or a value is not a plain
    numpy array, the public constructor builds it. Both give identical datasets (tested).
    """
    parts = _direct_parts(variables, coords) if _direct_available() else None
    if parts is None:
        return xr.Dataset(dict(variables), coords=dict(coords), attrs=attrs)
    out, names, indexes = parts
    return xr.Dataset._construct_direct(out, names, None, attrs, indexes)


def _direct_parts(
    variables: Mapping[str, Spec], coords: Mapping[str, Spec]
) -> tuple[dict[Hashable, xr.Variable], set[Hashable], dict[Hashable, Index]] | None:
    """The variables, coordinate names and indexes of ``_dataset``, or None where it must
    use the public constructor (a value not plain numpy, a data variable that would be an
    index)."""
    if not all(_plain(values) for _, values, _ in (*variables.values(), *coords.values())):
        return None
    out: dict[Hashable, xr.Variable] = {k: _variable(*spec) for k, spec in variables.items()}
    cvars = {k: _variable(*spec) for k, spec in coords.items()}
    dims = {d for var in (*out.values(), *cvars.values()) for d in var.dims}
    names = {k for k in out if k in dims}
    if any(out[k].dims == (k,) for k in names):
        return None
    indexes: dict[Hashable, Index] = {}
    for k, var in cvars.items():
        if var.dims == (k,):
            indexes[k] = _default_index(k, var.data)
            var = indexes[k].create_variables({k: var})[k]
        out[k] = var
        names.add(k)
    return out, names, indexes


def _default_index(name: str, values: NDArray[Any]) -> Index:
    """``PandasIndex.from_variables`` of a 1-D numpy coordinate, shared between datasets
    where the coordinate is small (as xarray shares an index between shallow copies).

    ``from_variables`` would ask whether the array is Dask's (importing dask); building the
    pandas index is most of the cost of a small dataset (a string index is an Arrow array):
    the indexes of the last coordinates are kept by name, dtype and bytes, a key that cannot
    go stale (up to 64, then forgotten at once).
    """
    import pandas as pd
    from xarray.indexes import PandasIndex

    key = (name, values.dtype.str, values.tobytes()) if values.size <= 4096 else None
    index = _INDEXES.get(key) if key is not None else None
    if index is None:
        index = PandasIndex(pd.Index(values, name=name), name, coord_dtype=values.dtype)
        if key is not None:
            if len(_INDEXES) >= 64:
                _INDEXES.clear()  # atomic: runs on threads may share the cache
            _INDEXES[key] = index
    return index


_INDEXES: dict[tuple[str, str, bytes], Index] = {}


def _plain(values: Any) -> bool:
    """A numpy array or scalar that xarray keeps as it is (not object, datetime, timedelta)."""
    return isinstance(values, np.ndarray | np.generic) and values.dtype.kind not in "OMm"


def _variable(dims: Any, values: Any, attrs: Mapping[str, Any]) -> xr.Variable:
    return xr.Variable(
        (dims,) if isinstance(dims, str) else dims, np.asarray(values), attrs, fastpath=True
    )


@cache
def _direct_available() -> bool:
    """True when ``Dataset._construct_direct`` and ``Variable(fastpath=)`` are as used here."""
    import inspect

    direct = getattr(xr.Dataset, "_construct_direct", None)
    if direct is None:
        return False
    known = ["variables", "coord_names", "dims", "attrs", "indexes"]
    params = list(inspect.signature(direct).parameters)[: len(known)]
    return params == known and "fastpath" in inspect.signature(xr.Variable).parameters


def _status_names(status: NDArray[np.int64], engine: Engine) -> NDArray[np.str_]:
    """Per run: ``"ok"``, ``"diverged"`` (a ``STOP_REASONS`` code) or the engine's name."""
    names = {0: "ok", **dict.fromkeys(STOP_REASONS, "diverged"), **engine.status_names}
    return _per_value(status, lambda c: names.get(c, "stopped"))


def _stop_reasons(status: NDArray[np.int64], thr: float, engine: Engine) -> NDArray[np.str_]:
    """Per run: ``""`` if it finished, else what stopped it (``kernels.STOP_REASONS``)."""
    text = {c: r.replace("max_state", f"max_state = {thr:g}") for c, r in STOP_REASONS.items()}
    text.update(engine.status_names)
    return _per_value(status, lambda c: text.get(c, ""))


def _per_value(codes: NDArray[np.int64], name: Callable[[int], str]) -> NDArray[np.str_]:
    """``name(c)`` of each entry of the integer array ``codes``, a string array; called once
    per distinct value in a batch (a loop over 1,000 runs cost about 0.2 ms per variable)."""
    if codes.size <= 16:
        return np.array([name(int(c)) for c in codes], dtype=str)
    values, where = np.unique(codes, return_inverse=True)
    return np.array([name(int(c)) for c in values], dtype=str)[where.reshape(codes.shape)]


_DIVERGENCE_RULE = (
    "a run stops, status 'diverged', at the first step where an entry of a node state x_i or "
    "v_i exceeds max_state in magnitude or is not finite (see stop_reason); the edge states "
    "may still converge: raise simulation.max_state (max_state=) if the node states "
    "legitimately grow"
)


def _problem_attrs(p: Problem, engine: Engine) -> dict[str, Any]:
    return {
        "quantizer": p.kind,
        "model": p.model.name,
        "model_params": json.dumps(dict(p.model.params)),
        "engine": engine.name,
        "method": p.method,
        "dt": p.dt,
        "t_end": p.t_end,
        "save_every": p.save_every,
        "sample_period": p.sample_period,
        **engine.attrs(p),
        "max_state": p.max_state,
        "divergence_rule": _DIVERGENCE_RULE,
        "equation": "Eq. (dyn1) / (quantizedpro) of Zeng, Wang, Zheng",
    }
