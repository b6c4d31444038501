"""Tutorial 4: a quantization-step sweep (Table 1 of the paper), on a laptop, then on Dask.

Sweeps ``quantizer.delta`` over the values of Table 1 with a few random initial states per
step, first in this process (``scheduler="synchronous"``, no Dask: the laptop case), then on a
Dask cluster: a ``LocalCluster`` started here stands in for a real one, and the sweep is sent
to its scheduler address exactly as it would be to ``tcp://host:8786``. Both give the same
runs, bit for bit. Prints the summary beside the paper's Table 1 and the theorem's bound.

Run: ``python examples/04_sweep.py [--out DIR]`` (writes two sweep folders into DIR).
"""

from __future__ import annotations

import itertools
import time

from _common import out_dir, result

from edgeagree.paper import PAPER_TABLE1
from edgeagree.scenario import load_scenario
from edgeagree.sweep import run_sweep

GRID = ["quantizer.delta=0.01,0.1,1,2,3"]  # the steps of Table 1
SEEDS = 4  # random initial states per step (the paper's Table 1 needs ~100)


def laptop(sc, out):
    t0 = time.perf_counter()
    res = run_sweep(sc, GRID, SEEDS, out / "laptop", scheduler="synchronous", chunk_size=4)
    print(f"laptop: {len(res.runs)} runs in {time.perf_counter() - t0:.1f} s ({res.executor})")
    cols = ["quantizer_delta", "ss_z_tail_mean_mean", "ss_z_tail_mean_std", "bound_zT_corrected"]
    table = res.summary[cols].copy()
    table["paper"] = [PAPER_TABLE1[d] for d in table["quantizer_delta"]]
    print(table.to_string(index=False))
    print("files:", ", ".join(sorted(p.name for p in res.files)))
    means = table["ss_z_tail_mean_mean"].tolist()
    result("means", [round(m, 4) for m in means])
    result("increasing", all(a < b for a, b in itertools.pairwise(means)))
    result("diverged", int(res.summary["n_diverged"].sum()))
    # |z_T| <= |z| here, and the tail mean of |z| already sits far below the bound on |z_T|
    below = bool((table["ss_z_tail_mean_mean"] < table["bound_zT_corrected"]).all())
    result("below_bound", below)
    return res


def on_dask(sc, out):
    try:
        from dask.distributed import LocalCluster
    except ImportError:  # dask[distributed] is a dependency; say so if it is missing
        print("dask.distributed is not installed: pip install 'dask[distributed]'")
        return None
    # A real cluster: `dask scheduler` on one machine, `dask worker tcp://HOST:8786` on others,
    # then scheduler="tcp://HOST:8786". Here both run on this machine.
    with LocalCluster(n_workers=2, threads_per_worker=1, dashboard_address=None) as cluster:
        address = cluster.scheduler_address
        print(f"\nDask scheduler at {address}, {len(cluster.workers)} workers")
        t0 = time.perf_counter()
        res = run_sweep(sc, GRID, SEEDS, out / "dask", scheduler=address, chunk_size=4)
        print(f"dask: {len(res.runs)} runs in {time.perf_counter() - t0:.1f} s ({res.executor})")
    return res


def main():
    out = out_dir(__doc__.splitlines()[0])
    sc = load_scenario("paper-uniform").with_overrides({"simulation.t_end": 40.0})
    local = laptop(sc, out)
    remote = on_dask(sc, out)
    if remote is not None:
        cols = ["run_id", "ss_z_tail_mean", "final_zT"]
        same = local.runs[cols].equals(remote.runs[cols])
        print("same runs on the laptop and on Dask:", same)
        result("dask_equals_laptop", same)


if __name__ == "__main__":
    main()
