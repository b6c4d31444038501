"""How much a fixed-step result moves when the step is halved."""

from __future__ import annotations

from collections.abc import Callable
from dataclasses import dataclass

import numpy as np

from ..errors import SimulationError
from .result import SimulationResult

__all__ = ["RefinementReport", "step_refinement_check"]


@dataclass(frozen=True)
class RefinementReport:
    """How much the quantities of interest moved when ``dt`` was halved.

    Attributes
    ----------
    dt : float
        The original step (the rerun used ``dt / 2``).
    z_norm, z_T_norm : tuple of float
        Final ``|z|`` and ``|z_T|`` at ``dt`` and at ``dt / 2``.
    x_e_change : float
        ``max |x_e(dt) - x_e(dt/2)|`` at the final time.
    rel_change : float
        ``max`` of the relative changes of ``|z|``, ``|z_T|`` and of ``x_e``.
    """

    dt: float
    z_norm: tuple[float, float]
    z_T_norm: tuple[float, float]
    x_e_change: float
    rel_change: float


def step_refinement_check(run: Callable[[float], SimulationResult], dt: float) -> RefinementReport:
    """Rerun at ``dt / 2`` and report how much the final ``|z|``, ``|z_T|``, ``x_e`` moved.

    Parameters
    ----------
    run : callable ``dt -> SimulationResult``
        A single-run simulation as a function of the step, e.g.
        ``lambda h: simulate(sc, dt=h)``.
    dt : float
        The step to check.

    Examples
    --------
    >>> import numpy as np
    >>> from edgeagree import Digraph
    >>> from edgeagree.models import resolve_model
    >>> from edgeagree.quantizers import make_quantizer
    >>> from edgeagree.simulation import simulate_system
    >>> g = Digraph.from_edges([(0, 1), (1, 2), (2, 0)])
    >>> m, q = resolve_model("double-integrator", {}, 1), make_quantizer("none", 1.0)
    >>> f = lambda h: simulate_system(g, m, q, [[1.0], [0.0], [-1.0]], np.zeros((3, 1)),
    ...                               t_end=2.0, dt=h)
    >>> step_refinement_check(f, 0.1).rel_change < 1e-3  # RK4 at dt = 0.1: about 1e-4
    True
    """
    a, b = run(dt), run(dt / 2)
    if "run" in a.ds.dims:
        raise SimulationError("step_refinement_check expects single runs, got a batch")
    za, zb = (float(r["z_norm"][-1]) for r in (a, b))
    ta, tb = (float(r["z_T_norm"][-1]) for r in (a, b))
    xa, xb = (np.asarray(r["x_e"][-1]) for r in (a, b))
    change = float(np.max(np.abs(xa - xb)))
    rel = max(
        abs(za - zb) / max(abs(zb), 1e-300),
        abs(ta - tb) / max(abs(tb), 1e-300),
        change / max(float(np.max(np.abs(xb))), 1e-300),
    )
    return RefinementReport(dt, (za, zb), (ta, tb), change, rel)
