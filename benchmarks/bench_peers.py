"""edgeagree against its peers, JAX and diffrax, on the same work (issue 15).

Run ``python benchmarks/bench_peers.py [--quick]`` (needs the ``bench`` extra: jax, jaxlib,
diffrax; without them it says so and exits); ``bench_simulate.py`` runs the same as its
``peers`` case (``run`` and ``report`` here). Every figure is measured in this one process,
best of 15 repeats (single runs) or 5 (batches) interleaved between the contenders (a busy
moment of the shared machine then hits them alike), compilation excluded (every function is
called once first; edgeagree's logarithmic tables are built then too).

The work is the paper's system (Sec. 4: 5 Chua agents, dim 3, the scenario's graph and
weights, ``sigma = 1.64``, ``alpha = sigma^2``, ``beta = sigma^3``), RK4 with ``dt = 0.01``,
for the uniform (``delta = 0.1``) and logarithmic (``delta = 0.01``) quantizers of the
scenarios:

* single run: edgeagree's ``simulate_system`` (30,000 steps, dataset included) against a JAX
  ``lax.scan`` of the same RK4 step (float64 on the CPU, jitted, warm);
* batch of 1,000 runs: ``simulate_system`` on ``(1000, 5, 3)`` states against ``jax.vmap`` of
  the scanned run, and ``jax.vmap`` of ``diffrax.diffeqsolve`` (``RK4``, ``ConstantStepSize``),
  per run-step.

The JAX right-hand side is what a JAX user writes (the RK4 step around it is the numpy
baselines' ``common.rk4_step``): gather the tails and heads, quantize with ``jnp.floor`` (and
``jnp.log``/``jnp.exp`` for the logarithmic map), ``.at[heads].add``. A short run of each is
compared with edgeagree's to show it is the same system (the maps may differ in the last bit
of ``ln``, so a difference of a cell can appear, then grow: the check is over 20 steps).
"""

from __future__ import annotations

import argparse
import os
import sys
import time

import numpy as np
from common import (  # same directory
    AL,
    BE,
    SIGMA,
    batch_compute_floor,
    best_seconds,
    paper_parts,
    rk4_step,
)

from edgeagree.kernels import logcells
from edgeagree.simulation import simulate_system

os.environ.setdefault("XLA_FLAGS", "--xla_force_host_platform_device_count=1")
try:
    import diffrax
    import jax
    import jax.numpy as jnp
except ImportError:  # pragma: no cover - the optional bench extra
    jax = None

DT = 0.01


def _jax_parts(kind):
    """The paper's system as JAX arrays and a jitted RK4 step ``(x, v) -> (x, v)``."""
    g, m, q, x0, v0 = paper_parts(kind)
    tails, heads = jnp.asarray(g.tails), jnp.asarray(g.heads)
    w = jnp.asarray(g.weights)[:, None]
    zeta, tau, chi, a, b = (float(p) for p in m.param_vector)
    d = q.delta
    if kind == "uniform":

        def quant(z):
            return d * (jnp.floor(z / d) + 0.5)
    else:

        def quant(z):
            c = jnp.exp(d * (jnp.floor(jnp.log(jnp.abs(z)) / d) + 0.5))
            return jnp.where(z == 0.0, 0.0, jnp.copysign(c, z))

    def rhs(x, v):
        v1, v2, v3 = v[:, 0], v[:, 1], v[:, 2]
        l = b * v1 + 0.5 * (a - b) * (jnp.abs(v1 + 1.0) - jnp.abs(v1 - 1.0))
        f = jnp.stack([zeta * (-v1 + v2 - l), tau * (v1 - v2 + v3), -chi * v2], axis=-1)
        dx, dv = x[tails] - x[heads], v[tails] - v[heads]
        u = jnp.zeros_like(v).at[heads].add(w * (AL * quant(dx) + BE * quant(dv)))
        return v, f + u

    def step(y, _):
        return rk4_step(rhs, *y, DT), None

    return (g, m, q, x0, v0), rhs, step


def _scan_run(step, n):
    def run(x, v):
        return jax.lax.scan(step, (x, v), None, length=n)[0]

    return run


def _rk4_solver():
    """The classic RK4 as a diffrax solver (diffrax ships no fixed RK4): its Butcher tableau,
    no embedded error estimate (the step is constant)."""
    tab = diffrax.ButcherTableau(
        a_lower=(np.array([0.5]), np.array([0.0, 0.5]), np.array([0.0, 0.0, 1.0])),
        b_sol=np.array([1 / 6, 1 / 3, 1 / 3, 1 / 6]),
        b_error=np.zeros(4),
        c=np.array([0.5, 0.5, 1.0]),
    )

    class RK4(diffrax.AbstractERK):
        tableau = tab
        interpolation_cls = diffrax.ThirdOrderHermitePolynomialInterpolation.from_k

        def order(self, terms):
            return 4

    return RK4()


def _diffrax_run(rhs, n):
    term = diffrax.ODETerm(lambda t, y, args: rhs(*y))

    def run(x, v):
        sol = diffrax.diffeqsolve(
            term, _rk4_solver(), 0.0, n * DT, DT, (x, v),
            stepsize_controller=diffrax.ConstantStepSize(), saveat=diffrax.SaveAt(t1=True),
            max_steps=n + 1,
        )  # fmt: skip
        return sol.ys[0][0], sol.ys[1][0]

    return run


def _block(fn):
    """``fn`` with its JAX result waited for."""
    return lambda: jax.block_until_ready(fn())


def _ours(parts, X, V, steps):
    g, m, q, _, _ = parts
    return lambda: simulate_system(
        g, m, q, X, V, t_end=steps * DT, dt=DT, sigma=SIGMA, save_every=steps
    )


def same_system(kind):
    """Largest difference between edgeagree's and the JAX scan's state after 20 steps."""
    parts, _, step = _jax_parts(kind)
    x0, v0 = parts[3], parts[4]
    ds = _ours(parts, x0, v0, 20)()
    xj, vj = jax.jit(_scan_run(step, 20))(jnp.asarray(x0), jnp.asarray(v0))
    xe, ve = ds["x"].values[-1], ds["v"].values[-1]
    return float(max(np.abs(xe - np.asarray(xj)).max(), np.abs(ve - np.asarray(vj)).max()))


#: Seconds of untimed rounds after the first calls (JAX's compiles): for about a second
#: after an XLA compile the first contender timed measured up to 1.4x slower (the first of
#: three batch comparisons in one process: edgeagree 97-112 ns per run-step, then 68-70).
SETTLE_S = 2.0


def _interleaved(fns, repeat):
    """Best seconds of each callable (each called once first, then untimed rounds of all for
    `SETTLE_S`), the repeats interleaved so that a busy moment of the shared machine hits
    every contender alike (back to back, with no pause: a pause lets the cores clock down,
    and the next call starts slow)."""
    for f in fns.values():
        f()
    t0 = time.perf_counter()
    while time.perf_counter() - t0 < SETTLE_S:
        for f in fns.values():
            f()
    best = dict.fromkeys(fns, np.inf)
    for _ in range(repeat):
        for k, f in fns.items():
            best[k] = min(best[k], best_seconds(f, repeat=1))
    return best


def bench_single(kind, steps, repeat):
    parts, _, step = _jax_parts(kind)
    x0, v0 = parts[3], parts[4]
    run = jax.jit(_scan_run(step, steps))
    xj, vj = jnp.asarray(x0), jnp.asarray(v0)
    t = _interleaved(
        {"edgeagree_s": _ours(parts, x0, v0, steps), "jax_scan_s": _block(lambda: run(xj, vj))},
        repeat,
    )
    out = {k: v / steps for k, v in t.items()}
    out["ratio"] = out["jax_scan_s"] / out["edgeagree_s"]
    return out


def bench_batch(kind, B, steps, jax_steps, dfx_steps, repeat):
    parts, rhs, step = _jax_parts(kind)
    rng = np.random.default_rng(0)
    X = rng.uniform(-3, 3, (B, *parts[3].shape))
    V = rng.uniform(-3, 3, (B, *parts[4].shape))
    Xj, Vj = jnp.asarray(X), jnp.asarray(V)
    vs = jax.jit(jax.vmap(_scan_run(step, jax_steps)))
    vd = jax.jit(jax.vmap(_diffrax_run(rhs, dfx_steps)))
    fns = {
        "edgeagree_s": _ours(parts, X, V, steps),
        "jax_vmap_s": _block(lambda: vs(Xj, Vj)),
        "diffrax_vmap_s": _block(lambda: vd(Xj, Vj)),
    }
    n = {"edgeagree_s": steps, "jax_vmap_s": jax_steps, "diffrax_vmap_s": dfx_steps}
    out = {k: v / (n[k] * B) for k, v in _interleaved(fns, repeat).items()}
    out["ratio_jax"] = out["jax_vmap_s"] / out["edgeagree_s"]
    out["ratio_diffrax"] = out["diffrax_vmap_s"] / out["edgeagree_s"]
    return out


KINDS = ("uniform", "logarithmic")
# issue 15's goals, as ratios of the peer's time to edgeagree's (at least these)
TARGETS = {
    "single_vs_scan": {"uniform": 2, "logarithmic": 2},
    "batch_vs_vmap": {"uniform": 5, "logarithmic": 3},
    "batch_vs_diffrax": {"uniform": 30, "logarithmic": 30},
}
LOG_OVER_UNIFORM_BATCH = 2  # edgeagree's logarithmic batch over its uniform one, at most
UNIFORM_BATCH_OVER_FLOOR = 3  # edgeagree's uniform batch over its compute floor, at most
MISSING = "jax, jaxlib and diffrax are not importable: pip install -e '.[bench]'"


def run(quick):
    """Every peer figure, both quantizers, and the goals they are held to (a JSON-able dict).

    ``quick`` runs the batches on fewer steps (300, 100 and 30 for edgeagree, ``vmap`` and
    diffrax instead of 1,000, 300 and 100); the single runs are 30,000 steps either way.
    """
    jax.config.update("jax_enable_x64", True)
    logcells.cells_for(0.01)  # edgeagree's warm-up, as JAX's jit: the logarithmic tables
    steps = (300, 100, 30) if quick else (1000, 300, 100)
    res = {
        "versions": {"jax": jax.__version__, "diffrax": diffrax.__version__},
        "load_average": list(os.getloadavg()),
        "targets": {
            **TARGETS,
            "log_over_uniform_batch": LOG_OVER_UNIFORM_BATCH,
            "uniform_batch_over_floor": UNIFORM_BATCH_OVER_FLOOR,
        },
    }
    for kind in KINDS:
        res[kind] = {
            "check_max_abs_diff_20_steps": same_system(kind),
            "single": bench_single(kind, 30_000, 15),
            "batch": bench_batch(kind, 1000, *steps, 5),
        }
    res["uniform_batch_floor_s"] = batch_compute_floor("uniform")
    return res


def _against(ratio, target, at_most=False):
    """``ratio`` with its target and whether it meets it."""
    met = ratio <= target if at_most else ratio >= target
    bound = "<=" if at_most else ">="
    return f"{ratio:.2f}x (target {bound} {target}x): {'met' if met else 'NOT met'}"


def report(res):
    """The lines ``run``'s figures print as, one per goal of issue 15, each with the target
    saved beside the figures and whether it is met."""
    load = ", ".join(f"{x:.1f}" for x in res["load_average"])
    v, t = res["versions"], res["targets"]
    lines = [
        f"peers (JAX {v['jax']}, diffrax {v['diffrax']}, float64 on the CPU, jitted and warm; "
        f"best of 15 (single runs) and 5 (batches) interleaved; load average {load} on "
        f"{os.cpu_count()} cores)"
    ]
    for kind in KINDS:
        d = res[kind]["check_max_abs_diff_20_steps"]
        lines.append(f"  {kind}: edgeagree vs JAX after 20 steps, max |diff| = {d:.2e}")
    for kind in KINDS:
        s = res[kind]["single"]
        lines.append(
            f"  single run, {kind}: edgeagree {s['edgeagree_s'] * 1e6:.3f} us/step vs JAX "
            f"lax.scan {s['jax_scan_s'] * 1e6:.3f}: "
            + _against(s["ratio"], t["single_vs_scan"][kind])
        )
    for kind in KINDS:
        b = res[kind]["batch"]
        ours = f"  batch 1000, {kind}: edgeagree {b['edgeagree_s'] * 1e9:.1f} ns/run-step vs"
        lines.append(
            f"{ours} JAX vmap {b['jax_vmap_s'] * 1e9:.1f}: "
            + _against(b["ratio_jax"], t["batch_vs_vmap"][kind])
        )
        lines.append(
            f"{ours} diffrax vmap RK4 {b['diffrax_vmap_s'] * 1e9:.0f}: "
            + _against(b["ratio_diffrax"], t["batch_vs_diffrax"][kind])
        )
    u, lg = res["uniform"]["batch"], res["logarithmic"]["batch"]
    lines.append(
        "  batch 1000, logarithmic / uniform (edgeagree): "
        + _against(lg["edgeagree_s"] / u["edgeagree_s"], t["log_over_uniform_batch"], at_most=True)
    )
    fl = res["uniform_batch_floor_s"]
    lines.append(
        f"  batch 1000, uniform / its compute floor ({fl * 1e9:.1f} ns/run-step: "
        "common.batch_compute_floor): "
        + _against(u["edgeagree_s"] / fl, t["uniform_batch_over_floor"], at_most=True)
    )
    return lines


def main() -> None:
    ap = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    ap.add_argument("--quick", action="store_true", help="fewer steps")
    args = ap.parse_args()
    if jax is None:
        print(MISSING)
        sys.exit(1)
    print("\n".join(report(run(args.quick))))


if __name__ == "__main__":
    main()
