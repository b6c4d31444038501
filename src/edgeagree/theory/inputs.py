"""The inputs of the analysis of Theorem 1: the validators and the size limit.

Each validator checks one argument of [analyze][edgeagree.theory.analyze] and returns it; a
bad value raises [ConfigError][edgeagree.errors.ConfigError] naming the parameter.
[as_edge_space][edgeagree.theory.as_edge_space] turns a digraph into its spanning-tree
decomposition (Sec. 2 of the paper) and refuses graphs too large for the dense analysis.
"""

from __future__ import annotations

import math
from typing import Any, Literal

import numpy as np
from numpy.typing import ArrayLike, NDArray

from .._validate import real_scalar
from ..edgespace import EdgeSpace, decompose
from ..errors import ConfigError, TooLargeError
from ..graph import Digraph

__all__ = [
    "DEFAULT_RADIUS",
    "THEORY_MAX",
    "as_edge_space",
    "readonly",
    "validate_delta_l",
    "validate_positive",
    "validate_sigma",
    "validate_xi",
]

#: Largest number of tree edges ``N - 1`` for which the dense O(N^3) analysis runs: one
#: Lyapunov solve (Bartels-Stewart on a real Schur form of ``L_hat_e``, about 90 % of the time)
#: and one symmetric eigenvalue problem of size ``N - 1``. Measured on the 2-core development
#: machine (a path graph, loaded by other work): ``analyze`` takes about 3 s at ``N = 500``,
#: 6 s at 1000 and 17-20 s at 1500; 3000 would take 3 minutes or more. The limit keeps the
#: largest accepted graph well under a minute.
THEORY_MAX = 1500

#: Default radius ``r`` of the convergence-time estimate (remark after the proof).
DEFAULT_RADIUS = 1e-2

Array = NDArray[np.float64]
Variant = Literal["printed", "corrected"]


def readonly(a: ArrayLike) -> Array:
    """A float64 copy of ``a`` that cannot be written to (the matrices of frozen results)."""
    out = np.array(a, dtype=np.float64)
    out.setflags(write=False)
    return out


def validate_sigma(sigma: Any, name: str = "sigma") -> float:
    """Return ``sigma`` as a float after checking that it is finite and positive."""
    real_scalar(name, sigma)
    try:
        s = float(sigma)
    except (TypeError, ValueError):
        raise ConfigError(f"expected a positive number, got {sigma!r}", field=name) from None
    if not (math.isfinite(s) and s > 0.0):
        raise ConfigError(
            f"expected a finite sigma > 0 (alpha = sigma^2, beta = sigma^3), got {sigma!r}; "
            "Theorem 1 needs sigma > 1 in any case",
            field=name,
        )
    return s


def validate_xi(xi: Any, name: str = "xi") -> tuple[float, float]:
    """Return ``(xi_1, xi_2)`` after checking that both are finite and non-negative."""
    real_scalar(name, xi, "a pair (xi_1, xi_2) of Lipschitz constants")
    try:
        items = list(xi)
        for v in items:
            real_scalar(name, v, "a Lipschitz constant")
        a, b = (float(v) for v in items)
    except ConfigError:
        raise
    except (TypeError, ValueError):
        raise ConfigError(
            f"expected a pair (xi_1, xi_2) of Lipschitz constants, got {xi!r}", field=name
        ) from None
    if not all(math.isfinite(v) and v >= 0.0 for v in (a, b)):
        raise ConfigError(
            f"expected finite non-negative Lipschitz constants (Assumption 1), got {xi!r}",
            field=name,
        )
    return a, b


def validate_delta_l(delta_l: Any, name: str = "delta_l") -> float:
    """Return ``delta_l`` after checking ``0 < delta_l < 1``."""
    real_scalar(name, delta_l)
    try:
        d = float(delta_l)
    except (TypeError, ValueError):
        raise ConfigError(f"expected a number in (0, 1), got {delta_l!r}", field=name) from None
    if not (0.0 < d < 1.0):
        raise ConfigError(
            f"expected a relative quantization bound 0 < delta_l < 1, got {delta_l!r}; "
            + _why_not_delta_l(d),
            field=name,
        )
    return d


def _why_not_delta_l(d: float) -> str:
    """What is wrong with a relative bound ``d`` outside ``(0, 1)``, in words."""
    if math.isnan(d):
        return "it is not a number"
    if d <= 0.0:
        return (
            "a relative bound must be positive (|q_l(a) - a| <= delta_l |a| with delta_l > 0, "
            "Sec. 3.1); for an exact measurement use quantizer.kind = 'none'"
        )
    return "a logarithmic quantizer with delta_l >= 1 may map a value to zero or flip it"


def validate_positive(value: Any, name: str) -> float:
    """Return ``value`` as a float after checking that it is finite and positive."""
    real_scalar(name, value)
    try:
        v = float(value)
    except (TypeError, ValueError):
        raise ConfigError(f"expected a positive number, got {value!r}", field=name) from None
    if not (math.isfinite(v) and v > 0.0):
        raise ConfigError(f"expected a finite positive number, got {value!r}", field=name)
    return v


def as_edge_space(space: EdgeSpace | Digraph) -> EdgeSpace:
    """Return the [EdgeSpace][edgeagree.edgespace.EdgeSpace] of ``space`` and refuse graphs too
    large to analyse.

    Raises
    ------
    NotQuasiStronglyConnectedError
        If a [Digraph][edgeagree.graph.Digraph] has no directed spanning tree.
    TooLargeError
        If ``N - 1 > THEORY_MAX``.
    ConfigError
        If the graph has a single node (no edge states).
    """
    es = decompose(space) if isinstance(space, Digraph) else space
    if es.n_tree > THEORY_MAX:
        raise TooLargeError(
            f"graph: the analysis of Theorem 1 solves a dense Lyapunov equation and an "
            f"eigenvalue problem of size N-1 = {es.n_tree}, which is O(N^3) time and O(N^2) "
            f"memory, over the limit of {THEORY_MAX} (about 20 s on 2 cores at the limit, growing "
            f"as N^3: N-1 = {es.n_tree} would take about "
            f"{20.0 * (es.n_tree / THEORY_MAX) ** 3:.0f} s); analyse a smaller graph"
        )
    if es.n_tree == 0:
        raise ConfigError(
            "expected a graph with at least 2 nodes: with one node there is no edge state",
            field="graph",
        )
    return es
