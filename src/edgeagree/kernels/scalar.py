# mypy: disable-error-code="no-untyped-def"
# (numba kernels are typed by numba at compile time; their array arguments are documented.)
"""Scalar maps shared by every kernel: the quantizers (the operations of
[edgeagree.quantizers][], in order, so they agree bit for bit) and the stop codes.

Branch-free (the conditionals compile to selects), so that loops over runs vectorise.
"""

from __future__ import annotations

import math

import numpy as np
from numba import njit

from .._fdlibm import (
    INV_LN2,
    LG1,
    LG2,
    LG3,
    LG4,
    LG5,
    LG6,
    LG7,
    LN2_HI,
    LN2_LO,
    LOG_CLIP,
    MANT,
    ONE_BITS,
    P1,
    P2,
    P3,
    P4,
    P5,
    SQRT2,
    TINY,
)
from .llvm import f2i, i2f

__all__ = [
    "FMAX",
    "GRID",
    "STOP_REASONS",
    "agent_stop_code",
    "q_log",
    "q_midtread",
    "q_none",
    "q_uniform",
    "q_uniform_r",
    "qu_floor",
    "quantize",
    "qz",
    "stop_code",
]


#: What a kernel's ``status`` code means (0: the run finished).
STOP_REASONS = {
    1: "node state magnitude |x_i| > max_state",
    2: "node state magnitude |v_i| > max_state",
    3: "non-finite node state (overflow to inf, or NaN)",
}


GRID = 2.0**52


FMAX = 1.7976931348623157e308


# ----------------------------------------------------------------------------- quantizers
# Branch-free (the conditionals below compile to selects), so that loops over runs vectorise.
@njit(cache=True, error_model="numpy", inline="always")
def q_uniform(a, d):
    """The mid-rise map ``d (floor(a / d) + 1/2)`` of Eq. (qus); ``a`` beyond the grid."""
    q = d * (np.floor(a / d) + 0.5)
    q = q if q >= -FMAX else -FMAX
    q = q if q <= FMAX else FMAX
    return q if abs(a) < GRID * d else a


#: ``q_uniform_r``'s relative margin: ``r = fl(1 / d)`` and ``fl(a r)`` are two roundings,
#: ``fl(a / d)`` one, so ``fl(a r)`` and ``fl(a / d)`` differ by less than ``3.0001 u |a r|``
#: (``u = 2^-53``) while both are normal; the test asks for ``8 u = 2^-50``.
QU_REL = 2.0**-50
#: The steps ``d`` that `q_uniform_r` takes: ``r = 1 / d`` and ``k d`` stay far from overflow.
QU_DMIN, QU_DMAX = 2.0**-500, 2.0**500


@njit(cache=True, error_model="numpy", inline="always")
def qu_floor(d):
    """`q_uniform_r`'s absolute margin for the step ``d``: 0 for ``d <= 1``, else ``2^-1000``."""
    return 0.0 if d <= 1.0 else 2.0**-1000


@njit(cache=True, error_model="numpy", inline="always")
def q_uniform_r(a, d, r, t):
    """`q_uniform` ``(a, d)`` with a multiplication by ``r = fl(1 / d)`` for the division, and
    whether the result is certain to be `q_uniform`'s bits: ``(q, sure)``. For a step ``d`` in
    ``[QU_DMIN, QU_DMAX]`` and ``t = qu_floor(d)``; where it is not sure, the caller computes
    `q_uniform` itself. Branch-free, so loops over it vectorise.

    With ``y = fl(a r)``, sure means that the distance from ``y`` to the nearest integer,
    ``|y - rint(y)|`` (exact: Sterbenz), is at least ``e = QU_REL |y| + t``. Then
    ``floor(fl(a / d)) = floor(y)``:

    * ``y`` normal: ``fl(a / d)`` lies within ``3.0001 u |y| < e`` of ``y``, so no integer
      lies between them.
    * ``y`` subnormal or zero, ``d <= 1`` (``t = 0``): ``a = 0`` gives ``y = ±0`` and
      ``a / d = ±0``, both floors 0 after ``+ 1/2``; ``a != 0`` has ``|a| >= 2^-1074``, so
      ``|a r|`` and ``|a / d|`` are at least ``2^-1074``: both nonzero, of ``a``'s sign and
      below 1, the same floor (0 or -1).
    * ``d > 1``: ``y`` below ``2^-1000`` is never sure (``a r`` may round to 0 while
      ``a / d`` does not).
    * ``e <= 1/2`` needs ``|y| < 2^49``: inside the grid (``|a| < 2^52 d``), and ``|k + 1/2| d``
      far below the float range, so `q_uniform`'s clamp and grid test change nothing; NaN and
      infinities are never sure (the comparison with NaN is false).
    """
    y = a * r
    sure = abs(y - np.rint(y)) >= abs(y) * QU_REL + t
    return d * (np.floor(y) + 0.5), sure


@njit(cache=True, error_model="numpy", inline="always")
def q_midtread(a, d):
    """``d round(a / d)``, halves away from zero; ``a`` beyond the grid."""
    q = d * math.copysign(np.floor(abs(a) / d + 0.5), a)
    q = q if q >= -FMAX else -FMAX
    q = q if q <= FMAX else FMAX
    return q if abs(a) < GRID * d else a


@njit(cache=True, error_model="numpy", inline="always")
def q_log(a, d):
    """``sign(a) exp(q_u(ln |a|))``: the operations of ``quantizers._q_logarithmic``, in order."""
    mag = abs(a)
    ok = mag > 0.0 and mag < math.inf
    m = mag if ok else 1.0
    sub = m < TINY
    m = m * 2.0**54 if sub else m
    bits = f2i(m)
    e = (bits >> 52) - (1023 + 54 if sub else 1023)
    f = i2f((bits & MANT) | ONE_BITS)
    big = f > SQRT2
    f = f * 0.5 if big else f
    k = float(e + 1 if big else e)
    f = f - 1.0
    s = f / (2.0 + f)
    z = s * s
    w = z * z
    t1 = w * (LG2 + w * (LG4 + w * LG6))
    t2 = z * (LG1 + w * (LG3 + w * (LG5 + w * LG7)))
    hfsq = 0.5 * f * f
    ln = k * LN2_HI - ((hfsq - (s * (hfsq + (t2 + t1)) + k * LN2_LO)) - f)
    y = d * (np.floor(ln / d) + 0.5)
    y = y if y >= -LOG_CLIP else -LOG_CLIP
    y = y if y <= LOG_CLIP else LOG_CLIP
    kk = np.floor(y * INV_LN2 + 0.5)
    hi = y - kk * LN2_HI
    lo = kk * LN2_LO
    r = hi - lo
    t = r * r
    c = r - t * (P1 + t * (P2 + t * (P3 + t * (P4 + t * P5))))
    ex = 1.0 - ((lo - (r * c) / (2.0 - c)) - hi)
    ki = int(kk)
    ka = ki >> 1
    q = (ex * i2f((ka + 1023) << 52)) * i2f((ki - ka + 1023) << 52)
    q = math.copysign(q if q <= FMAX else FMAX, a)
    return q if ok else a


@njit(cache=True, error_model="numpy", inline="always")
def q_none(a, d):
    """Exact measurements: ``a``."""
    return a


@njit(cache=True, error_model="numpy", inline="always")
def qz(qcode, a, d):
    """The quantizer of code ``qcode`` (``QUANTIZER_CODES``) of step ``d`` at ``a``."""
    if qcode == 1 or qcode == 4:  # 4, hysteretic: the memoryless first measurement
        return q_uniform(a, d)
    if qcode == 2:
        return q_midtread(a, d)
    if qcode == 3:
        return q_log(a, d)
    return a


@njit(cache=True, error_model="numpy")
def quantize(code: int, d: float, a: float) -> float:
    """Scalar quantizer ``code`` (see ``QUANTIZER_CODES``) of step ``d`` at ``a``."""
    return qz(code, a, d)


@njit(cache=True, error_model="numpy", inline="always")
def stop_code(x, v, thr):
    """Why an entry pair stops a run: 0 in bounds, 1 ``|x| > thr``, 2 ``|v| > thr``,
    3 not finite (``STOP_REASONS``; the highest code of an agent's entries is reported)."""
    if not (math.isfinite(x) and math.isfinite(v)):
        return 3
    if abs(x) > thr:
        return 1
    return 2 if abs(v) > thr else 0


@njit(cache=True, error_model="numpy")
def agent_stop_code(x, v, thr):
    """`stop_code()` of one agent: the highest over its entries ``x``, ``v`` ``(dim,)``."""
    code = 0
    for c in range(x.size):
        code = max(code, stop_code(x[c], v[c], thr))
    return code
