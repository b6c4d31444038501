"""What the benchmark scripts share: the paper's system, its gains, the RK4 step, the timer.

The scripts import it from their own directory (``python benchmarks/<script>.py`` puts it on
``sys.path``). ``bench_simulate.py`` and ``bench_peers.py`` both build on it, so that the
first can run the second's peers in its own process without importing itself again.
"""

from __future__ import annotations

import time

import numpy as np

from edgeagree.scenario import load_scenario

SIGMA = 1.64
AL, BE = SIGMA**2, SIGMA**3


def paper_parts(kind):
    """The paper's scenario (Sec. 4) for ``kind`` (``"uniform"`` or ``"logarithmic"``):
    ``(digraph, model, quantizer, x0, v0)``."""
    sc = load_scenario("paper-uniform" if kind == "uniform" else "paper-logarithmic")
    return sc.digraph(), sc.model(), sc.make_quantizer(), *sc.initial_state()


def rk4_step(rhs, x, v, dt):
    """One classic RK4 step of ``(x, v)' = rhs(x, v)``: the new ``(x, v)``.

    Only arithmetic on the arrays, so the same code steps numpy arrays (the baselines) and
    JAX arrays (the ``lax.scan`` peer); ``rhs(x, v)`` returns ``(x', v')``.
    """
    k1 = rhs(x, v)
    k2 = rhs(x + dt / 2 * k1[0], v + dt / 2 * k1[1])
    k3 = rhs(x + dt / 2 * k2[0], v + dt / 2 * k2[1])
    k4 = rhs(x + dt * k3[0], v + dt * k3[1])
    x = x + dt / 6 * (k1[0] + 2 * k2[0] + 2 * k3[0] + k4[0])
    v = v + dt / 6 * (k1[1] + 2 * k2[1] + 2 * k3[1] + k4[1])
    return x, v


def best_seconds(fn, repeat=3):
    """Best wall seconds of ``repeat`` calls of ``fn()``."""
    best = np.inf
    for _ in range(repeat):
        t = time.perf_counter()
        fn()
        best = min(best, time.perf_counter() - t)
    return best


def batch_ops_per_run_step(g, dim):
    """The double-precision operations one RK4 step of the paper's uniform system needs per
    run, counted on the cheapest evaluation of its expressions (the compute floor's work):

    * per stage and edge component: the two differences (2), the two quantizations, each a
      multiplication by ``1 / delta``, a floor, ``+ 1/2`` and a product (8), the term
      ``w (alpha qx + beta qv)`` (4) and its sum onto the head (1): 15;
    * per stage and node: Chua's ``f`` as the kernels write it, 15;
    * the stage states of stages 2-4 (``y + h a k``: 2 per entry of ``x`` and ``v``), the step
      sums ``b_i k_i`` (2 per entry and stage) and the update ``y + h sum`` (2 per entry).
    """
    n_e, n_s = g.num_edges * dim, g.num_nodes * dim
    stage = 15 * n_e + 15 * g.num_nodes
    return 4 * stage + 3 * 2 * 2 * n_s + 4 * 2 * 2 * n_s + 2 * 2 * n_s


def peak_flops():
    """Floating-point operations per second this process reaches on all numba threads, on the
    kernels' own terms (no fastmath, so no fused multiply-add): a vectorised loop over data in
    L1, eight dependent multiply-adds per entry and independent entries, timed best of 9."""
    import numba
    from numba import njit, prange

    @njit(parallel=True, error_model="numpy")
    def chains(x, b, c, reps):
        for t in prange(x.shape[0]):
            xt = x[t]
            for _ in range(reps):
                for i in range(xt.size):
                    y = xt[i]
                    for _k in range(8):
                        y = y * b + c
                    xt[i] = y

    nt = numba.get_num_threads()
    x = np.zeros((nt, 2048))
    reps = 2000
    chains(x, 0.5, 0.25, 1)
    t = best_seconds(lambda: chains(x, 0.5, 0.25, reps), repeat=9)
    return 16 * x.size * reps / t


def batch_compute_floor(kind="uniform"):
    """Seconds per run-step that the paper's batch could not go below on this machine: its
    operation count (`batch_ops_per_run_step`) at the measured `peak_flops`. An estimate (it
    counts floor and compare as one operation each, and no loads or stores)."""
    g, _, _, x0, _ = paper_parts(kind)
    return batch_ops_per_run_step(g, x0.shape[1]) / peak_flops()
