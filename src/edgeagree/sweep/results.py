"""The results of a sweep: the run table, the per-point summary, the bounds and the dataset.

``runs`` has one row per run (sorted by run identity) with its grid values, seed and metrics;
``summary`` one row per (scenario, point) with the statistics of
[describe][edgeagree.metrics.describe] (mean, sample std, quantiles) of each metric over the
runs that did not diverge, the fraction diverged and the Theorem 1 radii; the dataset holds
the metrics over ``scenario x axes x seed_index``.
"""

from __future__ import annotations

import math
from dataclasses import dataclass
from pathlib import Path
from typing import Any

import numpy as np
import pandas as pd

from .._cf import add_cf_attrs
from .._files import dump_json
from .._html import html_table
from ..errors import EdgeAgreeError, UnknownChoiceError
from ..metrics import METRICS, QUANTILES, describe
from ..scenario import Scenario
from .plan import SweepPlan, option_error
from .store import SweepStore

__all__ = [
    "SweepResult",
    "assemble_runs",
    "check_metric",
    "summarize",
    "theorem_bounds",
    "to_dataset",
]

#: The statistics of each metric in the summary, as ``<metric>_<stat>`` columns.
_STATS = ("mean", "std", *QUANTILES)


@dataclass(frozen=True, eq=False)
class SweepResult:
    """The outcome of [run_sweep][edgeagree.sweep.run_sweep].

    Attributes
    ----------
    out : Path
        The output folder.
    plan : SweepPlan
    runs : pandas.DataFrame
        One row per run, sorted by run identity (scenario, point, seed index): the plan's
        columns (``seed`` included), ``status``, ``diverged`` and every metric of
        [METRICS][edgeagree.metrics.METRICS].
    summary : pandas.DataFrame
        One row per (scenario, point): ``n_runs``, ``n_diverged``, ``fraction_diverged``,
        ``<metric>_{mean,std,q05,q25,median,q75,q95}`` over the runs that did not diverge
        ([describe][edgeagree.metrics.describe]: ``std`` with ``ddof = 1``), and the Theorem 1
        bounds ``bound_zT``, ``bound_z`` (printed) and ``*_corrected``.
    dataset : xarray.Dataset
        The metrics over ``(scenario, <axes>, seed_index)``.
    chunks_total, chunks_computed, chunks_reused : int
    seconds : float
        Wall time of the computing phase.
    runs_computed : int
        Runs computed in this call (not reused from the folder).
    files : tuple of Path
        Everything written at the end (tables and dataset).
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
        cols = ["scenario", *[a.dim for a in self.plan.axes], "seed_index", "seed", "run_id"]
        return self.runs.loc[self.runs["diverged"], cols].reset_index(drop=True)

    def plot(self, metric: str, axis: str, ax: Any = None, scenario: str | None = None) -> Any:
        """Draw ``metric`` against the grid axis ``axis`` (median, bands, Theorem 1's bound).

        See [plot_sweep_result][edgeagree.plots.results.plot_sweep_result]; returns the
        ``matplotlib.figure.Figure``.
        """
        from ..plots.results import plot_sweep_result  # matplotlib only when asked for

        return plot_sweep_result(self, check_metric(metric), axis, ax=ax, scenario=scenario)

    def _repr_html_(self) -> str:
        axes = ", ".join(f"{a.field} ({len(a.values)})" for a in self.plan.axes)
        rows = [
            ("folder", self.out),
            ("runs", len(self.runs)),
            ("grid axes (values)", axes),
            ("points", len(self.summary)),
            ("diverged", int(self.runs["diverged"].sum())),
            ("chunks computed / reused", f"{self.chunks_computed} / {self.chunks_reused}"),
            ("seconds", self.seconds),
        ]
        return html_table("SweepResult", rows)

    @property
    def runs_per_second(self) -> float:
        """Runs computed in this call per second of the computing phase."""
        if self.seconds <= 0 or self.runs_computed == 0:
            return float("nan")
        return self.runs_computed / self.seconds


def check_metric(metric: str) -> str:
    """``metric`` if it is a metric of [METRICS][edgeagree.metrics.METRICS].

    Raises
    ------
    UnknownChoiceError
        Naming the valid metrics.
    """
    if metric not in METRICS:
        raise UnknownChoiceError(
            f"unknown metric {metric!r}; valid names are {sorted(METRICS)}", field="metric"
        )
    return metric


def assemble_runs(plan: SweepPlan, store: SweepStore) -> pd.DataFrame:
    """Join the stored chunk tables with the plan, in the plan's (canonical) order."""
    tables = [store.read_chunk(c.key) for c in plan.chunks]
    metrics = pd.concat(tables, ignore_index=True) if tables else pd.DataFrame()
    runs = plan.runs.drop(columns=["point"]).merge(
        metrics, on="run_id", how="left", validate="one_to_one", sort=False
    )
    missing = int(runs["status"].isna().sum())
    if missing:
        raise option_error(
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


def _stats(values: np.ndarray[Any, Any], name: str) -> dict[str, float]:
    """``<name>_<stat>`` columns of [describe][edgeagree.metrics.describe] (NaN for none)."""
    d = describe(values)
    return {f"{name}_{s}": float("nan") if d[s] is None else float(d[s]) for s in _STATS}  # type: ignore[arg-type]


def theorem_bounds(sc: Scenario) -> dict[str, float]:
    """Theorem 1 (1)'s radius for the point's uniform quantizer, printed and corrected.

    Returns
    -------
    dict
        ``bound_zT``: Eq. (uccond), on ``|z_T|``, as printed (not a valid bound: [the errata](https://edgeagree.readthedocs.io/errata/),
        E3); ``bound_z``: times ``||R^T||`` (Eq. (xext) gives ``|z| <= ||R^T|| |z_T|``); the
        same with ``_corrected`` from [edgeagree.theory][edgeagree.theory] (the valid bound).
        ``nan`` where the theorem gives no radius (logarithmic quantizer, hypotheses failing,
        no Lipschitz constant or only a sampled estimate of it).
    """
    out = dict.fromkeys(("bound_zT", "bound_z", "bound_zT_corrected", "bound_z_corrected"),
                        float("nan"))  # fmt: skip
    try:
        from ..theory import analyze_scenario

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
    """The per-run metrics as a CF-1.10 ``xarray.Dataset`` over ``(scenario, <axes>, seed_index)``.

    Names and types are those of the run table (``runs.parquet``): the dimension
    ``seed_index`` is the seed index ``s``, the variable ``seed`` the integer each run gave to
    [initial_states][edgeagree.scenario.initial_states], ``diverged`` a bool (netCDF stores it
    as an ``int8`` that xarray reads back as bool). Every variable has ``long_name`` and
    ``units``.
    """
    dims = ["scenario", *[a.dim for a in plan.axes], "seed_index"]
    cols = [*METRICS, "diverged", "status", "run_id", "seed"]
    ds = runs.set_index(dims)[cols].to_xarray()
    ds["diverged"] = ds["diverged"].astype(bool)
    ds["diverged"].attrs["long_name"] = "the run diverged (its metrics are NaN)"
    ds["seed"].attrs.update(long_name="seed of the run's initial state (initial_states)")
    ds["seed_index"].attrs["long_name"] = "seed index s of the run at its grid point"
    ds["scenario"].attrs["long_name"] = "scenario"
    ds["status"].attrs["long_name"] = "run status"
    ds["run_id"].attrs["long_name"] = "run identity (SHA-256 of point, seed index, streams)"
    for m, desc in METRICS.items():
        ds[m].attrs.update(long_name=desc, units="1")
    for a in plan.axes:
        ds[a.dim].attrs.update(long_name=f"grid axis {a.field}", field=a.field)
    ds.attrs["sweep"] = dump_json(plan.identity(), indent=None, sort_keys=True)
    ds.attrs["comment"] = "z = [x_e; v_e], z_T of Eq. (STsubsys)"
    title = f"edgeagree sweep: {len(runs)} runs over {', '.join(dims)}"
    return add_cf_attrs(ds, title, "edgeagree sweep (run_sweep)")
