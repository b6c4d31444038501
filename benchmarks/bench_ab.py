"""A/B of two source trees: the same ``simulate_system`` call timed in alternating processes.

Run ``python benchmarks/bench_ab.py BASE NEW [--kind uniform|logarithmic] [--mode single|batch]
[--steps N] [--runs B] [--alternations K] [--threads T]``, with ``BASE`` and ``NEW`` the
``src`` directories of two checkouts (``git worktree add /tmp/base <commit>``: ``/tmp/base/src``).

Each process imports edgeagree from one tree (``PYTHONPATH``), runs the paper's system once
to load or compile its kernels, then times the call best of 5 in CPU time (the process's, all
threads: steadier than wall time on a shared machine, where another process can take the
core) and prints a hash of the whole dataset, so that a change that should be bit-identical
is checked at the same time. The processes alternate (base, new, base, new, ...) and the
best of each side is reported, with the ratio.
"""

from __future__ import annotations

import argparse
import hashlib
import os
import subprocess
import sys
import time


def child(kind: str, mode: str, steps: int, runs: int) -> None:
    import numpy as np
    from common import SIGMA, paper_parts  # same directory

    from edgeagree.simulation import simulate_system

    g, m, q, x0, v0 = paper_parts(kind)
    if mode == "batch":
        rng = np.random.default_rng(0)
        x0, v0 = rng.uniform(-3, 3, (runs, *x0.shape)), rng.uniform(-3, 3, (runs, *v0.shape))
    n = runs if mode == "batch" else 1

    def call():
        return simulate_system(
            g, m, q, x0, v0, t_end=steps * 0.01, dt=0.01, sigma=SIGMA, save_every=steps
        ).ds

    ds = call()
    best = float("inf")
    for _ in range(5):
        t = time.process_time()
        ds = call()
        best = min(best, time.process_time() - t)
    h = hashlib.sha256()
    for k in sorted(ds.data_vars):
        h.update(np.ascontiguousarray(ds[k].values).tobytes())
    print(best / steps / n, h.hexdigest()[:16])


def main() -> None:
    ap = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    ap.add_argument("base")
    ap.add_argument("new")
    ap.add_argument("--kind", choices=("uniform", "logarithmic"), default="uniform")
    ap.add_argument("--mode", choices=("single", "batch"), default="batch")
    ap.add_argument("--steps", type=int, default=3000)
    ap.add_argument("--runs", type=int, default=1000, help="runs of a batch")
    ap.add_argument("--alternations", type=int, default=4)
    ap.add_argument("--threads", type=int, default=1, help="NUMBA_NUM_THREADS")
    ap.add_argument("--child", action="store_true", help=argparse.SUPPRESS)
    a = ap.parse_args()
    if a.child:
        child(a.kind, a.mode, a.steps, a.runs)
        return
    best = {"base": float("inf"), "new": float("inf")}
    hashes = {}
    for _ in range(a.alternations):
        for side, src in (("base", a.base), ("new", a.new)):
            env = {**os.environ, "PYTHONPATH": src, "NUMBA_NUM_THREADS": str(a.threads)}
            cmd = [sys.executable, __file__, a.base, a.new, "--child", "--kind", a.kind,
                   "--mode", a.mode, "--steps", str(a.steps), "--runs", str(a.runs)]  # fmt: skip
            out = subprocess.run(cmd, env=env, capture_output=True, text=True, check=True)
            s, h = out.stdout.split()
            best[side] = min(best[side], float(s))
            hashes[side] = h
    unit = "run-step" if a.mode == "batch" else "step"
    for side in best:
        print(f"{side}: {best[side] * 1e9:.1f} ns CPU per {unit}, dataset hash {hashes[side]}")
    same = "the same bits" if hashes["base"] == hashes["new"] else "DIFFERENT results"
    print(f"base / new: {best['base'] / best['new']:.2f}x; {same}")


if __name__ == "__main__":
    main()
