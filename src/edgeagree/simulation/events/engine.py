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
from dataclasses import dataclass, field

import numpy as np
from numpy.typing import ArrayLike, NDArray
from scipy.integrate import solve_ivp

from ...errors import ConfigError
from ...graph import Digraph
from ...models import AgentModel
from ...quantizers import Quantizer
from ._roots import first_zero, taylor_rows
from .cells import CellGrid
from .result import EVENT_DTYPE, EVENT_KINDS, EventRun
from .system import LoopSystem, build_system

__all__ = ["integrate_events", "integrate_events_batch"]

Array = NDArray[np.float64]

_K = 20  # Taylor degree; with h ||A|| <= _THETA the remainder is below _THETA**21 / 21!
_THETA = 1.0
_SUB = 8  # subintervals per step for bracketing zeros
_POW = np.arange(_K + 1, dtype=np.float64)
_EPS16 = 16.0 * float(np.finfo(np.float64).eps)  # rounding scale of a channel value

# row kinds of the switching functions
_CH_LO, _CH_HI, _KINK_LO, _KINK_HI, _BOX_LO, _BOX_HI = range(6)


@dataclass
class _Mode:
    A: Array
    b: Array
    q_G: Array  # q = q_G z + q_h (all channels)
    q_h: Array
    G: Array  # switching functions g = G z + g0 >= 0
    g0: Array
    kind: NDArray[np.int64]
    index: NDArray[np.int64]
    norm: float
    # what the mode was built from, for deriving a neighbour by a change of levels
    s: NDArray[np.int64] = field(default_factory=lambda: np.zeros(0, dtype=np.int64))
    k: NDArray[np.int64] = field(default_factory=lambda: np.zeros(0, dtype=np.int64))
    regions: NDArray[np.int64] = field(default_factory=lambda: np.zeros(0, dtype=np.int64))
    sliding: NDArray[np.bool_] = field(default_factory=lambda: np.zeros(0, dtype=bool))
    b0: Array = field(default_factory=lambda: np.zeros(0))
    K_S: Array = field(default_factory=lambda: np.zeros((0, 0)))  # M^+ C_S
    lo_row: NDArray[np.int64] = field(default_factory=lambda: np.zeros(0, dtype=np.int64))
    hi_row: NDArray[np.int64] = field(default_factory=lambda: np.zeros(0, dtype=np.int64))
    box_row: NDArray[np.int64] = field(default_factory=lambda: np.zeros(0, dtype=np.int64))


@dataclass
class _State:
    """The discrete state of a run: cells, model regions, sliding set."""

    s: NDArray[np.int64]
    k: NDArray[np.int64]
    regions: NDArray[np.int64]
    sliding: NDArray[np.bool_]
    below: dict[int, tuple[int, int]] = field(default_factory=dict)
    above: dict[int, tuple[int, int]] = field(default_factory=dict)
    bnd: dict[int, float] = field(default_factory=dict)
    held: Array | None = None
    hyst_k: NDArray[np.int64] | None = None


class _Stop(Exception):
    def __init__(self, status: str, message: str) -> None:
        super().__init__(message)
        self.status = status
        self.message = message


# ----------------------------------------------------------------------------- the mode
def _levels(grid: CellGrid, st: _State, ch: int) -> tuple[float, float]:
    b = st.bnd[ch]
    return grid.level_at(*st.below[ch], b), grid.level_at(*st.above[ch], b)


def _mode_key(st: _State) -> tuple[bytes, ...]:
    held = b"" if st.held is None else st.held.tobytes()
    return (st.s.tobytes(), st.k.tobytes(), st.regions.tobytes(), st.sliding.tobytes(), held)


class _ModeCache:
    """The last few modes by discrete state (an event often rebuilds the same one)."""

    def __init__(self, size: int = 16) -> None:
        self.size = size
        self.store: dict[tuple[bytes, ...], _Mode] = {}
        self.last: _Mode | None = None

    def get(self, sys_: LoopSystem, grid: CellGrid, st: _State, sampled: bool) -> _Mode:
        key = _mode_key(st)
        mode = self.store.get(key)
        if mode is None:
            parents = [] if sampled else [self.last, *self.store.values()]
            for parent in parents:
                if parent is not None:
                    mode = _derive(sys_, grid, parent, st)
                    if mode is not None:
                        break
            if mode is None:
                mode = _build_mode(sys_, grid, st, sampled)
            if len(self.store) >= self.size:
                self.store.pop(next(iter(self.store)))
            self.store[key] = mode
        self.last = mode
        return mode


def _derive(sys_: LoopSystem, grid: CellGrid, parent: _Mode, st: _State) -> _Mode | None:
    """The mode of ``st`` from ``parent`` when only a few non-sliding levels differ.

    A crossing changes the constant level of one channel: ``A`` and the switching rows stay,
    ``b`` moves by ``B dq``, and on a sliding set the equivalent values by ``-M^+ C_S B dq``
    (the same formulas as [_build_mode][], updated instead of rebuilt).
    """
    if not (
        np.array_equal(parent.sliding, st.sliding) and np.array_equal(parent.regions, st.regions)
    ):
        return None
    diff = np.flatnonzero((parent.s != st.s) | (parent.k != st.k))
    if diff.size == 0 or diff.size > 4 or st.sliding[diff].any():
        return None
    lo, hi, lev = grid.bounds_arrays(st.s[diff], st.k[diff])
    old = parent.q_h[diff]
    if np.isnan(lev).any() or np.isnan(grid.bounds_arrays(parent.s[diff], parent.k[diff])[2]).any():
        return None  # an identity cell changes A
    db = sys_.B[:, diff] @ (lev - old)
    b0 = parent.b0 + db
    q_h = parent.q_h.copy()
    q_h[diff] = lev
    g0 = parent.g0.copy()
    has_lo, has_hi = parent.lo_row[diff] >= 0, parent.hi_row[diff] >= 0
    g0[parent.lo_row[diff][has_lo]] = -lo[has_lo]
    g0[parent.hi_row[diff][has_hi]] = hi[has_hi]
    b = b0
    S = np.flatnonzero(st.sliding)
    if S.size:
        dh = -(parent.K_S @ db)
        q_h[S] += dh
        b = b0 + sys_.B[:, S] @ q_h[S]
        g0[parent.box_row] += dh
        g0[parent.box_row + 1] -= dh
    return _Mode(
        parent.A,
        b,
        parent.q_G,
        q_h,
        parent.G,
        g0,
        parent.kind,
        parent.index,
        parent.norm,
        st.s.copy(),
        st.k.copy(),
        parent.regions,
        parent.sliding,
        b0,
        parent.K_S,
        parent.lo_row,
        parent.hi_row,
        parent.box_row,
    )


def _build_mode(sys_: LoopSystem, grid: CellGrid, st: _State, sampled: bool) -> _Mode:
    """Assemble ``z' = A z + b``, the quantized inputs and the switching functions."""
    A_f, c_f = sys_.field(st.regions)
    m, n = sys_.C.shape
    q_G = np.zeros((m, n))
    q_h = np.zeros(m)
    free = ~st.sliding
    G_parts: list[Array] = []
    g0_parts: list[Array] = []
    kind_parts: list[NDArray[np.int64]] = []
    idx_parts: list[NDArray[np.int64]] = []
    if sampled:
        assert st.held is not None
        q_h[:] = st.held
    else:
        lo, hi, lev = grid.bounds_arrays(st.s, st.k)
        ident = np.isnan(lev) & free
        q_G[ident] = sys_.C[ident]
        q_h[free & ~ident] = lev[free & ~ident]
        for bound, sign, row_kind in ((lo, 1.0, _CH_LO), (hi, -1.0, _CH_HI)):
            sel = np.flatnonzero(free & np.isfinite(bound))
            G_parts.append(sign * sys_.C[sel])
            g0_parts.append(-sign * bound[sel])
            kind_parts.append(np.full(sel.size, row_kind, dtype=np.int64))
            idx_parts.append(sel)
    A = A_f + sys_.B[:, ident] @ q_G[ident] if not sampled and ident.any() else A_f.copy()
    b = c_f + sys_.B[:, free] @ q_h[free]
    b0 = b.copy()
    S = np.flatnonzero(st.sliding)
    rows: list[tuple[Array, float, int, int]] = []
    K_S = np.zeros((0, n))
    if S.size:
        A, b, K_S = _equivalent(sys_, grid, st, S, A, b, q_G, q_h, rows)
    _kink_rows(sys_, st, rows)
    if rows:
        G_parts.append(np.array([r[0] for r in rows]))
        g0_parts.append(np.array([r[1] for r in rows]))
        kind_parts.append(np.array([r[2] for r in rows], dtype=np.int64))
        idx_parts.append(np.array([r[3] for r in rows], dtype=np.int64))
    if G_parts:
        G = np.concatenate(G_parts)
        g0 = np.concatenate(g0_parts)
        kind = np.concatenate(kind_parts)
        index = np.concatenate(idx_parts)
    else:
        G, g0 = np.zeros((0, n)), np.zeros(0)
        kind = index = np.zeros(0, dtype=np.int64)
    norm = float(np.max(np.sum(np.abs(A), axis=1)))
    lo_row = np.full(m, -1, dtype=np.int64)
    hi_row = np.full(m, -1, dtype=np.int64)
    ch_rows = np.flatnonzero((kind == _CH_LO) | (kind == _CH_HI))
    lo_sel = ch_rows[kind[ch_rows] == _CH_LO]
    hi_sel = ch_rows[kind[ch_rows] == _CH_HI]
    lo_row[index[lo_sel]] = lo_sel
    hi_row[index[hi_sel]] = hi_sel
    box_row = np.flatnonzero(kind == _BOX_LO)  # each followed by its _BOX_HI row
    return _Mode(
        A,
        b,
        q_G,
        q_h,
        np.ascontiguousarray(G),
        g0,
        kind,
        index,
        norm,
        st.s.copy(),
        st.k.copy(),
        st.regions.copy(),
        st.sliding.copy(),
        b0,
        K_S,
        lo_row,
        hi_row,
        box_row,
    )


def _equivalent(
    sys_: LoopSystem,
    grid: CellGrid,
    st: _State,
    S: NDArray[np.int64],
    A0: Array,
    b0: Array,
    q_G: Array,
    q_h: Array,
    rows: list[tuple[Array, float, int, int]],
) -> tuple[Array, Array, Array]:
    """Filippov's equivalent values on the sliding channels ``S`` (affine in ``z``).

    ``C_S z' = 0`` reads ``M q_S = -C_S (A0 z + b0)`` with ``M = C_S B_S`` (``-beta (L_e)_{S,S}``
    per component, possibly singular on cycles but consistent on the surface). The selection
    is the minimum-norm deviation from the interval midpoints ``m``:
    ``q_S = m + M^+ (r - M m)``.
    """
    C_S = sys_.C[S]
    B_S = sys_.B[:, S]
    M = C_S @ B_S
    Mp = np.linalg.pinv(M, rcond=1e-10)
    lev = np.array([_levels(grid, st, int(ch)) for ch in S])
    mid = lev.mean(axis=1)
    G_S = -Mp @ (C_S @ A0)
    h_S = mid - Mp @ (M @ mid) - Mp @ (C_S @ b0)
    q_G[S] = G_S
    q_h[S] = h_S
    for j, ch in enumerate(S):
        rows.append((G_S[j], h_S[j] - lev[j, 0], _BOX_LO, int(ch)))
        rows.append((-G_S[j], lev[j, 1] - h_S[j], _BOX_HI, int(ch)))
    return A0 + B_S @ G_S, b0 + B_S @ h_S, Mp @ C_S


def _kink_rows(sys_: LoopSystem, st: _State, rows: list[tuple[Array, float, int, int]]) -> None:
    if not sys_.kinks:
        return
    N, d = sys_.N, sys_.dim
    for i in range(N):
        e = np.zeros(sys_.n)
        e[N * d + i * d] = 1.0
        r = int(st.regions[i])
        if r >= 1:
            rows.append((e, 1.0 if r == 1 else -1.0, _KINK_LO, i))  # v1 - (-1 or 1) >= 0
        if r <= 1:
            rows.append((-e, 1.0 if r == 1 else -1.0, _KINK_HI, i))  # (1 or -1) - v1 >= 0


# ------------------------------------------------------------------------- propagation
def _at(Zc: Array, s: float) -> Array:
    out: Array = (s**_POW) @ Zc
    return out


def _first_zero(
    Pg: Array, h: float, depart: NDArray[np.bool_], xtol: float
) -> tuple[float, int] | None:
    """First zero in ``(0, h]`` of the polynomials ``Pg[:, r]`` (ascending coefficients)."""
    if Pg.shape[1] == 0:
        return None
    s, row = first_zero(Pg, h, depart, xtol, _SUB)
    return None if row < 0 else (float(s), int(row))


# ---------------------------------------------------------------------- event resolution
def _side_cells(grid: CellGrid, st: _State, ch: int, at_hi: bool) -> None:
    cell = (int(st.s[ch]), int(st.k[ch]))
    lo, hi, _ = grid.bounds(*cell)
    if at_hi:
        st.below[ch], st.above[ch], st.bnd[ch] = cell, grid.step(*cell, up=True), hi
    else:
        st.below[ch], st.above[ch], st.bnd[ch] = grid.step(*cell, up=False), cell, lo


class _Engine:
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
        self.cache = _ModeCache()
        self.user: AgentModel | None = None

    # --- the field, with a user model's f (zero for the built-in models, inside A and b)
    def _user_terms(self, mode: _Mode, z: Array, t: float) -> tuple[Array, Array]:
        """``(P F(z), M^+ C_S F(z))``: the user ``f`` projected by the sliding constraints."""
        assert self.user is not None
        N, d, n = self.sys.N, self.sys.dim, self.sys.n
        F = np.zeros(n)
        F[N * d :] = self.user.f(z[: N * d].reshape(N, d), z[N * d :].reshape(N, d), t).ravel()
        if not mode.K_S.shape[0]:
            return F, np.zeros(0)
        kf = mode.K_S @ F
        return F - self.sys.B[:, np.flatnonzero(mode.sliding)] @ kf, kf

    def rate(self, mode: _Mode, z: Array, t: float) -> Array:
        """``z'`` in this mode."""
        out = mode.A @ z + mode.b
        if self.user is not None:
            out = out + self._user_terms(mode, z, t)[0]
        return out

    def gvals(self, mode: _Mode, z: Array, t: float) -> Array:
        """The switching functions at ``z``."""
        g = mode.G @ z + mode.g0
        if self.user is not None and mode.box_row.size:
            kf = self._user_terms(mode, z, t)[1]
            g[mode.box_row] -= kf
            g[mode.box_row + 1] += kf
        return g

    def qvals(self, mode: _Mode, z: Array, t: float) -> Array:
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
        return max(self.atol, self.rtol * abs(t))

    # --- the initial discrete state
    def initial(self, z: Array) -> _State:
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
        st = _State(s, k, regions, np.zeros(m, dtype=bool))
        if self.sampled:
            self.sample(st, z, 0.0)
        return st

    def sample(self, st: _State, z: Array, t: float) -> None:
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
        self, st: _State, z: Array, t: float, hits: dict[int, bool], kinks: dict[int, bool]
    ) -> _State:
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

    def _cross_one(self, st: _State, z: Array, t: float, vhits: dict[int, bool]) -> bool:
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

    def _slide(self, st: _State, z: Array, t: float, vhits: dict[int, bool]) -> None:
        """Greedy choice of the sliding set among the velocity channels on a boundary."""
        was = st.sliding.copy()
        cells0 = {ch: (int(st.s[ch]), int(st.k[ch])) for ch in vhits}
        if len(vhits) == 1 and self._cross_one(st, z, t, vhits):
            return
        for ch, at_hi in vhits.items():
            _side_cells(self.grid, st, ch, at_hi)
            st.sliding[ch] = True
            st.s[ch], st.k[ch] = st.above[ch]  # a sliding channel is filed under its upper cell
        while st.sliding.any():
            mode = self.cache.get(self.sys, self.grid, st, self.sampled)
            S = np.flatnonzero(st.sliding)
            q = self.qvals(mode, z, t)[S]
            dq = mode.q_G[S] @ self.rate(mode, z, t)  # (a user f's own rate is neglected here)
            worst, pick, up = -np.inf, -1, False
            for j, sc in enumerate(S):
                lo, hi = _levels(self.grid, st, int(sc))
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

    def project(self, st: _State, z: Array) -> Array:
        """Put the sliding channels back on their surfaces (minimum-norm change of ``v``)."""
        S = np.flatnonzero(st.sliding)
        if not S.size:
            return z
        C_S = self.sys.C[S]
        err = np.array([st.bnd[int(ch)] for ch in S]) - C_S @ z
        return z + np.linalg.lstsq(C_S, err, rcond=None)[0]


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
        ``n`` events each last at most ``rho`` times the previous block (switching times
        accumulating geometrically; the message estimates the accumulation point), or when
        ``4 n`` events fall on one instant. ``n = 0`` disables both tests. For the
        logarithmic quantizer ``n`` is raised to the number of cells above the fine zone
        (``-k_0 + 1``), since a channel crossing 0 makes a finite burst of that many shrinking
        intervals.
    max_state : float
        A state entry above this in magnitude stops the run with status ``"diverged"``.
    log_floor : float
        Logarithmic quantizer only: below ``|a| < r_0 <= log_floor`` the map is replaced by
        ``q(a) = a`` (the cells accumulate at ``0``; the change of ``q`` is at most
        ``rel_bound * r_0``).
    progress : callable, optional
        Called with the finished fraction of ``[0, t_save[-1]]`` about every 1 %.
    should_stop : callable, optional
        Polled every 64 steps; returning True stops with status ``"interrupted"``.

    Returns
    -------
    EventRun
        States at ``t_save`` (they are the exact trajectory evaluated there, whatever the
        event times), the event log, counts and sliding fractions.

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
    eng = _Engine(sys_, grid, h_s is not None, hyst, quantizer, rtol, atol)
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
    return loop.run()


class _Loop:
    def __init__(
        self,
        eng: _Engine,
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
            # a channel crossing 0 passes its ~ln(1/r_0)/delta cells above the fine zone with
            # geometrically shrinking, then growing, intervals: a finite burst, not Zeno
            burst = math.ceil(-grid.k0 * 1.0) + 1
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

    def _save(self, i: int, mode: _Mode) -> None:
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
        try:
            while i_save < ts.size:
                self.steps += 1
                if self.should_stop is not None and self.steps % 64 == 0 and self.should_stop():
                    raise _Stop("interrupted", "should_stop() returned True")
                stop = min(float(ts[i_save]), next_sample)
                h = min(_THETA / max(mode.norm, 1e-300), stop - t)
                if eng.user is None:
                    Zc, Pg = taylor_rows(mode.A, mode.b, self.z, mode.G, mode.g0, _K)
                    hit = _first_zero(Pg, h, depart, eng.xtol(t + h))
                    s = hit[0] if hit is not None else h
                    z_new = _at(Zc, s)
                else:
                    s, z_new, hit = self._user_step(mode, t, h, depart)
                self._account(st, s)
                t_new = stop if hit is None and h == stop - t else t + s
                self.z = z_new
                if not np.all(np.abs(z_new) <= self.max_state):
                    raise _Stop(
                        "diverged", f"a state entry exceeded max_state = {self.max_state:g}"
                    )
                t = t_new
                changed = False
                if hit is not None:
                    hits, kinks = self._on_bounds(st, mode, t, hit[1])
                    n0 = len(eng.log)
                    st = eng.resolve(st, self.z, t, hits, kinks)
                    self._count_events(len(eng.log) - n0, t)
                    changed = True
                    # a switching point that changes nothing (a touch) must not recur forever
                    self.idle = 0 if len(eng.log) > n0 or s > eng.xtol(t) else self.idle + 1
                    if self.idle > 1000:
                        raise _Stop("zeno", f"the event logic stalls at t = {t:.17g}")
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
                elif depart.any():
                    depart = np.zeros(depart.size, dtype=bool)
                while i_save < ts.size and hit is None and t >= ts[i_save]:
                    self._save(i_save, mode)
                    i_save += 1
                if self.progress is not None and t >= next_report * t_end:
                    self.progress(t / t_end)
                    next_report = math.floor(100 * t / t_end + 1) / 100
        except _Stop as stop_exc:
            status, message = stop_exc.status, stop_exc.message
        return self._result(status, message, t)

    def _user_step(
        self, mode: _Mode, t: float, h: float, depart: NDArray[np.bool_]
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
            raise _Stop("diverged", f"DOP853 failed at t = {t:.17g}: {sol.message}")
        if sol.t_events[0].size:
            te = float(sol.t_events[0][0])
            z_new = np.asarray(sol.y_events[0][0], dtype=np.float64)
            g = eng.gvals(mode, z_new, te)
            g[~keep] = np.inf
            return te - t, z_new, (te - t, int(np.argmin(g)))
        return h, np.asarray(sol.y[:, -1], dtype=np.float64), None

    def _relocate(self, st: _State, mode: _Mode, t: float) -> tuple[_Mode, NDArray[np.bool_]]:
        """Channels found beyond a bound of their cell (crossings closer together than the
        event tolerance, e.g. logarithmic cells near 0) are moved to the cell of their value.

        Returns the mode and the rows that start on their bound (leaving it)."""
        eng = self.eng
        g = self.eng.gvals(mode, self.z, t)
        tol = self._vtol(mode, self.z, t)
        over = np.flatnonzero(g < -tol)
        chans = {int(mode.index[r]) for r in over if mode.kind[r] in (_CH_LO, _CH_HI)}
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

    def _departing(self, mode: _Mode, z: Array, t: float) -> NDArray[np.bool_]:
        g = self.eng.gvals(mode, z, t)
        return np.asarray(g <= self._vtol(mode, z, t), dtype=bool)

    def _vtol(self, mode: _Mode, z: Array, t: float) -> Array:
        rate = np.abs(mode.G @ self.eng.rate(mode, z, t))
        scale = np.abs(mode.g0) + np.abs(mode.G) @ np.abs(z)
        out: Array = 4.0 * rate * self.eng.xtol(t) + _EPS16 * scale
        return out

    def _on_bounds(
        self, st: _State, mode: _Mode, t: float, row: int | None
    ) -> tuple[dict[int, bool], dict[int, bool]]:
        g = self.eng.gvals(mode, self.z, t)
        near = g <= self._vtol(mode, self.z, t)
        if row is not None:
            near[row] = True
        hits: dict[int, bool] = {}
        kinks: dict[int, bool] = {}
        for r in np.flatnonzero(near):
            kind, idx = int(mode.kind[r]), int(mode.index[r])
            if kind in (_CH_LO, _CH_HI):
                hits[idx] = kind == _CH_HI
            elif kind in (_KINK_LO, _KINK_HI):
                kinks[idx] = kind == _KINK_HI
        return hits, kinks

    def _account(self, st: _State, s: float) -> None:
        if st.sliding.any():
            self.slide_time[st.sliding] += s
            self.any_slide += s

    def _count_events(self, n: int, t: float) -> None:
        self.n_events += n
        for _ in range(n):
            self.recent.append(t)
        if self.n_events >= self.max_events:
            raise _Stop(
                "interrupted",
                f"max_events = {self.max_events} reached at t = {t:.17g}; raise max_events "
                "(the run is not Zeno unless the zeno_window test says so)",
            )
        n = self.zeno_n
        if n <= 0 or len(self.recent) < 4 * n + 1:
            return
        tt = list(self.recent)
        spans = [tt[(b + 1) * n] - tt[b * n] for b in range(4)]
        if spans[-1] + sum(spans) <= self.eng.atol:
            raise _Stop(
                "zeno", f"{4 * n} events at one instant t = {t:.17g}: the event logic stalls"
            )
        r = self.zeno_ratio
        if all(spans[b + 1] <= r * spans[b] for b in range(3)):
            rho = spans[3] / spans[2] if spans[2] > 0 else 0.0
            t_acc = t + spans[3] * rho / (1.0 - rho) if rho < 1 else t
            raise _Stop(
                "zeno",
                f"switching times accumulate: four blocks of {n} events each shrink by "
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
