"""Speed of the event-driven Filippov engine (edgeagree.simulation.events) on the paper's case.

Run ``python benchmarks/bench_events.py [--quick]``. Prints, for the initial state of
``tests/test_events.py`` (paper-uniform graph, Chua agents, sigma = 1.64):

1. one 1000-s run per quantizer (uniform, logarithmic) and delta_u = 0.01, 0.1, 1, 3: wall and
   CPU seconds, event counts, events per CPU second, |x_e(1000)| (an event budget, 50 000 with
   ``--quick``, stops a run with status "interrupted": the logarithmic map switches at a rate
   ~ lambda / delta per decaying channel until the fine zone);
2. the Table 1 limit: 5 x 100 runs of 1000 s (delta_u = 0.01, 0.1, 1, 2, 3; initial states of
   ``load_scenario("paper-uniform")`` with ``initial.seed = 0..99``) and its time (``--quick``:
   4 runs per delta, time extrapolated to 100);
2b. with ``--workers W``: the Table 1 limit as ``edgeagree reproduce`` runs it
   (``reproduction.limit.table1_limit``, W spawned processes; ``--quick``: 20 runs per delta),
   wall and CPU seconds of all processes;
3. the fixed-step RK4 step (edgeagree.simulation) needed to come within 1 % of the engine's
   |x_e(300)| at delta_u = 1, and its time.

``--sizes`` prints instead how a run's cost grows with the graph: random quasi-strongly
connected digraphs of 5-80 Chua agents (``theory.audit.random_qsc_digraph``: a random
spanning arborescence plus as many random edges as agents, weights 1), uniform
delta = 0.1, initial states uniform in [-3, 3], a short horizon from the transient (the
busiest part of a run): events, CPU seconds, CPU per event and per simulated second.

CPU seconds (``time.process_time``) are given beside wall seconds because the machine is
shared: the wall time of a run depends on the load, its CPU time much less. The first run of a
process includes numba's load of the cached kernels (compiled on first use, then cached).
"""

from __future__ import annotations

import argparse
import sys
import time
from pathlib import Path

import numpy as np

import edgeagree as ea
from edgeagree.quantizers import make_quantizer
from edgeagree.simulation import simulate_system
from edgeagree.simulation.events import integrate_events
from edgeagree.theory.audit import random_qsc_digraph

sys.path.insert(0, str(Path(__file__).resolve().parents[1] / "tests"))
from test_events import V0, X0

SIGMA = 1.64
GAINS = {"alpha": SIGMA**2, "beta": SIGMA**3}


def _clock() -> tuple[float, float]:
    return time.perf_counter(), time.process_time()


def _since(t0: tuple[float, float]) -> tuple[float, float]:
    w, c = _clock()
    return w - t0[0], c - t0[1]


def single_runs(t_end: float, max_events: int) -> None:
    sc = ea.load_scenario("paper-uniform")
    g, m = sc.digraph(), sc.model()
    integrate_events(g, m, make_quantizer("uniform", 1.0), X0, V0, t_save=[1.0], **GAINS)  # warm
    print(f"\n1. one run of {t_end:g} s (paper graph, Chua, sigma = 1.64)")
    print(
        f"{'quantizer':>12} {'delta':>6} {'wall s':>8} {'cpu s':>8} {'events':>8} "
        f"{'ev/cpu s':>9} {'slides':>7} {'slide fr':>8} {'|x_e(T)|':>12} status"
    )
    for kind in ("uniform", "logarithmic"):
        for delta in (0.01, 0.1, 1.0, 3.0):
            q = make_quantizer(kind, delta)
            t0 = _clock()
            r = integrate_events(g, m, q, X0, V0, t_save=[t_end], max_events=max_events, **GAINS)
            wall, cpu = _since(t0)
            print(
                f"{kind:>12} {delta:>6g} {wall:>8.2f} {cpu:>8.2f} {r.n_events:>8d} "
                f"{r.n_events / max(cpu, 1e-9):>9.0f} {r.counts['slide_start']:>7d} "
                f"{r.sliding_fraction:>8.3f} {r.x_e_norm(g.tails, g.heads)[-1]:>12.6g} "
                f"{r.status}",
                flush=True,
            )


def table1(n_runs: int, t_end: float) -> None:
    sc = ea.load_scenario("paper-uniform")
    g, m = sc.digraph(), sc.model()
    print(f"\n2. Table 1 limit: 5 x {n_runs} runs of {t_end:g} s")
    total_w = total_c = 0.0
    for delta in (0.01, 0.1, 1.0, 2.0, 3.0):
        q = make_quantizer("uniform", delta)
        t0 = _clock()
        events = 0
        for seed in range(n_runs):
            x0, v0 = sc.with_overrides({"initial.seed": seed}).initial_state()
            r = integrate_events(g, m, q, x0, v0, t_save=[t_end], **GAINS)
            events += r.n_events
        wall, cpu = _since(t0)
        total_w, total_c = total_w + wall, total_c + cpu
        print(
            f"  delta {delta:>4g}: {wall:7.2f} s wall, {cpu:7.2f} s cpu, "
            f"{cpu / n_runs:6.3f} cpu s/run, {events / n_runs:8.0f} events/run",
            flush=True,
        )
    scale = 100 / n_runs
    print(
        f"  total: {total_w:.1f} s wall, {total_c:.1f} s cpu for 5 x {n_runs} runs"
        + (f"; x{scale:g} for 5 x 100: {total_c * scale:.0f} s cpu" if n_runs < 100 else "")
    )


def table1_reproduce(n_runs: int, workers: int) -> None:
    """The Table 1 limit as ``edgeagree reproduce`` runs it: ``table1_limit`` with a pool of
    ``workers`` processes (spawned: their start and numba's cache load are included)."""
    import os

    from edgeagree.reproduction.config import ReproduceConfig
    from edgeagree.reproduction.limit import table1_limit

    c0 = os.times()
    t0 = time.perf_counter()
    out = table1_limit(ReproduceConfig(runs=n_runs), {}, workers=workers)
    wall = time.perf_counter() - t0
    c1 = os.times()
    cpu = (c1.user - c0.user) + (c1.children_user - c0.children_user)
    cpu += (c1.system - c0.system) + (c1.children_system - c0.children_system)
    stopped = sum(int(r["stopped"]) for r in out["rows"])
    print(
        f"\n2b. Table 1 limit through reproduction.limit.table1_limit, {workers} processes: "
        f"5 x {n_runs} runs of 1000 s in {wall:.1f} s wall, {cpu:.1f} s cpu (all processes); "
        f"{stopped} runs stopped early"
    )


def rk4_needed(dts: list[float]) -> None:
    sc = ea.load_scenario("paper-uniform")
    g, m, q = sc.digraph(), sc.model(), sc.make_quantizer()
    t0 = _clock()
    r = integrate_events(g, m, q, X0, V0, t_save=[300.0], **GAINS)
    wall, cpu = _since(t0)
    ref = r.x_e_norm(g.tails, g.heads)[-1]
    print(
        f"\n3. RK4 vs the engine, |x_e(300)| (delta_u = 1): engine {ref:.6f} "
        f"in {wall:.2f} s wall / {cpu:.2f} s cpu"
    )
    for dt in dts:
        t0 = _clock()
        s = simulate_system(g, m, q, X0, V0, t_end=300.0, dt=dt, save_every=10**9, **GAINS)
        wall, cpu = _since(t0)
        val = float(s.final("x_e_norm"))
        err = abs(val - ref) / ref
        print(
            f"  dt = {dt:<8g} |x_e(300)| = {val:.6f}  rel. error {err:7.2%}  "
            f"{wall:7.2f} s wall / {cpu:7.2f} s cpu",
            flush=True,
        )
        if err < 0.01:
            break


def sizes() -> None:
    m = ea.resolve_model("chua", {}, 3)
    q = make_quantizer("uniform", 0.1)
    print("\nhow the cost grows with the graph (uniform delta = 0.1, from the transient)")
    print(
        f"{'agents':>6} {'edges':>6} {'t_end':>6} {'events':>7} {'cpu s':>7} "
        f"{'us/event':>9} {'cpu s per s':>11}"
    )
    for n, t_end in [(5, 1.0), (10, 0.5), (20, 0.2), (40, 0.1), (80, 0.05)]:
        rng = np.random.default_rng(0)
        g, _ = random_qsc_digraph(rng, n, extra_edges=n, weight_range=(1.0, 1.0))
        x0, v0 = rng.uniform(-3, 3, (n, 3)), rng.uniform(-3, 3, (n, 3))
        integrate_events(g, m, q, x0, v0, t_save=[0.01], **GAINS)  # the kernels' load
        t0 = _clock()
        r = integrate_events(g, m, q, x0, v0, t_save=[t_end], **GAINS)
        cpu = _since(t0)[1]
        print(
            f"{n:>6d} {g.num_edges:>6d} {t_end:>6g} {r.n_events:>7d} {cpu:>7.2f} "
            f"{cpu / max(r.n_events, 1) * 1e6:>9.0f} {cpu / t_end:>11.1f}",
            flush=True,
        )


def main(argv: list[str] | None = None) -> None:
    p = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    p.add_argument("--quick", action="store_true", help="fewer runs and a shorter RK4 ladder")
    p.add_argument(
        "--workers",
        type=int,
        default=0,
        help="also time the Table 1 limit as `edgeagree reproduce` runs it, with this many "
        "processes (0: skip)",
    )
    p.add_argument(
        "--sizes", action="store_true", help="only how a run's cost grows with the graph"
    )
    a = p.parse_args(argv)
    if a.sizes:
        sizes()
        return
    single_runs(1000.0, 50_000 if a.quick else 2_000_000)
    table1(4 if a.quick else 100, 1000.0)
    if a.workers > 0:
        table1_reproduce(20 if a.quick else 100, a.workers)
    ladder = [1e-3, 2.5e-4, 1e-4] if a.quick else [1e-3, 5e-4, 2.5e-4, 1e-4, 5e-5, 2.5e-5, 1e-5]
    rk4_needed(ladder)


if __name__ == "__main__":
    main()
