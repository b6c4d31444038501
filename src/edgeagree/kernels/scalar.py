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
from .llvm import f2i, fma, i2f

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
    "qu_brackets",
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


#: `qu_brackets`' relative widening of ``fl(1 / d)``: ``16 u`` (``u = 2^-53``), so that the
#: two factors bracket ``1 / d`` whatever the roundings and lie far enough apart that a sure
#: result is well inside the grid (`q_uniform_r`).
QU_WIDEN = 2.0**-49
#: The steps ``d`` that `q_uniform_r` takes: ``1 / d`` and ``k d`` stay far from overflow and
#: from subnormals.
QU_DMIN, QU_DMAX = 2.0**-500, 2.0**500


@njit(cache=True, error_model="numpy", inline="always")
def qu_brackets(d):
    """`q_uniform_r`'s data for the step ``d``: ``(d / 2, r1, r2, ok)`` with
    ``r1 = fl(r (1 - 2^-49))``, ``r2 = fl(r (1 + 2^-49))``, ``r = fl(1 / d)``, so that
    ``r1 < 1 / d < r2`` exactly and ``r2 - r1 > 28 u / d``, where ``ok``: ``d`` lies in
    ``[QU_DMIN, QU_DMAX]``, the steps the proof of `q_uniform_r` covers (elsewhere the caller
    divides)."""
    r = 1.0 / d
    return 0.5 * d, r * (1.0 - QU_WIDEN), r * (1.0 + QU_WIDEN), QU_DMIN <= d <= QU_DMAX


@njit(cache=True, error_model="numpy", inline="always")
def q_uniform_r(a, d, h, r1, r2):
    """`q_uniform` ``(a, d)`` by two multiplications instead of a division, and whether the
    result is certain to be `q_uniform`'s bits: ``(q, sure)``, for ``(h, r1, r2, True) =
    qu_brackets(d)``; where it is not sure, the caller computes `q_uniform` itself.
    Branch-free, so loops over it vectorise.

    With ``k1 = floor(fl(a r1))``, ``k2 = floor(fl(a r2))``, sure means ``k1 - k2 == 0``, and
    then ``q = fma(d, k1, h)``. Proof, with ``u = 2^-53`` and ``Q = fl(a / d)``:

    * Bracket: ``r <= (1 + u) / d``, so ``r1 <= (1 + u)^2 (1 - 16 u) / d < 1 / d``, and
      likewise ``r2 > 1 / d`` (``r`` and the factors are normal for these steps). So ``a / d``
      lies between ``a r1`` and ``a r2`` (in either order, by the sign of ``a``).
    * Rounding to nearest is monotone (through underflow to a signed zero and overflow to an
      infinity alike), and so is ``floor``: ``floor(Q)`` lies between ``k1`` and ``k2``, and
      equals them when they are equal (as values: ``-0 == 0``, and ``±0 + 1/2`` is ``1/2``).
      A NaN ``a``, or infinite ``k1`` and ``k2``, make ``k1 - k2`` NaN or infinite: not sure.
    * Inside the grid: ``|a r2 - a r1| > 28 u |a / d|`` while each rounding moves a product
      by at most ``u (1 + 17 u) |a / d|``, so equal floors (``|fl(a r1) - fl(a r2)| < 1``)
      need ``26 u |a / d| < 1``: ``|a| < 2^49 d``, so `q_uniform`'s grid test passes and
      ``|k1 + 1/2| d <= 2^550`` does not reach its clamp.
    * Bits: ``k1 + 1/2`` is exact (``|k1| < 2^49``) and ``h = d / 2`` is exact (``d`` normal), so
      ``fma(d, k1, h)`` rounds the same real ``d (k1 + 1/2)`` once, as ``d (floor(Q) + 0.5)``.

    An entry is unsure only where ``a / d`` lies within a relative ``2^-48`` of a cell bound
    (a few in 10^15 of a run's measurements, and the bounds themselves: states on the grid).
    """
    k1 = np.floor(a * r1)
    k2 = np.floor(a * r2)
    return fma(d, k1, h), k1 - k2 == 0.0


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
