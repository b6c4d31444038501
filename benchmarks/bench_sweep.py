"""Benchmark: sweep throughput on the paper's case, and the sweep machinery's overhead.

The paper's uniform case (Sec. 4.1: 5 Chua agents, ``t_end = 300``, ``dt = 0.01``, RK4) swept
over Table 1's ``delta_u = 0.01, 0.1, 1, 2, 3`` with ``--seeds`` random initial states each.

* **Baseline**: the same runs, cut into the same chunks, with the same initial states, passed
  straight to `edgeagree.simulation.simulate_batch` in this process, one chunk after the
  other, with nothing stored.
* **sweep, synchronous**: :func:`edgeagree.sweep.run_sweep` with ``scheduler="synchronous"``
  (no Dask): planning, seeding, metrics, atomic chunk files and manifest, assembly, tables,
  ``results.nc``, ``summary.csv`` with the Theorem 1 bounds (plots off). Its time over the
  baseline's is the overhead of the machinery (target: under 10 %).
* **sweep, Dask local cluster with 1 and 2 worker processes**: wall time including the
  cluster's start, and the compute phase alone (chunks submitted to the last one stored),
  in seconds and runs per second. The numba kernel is itself parallel over the runs of a
  chunk; each local worker gets ``cores // workers`` numba threads.

Each configuration is run ``--repeat`` times, interleaved, and the best time is kept (the
machine may be shared).

Every configuration computes the same runs (checked: equal metric tables). Run::

    python benchmarks/bench_sweep.py                 # 5 deltas x 100 seeds = 500 runs
    python benchmarks/bench_sweep.py --seeds 8 --chunk-size 8
"""

from __future__ import annotations

import argparse
import tempfile
import time
from pathlib import Path
from typing import Any

import numpy as np
import pandas as pd

from edgeagree.metrics import metrics_from_result
from edgeagree.scenario import initial_states, load_scenario, scenario_from_dict
from edgeagree.simulation import simulate_batch
from edgeagree.sweep import default_workers, plan_sweep, run_sweep

GRID = ["quantizer.delta=0.01,0.1,1,2,3"]


def baseline(plan: Any) -> float:
    """Seconds to run every chunk of ``plan`` through ``simulate_batch`` directly."""
    prepared = []
    for task in plan.chunks:
        sc = scenario_from_dict(task.scenario)
        x0, v0 = initial_states(sc, task.seeds)
        prepared.append((sc, x0, v0, np.asarray(task.delta), np.asarray(task.sigma)))
    start = time.perf_counter()
    for sc, x0, v0, delta, sigma in prepared:
        simulate_batch(sc, x0=x0, v0=v0, delta=delta, sigma=sigma)
    return time.perf_counter() - start


def timed_sweep(sc: Any, seeds: int, chunk: int, out: Path, **kw: Any) -> tuple[float, Any]:
    """Wall seconds of one :func:`run_sweep` (cluster start included) and its result."""
    start = time.perf_counter()
    res = run_sweep(sc, GRID, seeds, out, chunk_size=chunk, **kw)
    return time.perf_counter() - start, res


CONFIGS: dict[str, dict[str, Any]] = {
    "sweep, synchronous (no Dask)": {"scheduler": "synchronous"},
    "sweep, Dask LocalCluster, 1 worker process": {"workers": 1},
    "sweep, Dask LocalCluster, 2 worker processes": {"workers": 2},
}


def main() -> None:
    ap = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    ap.add_argument("--seeds", type=int, default=100)
    ap.add_argument("--chunk-size", type=int, default=25)
    ap.add_argument("--t-end", type=float, default=300.0)
    ap.add_argument("--repeat", type=int, default=2, help="interleaved repeats; best kept")
    args = ap.parse_args()
    sc = load_scenario("paper-uniform").with_overrides({"simulation.t_end": args.t_end})
    plan = plan_sweep(sc, GRID, args.seeds, chunk_size=args.chunk_size)
    n = plan.num_runs
    # warm-up outside every timing: numba compilation (cached on disk) and one-time imports
    # (xarray's netCDF writer imports dask.distributed when it is installed)
    import distributed  # noqa: F401

    metrics_from_result(simulate_batch(sc, n_runs=1, delta=[1.0]))
    wall: dict[str, float] = {}
    compute: dict[str, float] = {}
    ref = None
    with tempfile.TemporaryDirectory() as tmp:
        for r in range(args.repeat):
            wall["baseline: simulate_batch directly"] = min(
                wall.get("baseline: simulate_batch directly", np.inf), baseline(plan)
            )
            for name, kw in CONFIGS.items():
                t, res = timed_sweep(
                    sc, args.seeds, args.chunk_size, Path(tmp) / f"{r}{name}", **kw
                )
                if ref is None:
                    ref = res.runs
                pd.testing.assert_frame_equal(res.runs, ref)  # the same runs everywhere
                wall[name] = min(wall.get(name, np.inf), t)
                compute[name] = min(compute.get(name, np.inf), res.seconds)
    t_base = wall["baseline: simulate_batch directly"]
    print(f"{n} runs ({len(plan.chunks)} chunks of <= {args.chunk_size}), t_end = {args.t_end:g}, "
          f"{default_workers()} cores, best of {args.repeat}")  # fmt: skip
    print(
        f"{'configuration':<48}{'wall s':>8}{'runs/s':>8}{'x base':>8}"
        f"{'compute s':>11}{'runs/s':>8}"
    )
    for name, t in wall.items():
        c = compute.get(name, t)
        print(f"{name:<48}{t:>8.2f}{n / t:>8.1f}{t / t_base:>8.3f}{c:>11.2f}{n / c:>8.1f}")
    t_sync = wall["sweep, synchronous (no Dask)"]
    print(
        "overhead of the sweep machinery (synchronous vs baseline): "
        f"{100 * (t_sync / t_base - 1):+.1f} %"
    )


if __name__ == "__main__":
    main()
