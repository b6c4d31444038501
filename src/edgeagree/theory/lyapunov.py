"""The Lyapunov equation of the edge dynamics, Eq. (edgelyap), and the matrices of the proof.

Notation of Sec. 3.2 of the paper: ``L_hat_e`` ((N-1) x (N-1)) is the essential edge
Laplacian and ``L_hat_O = E_T^T E_odot^w`` ((N-1) x L). **As printed,** Eq. (edgelyap),
``H L_hat_e + L_hat_e^T H = -I``, **has no positive definite solution**: the eigenvalues of
``L_hat_e`` lie in the open right half-plane (Lemmas 1 and 3), so the printed equation forces
``H < 0``. The proof needs the sign ``+I``; that is the equation solved here, and the printed
closed form of ``Q`` follows from it exactly:

* ``P = [[sigma H, H], [H, sigma H]]`` (positive definite iff ``sigma > 1``);
* ``L_T = [[0, I], [-sigma^2 L_hat_e, -sigma^3 L_hat_e]]``,
  ``L_T1 = [[0, 0], [-sigma^2 L_hat_O, -sigma^3 L_hat_O]]``, Eq. (STsubsys);
* ``Q = -(P L_T + L_T^T P) = [[s^2 I, s^3 I - s H], [s^3 I - s H, s^4 I - 2 H]]``, positive
  definite iff ``sigma > sigma_min = sqrt(lambda_max(H)/2 + 1)``.

[lambda_min_Q][edgeagree.theory.lambda_min_Q] gives ``lambda_min(Q)`` from the eigenvalues of
``H`` alone (``O(N)`` per ``sigma``); [theory_matrices][edgeagree.theory.theory_matrices]
builds the dense matrices for the residual checks.
"""

from __future__ import annotations

import math
import warnings
from dataclasses import dataclass
from functools import cached_property

import numpy as np
import scipy.linalg as sla
from numpy.typing import ArrayLike, NDArray

from ..edgespace import EdgeSpace
from ..errors import ConfigError
from ..graph import Digraph
from .inputs import Array, as_edge_space, readonly, validate_sigma

__all__ = [
    "LYAPUNOV_RTOL",
    "LyapunovSolution",
    "TheoryMatrices",
    "lambda_min_Q",
    "solve_edge_lyapunov",
    "spectral_norm",
    "theory_matrices",
]

#: Relative residual ``||H L + L^T H - I|| / (1 + 2 ||H|| ||L||)`` (infinity norms) above
#: which the Lyapunov solve of Eq. (edgelyap) is rejected as failed.
LYAPUNOV_RTOL = 1e-8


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
        ([audit_proof][edgeagree.theory.audit_proof] solves the printed equation on its own).
    norm_H_LO : float
        ``||H L_hat_O||_2``.
    relative_residual : float
        ``||R||_inf / (1 + 2 ||H||_inf ||L_hat_e||_inf)`` with ``R = H L_hat_e + L_hat_e^T H
        - I``; at most [LYAPUNOV_RTOL][edgeagree.theory.LYAPUNOV_RTOL] (else
        [solve_edge_lyapunov][edgeagree.theory.solve_edge_lyapunov] raises).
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
        return readonly(np.linalg.eigh(self.H)[1])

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
    return LyapunovSolution(
        readonly(H), readonly(w), residual, -float(w[0]), spectral_norm(H @ es.L_hat_O), rel
    )


def _inf_norm(M: Array) -> float:
    """``||M||_inf`` (largest absolute row sum), without squaring (no overflow)."""
    return float(np.abs(M).sum(axis=1).max()) if M.size else 0.0


def spectral_norm(M: Array) -> float:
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
        The Lyapunov matrix; by default that of
        [solve_edge_lyapunov][edgeagree.theory.solve_edge_lyapunov] (the ``+I`` sign).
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
        s,
        readonly(Hm),
        readonly(P),
        readonly(L_T),
        readonly(L_T1),
        readonly(Q),
        readonly(Qc),
        readonly(schur),
        readonly(schur_c),
    )
