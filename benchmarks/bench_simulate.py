"""Speed of the simulation kernels, as ratios against baselines timed in the same process.

Run ``python benchmarks/bench_simulate.py [--quick]``. Prints a table; writes nothing unless
``--save`` is given (then ``benchmarks/results/bench_simulate.json``, git-ignored).

Baselines (all in this file):

* ``numpy_loop`` - a straightforward numpy RK4 loop for one run (fancy-indexed edge gather,
  ``np.add.at`` scatter), timed on fewer steps and scaled per step;
* ``numpy_batch`` - the same vectorised over a leading batch axis;
* ``solve_ivp`` - ``scipy.integrate.solve_ivp`` (RK45) with default tolerances and with
  ``rtol=1e-6``, over the same horizon;
* ``scipy_sparse`` (large case) - the same RK4 step with ``scipy.sparse`` CSR matrices: the
  edge differences ``E^T x``, ``E^T v`` and the weighted sum onto the heads ``E_odot^w``
  (sign folded in) as sparse products, the quantizer and Chua's ``f`` in numpy; checked
  against the kernel's step from the same state before it is timed.

The baselines quantize with :func:`plain_numpy_quantizer` (numpy's own ``log``/``exp``) and
step with ``common.rk4_step``, the RK4 step the JAX peer uses too.

The ``peers`` case, last, runs ``bench_peers.py``'s comparison with JAX ``lax.scan``, ``vmap``
and diffrax in this process and prints each of issue 15's ratios with its target; without the
``bench`` extra it prints that it was skipped and how to install it.

Every figure is the best of several repeats, the baselines' too (best of 3 for the single-run
loop, of 5 for the batch loop: a single repeat let a busy moment of the shared machine move
the ratios by up to 1.6x).

Compile time is measured separately: ``compile`` is the first call in this process (from the
on-disk cache when it is warm), ``cold`` a fresh process with an empty cache directory that
compiles every kernel a paper-case single run and batch need.
"""

from __future__ import annotations

import argparse
import json
import os
import subprocess
import sys
import tempfile
import time
from pathlib import Path

import numba
import numpy as np
import scipy.sparse as sp
from common import AL, BE, SIGMA, best_seconds, paper_parts, rk4_step  # same directory
from scipy.integrate import solve_ivp

import edgeagree.simulation as S
from edgeagree import kernels as kernel
from edgeagree.graph import Digraph
from edgeagree.integrators import METHODS
from edgeagree.kernels import llvm
from edgeagree.models import resolve_model
from edgeagree.quantizers import make_quantizer


# ----------------------------------------------------------------------------- baselines
def plain_numpy_quantizer(q):
    """The quantizer ``q`` as a straightforward numpy user would write it (numpy's own SIMD
    ``log``/``exp`` for the logarithmic map, not the package's bit-exact written-out ones, which
    are slower in numpy): the baselines should be fast, fair numpy code."""
    d = q.delta
    if q.kind == "uniform":
        return lambda a: d * (np.floor(a / d) + 0.5)
    if q.kind == "logarithmic":

        def qlog(a):
            with np.errstate(divide="ignore"):
                c = np.exp(d * (np.floor(np.log(np.abs(a)) / d) + 0.5))
            return np.where(a == 0.0, 0.0, np.copysign(c, a))

        return qlog
    return q


def _numpy_rhs(g, model, q, x, v):
    """Batched or single: x, v of shape (..., N, dim)."""
    dx = x[..., g.tails, :] - x[..., g.heads, :]
    dv = v[..., g.tails, :] - v[..., g.heads, :]
    contrib = g.weights[:, None] * (AL * q(dx) + BE * q(dv))
    u = np.zeros_like(v)
    np.add.at(u, (..., g.heads, slice(None)), contrib)
    return v, model.f(x, v, 0.0) + u


def numpy_rk4(g, model, q, x, v, dt, n):
    def rhs(x, v):
        return _numpy_rhs(g, model, q, x, v)

    for _ in range(n):
        x, v = rk4_step(rhs, x, v, dt)
    return x, v


def sparse_rk4_step(g, model, q):
    """One RK4 step of the closed loop with ``scipy.sparse`` CSR products: ``step(x, v, dt)``.

    ``D = E^T`` ``(L, N)`` gives the edge differences ``x_tail - x_head`` (``+1`` at the tail,
    ``-1`` at the head: exact, so the differences are the kernel's bits); ``H`` ``(N, L)``
    holds ``w_k`` at ``(head_k, k)``, the weighted in-edge sum ``-E_odot^w``. The matrices are
    built once, outside the timing, as a scipy user would.
    """
    L, N = g.num_edges, g.num_nodes
    k = np.arange(L)
    D = sp.csr_matrix(
        (np.r_[np.ones(L), -np.ones(L)], (np.r_[k, k], np.r_[g.tails, g.heads])), shape=(L, N)
    )
    H = sp.csr_matrix((g.weights, (g.heads, k)), shape=(N, L))
    Q = plain_numpy_quantizer(q)

    def rhs(x, v):
        return v, model.f(x, v, 0.0) + H @ (AL * Q(D @ x) + BE * Q(D @ v))

    def step(x, v, dt):
        return rk4_step(rhs, x, v, dt)

    return step


# ----------------------------------------------------------------------------- cases
def compile_time():
    t = time.perf_counter()
    g, m, q, x0, v0 = paper_parts("uniform")
    S.simulate_system(g, m, q, x0, v0, t_end=0.02, dt=0.01, sigma=SIGMA)
    return time.perf_counter() - t


_COLD = """
import time, numpy as np
t = time.perf_counter()
import edgeagree.simulation as S
from edgeagree.scenario import load_scenario
sc = load_scenario("paper-uniform")
g, m, q, (x0, v0) = sc.digraph(), sc.model(), sc.make_quantizer(), sc.initial_state()
S.simulate_system(g, m, q, x0, v0, t_end=0.02, dt=0.01)
t1 = time.perf_counter()
S.simulate_system(g, m, q, np.stack([x0, x0]), np.stack([v0, v0]), t_end=0.02, dt=0.01)
print(t1 - t, time.perf_counter() - t1)
"""


def cold_compile():
    """Seconds to compile the single-run and the batch kernels in an empty cache."""
    with tempfile.TemporaryDirectory() as cache:
        env = {**os.environ, "NUMBA_CACHE_DIR": cache}
        out = subprocess.run([sys.executable, "-c", _COLD], env=env, capture_output=True,
                             text=True, check=True).stdout.split()  # fmt: skip
    return {"single_s": float(out[0]), "batch_s": float(out[1])}


def bench_single(steps, base_steps):
    g, m, q, x0, v0 = paper_parts("uniform")
    dt = 0.01
    comp = best_seconds(
        lambda: S.simulate_system(
            g, m, q, x0, v0, t_end=steps * dt, dt=dt, sigma=SIGMA, save_every=steps
        )
    )
    qp = plain_numpy_quantizer(q)
    base = best_seconds(lambda: numpy_rk4(g, m, qp, x0, v0, dt, base_steps), repeat=3)
    per_c, per_b = comp / steps, base / base_steps
    return {"compiled_s_per_step": per_c, "numpy_s_per_step": per_b, "ratio": per_b / per_c}


def bench_batch(kind, B, steps, base_steps):
    g, m, q, x0, v0 = paper_parts(kind)
    rng = np.random.default_rng(0)
    X = rng.uniform(-3, 3, (B, *x0.shape))
    V = rng.uniform(-3, 3, (B, *v0.shape))
    dt = 0.01
    comp = best_seconds(
        lambda: S.simulate_system(
            g, m, q, X, V, t_end=steps * dt, dt=dt, sigma=SIGMA, save_every=steps
        ),
        repeat=2,
    )
    qp = plain_numpy_quantizer(q)
    base = best_seconds(lambda: numpy_rk4(g, m, qp, X, V, dt, base_steps), repeat=5)
    per_c, per_b = comp / (steps * B), base / (base_steps * B)
    ns_edge_rhs = per_c / (g.num_edges * 4) * 1e9
    return {
        "compiled_s_per_run_step": per_c,
        "numpy_batch_s_per_run_step": per_b,
        "ratio": per_b / per_c,
        "ns_per_run_edge_rhs": ns_edge_rhs,
    }


def bench_solve_ivp(t_end):
    g, m, q, x0, v0 = paper_parts("uniform")
    N, d = x0.shape

    qp = plain_numpy_quantizer(q)

    def F(t, y):
        x, v = y[: N * d].reshape(N, d), y[N * d :].reshape(N, d)
        a, b = _numpy_rhs(g, m, qp, x, v)
        return np.concatenate([a.ravel(), b.ravel()])

    y0 = np.concatenate([x0.ravel(), v0.ravel()])
    n = round(t_end / 0.01)
    comp = best_seconds(
        lambda: S.simulate_system(g, m, q, x0, v0, t_end=t_end, dt=0.01, sigma=SIGMA, save_every=n)
    )
    out = {"t_end": t_end, "compiled_s": comp}
    for label, kw in (("default", {}), ("rtol=1e-6", {"rtol": 1e-6})):
        t = time.perf_counter()
        sol = solve_ivp(F, (0, t_end), y0, method="RK45", **kw)
        el = time.perf_counter() - t
        out[label] = {"s": el, "nfev": int(sol.nfev), "ratio": el / comp}
    return out


def _big_graph(N, L, seed=0):
    rng = np.random.default_rng(seed)
    ring_t = np.arange(N)
    ring_h = (ring_t + 1) % N  # a directed cycle: quasi-strongly connected
    t = rng.integers(0, N, L - N)
    h = rng.integers(0, N, L - N)
    keep = t != h
    tails, heads = np.concatenate([ring_t, t[keep]]), np.concatenate([ring_h, h[keep]])
    key = np.unique(tails * N + heads)
    tails, heads = key // N, key % N
    w = rng.uniform(0.1, 1.0, tails.size)
    return Digraph(tuple(range(N)), tails, heads, w)


@numba.njit(parallel=True, error_model="numpy")
def _copy_2x_nt(dst, dst2, src, src2, nt):
    """``dst = 1.0 src`` and ``dst2 = src2 + 0.0 src`` in lines of 8 with the kernel's own
    non-temporal row stores, split over ``nt`` threads: the fastest streaming this machine
    does (two reads, two writes per entry), for context beside the ``np.copyto`` floor."""
    n8 = src.size // 8
    per = -(-n8 // nt)
    for th in numba.prange(nt):
        for r in range(th * per, min(n8, (th + 1) * per)):
            llvm.rows_first(dst, dst2, src2, src, r * 8, r * 8, 1.0, 0.0)
        llvm.sfence()


def _peak_extra_bytes(fn):
    """Peak resident memory ``fn()`` adds to the process (Linux: the high-water mark reset
    through ``/proc/self/clear_refs``), or ``None`` where that is not available."""
    try:
        with open("/proc/self/clear_refs", "w") as f:
            f.write("5")
    except OSError:
        return None

    def status(key):
        with open("/proc/self/status") as f:
            return next(int(ln.split()[1]) * 1024 for ln in f if ln.startswith(key))

    before = status("VmRSS")
    fn()
    return status("VmHWM") - before


def _one_csr_step(g, m, q, tab):
    """One parallel ``integrate_csr`` step on ``g`` (packing included): a callable."""
    N = g.num_nodes
    indptr, tails, heads, w = kernel.csr_by_head(g.tails, g.heads, g.weights, N)
    rng = np.random.default_rng(1)
    X, V = rng.uniform(-3, 3, (N, 3)), rng.uniform(-3, 3, (N, 3))
    ox, oy = np.zeros((2, N, 3)), np.zeros((2, N, 3))
    return lambda: kernel.integrate_csr(
        X.copy(), V.copy(), indptr, tails, heads, w, AL, BE, q.delta, q.code, m.code,
        m.param_vector, tab.a, tab.b, 0.01, 1, 1, 1e12, ox, oy, parallel=True,
    )  # fmt: skip


def bench_large(N, L, steps):
    g = _big_graph(N, L)
    m, q = resolve_model("chua", {}, 3), make_quantizer("uniform", 0.1)
    d = 3
    rng = np.random.default_rng(1)
    X, V = rng.uniform(-3, 3, (N, d)), rng.uniform(-3, 3, (N, d))
    indptr, tails, heads, w = kernel.csr_by_head(g.tails, g.heads, g.weights, N)
    tab = METHODS["rk4"]
    Y = kernel.pack_state(X, V)
    B1, B2, ACC = (kernel.aligned_zeros(Y.size) for _ in range(3))
    chunks, nt = kernel.csr_chunks(indptr), numba.get_num_threads()
    tag = kernel.dim_tag(d)

    def step_with(qz, threads=nt):
        # the logarithmic map's tables, as integrate_csr takes them for a run this large
        cells = kernel.single_cells(qz.delta, 1e12, qz.code)

        def step():
            numba.set_num_threads(threads)
            try:
                kernel.csr_step(
                    Y, tag, B1, B2, ACC, indptr, tails, heads, w, AL, BE, qz.delta, qz.code,
                    m.code, m.param_vector, tab.a, tab.b, 0.01, 1e12, chunks, threads, cells,
                )  # fmt: skip
            finally:
                numba.set_num_threads(nt)

        return step

    step = step_with(q)
    step()  # warm-up (compiles if needed)
    t_step = best_seconds(step, repeat=steps)
    sparse = _sparse_baseline(g, m, q, X, V, step_with, Y, steps)
    call = _one_csr_step(g, m, q, tab)
    t_call = best_seconds(call, repeat=2)
    # memory: what one step adds (state copies, scratch), per node, at two sizes
    small = _big_graph(N // 4, L // 4)
    mem = {n.num_nodes: _peak_extra_bytes(_one_csr_step(n, m, q, tab)) for n in (small, g)}
    step_log = step_with(make_quantizer("logarithmic", 0.01))
    step_log()
    t_log = best_seconds(step_log, repeat=steps)
    big = np.empty(64 * 2**20)  # 512 MB
    dst = np.empty_like(big)
    big[:] = 1.0
    t_copy = best_seconds(lambda: np.copyto(dst, big), repeat=3)
    bandwidth = 2 * big.nbytes / t_copy  # read + write
    half = big.size // 2
    a1, a2 = kernel.aligned_zeros(half), kernel.aligned_zeros(half)
    b1, b2 = kernel.aligned_zeros(half), kernel.aligned_zeros(half)
    a1[:], a2[:] = 1.0, 2.0
    _copy_2x_nt(b1, b2, a1, a2, nt)
    t_nt = best_seconds(lambda: _copy_2x_nt(b1, b2, a1, a2, nt), repeat=3)
    bw_nt = 4 * a1.nbytes / t_nt
    Sz = 8 * d * N  # one of x, v: bytes, without the kernel's padding
    Lr = tails.size
    # The floor counts what any fused RK4 step must stream, not what this kernel happens to
    # move: with one pass per stage that reads the stage state and writes the next one and the
    # weighted sum, stage 1 moves 6 Sz, stages 2-3 10 Sz each, stage 4 8 Sz, plus 2 Sz for the
    # divergence check (36 Sz); the graph is read once per stage: tails and weights (16 B per
    # edge) and indptr (8 B per node). Saving the state is excluded (every save_every steps).
    stream = 36 * Sz + 4 * (16 * Lr + 8 * N)
    # Gathers: a tail that is not a neighbour in the numbering (here: every edge but the
    # directed cycle's) lies anywhere in the state, which is larger than the last-level
    # cache: one 64-byte line per such edge and stage.
    far = int(np.count_nonzero(np.abs(tails - heads) > 1))
    gathers = 4 * 64 * far
    return {
        "N": N,
        "L": int(Lr),
        "far_edges": far,
        "s_per_step": t_step,
        "s_per_call_1_step": t_call,
        "copy_bandwidth_GBps": bandwidth / 1e9,
        "stream_GB": stream / 1e9,
        "gather_GB": gathers / 1e9,
        "floor_stream_s": stream / bandwidth,
        "floor_gather_s": (stream + gathers) / bandwidth,
        "ratio_to_stream_floor": t_step * bandwidth / stream,
        "ratio_to_gather_floor": t_step * bandwidth / (stream + gathers),
        "s_per_step_logarithmic": t_log,
        "peak_extra_bytes_per_node": {n: (b / n if b else None) for n, b in mem.items()},
        "copy_nt_threads_GBps": bw_nt / 1e9,
        "ratio_to_gather_floor_nt_threads": t_step * bw_nt / (stream + gathers),
        **sparse,
    }


def _sparse_baseline(g, m, q, X, V, step_with, Y, steps):
    """The scipy.sparse RK4 step: its agreement with the kernel's from ``(X, V)``, its time.

    ``Y`` is the kernel's packed state (advanced by the timing); it is reset to ``(X, V)``,
    stepped once by the kernel and compared with one sparse step. Then the steps are timed
    interleaved, ``steps`` repeats each, best of each (the shared machine's load moves between
    two back-to-back timings by up to 2x): the kernel on all threads, the sparse step (one
    thread: scipy's products are serial), and the kernel on one thread, the per-core figure
    (an oversubscribed machine stalls the threaded step at every barrier)."""
    d, dp = X.shape[1], kernel.padded_dim(X.shape[1])
    Y[:] = kernel.pack_state(X, V)
    step = step_with(q)
    step()
    sparse = sparse_rk4_step(g, m, q)
    xs, vs = sparse(X, V, 0.01)
    xk, vk = Y[:, :d], Y[:, dp : dp + d]
    diff = max(np.max(np.abs(xs - xk)), np.max(np.abs(vs - vk)))
    same = np.mean(np.r_[(xs == xk).ravel(), (vs == vk).ravel()])
    scale = max(np.max(np.abs(xk)), np.max(np.abs(vk)))
    if not diff <= 1e-12 * scale:
        raise AssertionError(f"scipy.sparse step differs from the kernel's by {diff:.3g}")
    one = step_with(q, threads=1)
    one()
    t_sparse = t_kernel = t_one = np.inf
    for _ in range(steps):
        t_kernel = min(t_kernel, best_seconds(step, repeat=1))
        t_sparse = min(t_sparse, best_seconds(lambda: sparse(X, V, 0.01), repeat=1))
        t_one = min(t_one, best_seconds(one, repeat=1))
    return {
        "scipy_sparse_s_per_step": t_sparse,
        "scipy_sparse_kernel_s_per_step": t_kernel,
        "scipy_sparse_kernel_1_thread_s_per_step": t_one,
        "ratio_scipy_sparse": t_sparse / t_kernel,
        "ratio_scipy_sparse_1_thread": t_sparse / t_one,
        "scipy_sparse_max_abs_diff": float(diff),
        "scipy_sparse_fraction_equal_bits": float(same),
    }


def peers(quick):
    """The JAX and diffrax peers of ``bench_peers.py``, run in this process, or why not.

    Imported here, not at the top: JAX is an optional extra, and its import (and the threads
    of its CPU backend) stays out of the other cases, which run first.
    """
    import bench_peers  # same directory

    if bench_peers.jax is None:
        return {"skipped": bench_peers.MISSING}
    return bench_peers.run(quick)


CASES = ("compile", "cold", "single", "batch", "solve_ivp", "large", "peers")


def main() -> None:
    ap = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    ap.add_argument("--quick", action="store_true", help="fewer steps and runs")
    ap.add_argument("--save", action="store_true", help="write benchmarks/results/*.json")
    ap.add_argument("--cases", default=",".join(CASES), help=f"comma-separated subset of {CASES}")
    args = ap.parse_args()
    q = args.quick
    cases = set(args.cases.split(","))
    if unknown := sorted(cases - set(CASES)):
        ap.error(f"--cases: expected names from {', '.join(CASES)}; got {', '.join(unknown)}")
    res: dict = {}
    if "compile" in cases:
        res["compile_s (first call, may be from cache)"] = compile_time()
    if "cold" in cases:
        res["cold_compile"] = cold_compile()
    if "single" in cases:
        res["single_paper_30000_steps"] = bench_single(30_000, 300 if q else 2000)
    if "batch" in cases:
        for kind, target in (("uniform", 15), ("logarithmic", 5)):
            r = bench_batch(kind, 1000, 300 if q else 3000, 5 if q else 30)
            r["target"] = target
            res[f"batch1000_{kind}"] = r
    if "solve_ivp" in cases:
        res["solve_ivp"] = bench_solve_ivp(10.0)
    if "large" in cases:
        res["large_1e6"] = bench_large(10**6, 2 * 10**6, 3 if q else 5)
    if "peers" in cases:
        res["peers"] = peers(q)
    _print(res)
    if args.save:
        out = Path(__file__).parent / "results"
        out.mkdir(exist_ok=True)
        (out / "bench_simulate.json").write_text(json.dumps(res, indent=2))


def _print(res: dict) -> None:
    rows = []
    if "compile_s (first call, may be from cache)" in res:
        c = res["compile_s (first call, may be from cache)"]
        rows.append(("compile (first call)", f"{c:.2f} s"))
    if "cold_compile" in res:
        c = res["cold_compile"]
        rows.append((
            "compile, empty cache",
            f"single-run kernels {c['single_s']:.1f} s, then batch kernels {c['batch_s']:.1f} s",
        ))  # fmt: skip
    if "single_paper_30000_steps" in res:
        s = res["single_paper_30000_steps"]
        rows.append((
            "paper, 1 run, RK4 (target 200x)",
            f"{s['compiled_s_per_step'] * 1e6:.3f} us/step vs numpy loop "
            f"{s['numpy_s_per_step'] * 1e6:.1f} us/step: {s['ratio']:.1f}x",
        ))  # fmt: skip
    for kind in ("uniform", "logarithmic"):
        if f"batch1000_{kind}" not in res:
            continue
        b = res[f"batch1000_{kind}"]
        rows.append((
            f"batch 1000, {kind} (target {b['target']}x)",
            f"{b['compiled_s_per_run_step'] * 1e9:.1f} ns/run-step vs numpy batch "
            f"{b['numpy_batch_s_per_run_step'] * 1e9:.1f}: {b['ratio']:.1f}x; "
            f"{b['ns_per_run_edge_rhs']:.2f} ns per run, edge, rhs",
        ))  # fmt: skip
    if "solve_ivp" in res:
        sv = res["solve_ivp"]
        for label in ("default", "rtol=1e-6"):
            rows.append((
                f"solve_ivp RK45 {label}",
                f"{sv[label]['s']:.2f} s ({sv[label]['nfev']} evals) vs compiled RK4 dt=0.01 "
                f"{sv['compiled_s'] * 1e3:.2f} ms: {sv[label]['ratio']:.0f}x "
                f"(t_end {sv['t_end']:g})",
            ))  # fmt: skip
    if "large_1e6" in res:
        lg = res["large_1e6"]
        rows.append((
            f"N={lg['N']:,} L={lg['L']:,} RK4 step (target <= 2)",
            f"{lg['s_per_step'] * 1e3:.1f} ms (whole call incl. packing "
            f"{lg['s_per_call_1_step'] * 1e3:.0f} ms); copy {lg['copy_bandwidth_GBps']:.1f} GB/s; "
            f"streaming floor {lg['floor_stream_s'] * 1e3:.1f} ms ({lg['stream_GB']:.2f} GB): "
            f"{lg['ratio_to_stream_floor']:.2f}x; with gathers {lg['floor_gather_s'] * 1e3:.1f} "
            f"ms (+{lg['gather_GB']:.2f} GB, {lg['far_edges']:,} far edges): "
            f"{lg['ratio_to_gather_floor']:.2f}x",
        ))  # fmt: skip
        rows.append((
            "  same step, context",
            f"logarithmic quantizer {lg['s_per_step_logarithmic'] * 1e3:.1f} ms; "
            f"{numba.get_num_threads()}-thread non-temporal copy "
            f"{lg['copy_nt_threads_GBps']:.1f} GB/s: floor with gathers "
            f"{(lg['stream_GB'] + lg['gather_GB']) / lg['copy_nt_threads_GBps'] * 1e3:.1f} ms, "
            f"{lg['ratio_to_gather_floor_nt_threads']:.2f}x",
        ))  # fmt: skip
        mem = lg["peak_extra_bytes_per_node"]
        if all(mem.values()):
            rows.append((
                "  memory one call adds (peak)",
                "; ".join(f"N={n:,}: {b:.0f} B per node" for n, b in mem.items())
                + " (state copies, packed rows, three scratch arrays; not counted: the CSR"
                " graph and the input state, 84 B per node here)",
            ))  # fmt: skip
    if "large_1e6" in res:
        lg = res["large_1e6"]
        rows.append((
            "  same step, scipy.sparse (target >= 4x)",
            f"{lg['scipy_sparse_s_per_step'] * 1e3:.1f} ms vs "
            f"{lg['scipy_sparse_kernel_s_per_step'] * 1e3:.1f} ms, interleaved: "
            f"{lg['ratio_scipy_sparse']:.2f}x; kernel on 1 thread "
            f"{lg['scipy_sparse_kernel_1_thread_s_per_step'] * 1e3:.1f} ms: "
            f"{lg['ratio_scipy_sparse_1_thread']:.2f}x (states agree to "
            f"{lg['scipy_sparse_max_abs_diff']:.1e}, "
            f"{lg['scipy_sparse_fraction_equal_bits'] * 100:.1f} % of entries bit for bit)",
        ))  # fmt: skip
    width = max((len(k) for k, _ in rows), default=0)
    for k, v in rows:
        print(f"{k:<{width}} : {v}")
    if "peers" in res:
        _print_peers(res["peers"])


def _print_peers(res: dict) -> None:
    if "skipped" in res:
        print(f"peers skipped: {res['skipped']}")
        return
    import bench_peers  # same directory

    print("\n".join(bench_peers.report(res)))


if __name__ == "__main__":
    main()
