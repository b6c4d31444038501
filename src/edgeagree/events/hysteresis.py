"""A hysteretic uniform quantizer (after Ceragioli, De Persis and Frasca, Automatica 2011).

Each measured scalar keeps its last level until it leaves a band around it. With step
``delta`` and hysteresis parameter ``eta`` in ``(0, 1/2]``, the levels are those of the paper's
mid-rise map, Eq. (qus), ``l_k = (k + 1/2) delta``, and the state ``k`` of a channel changes by
the rule

$$
k \\leftarrow k + 1 \\ \\text{ when } a \\ge l_k + \\delta (1/2 + \\eta), \\qquad
k \\leftarrow k - 1 \\ \\text{ when } a \\le l_k - \\delta (1/2 + \\eta),
$$

applied until ``a`` lies inside the band of ``k``. The initial state is the mid-rise cell
``k = floor(a / delta)``. For ``eta = 0`` this is the mid-rise quantizer; for ``eta > 0`` a
switch up lands at distance ``delta (1/2 - eta)`` above the new level's lower band edge
``l_{k+1} - delta (1/2 + eta)``, so ``a`` must travel ``2 eta delta`` before switching back:
there is no surface where both neighbouring fields point in, hence no sliding mode and no
chattering. The price is a larger error bound, ``|q(a) - a| <= delta (1/2 + eta)``
(``abs_bound``), attained at the band edges.
"""

from __future__ import annotations

import math
from dataclasses import dataclass

import numpy as np
from numpy.typing import ArrayLike, NDArray

from ..errors import ConfigError

__all__ = ["HystereticQuantizer", "hysteretic_update", "make_hysteretic"]


@dataclass(frozen=True)
class HystereticQuantizer:
    """The hysteretic quantizer with its exact error bound.

    Build one with [make_hysteretic][edgeagree.events.hysteresis.make_hysteretic].

    Attributes
    ----------
    kind : str
        Always ``"hysteretic"``.
    delta : float
        The level spacing.
    eta : float
        The hysteresis parameter: the band half-width is ``delta (1/2 + eta)``.
    abs_bound : float
        ``delta (1/2 + eta)``, the sup of ``|q(a) - a|`` along any trajectory.
    rel_bound : float
        ``inf`` (``q`` does not vanish at ``0``).
    """

    kind: str
    delta: float
    eta: float
    abs_bound: float
    rel_bound: float

    def initial_state(self, a: ArrayLike) -> NDArray[np.int64]:
        """The level indices ``k = floor(a / delta)`` of first measurements ``a``."""
        return np.floor(np.asarray(a, dtype=np.float64) / self.delta).astype(np.int64)

    def level(self, k: ArrayLike) -> NDArray[np.float64]:
        """The levels ``(k + 1/2) delta`` of states ``k``."""
        return (np.asarray(k, dtype=np.float64) + 0.5) * self.delta


def hysteretic_update(
    q: HystereticQuantizer, a: ArrayLike, k: ArrayLike
) -> tuple[NDArray[np.float64], NDArray[np.int64]]:
    """One measurement of the stateful map: new levels and states.

    Parameters
    ----------
    q : HystereticQuantizer
    a : array_like of float, any shape
        The measured values.
    k : array_like of int, same shape
        The states before the measurement (from ``q.initial_state`` at the first one).

    Returns
    -------
    level : ndarray of float64
        ``q(a)`` after the update.
    k : ndarray of int64
        The updated states (elementwise; a jump over several bands, as in a sampled-data loop
        with a long period, steps band by band until ``a`` is inside).

    Examples
    --------
    >>> hq = make_hysteretic(1.0, 0.25)
    >>> lev, k = hysteretic_update(hq, [1.3, 0.9, -0.3], [0, 0, 0])
    >>> lev.tolist(), k.tolist()
    ([1.5, 0.5, -0.5], [1, 0, -1])
    """
    av = np.asarray(a, dtype=np.float64)
    kk = np.array(k, dtype=np.int64, copy=True)
    w = q.delta * (0.5 + q.eta)
    while True:  # one band at a time, as the rule says; terminates since a is finite
        lev = (kk + 0.5) * q.delta
        up, down = av >= lev + w, av <= lev - w
        if not (up.any() or down.any()):
            break
        kk = kk + up.astype(np.int64) - down.astype(np.int64)
    levels: NDArray[np.float64] = (kk + 0.5).astype(np.float64) * q.delta
    return levels, kk


def make_hysteretic(delta: float, eta: float = 0.25) -> HystereticQuantizer:
    """Return the hysteretic quantizer with level spacing ``delta`` and hysteresis ``eta``.

    Parameters
    ----------
    delta : float
        Positive finite level spacing.
    eta : float
        Hysteresis parameter in ``(0, 1/2]``.

    Raises
    ------
    ConfigError
        If ``delta`` is not positive and finite (field ``quantizer.delta``) or ``eta`` is not in
        ``(0, 1/2]`` (field ``quantizer.eta``).

    Examples
    --------
    >>> make_hysteretic(1.0, 0.25).abs_bound
    0.75
    """
    d, e = float(delta), float(eta)
    if not (math.isfinite(d) and d > 0.0):
        raise ConfigError(
            f"expected a positive finite step, got {delta!r}", field="quantizer.delta"
        )
    if not (0.0 < e <= 0.5):
        raise ConfigError(
            f"expected a hysteresis parameter in (0, 1/2], got {eta!r}; 0.25 is a common choice",
            field="quantizer.eta",
        )
    return HystereticQuantizer("hysteretic", d, e, d * (0.5 + e), math.inf)
