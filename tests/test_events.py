"""Tests of the event-driven Filippov engine, edgeagree.simulation.events.

References: hand-solved piecewise-quadratic trajectories (the double integrator with constant
quantized inputs), the matrix exponential of the linear closed loop, the twisting algorithm's
finite-time (Zeno) convergence, fixed-step RK4 of edgeagree.simulation, and a tanh boundary-layer
regularisation integrated by scipy's Radau.
"""

from __future__ import annotations

import math

import numpy as np
import pytest
import scipy.linalg

import edgeagree as ea
from edgeagree.graph import laplacian
from edgeagree.models import resolve_model
from edgeagree.quantizers import make_quantizer
from edgeagree.simulation import simulate_system
from edgeagree.simulation.events import (
    EventRun,
    integrate_events,
    integrate_events_batch,
)

SIGMA = 1.64
ALPHA, BETA = SIGMA**2, SIGMA**3

# The initial state of the brief (Sec. 4 of the paper does not print one).
X0 = np.array(
    [
        [0.8217701239287258, -1.3812797174167781, -2.7541588563828316],
        [-2.9008341868288254, 1.879621435201635, 2.47653346366633],
        [0.6398146546030792, 1.3769793659039902, 0.261749948792537],
        [2.610434542726609, 1.8951213247291925, -2.9835689989791114],
        [2.1444256595254156, -2.798486548167214, 1.3779326785796648],
    ]
)
V0 = np.array(
    [
        [-1.946066276384646, 2.1790735340993193, 0.24876732149455005],
        [-1.2017286567756913, -0.4638766728140493, -2.830081973127222],
        [-2.254300341002616, 1.0237464881617822, 0.8831370694455005],
        [0.6923106688875231, -0.6979346744286996, 2.9832596147352657],
        [2.8850120326573805, 1.1132519068841678, 0.9027556576068978],
    ]
)

PAIR = ea.Digraph.from_edges([(0, 1)])  # e_1 = (0, 1): agent 1 measures x_0 - x_1
DI1 = resolve_model("double-integrator", {}, 1)
UNIFORM1 = make_quantizer("uniform", 1.0)


def _paper() -> tuple[ea.Digraph, ea.models.AgentModel]:
    sc = ea.load_scenario("paper-uniform")
    return sc.digraph(), sc.model()


def _xe_norm(g: ea.Digraph, x: np.ndarray) -> np.ndarray:
    xe = x[..., g.tails, :] - x[..., g.heads, :]
    return np.sqrt(np.sum(xe**2, axis=(-2, -1)))


# ------------------------------------------------------------------ 1. solved by hand
def test_two_agents_by_hand() -> None:
    """Double integrator, uniform delta = 1, alpha = 1/2, beta = 1, w = 1.

    With x_e = x_0 - x_1 and v_e = v_0 - v_1 (agent 0 has no input), Eq. (dyn1) reads
    x_e' = v_e, v_e' = -alpha Q(x_e) - beta Q(v_e), Q(a) = floor(a) + 1/2.
    Start x_e = -2.9 (Q = -2.5), v_e = 1.2 (Q = 1.5): v_e' = 1.25 - 1.5 = -1/4.
      t1 = 0.8:  v_e = 1 (boundary). Below it Q(v_e) = 0.5 gives v_e' = 0.75 > 0, above -0.25 < 0:
                 sliding on v_e = 1, x_e = -2.9 + 1.2*0.8 - 0.8**2/8 = -2.02, equivalent value
                 Q_eq = -alpha Q(x_e) / beta = 1.25, in [0.5, 1.5].
      t2 = 0.82: x_e = -2 crossed while sliding (x_e' = 1): Q(x_e) = -1.5, Q_eq = 0.75, still in.
      t3 = 1.82: x_e = -1 crossed: Q(x_e) = -0.5, Q_eq = 0.25 < 0.5: the slide ends downwards,
                 Q(v_e) = 0.5, v_e' = 0.25 - 0.5 = -1/4: v_e = 1 - s/4, x_e = -1 + s - s**2/8.
      t4 = t3 + 4 - 2 sqrt(2): x_e = 0 crossed (root of s**2/8 - s + 1), v_e = sqrt(2)/2;
                 then Q(x_e) = 0.5 and v_e' = -0.25 - 0.5 = -3/4.
      t5 = t4 + (sqrt(2)/2) / (3/4): v_e = 0 with x_e = 0 + (1/2) / (2 * 3/4) = 1/3. Below the
                 surface v_e' = -0.25 + 0.5 > 0, above -0.75 < 0: sliding on v_e = 0 for ever,
                 Q_eq = -alpha * 0.5 / beta = -0.25, x_e frozen at 1/3.
    """
    t3 = 1.82
    t4 = t3 + 4.0 - 2.0 * math.sqrt(2.0)
    t5 = t4 + (math.sqrt(2.0) / 2.0) / 0.75
    r = integrate_events(
        PAIR,
        DI1,
        UNIFORM1,
        [[0.0], [2.9]],
        [[1.2], [0.0]],
        alpha=0.5,
        beta=1.0,
        t_save=[0.5, 1.0, 2.5, 10.0],
        event_tol=(1e-13, 1e-13),
    )
    assert r.status == "ok"
    ev = r.events
    expected = [
        (0.8, "v", "slide_start", 1.0),
        (0.82, "x", "crossing", -2.0),
        (t3, "x", "crossing", -1.0),
        (t3, "v", "slide_end", 1.0),
        (t4, "x", "crossing", 0.0),
        (t5, "v", "slide_start", 0.0),
    ]
    assert len(ev) == len(expected)
    for e, (t, var, kind, where) in zip(ev, expected, strict=True):
        assert abs(e["time"] - t) < 1e-9 and e["variable"] == var and e["kind"] == kind
        assert e["where"] == where
    xe = r.x[:, 0, 0] - r.x[:, 1, 0]
    ve = r.v[:, 0, 0] - r.v[:, 1, 0]
    s = 2.5 - t3
    np.testing.assert_allclose(
        xe, [-2.9 + 0.6 - 0.25 / 8, -2.02 + 0.2, -1.0 + s - s * s / 8, 1.0 / 3.0], atol=1e-9
    )
    np.testing.assert_allclose(ve, [1.2 - 0.5 / 4, 1.0, 1.0 - s / 4, 0.0], atol=1e-9)
    np.testing.assert_allclose(r.x[:, 0, 0], 1.2 * r.t, atol=1e-9)  # agent 0 is free
    np.testing.assert_allclose(r.qv[:, 0, 0], [1.5, 0.75, 0.5, -0.25], atol=1e-12)
    np.testing.assert_allclose(r.qx[:, 0, 0], [-2.5, -1.5, -0.5, 0.5])
    assert r.counts == {"crossing": 3, "slide_start": 2, "slide_end": 1, "kink": 0, "sample": 0}
    slid = (t3 - 0.8) + (10.0 - t5)
    assert abs(r.sliding_fraction - slid / 10.0) < 1e-9
    assert abs(r.channel_sliding[0, 0] - slid / 10.0) < 1e-9


# ------------------------------------------------------------------ 2. linear oracle
def test_unquantized_equals_expm() -> None:
    """Quantizer "none": z' = [[0, I], [A_x - alpha L_G, A_v - beta L_G]] z, so z(t) = e^{tA} z0."""
    g = ea.Digraph.from_edges([(0, 1), (1, 2), (2, 0), (0, 3)], weights=[0.5, 1.2, 0.8, 0.3])
    params = {"Ax_1_2": 0.2, "Ax_2_1": -0.1, "Av_1_1": -0.05, "Av_2_2": 0.03, "Av_1_2": 0.4}
    model = resolve_model("linear", params, 2)
    rng = np.random.default_rng(3)
    x0, v0 = rng.normal(size=(4, 2)), rng.normal(size=(4, 2))
    al, be = 0.7, 1.1
    r = integrate_events(
        g, model, make_quantizer("none", 1.0), x0, v0, alpha=al, beta=be, t_save=[0.3, 2.0, 7.5]
    )
    Ax = np.array([[0.0, 0.2], [-0.1, 0.0]])
    Av = np.array([[-0.05, 0.4], [0.0, 0.03]])
    LG = np.asarray(laplacian(g))
    I4 = np.eye(4)
    A = np.block(
        [
            [np.zeros((8, 8)), np.eye(8)],
            [
                np.kron(I4, Ax) - al * np.kron(LG, np.eye(2)),
                np.kron(I4, Av) - be * np.kron(LG, np.eye(2)),
            ],
        ]
    )
    z0 = np.concatenate([x0.ravel(), v0.ravel()])
    for s, t in enumerate(r.t):
        z = scipy.linalg.expm(t * A) @ z0
        np.testing.assert_allclose(r.x[s].ravel(), z[:8], rtol=0, atol=1e-10)
        np.testing.assert_allclose(r.v[s].ravel(), z[8:], rtol=0, atol=1e-10)
    assert r.n_events == 0


# ------------------------------------------------------------------ 3. the paper's case
def test_paper_case_tolerance_independent() -> None:
    """paper-uniform (Sec. 4.1): |x_e| at 20/100/300 s moves < 1e-5 from event_tol 1e-8 to 1e-11.

    The continuous-time system slides on v_e = 0 in every channel from t = 7.63 s: the positions
    freeze at |x_e| = 1.57372..., which the slow test checks against the eps -> 0 limit of a
    tanh boundary layer (Radau).
    """
    g, m = _paper()
    q = make_quantizer("uniform", 1.0)
    out = []
    for tol in (1e-8, 1e-11):
        r = integrate_events(
            g,
            m,
            q,
            X0,
            V0,
            alpha=ALPHA,
            beta=BETA,
            t_save=[20.0, 100.0, 300.0],
            event_tol=(tol, tol),
        )
        assert r.status == "ok"
        out.append(r.x_e_norm(g.tails, g.heads))
    assert np.max(np.abs(out[0] - out[1])) < 1e-5
    np.testing.assert_allclose(out[1], 1.573723, atol=2e-6)
    assert r.channel_sliding.min() > 0.9  # every velocity channel slides from t = 7.63 s on
    last = r.events[-1]
    assert abs(last["time"] - 7.634) < 1e-3 and last["kind"] == "slide_start"


def _tanh_q(a: np.ndarray, eps: float) -> np.ndarray:
    """The mid-rise map with each jump at k delta (delta = 1) smoothed over a width eps."""
    k = np.round(a)
    return (k - 0.5) + 0.5 * (1.0 + np.tanh((a - k) / eps))


def _regularised(eps: float, t_eval: list[float]) -> np.ndarray:
    from scipy.integrate import solve_ivp

    g, m = _paper()
    T, H, w = g.tails, g.heads, g.weights
    C = np.zeros((15, 15))
    W = np.zeros((15, 15))
    for k in range(5):
        for c in range(3):
            C[3 * k + c, 3 * T[k] + c], C[3 * k + c, 3 * H[k] + c] = 1.0, -1.0
            W[3 * H[k] + c, 3 * k + c] = w[k]

    def rhs(t: float, z: np.ndarray) -> np.ndarray:
        x, v = z[:15], z[15:]
        u = W @ (ALPHA * _tanh_q(C @ x, eps) + BETA * _tanh_q(C @ v, eps))
        return np.concatenate([v, m.f(x.reshape(5, 3), v.reshape(5, 3), t).ravel() + u])

    def jac(t: float, z: np.ndarray) -> np.ndarray:
        x, v = z[:15], z[15:]
        J = np.zeros((30, 30))
        J[:15, 15:] = np.eye(15)
        for j in range(15):  # f is piecewise linear in v: central differences are exact
            dv = np.zeros(15)
            dv[j] = 1e-7
            df = m.f(x.reshape(5, 3), (v + dv).reshape(5, 3), t) - m.f(
                x.reshape(5, 3), (v - dv).reshape(5, 3), t
            )
            J[15:, 15 + j] = df.ravel() / 2e-7
        dq = lambda a: 0.5 / eps * (1.0 - np.tanh((a - np.round(a)) / eps) ** 2)  # noqa: E731
        J[15:, :15] += ALPHA * W @ (dq(C @ x)[:, None] * C)
        J[15:, 15:] += BETA * W @ (dq(C @ v)[:, None] * C)
        return J

    z0 = np.concatenate([X0.ravel(), V0.ravel()])
    sol = solve_ivp(
        rhs, (0.0, t_eval[-1]), z0, "Radau", t_eval=t_eval, rtol=1e-9, atol=1e-11, jac=jac
    )
    assert sol.status == 0
    return _xe_norm(g, sol.y[:15].T.reshape(-1, 5, 3))


@pytest.mark.slow
def test_paper_case_matches_boundary_layer_limit() -> None:
    """Event engine vs the eps -> 0 limit (linear Richardson from eps = 1e-4, 1e-5) within 0.5 %."""
    ts = [20.0, 100.0, 300.0]
    a, b = _regularised(1e-4, ts), _regularised(1e-5, ts)
    np.testing.assert_allclose(b, [1.5733, 1.5712, 1.5658], atol=5e-4)  # the brief's numbers
    limit = (10.0 * b - a) / 9.0  # the sliding drift of the boundary layer is O(eps)
    g, m = _paper()
    r = integrate_events(
        g, m, make_quantizer("uniform", 1.0), X0, V0, alpha=ALPHA, beta=BETA, t_save=ts
    )
    np.testing.assert_allclose(r.x_e_norm(g.tails, g.heads), limit, rtol=5e-3)


# ------------------------------------------------------------------ 4. RK4 converges
def _rk4_errors(model: ea.models.AgentModel, h: float, t_end: float) -> list[float]:
    g, _ = _paper()
    q = make_quantizer("uniform", 1.0)
    r = integrate_events(
        g, model, q, X0, V0, alpha=ALPHA, beta=BETA, t_save=[t_end], sample_period=h
    )
    assert r.status == "ok" and r.counts["slide_start"] == 0 and r.counts["crossing"] == 0
    assert r.counts["sample"] in (round(t_end / h), round(t_end / h) + 1)  # t = 0, h, 2h, ...
    errs = []
    for sub in (1, 2, 4):
        s = simulate_system(
            g,
            model,
            q,
            X0,
            V0,
            t_end=t_end,
            dt=h / sub,
            alpha=ALPHA,
            beta=BETA,
            sample_period=h,
            save_every=10**6,
        )
        errs.append(float(np.max(np.abs(s.final("x") - r.x[-1]))))
    return errs


def test_sampled_data_rk4_converges_order_4() -> None:
    """Sampled data (h = 0.05) on the paper's graph, a smooth linear model: RK4 error ~ dt^4."""
    model = resolve_model("linear", {"Av_1_2": 0.05, "Av_2_1": -0.05, "Ax_3_3": -0.01}, 3)
    errs = _rk4_errors(model, 0.05, 10.0)
    assert errs[0] < 1e-9
    assert 10 < errs[0] / errs[1] < 25 and 10 < errs[1] / errs[2] < 25  # 16 = 2^4


def test_sampled_data_rk4_converges_chua() -> None:
    """The same with Chua's circuit (paper-uniform): RK4 approaches the engine.

    f has kinks at v_1 = +-1 (11 of them here) that a fixed step straddles, so the order drops;
    the engine agrees with DOP853 restarted at each sample and kink to 5e-10.
    """
    _, m = _paper()
    errs = _rk4_errors(m, 0.05, 10.0)
    assert errs[2] < 1e-6 and errs[2] < errs[0] / 20


# (seed, delta_u) -> events, |x_e(1000)|, times of the first, middle and last event: the
# engine of commit bddb9a6 (before its hot path was compiled), paper-uniform, event_tol default
PINNED = {
    (1, 0.01): (10359, 0.014968847251210388, 0.0002106261736628864, 1.6493852969382443,
                985.1367874667988),
    (2, 0.1): (1270, 0.2589984338334013, 0.0005579982193635343, 1.2892543280831616,
               153.31573100817138),
    (3, 2.0): (84, 2.8299691341084423, 0.02281167932041731, 1.9035672249526467,
               21.65887784342762),
    (4, 3.0): (116, 4.640464324019453, 0.011169253654685159, 2.698513115135507,
               571.4295809331869),
}  # fmt: skip


@pytest.mark.parametrize(("seed", "delta"), sorted(PINNED))
def test_compiled_engine_matches_the_pinned_python_engine(seed: int, delta: float) -> None:
    """Same events, event times within the event tolerance, |x_e(1000)| to 1e-8."""
    n_ev, xe, t_first, t_mid, t_last = PINNED[(seed, delta)]
    sc = ea.load_scenario("paper-uniform")
    g, m = sc.digraph(), sc.model()
    x0, v0 = sc.with_overrides({"initial.seed": seed}).initial_state()
    r = integrate_events(
        g, m, make_quantizer("uniform", delta), x0, v0, alpha=ALPHA, beta=BETA, t_save=[1000.0]
    )
    assert r.status == "ok" and r.n_events == n_ev
    assert r.x_e_norm(g.tails, g.heads)[-1] == pytest.approx(xe, rel=1e-8)
    times = r.events["time"]
    got = [times[0], times[times.size // 2], times[-1]]
    np.testing.assert_allclose(got, [t_first, t_mid, t_last], rtol=1e-9, atol=1e-10)


# ------------------------------------------------------------------ 5. Zeno
def _twisting_time(x: float, v: float, a: float, b: float, pieces: int = 400) -> float:
    """Finite convergence time of x'' = -a sign(x) - b sign(x'), a > b > 0, solved piecewise."""
    t = 0.0
    for _ in range(pieces):
        acc = -a * math.copysign(1.0, x) - b * math.copysign(1.0, v)
        if x * v > 0 or v == 0.0:  # moving away from x = 0: decelerate to v = 0
            s = -v / acc
            x, v = x + v * s + 0.5 * acc * s * s, 0.0
            t += s
            v = math.copysign(1e-300, -x)  # from now on moving back towards 0
        else:  # moving towards 0: reach x = 0
            s = (-v + math.copysign(math.sqrt(v * v - 2.0 * acc * x), v)) / acc
            x, v = math.copysign(1e-300, v), v + acc * s
            t += s
    return t


def test_zeno_twisting_stops() -> None:
    """Two agents, alpha = 2, beta = 1, delta = 1: near 0, v_e' = -sign(x_e) - sign(v_e)/2.

    This is the twisting algorithm: it reaches the origin at a finite time T* with infinitely
    many switches. The engine must stop with status "zeno" just before T*, not hang.
    """
    T_star = _twisting_time(0.5, 0.1, 1.0, 0.5)
    r = integrate_events(
        PAIR, DI1, UNIFORM1, [[0.5], [0.0]], [[0.1], [0.0]], alpha=2.0, beta=1.0, t_save=[10.0]
    )
    assert r.status == "zeno"
    assert T_star - 1e-3 < r.stop_time <= T_star + 1e-9
    assert np.all(np.isnan(r.x))
    assert r.counts["slide_start"] == 0  # v_e = 0 is crossed, not slid on (a > b)


def test_logarithmic_burst_through_zero_is_not_zeno() -> None:
    """A logarithmic channel crossing 0 is a finite burst, not a Zeno point.

    paper-uniform with the logarithmic quantizer, delta_l = 3: near t = 37.442 s the position
    channel x_e5[0] passes the cells e^{-6}, e^{-9}, ..., e^{-15} and the fine zone, each
    crossing toggling the slides of coupled velocity channels at the same instant. The
    detector counted events, so these bursts (several events per switching point, intervals
    shrinking by e^{-3}) stopped the run as "zeno" at 37.44 s; it counts switching instants
    now, and the run passes the point (one channel crosses about ln(1/r_0)/delta cells, so
    the burst is finite). At t = 20.849 s two velocity channels tied by the cycle
    (v_e4 = -v_e5 while e1, e2 slide) reach their bounds together with a third; the greedy
    resolution may return the state it started from, which now leads to the exhaustive one.
    """
    g, m = _paper()
    q = make_quantizer("logarithmic", 3.0)
    r = integrate_events(g, m, q, X0, V0, alpha=ALPHA, beta=BETA, t_save=[20.0, 40.0, 60.0])
    assert r.status == "ok", r.message
    burst = r.events[(r.events["time"] > 37.40) & (r.events["time"] < 37.45)]
    assert burst.size >= 20  # the burst that used to be taken for an accumulation point
    assert np.all(np.isfinite(r.x))


# ------------------------------------------------------------------ 6. logarithmic
def test_logarithmic_agrees_with_rk4() -> None:
    """paper-logarithmic over 1 s: RK4 at dt -> 0 approaches the engine (error O(dt))."""
    sc = ea.load_scenario("paper-logarithmic")
    g, m, q = sc.digraph(), sc.model(), sc.make_quantizer()
    t_end = 1.0
    r = integrate_events(g, m, q, X0, V0, alpha=ALPHA, beta=BETA, t_save=[t_end])
    assert r.status == "ok" and r.counts["crossing"] > 10_000
    errs = []
    for dt in (1e-3, 2.5e-4, 6.25e-5):
        s = simulate_system(
            g, m, q, X0, V0, t_end=t_end, dt=dt, alpha=ALPHA, beta=BETA, save_every=10**6
        )
        errs.append(np.max(np.abs(s.final("x") - r.x[-1])))
    assert errs[2] < 2e-6
    assert errs[2] < errs[0] / 4
    # no channel slides on v_e = 0: q_l is continuous there (|q_l(a)| <= e^{delta/2} |a|)
    slides = r.events[r.events["kind"] == "slide_start"]
    assert np.all(slides["where"] != 0.0)


# ------------------------------------------------------------------ 7. hysteresis
def test_hysteretic_no_sliding_and_bound() -> None:
    """Hysteretic quantizer (delta = 1, eta = 1/4) on paper-uniform: no sliding, |q - a| <= 3/4."""
    g, m = _paper()
    hq = make_quantizer("hysteretic", 1.0, 0.25)
    ts = np.linspace(0.0, 60.0, 1201)
    r = integrate_events(g, m, hq, X0, V0, alpha=ALPHA, beta=BETA, t_save=ts)
    assert r.status == "ok"
    assert r.counts["slide_start"] == 0 and r.sliding_fraction == 0.0
    assert r.counts["crossing"] > 50
    xe = r.x[:, g.tails] - r.x[:, g.heads]
    ve = r.v[:, g.tails] - r.v[:, g.heads]
    err = np.maximum(np.abs(r.qx - xe).max(), np.abs(r.qv - ve).max())
    assert err <= hq.abs_bound * (1 + 1e-12)
    assert err > 0.5  # beyond the mid-rise bound delta/2: the hysteresis is at work
    # the numpy reference map, fed the states at the save times, keeps the levels in its band
    lev, _ = hq.update(ve[0], hq.initial_state(ve[0]))
    assert np.all(np.abs(lev - ve[0]) <= hq.abs_bound)


def test_hysteretic_reference_map() -> None:
    hq = make_quantizer("hysteretic", 1.0, 0.25)
    k = hq.initial_state([0.3])
    path = [0.3, 1.1, 1.3, 0.8, 0.3, -0.3]
    levels = []
    for a in path:
        lev, k = hq.update([a], k)
        levels.append(float(lev[0]))
    # band of level 0.5 is [-0.25, 1.25]; of level 1.5 it is [0.75, 2.25]
    assert levels == [0.5, 0.5, 1.5, 1.5, 0.5, -0.5]


# ------------------------------------------------------------------ 8. batch
def test_batch_equals_loop() -> None:
    g, m = _paper()
    q = make_quantizer("uniform", 0.5)
    rng = np.random.default_rng(7)
    X, V = rng.uniform(-3, 3, (3, 5, 3)), rng.uniform(-3, 3, (3, 5, 3))
    kw = {"alpha": ALPHA, "beta": BETA, "t_save": [1.0, 5.0, 10.0]}
    batch = integrate_events_batch(g, m, q, X, V, **kw)
    for b, rb in enumerate(batch):
        rs = integrate_events(g, m, q, X[b], V[b], **kw)
        assert isinstance(rb, EventRun)
        assert np.array_equal(rb.x, rs.x) and np.array_equal(rb.v, rs.v)
        assert np.array_equal(rb.events, rs.events) and rb.status == rs.status


def test_bad_input_messages() -> None:
    g, m = _paper()
    q = make_quantizer("uniform", 1.0)
    with pytest.raises(ea.ConfigError, match=r"x0: expected a finite array of shape \(5, 3\)"):
        integrate_events(g, m, q, X0[:2], V0, alpha=1.0, beta=1.0, t_save=[1.0])
    with pytest.raises(ea.ConfigError, match="t_save"):
        integrate_events(g, m, q, X0, V0, alpha=1.0, beta=1.0, t_save=[2.0, 1.0])


# ------------------------------------------------------------------ user models
def user_damping(x: np.ndarray, v: np.ndarray, t: float, a: float = 0.0) -> np.ndarray:
    """A user model ``f = a v`` (resolved as ``"tests.test_events:user_damping"``)."""
    return a * v


def test_user_model_dop853_matches_exact_linear() -> None:
    """A user f = -0.05 v goes through DOP853 with event location; the built-in linear model
    with A_v = -0.05 I is propagated exactly: same events (sliding included), same states."""
    g, _ = _paper()
    q = make_quantizer("uniform", 1.0)
    user = resolve_model("tests.test_events:user_damping", {"a": -0.05}, 3)
    lin = resolve_model("linear", {f"Av_{i}_{i}": -0.05 for i in (1, 2, 3)}, 3)
    kw = {"alpha": ALPHA, "beta": BETA, "t_save": [5.0, 20.0]}
    ru = integrate_events(g, user, q, X0, V0, **kw)
    rl = integrate_events(g, lin, q, X0, V0, **kw)
    assert ru.status == rl.status == "ok" and rl.counts["slide_start"] > 10
    assert np.array_equal(
        ru.events[["edge", "component", "variable", "kind"]],
        rl.events[["edge", "component", "variable", "kind"]],
    )
    np.testing.assert_allclose(ru.events["time"], rl.events["time"], rtol=0, atol=1e-7)
    np.testing.assert_allclose(ru.x, rl.x, rtol=0, atol=1e-7)
    np.testing.assert_allclose(ru.v, rl.v, rtol=0, atol=1e-7)


def test_logarithmic_passes_through_zero_in_succession_are_not_zeno() -> None:
    """The paper's logarithmic case, delta_l = 1, from initial.seed = 1: channels pass through 0
    one after another, each a finite burst of geometrically shrinking then growing intervals.
    The Zeno test took two such bursts for an accumulation (at t = 1.31 s, and at 2.44 s with
    the shrinking-within-the-last-block condition alone)."""
    sc = ea.load_scenario("paper-logarithmic").with_overrides(
        {"simulation.method": "events", "simulation.t_end": 60.0, "simulation.save_every": 100,
         "quantizer.delta": 1.0}
    )  # fmt: skip
    ds = ea.simulate(sc, seed=1).ds
    assert str(ds["status"].values) == "ok", str(ds["stop_reason"].values)
    assert ds["z_T_norm"].values[-1] < 1e-3 * ds["z_T_norm"].values[0]
