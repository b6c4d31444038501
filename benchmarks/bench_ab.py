"""A/B of two source trees: the same ``simulate_system`` call timed in alternating processes.

Run ``python benchmarks/bench_ab.py BASE NEW [--kind uniform|logarithmic]
[--mode single|batch|large|ring] [--steps N] [--runs B] [--alternations K] [--threads T]``, with
``BASE`` and ``NEW`` the ``src`` directories of two checkouts (``git worktree add /tmp/base
<commit>``: ``/tmp/base/src``).

Each process imports edgeagree from one tree (``PYTHONPATH``), runs the paper's system once
to load or compile its kernels, then times the call best of 5 in CPU time (the process's, all
threads: steadier than wall time on a shared machine, where another process can take the
core) and prints a hash of the whole dataset, so that a change that should be bit-identical
is checked at the same time. The processes alternate (base, new, base, new, ...) and the
best of each side is reported, with the ratio.

``--mode large`` times one RK4 ``kernels.csr_step`` on ``bench_simulate.py``'s random graph
(10^6 agents, 2x10^6 edges) instead, and ``--mode ring`` on ``bench_reorder.py``'s ring
lattice (k = 1) after its RCM renumbering, best of ``--steps`` steps from the same state, and
hash the state after one step; the logarithmic map through its tables where the tree has
``kernels.single_cells`` (as ``integrate_csr`` takes them for a run this large).
"""

from __future__ import annotations

import argparse
import hashlib
import os
import subprocess
import sys
import time


def child_csr(kind: str, mode: str, steps: int) -> None:
    import bench_reorder as BR  # same directory
    import bench_simulate as BS
    import numba
    import numpy as np

    from edgeagree import kernels as kernel
    from edgeagree.integrators import METHODS
    from edgeagree.models import resolve_model
    from edgeagree.quantizers import make_quantizer
    from edgeagree.reorder import permute_graph, rcm_order

    N, d = 10**6, 3
    if mode == "large":
        g = BS._big_graph(N, 2 * N)
    else:
        g = BR.ring_lattice(N, 1)
        g = permute_graph(g, rcm_order(g)[0])
    m, tab = resolve_model("chua", {}, d), METHODS["rk4"]
    q = make_quantizer(kind, 0.1 if kind == "uniform" else 0.01)
    rng = np.random.default_rng(1)
    Y0 = kernel.pack_state(rng.uniform(-3, 3, (N, d)), rng.uniform(-3, 3, (N, d)))
    indptr, tails, heads, w = kernel.csr_by_head(g.tails, g.heads, g.weights, N)
    B1, B2, ACC = (kernel.aligned_zeros(Y0.size) for _ in range(3))
    Y = kernel.aligned_zeros(Y0.size).reshape(Y0.shape)
    chunks, nt = kernel.csr_chunks(indptr), numba.get_num_threads()
    tables = getattr(kernel, "single_cells", None)
    extra = (tables(q.delta, 1e12, q.code),) if tables else ()

    def step():
        kernel.csr_step(Y, kernel.dim_tag(d), B1, B2, ACC, indptr, tails, heads, w, BS.AL,
                        BS.BE, q.delta, q.code, m.code, m.param_vector, tab.a, tab.b, 0.01,
                        1e12, chunks, nt, *extra)  # fmt: skip

    best = float("inf")
    for r in range(steps + 1):  # the first call compiles or loads the kernel
        Y[:] = Y0
        t = time.process_time()
        step()
        best = min(best, time.process_time() - t) if r else best
    print(best, hashlib.sha256(Y.tobytes()).hexdigest()[:16])


def child(kind: str, mode: str, steps: int, runs: int) -> None:
    if mode in ("large", "ring"):
        child_csr(kind, mode, steps)
        return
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
    ap.add_argument("--mode", choices=("single", "batch", "large", "ring"), default="batch")
    ap.add_argument("--steps", type=int, default=None, help="3000 (single, batch), 5 (large, ring)")
    ap.add_argument("--runs", type=int, default=1000, help="runs of a batch")
    ap.add_argument("--alternations", type=int, default=4)
    ap.add_argument("--threads", type=int, default=1, help="NUMBA_NUM_THREADS")
    ap.add_argument("--child", action="store_true", help=argparse.SUPPRESS)
    a = ap.parse_args()
    if a.steps is None:
        a.steps = 5 if a.mode in ("large", "ring") else 3000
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
    scale, what = (1e3, "ms") if a.mode in ("large", "ring") else (1e9, "ns")
    for side in best:
        print(f"{side}: {best[side] * scale:.1f} {what} CPU per {unit}, hash {hashes[side]}")
    same = "the same bits" if hashes["base"] == hashes["new"] else "DIFFERENT results"
    print(f"base / new: {best['base'] / best['new']:.2f}x; {same}")


if __name__ == "__main__":
    main()
