"""edgeagree: edge agreement of multi-agent systems with quantized measurements.

The package implements Zeng, Wang and Zheng, "Edge Agreement of Multi-agent System with
Quantized Measurements via the Directed Edge Laplacian". Its modules, in the one direction in
which they depend on each other (a module imports only from those above it):

1. :mod:`~edgeagree.errors` - the exception hierarchy rooted at :class:`EdgeAgreeError`.
2. :mod:`~edgeagree.graph` - :class:`Digraph` and its matrices ``E``, ``E_odot``, ``W``,
   ``L_G``, ``L_e`` (Eq. (1)); quasi-strong connectivity (Sec. 2).
3. :mod:`~edgeagree.edgespace` - the spanning-tree decomposition ``T``, ``R``, ``S_e``,
   ``L_hat_e``, ``L_hat_O`` and the checks of Lemmas 1-3 (Sec. 2, Sec. 3.2).
4. :mod:`~edgeagree.quantizers`, :mod:`~edgeagree.models` - uniform and logarithmic quantizers
   (Sec. 3.1, Sec. 4) and the agent dynamics ``f(x, v, t)`` (Eqs. (5)-(6), Chua's circuit).
5. :mod:`~edgeagree.scenario` - validated TOML scenarios (graph, agents, protocol, quantizer,
   initial state, simulation).
6. :mod:`~edgeagree.integrators`, :mod:`~edgeagree.kernel`, :mod:`~edgeagree.simulate` -
   Butcher tableaux, the compiled batched kernel, and simulations of Eq. (dyn1) as xarray data.
7. [edgeagree.theory][edgeagree.theory] - Theorem 1 as printed and as corrected, gain design,
   and the numerical audit of its proof.
8. :mod:`~edgeagree.metrics`, :mod:`~edgeagree.sweep` - per-run metrics and resumable sweeps
   on Dask.
9. :mod:`~edgeagree.plots`, :mod:`~edgeagree.sweepplot` - figures;
   [edgeagree.reproduction][edgeagree.reproduction] - the reproduction of the paper's Sec. 4
   and its report.
10. :mod:`~edgeagree.cli` - the ``edgeagree`` command.

The core (levels 1-3 and 5) is imported with the package; every other name below is imported
on first use, so that ``import edgeagree`` and ``edgeagree --help`` stay fast.
"""

from __future__ import annotations

import importlib
from typing import TYPE_CHECKING, Any

from .edgespace import EdgeSpace, LemmaCheck, check_lemmas, decompose
from .errors import (
    ConfigError,
    EdgeAgreeError,
    GraphError,
    NotQuasiStronglyConnectedError,
    SimulationError,
    TooLargeError,
    UnknownChoiceError,
)
from .graph import (
    Digraph,
    adjacency,
    edge_laplacian,
    in_incidence,
    incidence,
    is_quasi_strongly_connected,
    laplacian,
    roots,
    weight_matrix,
    weighted_in_incidence,
)
from .scenario import BUILTIN_SCENARIOS, Scenario, load_scenario, scenario_from_dict

if TYPE_CHECKING:  # the lazily imported names, for type checkers and IDEs
    from .integrators import METHODS, ButcherTableau, get_method
    from .metrics import (
        METRICS,
        STEADY_STATE_DEFINITIONS,
        decay_rate,
        is_diverged,
        metrics_from_result,
        run_metrics,
        steady_state_error,
    )
    from .models import MODELS, AgentModel, LipschitzInfo, chua_lipschitz, resolve_model
    from .quantizers import QUANTIZERS, Quantizer, make_quantizer
    from .reproduction import ReproduceConfig
    from .simulate import (
        RefinementReport,
        SimulationResult,
        load_result,
        simulate_batch,
        simulate_system,
        step_refinement_check,
    )
    from .sweep import SweepPlan, SweepResult, plan_sweep, run_sweep
    from .sweepplot import plot_sweep
    from .theory import (
        OBJECTIVES,
        AuditFinding,
        Certificate,
        GainDesign,
        TheoremAnalysis,
        analyze,
        analyze_scenario,
        audit_proof,
        design_gain,
        design_scenario,
        solve_edge_lyapunov,
    )

__version__ = "0.1.0"

#: Lazily imported public names and the module each comes from.
_LAZY = {
    "METRICS": "metrics",
    "STEADY_STATE_DEFINITIONS": "metrics",
    "is_diverged": "metrics",
    "metrics_from_result": "metrics",
    "MODELS": "models",
    "chua_lipschitz": "models",
    "get_method": "integrators",
    "RefinementReport": "simulate",
    "SweepPlan": "sweep",
    "plan_sweep": "sweep",
    "plot_sweep": "sweepplot",
    "OBJECTIVES": "theory",
    "solve_edge_lyapunov": "theory",
    "AuditFinding": "theory",
    "audit_proof": "theory",
    "GainDesign": "theory",
    "design_gain": "theory",
    "design_scenario": "theory",
    "METHODS": "integrators",
    "ButcherTableau": "integrators",
    "decay_rate": "metrics",
    "run_metrics": "metrics",
    "steady_state_error": "metrics",
    "AgentModel": "models",
    "LipschitzInfo": "models",
    "resolve_model": "models",
    "QUANTIZERS": "quantizers",
    "Quantizer": "quantizers",
    "make_quantizer": "quantizers",
    "ReproduceConfig": "reproduction",
    "SimulationResult": "simulate",
    "load_result": "simulate",
    "simulate_batch": "simulate",
    "simulate_system": "simulate",
    "step_refinement_check": "simulate",
    "SweepResult": "sweep",
    "run_sweep": "sweep",
    "Certificate": "theory",
    "TheoremAnalysis": "theory",
    "analyze": "theory",
    "analyze_scenario": "theory",
}


def __getattr__(name: str) -> Any:
    module = _LAZY.get(name)
    if module is None:
        raise AttributeError(f"module 'edgeagree' has no attribute {name!r}")
    value = getattr(importlib.import_module(f".{module}", __name__), name)
    globals()[name] = value
    return value


def __dir__() -> list[str]:
    return sorted(__all__)


__all__ = [
    "BUILTIN_SCENARIOS",
    "METHODS",
    "METRICS",
    "MODELS",
    "OBJECTIVES",
    "QUANTIZERS",
    "STEADY_STATE_DEFINITIONS",
    "AgentModel",
    "AuditFinding",
    "ButcherTableau",
    "Certificate",
    "ConfigError",
    "Digraph",
    "EdgeAgreeError",
    "EdgeSpace",
    "GainDesign",
    "GraphError",
    "LemmaCheck",
    "LipschitzInfo",
    "NotQuasiStronglyConnectedError",
    "Quantizer",
    "RefinementReport",
    "ReproduceConfig",
    "Scenario",
    "SimulationError",
    "SimulationResult",
    "SweepPlan",
    "SweepResult",
    "TheoremAnalysis",
    "TooLargeError",
    "UnknownChoiceError",
    "__version__",
    "adjacency",
    "analyze",
    "analyze_scenario",
    "audit_proof",
    "check_lemmas",
    "chua_lipschitz",
    "decay_rate",
    "decompose",
    "design_gain",
    "design_scenario",
    "edge_laplacian",
    "get_method",
    "in_incidence",
    "incidence",
    "is_diverged",
    "is_quasi_strongly_connected",
    "laplacian",
    "load_result",
    "load_scenario",
    "make_quantizer",
    "metrics_from_result",
    "plan_sweep",
    "plot_sweep",
    "resolve_model",
    "roots",
    "run_metrics",
    "run_sweep",
    "scenario_from_dict",
    "simulate_batch",
    "simulate_system",
    "solve_edge_lyapunov",
    "steady_state_error",
    "step_refinement_check",
    "weight_matrix",
    "weighted_in_incidence",
]
