"""The certificate of Theorem 1 of the paper, as printed and as corrected (Sec. 3.2).

For a quasi-strongly connected digraph with essential edge Laplacian ``L_hat_e``
((N-1) x (N-1)) and ``L_hat_O = E_T^T E_odot^w`` ((N-1) x L), agents of dimension ``n`` with
Lipschitz constants ``(xi_1, xi_2)`` (Assumption 1) and the gains ``alpha = sigma^2``,
``beta = sigma^3``, the proof of Theorem 1 uses

* ``H``: the symmetric solution of the Lyapunov equation Eq. (edgelyap). **As printed,**
  ``H L_hat_e + L_hat_e^T H = -I`` **has no positive definite solution**: the eigenvalues of
  ``L_hat_e`` lie in the open right half-plane (Lemmas 1 and 3), so ``-L_hat_e`` is Hurwitz and
  the printed equation forces ``H < 0``. The proof needs ``H L_hat_e + L_hat_e^T H = +I``; that
  is the equation solved here (the printed closed form of ``Q`` follows from it exactly).
* ``P = [[sigma H, H], [H, sigma H]]`` (positive definite iff ``sigma > 1``),
  ``L_T = [[0, I], [-sigma^2 L_hat_e, -sigma^3 L_hat_e]]``,
  ``L_T1 = [[0, 0], [-sigma^2 L_hat_O, -sigma^3 L_hat_O]]``, Eq. (STsubsys);
* ``Q = -(P L_T + L_T^T P) = [[s^2 I, s^3 I - s H], [s^3 I - s H, s^4 I - 2 H]]``, positive
  definite iff ``sigma > sigma_min = sqrt(lambda_max(H)/2 + 1)`` (Schur complement
  ``H (2 (sigma^2 - 1) I - H)``).

Since ``P = [[sigma, 1], [1, sigma]] (x) H`` and ``Q`` splits into 2 x 2 blocks on the
eigenvectors of ``H``, every figure of the theorem follows from one symmetric eigendecomposition
of ``H`` (``O(N^3)``, once) and is then ``O(N)`` per ``sigma``:
``||P|| = (sigma + 1) lambda_max(H)``, ``lambda_min(P) = (sigma - 1) lambda_min(H)``,
``||P L_T1|| = sigma^2 (1 + sigma^2) ||H L_hat_O||``. The dense matrices are also built (for
the residual checks) in :class:`TheoryMatrices`.

Two certificates are computed (:class:`TheoremAnalysis`): ``printed`` evaluates the formulas as
printed, ``corrected`` the ones that the proof actually supports (``docs/errata.md``):

=================  ================================  ========================================
figure             printed                           corrected
=================  ================================  ========================================
``|F_T|`` bound    ``max(xi1, xi2) |z_T|``, (normf)  ``sqrt(xi1^2 + xi2^2) |z_T|``
uniform radius     ``r0`` of Eq. (uccond)            ``sqrt(kappa) r0``, ``kappa = cond(P)``
Eq. (esm)          ``kappa exp(-pi t / lmax)``       ``sqrt(kappa) exp(-pi t / (2 lmax))``
convergence time   ``(lmax/pi) ln(kappa |z0|/r)``    ``(2 lmax/pi) ln(sqrt(kappa) |z0|/r)``
log. ``delta_l``   ``1 - exp(-delta_u)``, Sec. 4.2   exact ``exp(delta_u/2) - 1``
``xi``             as given (published)              computed from the model when possible
=================  ================================  ========================================

(``lmax = lambda_max(P)``.)
"""

from __future__ import annotations

import math
import os
import warnings
from collections.abc import Mapping
from dataclasses import dataclass, field, replace
from functools import cached_property
from pathlib import Path
from typing import Any, Literal

import numpy as np
import scipy.linalg as sla
from numpy.typing import ArrayLike, NDArray

from .edgespace import EdgeSpace, decompose
from .errors import ConfigError, TooLargeError
from .graph import Digraph
from .quantizers import make_quantizer

__all__ = [
    "THEORY_MAX",
    "Certificate",
    "Condition",
    "LyapunovSolution",
    "TheoremAnalysis",
    "TheoryMatrices",
    "analyze",
    "analyze_scenario",
    "lambda_min_Q",
    "solve_edge_lyapunov",
    "theory_matrices",
]

#: Largest number of tree edges ``N - 1`` for which the dense O(N^3) analysis runs: one
#: Lyapunov solve (Bartels-Stewart on a real Schur form of ``L_hat_e``, about 90 % of the time)
#: and one symmetric eigenvalue problem of size ``N - 1``. Measured on the 2-core development
#: machine (a path graph, loaded by other work): ``analyze`` takes about 3 s at ``N = 500``,
#: 6 s at 1000 and 17-20 s at 1500; 3000 would take 3 minutes or more. The limit keeps the
#: largest accepted graph well under a minute.
THEORY_MAX = 1500

#: Relative residual ``||H L + L^T H - I|| / (1 + 2 ||H|| ||L||)`` (infinity norms) above
#: which the Lyapunov solve of Eq. (edgelyap) is rejected as failed.
LYAPUNOV_RTOL = 1e-8

#: ``xi_source`` of Lipschitz constants obtained by sampling (a lower bound, not a proof).
ESTIMATED = "estimated"

#: Default radius ``r`` of the convergence-time estimate (remark after the proof).
DEFAULT_RADIUS = 1e-2

Array = NDArray[np.float64]
Variant = Literal["printed", "corrected"]


def _ro(a: ArrayLike) -> Array:
    out = np.array(a, dtype=np.float64)
    out.setflags(write=False)
    return out


# ============================================================ validation helpers
def validate_sigma(sigma: Any, name: str = "sigma") -> float:
    """Return ``sigma`` as a float after checking that it is finite and positive."""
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
    try:
        a, b = (float(v) for v in xi)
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
    try:
        v = float(value)
    except (TypeError, ValueError):
        raise ConfigError(f"expected a positive number, got {value!r}", field=name) from None
    if not (math.isfinite(v) and v > 0.0):
        raise ConfigError(f"expected a finite positive number, got {value!r}", field=name)
    return v


def as_edge_space(space: EdgeSpace | Digraph) -> EdgeSpace:
    """Return the :class:`EdgeSpace` of ``space`` and refuse graphs too large to analyse.

    Raises
    ------
    NotQuasiStronglyConnectedError
        If a :class:`Digraph` has no directed spanning tree.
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


# ============================================================ Lyapunov equation
@dataclass(frozen=True, eq=False)
class LyapunovSolution:
    """The matrix ``H`` of Eq. (edgelyap), solved with the sign the proof needs.

    Attributes
    ----------
    H : (N-1, N-1) ndarray
        Symmetric positive definite solution of ``H L_hat_e + L_hat_e^T H = I``.
    eigenvalues : (N-1,) ndarray
        Eigenvalues of ``H``, ascending.
    residual : float
        ``||H L_hat_e + L_hat_e^T H - I||_F``.
    printed_solution_max_eigenvalue : float
        ``lambda_max`` of the solution of the printed equation ``... = -I``; it is ``< 0``
        (the printed equation has no positive definite solution). The Lyapunov operator is
        linear and, the spectrum of ``L_hat_e`` lying in ``Re > 0``, invertible, so that
        solution is exactly ``-H`` and this is ``-lambda_min(H)``
        (:func:`edgeagree.audit.audit_proof` solves the printed equation on its own).
    norm_H_LO : float
        ``||H L_hat_O||_2``.
    relative_residual : float
        ``||R||_inf / (1 + 2 ||H||_inf ||L_hat_e||_inf)`` with ``R = H L_hat_e + L_hat_e^T H
        - I``; at most :data:`LYAPUNOV_RTOL` (else :func:`solve_edge_lyapunov` raises).
    """

    H: Array
    eigenvalues: Array
    residual: float
    printed_solution_max_eigenvalue: float
    norm_H_LO: float
    relative_residual: float = 0.0

    @cached_property
    def eigenvectors(self) -> Array:
        """Orthonormal eigenvectors (columns) of ``H``, computed on first access."""
        return _ro(np.linalg.eigh(self.H)[1])

    @property
    def lambda_max(self) -> float:
        """Largest eigenvalue of ``H``."""
        return float(self.eigenvalues[-1])

    @property
    def lambda_min(self) -> float:
        """Smallest eigenvalue of ``H``."""
        return float(self.eigenvalues[0])


def solve_edge_lyapunov(space: EdgeSpace | Digraph) -> LyapunovSolution:
    """Solve Eq. (edgelyap) with the sign the proof of Theorem 1 needs.

    Parameters
    ----------
    space : EdgeSpace or Digraph
        The spanning-tree decomposition (or a quasi-strongly connected digraph).

    Returns
    -------
    LyapunovSolution

    Notes
    -----
    The paper prints :math:`H \\hat L_e + \\hat L_e^T H = -I_{N-1}` with :math:`H > 0`. Since
    the spectrum of :math:`\\hat L_e` lies in the open right half-plane, the unique solution of
    the printed equation is :math:`H = -\\int_0^\\infty e^{-\\hat L_e^T t} e^{-\\hat L_e t} dt
    < 0`. The solution used here is that of :math:`H \\hat L_e + \\hat L_e^T H = I`, i.e.
    ``scipy.linalg.solve_continuous_lyapunov(L_hat_e.T, I)``; it equals minus the printed one.

    Examples
    --------
    >>> from edgeagree.graph import Digraph
    >>> g = Digraph.from_edges([(1, 2), (2, 3), (3, 4), (3, 5), (5, 1)],
    ...                        weights=[0.12, 0.24, 0.44, 0.43, 0.09])
    >>> sol = solve_edge_lyapunov(g)
    >>> round(sol.lambda_max, 5), sol.printed_solution_max_eigenvalue < 0
    (3.06741, True)
    """
    es = as_edge_space(space)
    L = es.L_hat_e
    eye = np.eye(es.n_tree)
    # a failed solve (overflow, scipy's perturbation warning) is caught by the checks below
    with np.errstate(all="ignore"), warnings.catch_warnings():
        warnings.simplefilter("ignore", RuntimeWarning)
        H = sla.solve_continuous_lyapunov(L.T, eye)
        H = 0.5 * (H + H.T)
        R = H @ L + L.T @ H - eye
        residual = float(np.linalg.norm(R))
        rel = _inf_norm(R) / (1.0 + 2.0 * _inf_norm(H) * _inf_norm(L))
    _check_lyapunov(es, H, rel)
    w = np.linalg.eigvalsh(H)
    if not w[0] > 0.0:
        _raise_lyapunov(es, f"the solution H is not positive definite (lambda_min {w[0]:.3g})")
    return LyapunovSolution(_ro(H), _ro(w), residual, -float(w[0]), _norm_2(H @ es.L_hat_O), rel)


def _inf_norm(M: Array) -> float:
    """``||M||_inf`` (largest absolute row sum), without squaring (no overflow)."""
    return float(np.abs(M).sum(axis=1).max()) if M.size else 0.0


def _norm_2(M: Array) -> float:
    """Spectral norm of a (m, k) matrix from the largest eigenvalue of the smaller Gram matrix
    (one symmetric eigenvalue, not a full SVD)."""
    if M.size == 0:
        return 0.0
    G = M @ M.T if M.shape[0] <= M.shape[1] else M.T @ M
    k = G.shape[0] - 1
    top = sla.eigh(G, eigvals_only=True, subset_by_index=[k, k])
    return float(math.sqrt(max(float(top[0]), 0.0)))


def _check_lyapunov(es: EdgeSpace, H: Array, rel: float) -> None:
    if not np.isfinite(H).all():
        _raise_lyapunov(es, "the solution H has entries that are not finite (overflow)")
    if not rel <= LYAPUNOV_RTOL:
        _raise_lyapunov(
            es, f"relative residual {rel:.3g} of H L_hat_e + L_hat_e^T H = I (tolerance "
            f"{LYAPUNOV_RTOL:g})"
        )  # fmt: skip


def _raise_lyapunov(es: EdgeSpace, what: str) -> None:
    w = es.graph.weights
    lo, hi = float(np.min(np.abs(w))), float(np.max(np.abs(w)))
    raise ConfigError(
        f"the Lyapunov equation Eq. (edgelyap) could not be solved in floating point: {what}. "
        f"The weights range from {lo:.3g} to {hi:.3g}: too large or too small (or too spread) "
        "for H ~ 1/weight to be representable; rescale them towards 1 and analyse the "
        "rescaled graph (the figures of Theorem 1 are not scale-invariant)",
        field="graph.weights",
    )


def lambda_min_Q(h: ArrayLike, sigma: ArrayLike) -> NDArray[np.float64]:
    """Smallest eigenvalue of ``Q(sigma)`` from the eigenvalues ``h`` of ``H``.

    Parameters
    ----------
    h : (M,) array_like of float
        Eigenvalues of ``H``.
    sigma : (...) array_like of float
        Gains; broadcast over a leading batch.

    Returns
    -------
    (...) ndarray of float

    Notes
    -----
    On an eigenvector ``u`` of ``H`` (eigenvalue ``h``) the closed form of ``Q`` acts on
    ``span{[u; 0], [0; u]}`` as :math:`\\begin{pmatrix} s^2 & s^3 - s h \\\\ s^3 - s h & s^4 -
    2h \\end{pmatrix}`, whose smaller eigenvalue is
    :math:`\\frac{a + c}{2} - \\sqrt{(\\frac{a - c}{2})^2 + b^2}`. That difference cancels
    catastrophically for large ``sigma`` (both terms are about ``s^4 / 2``); it is evaluated as
    ``det / lambda_max`` with the exact determinant
    :math:`ac - b^2 = s^2 h (2 s^2 - 2 - h)`, accurate for every ``sigma``. The determinant is
    positive iff :math:`s^2 > 1 + h/2` and the trace is then positive, so ``Q > 0`` for every
    ``sigma > sigma_min``, with :math:`\\lambda_{\\min}(Q) \\to 2 \\lambda_{\\min}(H)` as
    ``sigma -> inf``: without a Lipschitz term the margin has no upper end.

    >>> float(lambda_min_Q([1.0], 2.0)) > 0
    True
    >>> round(float(lambda_min_Q([1.0], 1e6)), 9)  # tends to 2 h
    2.0
    """
    s = np.asarray(sigma, dtype=np.float64)[..., None]
    hh = np.asarray(h, dtype=np.float64)
    a, b, c = s**2, s**3 - s * hh, s**4 - 2.0 * hh
    big = 0.5 * (a + c) + np.hypot(0.5 * (a - c), b)
    det = s**2 * hh * (2.0 * s**2 - 2.0 - hh)
    return np.asarray(np.min(det / big, axis=-1))


# ============================================================ dense matrices
@dataclass(frozen=True, eq=False)
class TheoryMatrices:
    """The dense matrices of the proof of Theorem 1 at one ``sigma`` (Sec. 3.2).

    Attributes
    ----------
    sigma : float
    H : (N-1, N-1) ndarray
    P : (2(N-1), 2(N-1)) ndarray
        ``[[sigma H, H], [H, sigma H]]``.
    L_T : (2(N-1), 2(N-1)) ndarray
        ``[[0, I], [-sigma^2 L_hat_e, -sigma^3 L_hat_e]]``, Eq. (STsubsys).
    L_T1 : (2(N-1), 2L) ndarray
        ``[[0, 0], [-sigma^2 L_hat_O, -sigma^3 L_hat_O]]``, Eq. (STsubsys).
    Q : (2(N-1), 2(N-1)) ndarray
        ``-(P L_T + L_T^T P)``.
    Q_closed_form : (2(N-1), 2(N-1)) ndarray
        ``[[s^2 I, s^3 I - s H], [s^3 I - s H, s^4 I - 2 H]]`` as printed in the proof.
    Q_residual : float
        ``max |Q - Q_closed_form|``.
    schur : (N-1, N-1) ndarray
        ``Q_3 - Q_2^T Q_1^{-1} Q_2``.
    schur_closed_form : (N-1, N-1) ndarray
        ``H (2 (sigma^2 - 1) I - H)`` as printed.
    """

    sigma: float
    H: Array
    P: Array
    L_T: Array
    L_T1: Array
    Q: Array
    Q_closed_form: Array
    schur: Array
    schur_closed_form: Array

    @property
    def Q_residual(self) -> float:
        """``max |Q - Q_closed_form|``."""
        return float(np.abs(self.Q - self.Q_closed_form).max())

    @property
    def schur_residual(self) -> float:
        """``max |schur - schur_closed_form|``."""
        return float(np.abs(self.schur - self.schur_closed_form).max())


def theory_matrices(
    space: EdgeSpace | Digraph, sigma: float, H: ArrayLike | None = None
) -> TheoryMatrices:
    """Build ``P``, ``L_T``, ``L_T1``, ``Q`` and the Schur complement at ``sigma``.

    Parameters
    ----------
    space : EdgeSpace or Digraph
    sigma : float
        Gain, ``alpha = sigma^2``, ``beta = sigma^3``.
    H : (N-1, N-1) array_like, optional
        The Lyapunov matrix; by default that of :func:`solve_edge_lyapunov` (the ``+I`` sign).
        Pass the printed (``-I``) solution to see the closed form of ``Q`` fail.

    Returns
    -------
    TheoryMatrices
    """
    es = as_edge_space(space)
    s = validate_sigma(sigma)
    Hm = solve_edge_lyapunov(es).H if H is None else np.asarray(H, dtype=np.float64)
    m, L = es.n_tree, es.graph.num_edges
    I, Z = np.eye(m), np.zeros((m, m))
    Le, LO = es.L_hat_e, es.L_hat_O
    P = np.block([[s * Hm, Hm], [Hm, s * Hm]])
    L_T = np.block([[Z, I], [-(s**2) * Le, -(s**3) * Le]])
    L_T1 = np.block([[np.zeros((m, 2 * L))], [-(s**2) * LO, -(s**3) * LO]])
    Q = -(P @ L_T + L_T.T @ P)
    Q2 = s**3 * I - s * Hm
    Qc = np.block([[s**2 * I, Q2], [Q2, s**4 * I - 2.0 * Hm]])
    Q1, Q2p, Q3 = Q[:m, :m], Q[:m, m:], Q[m:, m:]
    schur = Q3 - Q2p.T @ np.linalg.solve(Q1, Q2p)
    schur_c = Hm @ (2.0 * (s**2 - 1.0) * I - Hm)
    return TheoryMatrices(
        s, _ro(Hm), _ro(P), _ro(L_T), _ro(L_T1), _ro(Q), _ro(Qc), _ro(schur), _ro(schur_c)
    )


# ============================================================ the certificate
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
        """:meth:`convergence_time_for` at the stored ``radius`` and ``z0_norm``."""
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


# ------------------------------------------------------------------ building the certificate
@dataclass(frozen=True)
class _Figures:
    """The ``sigma``-dependent norms, from the eigenvalues of ``H`` (``O(N)``)."""

    sigma: float
    sigma_min: float
    lambda_min_Q: float
    lambda_min_P: float
    lambda_max_P: float
    norm_P_LT1: float


def _figures(sol: LyapunovSolution, sigma: float) -> _Figures:
    h = sol.eigenvalues
    s = sigma
    return _Figures(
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
    fig: _Figures,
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


def _certificate(
    variant: Variant,
    fig: _Figures,
    es: EdgeSpace,
    n: int,
    xi: tuple[float, float],
    xi_source: str,
    quant: tuple[str, float | None, float | None, str | None],
    radius: float | None,
    z0_norm: float | None,
    xi_lower: tuple[float, float] | None = None,
) -> Certificate:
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
    return math.sqrt(1.0 + _norm_2(es.T) ** 2)


def quantizer_bounds(
    kind: str, delta: float | None = None, delta_l: float | None = None
) -> dict[Variant, tuple[str, float | None, float | None, str | None]]:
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
        q0: tuple[str, float | None, float | None, str | None] = ("none", 0.0, 0.0, "exact")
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
        Quantizer kind; with ``delta`` its step (see :func:`quantizer_bounds`).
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
    fig = _figures(sol, s)
    src_c = xi_source if xi_corrected is None else (xi_corrected_source or "given")
    lower = None if xi_lower is None else validate_xi(xi_lower, "xi_lower")
    args = (r, z0_norm, lower)
    printed = _certificate("printed", fig, es, int(n), xi_p, xi_source, quant["printed"], *args)
    corrected = _certificate("corrected", fig, es, int(n), xi_c, src_c, quant["corrected"], *args)
    src_computed = xi_corrected_source if xi_corrected is not None else None
    return TheoremAnalysis(es, sol, printed, corrected, xi_p, xi_corrected, src_computed)


# ============================================================ scenarios
def model_lipschitz(model: Any) -> tuple[tuple[float, float], str] | None:
    """The Lipschitz constants of an agent model and how they were obtained.

    Parameters
    ----------
    model : object
        An agent model; its ``lipschitz()`` method (if any) returns ``(xi_1, xi_2)`` or an
        object with ``xi``/``xi1``/``xi2`` and an optional ``exact`` flag (or ``source``).

    Returns
    -------
    ((xi_1, xi_2), source) or None
        ``source`` is ``"computed exactly"`` or ``"estimated"``; ``None`` if the model has no
        Lipschitz constant.
    """
    fn = getattr(model, "lipschitz", None)
    if fn is None:
        return None
    res = fn() if callable(fn) else fn
    if res is None:
        return None
    exact = getattr(res, "exact", getattr(model, "lipschitz_exact", True))
    source = getattr(res, "source", None)
    if hasattr(res, "xi"):
        res = res.xi
    elif hasattr(res, "xi1"):
        res = (res.xi1, res.xi2)
    xi = validate_xi(res, "agents.model.lipschitz()")
    if not isinstance(source, str):
        source = "computed exactly" if exact else "estimated"
    return xi, source


@dataclass(frozen=True)
class ScenarioXi:
    """The Lipschitz constants of a scenario, for each certificate, and where they came from.

    Attributes
    ----------
    printed, corrected : (float, float)
        The constants each certificate uses.
    printed_source, corrected_source : str
    computed : (float, float) or None
        The model's own constants (``computed_source`` says whether exact or estimated).
    computed_source : str or None
    lower : (float, float) or None
        A sampled estimate (a lower bound) that given constants must not fall below.
    """

    printed: tuple[float, float]
    printed_source: str
    corrected: tuple[float, float]
    corrected_source: str
    computed: tuple[float, float] | None
    computed_source: str | None
    lower: tuple[float, float] | None

    @property
    def is_estimate(self) -> bool:
        """Whether the corrected certificate has nothing better than a sampled estimate."""
        return self.corrected_source == ESTIMATED


def scenario_xi(sc: Any) -> ScenarioXi:
    """The Lipschitz constants of a scenario for the printed and the corrected certificates.

    ``agents.lipschitz``, when given, is used by the printed certificate; the corrected one
    uses the model's constants when they are computed exactly (e.g. Chua's, docs/errata.md E6),
    else the given ones. A sampled estimate (user models) is used only when nothing is given,
    and then certifies nothing (condition ``xi_is_a_bound``); given constants below the
    estimate fail the same condition.
    """
    try:
        computed = model_lipschitz(sc.model())
    except ImportError:
        computed = None
    given = sc.agents.lipschitz
    pub = "scenario (published)"
    if given is None and computed is None:
        raise ConfigError(
            f"agent model {sc.agents.model!r} has no Lipschitz constant (Assumption 1); give "
            "agents.lipschitz = [xi_1, xi_2] in the scenario",
            field="agents.lipschitz",
        )
    if given is None:
        assert computed is not None
        xi, src = computed
        lower = xi if src == ESTIMATED else None
        return ScenarioXi(xi, src, xi, src, xi, src, lower)
    xi_g = validate_xi(given, "agents.lipschitz")
    if computed is None:
        return ScenarioXi(xi_g, pub, xi_g, pub, None, None, None)
    xi_m, src_m = computed
    if src_m == ESTIMATED:
        return ScenarioXi(xi_g, pub, xi_g, pub, xi_m, src_m, xi_m)
    return ScenarioXi(xi_g, pub, xi_m, src_m, xi_m, src_m, None)


def _scenario_xi(
    sc: Any,
) -> tuple[tuple[float, float], str, tuple[float, float] | None, str | None]:
    """``(xi_printed, source, xi_corrected, corrected_source)`` for a scenario."""
    x = scenario_xi(sc)
    return x.printed, x.printed_source, x.corrected, x.corrected_source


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
    sc: Any,
    overrides: Mapping[str, Any] | None = None,
    *,
    sigma: float | None = None,
    delta: float | None = None,
    delta_l: float | None = None,
    radius: float | None = DEFAULT_RADIUS,
) -> TheoremAnalysis:
    """Evaluate Theorem 1 on a :class:`~edgeagree.scenario.Scenario`.

    Parameters
    ----------
    sc : Scenario, str or path
        A scenario, a built-in scenario name (``"paper-uniform"``) or a TOML file, as for
        :func:`edgeagree.simulate.simulate`.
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
        (:func:`scenario_xi`). Constants that are only estimated by sampling certify nothing.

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
    sc = _as_scenario(sc)
    over = dict(overrides or {})
    over.update({k: v for k, v in (("protocol.sigma", sigma), ("quantizer.delta", delta))
                 if v is not None})  # fmt: skip
    if over:
        sc = sc.with_overrides(over)
    _check_gains(sc)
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


def _as_scenario(sc: Any) -> Any:
    """A scenario object as is; a name or a path through :func:`load_scenario`."""
    if isinstance(sc, (str, os.PathLike)):
        from .scenario import load_scenario

        return load_scenario(sc if isinstance(sc, str) else Path(sc))
    return sc


def _check_gains(sc: Any) -> None:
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
