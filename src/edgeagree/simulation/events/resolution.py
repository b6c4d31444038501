"""Event resolution: what happens at a switching point (crossing, sliding, leaving a
surface), decided from the fields on both sides."""

from __future__ import annotations

import itertools
import math

import numpy as np

from ...models import AgentModel
from ...quantizers import Quantizer
from .cells import CellGrid
from .modes import Array, Mode, ModeCache, State, Stop, levels
from .system import LoopSystem

__all__ = [
    "Resolver",
    "side_cells",
]


# ---------------------------------------------------------------------- event resolution
def side_cells(grid: CellGrid, st: State, ch: int, at_hi: bool) -> None:
    """Record the cells on both sides of the boundary channel ``ch`` reached."""
    cell = (int(st.s[ch]), int(st.k[ch]))
    lo, hi, _ = grid.bounds(*cell)
    if at_hi:
        st.below[ch], st.above[ch], st.bnd[ch] = cell, grid.step(*cell, up=True), hi
    else:
        st.below[ch], st.above[ch], st.bnd[ch] = grid.step(*cell, up=False), cell, lo


class Resolver:
    """Decides what happens at a switching point: a crossing, a slide, the end of a slide."""

    def __init__(
        self,
        sys_: LoopSystem,
        grid: CellGrid,
        sampled: bool,
        hyst: Quantizer | None,
        quantizer: Quantizer,
        rtol: float,
        atol: float,
    ) -> None:
        self.sys = sys_
        self.grid = grid
        self.sampled = sampled
        self.hyst = hyst
        self.quantizer = quantizer
        self.rtol, self.atol = rtol, atol
        self.log: list[tuple[float, int, int, str, str, float]] = []
        self.cache = ModeCache()
        self.user: AgentModel | None = None

    # --- the field, with a user model's f (zero for the built-in models, inside A and b)
    def _user_terms(self, mode: Mode, z: Array, t: float) -> tuple[Array, Array]:
        """``(P F(z), M^+ C_S F(z))``: the user ``f`` projected by the sliding constraints."""
        assert self.user is not None
        N, d, n = self.sys.N, self.sys.dim, self.sys.n
        F = np.zeros(n)
        F[N * d :] = self.user.f(z[: N * d].reshape(N, d), z[N * d :].reshape(N, d), t).ravel()
        if not mode.K_S.shape[0]:
            return F, np.zeros(0)
        kf = mode.K_S @ F
        return F - self.sys.B[:, np.flatnonzero(mode.sliding)] @ kf, kf

    def rate(self, mode: Mode, z: Array, t: float) -> Array:
        """``z'`` in this mode."""
        out = mode.A @ z + mode.b
        if self.user is not None:
            out = out + self._user_terms(mode, z, t)[0]
        return out

    def gvals(self, mode: Mode, z: Array, t: float) -> Array:
        """The switching functions at ``z``."""
        g = mode.G @ z + mode.g0
        if self.user is not None and mode.box_row.size:
            kf = self._user_terms(mode, z, t)[1]
            g[mode.box_row] -= kf
            g[mode.box_row + 1] += kf
        return g

    def qvals(self, mode: Mode, z: Array, t: float) -> Array:
        """The quantized channels (equivalent values on the sliding set) at ``z``."""
        q = mode.q_G @ z + mode.q_h
        if self.user is not None and mode.K_S.shape[0]:
            q[np.flatnonzero(mode.sliding)] -= self._user_terms(mode, z, t)[1]
        return q

    # --- bookkeeping
    def _ch_name(self, ch: int) -> tuple[int, int, str]:
        L, d = self.sys.L, self.sys.dim
        var = "x" if ch < L * d else "v"
        r = ch % (L * d)
        return r // d, r % d, var

    def _log(self, t: float, ch: int, kind: str, where: float) -> None:
        k, c, var = self._ch_name(ch)
        self.log.append((t, k, c, var, kind, where))

    def xtol(self, t: float) -> float:
        """The event tolerance at time ``t``: ``max(atol, rtol |t|)``."""
        return max(self.atol, self.rtol * abs(t))

    # --- the initial discrete state
    def initial(self, z: Array) -> State:
        """The state (cells, regions, sliding set) of the initial condition ``z``."""
        y = self.sys.C @ z
        m = y.size
        s = np.zeros(m, dtype=np.int64)
        k = np.zeros(m, dtype=np.int64)
        for ch in range(m):
            s[ch], k[ch] = self.grid.locate(float(y[ch]))
        regions = np.array(
            [
                self.sys.region_of(float(z[self.sys.N * self.sys.dim + i * self.sys.dim]))
                for i in range(self.sys.N)
            ],
            dtype=np.int64,
        )
        st = State(s, k, regions, np.zeros(m, dtype=bool))
        if self.sampled:
            self.sample(st, z, 0.0)
        return st

    def sample(self, st: State, z: Array, t: float) -> None:
        """Sampled data: measure and quantize at ``t`` and hold."""
        y = self.sys.C @ z
        if self.hyst is not None:
            if st.hyst_k is None:
                st.hyst_k = self.hyst.initial_state(y)
            st.held, st.hyst_k = self.hyst.update(y, st.hyst_k)
        else:
            assert isinstance(self.quantizer, Quantizer)
            st.held = self.quantizer(y)
        self.log.append((t, -1, -1, "", "sample", math.nan))

    # --- at an event
    def resolve(
        self, st: State, z: Array, t: float, hits: dict[int, bool], kinks: dict[int, bool]
    ) -> State:
        """New discrete state at a switching point (``hits``: channel -> at upper bound)."""
        L, d = self.sys.L, self.sys.dim
        y = self.sys.C @ z
        mode = self.cache.get(self.sys, self.grid, st, self.sampled)
        rate = self.sys.C @ self.rate(mode, z, t)
        vhits: dict[int, bool] = {}
        for ch, at_hi in hits.items():
            if ch < L * d or not self.grid.slides:
                r = float(rate[ch]) if ch >= L * d else float(y[ch + L * d])
                if (r > 0.0) == at_hi and r != 0.0:
                    cell = (int(st.s[ch]), int(st.k[ch]))
                    where = self.grid.bounds(*cell)[1 if at_hi else 0]
                    st.s[ch], st.k[ch] = self.grid.step(*cell, up=at_hi)
                    self._log(t, ch, "crossing", where)
            else:
                vhits[ch] = at_hi
        if vhits or st.sliding.any():
            self._slide(st, z, t, vhits)
        if kinks:
            mode = self.cache.get(self.sys, self.grid, st, self.sampled)
            dz = self.rate(mode, z, t)
            N = self.sys.N
            for i, at_hi in kinks.items():
                r = float(dz[N * d + i * d])
                if r != 0.0 and (r > 0.0) == at_hi:
                    st.regions[i] += 1 if at_hi else -1
                    where = 1.0 if int(st.regions[i]) == (2 if at_hi else 1) else -1.0
                    self.log.append((t, i, 0, "a", "kink", where))
        return st

    def _cross_one(self, st: State, z: Array, t: float, vhits: dict[int, bool]) -> bool:
        """One velocity channel on a boundary: decide from the two neighbouring fields.

        With the channel in the cell below, its rate ``r_-``; in the cell above, ``r_+``
        (both with the current sliding set's equivalent values, modes derived by a level
        change). ``r_+ > 0``: it moves up; ``r_- < 0``: down; ``r_- > 0 > r_+``: a sliding
        candidate, left to the greedy choice (False is returned). Where the sliding set is
        non-empty its box is re-checked by the caller's greedy loop as well.
        """
        ch, at_hi = next(iter(vhits.items()))
        cell = (int(st.s[ch]), int(st.k[ch]))
        other = self.grid.step(*cell, up=at_hi)
        below, above = (cell, other) if at_hi else (other, cell)
        rates = []
        for c in (below, above):
            st.s[ch], st.k[ch] = c
            mode = self.cache.get(self.sys, self.grid, st, self.sampled)
            rates.append(float(self.sys.C[ch] @ self.rate(mode, z, t)))
        st.s[ch], st.k[ch] = cell
        r_lo, r_hi = rates
        if r_hi > 0.0:
            new = above
        elif r_lo < 0.0:
            new = below
        elif r_lo == 0.0 and r_hi == 0.0:
            new = cell
        else:
            return False
        st.s[ch], st.k[ch] = new
        if new != cell:
            self._log(t, ch, "crossing", self.grid.bounds(*cell)[1 if at_hi else 0])
        if st.sliding.any():
            self._slide(st, z, t, {})
        return True

    def _slide(self, st: State, z: Array, t: float, vhits: dict[int, bool]) -> None:
        """Greedy choice of the sliding set among the velocity channels on a boundary."""
        was = st.sliding.copy()
        cells0 = {ch: (int(st.s[ch]), int(st.k[ch])) for ch in vhits}
        if len(vhits) == 1 and self._cross_one(st, z, t, vhits):
            return
        for ch, at_hi in vhits.items():
            side_cells(self.grid, st, ch, at_hi)
            st.sliding[ch] = True
            st.s[ch], st.k[ch] = st.above[ch]  # a sliding channel is filed under its upper cell
        while st.sliding.any():
            mode = self.cache.get(self.sys, self.grid, st, self.sampled)
            S = np.flatnonzero(st.sliding)
            q = self.qvals(mode, z, t)[S]
            dq = mode.q_G[S] @ self.rate(mode, z, t)  # (a user f's own rate is neglected here)
            worst, pick, up = -np.inf, -1, False
            for j, sc in enumerate(S):
                lo, hi = levels(self.grid, st, int(sc))
                tol = 1e-9 * (hi - lo)
                for score, going_up, moving in (
                    (q[j] - hi, True, dq[j] > 0),
                    (lo - q[j], False, dq[j] < 0),
                ):
                    if (score > tol or (score > -tol and moving)) and score > worst:
                        worst, pick, up = score, int(sc), going_up
            if pick < 0:
                break
            st.sliding[pick] = False
            st.s[pick], st.k[pick] = st.above[pick] if up else st.below[pick]
        for flipped in np.flatnonzero(st.sliding != was):
            kind = "slide_start" if st.sliding[flipped] else "slide_end"
            self._log(t, int(flipped), kind, st.bnd[int(flipped)])
        for ch in vhits:
            if not st.sliding[ch] and (int(st.s[ch]), int(st.k[ch])) != cells0[ch]:
                self._log(t, ch, "crossing", st.bnd[ch])

    def resolve_exhaustive(
        self, st: State, z: Array, t: float, hits: dict[int, bool], limit: int = 6
    ) -> State:
        """A consistent discrete state at a switching point where the greedy choice stalls.

        Several channels on their bounds at once (on a cycle of sliding edges two velocity
        channels are tied, ``v_{e4} = -v_{e5}``, and reach their bounds together) can make
        [resolve][edgeagree.simulation.events.resolution.Resolver.resolve] return the state
        it started from while the field points out of it. Here each channel in ``hits`` is
        put in the cell below, above or (a velocity channel of a sliding grid) on the surface,
        combinations with fewer sliding channels first, and the first *consistent* one is
        taken: every non-sliding channel's rate points into its cell (or is zero), every
        sliding channel's equivalent value lies in its interval. None consistent, or more than
        ``limit`` channels: ``Stop("zeno")`` naming the channels.
        """
        L, d = self.sys.L, self.sys.dim
        chans = sorted(hits)
        if len(chans) > limit:
            raise Stop(
                "zeno",
                f"{len(chans)} channels on their bounds at t = {t:.17g} and the event logic "
                "stalls; loosen simulation.event_tol or change the quantizer step",
            )
        was = st.sliding.copy()
        cells0 = {ch: (int(st.s[ch]), int(st.k[ch])) for ch in chans}
        for ch in chans:
            side_cells(self.grid, st, ch, hits[ch])
        options = [
            ("below", "above", "slide") if ch >= L * d and self.grid.slides else ("below", "above")
            for ch in chans
        ]
        combos = sorted(itertools.product(*options), key=lambda c: sum(o == "slide" for o in c))
        for combo in combos:
            for ch, o in zip(chans, combo, strict=True):
                st.sliding[ch] = o == "slide"
                st.s[ch], st.k[ch] = st.below[ch] if o == "below" else st.above[ch]
            if all(st.sliding[ch] == was[ch] for ch in chans) and all(
                (int(st.s[ch]), int(st.k[ch])) == cells0[ch] for ch in chans
            ):
                continue  # the state that stalled
            if self._consistent(st, z, t, chans):
                break
        else:
            names = ", ".join("{}_e{}[{}]".format(*reversed(self._ch_name(ch))) for ch in chans)
            raise Stop(
                "zeno",
                f"no consistent Filippov resolution of the channels {names} on their bounds at "
                f"t = {t:.17g}; the event logic stalls",
            )
        for ch in chans:
            if st.sliding[ch] != was[ch]:
                self._log(t, ch, "slide_start" if st.sliding[ch] else "slide_end", st.bnd[ch])
            elif not st.sliding[ch] and (int(st.s[ch]), int(st.k[ch])) != cells0[ch]:
                self._log(t, ch, "crossing", st.bnd[ch])
        return st

    def _consistent(self, st: State, z: Array, t: float, chans: list[int]) -> bool:
        """Whether the field of ``st`` keeps each channel of ``chans`` in its cell or box."""
        mode = self.cache.get(self.sys, self.grid, st, self.sampled)
        rate = self.sys.C @ self.rate(mode, z, t)
        q = self.qvals(mode, z, t)
        for ch in chans:
            if st.sliding[ch]:
                lo, hi = levels(self.grid, st, ch)
                tol = 1e-9 * (hi - lo)
                if not lo - tol <= q[ch] <= hi + tol:
                    return False
            else:
                up = (int(st.s[ch]), int(st.k[ch])) == st.above[ch]
                if (rate[ch] < 0.0) if up else (rate[ch] > 0.0):
                    return False
        return True

    def project(self, st: State, z: Array) -> Array:
        """Put the sliding channels back on their surfaces (minimum-norm change of ``v``)."""
        S = np.flatnonzero(st.sliding)
        if not S.size:
            return z
        C_S = self.sys.C[S]
        err = np.array([st.bnd[int(ch)] for ch in S]) - C_S @ z
        return z + np.linalg.lstsq(C_S, err, rcond=None)[0]
