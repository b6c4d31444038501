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
