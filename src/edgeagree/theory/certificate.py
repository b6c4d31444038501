"""The certificate of Theorem 1: its conditions and figures, for one set of formulas.

A [Certificate][edgeagree.theory.Certificate] holds the figures of Theorem 1 at one gain
``sigma`` (``alpha = sigma^2``, ``beta = sigma^3``), evaluated either with the formulas as
printed (``variant = "printed"``) or as the proof supports them (``"corrected"``, see
[the errata](https://edgeagree.readthedocs.io/errata/)). Since ``P = [[sigma, 1], [1, sigma]] (x)
H``, every figure follows from
the eigenvalues of ``H`` (Eq. (edgelyap),
[solve_edge_lyapunov][edgeagree.theory.solve_edge_lyapunov]):
``||P|| = (sigma + 1) lambda_max(H)``, ``lambda_min(P) = (sigma - 1) lambda_min(H)``,
``||P L_T1|| = sigma^2 (1 + sigma^2) ||H L_hat_O||``.
[quantizer_bounds][edgeagree.theory.quantizer_bounds] gives the quantization error bounds
each variant uses (Eqs. (normque) and (normqle)).
"""

from __future__ import annotations

import math
from dataclasses import dataclass, field
from typing import Any

import numpy as np
from numpy.typing import ArrayLike, NDArray

from ..edgespace import EdgeSpace
from ..errors import ConfigError
from ..quantizers import make_quantizer
from .inputs import Variant, validate_delta_l, validate_positive
from .lipschitz import ESTIMATED
from .lyapunov import LyapunovSolution, lambda_min_Q, spectral_norm

__all__ = [
    "Certificate",
    "Condition",
    "QuantizerBounds",
    "SigmaFigures",
    "build_certificate",
    "quantizer_bounds",
    "sigma_figures",
]

#: ``(kind, delta_u, delta_l, delta_l_source)``: the quantization error bounds of a certificate.
QuantizerBounds = tuple[str, float | None, float | None, str | None]


@dataclass(frozen=True)
class Condition:
    """One hypothesis of Theorem 1 and whether it holds.

    Attributes
    ----------
    name : str
        ``"sigma_gt_1"`` (P > 0), ``"sigma_gt_sigma_min"`` (Q > 0), ``"margin_positive"``
        (``lambda_min(Q) - 2 xi ||P|| > 0``), ``"xi_is_a_bound"`` (the Lipschitz constants of
        Assumption 1 are proven bounds, not a sampled estimate) or ``"delta_l_below_max"``
        (``pi > 0``, Eq. (lccond)).
    statement : str
        The condition in words.
    value, required : float
        The quantity and the bound it must exceed (``delta_l_below_max``: stay below;
        ``xi_is_a_bound``: 1 for a bound, 0 otherwise, against 1).
    holds : bool
    advice : str
        What to do when it fails, where the numbers alone do not say it (else empty).
    """

    name: str
    statement: str
    value: float
    required: float
    holds: bool
    advice: str = ""

    @property
    def shortfall(self) -> float:
        """How far the condition is from holding (0 when it holds)."""
        if self.holds:
            return 0.0
        return abs(self.value - self.required)

    def to_dict(self) -> dict[str, Any]:
        """JSON-ready form."""
        return {
            "name": self.name,
            "statement": self.statement,
            "value": self.value,
            "required": self.required,
            "holds": self.holds,
            "shortfall": self.shortfall,
            "advice": self.advice,
        }


@dataclass(frozen=True)
class Certificate:
    """The figures of Theorem 1 for one set of formulas (``printed`` or ``corrected``).

    Attributes
    ----------
    variant : {"printed", "corrected"}
    sigma, sigma_min : float
        The gain and the bound ``sqrt(lambda_max(H)/2 + 1)``.
    xi : (float, float)
        The Lipschitz constants used, with ``xi_source`` saying where they came from.
    xi_effective : float
        ``max(xi)`` (printed, Eq. (normf)) or ``hypot(xi)`` (corrected).
    n, num_edges : int
        Agent dimension and ``L``.
    lambda_min_Q, lambda_min_P, lambda_max_P, norm_P, norm_P_LT1, norm_RT : float
    stability_margin : float
        ``lambda_min(Q) - 2 xi_effective ||P||``.
    quantizer : str
        ``"uniform"``, ``"midtread"``, ``"logarithmic"`` or ``"none"``.
    delta_u : float or None
        Absolute per-component error bound used in Eq. (normque).
    delta_l : float or None
        Relative bound used in Eq. (normqle).
    delta_l_source : str or None
        How ``delta_l`` was obtained.
    conditions : tuple of Condition
    radius, z0_norm : float or None
        ``r`` and ``|z_T(0)|`` of the convergence-time estimate.
    """

    variant: Variant
    sigma: float
    sigma_min: float
    xi: tuple[float, float]
    xi_source: str
    xi_effective: float
    n: int
    num_edges: int
    lambda_min_Q: float
    lambda_min_P: float
    lambda_max_P: float
    norm_P: float
    norm_P_LT1: float
    norm_RT: float
    stability_margin: float
    quantizer: str
    delta_u: float | None
    delta_l: float | None
    delta_l_source: str | None
    conditions: tuple[Condition, ...] = field(default=())
    radius: float | None = None
    z0_norm: float | None = None

    # ------------------------------------------------------------------ derived figures
    @property
    def feasible(self) -> bool:
        """Whether every condition holds (the theorem certifies this case)."""
        return all(c.holds for c in self.conditions)

    @property
    def failing(self) -> tuple[Condition, ...]:
        """The conditions that do not hold."""
        return tuple(c for c in self.conditions if not c.holds)

    @property
    def kappa(self) -> float:
        """Condition number ``lambda_max(P) / lambda_min(P)`` (``inf`` if ``P`` is not > 0)."""
        return self.lambda_max_P / self.lambda_min_P if self.lambda_min_P > 0 else math.inf

    @property
    def hypotheses_hold(self) -> bool:
        """``sigma > 1``, ``sigma > sigma_min`` and a positive margin (the figures that follow
        are computed when these hold, even from an estimated ``xi``; ``feasible`` also needs
        ``xi_is_a_bound``)."""
        skip = ("delta_l_below_max", "xi_is_a_bound")
        return all(c.holds for c in self.conditions if c.name not in skip)

    @property
    def xi_is_a_bound(self) -> bool:
        """Whether ``xi`` is a proven Lipschitz bound (given or computed exactly)."""
        return all(c.holds for c in self.conditions if c.name == "xi_is_a_bound")

    @property
    def delta_l_max(self) -> float | None:
        """Eq. (lccond): ``margin / (2 ||P L_T1|| ||R^T||)``; ``None`` if not certified."""
        if not self.hypotheses_hold:
            return None
        return self.stability_margin / (2.0 * self.norm_P_LT1 * self.norm_RT)

    @property
    def uniform_radius(self) -> float | None:
        """Radius of the agreement ball for a uniform quantizer with bound ``delta_u``.

        Printed: Eq. (uccond), ``r0 = 2 sqrt(2nL) delta_u ||P L_T1|| / margin``. Corrected:
        ``sqrt(kappa) r0``, the radius of the smallest ball that holds the smallest sublevel
        set of ``V`` containing the ball of radius ``r0`` (Khalil, Thm. 4.18).
        """
        if self.delta_u is None or not self.hypotheses_hold:
            return None
        root = math.sqrt(2.0 * self.n * self.num_edges)
        r0 = 2.0 * root * self.delta_u * self.norm_P_LT1 / self.stability_margin
        return r0 if self.variant == "printed" else math.sqrt(self.kappa) * r0

    @property
    def pi(self) -> float | None:
        """``pi = margin - 2 delta_l ||P L_T1|| ||R^T||`` (Theorem 1 (2)); ``None`` without
        a relative bound."""
        if self.delta_l is None:
            return None
        return self.stability_margin - 2.0 * self.delta_l * self.norm_P_LT1 * self.norm_RT

    @property
    def decay_rate(self) -> float | None:
        """Exponent of the trajectory estimate Eq. (esm): ``pi / lambda_max(P)`` as printed,
        ``pi / (2 lambda_max(P))`` corrected; ``None`` unless feasible."""
        p = self.pi
        if p is None or not self.feasible:
            return None
        rate = p / self.lambda_max_P
        return rate if self.variant == "printed" else 0.5 * rate

    @property
    def estimate_gain(self) -> float:
        """Prefactor of Eq. (esm): ``kappa`` as printed, ``sqrt(kappa)`` corrected."""
        return self.kappa if self.variant == "printed" else math.sqrt(self.kappa)

    def z_bound(self, t: ArrayLike, z0_norm: float) -> NDArray[np.float64]:
        """The trajectory estimate ``|z_T(t)| <= gain exp(-rate t) |z_T(0)|`` of Eq. (esm).

        Parameters
        ----------
        t : (...) array_like of float
            Times, ``t >= 0``.
        z0_norm : float
            ``|z_T(0)|``.

        Returns
        -------
        (...) ndarray of float
            ``nan`` everywhere when no rate is certified.
        """
        tt = np.asarray(t, dtype=np.float64)
        rate = self.decay_rate
        if rate is None:
            return np.full(tt.shape, np.nan)
        return np.asarray(self.estimate_gain * np.exp(-rate * tt) * float(z0_norm))

    def convergence_time_for(self, r: float, z0_norm: float) -> float | None:
        """Upper bound of the time after which ``|z_T(t)| <= r`` (remark after the proof).

        Printed: ``T = -(lambda_max/pi) ln(lambda_min r / (lambda_max |z_T(0)|))``. Corrected:
        ``T = (2 lambda_max / pi) ln(sqrt(kappa) |z_T(0)| / r)``, clamped at 0.
        """
        rate = self.decay_rate
        r = validate_positive(r, "radius")
        if rate is None or z0_norm <= 0.0:
            return None if rate is None else 0.0
        T = math.log(self.estimate_gain * float(z0_norm) / r) / rate
        return T if self.variant == "printed" else max(T, 0.0)

    @property
    def convergence_time(self) -> float | None:
        """[convergence_time_for][edgeagree.theory.certificate.Certificate.convergence_time_for] at
        the stored
        ``radius`` and ``z0_norm``."""
        if self.radius is None or self.z0_norm is None:
            return None
        return self.convergence_time_for(self.radius, self.z0_norm)

    def to_dict(self) -> dict[str, Any]:
        """JSON-ready dict with the keys required by issue #3 (and a few more)."""
        d: dict[str, Any] = {
            "sigma": self.sigma,
            "sigma_min": self.sigma_min,
            "xi": list(self.xi),
            "xi_source": self.xi_source,
            "xi_effective": self.xi_effective,
            "lambda_min_Q": self.lambda_min_Q,
            "lambda_min_P": self.lambda_min_P,
            "lambda_max_P": self.lambda_max_P,
            "norm_P": self.norm_P,
            "norm_P_LT1": self.norm_P_LT1,
            "norm_RT": self.norm_RT,
            "stability_margin": self.stability_margin,
            "feasible": self.feasible,
            "failing": [c.to_dict() for c in self.failing],
            "delta_l_max": self.delta_l_max,
            "quantizer": self.quantizer,
        }
        if self.delta_u is not None:
            d["delta_u"] = self.delta_u
            d["uniform_radius"] = self.uniform_radius
        if self.delta_l is not None:
            d.update(
                delta_l=self.delta_l,
                delta_l_source=self.delta_l_source,
                pi=self.pi,
                decay_rate=self.decay_rate,
                estimate_gain=self.estimate_gain,
                convergence_time=self.convergence_time,
                convergence_radius=self.radius,
                z0_norm=self.z0_norm,
            )
        return d


@dataclass(frozen=True)
class SigmaFigures:
    """The ``sigma``-dependent norms, from the eigenvalues of ``H`` (``O(N)``)."""

    sigma: float
    sigma_min: float
    lambda_min_Q: float
    lambda_min_P: float
    lambda_max_P: float
    norm_P_LT1: float


def sigma_figures(sol: LyapunovSolution, sigma: float) -> SigmaFigures:
    """The figures of Theorem 1 at ``sigma`` that both certificates share (``O(N)``)."""
    h = sol.eigenvalues
    s = sigma
    return SigmaFigures(
        s,
        math.sqrt(sol.lambda_max / 2.0 + 1.0),
        float(lambda_min_Q(h, s)),
        (s - 1.0) * sol.lambda_min,
        (s + 1.0) * sol.lambda_max,
        s**2 * (1.0 + s**2) * sol.norm_H_LO,
    )


def _xi_condition(
    xi: tuple[float, float], xi_source: str, xi_lower: tuple[float, float] | None
) -> Condition:
    """``xi_is_a_bound``: a sampled estimate is a lower bound of the constant, not a proof."""
    statement = "xi is a proven Lipschitz bound (Assumption 1), not a sampled estimate"
    shown = f"({xi[0]:.6g}, {xi[1]:.6g})"
    if xi_source == ESTIMATED:
        advice = (
            f"xi = {shown} is estimated by sampling difference quotients, a lower bound of "
            "the model's Lipschitz constants and no proof of Assumption 1; give proven "
            "constants as agents.lipschitz = [xi_1, xi_2] in the scenario (the estimate is "
            "still shown as xi_computed)"
        )
        return Condition("xi_is_a_bound", statement, 0.0, 1.0, False, advice)
    if xi_lower is not None and any(
        g < e * (1.0 - 1e-6) - 1e-12 for g, e in zip(xi, xi_lower, strict=True)
    ):
        advice = (
            f"xi = {shown} ({xi_source}) is below the model's sampled difference quotients "
            f"({xi_lower[0]:.6g}, {xi_lower[1]:.6g}), a lower bound of its Lipschitz "
            "constants, so it cannot satisfy Assumption 1; give larger agents.lipschitz"
        )
        return Condition("xi_is_a_bound", statement, 0.0, 1.0, False, advice)
    return Condition("xi_is_a_bound", statement, 1.0, 1.0, True)


def _conditions(
    fig: SigmaFigures,
    margin: float,
    delta_l: float | None,
    denom: float,
    xi_condition: Condition | None = None,
) -> tuple[Condition, ...]:
    conds = [
        Condition("sigma_gt_1", "sigma > 1 (P positive definite)", fig.sigma, 1.0, fig.sigma > 1),
        Condition(
            "sigma_gt_sigma_min",
            "sigma > sqrt(lambda_max(H)/2 + 1) (Q positive definite)",
            fig.sigma,
            fig.sigma_min,
            fig.sigma > fig.sigma_min and fig.lambda_min_Q > 0,
        ),
        Condition(
            "margin_positive",
            "lambda_min(Q) - 2 xi ||P|| > 0",
            margin,
            0.0,
            margin > 0.0,
        ),
    ]
    if xi_condition is not None:
        conds.append(xi_condition)
    if delta_l is not None:
        dmax = margin / denom
        conds.append(
            Condition(
                "delta_l_below_max",
                "delta_l < (lambda_min(Q) - 2 xi ||P||) / (2 ||P L_T1|| ||R^T||), Eq. (lccond)",
                delta_l,
                dmax,
                delta_l < dmax,
            )
        )
    return tuple(conds)


def build_certificate(
    variant: Variant,
    fig: SigmaFigures,
    es: EdgeSpace,
    n: int,
    xi: tuple[float, float],
    xi_source: str,
    quant: QuantizerBounds,
    radius: float | None,
    z0_norm: float | None,
    xi_lower: tuple[float, float] | None = None,
) -> Certificate:
    """The certificate ``variant`` from the shared figures ``fig`` and its own ``xi``.

    ``quant`` is one entry of [quantizer_bounds][edgeagree.theory.quantizer_bounds].
    """
    xi_eff = max(xi) if variant == "printed" else math.hypot(*xi)
    norm_RT = _norm_RT(es)
    margin = fig.lambda_min_Q - 2.0 * xi_eff * fig.lambda_max_P
    kind, delta_u, delta_l, dl_source = quant
    xi_cond = _xi_condition(xi, xi_source, xi_lower)
    conds = _conditions(fig, margin, delta_l, 2.0 * fig.norm_P_LT1 * norm_RT, xi_cond)
    return Certificate(
        variant, fig.sigma, fig.sigma_min, xi, xi_source, xi_eff, n, es.graph.num_edges,
        fig.lambda_min_Q, fig.lambda_min_P, fig.lambda_max_P, fig.lambda_max_P, fig.norm_P_LT1,
        norm_RT, margin, kind, delta_u, delta_l, dl_source, conds, radius, z0_norm,
    )  # fmt: skip


def _norm_RT(es: EdgeSpace) -> float:
    # ||R^T||^2 = lambda_max(R R^T) = 1 + ||T||^2 (R = [I T])
    return math.sqrt(1.0 + spectral_norm(es.T) ** 2)


def quantizer_bounds(
    kind: str, delta: float | None = None, delta_l: float | None = None
) -> dict[Variant, QuantizerBounds]:
    """The error bounds that each certificate uses for a quantizer.

    Parameters
    ----------
    kind : {"uniform", "midtread", "logarithmic", "none"}
    delta : float, optional
        The quantizer's step (for ``"logarithmic"``: ``delta_u`` in the log domain).
    delta_l : float, optional
        A relative bound to use directly (both variants), instead of one derived from
        ``delta``.

    Returns
    -------
    dict
        ``{"printed": (kind, delta_u, delta_l, delta_l_source), "corrected": (...)}``.
        Uniform kinds: ``delta_u = delta`` in both (the paper's assumption
        ``|q_u(a) - a| <= delta_u`` holds, if loosely, for its mid-rise map). Logarithmic:
        printed ``delta_l = 1 - exp(-delta_u)`` (Sec. 4.2), corrected the exact
        ``exp(delta_u / 2) - 1``.
    """
    if delta_l is not None:
        d = validate_delta_l(delta_l)
        q = ("logarithmic", None, d, "given")
        return {"printed": q, "corrected": q}
    if kind == "none":
        q0: QuantizerBounds = ("none", 0.0, 0.0, "exact")
        return {"printed": q0, "corrected": q0}
    if delta is None:
        raise ConfigError(f"quantizer {kind!r} needs a step delta", field="quantizer.delta")
    qz = make_quantizer(kind, delta)
    if kind == "logarithmic":
        assert qz.paper_delta_l is not None
        printed, corrected = "1 - exp(-delta_u)", "exp(delta_u/2) - 1"
        return {
            "printed": (kind, None, _log_delta_l(qz.paper_delta_l, delta, printed), printed),
            "corrected": (kind, None, _log_delta_l(qz.rel_bound, delta, corrected), corrected),
        }
    return {"printed": (kind, qz.delta, None, None), "corrected": (kind, qz.delta, None, None)}


def _log_delta_l(value: float, delta: float, formula: str) -> float:
    """The relative bound ``value`` derived from ``quantizer.delta``; an error names the step."""
    if 0.0 < value < 1.0:
        return value
    raise ConfigError(
        f"the logarithmic quantizer's step delta_u = {delta:g} gives the relative bound "
        f"delta_l = {formula} = {value:.6g}, outside (0, 1) where Theorem 1 (2) is evaluated "
        "(and far above what it certifies, Eq. (lccond)); choose a smaller quantizer.delta "
        "(delta_u < 2 ln 2 = 1.386 for the exact bound), or give a relative bound delta_l "
        "directly (option --delta-l)",
        field="quantizer.delta",
    )
