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

__all__ = ["first_zero"]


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
    for j in range(sub):
        a = h * j / sub
        b = h * (j + 1) / sub
        best = np.inf
        row = -1
        for r in range(ne):
            s = _row_zero(P, r, a, b, depart[r] and j == 0, xtol)
            if s >= 0.0 and s < best:
                best = s
                row = r
        if row >= 0:
            return best, row
    return -1.0, -1


@numba.njit(cache=True)
def taylor_rows(
    A: NDArray[np.float64],
    b: NDArray[np.float64],
    z: NDArray[np.float64],
    G: NDArray[np.float64],
    g0: NDArray[np.float64],
    K: int,
) -> tuple[NDArray[np.float64], NDArray[np.float64]]:
    """Taylor coefficients of ``z' = A z + b`` and of the switching rows ``G z + g0``.

    Returns ``Zc`` of shape ``(K+1, n)`` (``z(t0 + s) = sum_k Zc[k] s^k``) and ``Pg`` of shape
    ``(K+1, rows)``, the coefficients of ``G z(t0 + s) + g0``.
    """
    n = z.size
    Zc = np.empty((K + 1, n))
    Zc[0] = z
    for i in range(n):
        acc = b[i]
        for j in range(n):
            acc += A[i, j] * z[j]
        Zc[1, i] = acc
    for k in range(2, K + 1):
        for i in range(n):
            acc = 0.0
            for j in range(n):
                acc += A[i, j] * Zc[k - 1, j]
            Zc[k, i] = acc / k
    Pg = Zc @ G.T
    for r in range(g0.size):
        Pg[0, r] += g0[r]
    return Zc, Pg
