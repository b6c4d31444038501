"""Fixed-step explicit Runge-Kutta methods as Butcher tableaux.

A method with ``s`` stages advances ``y' = F(t, y)`` by

$$
k_i = F\\Big(t + c_i h,\\ y + h \\sum_{j<i} a_{ij} k_j\\Big), \\qquad
y_{n+1} = y_n + h \\sum_i b_i k_i .
$$

[`ButcherTableau`][edgeagree.integrators.ButcherTableau] checks its own invariants (row sums ``c_i =
sum_j a_ij``,
``sum_i b_i = 1``, ``a`` strictly lower triangular for an explicit method). The compiled
kernel receives ``a``, ``b``, ``c`` as arrays, so a new method is data, not code.

On the quantized right-hand side
--------------------------------
The closed loop of Eq. (dyn1) is discontinuous: ``Q`` jumps where a measured difference crosses
a cell boundary. A fixed-step method then integrates the *sampled* vector field: each stage
evaluates ``Q`` where it lands, so the local error near a switch is ``O(h)`` whatever the
order, and sliding motions along a switching surface become chattering of amplitude ``O(h)``.
The order of a method shows only between switches (and for ``"none"``). Check a result with
[step_refinement_check][edgeagree.simulation.step_refinement_check], which reruns at ``dt / 2``.
"""

from __future__ import annotations

from collections.abc import Callable
from dataclasses import dataclass

import numpy as np
from numpy.typing import ArrayLike, NDArray

from .errors import ConfigError, UnknownChoiceError

__all__ = ["METHODS", "ButcherTableau", "get_method", "rk_step"]


@dataclass(frozen=True, eq=False)
class ButcherTableau:
    """An explicit Runge-Kutta method.

    Parameters
    ----------
    name : str
    a : (s, s) array_like of float
        Strictly lower triangular stage coefficients.
    b : (s,) array_like of float
        Weights, summing to 1.
    c : (s,) array_like of float
        Nodes, ``c_i = sum_j a_ij``.
    order : int
        Classical order of accuracy (on smooth problems).

    Raises
    ------
    ConfigError
        If an invariant fails; the message names it.

    Examples
    --------
    >>> METHODS["rk4"].stages, METHODS["rk4"].order
    (4, 4)
    """

    name: str
    a: NDArray[np.float64]
    b: NDArray[np.float64]
    c: NDArray[np.float64]
    order: int

    def __post_init__(self) -> None:
        a, b, c = (np.array(m, dtype=np.float64) for m in (self.a, self.b, self.c))
        s = b.size
        if a.shape != (s, s) or c.shape != (s,) or b.shape != (s,):
            raise ConfigError(
                f"expected a (s, s), b (s,), c (s,), got {a.shape}, {b.shape}, {c.shape}",
                field=f"ButcherTableau({self.name}).a",
            )
        if np.any(np.triu(a) != 0):
            raise ConfigError(
                "an explicit method needs a strictly lower-triangular 'a'",
                field=f"ButcherTableau({self.name}).a",
            )
        if not np.allclose(a.sum(axis=1), c, rtol=0, atol=1e-14):
            raise ConfigError(
                f"row sums of 'a' {a.sum(axis=1).tolist()} must equal c {c.tolist()}",
                field=f"ButcherTableau({self.name}).c",
            )
        if abs(b.sum() - 1.0) > 1e-14:
            raise ConfigError(
                f"weights 'b' must sum to 1, got {b.sum()!r}",
                field=f"ButcherTableau({self.name}).b",
            )
        for name, m in (("a", a), ("b", b), ("c", c)):
            m.setflags(write=False)
            object.__setattr__(self, name, m)

    @property
    def stages(self) -> int:
        """``s``, the number of stages."""
        return int(self.b.size)


def _tableau(name: str, a: ArrayLike, b: ArrayLike, order: int) -> ButcherTableau:
    A = np.asarray(a, dtype=np.float64)
    return ButcherTableau(name, A, np.asarray(b, dtype=np.float64), A.sum(axis=1), order)


#: The registered methods: explicit Euler, Heun (explicit trapezoid) and classical RK4.
METHODS: dict[str, ButcherTableau] = {
    "euler": _tableau("euler", [[0.0]], [1.0], 1),
    "heun": _tableau("heun", [[0.0, 0.0], [1.0, 0.0]], [0.5, 0.5], 2),
    "rk4": _tableau(
        "rk4",
        [[0.0, 0.0, 0.0, 0.0], [0.5, 0.0, 0.0, 0.0], [0.0, 0.5, 0.0, 0.0], [0.0, 0.0, 1.0, 0.0]],
        [1.0 / 6, 1.0 / 3, 1.0 / 3, 1.0 / 6],
        4,
    ),
}


def get_method(name: str | ButcherTableau) -> ButcherTableau:
    """Return the tableau ``name`` (a tableau is returned as is).

    Raises
    ------
    UnknownChoiceError
        If ``name`` is not a key of ``METHODS``; the message lists them.
    """
    if isinstance(name, ButcherTableau):
        return name
    if name not in METHODS:
        raise UnknownChoiceError(
            f"unknown integration method {name!r}; valid methods are {', '.join(sorted(METHODS))}",
            field="simulation.method",
        )
    return METHODS[name]


def rk_step(
    F: Callable[[float, NDArray[np.float64]], ArrayLike],
    t: float,
    y: NDArray[np.float64],
    h: float,
    tab: ButcherTableau,
) -> NDArray[np.float64]:
    """One step of ``tab`` for ``y' = F(t, y)`` (plain numpy; a reference for tests).

    Parameters
    ----------
    F : callable ``(t, y) -> array shaped like y``
    t : float
    y : ndarray, any shape
    h : float
    tab : ButcherTableau

    Returns
    -------
    ndarray shaped like ``y``

    Examples
    --------
    >>> float(rk_step(lambda t, y: -y, 0.0, np.array(1.0), 0.1, METHODS["euler"]))
    0.9
    """
    k: list[NDArray[np.float64]] = []
    for i in range(tab.stages):
        yi = y + h * sum((tab.a[i, j] * k[j] for j in range(i)), np.zeros_like(y))
        k.append(np.asarray(F(t + tab.c[i] * h, yi)))
    return y + h * sum((tab.b[i] * k[i] for i in range(tab.stages)), np.zeros_like(y))
