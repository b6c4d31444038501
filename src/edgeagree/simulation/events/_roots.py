"""Compiled search for the first zero of the switching polynomials on one step.

Each switching function on a step is a polynomial ``p(s) = sum_k P[k] s^k`` of degree
``K`` (ascending coefficients, one column per function). The step ``[0, h]`` is split into
``sub`` equal subintervals, visited in order; on each, a function has a zero when it changes
sign, or when its derivative goes from negative to positive (an interior minimum, found by
safeguarded Newton on ``p'``) and the minimum is negative: a tangential touch is located at
its first crossing, a touch that stays non-negative is no event. Zeros are refined by
safeguarded Newton-bisection to an interval of width ``xtol``; the returned point is the far
end (where ``p <= 0``: the boundary is reached).
"""

from __future__ import annotations

import numba
import numpy as np
from numpy.typing import NDArray

_F = NDArray[np.float64]

__all__ = [
    "advance",
    "derive_levels",
    "first_zero",
    "rows_of",
    "rows_of_pairs",
    "rows_pairs",
    "scan_rows",
    "switch_values",
]


@numba.njit(cache=True)
def _horner(P: NDArray[np.float64], r: int, s: float, der: int) -> float:
    K = P.shape[0] - 1
    acc = 0.0
    for k in range(K, der - 1, -1):
        c = P[k, r]
        for j in range(der):
            c *= k - j
        acc = acc * s + c
    return acc


@numba.njit(cache=True)
def _bracket(P: NDArray[np.float64], r: int, lo: float, hi: float, der: int, xtol: float) -> float:
    """Zero of the ``der``-th derivative in ``[lo, hi]``, value > 0 at lo and <= 0 at hi."""
    s = 0.5 * (lo + hi)
    for _ in range(200):
        if hi - lo <= xtol:
            break
        f = _horner(P, r, s, der)
        if f > 0.0:
            lo = s
        else:
            hi = s
        d = _horner(P, r, s, der + 1)
        nxt = s - f / d if d != 0.0 else 0.5 * (lo + hi)
        if not (lo < nxt < hi) or abs(nxt - s) < 0.25 * xtol:
            # Newton left the bracket or stalls: bisect, or probe just beyond the estimate
            if lo < nxt < hi:
                nxt = min(max(nxt + (0.5 * xtol if f > 0.0 else -0.5 * xtol), lo), hi)
                if nxt <= lo or nxt >= hi:
                    nxt = 0.5 * (lo + hi)
            else:
                nxt = 0.5 * (lo + hi)
        s = nxt
    return hi


@numba.njit(cache=True)
def _neg_bracket(P: NDArray[np.float64], r: int, lo: float, hi: float, xtol: float) -> float:
    """As ``_bracket`` for the derivative going from negative to positive (a minimum)."""
    for _ in range(200):
        if hi - lo <= xtol:
            break
        s = 0.5 * (lo + hi)
        if _horner(P, r, s, 1) < 0.0:
            lo = s
        else:
            hi = s
    return 0.5 * (lo + hi)


@numba.njit(cache=True)
def _pos_bracket(P: NDArray[np.float64], r: int, lo: float, hi: float, xtol: float) -> float:
    """Point of the maximum: derivative from positive to negative."""
    for _ in range(200):
        if hi - lo <= xtol:
            break
        s = 0.5 * (lo + hi)
        if _horner(P, r, s, 1) > 0.0:
            lo = s
        else:
            hi = s
    return 0.5 * (lo + hi)


@numba.njit(cache=True)
def _row_zero(
    P: NDArray[np.float64], r: int, a: float, b: float, depart: bool, xtol: float
) -> float:
    """First zero of column ``r`` in ``(a, b]``, or -1."""
    fa = _horner(P, r, a, 0)
    fb = _horner(P, r, b, 0)
    if depart or fa <= 0.0:
        if not depart:
            return -1.0
        da, db = _horner(P, r, a, 1), _horner(P, r, b, 1)
        if fa <= 0.0:
            if not (da > 0.0 and db < 0.0):
                return -1.0
            a = _pos_bracket(P, r, a, b, 1e-3 * xtol)
            fa = _horner(P, r, a, 0)
            if fa <= 0.0:
                return -1.0
    if fb <= 0.0:
        return _bracket(P, r, a, b, 0, xtol)
    if _horner(P, r, a, 1) < 0.0 and _horner(P, r, b, 1) > 0.0:
        m = _neg_bracket(P, r, a, b, 1e-3 * xtol)
        if _horner(P, r, m, 0) < 0.0:
            return _bracket(P, r, a, m, 0, xtol)
    return -1.0


@numba.njit(cache=True)
def first_zero(
    P: NDArray[np.float64], h: float, depart: NDArray[np.bool_], xtol: float, sub: int
) -> tuple[float, int]:
    """First zero in ``(0, h]`` over the columns of ``P``: ``(s, column)`` or ``(-1, -1)``."""
    ne = P.shape[1]
    K = P.shape[0] - 1
    # rows that cannot reach zero on [0, h]: p(0) above the bound sum_k |P_k| h^k of the
    # change (with a margin far above the rounding of Horner's scheme) need no search
    live = np.empty(ne, dtype=np.int64)
    nl = 0
    for r in range(ne):
        if not depart[r]:
            var = 0.0
            hk = 1.0
            for k in range(1, K + 1):
                hk *= h
                var += abs(P[k, r]) * hk
            if P[0, r] - var > 1e-12 * (abs(P[0, r]) + var):
                continue
        live[nl] = r
        nl += 1
    for j in range(sub):
        a = h * j / sub
        b = h * (j + 1) / sub
        best = np.inf
        row = -1
        for ir in range(nl):
            r = live[ir]
            # only a zero before the best so far matters: search (a, best] (fewer refinements)
            # only a zero before the best so far matters: search (a, best] (fewer refinements)
            s = _row_zero(P, r, a, min(b, best), depart[r] and j == 0, xtol)
            if s >= 0.0 and s < best:
                best = s
                row = r
        if row >= 0:
            return best, row
    return -1.0, -1


@numba.njit(cache=True)
def _taylor_csr(
    a_ptr: NDArray[np.int64],
    a_col: NDArray[np.int64],
    a_val: NDArray[np.float64],
    b: NDArray[np.float64],
    z: NDArray[np.float64],
    G: NDArray[np.float64],
    g0: NDArray[np.float64],
    K: int,
) -> tuple[NDArray[np.float64], NDArray[np.float64]]:
    """Taylor coefficients of ``z' = A z + b`` (``A`` in compressed rows, ``rows_of``) and of
    the switching rows ``G z + g0``: ``Zc`` of shape ``(K+1, n)`` (``z(t0 + s) = sum_k Zc[k]
    s^k``) and ``Pg`` of shape ``(K+1, rows)``, the coefficients of ``G z(t0 + s) + g0``."""
    n = z.size
    # the nonzeros of A (a few per row): the same sums in the same order as the dense loop
    Zc = np.empty((K + 1, n))
    Zc[0] = z
    for i in range(n):
        acc = b[i]
        for p in range(a_ptr[i], a_ptr[i + 1]):
            acc += a_val[p] * z[a_col[p]]
        Zc[1, i] = acc
    for k in range(2, K + 1):
        for i in range(n):
            acc = 0.0
            for p in range(a_ptr[i], a_ptr[i + 1]):
                acc += a_val[p] * Zc[k - 1, a_col[p]]
            Zc[k, i] = acc / k
    # (BLAS, as before: the rounding of these coefficients decides near-ties of events)
    Pg = Zc @ G.T
    for r in range(g0.size):
        Pg[0, r] += g0[r]
    return Zc, Pg


@numba.njit(cache=True)
def rows_of(
    M: NDArray[np.float64],
) -> tuple[NDArray[np.int64], NDArray[np.int64], NDArray[np.float64]]:
    """Compressed rows (pointers, columns, values) of the nonzeros of ``M``."""
    rows, cols = M.shape
    ptr = np.zeros(rows + 1, dtype=np.int64)
    col = np.empty(rows * cols, dtype=np.int64)
    val = np.empty(rows * cols)
    nz = 0
    for i in range(rows):
        for j in range(cols):
            if M[i, j] != 0.0:
                col[nz] = j
                val[nz] = M[i, j]
                nz += 1
        ptr[i + 1] = nz
    return ptr, col, val


@numba.njit(cache=True)
def _step_csr(
    a_ptr: NDArray[np.int64],
    a_col: NDArray[np.int64],
    a_val: NDArray[np.float64],
    b: NDArray[np.float64],
    z: NDArray[np.float64],
    G: NDArray[np.float64],
    g0: NDArray[np.float64],
    K: int,
    h: float,
    depart: NDArray[np.bool_],
    xtol: float,
    sub: int,
) -> tuple[float, int, NDArray[np.float64]]:
    Zc, Pg = _taylor_csr(a_ptr, a_col, a_val, b, z, G, g0, K)
    return _finish_step(Zc, Pg, h, depart, xtol, sub)


@numba.njit(cache=True)
def _step_pairs(
    a_ptr: NDArray[np.int64],
    a_col: NDArray[np.int64],
    a_val: NDArray[np.float64],
    b: NDArray[np.float64],
    z: NDArray[np.float64],
    g_cols: NDArray[np.int64],
    g_vals: NDArray[np.float64],
    g0: NDArray[np.float64],
    K: int,
    h: float,
    depart: NDArray[np.bool_],
    xtol: float,
    sub: int,
) -> tuple[float, int, NDArray[np.float64]]:
    Zc, _ = _taylor_csr(a_ptr, a_col, a_val, b, z, np.zeros((0, z.size)), g0[:0], K)
    m = g0.size
    Pg = np.empty((K + 1, m))
    for k in range(K + 1):
        for r in range(m):
            Pg[k, r] = g_vals[r, 0] * Zc[k, g_cols[r, 0]] + g_vals[r, 1] * Zc[k, g_cols[r, 1]]
    for r in range(m):
        Pg[0, r] += g0[r]
    return _finish_step(Zc, Pg, h, depart, xtol, sub)


@numba.njit(cache=True)
def _finish_step(
    Zc: NDArray[np.float64],
    Pg: NDArray[np.float64],
    h: float,
    depart: NDArray[np.bool_],
    xtol: float,
    sub: int,
) -> tuple[float, int, NDArray[np.float64]]:
    K = Zc.shape[0] - 1
    s = h
    row = -1
    if Pg.shape[1] > 0:
        s0, r0 = first_zero(Pg, h, depart, xtol, sub)
        if r0 >= 0:
            s, row = s0, r0
    n = Zc.shape[1]
    out = np.empty(n)
    sk = np.empty(K + 1)
    sk[0] = 1.0
    for k in range(1, K + 1):
        sk[k] = s**k
    for i in range(n):
        acc = 0.0
        for k in range(K + 1):
            acc += sk[k] * Zc[k, i]
        out[i] = acc
    return s, row, out


def rows_of_pairs(
    G: NDArray[np.float64], pairs: tuple[NDArray[np.int64], NDArray[np.float64]]
) -> tuple[NDArray[np.int64], NDArray[np.int64], NDArray[np.float64]]:
    """`rows_of` ``(G)`` from its `rows_pairs` where it has them (a pass over the rows, not
    over the ``rows x columns`` entries), else `rows_of` itself: the same arrays."""
    cols, vals = pairs
    if cols.shape[0] != G.shape[0]:
        return rows_of(G)
    second = vals[:, 1] != 0.0
    ptr = np.zeros(G.shape[0] + 1, dtype=np.int64)
    np.cumsum(1 + second, out=ptr[1:])
    keep = np.stack([np.ones(G.shape[0], dtype=bool), second], axis=1).ravel()
    return ptr, cols.ravel()[keep].astype(np.int64), vals.ravel()[keep].astype(np.float64)


def rows_pairs(G: NDArray[np.float64]) -> tuple[NDArray[np.int64], NDArray[np.float64]]:
    """The columns and values of the one or two entries ``+-1`` of each row of ``G``
    (``(rows, 2)``; a single entry is paired with a zero), or empty arrays when a row has
    others (the rows of a sliding set's equivalent values)."""
    nz = G != 0.0
    count = nz.sum(axis=1)
    if not (np.all((count >= 1) & (count <= 2)) and np.all(np.abs(G[nz]) == 1.0)):
        return np.zeros((0, 2), dtype=np.int64), np.zeros((0, 2))
    first = np.argmax(nz, axis=1)
    last = G.shape[1] - 1 - np.argmax(nz[:, ::-1], axis=1)
    rows = np.arange(G.shape[0])
    cols = np.stack([first, last], axis=1).astype(np.int64)
    vals = np.stack([G[rows, first], np.where(count == 2, G[rows, last], 0.0)], axis=1)
    return cols, vals


@numba.njit(cache=True)
def advance(
    a_ptr: NDArray[np.int64],
    a_col: NDArray[np.int64],
    a_val: NDArray[np.float64],
    b: NDArray[np.float64],
    z: NDArray[np.float64],
    G: NDArray[np.float64],
    g0: NDArray[np.float64],
    kind: NDArray[np.int64],
    g_cols: NDArray[np.int64],
    g_vals: NDArray[np.float64],
    g_ptr: NDArray[np.int64],
    g_col: NDArray[np.int64],
    g_val: NDArray[np.float64],
    K: int,
    h: float,
    depart: NDArray[np.bool_],
    sub: int,
    t: float,
    tols: NDArray[np.float64],
) -> tuple[float, int, NDArray[np.float64], bool, int]:
    """One propagation step from ``t`` (Taylor coefficients, the first switching zero in
    ``(0, h]`` and the state there: ``(s, row, z(t0 + s))``, ``row = -1`` and ``s = h`` when
    none), with ``A`` in compressed rows (``rows_of(A)``, kept with the mode), followed by
    what the loop checks next: whether every entry of the new state is at most ``max_state``
    in magnitude, and, at a switching zero, the number of rows on their bound there
    ([scan_rows][edgeagree.simulation.events._roots.scan_rows], the zero's row included).

    ``tols = (rtol, atol, eps, max_state)``; the event tolerance is ``max(atol, rtol |t|)``
    at ``t + h`` for the search and at ``t + s`` for the scan. Where every row of ``G`` has
    one or two entries ``+-1`` (no sliding set), ``g_cols`` and ``g_vals`` (``(rows, 2)``,
    ``rows_pairs``) give them, and the rows' coefficients are the differences of two Taylor
    coefficients: one rounding, so the same as the matrix product's; else they are empty and
    the product is taken. ``g_ptr``, ``g_col``, ``g_val``: ``G`` in compressed rows, for the
    scan. Returns
    ``(s, row, z(t + s), within max_state, rows on their bound)`` (0 without a zero).
    """
    rtol, atol, eps, max_state = tols[0], tols[1], tols[2], tols[3]
    xtol = max(atol, rtol * abs(t + h))
    if g_cols.shape[0] == g0.size:
        s, row, out = _step_pairs(
            a_ptr, a_col, a_val, b, z, g_cols, g_vals, g0, K, h, depart, xtol, sub
        )
    else:
        s, row, out = _step_csr(a_ptr, a_col, a_val, b, z, G, g0, K, h, depart, xtol, sub)
    for i in range(out.size):
        if not abs(out[i]) <= max_state:
            return s, row, out, False, 0
    n_near = 0
    if row >= 0:
        xt = max(atol, rtol * abs(t + s))
        n_near = scan_rows(
            a_ptr, a_col, a_val, b, g_ptr, g_col, g_val, g0, out, xt, eps, kind, row
        )[1]
    return s, row, out, True, n_near


@numba.njit(cache=True)
def switch_values(
    a_ptr: NDArray[np.int64],
    a_col: NDArray[np.int64],
    a_val: NDArray[np.float64],
    b: NDArray[np.float64],
    g_ptr: NDArray[np.int64],
    g_col: NDArray[np.int64],
    g_val: NDArray[np.float64],
    g0: NDArray[np.float64],
    z: NDArray[np.float64],
    xtol: float,
    eps: float,
) -> tuple[NDArray[np.float64], NDArray[np.float64]]:
    """The switching functions ``g = G z + g0`` at ``z`` and their rounding tolerance
    ``4 |G (A z + b)| xtol + eps (|g0| + |G| |z|)`` (the engine's ``_vtol``), with ``A`` and
    ``G`` in compressed rows (`rows_of`).

    The sums run over the nonzeros in column order, as the dense loops that skip zeros did:
    ``g`` and the tolerance have the same bits (``A z + b`` may differ from a dense product
    in the sign of a zero, which the absolute value removes). The cost is the nonzeros'
    (about ``4 n`` and ``2 m``), not ``n (n + m)``: at 80 agents a dense evaluation was most
    of an event."""
    n = z.size
    need = np.zeros(n, dtype=np.bool_)  # the columns of G: the rates the tolerance needs
    for r in range(g0.size):
        for p in range(g_ptr[r], g_ptr[r + 1]):
            need[g_col[p]] = True
    rate = np.zeros(n)
    for i in range(n):
        if need[i]:
            acc = b[i]
            for p in range(a_ptr[i], a_ptr[i + 1]):
                acc += a_val[p] * z[a_col[p]]
            rate[i] = acc
    m = g0.size
    g = np.empty(m)
    tol = np.empty(m)
    for r in range(m):
        gv = g0[r]
        dr = 0.0
        sc = abs(g0[r])
        for p in range(g_ptr[r], g_ptr[r + 1]):
            c, j = g_val[p], g_col[p]
            gv += c * z[j]
            dr += c * rate[j]
            sc += abs(c) * abs(z[j])
        g[r] = gv
        tol[r] = 4.0 * abs(dr) * xtol + eps * sc
    return g, tol


@numba.njit(cache=True)
def scan_rows(
    a_ptr: NDArray[np.int64],
    a_col: NDArray[np.int64],
    a_val: NDArray[np.float64],
    b: NDArray[np.float64],
    g_ptr: NDArray[np.int64],
    g_col: NDArray[np.int64],
    g_val: NDArray[np.float64],
    g0: NDArray[np.float64],
    z: NDArray[np.float64],
    xtol: float,
    eps: float,
    kind: NDArray[np.int64],
    force: int,
) -> tuple[NDArray[np.bool_], int, int]:
    """The rows on their bound at ``z`` (``g <= tol`` of
    [switch_values][edgeagree.simulation.events._roots.switch_values], and row ``force``
    if ``>= 0``), how many there are, and how many channel rows (kinds 0 and 1) lie beyond
    their bound (``g < -tol``): ``(near, n_near, n_over)``."""
    g, tol = switch_values(a_ptr, a_col, a_val, b, g_ptr, g_col, g_val, g0, z, xtol, eps)
    m = g.size
    near = np.empty(m, dtype=np.bool_)
    n_near = 0
    n_over = 0
    for r in range(m):
        on = g[r] <= tol[r] or r == force
        near[r] = on
        if on:
            n_near += 1
        if g[r] < -tol[r] and kind[r] <= 1:
            n_over += 1
    return near, n_near, n_over


@numba.njit(cache=True)
def _cell(code: int, delta: float, eta: float, k: int) -> tuple[float, float, float]:
    """``(lo, hi, level)`` of cell ``(1, k)`` of a uniform (1), mid-tread (2) or hysteretic
    (4) grid, the formulas of ``CellGrid.bounds_arrays``."""
    kf = float(k)
    if code == 1:
        return kf * delta, (kf + 1.0) * delta, (kf + 0.5) * delta
    if code == 2:
        return (kf - 0.5) * delta, (kf + 0.5) * delta, kf * delta
    lev = (kf + 0.5) * delta
    w = delta * (0.5 + eta)
    return lev - w, lev + w, lev


@numba.njit(cache=True)
def derive_levels(
    code: int,
    delta: float,
    eta: float,
    B: NDArray[np.float64],
    K_S: NDArray[np.float64],
    p_s: NDArray[np.int64],
    p_k: NDArray[np.int64],
    p_regions: NDArray[np.int64],
    p_sliding: NDArray[np.bool_],
    s: NDArray[np.int64],
    k: NDArray[np.int64],
    regions: NDArray[np.int64],
    sliding: NDArray[np.bool_],
    p_q_h: NDArray[np.float64],
    p_b0: NDArray[np.float64],
    p_g0: NDArray[np.float64],
    lo_row: NDArray[np.int64],
    hi_row: NDArray[np.int64],
    box_row: NDArray[np.int64],
) -> tuple[bool, _F, _F, _F, _F]:
    """The compiled core of ``modes.derive_mode`` for the grids with a closed-form level.

    Returns ``(ok, b, b0, q_h, g0)``; ``ok`` is False where the mode must be built instead
    (other sliding set or regions, no or more than 4 changed levels, a sliding one changed).
    """
    m = s.size
    n = p_b0.size
    empty = np.empty(0)
    for i in range(regions.size):
        if regions[i] != p_regions[i]:
            return False, empty, empty, empty, empty
    diff = np.empty(m, dtype=np.int64)
    nd = 0
    for ch in range(m):
        if sliding[ch] != p_sliding[ch]:
            return False, empty, empty, empty, empty
        if s[ch] != p_s[ch] or k[ch] != p_k[ch]:
            if sliding[ch] or nd == 4:
                return False, empty, empty, empty, empty
            diff[nd] = ch
            nd += 1
    if nd == 0:
        return False, empty, empty, empty, empty
    b0 = p_b0.copy()
    q_h = p_q_h.copy()
    g0 = p_g0.copy()
    db = np.zeros(n)
    for j in range(nd):
        ch = diff[j]
        lo, hi, lev = _cell(code, delta, eta, k[ch])
        dl = lev - p_q_h[ch]
        for i in range(n):
            db[i] += B[i, ch] * dl
        q_h[ch] = lev
        if lo_row[ch] >= 0:
            g0[lo_row[ch]] = -lo
        if hi_row[ch] >= 0:
            g0[hi_row[ch]] = hi
    for i in range(n):
        b0[i] = p_b0[i] + db[i]
    b = b0.copy()
    ns = K_S.shape[0]
    if ns > 0:
        j = 0
        for ch in range(m):
            if sliding[ch]:
                dh = 0.0
                for i in range(n):
                    dh -= K_S[j, i] * db[i]
                q_h[ch] += dh
                g0[box_row[j]] += dh
                g0[box_row[j] + 1] -= dh
                j += 1
        for ch in range(m):
            if sliding[ch]:
                for i in range(n):
                    b[i] += B[i, ch] * q_h[ch]
    return True, b, b0, q_h, g0
