"""Benchmark: sweep throughput on the paper's case, and the sweep machinery's overhead.

The paper's uniform case (Sec. 4.1: 5 Chua agents, ``t_end = 300``, ``dt = 0.01``, RK4) swept
over Table 1's ``delta_u = 0.01, 0.1, 1, 2, 3`` with ``--seeds`` random initial states each.

* **Baseline**: the same runs, cut into the same chunks, with the same initial states, passed
  straight to :func:`edgeagree.simulate.simulate_batch` in this process, one chunk after the
  other, with nothing stored.
* **sweep, synchronous**: :func:`edgeagree.sweep.run_sweep` with ``scheduler="synchronous"``
  (no Dask): planning, seeding, metrics, atomic chunk files and manifest, assembly, tables,
  ``results.nc``, ``summary.csv`` with the Theorem 1 bounds (plots off). Its time over the
  baseline's is the overhead of the machinery (target: under 10 %).
* **sweep, Dask local cluster with 1 and 2 worker processes**: wall time including the
  cluster's start, and throughput in runs per second.

Every configuration computes the same runs (checked: equal metric tables). Run::

    python benchmarks/bench_sweep.py                 # 5 deltas x 100 seeds = 500 runs
    python benchmarks/bench_sweep.py --seeds 8 --chunk-size 8
"""

from __future__ import annotations

import argparse
import tempfile
import time
from pathlib import Path

import numpy as np
import pandas as pd

from edgeagree.metrics import metrics_from_result
from edgeagree.scenario import load_scenario, scenario_from_dict
from edgeagree.simulate import simulate_batch
from edgeagree.sweep import draw_initial_states, plan_sweep, run_sweep

GRID = ["quantizer.delta=0.01,0.1,1,2,3"]


def baseline(plan: object) -> float:
    """Seconds to run every chunk of ``plan`` through ``simulate_batch`` directly."""
    prepared = []
    for task in plan.chunks:  # type: ignore[attr-defined]
        sc = scenario_from_dict(task.scenario)
        seqs = [np.random.SeedSequence(task.base_seed, spawn_key=k) for k in task.spawn_keys]
        x0, v0 = draw_initial_states(sc, seqs)
        prepared.append((sc, x0, v0, np.asarray(task.delta), np.asarray(task.sigma)))
    start = time.perf_counter()
    for sc, x0, v0, delta, sigma in prepared:
        simulate_batch(sc, x0=x0, v0=v0, delta=delta, sigma=sigma)
    return time.perf_counter() - start


def timed_sweep(
    sc: object, seeds: int, chunk: int, root: Path, name: str, **kw: object
) -> tuple[float, pd.DataFrame]:
    start = time.perf_counter()
    res = run_sweep(sc, GRID, seeds, root / name, chunk_size=chunk, plots=False, **kw)  # type: ignore[arg-type]
    return time.perf_counter() - start, res.runs


def main() -> None:
    ap = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    ap.add_argument("--seeds", type=int, default=100)
    ap.add_argument("--chunk-size", type=int, default=25)
    ap.add_argument("--t-end", type=float, default=300.0)
    args = ap.parse_args()
    sc = load_scenario("paper-uniform").with_overrides({"simulation.t_end": args.t_end})
    plan = plan_sweep(sc, GRID, args.seeds, chunk_size=args.chunk_size)
    n = plan.num_runs
    # warm-up outside every timing: numba compilation (cached on disk) and one-time imports
    # (xarray's netCDF writer imports dask.distributed when it is installed)
    import distributed  # noqa: F401

    simulate_batch(sc, x0=np.zeros((1, 5, 3)) + 0.1, v0=np.zeros((1, 5, 3)), delta=[1.0])
    metrics_from_result(simulate_batch(sc, n_runs=1, delta=[1.0]))
    t_base = baseline(plan)
    with tempfile.TemporaryDirectory() as tmp:
        root = Path(tmp)
        t_sync, ref = timed_sweep(sc, args.seeds, args.chunk_size, root, "sync",
                                  scheduler="synchronous")  # fmt: skip
        rows = [("baseline: simulate_batch directly", t_base), ("sweep, synchronous", t_sync)]
        for w in (1, 2):
            t, runs = timed_sweep(sc, args.seeds, args.chunk_size, root, f"dask{w}", workers=w)
            pd.testing.assert_frame_equal(runs, ref)
            rows.append((f"sweep, Dask LocalCluster, {w} worker process(es)", t))
    print(f"{n} runs ({len(plan.chunks)} chunks of <= {args.chunk_size}), t_end = {args.t_end:g}")
    print(f"{'configuration':<52}{'seconds':>9}{'runs/s':>9}{'vs baseline':>13}")
    for name, t in rows:
        print(f"{name:<52}{t:>9.2f}{n / t:>9.1f}{t / t_base:>12.3f}x")
    print(f"overhead of the sweep machinery (synchronous): {100 * (t_sync / t_base - 1):+.1f} %")


if __name__ == "__main__":
    main()
