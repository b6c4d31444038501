"""edgeagree: edge agreement of multi-agent systems with quantized measurements.

The package implements Zeng, Wang and Zheng, "Edge Agreement of Multi-agent System with
Quantized Measurements via the Directed Edge Laplacian". Its layers, in the one direction in
which they depend on each other (a layer imports only from those above it):

| layer | modules | the paper |
|---|---|---|
| foundations | [errors][edgeagree.errors], `_validate`, `_files`, [paper][edgeagree.paper] | the printed numbers |
| graph algebra | [graph][edgeagree.graph], [edgespace][edgeagree.edgespace] | Secs. 2-3: $E$, $E_\\odot^w$, $L_G$, $L_e$, $T$, $R$, $S_e$, $\\hat L_e$, Lemmas 1-3 |
| agents and quantizers | [quantizers][edgeagree.quantizers], [models][edgeagree.models], [integrators][edgeagree.integrators] | Sec. 3.1, Sec. 4, Assumption 1 |
| scenarios | [scenario][edgeagree.scenario] | a validated TOML description, the seeding rule |
| simulation | [kernels][edgeagree.kernels], [simulation][edgeagree.simulation] | Eq. (dyn1), fixed-step and event-driven |
| analysis | [theory][edgeagree.theory], [metrics][edgeagree.metrics] | Theorem 1, printed and corrected; gain design; the audit |
| studies | [sweep][edgeagree.sweep], [reproduction][edgeagree.reproduction] | sweeps on Dask; Sec. 4 |
| figures | [plots][edgeagree.plots] | Figs. 1-4, sweep figures |
| command line | [cli][edgeagree.cli] | `edgeagree` |

The graph algebra and the scenarios are imported with the package; every other name below is
imported on first use, so that ``import edgeagree`` and ``edgeagree --help`` stay fast.
[simulate][edgeagree.simulation.simulate] and [reproduce][edgeagree.reproduction.reproduce]
are functions.
"""

from __future__ import annotations

import importlib
from typing import TYPE_CHECKING, Any

from .edgespace import EdgeSpace, LemmaCheck, check_lemmas, decompose, edge_space_report
from .errors import (
    ArgumentTypeError,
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
from .scenario import (
    BUILTIN_SCENARIOS,
    Scenario,
    ScenarioLike,
    as_scenario,
    initial_states,
    load_scenario,
    scenario_from_dict,
)

if TYPE_CHECKING:  # the lazily imported names, for type checkers and IDEs
    from .integrators import METHODS, ButcherTableau, get_method
    from .metrics import (
        METRICS,
        STEADY_STATE_DEFINITIONS,
        decay_rate,
        describe,
        is_diverged,
        metrics_from_result,
        run_metrics,
        steady_state_error,
    )
    from .models import MODELS, AgentModel, LipschitzInfo, chua_lipschitz, resolve_model
    from .plots import plot_sweep
    from .quantizers import QUANTIZERS, Quantizer, make_quantizer
    from .reproduction import ReproduceConfig, reproduce
    from .simulation import (
        RefinementReport,
        SimulationResult,
        load_result,
        simulate,
        simulate_batch,
        simulate_system,
        step_refinement_check,
    )
    from .sweep import SweepPlan, SweepResult, plan_sweep, run_sweep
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

#: Lazily imported public names, by the module each comes from.
_LAZY_MODULES = {
    "integrators": ("METHODS", "ButcherTableau", "get_method"),
    "metrics": (
        "METRICS",
        "STEADY_STATE_DEFINITIONS",
        "decay_rate",
        "describe",
        "is_diverged",
        "metrics_from_result",
        "run_metrics",
        "steady_state_error",
    ),
    "models": ("MODELS", "AgentModel", "LipschitzInfo", "chua_lipschitz", "resolve_model"),
    "plots": ("plot_sweep",),
    "quantizers": ("QUANTIZERS", "Quantizer", "make_quantizer"),
    "reproduction": ("ReproduceConfig", "reproduce"),
    "simulation": (
        "RefinementReport",
        "SimulationResult",
        "load_result",
        "simulate",
        "simulate_batch",
        "simulate_system",
        "step_refinement_check",
    ),
    "sweep": ("SweepPlan", "SweepResult", "plan_sweep", "run_sweep"),
    "theory": (
        "OBJECTIVES",
        "AuditFinding",
        "Certificate",
        "GainDesign",
        "TheoremAnalysis",
        "analyze",
        "analyze_scenario",
        "audit_proof",
        "design_gain",
        "design_scenario",
        "solve_edge_lyapunov",
    ),
}
_LAZY = {name: module for module, names in _LAZY_MODULES.items() for name in names}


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
    "ArgumentTypeError",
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
    "ScenarioLike",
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
    "as_scenario",
    "audit_proof",
    "check_lemmas",
    "chua_lipschitz",
    "decay_rate",
    "decompose",
    "describe",
    "design_gain",
    "design_scenario",
    "edge_laplacian",
    "edge_space_report",
    "get_method",
    "in_incidence",
    "incidence",
    "initial_states",
    "is_diverged",
    "is_quasi_strongly_connected",
    "laplacian",
    "load_result",
    "load_scenario",
    "make_quantizer",
    "metrics_from_result",
    "plan_sweep",
    "plot_sweep",
    "reproduce",
    "resolve_model",
    "roots",
    "run_metrics",
    "run_sweep",
    "scenario_from_dict",
    "simulate",
    "simulate_batch",
    "simulate_system",
    "solve_edge_lyapunov",
    "steady_state_error",
    "step_refinement_check",
    "weight_matrix",
    "weighted_in_incidence",
]
