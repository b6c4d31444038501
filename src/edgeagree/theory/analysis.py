"""Theorem 1 on one case: both certificates, on a graph or on a scenario.

[analyze][edgeagree.theory.analyze] evaluates the theorem on a quasi-strongly connected
digraph with given gains, Lipschitz constants and quantizer;
[analyze_scenario][edgeagree.theory.analyze_scenario] is the one adapter from a scenario (a
[Scenario][edgeagree.scenario.Scenario], a built-in name or a TOML file) to its arguments.
"""

from __future__ import annotations

import math
from collections.abc import Mapping
from dataclasses import dataclass, replace
from functools import cached_property
from typing import Any

import numpy as np
from numpy.typing import ArrayLike

from .._html import html_table
from ..edgespace import EdgeSpace
from ..errors import ConfigError
from ..graph import Digraph
from ..scenario import Scenario, ScenarioLike, as_scenario
from .certificate import Certificate, build_certificate, quantizer_bounds, sigma_figures
from .inputs import (
    DEFAULT_RADIUS,
    as_edge_space,
    validate_positive,
    validate_sigma,
    validate_xi,
)
from .lipschitz import scenario_xi
from .lyapunov import LyapunovSolution, TheoryMatrices, solve_edge_lyapunov, theory_matrices

__all__ = ["TheoremAnalysis", "analyze", "analyze_scenario", "check_gains", "z0_norm_of"]


@dataclass(frozen=True, eq=False)
class TheoremAnalysis:
    """Theorem 1 on one case: both certificates and the Lyapunov solution behind them.

    Attributes
    ----------
    space : EdgeSpace
    lyapunov : LyapunovSolution
    printed, corrected : Certificate
    xi_given, xi_computed : (float, float) or None
        The constants given (e.g. published) and those computed from the model, if any.
    xi_computed_source : str or None
        ``"computed exactly"`` or ``"estimated"``.
    """

    space: EdgeSpace
    lyapunov: LyapunovSolution
    printed: Certificate
    corrected: Certificate
    xi_given: tuple[float, float] | None = None
    xi_computed: tuple[float, float] | None = None
    xi_computed_source: str | None = None

    @property
    def sigma(self) -> float:
        """The analysed gain."""
        return self.printed.sigma

    @cached_property
    def matrices(self) -> TheoryMatrices:
        """Dense ``P``, ``L_T``, ``L_T1``, ``Q`` at ``sigma`` (built on first access)."""
        return theory_matrices(self.space, self.sigma, self.lyapunov.H)

    def _repr_html_(self) -> str:
        g = self.space.graph
        rows: list[tuple[str, Any]] = [
            ("graph", f"{g.num_nodes} nodes, {g.num_edges} edges, root {self.space.root}"),
            ("sigma (sigma_min)", f"{self.sigma:.6g} ({self.corrected.sigma_min:.6g})"),
        ]
        for c in (self.printed, self.corrected):
            ok = "holds" if c.feasible else f"fails: {', '.join(x.name for x in c.failing)}"
            rows += [
                (f"{c.variant}: Theorem 1", ok),
                (f"{c.variant}: stability margin", c.stability_margin),
                (f"{c.variant}: decay rate", c.decay_rate),
                (f"{c.variant}: uniform radius", c.uniform_radius),
            ]
        return html_table("TheoremAnalysis", rows)

    def to_dict(self) -> dict[str, Any]:
        """JSON-ready dict: the printed figures at top level, ``corrected`` nested."""
        out = self.printed.to_dict()
        out["corrected"] = self.corrected.to_dict()
        out["lyapunov"] = {
            "solved": "H L_hat_e + L_hat_e^T H = +I",
            "printed": "H L_hat_e + L_hat_e^T H = -I (no positive definite solution)",
            "printed_solution_max_eigenvalue": self.lyapunov.printed_solution_max_eigenvalue,
            "residual": self.lyapunov.residual,
            "lambda_max_H": self.lyapunov.lambda_max,
            "lambda_min_H": self.lyapunov.lambda_min,
        }
        out["xi_given"] = None if self.xi_given is None else list(self.xi_given)
        out["xi_computed"] = None if self.xi_computed is None else list(self.xi_computed)
        out["xi_computed_source"] = self.xi_computed_source
        return out


def analyze(
    space: EdgeSpace | Digraph,
    sigma: float,
    xi: tuple[float, float],
    *,
    n: int = 1,
    quantizer: str = "none",
    delta: float | None = None,
    delta_l: float | None = None,
    xi_source: str = "given",
    xi_corrected: tuple[float, float] | None = None,
    xi_corrected_source: str | None = None,
    radius: float | None = DEFAULT_RADIUS,
    z0_norm: float | None = None,
    xi_lower: tuple[float, float] | None = None,
) -> TheoremAnalysis:
    """Evaluate Theorem 1 with the formulas as printed and as corrected.

    Parameters
    ----------
    space : EdgeSpace or Digraph
        A quasi-strongly connected digraph or its spanning-tree decomposition.
    sigma : float
        Gain (``alpha = sigma^2``, ``beta = sigma^3``), ``> 0``.
    xi : (float, float)
        Lipschitz constants of Assumption 1 used by the printed certificate.
    n : int
        Agent dimension.
    quantizer : {"uniform", "midtread", "logarithmic", "none"}
        Quantizer kind; with ``delta`` its step (see
        [quantizer_bounds][edgeagree.theory.quantizer_bounds]).
    delta : float, optional
    delta_l : float, optional
        A relative quantization bound in (0, 1) used as is by both certificates.
    xi_source : str
        Where ``xi`` came from (``"scenario (published)"``, ``"computed exactly"``, ...).
        ``"estimated"`` (sampled difference quotients: a lower bound of the constant) fails
        the condition ``xi_is_a_bound``, so nothing is certified.
    xi_corrected : (float, float), optional
        The constants for the corrected certificate (the exact ones, when known); ``xi`` if
        omitted.
    xi_corrected_source : str, optional
    radius, z0_norm : float, optional
        ``r`` and ``|z_T(0)|`` of the convergence-time estimate.
    xi_lower : (float, float), optional
        Sampled lower bounds of the model's constants: ``xi`` below them fails
        ``xi_is_a_bound``.

    Returns
    -------
    TheoremAnalysis

    Raises
    ------
    ConfigError
        On ``sigma <= 0``, negative ``xi``, ``delta_l`` outside (0, 1), ``n < 1``.
    NotQuasiStronglyConnectedError
        If the digraph has no directed spanning tree.
    TooLargeError
        If ``N - 1 > THEORY_MAX``.

    Notes
    -----
    Theorem 1 certifies the case when ``sigma > 1``, ``sigma > sqrt(lambda_max(H)/2 + 1)``
    and :math:`\\lambda_{\\min}(\\mathcal Q) - 2\\xi\\|\\mathcal P\\| > 0`; with a
    logarithmic quantizer also ``pi > 0``, i.e. Eq. (lccond).

    Examples
    --------
    Sec. 4.2 of the paper (``sigma = 1.64``, published ``xi = (0, 4.3871e-3)``):

    >>> from edgeagree.graph import Digraph
    >>> g = Digraph.from_edges([(1, 2), (2, 3), (3, 4), (3, 5), (5, 1)],
    ...                        weights=[0.12, 0.24, 0.44, 0.43, 0.09])
    >>> a = analyze(g, 1.64, (0.0, 4.3871e-3), n=3, delta_l=0.01)
    >>> round(a.printed.delta_l_max, 4), round(a.printed.pi, 4), a.printed.feasible
    (0.0301, 0.5387, True)
    """
    es = as_edge_space(space)
    s = validate_sigma(sigma)
    xi_p = validate_xi(xi)
    xi_c = xi_p if xi_corrected is None else validate_xi(xi_corrected, "xi_corrected")
    if int(n) != n or n < 1:
        raise ConfigError(f"expected an agent dimension n >= 1, got {n!r}", field="n")
    if z0_norm is not None and not (math.isfinite(z0_norm) and z0_norm >= 0):
        raise ConfigError(f"expected |z_T(0)| >= 0, got {z0_norm!r}", field="z0_norm")
    r = None if radius is None else validate_positive(radius, "radius")
    quant = quantizer_bounds(quantizer, delta, delta_l)
    sol = solve_edge_lyapunov(es)
    fig = sigma_figures(sol, s)
    src_c = xi_source if xi_corrected is None else (xi_corrected_source or "given")
    lower = None if xi_lower is None else validate_xi(xi_lower, "xi_lower")
    args = (r, z0_norm, lower)
    printed = build_certificate(
        "printed", fig, es, int(n), xi_p, xi_source, quant["printed"], *args
    )
    corrected = build_certificate(
        "corrected", fig, es, int(n), xi_c, src_c, quant["corrected"], *args
    )
    src_computed = xi_corrected_source if xi_corrected is not None else None
    return TheoremAnalysis(es, sol, printed, corrected, xi_p, xi_corrected, src_computed)


def z0_norm_of(es: EdgeSpace, x0: ArrayLike, v0: ArrayLike) -> float:
    """``|z_T(0)|`` with ``x_T = (E_T^T (x) I_n) x``, ``v_T = (E_T^T (x) I_n) v``.

    Parameters
    ----------
    es : EdgeSpace
    x0, v0 : (N, n) array_like of float
    """
    ET = es.E_T
    xT = ET.T @ np.asarray(x0, dtype=np.float64)
    vT = ET.T @ np.asarray(v0, dtype=np.float64)
    return float(math.hypot(np.linalg.norm(xT), np.linalg.norm(vT)))


def analyze_scenario(
    sc: ScenarioLike,
    overrides: Mapping[str, Any] | None = None,
    *,
    sigma: float | None = None,
    delta: float | None = None,
    delta_l: float | None = None,
    radius: float | None = DEFAULT_RADIUS,
) -> TheoremAnalysis:
    """Evaluate Theorem 1 on a [Scenario][edgeagree.scenario.Scenario].

    Parameters
    ----------
    sc : Scenario, str or path
        A scenario, a built-in scenario name (``"paper-uniform"``) or a TOML file, as for
        [simulate][edgeagree.simulation.simulate].
    overrides : mapping, optional
        Dotted overrides (``{"protocol.sigma": 2.0}``) applied first.
    sigma, delta : float, optional
        Shorthands for the overrides ``protocol.sigma`` and ``quantizer.delta`` (applied
        after ``overrides``).
    delta_l : float, optional
        A relative quantization bound to use instead of the scenario's quantizer.
    radius : float, optional
        ``r`` of the convergence-time estimate; ``|z_T(0)|`` is that of the scenario's
        initial state.

    Returns
    -------
    TheoremAnalysis
        The printed certificate uses ``agents.lipschitz`` when given, else the model's own
        constants; the corrected one uses the model's constants when computed exactly
        ([scenario_xi][edgeagree.theory.scenario_xi]). Constants that are only estimated by
        sampling certify nothing.

    Raises
    ------
    ConfigError
        If ``alpha``/``beta`` differ from ``sigma^2``/``sigma^3`` (Theorem 1 needs them), or
        no Lipschitz constant is known.

    Examples
    --------
    >>> a = analyze_scenario("paper-logarithmic", sigma=1.64, delta_l=0.01)
    >>> round(a.printed.pi, 4), a.printed.feasible
    (0.5387, True)
    """
    sc = as_scenario(sc)
    over = dict(overrides or {})
    over.update({k: v for k, v in (("protocol.sigma", sigma), ("quantizer.delta", delta))
                 if v is not None})  # fmt: skip
    if over:
        sc = sc.with_overrides(over)
    check_gains(sc)
    x = scenario_xi(sc)
    es = as_edge_space(sc.edge_space())
    x0, v0 = sc.initial_state()
    result = analyze(
        es, sc.protocol.sigma, x.printed, n=sc.agents.dim, quantizer=sc.quantizer.kind,
        delta=sc.quantizer.delta, delta_l=delta_l, xi_source=x.printed_source,
        xi_corrected=x.corrected, xi_corrected_source=x.corrected_source, radius=radius,
        z0_norm=z0_norm_of(es, x0, v0), xi_lower=x.lower,
    )  # fmt: skip
    given = None if sc.agents.lipschitz is None else x.printed
    return replace(
        result, xi_given=given, xi_computed=x.computed, xi_computed_source=x.computed_source
    )


def check_gains(sc: Scenario) -> None:
    """Refuse a scenario whose ``alpha``, ``beta`` differ from ``sigma^2``, ``sigma^3``
    (Theorem 1 assumes them)."""
    s = float(sc.protocol.sigma)
    for name, value, want in (
        ("alpha", sc.protocol.alpha_value, s**2),
        ("beta", sc.protocol.beta_value, s**3),
    ):
        if not math.isclose(float(value), want, rel_tol=1e-12, abs_tol=0.0):
            power = 2 if name == "alpha" else 3
            raise ConfigError(
                f"Theorem 1 assumes {name} = sigma^{power} = {want:g}, got {float(value):g}; "
                f"remove protocol.{name} to use the default",
                field=f"protocol.{name}",
            )
