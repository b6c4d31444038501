"""Benchmark: building the sparse matrices of a huge digraph (issue: foundation, large graphs).

Builds ``E``, ``E_odot^w``, ``L_G`` and ``L_e`` as ``scipy.sparse`` arrays for a random
digraph with ``N`` nodes and about ``2N`` edges (a random arborescence plus random extra edges)
and reports the wall time and the peak memory of each step, against a baseline measured in
the same process: one ``numpy`` pass that touches the same edge arrays (``np.argsort`` of the
heads, the lower bound of any CSR construction).

Run::

    python benchmarks/bench_graph.py            # N = 10**6
    python benchmarks/bench_graph.py --nodes 100000
"""

from __future__ import annotations

import argparse
import time
import tracemalloc

import numpy as np

from edgeagree.graph import (
    Digraph,
    edge_laplacian,
    incidence,
    is_quasi_strongly_connected,
    laplacian,
    weighted_in_incidence,
)


def random_digraph(n: int, seed: int = 0) -> Digraph:
    """Random arborescence on ``n`` nodes plus ``n + 1`` random extra edges (~2n in all)."""
    rng = np.random.default_rng(seed)
    parents = (rng.random(n - 1) * np.arange(1, n)).astype(np.int64)
    tails = np.concatenate([parents, rng.integers(0, n, n + 1)])
    heads = np.concatenate([np.arange(1, n), rng.integers(0, n, n + 1)])
    keep = tails != heads
    key = np.unique(tails[keep] * n + heads[keep])
    tails, heads = key // n, key % n
    return Digraph(tuple(range(n)), tails, heads, rng.uniform(0.1, 1.0, key.size))


def measure(label: str, fn, baseline: float | None = None) -> float:  # type: ignore[no-untyped-def]
    tracemalloc.start()
    t0 = time.perf_counter()
    out = fn()
    dt = time.perf_counter() - t0
    _, peak = tracemalloc.get_traced_memory()
    tracemalloc.stop()
    nnz = getattr(out, "nnz", "")
    ratio = f"{dt / baseline:8.1f}x" if baseline else "   (base)"
    print(f"{label:<34} {dt:8.3f} s {ratio}  peak {peak / 2**20:8.1f} MiB  nnz {nnz}")
    return dt


def main() -> None:
    ap = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    ap.add_argument("--nodes", type=int, default=10**6)
    args = ap.parse_args()
    t0 = time.perf_counter()
    g = random_digraph(args.nodes)
    print(
        f"digraph: N = {g.num_nodes}, L = {g.num_edges}  (built in "
        f"{time.perf_counter() - t0:.2f} s)"
    )
    base = measure("baseline: argsort of heads", lambda: np.argsort(g.heads, kind="stable"))
    measure("quasi-strong connectivity check", lambda: is_quasi_strongly_connected(g), base)
    measure("E (sparse)", lambda: incidence(g, sparse=True), base)
    measure("E_odot^w (sparse)", lambda: weighted_in_incidence(g, sparse=True), base)
    measure("L_G (sparse)", lambda: laplacian(g, sparse=True), base)
    measure("L_e (sparse)", lambda: edge_laplacian(g, sparse=True), base)
    edge_bytes = g.tails.nbytes + g.heads.nbytes + g.weights.nbytes
    print(f"edge arrays themselves: {edge_bytes / 2**20:.1f} MiB")


if __name__ == "__main__":
    main()
