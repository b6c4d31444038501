"""Benchmark: solve time of the LMI certificates of ``edgeagree.theory.lmi`` against the graph size.

For random quasi-strongly connected digraphs (``edgeagree.theory.random_qsc_digraph``: a random
arborescence on ``N`` nodes plus ``N // 2`` extra edges, weights in ``[0.05, 2]``, seed 0),
``xi = (0, 0.02)``, ``sigma = 1.64``, it times

* one SDP (``feasible_log`` at ``delta_l = 0.05``, ``r = 0.01``) with its numpy check, and the
  same solve's check alone (the baseline of the ratio: plain numpy on the full matrix);
* (not with ``--quick``) the full bisection ``max_rate(delta_l = 0.05)``;
* (with ``--ab``) the same SDP without the head-node aggregation (one row per channel).

and prints the size of the PSD block the solver sees (``3(N-1) + head nodes``) beside that of
the un-aggregated LMI (``3(N-1) + 2L``).

Run::

    python benchmarks/bench_lmi.py --quick          # N = 5, 10, 15, one SDP each
    python benchmarks/bench_lmi.py                  # N = 5, 10, 15 with the bisection
    python benchmarks/bench_lmi.py --quick --nodes 5 10 15 20
"""

from __future__ import annotations

import argparse
import dataclasses
import time

import numpy as np

from edgeagree.edgespace import decompose
from edgeagree.theory import lmi, random_qsc_digraph

XI = (0.0, 0.02)


def case(N: int) -> tuple[lmi.LmiSystem, int]:
    g, tree = random_qsc_digraph(np.random.default_rng(0), N, N // 2)
    es = decompose(g, tree_edges=tree)
    return lmi.lmi_system(es, XI, sigma=1.64), g.num_edges


def unaggregated(sysm: lmi.LmiSystem) -> lmi.LmiSystem:
    """The same LMI with one row per scalar channel (the solver's head-node aggregation off)."""
    nc = sysm.channels
    return dataclasses.replace(sysm, group=np.arange(nc), B_s=sysm.L_T1, gain=np.ones(nc))


def run(N: int, full: bool, ab: bool) -> None:
    old = lmi.LMI_MAX_NODES
    lmi.LMI_MAX_NODES = max(old, N)  # the benchmark measures past the refusal limit on purpose
    try:
        sysm, L = case(N)
    finally:
        lmi.LMI_MAX_NODES = old
    heads = sysm.B_s.shape[1]
    t0 = time.perf_counter()
    cert = lmi.feasible_log(sysm, 0.05, 0.01)
    t_one = time.perf_counter() - t0
    status = cert if isinstance(cert, str) else f"{cert.status}, check {cert.certified}"
    t_chk = float("nan")
    if not isinstance(cert, str):
        t1 = time.perf_counter()
        lmi.check_certificate(
            sysm.space,
            sysm.alpha,
            sysm.beta,
            sysm.xi,
            cert.P,
            two_r=0.02,
            delta_sq=0.05**2,
            tau=cert.tau,
            a=cert.a,
            b=cert.b,
            lam=cert.lam,
        )
        t_chk = time.perf_counter() - t1
    line = (
        f"N={N:3d} L={L:3d} PSD block {3 * (N - 1) + heads:4d} (un-aggregated "
        f"{3 * (N - 1) + 2 * L:4d}): one SDP {t_one:7.2f} s [{status}], numpy check "
        f"{t_chk:.4f} s, ratio {t_one / t_chk:8.0f}"
    )
    if ab:
        t3 = time.perf_counter()
        un = lmi.feasible_log(unaggregated(sysm), 0.05, 0.01)
        ok = un if isinstance(un, str) else f"check {un.certified}"
        line += f"; un-aggregated SDP {time.perf_counter() - t3:.2f} s [{ok}]"
    if full:
        t2 = time.perf_counter()
        res = lmi.max_rate(sysm.space, XI, 0.05, sigma=1.64, rtol=1e-2)
        line += (
            f"; max_rate {res.value} in {time.perf_counter() - t2:.1f} s ({len(res.log)} checks)"
        )
    print(line, flush=True)


def main() -> None:
    ap = argparse.ArgumentParser(description=__doc__.split("\n")[0])
    ap.add_argument("--quick", action="store_true", help="N = 5, 10, 15, one SDP each")
    ap.add_argument("--nodes", type=int, nargs="*", default=None)
    ap.add_argument("--ab", action="store_true", help="also time the un-aggregated LMI")
    args = ap.parse_args()
    nodes = args.nodes or [5, 10, 15]
    lmi.feasible_log(case(4)[0], 0.05, 0.01)  # warm-up: imports and first compilation
    for N in nodes:
        run(N, full=not args.quick, ab=args.ab)


if __name__ == "__main__":
    main()
