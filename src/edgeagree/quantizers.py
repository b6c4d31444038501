"""Quantizers of the measured relative states (Sec. 3.1 and Sec. 4 of the paper).

A quantizer ``q : R -> R`` acts componentwise on a vector (``Q(nu) = [q(nu_1), ...]``). The
paper assumes either an absolute bound ``|q_u(a) - a| <= delta_u`` (uniform) or a relative bound
``|q_l(a) - a| <= delta_l |a|`` (logarithmic). Each [`Quantizer`][edgeagree.quantizers.Quantizer]
carries its *exact*
bounds as data (``abs_bound``, ``rel_bound``) so that the theory can use them.

Kinds (``QUANTIZERS``):

``"uniform"``
    The paper's mid-rise map, Eq. (qus): ``q_u(a) = delta (floor(a / delta) + 1/2)``. Exact
    bound ``sup |q_u(a) - a| = delta / 2`` (the paper only assumes ``<= delta_u``). Not odd:
    ``q_u(-a) != -q_u(a)`` in general, and ``q_u(0) = delta / 2``.
``"midtread"``
    ``q(a) = delta * round(a / delta)``, halves rounded away from zero, so the map is odd and
    ``q(0) = 0``. ``abs_bound = delta / 2``, ``rel_bound = 1`` (``q(a) = 0`` for
    ``|a| < delta / 2``).
``"logarithmic"``
    The paper's odd map of Sec. 4.2: ``q_l(a) = sign(a) exp(q_u(ln |a|))``, ``q_l(0) = 0``, where
    ``delta`` is the step ``delta_u`` of the mid-rise map in the log domain. Since
    ``ln |a|`` lies within ``delta / 2`` of the cell centre, ``q_l(a) / a`` lies in
    ``(exp(-delta/2), exp(delta/2)]`` and the exact relative bound is
    ``rel_bound = exp(delta / 2) - 1``. The paper's relation ``delta_l = 1 - exp(-delta_u)`` is
    kept as `Quantizer.paper_delta_l`; it is an upper bound of the true one only for
    ``delta_u <= 2 ln(golden ratio) ~ 0.962`` (and is not tight: for ``delta_u = 0.01`` it is
    ``0.00995`` against the exact ``0.00501``).
``"hysteretic"``
    A stateful uniform quantizer (after Ceragioli, De Persis and Frasca, Automatica 2011):
    the levels of the mid-rise map, ``l_k = (k + 1/2) delta``, and each measured scalar keeps
    its level ``k`` until it leaves the band ``(l_k - w, l_k + w)``, ``w = delta (1/2 + eta)``,
    ``0 < eta <= 1/2`` (``quantizer.eta``, default 0.25). The first measurement takes the
    mid-rise cell ``k = floor(a / delta)``; a value that leaves the band moves ``k`` to the
    nearest level whose band holds it (upwards ``k = floor(a / delta - eta)``, downwards
    ``k = ceil(a / delta + eta) - 1``), the closed form of stepping band by band. A switch
    back needs the value to travel ``2 eta delta``: no surface has both neighbouring fields
    pointing into it, hence no sliding mode and no chattering. ``abs_bound = delta (1/2 +
    eta)``, attained at the band edges; ``rel_bound = inf``. Being stateful it is applied with
    [Quantizer.initial_state][edgeagree.quantizers.Quantizer.initial_state] and
    [Quantizer.update][edgeagree.quantizers.Quantizer.update]; calling it is the memoryless
    first measurement.
``"none"``
    Exact measurements, ``q(a) = a``.

Floating point (tested in ``tests/properties/test_quantizer_bounds.py``):

* ``nan`` maps to ``nan`` and ``+-inf`` to ``+-inf`` for every kind.
* Uniform and mid-tread: where ``|a| >= 2**52 delta`` the float spacing at ``a`` exceeds
  ``delta / 2``, the grid cannot be represented, and ``q(a) = a`` (zero error); this also keeps
  ``a / delta`` from overflowing. A result that would overflow is clipped to ``+-float max``,
  which moves it towards ``a``, so the bound still holds.
* Hysteretic: the same grid. A measurement with ``|a| >= 2**52 delta`` (or NaN, inf) is passed
  on as ``a`` and leaves the level index ``k`` as it was; the first measurement's index is
  ``floor(a / delta)`` clamped to ``[-2**52, 2**52]`` (NaN: 0), so a value that starts beyond
  the grid and comes back into it is met from the grid's edge on its side. Every index stays
  within ``2**52 + 1`` of 0: an exact float and an int64, in numpy and the compiled kernel
  alike (they agree bit for bit).
* Logarithmic: zero maps to zero; subnormal inputs are quantized like any other (``ln`` of a
  subnormal is finite) but the result is rounded to the sparse subnormal grid, so the relative
  bound holds there only up to an absolute error of half the smallest subnormal (``2**-1075``).
  ``exp`` of a cell centre above ``ln(float max)`` is clipped to ``float max``. Because
  ``ln |a|`` is known only to an absolute ``~ulp(ln |a|)``, the computed relative error can
  exceed ``rel_bound`` by a few ``ulp(|ln |a|| + delta)``: about ``1e-13`` at the ends of the
  float range.
* Logarithmic, which ``ln`` and ``exp``: not the C library's but fdlibm's algorithms (below 1
  ulp) written out as a fixed sequence of IEEE operations, identically here and in the compiled
  kernel. So the cell that ``a`` falls in, which depends on the last bit of ``ln |a|`` near a
  cell boundary, is the same in both, and they agree bit for bit everywhere.

The numba kernel evaluates the same formulas from `Quantizer.code` (see
``edgeagree.kernels``).
"""

from __future__ import annotations

import math
from collections.abc import Callable
from dataclasses import dataclass
from typing import Any

import numpy as np
from numpy.typing import ArrayLike, NDArray

from ._fdlibm import (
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
from ._validate import real_scalar
from .errors import ConfigError, UnknownChoiceError

__all__ = [
    "DEFAULT_ETA",
    "GRID_LIMIT",
    "QUANTIZERS",
    "QUANTIZER_CODES",
    "Quantizer",
    "make_quantizer",
]

#: ``|a| / delta`` beyond which the uniform grids are finer than the floats: ``q(a) = a`` there.
GRID_LIMIT = 2.0**52

_FMAX = float(np.finfo(np.float64).max)

#: Integer codes used by the compiled kernel.
QUANTIZER_CODES: dict[str, int] = {
    "none": 0,
    "uniform": 1,
    "midtread": 2,
    "logarithmic": 3,
    "hysteretic": 4,
}

#: The default hysteresis parameter ``eta`` of the hysteretic quantizer.
DEFAULT_ETA = 0.25


def _q_none(a: NDArray[np.float64], delta: float) -> NDArray[np.float64]:
    return a.copy()


def _q_uniform(a: NDArray[np.float64], delta: float) -> NDArray[np.float64]:
    with np.errstate(over="ignore", invalid="ignore"):
        q = delta * (np.floor(a / delta) + 0.5)
    q = np.clip(q, -_FMAX, _FMAX)
    return np.where(np.abs(a) >= GRID_LIMIT * delta, a, q)


def _q_midtread(a: NDArray[np.float64], delta: float) -> NDArray[np.float64]:
    with np.errstate(over="ignore", invalid="ignore"):
        q = delta * np.copysign(np.floor(np.abs(a) / delta + 0.5), a)
    q = np.clip(q, -_FMAX, _FMAX)
    return np.where(np.abs(a) >= GRID_LIMIT * delta, a, q)


def _q_logarithmic(a: NDArray[np.float64], delta: float) -> NDArray[np.float64]:
    mag = np.abs(a)
    ok = (mag > 0.0) & (mag < np.inf)
    m = np.where(ok, mag, 1.0)
    sub = m < TINY
    m = m * np.where(sub, 2.0**54, 1.0)  # exact; as "m * 2**54 if sub else m"
    bits = m.view(np.int64)
    e = (bits >> 52) - np.where(sub, 1023 + 54, 1023)
    f = ((bits & MANT) | ONE_BITS).view(np.float64)  # |a| = f 2**e, 1 <= f < 2
    big = f > SQRT2
    f = np.where(big, f * 0.5, f)
    k = np.where(big, e + 1, e).astype(np.float64)
    f = f - 1.0
    s = f / (2.0 + f)
    z = s * s
    w = z * z
    t1 = w * (LG2 + w * (LG4 + w * LG6))
    t2 = z * (LG1 + w * (LG3 + w * (LG5 + w * LG7)))
    hfsq = 0.5 * f * f
    ln = k * LN2_HI - ((hfsq - (s * (hfsq + (t2 + t1)) + k * LN2_LO)) - f)
    y = delta * (np.floor(ln / delta) + 0.5)  # the cell centre q_u(ln |a|), Eq. (qus)
    y = np.minimum(np.maximum(y, -LOG_CLIP), LOG_CLIP)
    kk = np.floor(y * INV_LN2 + 0.5)
    hi = y - kk * LN2_HI
    lo = kk * LN2_LO
    r = hi - lo
    t = r * r
    c = r - t * (P1 + t * (P2 + t * (P3 + t * (P4 + t * P5))))
    ex = 1.0 - ((lo - (r * c) / (2.0 - c)) - hi)  # exp(r)
    ki = kk.astype(np.int64)
    ka = ki >> 1
    two_a = ((ka + 1023) << 52).view(np.float64)
    two_b = ((ki - ka + 1023) << 52).view(np.float64)
    with np.errstate(over="ignore"):
        q = (ex * two_a) * two_b  # exp(y) = exp(r) 2**kk, in two normal factors
    q = np.copysign(np.minimum(q, _FMAX), a)
    return np.where(ok, q, a)


_IMPL: dict[str, Callable[[NDArray[np.float64], float], NDArray[np.float64]]] = {
    "none": _q_none,
    "uniform": _q_uniform,
    "midtread": _q_midtread,
    "logarithmic": _q_logarithmic,
    "hysteretic": _q_uniform,  # the first measurement: the mid-rise cell
}


@dataclass(frozen=True)
class Quantizer:
    """A componentwise quantizer with its exact error bounds.

    Build one with [`make_quantizer()`][edgeagree.quantizers.make_quantizer].

    Attributes
    ----------
    kind : str
        One of ``QUANTIZERS``.
    delta : float
        The quantization step (for ``"logarithmic"``: the step ``delta_u`` in the log domain).
    abs_bound : float
        ``sup_a |q(a) - a|`` (``inf`` when unbounded).
    rel_bound : float
        ``sup_a |q(a) - a| / |a|`` (``inf`` when unbounded).
    paper_delta_l : float or None
        For ``"logarithmic"``: the paper's ``delta_l = 1 - exp(-delta_u)`` (Sec. 4.2).
    code : int
        The integer code of ``kind`` in the compiled kernel.
    eta : float
        For ``"hysteretic"``: the hysteresis parameter (band half-width ``delta (1/2 + eta)``);
        ``0`` otherwise.

    Examples
    --------
    >>> q = make_quantizer("uniform", 1.0)
    >>> q([0.0, 0.3, -0.3, 1.7]).tolist()
    [0.5, 0.5, -0.5, 1.5]
    >>> q.abs_bound
    0.5
    """

    kind: str
    delta: float
    abs_bound: float
    rel_bound: float
    paper_delta_l: float | None
    code: int
    eta: float = 0.0

    @property
    def stateful(self) -> bool:
        """True for quantizers with memory (``"hysteretic"``)."""
        return self.kind == "hysteretic"

    def initial_state(self, a: ArrayLike) -> NDArray[np.int64]:
        """Hysteretic only: the level indices of first measurements ``a``.

        ``floor(a / delta)`` clamped to ``[-2^52, 2^52]`` (``GRID_LIMIT``), and ``0`` for
        NaN. Inside the grid (``|a| < 2^52 delta``) that is the mid-rise cell; beyond it, and
        for ``+-inf``, the index just past the grid on ``a``'s side, so that a value coming
        back into the grid steps down (or up) to it as from the grid's edge. Every index
        stays an exact float and an int64 (the compiled kernel applies the same rule).

        Examples
        --------
        >>> q = make_quantizer("hysteretic", 1.0)
        >>> q.initial_state([2.7, -0.3, 1e300, -np.inf, np.nan]).tolist()
        [2, -1, 4503599627370496, -4503599627370496, 0]
        """
        with np.errstate(over="ignore", invalid="ignore"):
            k = np.clip(
                np.floor(np.asarray(a, dtype=np.float64) / self.delta), -GRID_LIMIT, GRID_LIMIT
            )
        return np.where(np.isnan(k), 0.0, k).astype(np.int64)

    def update(self, a: ArrayLike, k: ArrayLike) -> tuple[NDArray[np.float64], NDArray[np.int64]]:
        """Hysteretic only: one measurement ``a`` with states ``k``: ``(levels, new states)``.

        Examples
        --------
        >>> q = make_quantizer("hysteretic", 1.0)
        >>> lev, k = q.update([1.3, 0.9, -0.3, 7.2], [0, 0, 0, 0])
        >>> lev.tolist(), k.tolist()
        ([1.5, 0.5, -0.5, 6.5], [1, 0, -1, 6])
        """
        av = np.asarray(a, dtype=np.float64)
        kk = np.array(k, dtype=np.int64, copy=True)
        d, eta = self.delta, self.eta
        w = d * (0.5 + eta)
        on_grid = np.abs(av) < GRID_LIMIT * d  # False for NaN and inf too
        with np.errstate(over="ignore", invalid="ignore"):  # a / d beyond the grid: unused
            lev = (kk + 0.5) * d
            up, down = on_grid & (av >= lev + w), on_grid & (av <= lev - w)
            # the closed form, then the rule's own comparisons decide the ties of rounding:
            # the lowest level above k (the highest below) whose band holds a
            c = np.where(up, np.floor(av / d - eta), np.where(down, np.ceil(av / d + eta) - 1, kk))
            c = c.astype(np.int64)
            for _ in range(2):
                c = np.where(up & (av >= (c + 0.5) * d + w), c + 1, c)
                c = np.where(up & (c - 1 >= kk) & (av < (c - 0.5) * d + w), c - 1, c)
                c = np.where(down & (av <= (c + 0.5) * d - w), c - 1, c)
                c = np.where(down & (c + 1 <= kk) & (av > (c + 1.5) * d - w), c + 1, c)
            kk = c
        return np.where(on_grid, (kk + 0.5) * d, av), kk

    def __call__(self, a: ArrayLike) -> NDArray[np.float64]:
        """Quantize ``a`` componentwise.

        Parameters
        ----------
        a : array_like of float, any shape

        Returns
        -------
        ndarray of float64, same shape as ``a``
        """
        return _IMPL[self.kind](np.asarray(a, dtype=np.float64), self.delta)

    def error_bound(self, a: ArrayLike) -> NDArray[np.float64]:
        """Pointwise bound ``min(abs_bound, rel_bound |a|)`` on ``|q(a) - a|``."""
        mag = np.abs(np.asarray(a, dtype=np.float64))
        with np.errstate(invalid="ignore"):
            rel = np.where(mag == 0.0, 0.0, self.rel_bound * mag)
        return np.minimum(self.abs_bound, rel)


def _bounds(kind: str, delta: float, eta: float) -> tuple[float, float, float | None]:
    if kind == "none":
        return 0.0, 0.0, None
    if kind == "uniform":
        return delta / 2.0, math.inf, None
    if kind == "midtread":
        return delta / 2.0, 1.0, None
    if kind == "hysteretic":
        return delta * (0.5 + eta), math.inf, None
    rel = math.inf if delta / 2.0 > 709.0 else math.expm1(delta / 2.0)
    return math.inf, rel, -math.expm1(-delta)


#: The registered quantizer kinds, each mapped to a short description.
QUANTIZERS: dict[str, str] = {
    "uniform": "mid-rise delta*(floor(a/delta)+1/2), Eq. (qus)",
    "midtread": "delta*round(a/delta), odd",
    "logarithmic": "sign(a)*exp(q_u(ln|a|)), Sec. 4.2",
    "hysteretic": "mid-rise levels kept until the value leaves a band (stateful)",
    "none": "exact measurements",
}


def _check_delta(delta: Any) -> float:
    real_scalar("quantizer.delta", delta)
    try:
        d = float(delta)
    except (TypeError, ValueError):
        raise ConfigError(
            f"expected a positive number, got {delta!r}", field="quantizer.delta"
        ) from None
    if not (math.isfinite(d) and d >= TINY):
        raise ConfigError(
            f"expected a positive finite step (>= {TINY:.3g}), got {d!r}; "
            "set quantizer.delta to the quantization interval, e.g. 0.1",
            field="quantizer.delta",
        )
    return d


def make_quantizer(kind: str, delta: float, eta: float | None = None) -> Quantizer:
    """Return the quantizer ``kind`` with step ``delta``.

    Parameters
    ----------
    kind : {"uniform", "midtread", "logarithmic", "hysteretic", "none"}
    delta : float
        Positive finite step. For ``"logarithmic"`` it is ``delta_u`` of the mid-rise map in the
        log domain (Sec. 4.2). Ignored (any value accepted) for ``"none"``.
    eta : float, optional
        ``"hysteretic"`` only: the hysteresis parameter in ``(0, 1/2]`` (default
        ``DEFAULT_ETA = 0.25``); refused for the other kinds.

    Raises
    ------
    UnknownChoiceError
        If ``kind`` is not registered; the message lists the valid kinds.
    ConfigError
        If ``delta`` is not a positive finite normal float (field ``quantizer.delta``).

    Examples
    --------
    >>> q = make_quantizer("logarithmic", 0.01)
    >>> round(q.rel_bound, 7), round(q.paper_delta_l, 7)
    (0.0050125, 0.0099502)
    """
    if kind not in QUANTIZERS:
        raise UnknownChoiceError(
            f"unknown quantizer {kind!r}; valid kinds are {', '.join(sorted(QUANTIZERS))}",
            field="quantizer.kind",
        )
    d = float(delta) if kind == "none" else _check_delta(delta)
    e = _check_eta(kind, eta)
    abs_b, rel_b, paper = _bounds(kind, d, e)
    return Quantizer(kind, d, abs_b, rel_b, paper, QUANTIZER_CODES[kind], e)


def _check_eta(kind: str, eta: Any) -> float:
    if kind != "hysteretic":
        if eta is not None:
            raise ConfigError(
                f"eta is the hysteresis of the 'hysteretic' quantizer, not of {kind!r}; remove "
                "it or set quantizer.kind = 'hysteretic'",
                field="quantizer.eta",
            )
        return 0.0
    e = DEFAULT_ETA if eta is None else eta
    if isinstance(e, bool) or not isinstance(e, int | float) or not 0.0 < float(e) <= 0.5:
        raise ConfigError(
            f"expected a hysteresis parameter in (0, 1/2], got {eta!r}; 0.25 is a common choice",
            field="quantizer.eta",
        )
    return float(e)
