"""Benchmark: the wall time of ``edgeagree reproduce`` (issue: reproduce, "under a minute").

Runs the full and the quick reproduction into temporary folders and reports each step's
time from the progress callback, with the numba kernels already compiled (a first warm-up run
compiles them; its time is reported separately). The baseline in the same run is one batch of
the paper's case through ``simulate_batch`` (100 runs, 300 s), so the reproduction's cost can
be read as a multiple of it.

Run::

    python benchmarks/bench_reproduce.py
"""

from __future__ import annotations

import tempfile
import time
from pathlib import Path

import numpy as np

from edgeagree.reproduction import ReproduceConfig, reproduce
from edgeagree.scenario import load_scenario
from edgeagree.simulation import simulate_batch


def timed_reproduce(cfg: ReproduceConfig, label: str) -> float:
    marks: dict[str, float] = {}
    start = time.perf_counter()

    def progress(step: str, frac: float) -> None:
        if frac >= 1.0:
            marks[step] = time.perf_counter() - start

    with tempfile.TemporaryDirectory() as tmp:
        reproduce(Path(tmp) / "out", cfg, progress=progress)
    total = time.perf_counter() - start
    previous = 0.0
    steps = []
    for step, t in marks.items():
        steps.append(f"{step} {t - previous:.1f}s")
        previous = t
    print(f"{label:<28} {total:7.1f} s   ({', '.join(steps)})")
    return total


def baseline() -> float:
    sc = load_scenario("paper-uniform")
    rng = np.random.default_rng(0)
    x0, v0 = rng.uniform(-3, 3, (2, 100, 5, 3))
    start = time.perf_counter()
    simulate_batch(sc.with_overrides({"simulation.save_every": 50}), x0=x0, v0=v0)
    return time.perf_counter() - start


def main() -> None:
    t0 = time.perf_counter()
    with tempfile.TemporaryDirectory() as tmp:
        reproduce(Path(tmp) / "warm", ReproduceConfig.quick(runs=2, rate_runs=2))
    print(f"{'warm-up (compiles kernels)':<28} {time.perf_counter() - t0:7.1f} s")
    base = baseline()
    print(f"{'baseline: 100 runs x 300 s':<28} {base:7.1f} s")
    quick = timed_reproduce(ReproduceConfig.quick(), "reproduce --quick")
    full = timed_reproduce(ReproduceConfig(), "reproduce (full)")
    print(f"ratios to the baseline: quick {quick / base:.1f}x, full {full / base:.1f}x")


if __name__ == "__main__":
    main()
