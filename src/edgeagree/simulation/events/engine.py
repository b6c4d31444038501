"""Event-driven integration of the quantized closed loop, Eq. (dyn1), in Filippov's sense.

Between events every quantized measurement is constant (or, on a sliding channel, the affine
Filippov equivalent value), so the loop is an affine ODE ``z' = A z + b`` (see
``edgeagree.simulation.events.system``). It is propagated by its Taylor series on steps with
``h ||A||_inf <= 1``, truncated at degree ``K = 20`` (remainder below ``1/21! ~ 2e-20`` of the
state scale: exact to rounding), so the trajectory inside a step is a polynomial and every
switching function (a channel minus a cell bound, a Chua kink, an equivalent value minus the end
of its interval) is a polynomial in time whose first zero is bracketed on 8 subintervals (sign
change, or an interior minimum found from the derivative for tangential touches) and refined
by Brent's method to ``max(atol, rtol |t|)``. See ``docs/events.md``.
"""

from __future__ import annotations

import math
from collections import deque
from collections.abc import Callable

import numpy as np
from numpy.typing import ArrayLike, NDArray
from scipy.integrate import solve_ivp

from ..._validate import positive_number
from ...errors import ConfigError, interrupt_in
from ...graph import Digraph
from ...models import AgentModel
from ...quantizers import Quantizer
from ._roots import advance, scan_rows, switch_values
from .cells import CellGrid
from .modes import (
    CH_HI,
    CH_LO,
    EPS16,
    KINK_HI,
    KINK_LO,
    STEP_NORM,
    SUBINTERVALS,
    TAYLOR_DEGREE,
    Array,
    Mode,
    State,
    Stop,
)
from .resolution import Resolver
from .result import EVENT_DTYPE, EVENT_KINDS, EventRun
from .system import build_system

__all__ = ["integrate_events", "integrate_events_batch"]

#: zero-length steps at one switching point, resolved to no change, before the combinations
#: of the channels on their bounds are searched (``Resolver.resolve_exhaustive``)
STALL_RETRIES = 2


# --------------------------------------------------------------------------- main loop
def _check_times(t_save: ArrayLike) -> Array:
    t = np.asarray(t_save, dtype=np.float64).ravel()
    if t.size == 0 or not np.all(np.isfinite(t)) or t[0] < 0 or np.any(np.diff(t) < 0):
        raise ConfigError(
            f"expected a non-empty, finite, non-decreasing array of times >= 0, got {t_save!r}",
            field="t_save",
        )
    return t


def _grid_of(quantizer: Quantizer, log_floor: float) -> CellGrid:
    if quantizer.kind == "logarithmic" and not (
        isinstance(log_floor, int | float)
        and not isinstance(log_floor, bool)
        and math.isfinite(log_floor)
        and 0.0 < log_floor < 1.0
        and math.floor(math.log(log_floor) / quantizer.delta) > -(2**31)
    ):
        raise ConfigError(
            f"expected a number with 0 < log_floor < 1 (the radius below which the logarithmic "
            f"map is replaced by q(a) = a; default 1e-6), got {log_floor!r}; lower it for a "
            "smaller error, raise it for fewer events",
            field="log_floor",
        )
    if quantizer.kind == "hysteretic":
        return CellGrid("hysteretic", quantizer.delta, quantizer.eta)
    return CellGrid(quantizer.kind, quantizer.delta, 0.0, log_floor)


def _states(name: str, a: ArrayLike, N: int, dim: int) -> Array:
    arr = np.asarray(a, dtype=np.float64)
    if arr.shape != (N, dim) or not np.all(np.isfinite(arr)):
        raise ConfigError(
            f"expected a finite array of shape ({N}, {dim}), got shape {arr.shape}", field=name
        )
    return arr


def integrate_events(
    graph: Digraph,
    model: AgentModel,
    quantizer: Quantizer,
    x0: ArrayLike,
    v0: ArrayLike,
    *,
    alpha: float,
    beta: float,
    t_save: ArrayLike,
    event_tol: tuple[float, float] = (1e-10, 1e-12),
    sample_period: float | None = None,
    max_events: int = 10_000_000,
    zeno_window: tuple[int, float] = (10, 0.25),
    max_state: float = 1e8,
    log_floor: float = 1e-6,
    progress: Callable[[float], None] | None = None,
    should_stop: Callable[[], bool] | None = None,
) -> EventRun:
    """Integrate Eq. (dyn1) exactly between events, in Filippov's sense across them.

    Parameters
    ----------
    graph : Digraph
        Edges ``e_k = (j, i)``; the head ``i`` measures ``x_j - x_i`` (Sec. 2).
    model : AgentModel
        Double integrator, Chua or linear (propagated exactly), or a user model
        (``module:function``, integrated by DOP853 with event location); see Notes.
    quantizer : Quantizer
        Uniform, mid-tread, logarithmic, none (from ``edgeagree.quantizers.make_quantizer``)
        or hysteretic (all from ``edgeagree.quantizers.make_quantizer``).
    x0, v0 : (N, dim) array_like of float
        Initial states.
    alpha, beta : float
        Gains of Eq. (quantizedpro) (the paper: ``alpha = sigma^2``, ``beta = sigma^3``).
    t_save : (S,) array_like of float
        Non-decreasing save times; the run ends at ``t_save[-1]``.
    event_tol : (float, float)
        ``(rtol, atol)``: each event time is located to ``max(atol, rtol |t|)``.
    sample_period : float, optional
        Sampled data: the measurements are taken and quantized at ``t = m h`` and held; no
        sliding can occur.
    max_events : int
        Event budget; exhausting it stops the run with status ``"interrupted"``.
    zeno_window : (int, float)
        ``(n, rho)``: the run stops with status ``"zeno"`` when four consecutive blocks of
        ``n`` switching instants each last at most ``rho`` times the previous block and the
        intervals still shrink within the last one (its second half no longer than its first:
        switching times accumulating geometrically; the message estimates the accumulation
        point), or when more than ``4 n`` events fall on one instant. Events within the event
        tolerance of each other are one instant (a crossing and the slide starts and ends it
        causes). ``n = 0`` disables both tests. For the
        logarithmic quantizer ``n`` is raised to twice the number of cells above the fine zone
        (``2 (-k_0 + 1)``), since a channel crossing 0 makes a finite burst of that many shrinking
        intervals.
    max_state : float
        A state entry above this in magnitude stops the run with status ``"diverged"``.
    log_floor : float
        Logarithmic quantizer only, ``0 < log_floor < 1``: below ``|a| < r_0`` the map is
        replaced by ``q(a) = a`` (the cells accumulate at ``0``), where
        ``r_0 = exp(k_0 delta)``, ``k_0 = floor(ln(log_floor) / delta)``, so
        ``log_floor e^{-delta} < r_0 <= log_floor`` (a cell bound of the map). Outside the fine
        zone the map is ``edgeagree.quantizers``' (that of the fixed-step engines, which apply
        it down to the smallest subnormal); inside, ``|q(a) - q_l(a)| <= rel_bound |a| <
        rel_bound r_0`` per channel, so each agent's input differs from the exact map's by at
        most ``(alpha + beta) rel_bound r_0`` times its weighted in-degree. A channel
        crossing 0 passes about ``ln(1 / r_0) / delta`` cells on each side.
    progress : callable, optional
        Called with the finished fraction of ``[0, t_save[-1]]`` about every 1 %.
    should_stop : callable, optional
        Polled every 64 steps; returning True stops with status ``"interrupted"``.

    Returns
    -------
    EventRun
        States at ``t_save`` (they are the exact trajectory evaluated there, whatever the
        event times), the event log, counts and sliding fractions.

    Raises
    ------
    KeyboardInterrupt
        On Ctrl-C, also where it lands in a compiled kernel (which numba would report as a
        ``SystemError``, see [interrupt_in][edgeagree.errors.interrupt_in]).

    Notes
    -----
    Between events the loop is affine, $\\dot z = A z + b$, and is propagated by its Taylor
    series on steps with $h \\|A\\|_\\infty \\le 1$ (degree 20: exact to rounding). On a
    sliding set $S$ of velocity channels the quantized values are Filippov's equivalent
    values $q_S = m + M^+ (r(z) - M m)$, $M = -\\beta (L_e)_{S,S}$ per component (the edge
    Laplacian $L_e = E^T E_\\odot^w$ of Eq. (1)), $m$ the interval midpoints: the
    minimum-norm deviation from the midpoints. The edge states on $S$ are unique; the common
    motion of a cycle of sliding edges (the null space of $M$) is a selection.

    Examples
    --------
    >>> from edgeagree.models import resolve_model
    >>> from edgeagree.quantizers import make_quantizer
    >>> g = Digraph.from_edges([(0, 1)])
    >>> r = integrate_events(g, resolve_model("double-integrator", {}, 1),
    ...                      make_quantizer("uniform", 1.0), [[0.0], [2.9]], [[1.2], [0.0]],
    ...                      alpha=0.5, beta=1.0, t_save=[10.0])
    >>> r.status, round(float(r.x[-1, 0, 0] - r.x[-1, 1, 0]), 9)
    ('ok', 0.333333333)
    """
    rtol, atol = (float(e) for e in event_tol)
    max_state = positive_number("max_state", max_state)  # finite: the scans assume it
    ts = _check_times(t_save)
    N, d = graph.num_nodes, model.dim
    X = _states("x0", x0, N, d)
    V = _states("v0", v0, N, d)
    sys_ = build_system(graph, model, float(alpha), float(beta))
    grid = _grid_of(quantizer, log_floor)
    hyst = quantizer if quantizer.kind == "hysteretic" else None
    h_s = None if sample_period is None else float(sample_period)
    if h_s is not None and not (math.isfinite(h_s) and h_s > 0):
        raise ConfigError(
            f"expected a positive period, got {sample_period!r}", field="sample_period"
        )
    eng = Resolver(sys_, grid, h_s is not None, hyst, quantizer, rtol, atol)
    eng.user = model if model.code < 0 else None
    loop = _Loop(
        eng,
        np.concatenate([X.ravel(), V.ravel()]),
        ts,
        h_s,
        max_events,
        zeno_window,
        max_state,
        progress,
        should_stop,
    )
    try:
        return loop.run()
    except SystemError as exc:
        # Ctrl-C while numba boxed a kernel's result (see errors.interrupt_in): the interrupt
        # it is, as anywhere else in the loop
        interrupt = interrupt_in(exc)
        if interrupt is None:
            raise
        raise interrupt.with_traceback(None) from None


class _Loop:
    def __init__(
        self,
        eng: Resolver,
        z0: Array,
        ts: Array,
        h_s: float | None,
        max_events: int,
        zeno_window: tuple[int, float],
        max_state: float,
        progress: Callable[[float], None] | None,
        should_stop: Callable[[], bool] | None,
    ) -> None:
        self.eng = eng
        self.z = z0
        self.ts = ts
        self.h_s = h_s
        self.max_events = max_events
        self.zeno_n, self.zeno_ratio = int(zeno_window[0]), float(zeno_window[1])
        grid = eng.grid
        if grid.kind == "logarithmic" and self.zeno_n > 0:
            # a channel crossing 0 passes its ~ln(1/r_0)/delta cells above the fine zone on
            # each side with geometrically shrinking, then growing, intervals: a finite burst
            # of twice that many instants, not Zeno
            burst = 2 * (math.ceil(-grid.k0 * 1.0) + 1)
            self.zeno_n = max(self.zeno_n, burst)
        self.recent: deque[float] = deque(maxlen=4 * max(self.zeno_n, 1) + 1)
        self.max_state = max_state
        self.progress = progress
        self.should_stop = should_stop
        sys_ = eng.sys
        S, L, d = ts.size, sys_.L, sys_.dim
        self.out_z = np.full((S, sys_.n), np.nan)
        self.out_q = np.full((S, 2 * L * d), np.nan)
        self.slide_time = np.zeros(2 * L * d)
        self.any_slide = 0.0
        self.steps = 0
        self.n_events = 0
        self.idle = 0
        self.at_instant = 0
        self.plus, self.minus = _channel_ends(sys_.C)
        # the fast path of a plain crossing (see _plain): built-in models, continuous
        # measurement, a grid with bounds (not "none")
        self.fast = (
            eng.user is None and not eng.sampled and grid.kind != "none" and self.plus.size > 0
        )

    def _save(self, i: int, mode: Mode) -> None:
        self.out_z[i] = self.z
        self.out_q[i] = self.eng.qvals(mode, self.z, float(self.ts[i]))

    def run(self) -> EventRun:
        eng, ts = self.eng, self.ts
        t = 0.0
        st = eng.initial(self.z)
        st = eng.resolve(
            st,
            self.z,
            t,
            *self._on_bounds(st, eng.cache.get(eng.sys, eng.grid, st, eng.sampled), t, None),
        )
        mode = eng.cache.get(eng.sys, eng.grid, st, eng.sampled)
        i_save = 0
        while i_save < ts.size and ts[i_save] <= 0.0:
            self._save(i_save, mode)
            i_save += 1
        next_sample = self.h_s if self.h_s is not None else math.inf
        status, message = "ok", ""
        t_end = float(ts[-1])
        next_report = 0.01
        depart = self._departing(mode, self.z, t)
        tols = np.array([eng.rtol, eng.atol, EPS16, self.max_state])
        sliding = bool(st.sliding.any())  # kept with `mode` (the sliding set is in its key)
        try:
            while i_save < ts.size:
                self.steps += 1
                if self.should_stop is not None and self.steps % 64 == 0 and self.should_stop():
                    raise Stop("interrupted", "should_stop() returned True")
                stop = min(float(ts[i_save]), next_sample)
                h = min(STEP_NORM / max(mode.norm, 1e-300), stop - t)
                if eng.user is None:
                    assert mode.csr is not None and mode.g_pairs is not None
                    assert mode.g_csr is not None
                    g_ptr, g_col, g_val = mode.g_csr
                    s, row, z_new, within, n_near = advance(
                        *mode.csr,
                        mode.b,
                        self.z,
                        mode.G,
                        mode.g0,
                        mode.kind,
                        *mode.g_pairs,
                        g_ptr,
                        g_col,
                        g_val,
                        TAYLOR_DEGREE,
                        h,
                        depart,
                        SUBINTERVALS,
                        t,
                        tols,
                    )
                    hit = (s, row) if row >= 0 else None
                else:
                    s, z_new, hit = self._user_step(mode, t, h, depart)
                    within, n_near = bool(np.all(np.abs(z_new) <= self.max_state)), -1
                if sliding:
                    self._account(st, s)
                t_new = stop if hit is None and h == stop - t else t + s
                self.z = z_new
                if not within:
                    raise Stop("diverged", f"a state entry exceeded max_state = {self.max_state:g}")
                t = t_new
                changed = False
                plain = None
                if hit is not None and self.fast and self.idle < STALL_RETRIES and not sliding:
                    plain = self._plain(st, mode, t, hit[1], n_near)
                if plain is not None:
                    mode, depart = plain
                elif hit is not None:
                    hits, kinks = self._on_bounds(st, mode, t, hit[1])
                    n0 = len(eng.log)
                    if self.idle >= STALL_RETRIES and hits:
                        # the same switching point resolved to no change again: the greedy
                        # choice found no consistent set; search the combinations
                        st = eng.resolve_exhaustive(st, self.z, t, hits)
                    else:
                        st = eng.resolve(st, self.z, t, hits, kinks)
                    self._count_events(len(eng.log) - n0, t)
                    changed = True
                    # a switching point that changes nothing (a touch) must not recur forever
                    self.idle = 0 if len(eng.log) > n0 or s > eng.xtol(t) else self.idle + 1
                    if self.idle > 1000:
                        raise Stop("zeno", f"the event logic stalls at t = {t:.17g}")
                if hit is None and t == next_sample:
                    assert self.h_s is not None
                    eng.sample(st, self.z, t)
                    self._count_events(1, t)
                    k = round(t / self.h_s) + 1
                    next_sample = k * self.h_s
                    changed = True
                if changed:
                    self.z = eng.project(st, self.z)
                    mode, depart = self._relocate(
                        st, eng.cache.get(eng.sys, eng.grid, st, eng.sampled), t
                    )
                    sliding = bool(st.sliding.any())
                elif depart.any():
                    depart = np.zeros(depart.size, dtype=bool)
                while i_save < ts.size and hit is None and t >= ts[i_save]:
                    self._save(i_save, mode)
                    i_save += 1
                if self.progress is not None and t >= next_report * t_end:
                    self.progress(t / t_end)
                    next_report = math.floor(100 * t / t_end + 1) / 100
        except Stop as stop_exc:
            status, message = stop_exc.status, stop_exc.message
        return self._result(status, message, t)

    def _plain(
        self, st: State, mode: Mode, t: float, row: int, n_near: int
    ) -> tuple[Mode, NDArray[np.bool_]] | None:
        """The common switching point, decided without the general resolution: one channel
        on its bound (row ``row``), no other row within tolerance, no sliding set, and the
        channel crosses into its neighbouring cell.

        The decisions and the mode cache's calls are those of
        [resolve][edgeagree.simulation.events.resolution.Resolver.resolve] for this case (so
        the result is the same bit for bit): a position channel crosses where its velocity
        channel points through the bound, a velocity channel of a non-sliding grid where its
        rate does; a velocity channel of a sliding grid crosses up when the rate in the cell
        above is positive, down when the rate in the cell below is negative. Anything else (a
        touch, a sliding candidate, a tie with another row, a kink) returns None, and the
        caller resolves it in full; nothing has been changed then but the cache's entries.
        Returns the new mode and the rows that start on their bound.
        """
        eng = self.eng
        grid, z = eng.grid, self.z
        kind = int(mode.kind[row])
        if n_near != 1 or kind > CH_HI:
            return None
        ch, at_hi = int(mode.index[row]), kind == CH_HI
        cell = (int(st.s[ch]), int(st.k[ch]))
        other = grid.step(*cell, up=at_hi)
        Ld = eng.sys.L * eng.sys.dim
        if ch < Ld or not grid.slides:
            if ch < Ld:  # the velocity channel: (C z)[ch + Ld], two entries +-1 (exact)
                r = float(z[self.plus[ch + Ld]] - z[self.minus[ch + Ld]])
            else:
                rz = mode.A @ z + mode.b
                r = float(rz[self.plus[ch]] - rz[self.minus[ch]])
            if r == 0.0 or (r > 0.0) != at_hi:
                return None
        else:
            st.s[ch], st.k[ch] = other
            m_other = eng.cache.get(eng.sys, grid, st, eng.sampled)
            st.s[ch], st.k[ch] = cell
            if not at_hi:  # as _cross_one: the cell below, then the one above
                eng.cache.get(eng.sys, grid, st, eng.sampled)
            lo_mode, hi_mode = (mode, m_other) if at_hi else (m_other, mode)
            j, i = self.plus[ch], self.minus[ch]
            rz = hi_mode.A @ z + hi_mode.b
            r_hi = float(rz[j] - rz[i])
            rz = lo_mode.A @ z + lo_mode.b
            r_lo = float(rz[j] - rz[i])
            # r_hi > 0: into the cell above; r_lo < 0: into the one below; the crossing is
            # the move into `other` (the cell above when at_hi)
            if not ((r_hi > 0.0) if at_hi else (not r_hi > 0.0 and r_lo < 0.0)):
                return None
        new = other
        st.s[ch], st.k[ch] = new
        eng._log(t, ch, "crossing", grid.bounds(*cell)[1 if at_hi else 0])
        self._count_events(1, t)
        self.idle = 0
        mode = eng.cache.get(eng.sys, grid, st, eng.sampled)
        near, _, n_over = scan_rows(*_sparse(mode), z, eng.xtol(t), EPS16, mode.kind, -1)
        if n_over:
            return self._relocate(st, mode, t)
        return mode, near

    def _user_step(
        self, mode: Mode, t: float, h: float, depart: NDArray[np.bool_]
    ) -> tuple[float, Array, tuple[float, int] | None]:
        """One step of a user model: DOP853 with the first switching zero as terminal event.

        Rows leaving their bound at the start of the step are left out of the event for this
        step (at most ``1 / ||A||`` long; they are back in the next one).
        """
        eng = self.eng
        keep = ~depart

        def rhs(tt: float, zz: Array) -> Array:
            return eng.rate(mode, zz, tt)

        def first(tt: float, zz: Array) -> float:
            g = eng.gvals(mode, zz, tt)[keep]
            return float(g.min()) if g.size else 1.0

        first.terminal = True  # type: ignore[attr-defined]
        first.direction = -1  # type: ignore[attr-defined]
        sol = solve_ivp(
            rhs,
            (t, t + h),
            self.z,
            method="DOP853",
            events=first,
            rtol=max(eng.rtol, 1e-12),
            atol=max(eng.atol, 1e-14),
        )
        if sol.status < 0:
            raise Stop("diverged", f"DOP853 failed at t = {t:.17g}: {sol.message}")
        if sol.t_events[0].size:
            te = float(sol.t_events[0][0])
            z_new = np.asarray(sol.y_events[0][0], dtype=np.float64)
            g = eng.gvals(mode, z_new, te)
            g[~keep] = np.inf
            return te - t, z_new, (te - t, int(np.argmin(g)))
        return h, np.asarray(sol.y[:, -1], dtype=np.float64), None

    def _relocate(self, st: State, mode: Mode, t: float) -> tuple[Mode, NDArray[np.bool_]]:
        """Channels found beyond a bound of their cell (crossings closer together than the
        event tolerance, e.g. logarithmic cells near 0) are moved to the cell of their value.

        Returns the mode and the rows that start on their bound (leaving it)."""
        eng = self.eng
        g, tol = self._g_tol(mode, self.z, t)
        over = np.flatnonzero(g < -tol)
        chans = {int(mode.index[r]) for r in over if mode.kind[r] in (CH_LO, CH_HI)}
        if not chans:
            return mode, g <= tol
        y = eng.sys.C @ self.z
        for ch in chans:
            cell = (int(st.s[ch]), int(st.k[ch]))
            new = eng.grid.locate(float(y[ch]))
            if eng.grid.kind == "hysteretic":  # step band by band until inside
                up = float(y[ch]) > eng.grid.bounds(*cell)[1]
                new = cell
                while not (eng.grid.bounds(*new)[0] < y[ch] < eng.grid.bounds(*new)[1]):
                    new = eng.grid.step(*new, up=up)
            st.s[ch], st.k[ch] = new
            eng._log(t, ch, "crossing", math.nan)
        self._count_events(len(chans), t)
        mode = eng.cache.get(eng.sys, eng.grid, st, eng.sampled)
        return mode, self._departing(mode, self.z, t)

    def _departing(self, mode: Mode, z: Array, t: float) -> NDArray[np.bool_]:
        g, tol = self._g_tol(mode, z, t)
        return np.asarray(g <= tol, dtype=bool)

    def _g_tol(self, mode: Mode, z: Array, t: float) -> tuple[Array, Array]:
        """The switching functions at ``z`` and the tolerance within which a row counts as
        on its bound: ``4 |g'| xtol(t) + EPS16 (|g0| + |G| |z|)``."""
        eng = self.eng
        if eng.user is None:
            return switch_values(*_sparse(mode), z, eng.xtol(t), EPS16)
        g = eng.gvals(mode, z, t)
        rate = np.abs(mode.G @ eng.rate(mode, z, t))
        scale = np.abs(mode.g0) + np.abs(mode.G) @ np.abs(z)
        tol: Array = 4.0 * rate * eng.xtol(t) + EPS16 * scale
        return g, tol

    def _on_bounds(
        self, st: State, mode: Mode, t: float, row: int | None
    ) -> tuple[dict[int, bool], dict[int, bool]]:
        g, tol = self._g_tol(mode, self.z, t)
        near = g <= tol
        if row is not None:
            near[row] = True
        hits: dict[int, bool] = {}
        kinks: dict[int, bool] = {}
        for r in np.flatnonzero(near):
            kind, idx = int(mode.kind[r]), int(mode.index[r])
            if kind in (CH_LO, CH_HI):
                hits[idx] = kind == CH_HI
            elif kind in (KINK_LO, KINK_HI):
                kinks[idx] = kind == KINK_HI
        return hits, kinks

    def _account(self, st: State, s: float) -> None:
        self.slide_time[st.sliding] += s
        self.any_slide += s

    def _count_events(self, n: int, t: float) -> None:
        self.n_events += n
        # the Zeno test is on switching *instants*: the events of one switching point (a
        # crossing with the slide starts and ends it causes, or steps closer than the event
        # tolerance) count once, else a finite burst of such points looks geometric
        if self.recent and t - self.recent[-1] <= self.eng.xtol(t):
            self.at_instant += n
        else:
            self.recent.append(t)
            self.at_instant = n
        if self.n_events >= self.max_events:
            raise Stop(
                "interrupted",
                f"max_events = {self.max_events} reached at t = {t:.17g}; raise max_events "
                "(the run is not Zeno unless the zeno_window test says so)",
            )
        n = self.zeno_n
        if n > 0 and self.at_instant > 4 * n:
            raise Stop(
                "zeno", f"{4 * n} events at one instant t = {t:.17g}: the event logic stalls"
            )
        if n <= 0 or len(self.recent) < 4 * n + 1:
            return
        tt = self.recent
        r = self.zeno_ratio
        spans = [tt[n] - tt[0], tt[2 * n] - tt[n]]
        if not spans[1] <= r * spans[0]:
            return  # (the usual case: decided on the first two blocks)
        spans += [tt[3 * n] - tt[2 * n], tt[4 * n] - tt[3 * n]]
        mid = 3 * n + n // 2
        if all(spans[b + 1] <= r * spans[b] for b in range(3)) and (
            tt[4 * n] - tt[mid] <= tt[mid] - tt[3 * n]
        ):
            # (the second condition: still shrinking inside the last block; a channel of the
            # logarithmic map passing through 0 makes a burst whose intervals shrink towards
            # the fine zone and grow after it: finite, and not an accumulation)
            rho = spans[3] / spans[2] if spans[2] > 0 else 0.0
            t_acc = t + spans[3] * rho / (1.0 - rho) if rho < 1 else t
            raise Stop(
                "zeno",
                f"switching times accumulate (a Zeno point: infinitely many switches in "
                f"finite time, which the Filippov solution cannot pass event by event; a "
                f"hysteretic quantizer or sample_period removes it): four blocks of {n} "
                f"switching instants each shrink by "
                f"<= {r:g} (last ratio {rho:.3g}); stopped at t = {t:.17g}, accumulation point "
                f"estimated at t = {t_acc:.17g}",
            )

    def _result(self, status: str, message: str, t: float) -> EventRun:
        sys_ = self.eng.sys
        N, L, d = sys_.N, sys_.L, sys_.dim
        S = self.ts.size
        x = self.out_z[:, : N * d].reshape(S, N, d)
        v = self.out_z[:, N * d :].reshape(S, N, d)
        qx = self.out_q[:, : L * d].reshape(S, L, d)
        qv = self.out_q[:, L * d :].reshape(S, L, d)
        ev = np.array(self.eng.log, dtype=EVENT_DTYPE)
        counts = {k: int(np.count_nonzero(ev["kind"] == k)) for k in EVENT_KINDS}
        span = t if t > 0 else 1.0
        return EventRun(
            t=self.ts.copy(),
            x=x,
            v=v,
            qx=qx,
            qv=qv,
            status=status,
            stop_time=float(t),
            message=message,
            events=ev,
            counts=counts,
            sliding_fraction=self.any_slide / span,
            channel_sliding=(self.slide_time[L * d :] / span).reshape(L, d),
            steps=self.steps,
        )


def _sparse(
    mode: Mode,
) -> tuple[
    NDArray[np.int64],
    NDArray[np.int64],
    Array,
    Array,
    NDArray[np.int64],
    NDArray[np.int64],
    Array,
    Array,
]:
    """``A``, ``b``, ``G`` and ``g0`` of ``mode`` as `switch_values` and `scan_rows` take
    them (``A`` and ``G`` in compressed rows)."""
    assert mode.csr is not None and mode.g_csr is not None
    (a_ptr, a_col, a_val), (g_ptr, g_col, g_val) = mode.csr, mode.g_csr
    return a_ptr, a_col, a_val, mode.b, g_ptr, g_col, g_val, mode.g0


def _channel_ends(C: Array) -> tuple[NDArray[np.int64], NDArray[np.int64]]:
    """The columns of the ``+1`` and ``-1`` entries of each row of ``C`` (empty unless every
    row is ``z_j - z_i``)."""
    plus = np.argmax(C == 1.0, axis=1)
    minus = np.argmax(C == -1.0, axis=1)
    if not (np.all(np.count_nonzero(C, axis=1) == 2) and np.all(C.sum(axis=1) == 0.0)):
        return np.zeros(0, dtype=np.int64), np.zeros(0, dtype=np.int64)
    return plus.astype(np.int64), minus.astype(np.int64)


def integrate_events_batch(
    graph: Digraph,
    model: AgentModel,
    quantizer: Quantizer,
    x0: ArrayLike,
    v0: ArrayLike,
    **kwargs: object,
) -> tuple[EventRun, ...]:
    """[integrate_events][edgeagree.simulation.events.engine.integrate_events] per initial state.

    Parameters
    ----------
    x0, v0 : (B, N, dim) array_like of float
    **kwargs
        Passed on unchanged (``alpha``, ``beta``, ``t_save`` are required).

    Returns
    -------
    tuple of EventRun, length B
        Each run is a pure function of its inputs, so the batch equals a loop over single runs
        bit for bit (and may be split across processes in any order).
    """
    X = np.asarray(x0, dtype=np.float64)
    V = np.asarray(v0, dtype=np.float64)
    if X.ndim != 3 or X.shape != V.shape:
        raise ConfigError(
            f"expected x0 and v0 of the same shape (B, N, dim), got {X.shape} and {V.shape}",
            field="x0",
        )
    return tuple(
        integrate_events(graph, model, quantizer, X[b], V[b], **kwargs)  # type: ignore[arg-type]
        for b in range(X.shape[0])
    )
