"""The benchmarks' own parts that a figure rests on: the RK4 step every baseline shares, the
compute floor's operation count, and the cold-compile snippet (a name missing from it once
made ``bench_simulate.py``'s cold case fail). Nothing here is timed."""

from __future__ import annotations

import subprocess
import sys
from pathlib import Path

import numpy as np
import pytest
from scipy.linalg import expm

BENCH = Path(__file__).resolve().parents[1] / "benchmarks"


@pytest.fixture(scope="module")
def common():
    sys.path.insert(0, str(BENCH))
    try:
        import common as mod

        yield mod
    finally:
        sys.path.remove(str(BENCH))


def test_rk4_step_matches_the_matrix_exponential_to_fourth_order(common):
    # x' = v, v' = -k x - c v: the linear oracle expm(A t); halving the step divides the
    # global error by about 2^4
    k, c = 2.0, 0.3
    A = np.array([[0.0, 1.0], [-k, -c]])
    exact = expm(A * 2.0) @ np.array([1.0, -0.5])
    err = []
    for n in (100, 200):
        x, v = np.array(1.0), np.array(-0.5)
        for _ in range(n):
            x, v = common.rk4_step(lambda x, v: (v, -k * x - c * v), x, v, 2.0 / n)
        err.append(np.hypot(x - exact[0], v - exact[1]))
    assert err[0] < 1e-7
    assert 12 < err[0] / err[1] < 20


def test_the_compute_floor_counts_the_paper_step(common):
    g, _, _, x0, _ = common.paper_parts("uniform")
    # 5 edges x 3 components x 15, 5 nodes x 15 per stage; 15 state entries of x and of v
    assert common.batch_ops_per_run_step(g, x0.shape[1]) == 4 * (225 + 75) + 180 + 240 + 60


def test_the_cold_compile_snippet_runs():
    sys.path.insert(0, str(BENCH))
    try:
        import bench_simulate
    finally:
        sys.path.remove(str(BENCH))
    out = subprocess.run(
        [sys.executable, "-c", bench_simulate._COLD], capture_output=True, text=True, check=True
    )
    assert all(float(t) > 0 for t in out.stdout.split())
