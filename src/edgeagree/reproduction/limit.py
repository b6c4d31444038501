"""Table 1 in the continuous-time limit: the event-driven Filippov engine on the same runs.

The fixed-step Table 1 is a property of the step: under the mid-rise quantizer the velocity
differences slide on their switching surfaces, a fixed step chatters there, and the chattering
keeps the positions agreeing (issue 13; [edgeagree.simulation.events][]). This step reruns
Table 1's Monte-Carlo (the same seeds per ``delta_u``, the same horizon and error definition)
with ``simulation.method = "events"``, which computes the Filippov solution Theorem 1 is
about, and reports per ``delta_u``: the error, its distance to the printed row, whether the
positions freeze (``|x_e|`` changes by less than [FREEZE_TOL][edgeagree.reproduction.limit.
FREEZE_TOL] over the second half of the horizon), the sliding fraction and the events. Runs are
independent, so they go to a pool of processes (one per core), in chunks; the result does not
depend on the number of processes.
"""

from __future__ import annotations

import math
from collections.abc import Callable, Sequence
from concurrent.futures import ProcessPoolExecutor
from multiprocessing import get_context
from typing import Any

import numpy as np

from ..metrics import STEADY_STATE_DEFINITIONS, describe, steady_state_error
from ..paper import PAPER_TABLE1
from ..scenario import load_scenario, scenario_from_dict
from .config import QUANTITIES, ReproduceConfig

__all__ = ["FREEZE_TOL", "table1_limit"]

#: ``|x_e|`` moving by less than this (absolute) over the second half of the horizon: frozen
#: (the event location tolerance and the slow common drift move it by up to ~1e-8 in 1000 s).
FREEZE_TOL = 1e-7


def _runs(scenario: dict[str, Any], seeds: Sequence[int]) -> dict[str, Any]:
    """The per-run numbers of one chunk (run in a worker process)."""
    from ..simulation import simulate_batch

    sc = scenario_from_dict(scenario, source="reproduce")
    ds = simulate_batch(sc, seeds=list(seeds)).ds
    t = np.asarray(ds["time"])
    half = int(np.searchsorted(t, t[-1] / 2))
    xe = np.asarray(ds["x_e_norm"])
    out: dict[str, Any] = {
        f"{q}:{d}": steady_state_error(t, np.asarray(ds[var]), definition=d)
        for q, (var, _) in QUANTITIES.items()
        for d in STEADY_STATE_DEFINITIONS
    }
    out["z"] = np.asarray(ds["z_norm"])
    out["time"] = t
    out["drift"] = np.nanmax(np.abs(xe[:, half:] - xe[:, -1:]), axis=1)
    out["x_e_final"] = xe[:, -1]
    out["sliding_fraction"] = np.asarray(ds["sliding_fraction"])
    out["events"] = np.asarray(ds["event_count"]).sum(axis=1)
    out["status"] = np.asarray(ds["status"])
    return out


def _chunks(seeds: Sequence[int], n: int) -> list[list[int]]:
    size = max(1, math.ceil(len(seeds) / n))
    return [list(seeds[i : i + size]) for i in range(0, len(seeds), size)]


def _gather(parts: list[dict[str, Any]]) -> dict[str, Any]:
    keys = [k for k in parts[0] if k != "time"]
    out = {k: np.concatenate([p[k] for p in parts]) for k in keys}
    out["time"] = parts[0]["time"]
    return out


def _row(cfg: ReproduceConfig, delta: float, r: dict[str, Any]) -> dict[str, Any]:
    key = f"{cfg.error_quantity}:{cfg.error_definition}"
    t, z = r["time"], r["z"]
    at = {
        f"{c:g}": float(np.nanmean(z[:, int(np.searchsorted(t, c - 1e-9))]))
        for c in cfg.checkpoints
        if c <= t[-1] + 1e-9
    }
    frozen = r["drift"] <= FREEZE_TOL
    err = describe(r[key])
    paper = PAPER_TABLE1.get(delta)
    return {
        "delta_u": delta,
        "paper_error": paper,
        "error": err,
        "all_definitions": {
            f"{q}:{d}": describe(r[f"{q}:{d}"])
            for q in QUANTITIES
            for d in STEADY_STATE_DEFINITIONS
        },
        "log_distance_to_paper": None
        if not (paper and err["mean"])
        else abs(math.log(err["mean"] / paper)),
        "z_mean_at": at,
        "frozen_fraction": float(np.mean(frozen)),
        "x_e_final": describe(r["x_e_final"]),
        "x_e_drift_max": float(np.nanmax(r["drift"])),
        "sliding_fraction": describe(r["sliding_fraction"]),
        "events": describe(r["events"]),
        "stopped": int(np.sum(r["status"] != "ok")),
    }


def table1_limit(
    cfg: ReproduceConfig,
    fixed_step: dict[str, Any],
    tick: Callable[[float], None] | None = None,
    workers: int | None = None,
) -> dict[str, Any]:
    """Table 1 from the event engine, beside the fixed-step one.

    Parameters
    ----------
    cfg : ReproduceConfig
    fixed_step : dict
        The reproduction's fixed-step ``table1`` section (for the comparison).
    tick : callable, optional
        Progress, the finished fraction.
    workers : int, optional
        Processes (default: ``cfg.workers``); 1 runs in this process. More use a pool of
        spawned processes, which re-imports the caller's main module: a script that asks for
        more than one must guard its work with ``if __name__ == "__main__":``.

    Returns
    -------
    dict
        ``rows`` (one per ``delta_u``: ``error``, ``log_distance_to_paper``,
        ``frozen_fraction``, ``x_e_final``, ``sliding_fraction``, ``events``, ``stopped``),
        ``distance_to_paper`` (the mean over ``delta_u`` of ``|ln(error / paper)|``) and the
        fixed-step one at the same step (``distance_to_paper_fixed_step``), ``closer`` (which
        is closer to the printed row), ``runs``, ``t_end`` (no timings: the summary is
        deterministic).
    """
    seeds = [cfg.seed + r for r in range(cfg.runs)]
    n = workers or cfg.workers
    rows = []
    base = load_scenario("paper-uniform")
    pool = ProcessPoolExecutor(max_workers=n, mp_context=get_context("spawn")) if n > 1 else None
    run_map = pool.map if pool is not None else map
    try:
        for k, delta in enumerate(cfg.deltas):
            sc = base.with_overrides(
                {
                    "simulation.method": "events",
                    "simulation.t_end": cfg.table1_t_end,
                    "simulation.dt": cfg.dt,
                    "simulation.save_every": cfg.save_every,
                    "initial.low": cfg.low,
                    "initial.high": cfg.high,
                    "quantizer.delta": delta,
                }
            ).to_dict()
            parts = list(run_map(_runs, [sc] * n, _chunks(seeds, n)))
            rows.append(_row(cfg, delta, _gather(parts)))
            if tick is not None:
                tick((k + 1) / len(cfg.deltas))
    finally:
        if pool is not None:
            pool.shutdown()
    logs = [r["log_distance_to_paper"] for r in rows if r["log_distance_to_paper"] is not None]
    dist = float(np.mean(logs)) if logs else None
    fixed = fixed_step.get("distance_to_paper", {}).get("dt")
    return {
        "rows": rows,
        "distance_to_paper": dist,
        "distance_to_paper_fixed_step": fixed,
        "closer": None
        if dist is None or fixed is None
        else ("events" if dist < fixed else "fixed step"),
        "runs": cfg.runs,
        "t_end": cfg.table1_t_end,
        "freeze_tol": FREEZE_TOL,
    }
