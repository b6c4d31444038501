"""The modes of the event engine: the affine field of a set of cells and sliding channels
(with Filippov's equivalent values), its cache, and the exact Taylor propagation."""

from __future__ import annotations

from dataclasses import dataclass, field

import numpy as np
from numpy.typing import NDArray

from ._roots import derive_levels, rows_of, rows_of_pairs, rows_pairs
from .cells import CellGrid
from .system import LoopSystem

__all__ = [
    "BOX_HI",
    "BOX_LO",
    "CH_HI",
    "CH_LO",
    "EPS16",
    "KINK_HI",
    "KINK_LO",
    "STEP_NORM",
    "SUBINTERVALS",
    "TAYLOR_DEGREE",
    "Mode",
    "ModeCache",
    "State",
    "Stop",
    "build_mode",
    "derive_mode",
    "equivalent_values",
    "kink_rows",
    "levels",
    "mode_key",
]

Array = NDArray[np.float64]

#: Taylor degree; with h ||A|| <= STEP_NORM the remainder is below STEP_NORM**21 / 21!
TAYLOR_DEGREE = 20
STEP_NORM = 1.0
SUBINTERVALS = 8  # subintervals per step for bracketing zeros
EPS16 = 16.0 * float(np.finfo(np.float64).eps)  # rounding scale of a channel value

#: grid kinds whose levels derive_levels computes in closed form (its codes)
_CLOSED_FORM = {"uniform": 1, "midtread": 2, "hysteretic": 4}

# row kinds of the switching functions
CH_LO, CH_HI, KINK_LO, KINK_HI, BOX_LO, BOX_HI = range(6)


@dataclass
class Mode:
    """The affine field ``z' = A z + b`` of one set of cells, sliding channels and regions,
    with the switching rows whose zeros are the next events."""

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
    # A in compressed rows (pointers, columns, values; ``_roots.rows_of``), shared like A
    csr: tuple[NDArray[np.int64], NDArray[np.int64], Array] | None = None
    # the entries +-1 of the rows of G (``_roots.rows_pairs``; empty on a sliding set)
    g_pairs: tuple[NDArray[np.int64], Array] | None = None
    # G in compressed rows (``_roots.rows_of``), for the switching values at a point
    g_csr: tuple[NDArray[np.int64], NDArray[np.int64], Array] | None = None


@dataclass
class State:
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


class Stop(Exception):
    """Ends a run early with a status (``"zeno"``, ``"diverged"``, ``"interrupted"``)."""

    def __init__(self, status: str, message: str) -> None:
        super().__init__(message)
        self.status = status
        self.message = message


# ----------------------------------------------------------------------------- the mode
def levels(grid: CellGrid, st: State, ch: int) -> tuple[float, float]:
    """The levels below and above the boundary channel ``ch`` sits on."""
    b = st.bnd[ch]
    return grid.level_at(*st.below[ch], b), grid.level_at(*st.above[ch], b)


def mode_key(st: State) -> tuple[bytes, ...]:
    """The key of a state's mode in the cache (cells, regions, sliding set, held values)."""
    held = b"" if st.held is None else st.held.tobytes()
    return (st.s.tobytes(), st.k.tobytes(), st.regions.tobytes(), st.sliding.tobytes(), held)


class ModeCache:
    """The last few modes by discrete state (an event often rebuilds the same one)."""

    def __init__(self, size: int = 16) -> None:
        self.size = size
        self.store: dict[tuple[bytes, ...], Mode] = {}
        self.last: Mode | None = None

    def get(self, sys_: LoopSystem, grid: CellGrid, st: State, sampled: bool) -> Mode:
        """The mode of ``st``, built once per key."""
        key = mode_key(st)
        mode = self.store.get(key)
        if mode is None:
            parents = [] if sampled else [self.last, *self.store.values()]
            for parent in parents:
                if parent is not None:
                    mode = derive_mode(sys_, grid, parent, st)
                    if mode is not None:
                        break
            if mode is None:
                mode = build_mode(sys_, grid, st, sampled)
            if len(self.store) >= self.size:
                self.store.pop(next(iter(self.store)))
            self.store[key] = mode
        self.last = mode
        return mode


def derive_mode(sys_: LoopSystem, grid: CellGrid, parent: Mode, st: State) -> Mode | None:
    """The mode of ``st`` from ``parent`` when only a few non-sliding levels differ.

    A crossing changes the constant level of one channel: ``A`` and the switching rows stay,
    ``b`` moves by ``B dq``, and on a sliding set the equivalent values by ``-M^+ C_S B dq``
    (the same formulas as [build_mode][], updated instead of rebuilt).
    """
    code = _CLOSED_FORM.get(grid.kind, 0)
    if code:
        ok, b, b0, q_h, g0 = derive_levels(
            code,
            grid.delta,
            grid.eta,
            sys_.B,
            parent.K_S,
            parent.s,
            parent.k,
            parent.regions,
            parent.sliding,
            st.s,
            st.k,
            st.regions,
            st.sliding,
            parent.q_h,
            parent.b0,
            parent.g0,
            parent.lo_row,
            parent.hi_row,
            parent.box_row,
        )
        if not ok:
            return None
        return _derived(parent, st, b, b0, q_h, g0)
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
    return _derived(parent, st, b, b0, q_h, g0)


def _derived(parent: Mode, st: State, b: Array, b0: Array, q_h: Array, g0: Array) -> Mode:
    return Mode(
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
        parent.csr,
        parent.g_pairs,
        parent.g_csr,
    )


def build_mode(sys_: LoopSystem, grid: CellGrid, st: State, sampled: bool) -> Mode:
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
        for bound, sign, row_kind in ((lo, 1.0, CH_LO), (hi, -1.0, CH_HI)):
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
        A, b, K_S = equivalent_values(sys_, grid, st, S, A, b, q_G, q_h, rows)
    kink_rows(sys_, st, rows)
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
    ch_rows = np.flatnonzero((kind == CH_LO) | (kind == CH_HI))
    lo_sel = ch_rows[kind[ch_rows] == CH_LO]
    hi_sel = ch_rows[kind[ch_rows] == CH_HI]
    lo_row[index[lo_sel]] = lo_sel
    hi_row[index[hi_sel]] = hi_sel
    box_row = np.flatnonzero(kind == BOX_LO)  # each followed by its BOX_HI row
    G = np.ascontiguousarray(G)
    pairs = rows_pairs(G)
    return Mode(
        A,
        b,
        q_G,
        q_h,
        G,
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
        rows_of(A),
        pairs,
        rows_of_pairs(G, pairs),
    )


def equivalent_values(
    sys_: LoopSystem,
    grid: CellGrid,
    st: State,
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
    lev = np.array([levels(grid, st, int(ch)) for ch in S])
    mid = lev.mean(axis=1)
    G_S = -Mp @ (C_S @ A0)
    h_S = mid - Mp @ (M @ mid) - Mp @ (C_S @ b0)
    q_G[S] = G_S
    q_h[S] = h_S
    for j, ch in enumerate(S):
        rows.append((G_S[j], h_S[j] - lev[j, 0], BOX_LO, int(ch)))
        rows.append((-G_S[j], lev[j, 1] - h_S[j], BOX_HI, int(ch)))
    return A0 + B_S @ G_S, b0 + B_S @ h_S, Mp @ C_S


def kink_rows(sys_: LoopSystem, st: State, rows: list[tuple[Array, float, int, int]]) -> None:
    """Append the switching rows of the model's kinks (Chua: ``v_1 = +-1``) to ``rows``."""
    if not sys_.kinks:
        return
    N, d = sys_.N, sys_.dim
    for i in range(N):
        e = np.zeros(sys_.n)
        e[N * d + i * d] = 1.0
        r = int(st.regions[i])
        if r >= 1:
            rows.append((e, 1.0 if r == 1 else -1.0, KINK_LO, i))  # v1 - (-1 or 1) >= 0
        if r <= 1:
            rows.append((-e, 1.0 if r == 1 else -1.0, KINK_HI, i))  # (1 or -1) - v1 >= 0
