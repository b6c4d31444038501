"""Reverse Cuthill-McKee renumbering on large graphs with locality, against the streaming floor.

Run ``python benchmarks/bench_reorder.py [--n 1000000]``. For a ring lattice (each agent hears
its ``k`` nearest neighbours on either side) and a 2-D grid (4 neighbours), both numbered at
random, one RK4 ``kernels.csr_step`` (Chua, uniform quantizer, as in ``bench_simulate.py``'s
large case) is timed on the shuffled numbering and on its RCM renumbering
(``edgeagree.reorder``), and set against the streaming floor of ``bench_simulate.py`` (36 passes
over one of ``x``, ``v`` plus, per stage, 16 B per edge and 8 B per node, over the read+write
bandwidth of a 512 MB ``np.copyto`` measured in the same run). The floor with gathers adds a
64-byte line per stage for every edge whose tail is more than ``NEAR`` agents from its head
(rows within ``NEAR`` of the streamed ones, 256 KB, stay in the L2 cache). Beside them, the
streaming floor of the kernel's own layout: the same passes over rows padded to 4 slots per
half (a 3-D agent's ``[x, 0, v, 0]`` is one 64-byte line, 4/3 of the unpadded traffic). Best
of several steps; RCM's own time is printed too.
"""

from __future__ import annotations

import argparse
import time

import bench_simulate as BS  # the gains and the timing helper (same directory)
import numba
import numpy as np

from edgeagree import kernels as kernel
from edgeagree.graph import Digraph
from edgeagree.integrators import METHODS
from edgeagree.models import resolve_model
from edgeagree.quantizers import make_quantizer
from edgeagree.reorder import bandwidth, permute_graph, rcm_order

#: Agents (64-byte rows) either side of the streamed one that count as in cache: 256 KB.
NEAR = 4096


def _shuffled(N, t, h, seed):
    rng = np.random.default_rng(seed)
    label = rng.permutation(N)
    return Digraph(tuple(range(N)), label[t], label[h], rng.uniform(0.1, 1.0, t.size))


def ring_lattice(N, k, seed=0):
    i = np.repeat(np.arange(N), 2 * k)
    off = np.tile(np.concatenate([np.arange(-k, 0), np.arange(1, k + 1)]), N)
    return _shuffled(N, (i + off) % N, i, seed)


def grid(side, seed=0):
    n = np.arange(side * side).reshape(side, side)
    pairs = [(n[:, 1:], n[:, :-1]), (n[:, :-1], n[:, 1:]), (n[1:], n[:-1]), (n[:-1], n[1:])]
    t = np.concatenate([a.ravel() for a, _ in pairs])
    h = np.concatenate([b.ravel() for _, b in pairs])
    return _shuffled(side * side, t, h, seed)


def step_time(g, steps):
    """Best seconds of one RK4 ``csr_step`` on ``g`` (packed state, as bench_simulate)."""
    N, d = g.num_nodes, 3
    m, q, tab = resolve_model("chua", {}, d), make_quantizer("uniform", 0.1), METHODS["rk4"]
    rng = np.random.default_rng(1)
    Y = kernel.pack_state(rng.uniform(-3, 3, (N, d)), rng.uniform(-3, 3, (N, d)))
    indptr, tails, heads, w = kernel.csr_by_head(g.tails, g.heads, g.weights, N)
    B1, B2, ACC = (kernel.aligned_zeros(Y.size) for _ in range(3))
    chunks, nt = kernel.csr_chunks(indptr), numba.get_num_threads()

    def step():
        kernel.csr_step(Y, kernel.dim_tag(d), B1, B2, ACC, indptr, tails, heads, w, BS.AL, BS.BE,
                        q.delta, q.code, m.code, m.param_vector, tab.a, tab.b, 0.01, 1e12,
                        chunks, nt)  # fmt: skip

    step()
    far = int(np.count_nonzero(np.abs(tails.astype(np.int64) - heads) > NEAR))
    return BS.best_seconds(step, repeat=steps), far


def copy_bandwidth():
    big = np.empty(64 * 2**20)
    dst = np.empty_like(big)
    big[:] = 1.0
    return 2 * big.nbytes / BS.best_seconds(lambda: np.copyto(dst, big), repeat=3)


def main() -> None:
    ap = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    ap.add_argument("--n", type=int, default=10**6, help="agents (the grid: its square root)")
    ap.add_argument("--steps", type=int, default=5, help="steps timed (best of)")
    args = ap.parse_args()
    side = round(args.n**0.5)
    graphs = {"ring lattice k=1": ring_lattice(args.n, 1), "ring lattice k=2":
              ring_lattice(args.n, 2), f"grid {side}x{side}": grid(side)}  # fmt: skip
    bw = copy_bandwidth()
    print(f"copy bandwidth {bw / 1e9:.1f} GB/s; {numba.get_num_threads()} threads")
    for name, g in graphs.items():
        t0 = time.perf_counter()
        perm, _ = rcm_order(g)
        t_rcm = time.perf_counter() - t0
        r = permute_graph(g, perm)
        N, L = g.num_nodes, g.num_edges
        stream = 36 * 8 * 3 * N + 4 * (16 * L + 8 * N)
        # the same passes over rows padded to 4 slots per half (a node one 64-byte line)
        padded = 36 * 8 * kernel.padded_dim(3) * N + 4 * (16 * L + 8 * N)
        rows = []
        for label, gg in (("shuffled", g), ("RCM", r)):
            t, far = step_time(gg, args.steps)
            floor_g = (stream + 4 * 64 * far) / bw
            rows.append(f"{label} {t * 1e3:.1f} ms = {t * bw / stream:.2f}x streaming floor "
                        f"({stream / bw * 1e3:.1f} ms), {t / floor_g:.2f}x floor with gathers "
                        f"({far:,} far edges, bandwidth {bandwidth(gg):,}); "
                        f"{t * bw / padded:.2f}x the padded rows' floor "
                        f"({padded / bw * 1e3:.1f} ms)")  # fmt: skip
            if label == "shuffled":
                t_shuf = t
        print(f"{name}: N={N:,} L={L:,}; RCM {t_rcm:.2f} s")
        for row in rows:
            print("   ", row)
        print(f"    speed-up {t_shuf / t:.2f}x")


if __name__ == "__main__":
    main()
