"""Simulations of the quantized closed loop, Eq. (dyn1) of the paper, as labelled datasets.

The package's modules: [problem][edgeagree.simulation.problem] (what an engine integrates,
validated), [engine][edgeagree.simulation.engine] (the engine interface and the dispatcher by
``simulation.method``), [fixed_step][edgeagree.simulation.fixed_step] (explicit Runge-Kutta on
the compiled kernels), `events` (the event-driven Filippov
engine), [result][edgeagree.simulation.result] (the dataset), [runs][edgeagree.simulation.runs]
(the entry points) and [refinement][edgeagree.simulation.refinement] (step-halving checks).

Three entry points, from the most to the least convenient:
[simulate][edgeagree.simulation.simulate] (one run of a scenario),
[simulate_batch][edgeagree.simulation.simulate_batch] (``B`` runs sharing the graph and the
model) and [simulate_system][edgeagree.simulation.simulate_system] (no scenario). Each returns a
[SimulationResult][edgeagree.simulation.SimulationResult] wrapping an ``xarray.Dataset``:

| variable | dims | meaning |
|---|---|---|
| `x`, `v` | (run,) time, agent, component | node states |
| `x_e`, `v_e` | (run,) time, edge, component | $E^T x$: `x_tail - x_head` |
| `z_T` | (run,) time, part, tree_edge, component | $[x_T; v_T]$ (Sec. 3.2) |
| `z_norm` | (run,) time | $\\lvert z \\rvert = \\lvert [x_e; v_e] \\rvert$ |
| `z_T_norm` | (run,) time | $\\lvert z_T \\rvert$ |
| `x_e_norm`, `v_e_norm` | (run,) time | $\\lvert x_e \\rvert$, $\\lvert v_e \\rvert$ |
| `disagreement` | (run,) time | $\\lvert [x - 1 \\bar x; v - 1 \\bar v] \\rvert$ |
| `status` | (run,) | `"ok"`, `"diverged"`, or an engine's stop (`"zeno"`, ...) |
| `stop_time`, `stop_agent`, `stop_reason` | (run,) | when, which agent, why (NaN / `""` if ok) |
| `alpha`, `beta`, `sigma`, `delta` | (run,) | the run's gains and quantizer step |
| `quantizer_abs_bound`, `quantizer_rel_bound` | (run,) | the run's quantizer error bounds |

The ``run`` dimension is present for batches only. ``edge`` follows the graph's edge order;
``tree_edge`` lists the graph positions of the spanning-tree edges, in the order of
[EdgeSpace][edgeagree.edgespace.EdgeSpace]. The saved times are ``0, dt save_every, ...`` and
the horizon, whatever the engine. ``agent`` is the graph's own numbering even when the run was
integrated on a renumbered graph (``simulation.reorder = "rcm"``; attribute ``reorder``).

Divergence: a run with a node state entry above ``max_state`` in magnitude or not finite is
stopped there (``status = "diverged"``, ``stop_time``, ``stop_agent``, ``stop_reason``;
attribute ``divergence_rule``). The bound is on the node states, so a run can stop while its
edge states still converge; for a scenario it is ``simulation.max_state``. A single run's
dataset ends at the last saved time before the stop; in a batch, saved times after a run's
stop hold NaN for that run only, and the time axis ends when the last run stops.
"""

from __future__ import annotations

from typing import TYPE_CHECKING, Any

from .engine import ENGINES, Engine, RawRun, engine_for, method_names
from .fixed_step import CSR_MIN_NODES, FixedStepEngine
from .refinement import RefinementReport, step_refinement_check
from .result import SimulationResult, load_result
from .runs import run_scenario, simulate, simulate_batch, simulate_system

if TYPE_CHECKING:
    from .events.adapter import EventEngine


def __getattr__(name: str) -> Any:
    # the event engine on first use (it imports scipy.integrate: ~0.5 s of a cold start)
    if name == "EventEngine":
        from .events.adapter import EventEngine

        return EventEngine
    raise AttributeError(f"module {__name__!r} has no attribute {name!r}")


__all__ = [
    "CSR_MIN_NODES",
    "ENGINES",
    "Engine",
    "EventEngine",
    "FixedStepEngine",
    "RawRun",
    "RefinementReport",
    "SimulationResult",
    "engine_for",
    "load_result",
    "method_names",
    "run_scenario",
    "simulate",
    "simulate_batch",
    "simulate_system",
    "step_refinement_check",
]
