"""What one call of an engine integrates: the closed loop of Eq. (dyn1), validated.

A [Problem][edgeagree.simulation.problem.Problem] holds everything an engine needs that is the
same for every run of a batch (the graph, the agent model, the quantizer kind, the method, the
horizon and the output times); [Gains][edgeagree.simulation.problem.Gains] hold what varies per
run (``alpha``, ``beta``, ``sigma`` and the quantizer of each run). Both are built by
[simulate_system][edgeagree.simulation.simulate_system], which validates every argument once;
engines trust them.
"""

from __future__ import annotations

from collections.abc import Mapping, Sequence
from dataclasses import dataclass, field
from typing import Any

import numpy as np
from numpy.typing import ArrayLike, NDArray

from .._sizes import is_whole, whole_steps
from .._validate import not_bool, positive_number, real_array, real_scalar
from ..errors import ConfigError
from ..graph import Digraph
from ..integrators import ButcherTableau
from ..models import AgentModel
from ..quantizers import Quantizer

__all__ = ["Gains", "Problem", "per_run", "quantizers_per_run", "sample_steps", "states", "steps"]

Array = NDArray[np.float64]


@dataclass(frozen=True)
class Problem:
    """The shared part of a batch of runs.

    Attributes
    ----------
    graph : Digraph
    model : AgentModel
    kind : str
        The quantizer kind every run shares (the steps are per run, in
        [Gains][edgeagree.simulation.problem.Gains]).
    method : str
        ``simulation.method``: a fixed-step tableau name or an engine name.
    tableau : ButcherTableau or None
        The fixed-step tableau (``None`` for engines that have none).
    dt : float
        The fixed step (and the output grid unit: saves are at multiples of ``dt save_every``).
    n_steps : int
        ``floor(t_end / dt)``: the horizon is ``n_steps dt``.
    save_every : int
    sample_steps : int
        Zero-order-hold period in steps (0: measure continuously).
    max_state : float
        Divergence bound on every node state entry.
    options : mapping
        Engine options (the event engine's ``event_tol``).
    """

    graph: Digraph
    model: AgentModel
    kind: str
    method: str
    tableau: ButcherTableau | None
    dt: float
    n_steps: int
    save_every: int
    sample_steps: int
    max_state: float
    options: Mapping[str, Any] = field(default_factory=dict)

    @property
    def t_end(self) -> float:
        """The horizon actually integrated, ``n_steps dt``."""
        return self.n_steps * self.dt

    @property
    def sample_period(self) -> float:
        """The zero-order-hold period (``0.0``: none)."""
        return self.sample_steps * self.dt

    def save_steps(self) -> NDArray[np.int64]:
        """The steps whose states are saved: every ``save_every``-th, and the last."""
        out = np.arange(0, self.n_steps + 1, self.save_every, dtype=np.int64)
        return out if out[-1] == self.n_steps else np.append(out, self.n_steps)

    def save_times(self) -> Array:
        """The saved times ``(S,)``, in s (the same for every engine)."""
        return np.asarray(self.save_steps() * self.dt, dtype=np.float64)


@dataclass(frozen=True)
class Gains:
    """What varies per run of a batch, each ``(B,)``.

    Attributes
    ----------
    alpha, beta : (B,) ndarray of float
        The coupling gains of Eq. (quantizedpro).
    sigma : (B,) ndarray of float
        ``sigma`` where the gains came from it (``alpha = sigma^2``, ``beta = sigma^3``), NaN
        where ``alpha`` and ``beta`` were given.
    quantizers : tuple of Quantizer
        One per run, all of [Problem.kind][edgeagree.simulation.problem.Problem].
    """

    alpha: Array
    beta: Array
    sigma: Array
    quantizers: tuple[Quantizer, ...]

    @property
    def delta(self) -> Array:
        """The quantizer step of each run ``(B,)``."""
        return self.of_quantizers("delta")

    def of_quantizers(self, attr: str) -> Array:
        """The float attribute ``attr`` of each run's quantizer ``(B,)``; read once where
        every run has the same quantizer (the common batch: a loop over 1,000 objects is a
        few hundred microseconds of a call)."""
        qs = self.quantizers
        first = qs[0]
        if all(q is first for q in qs):  # the same object (equal ones may differ in -0.0)
            return np.full(len(qs), getattr(first, attr), dtype=np.float64)
        return np.array([getattr(q, attr) for q in qs], dtype=np.float64)

    @property
    def size(self) -> int:
        """``B``."""
        return len(self.quantizers)


def states(name: str, a: ArrayLike, N: int, dim: int) -> Array:
    """Initial states as a ``(B, N, dim)`` float array (a 2-D array is one run), finite and
    real (booleans, strings and complex entries are refused, not converted)."""
    arr = real_array(name, a)
    if arr.ndim == 2:
        arr = arr[None]
    if arr.ndim != 3 or arr.shape[1:] != (N, dim) or arr.shape[0] < 1:
        raise ConfigError(
            f"expected shape (N, dim) = ({N}, {dim}) or (B, {N}, {dim}), got {np.shape(a)}",
            field=name,
        )
    if not np.all(np.isfinite(arr)):
        bad = np.argwhere(~np.isfinite(arr))[0].tolist()
        raise ConfigError(
            f"entry {bad} is {arr[tuple(bad)]}; initial states must be finite", field=name
        )
    return arr


def per_run(name: str, value: ArrayLike, B: int) -> Array:
    """A positive finite scalar or ``(B,)`` array as a ``(B,)`` float array."""
    not_bool(name, value)
    arr = real_array(name, real_scalar(name, value), "positive numbers")
    if arr.ndim == 0:
        arr = np.full(B, float(arr))
    if arr.shape != (B,):
        raise ConfigError(f"expected a scalar or shape ({B},), got {np.shape(value)}", field=name)
    if not np.all(np.isfinite(arr) & (arr > 0)):
        raise ConfigError(f"expected positive finite values, got {arr.tolist()}", field=name)
    return arr


def quantizers_per_run(quantizer: Quantizer | Sequence[Quantizer], B: int) -> tuple[Quantizer, ...]:
    """One [Quantizer][edgeagree.quantizers.Quantizer] per run, all of one kind."""
    if isinstance(quantizer, Quantizer):
        return (quantizer,) * B
    qs = tuple(quantizer)
    if len(qs) != B or not all(isinstance(q, Quantizer) for q in qs):
        raise ConfigError(
            f"expected a Quantizer or a sequence of {B} Quantizers (one per run), got "
            f"{type(quantizer).__name__} of length {len(qs)}",
            field="quantizer",
        )
    kinds = sorted({q.kind for q in qs})
    if len(kinds) > 1:
        raise ConfigError(
            f"the runs of a batch share one quantizer kind, got {kinds}; run each kind in its "
            "own batch",
            field="quantizer",
        )
    return qs


def steps(t_end: float, dt: float) -> int:
    """``t_end / dt`` steps, a whole number of them (with a relative slack of ``1e-9`` for
    decimal inputs; `edgeagree._sizes.whole_steps`)."""
    if t_end < dt:
        raise ConfigError(
            f"expected t_end >= dt = {dt}, got {t_end}; lengthen the horizon or shorten the step",
            field="simulation.t_end",
        )
    ratio = t_end / dt
    if not ratio < 2**62:  # the kernels count steps in int64; inf and 1e300 stop here
        raise ConfigError(
            f"t_end / dt = {ratio:.3g} steps, more than the kernels can count; shorten the "
            "horizon or lengthen the step",
            field="simulation.t_end",
        )
    try:
        return whole_steps(t_end, dt)
    except ValueError as exc:
        raise ConfigError(str(exc), field="simulation.t_end") from None


def sample_steps(sample_period: float | None, dt: float) -> int:
    """The zero-order-hold period in steps (0 for none); it must be a multiple of ``dt``."""
    if sample_period is None:
        return 0
    h = positive_number("simulation.sample_period", sample_period)
    m = round(h / dt)
    if m < 1 or not is_whole(h / dt):
        raise ConfigError(
            f"expected a multiple of dt = {dt}, got {h}; choose dt so that sample_period/dt "
            "is an integer",
            field="simulation.sample_period",
        )
    return int(m)
