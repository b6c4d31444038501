"""The logarithmic batch through the tables of ``edgeagree.kernels.logcells`` against ln/exp.

Run ``python benchmarks/bench_logcells.py [--steps 500] [--runs 1000]``. The paper's system
(as ``bench_simulate.py``'s batch case) through ``simulate_system``: the uniform quantizer, the
logarithmic one with the tables (the default) and without them (``logcells.batch_cells``
replaced by one returning ``NO_CELLS``, so the kernel takes its ``ln``/``exp`` path), best of
3 interleaved repeats; the two logarithmic datasets must be bit-identical (checked). Also the
time to build the tables of ``delta = 0.01`` in a fresh cache.
"""

from __future__ import annotations

import argparse
import time

import bench_simulate as BS  # the paper's parts and the timing helper (same directory)
import numpy as np

from edgeagree.kernels import logcells

_REAL = logcells.batch_cells


def _runner(kind, tables, B, steps):
    g, m, q, x0, v0 = BS.paper_parts(kind)
    rng = np.random.default_rng(0)
    X, V = rng.uniform(-3, 3, (B, *x0.shape)), rng.uniform(-3, 3, (B, *v0.shape))

    def run():
        logcells.batch_cells = _REAL if tables else (lambda de, nq=0: logcells.NO_CELLS)
        try:
            return BS.S.simulate_system(
                g, m, q, X, V, t_end=steps * 0.01, dt=0.01, sigma=BS.SIGMA, save_every=steps
            ).ds
        finally:
            logcells.batch_cells = _REAL

    return run


def main() -> None:
    ap = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    ap.add_argument("--steps", type=int, default=500)
    ap.add_argument("--runs", type=int, default=1000)
    args = ap.parse_args()
    logcells.cells_for.cache_clear()
    t0 = time.perf_counter()
    logcells.cells_for(0.01)
    build = time.perf_counter() - t0
    cases = {
        "uniform": _runner("uniform", False, args.runs, args.steps),
        "logarithmic, ln/exp": _runner("logarithmic", False, args.runs, args.steps),
        "logarithmic, tables": _runner("logarithmic", True, args.runs, args.steps),
    }
    ds = {k: f() for k, f in cases.items()}  # compiles; keeps the results
    best = dict.fromkeys(cases, np.inf)
    for _ in range(3):
        for k, f in cases.items():
            best[k] = min(best[k], BS.best_seconds(f, repeat=1))
    a, b = ds["logarithmic, ln/exp"], ds["logarithmic, tables"]
    same = all(a[n].values.tobytes() == b[n].values.tobytes() for n in a.data_vars)
    per = {k: v / (args.runs * args.steps) * 1e9 for k, v in best.items()}
    for k, v in per.items():
        print(f"{k:22s} {v:8.1f} ns/run-step")
    print(f"ln/exp / tables {per['logarithmic, ln/exp'] / per['logarithmic, tables']:.2f}x; "
          f"tables / uniform {per['logarithmic, tables'] / per['uniform']:.2f} (target <= 2); "
          f"bit-identical: {same}; tables of delta = 0.01 built in {build:.2f} s")  # fmt: skip


if __name__ == "__main__":
    main()
