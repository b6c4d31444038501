"""The results: a checked certificate and the outcome of a search, as strict JSON."""

from __future__ import annotations

import json
import math
from dataclasses import dataclass, field
from typing import Any

import numpy as np

from ..._files import to_jsonable
from ...edgespace import EdgeSpace
from ..inputs import validate_positive
from .check import CertificateCheck
from .system import Array, Kind

__all__ = [
    "LmiCertificate",
    "LmiResult",
]


def _finite_or_none(x: float | None) -> float | None:
    return None if x is None or not math.isfinite(x) else float(x)


@dataclass(frozen=True, eq=False)
class LmiCertificate:
    """A checked Lyapunov certificate: ``P``, the multipliers and what they certify.

    Attributes
    ----------
    kind : {"logarithmic", "uniform"}
    P : (2m, 2m) ndarray
        Rows and columns ``[x_T; v_T]`` in the order of ``tree_edges``.
    rate : float
        ``r`` with ``V' <= -2 r V`` (logarithmic); ``a / 2`` for the uniform decay ``a``.
    delta_l : float or None
        The sector bound certified (logarithmic).
    delta_u : float or None
        The uniform quantizer step (per-channel error ``<= delta_u / 2``).
    xi : (float, float)
    alpha, beta : float
    tau, a, b : (m,) ndarray
        Lipschitz multipliers per tree edge (empty when ``xi = (0, 0)``).
    lam : (2L,) ndarray
        Per-channel multipliers, channels ``[(c, x)] + [(c, v)]`` over ``channel_edges``.
    tree_edges, channel_edges : tuple of int
        1-based graph edge numbers of the tree edges and of the channels' edges.
    solver, status : str
        The SDP solver and its status.
    check : CertificateCheck
    solve_time : float
        Seconds in the solver.
    n : int
        Agent dimension (only the uniform bound depends on it).
    space : EdgeSpace
        The decomposition it was computed on (not exported).
    p_family : str
        The family ``P`` was searched in: ``"full"`` (every symmetric ``P``) or the structured
        one of `edgeagree.theory.lmi.structured` (large graphs).
    """

    kind: Kind
    P: Array
    rate: float
    delta_l: float | None
    delta_u: float | None
    xi: tuple[float, float]
    alpha: float
    beta: float
    tau: Array
    a: Array
    b: Array
    lam: Array
    tree_edges: tuple[int, ...]
    channel_edges: tuple[int, ...]
    solver: str
    status: str
    check: CertificateCheck
    solve_time: float = 0.0
    n: int = 1
    space: EdgeSpace | None = field(default=None, repr=False)
    p_family: str = "full"

    @property
    def certified(self) -> bool:
        """Whether the numpy check passed."""
        return self.check.passed

    @property
    def gain(self) -> float:
        """``sqrt(cond P)``: the prefactor of ``|z_T(t)| <= gain e^{-rt} |z_T(0)|``."""
        w = np.linalg.eigvalsh(self.P)
        return math.sqrt(float(w[-1] / w[0])) if w[0] > 0 else math.inf

    @property
    def ultimate_bound(self) -> float | None:
        """Uniform quantizer: ``limsup |z_T| <= sqrt(n sum lam delta_u^2/4 / (2 rate lmin P))``."""
        if self.kind != "uniform" or self.delta_u is None:
            return None
        gamma = self.n * float(np.sum(self.lam)) * self.delta_u**2 / 4.0 / (2.0 * self.rate)
        return math.sqrt(gamma / self.check.lambda_min_P)

    def z_bound(self, t: Any, z0_norm: float) -> Array:
        """``gain * exp(-rate t) * |z_T(0)|`` (logarithmic quantizer), shape of ``t``."""
        return np.asarray(self.gain * np.exp(-self.rate * np.asarray(t, float)) * float(z0_norm))

    def convergence_time(self, radius: float, z0_norm: float) -> float:
        """Time after which ``|z_T(t)| <= radius``: ``ln(gain |z_T(0)| / radius) / rate``."""
        r = validate_positive(radius, "radius")
        if z0_norm <= 0.0:
            return 0.0
        return max(math.log(self.gain * float(z0_norm) / r) / self.rate, 0.0)

    def to_dict(self) -> dict[str, Any]:
        """JSON-ready dict (non-finite numbers as ``None``)."""
        d = {
            "kind": self.kind, "P": self.P, "rate": self.rate, "delta_l": self.delta_l,
            "delta_u": self.delta_u, "xi": list(self.xi), "alpha": self.alpha, "beta": self.beta,
            "multipliers": {"lipschitz_tau": self.tau, "lipschitz_a": self.a,
                            "lipschitz_b": self.b, "channel_lambda": self.lam},
            "tree_edges": list(self.tree_edges), "channel_edges": list(self.channel_edges),
            "solver": self.solver, "status": self.status, "certified": self.certified,
            "check_margin": self.check.margin, "check_tol": self.check.tol,
            "check_reason": self.check.reason, "lambda_min_P": self.check.lambda_min_P,
            "gain": self.gain, "ultimate_bound": self.ultimate_bound, "n": self.n,
            "solve_time": self.solve_time, "p_family": self.p_family,
        }  # fmt: skip
        return dict(to_jsonable(d))


@dataclass(frozen=True, eq=False)
class LmiResult:
    """The outcome of one search (bisection or design): the best checked certificate.

    Attributes
    ----------
    quantity : {"delta_l_max", "rate", "uniform_bound"}
    value : float or None
        The certified value (``None``: nothing certified; ``reason`` says why).
    certificate : LmiCertificate or None
        The certificate behind ``value`` (it passed the numpy check).
    reason : str
    log : tuple of dict
        Every solve: the parameter tried, solver status, check verdict and margin.
    solve_time : float
        Total seconds.
    """

    quantity: str
    value: float | None
    certificate: LmiCertificate | None
    reason: str = ""
    log: tuple[dict[str, Any], ...] = field(default=())
    solve_time: float = 0.0

    @property
    def delta_l_max(self) -> float | None:
        """The certified ``delta_l`` (for ``quantity == "delta_l_max"``)."""
        return self.value if self.quantity == "delta_l_max" else None

    def to_dict(self) -> dict[str, Any]:
        """JSON-ready dict with ``delta_l_max`` (or ``rate``/``uniform_bound``) and
        ``certificate``."""
        cert = None if self.certificate is None else self.certificate.to_dict()
        d = {
            self.quantity: self.value, "quantity": self.quantity, "certificate": cert,
            "reason": self.reason, "log": list(self.log), "solve_time": self.solve_time,
        }  # fmt: skip
        return dict(to_jsonable(d))

    def to_json(self) -> str:
        """Strict JSON (``NaN``/``inf`` written as ``null``)."""
        return json.dumps(self.to_dict(), allow_nan=False)
