"""Quantizer cells as switching geometry for the event engine (Sec. 3.1 of the paper).

Each measured scalar ``a`` (a component of ``x_e`` or ``v_e``) lies in a *cell* of its
quantizer, an interval ``[lo, hi)`` on which ``q(a)`` is constant (its *level*). The event
engine tracks the cell of every channel as a pair of integers ``(s, k)`` instead of re-quantizing
the state, so that a channel sitting exactly on a boundary has a well defined cell (the one it
is moving into).

Kinds and their cells:

* ``"uniform"`` (Eq. (qus)): ``(1, k)`` is ``[k delta, (k+1) delta)``, level
  ``(k + 1/2) delta``.
* ``"midtread"``: ``(1, k)`` is ``[(k - 1/2) delta, (k + 1/2) delta)``, level ``k delta``.
* ``"logarithmic"`` (Sec. 4.2): ``(1, k)`` is ``[exp(k delta), exp((k+1) delta))`` with level
  ``exp((k + 1/2) delta)``, ``(-1, k)`` its mirror image. The cells accumulate at ``0``; below
  ``|a| < r_0 = exp(k_0 delta)`` (the *fine zone*, ``(0, 0)``) the engine uses ``q(a) = a``,
  which differs from the true map by at most ``rel_bound * r_0`` (set by ``log_floor``).
* ``"none"``: one cell ``(0, 0)``, the whole line, ``q(a) = a``.
* ``"hysteretic"`` (see [edgeagree.quantizers][]): ``(1, k)`` keeps the level
  ``(k + 1/2) delta`` on the band ``[level - delta (1/2 + eta), level + delta (1/2 + eta)]``;
  the bands overlap, so leaving one lands strictly inside the next.

A cell of identity type (``s = 0`` for ``"logarithmic"`` and ``"none"``) has ``q(a) = a``.
"""

from __future__ import annotations

import math
from dataclasses import dataclass

import numpy as np
from numpy.typing import NDArray

__all__ = ["CellGrid"]

_KINDS = ("none", "uniform", "midtread", "logarithmic", "hysteretic")


@dataclass(frozen=True)
class CellGrid:
    """The cells of one quantizer kind.

    Attributes
    ----------
    kind : str
        One of ``"none"``, ``"uniform"``, ``"midtread"``, ``"logarithmic"``, ``"hysteretic"``.
    delta : float
        The step (log-domain step for ``"logarithmic"``).
    eta : float
        Hysteresis parameter (``"hysteretic"`` only).
    log_floor : float
        Upper bound of the fine-zone radius ``r_0`` (``"logarithmic"`` only).
    """

    kind: str
    delta: float
    eta: float = 0.0
    log_floor: float = 1e-6

    @property
    def slides(self) -> bool:
        """Whether the channels can slide on a boundary (False for overlapping bands)."""
        return self.kind in ("uniform", "midtread", "logarithmic")

    @property
    def k0(self) -> int:
        """Index of the lowest logarithmic cell above the fine zone."""
        return math.floor(math.log(self.log_floor) / self.delta)

    def locate(self, a: float) -> tuple[int, int]:
        """The cell ``(s, k)`` that contains ``a``."""
        d = self.delta
        if self.kind == "none":
            return 0, 0
        if self.kind in ("uniform", "hysteretic"):
            return 1, math.floor(a / d)
        if self.kind == "midtread":
            return 1, math.floor(a / d + 0.5)
        if abs(a) < math.exp(self.k0 * d):
            return 0, 0
        return (1 if a > 0 else -1), max(math.floor(math.log(abs(a)) / d), self.k0)

    def bounds(self, s: int, k: int) -> tuple[float, float, float]:
        """``(lo, hi, level)`` of cell ``(s, k)``; ``level`` is NaN for an identity cell."""
        d = self.delta
        if self.kind == "none":
            return -math.inf, math.inf, math.nan
        if self.kind == "uniform":
            return k * d, (k + 1) * d, (k + 0.5) * d
        if self.kind == "midtread":
            return (k - 0.5) * d, (k + 0.5) * d, k * d
        if self.kind == "hysteretic":
            lev = (k + 0.5) * d
            w = d * (0.5 + self.eta)
            return lev - w, lev + w, lev
        if s == 0:
            r0 = math.exp(self.k0 * d)
            return -r0, r0, math.nan
        lo, hi, lev = math.exp(k * d), math.exp((k + 1) * d), math.exp((k + 0.5) * d)
        return (lo, hi, lev) if s > 0 else (-hi, -lo, -lev)

    def bounds_arrays(
        self, s: NDArray[np.int64], k: NDArray[np.int64]
    ) -> tuple[NDArray[np.float64], NDArray[np.float64], NDArray[np.float64]]:
        """[bounds][edgeagree.simulation.events.cells.CellGrid.bounds] of many cells at once."""
        d = self.delta
        kf = k.astype(np.float64)
        if self.kind == "none":
            inf = np.full(kf.shape, np.inf)
            return -inf, inf, np.full(kf.shape, np.nan)
        if self.kind == "uniform":
            return kf * d, (kf + 1.0) * d, (kf + 0.5) * d
        if self.kind == "midtread":
            return (kf - 0.5) * d, (kf + 0.5) * d, kf * d
        if self.kind == "hysteretic":
            lev = (kf + 0.5) * d
            w = d * (0.5 + self.eta)
            return lev - w, lev + w, lev
        lo, hi, lev = np.exp(kf * d), np.exp((kf + 1.0) * d), np.exp((kf + 0.5) * d)
        r0 = math.exp(self.k0 * d)
        pos, neg = s > 0, s < 0
        out_lo = np.where(pos, lo, np.where(neg, -hi, -r0))
        out_hi = np.where(pos, hi, np.where(neg, -lo, r0))
        out_lev = np.where(pos, lev, np.where(neg, -lev, np.nan))
        return out_lo, out_hi, out_lev

    def step(self, s: int, k: int, up: bool) -> tuple[int, int]:
        """The cell entered on leaving ``(s, k)`` through its upper (``up``) or lower bound."""
        if self.kind != "logarithmic":
            return s, k + (1 if up else -1)
        if s == 0:
            return (1 if up else -1), self.k0
        outward = up == (s > 0)
        if outward:
            return s, k + 1
        return (s, k - 1) if k > self.k0 else (0, 0)

    def level_at(self, s: int, k: int, a: float) -> float:
        """``q(a)`` for ``a`` in (or on the boundary of) cell ``(s, k)``."""
        lev = self.bounds(s, k)[2]
        return a if math.isnan(lev) else lev

    def quantize(self, a: NDArray[np.float64]) -> NDArray[np.float64]:
        """The memoryless map ``q(a)`` of these cells (identity in the fine zone)."""
        out = np.empty_like(a)
        for idx, val in np.ndenumerate(a):
            s, k = self.locate(float(val))
            out[idx] = self.level_at(s, k, float(val))
        return out
