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

With ``--searches`` it times instead what ``analyze --method lmi`` runs, on the path
``p_family="auto"`` takes (the free ``P`` up to ``FULL_P_MAX_NODES`` agents, the structured
one above), at the gain ``sigma = 1.3 max(sigma_min, 1)`` of the corrected closed form:
``max_delta_l`` (rate 1e-3), ``max_rate`` at half the closed form's ``delta_l`` (half the
LMI's where the closed form certifies nothing) and ``uniform_bound`` (``delta_u = 1``), each
with ``rtol = 1e-2``, beside the closed form's figures (``edgeagree.theory.analyze``, the
baseline: O(N^3)). ``--threads`` sets ``OPENBLAS_NUM_THREADS`` (before numpy loads): on a
loaded 2-core machine two BLAS threads that busy-wait for each other make a 300 x 300
Cholesky 100x slower.

Run::

    python benchmarks/bench_lmi.py --quick          # N = 5, 10, 15, one SDP each
    python benchmarks/bench_lmi.py                  # N = 5, 10, 15 with the bisection
    python benchmarks/bench_lmi.py --quick --nodes 5 10 15 20
    python benchmarks/bench_lmi.py --searches --threads 1 --nodes 5 10 20 30 50
"""

from __future__ import annotations

import argparse
import dataclasses
import os
import sys
import time

if "--threads" in sys.argv:  # before numpy is imported
    os.environ["OPENBLAS_NUM_THREADS"] = sys.argv[sys.argv.index("--threads") + 1]

import numpy as np

from edgeagree.edgespace import decompose
from edgeagree.theory import analyze, lmi, random_qsc_digraph

XI = (0.0, 0.02)


def case(N: int) -> tuple[lmi.LmiSystem, int]:
    g, tree = random_qsc_digraph(np.random.default_rng(0), N, N // 2)
    es = decompose(g, tree_edges=tree)
    return lmi.lmi_system(es, XI, sigma=1.64, p_family="full"), g.num_edges


def unaggregated(sysm: lmi.LmiSystem) -> lmi.LmiSystem:
    """The same LMI with one row per scalar channel (the solver's head-node aggregation off)."""
    nc = sysm.channels
    return dataclasses.replace(sysm, group=np.arange(nc), B_s=sysm.L_T1, gain=np.ones(nc))


def run(N: int, full: bool, ab: bool) -> None:
    old = lmi.system.LMI_FULL_MAX_NODES
    lmi.system.LMI_FULL_MAX_NODES = max(old, N)  # measured past the refusal limit on purpose
    try:
        sysm, L = case(N)
    finally:
        lmi.system.LMI_FULL_MAX_NODES = old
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


def _g(x: float | None) -> str:
    return "none" if x is None else f"{x:.4g}"


def searches(N: int) -> None:
    """The three searches of ``analyze --method lmi`` on the auto path, beside the closed form."""
    g, tree = random_qsc_digraph(np.random.default_rng(0), N, N // 2)
    es = decompose(g, tree_edges=tree)
    sigma = 1.3 * max(analyze(es, 2.0, XI).corrected.sigma_min, 1.0)
    t0 = time.perf_counter()
    cf = analyze(es, sigma, XI, delta_l=1e-3).corrected
    t_cf = time.perf_counter() - t0
    d = 0.5 * (cf.delta_l_max or 0.02)
    cf_rate = analyze(es, sigma, XI, delta_l=d).corrected.decay_rate
    cf_ub = analyze(es, sigma, XI, quantizer="uniform", delta=1.0).corrected.uniform_radius
    family = lmi.lmi_system(es, XI, sigma=sigma).p_family
    out = []
    total = time.perf_counter()
    found: dict[str, float | None] = {}
    at = {"delta_l": d}
    for name, run_it in (
        ("delta_l_max", lambda: lmi.max_delta_l(es, XI, sigma=sigma, rtol=1e-2)),
        ("rate", lambda: lmi.max_rate(es, XI, at["delta_l"], sigma=sigma, rtol=1e-2)),
        ("uniform_bound", lambda: lmi.uniform_bound(es, XI, 1.0, sigma=sigma)),
    ):
        if name == "rate" and cf.delta_l_max is None and found["delta_l_max"]:
            at["delta_l"] = 0.5 * float(found["delta_l_max"])  # no closed form: half the LMI's
        t1 = time.perf_counter()
        res = run_it()
        found[name] = res.value
        ok = res.certificate is not None and res.certificate.certified
        val = "none" if res.value is None else f"{res.value:.4g}"
        label = f"rate at {at['delta_l']:.3g}" if name == "rate" else name
        out.append(f"{label} {val} ({time.perf_counter() - t1:.1f} s, {len(res.log)} solves, "
                   f"check {ok})")  # fmt: skip
    print(
        f"N={N:3d} L={g.num_edges:3d} sigma={sigma:.3g} P {family}: {'; '.join(out)}; "
        f"total {time.perf_counter() - total:.1f} s | closed form delta_l "
        f"{_g(cf.delta_l_max)}, rate at {d:.3g} {_g(cf_rate)}, bound {_g(cf_ub)} "
        f"({t_cf * 1e3:.1f} ms)",
        flush=True,
    )


def main() -> None:
    ap = argparse.ArgumentParser(description=__doc__.split("\n")[0])
    ap.add_argument("--quick", action="store_true", help="N = 5, 10, 15, one SDP each")
    ap.add_argument("--nodes", type=int, nargs="*", default=None)
    ap.add_argument("--ab", action="store_true", help="also time the un-aggregated LMI")
    ap.add_argument("--searches", action="store_true", help="the three searches, auto path")
    ap.add_argument("--threads", type=int, default=None, help="OPENBLAS_NUM_THREADS")
    args = ap.parse_args()
    nodes = args.nodes or [5, 10, 15]
    if args.searches:
        for N in nodes:
            searches(N)
        return
    lmi.feasible_log(case(4)[0], 0.05, 0.01)  # warm-up: imports and first compilation
    for N in nodes:
        run(N, full=not args.quick, ab=args.ab)


if __name__ == "__main__":
    main()
