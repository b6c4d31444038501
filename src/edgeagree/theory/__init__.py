"""The theory of the paper: the certificate of Theorem 1, gain design and the proof's audit.

For a quasi-strongly connected digraph with essential edge Laplacian ``L_hat_e``
((N-1) x (N-1)) and ``L_hat_O = E_T^T E_odot^w`` ((N-1) x L), agents of dimension ``n`` with
Lipschitz constants ``(xi_1, xi_2)`` (Assumption 1) and the gains ``alpha = sigma^2``,
``beta = sigma^3``, the proof of Theorem 1 (Sec. 3.2) rests on the Lyapunov equation
Eq. (edgelyap), solved with the sign the proof needs, and on ``P``, ``L_T``, ``L_T1`` and
``Q`` built from its solution ``H``. Two certificates are computed
([TheoremAnalysis][edgeagree.theory.TheoremAnalysis]): ``printed`` evaluates the formulas as
printed, ``corrected`` the ones that the proof actually supports ([the errata](https://edgeagree.readthedocs.io/errata/)):

| figure | printed | corrected |
| --- | --- | --- |
| ``|F_T|`` bound | ``max(xi1, xi2) |z_T|``, (normf) | ``sqrt(xi1^2 + xi2^2) |z_T|`` |
| uniform radius | ``r0`` of Eq. (uccond) | ``sqrt(kappa) r0``, ``kappa = cond(P)`` |
| Eq. (esm) | ``kappa exp(-pi t / lmax)`` | ``sqrt(kappa) exp(-pi t / (2 lmax))`` |
| convergence time | ``(lmax/pi) ln(kappa |z0|/r)`` | ``(2 lmax/pi) ln(sqrt(kappa) |z0|/r)`` |
| log. ``delta_l`` | ``1 - exp(-delta_u)``, Sec. 4.2 | exact ``exp(delta_u/2) - 1`` |
| ``xi`` | as given (published) | computed from the model when possible |

(``lmax = lambda_max(P)``.)

The modules, in the order they build on each other:

* [inputs][edgeagree.theory.inputs]: the validators and the size limit
  [THEORY_MAX][edgeagree.theory.THEORY_MAX];
* [lyapunov][edgeagree.theory.lyapunov]: Eq. (edgelyap), ``P``, ``Q`` and ``lambda_min(Q)``;
* [lipschitz][edgeagree.theory.lipschitz]: where ``(xi_1, xi_2)`` come from;
* [certificate][edgeagree.theory.certificate]: the conditions and figures of one certificate,
  and the quantizers' error bounds;
* [analysis][edgeagree.theory.analysis]: both certificates on a graph or a scenario;
* [design][edgeagree.theory.design]: choosing ``sigma``;
* [audit][edgeagree.theory.audit]: each step of the proof checked numerically.

Nothing here imports matplotlib.
"""

from __future__ import annotations

from .analysis import TheoremAnalysis, analyze, analyze_scenario, z0_norm_of
from .audit import STEPS, AuditCase, AuditFinding, audit_proof, random_qsc_digraph
from .certificate import Certificate, Condition, quantizer_bounds
from .design import OBJECTIVES, GainDesign, design_gain, design_scenario
from .inputs import DEFAULT_RADIUS, THEORY_MAX, as_edge_space
from .lipschitz import ESTIMATED, ScenarioXi, model_lipschitz, scenario_xi
from .lyapunov import (
    LYAPUNOV_RTOL,
    LyapunovSolution,
    TheoryMatrices,
    lambda_min_Q,
    solve_edge_lyapunov,
    theory_matrices,
)

__all__ = [
    "DEFAULT_RADIUS",
    "ESTIMATED",
    "LYAPUNOV_RTOL",
    "OBJECTIVES",
    "STEPS",
    "THEORY_MAX",
    "AuditCase",
    "AuditFinding",
    "Certificate",
    "Condition",
    "GainDesign",
    "LyapunovSolution",
    "ScenarioXi",
    "TheoremAnalysis",
    "TheoryMatrices",
    "analyze",
    "analyze_scenario",
    "as_edge_space",
    "audit_proof",
    "design_gain",
    "design_scenario",
    "lambda_min_Q",
    "model_lipschitz",
    "quantizer_bounds",
    "random_qsc_digraph",
    "scenario_xi",
    "solve_edge_lyapunov",
    "theory_matrices",
    "z0_norm_of",
]
