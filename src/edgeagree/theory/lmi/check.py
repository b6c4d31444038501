"""The a-posteriori check: the full, un-aggregated S-procedure matrix rebuilt in numpy
from the graph, and its eigenvalues with a rounding margin.
"""

from __future__ import annotations

import math
from collections.abc import Callable
from dataclasses import dataclass

import numpy as np

from ...edgespace import EdgeSpace
from .system import MACHINE_EPS, Array, tree_matrices

__all__ = [
    "CertificateCheck",
    "check_certificate",
    "lmi_matrix",
]


def lmi_matrix(
    space: EdgeSpace,
    alpha: float,
    beta: float,
    P: Array,
    *,
    two_r: float,
    delta_sq: float,
    tau: Array,
    a: Array,
    b: Array,
    lam: Array,
    absolute: bool = False,
) -> Array:
    """The full S-procedure matrix ``M`` of the module docstring, in plain numpy.

    Parameters
    ----------
    space : EdgeSpace
    alpha, beta : float
    P : (2m, 2m) ndarray
    two_r : float
        ``2 r`` (logarithmic) or the decay ``a`` (uniform).
    delta_sq : float
        ``delta_l^2`` (0 for the uniform quantizer).
    tau, a, b : (m,) ndarray
        Lipschitz multipliers (empty arrays when ``xi = (0, 0)``).
    lam : (2L,) or (0,) ndarray
        Channel multipliers; empty for exact measurements (``delta_l = 0``: no channel rows).
    absolute : bool
        Build the same sums from the absolute values of every factor (``|P| |L_T| + ...``,
        ``+diag(tau)``): the entrywise scale of the rounding error of forming ``M``.

    Returns
    -------
    (2m + len(tau) + 2L, 2m + len(tau) + 2L) ndarray
        Symmetric. Rebuilt from ``L_hat_e``, ``L_hat_O``, ``R``, independently of the solver.
    """
    LT, LT1, C = tree_matrices(space, alpha, beta)
    f: Callable[[Array], Array] = np.abs if absolute else np.asarray
    sign = 1.0 if absolute else -1.0
    LT, LT1, C, P = f(LT), f(LT1), f(C), f(P)
    if lam.size == 0:  # exact measurements: no channel rows
        LT1, C = LT1[:, :0], C[:0]
    m = space.n_tree
    k = tau.size
    top = P @ LT + LT.T @ P + abs(two_r) * P + delta_sq * (C.T * lam) @ C
    if k:
        top = top + np.diag(np.concatenate([a, b]))
    BF = np.vstack([np.zeros((m, k)), np.eye(m)[:, :k]])
    nl = lam.size
    M = np.block(
        [
            [top, P @ BF, P @ LT1],
            [BF.T @ P, sign * np.diag(tau), np.zeros((k, nl))],
            [LT1.T @ P, np.zeros((nl, k)), sign * np.diag(lam)],
        ]
    )
    return 0.5 * (M + M.T)


@dataclass(frozen=True)
class CertificateCheck:
    """Outcome of the a-posteriori numpy check of one certificate.

    Attributes
    ----------
    passed : bool
    margin : float
        ``-lambda_max(D M D)`` with ``D = diag(|M_ii|^{-1/2})`` (congruent to ``M``, unit
        diagonal): positive when ``M < 0``, relative to the scale of each row.
    tol : float
        The margin required: a bound on the rounding of forming ``M`` and of the eigensolver
        (see ``_scaled_margin``).
    lambda_min_P : float
    reason : str
        Why it failed (empty when it passed).
    """

    passed: bool
    margin: float
    tol: float
    lambda_min_P: float
    reason: str = ""


def _repair(xi: tuple[float, float], tau: Array, a: Array, b: Array) -> tuple[Array, ...]:
    """Clip multipliers to ``>= 0`` and scale ``(a, b)`` so ``xi1^2 tau/a + xi2^2 tau/b <= 1``."""
    tau, a, b = (np.maximum(np.asarray(v, dtype=np.float64), 0.0) for v in (tau, a, b))
    if tau.size == 0:
        return tau, a, b
    with np.errstate(divide="ignore", invalid="ignore"):
        s = np.zeros_like(tau)
        for x, c in zip(xi, (a, b), strict=True):
            if x > 0.0:
                s = s + np.where(tau > 0.0, x**2 * tau / c, 0.0)
    s = np.where(np.isfinite(s), s, np.inf)
    scale = np.where(s > 1.0, s, 1.0)
    a = np.where(np.isfinite(scale), a * scale, np.inf) if xi[0] > 0 else np.zeros_like(a)
    b = np.where(np.isfinite(scale), b * scale, np.inf) if xi[1] > 0 else np.zeros_like(b)
    # a, b above are the *smallest* valid values for the given tau when scale > 1; an infinite
    # one (a ratio with a zero denominator) makes the check fail below
    return tau, a, b


def check_certificate(
    space: EdgeSpace,
    alpha: float,
    beta: float,
    xi: tuple[float, float],
    P: Array,
    *,
    two_r: float,
    delta_sq: float,
    tau: Array,
    a: Array,
    b: Array,
    lam: Array,
) -> tuple[CertificateCheck, tuple[Array, Array, Array, Array]]:
    """Check a certificate in numpy, independently of the solver that produced it.

    Parameters
    ----------
    space : EdgeSpace
        The decomposition; ``L_T``, ``L_T1`` and ``C`` are rebuilt from its ``L_hat_e``,
        ``L_hat_O`` and ``R``.
    alpha, beta : float
        The gains.
    xi : (float, float)
        The Lipschitz constants the multipliers must respect.
    P : (2m, 2m) array_like
        The Lyapunov matrix (symmetrised).
    two_r, delta_sq : float
        ``2 r`` (or the uniform decay ``a``) and ``delta_l^2`` (0 for the uniform quantizer).
    tau, a, b : (m,) array_like
        Lipschitz multipliers (empty when ``xi = (0, 0)``).
    lam : (2L,) array_like
        Channel multipliers (empty for exact measurements).

    Returns
    -------
    (CertificateCheck, (tau, a, b, lam))
        The verdict and the multipliers it was reached with (clipped to ``>= 0``; ``a``, ``b``
        raised just enough to satisfy ``xi_1^2 tau/a + xi_2^2 tau/b <= 1``).
    """
    P = np.asarray(P, dtype=np.float64)
    P = 0.5 * (P + P.T)
    tau, a, b = _repair(xi, tau, a, b)
    lam = np.maximum(np.asarray(lam, dtype=np.float64), 0.0)
    mult = (tau, a, b, lam)
    if not (np.isfinite(P).all() and all(np.isfinite(v).all() for v in mult)):
        return CertificateCheck(False, -math.inf, math.inf, math.nan, "not finite"), mult
    p_min = float(np.linalg.eigvalsh(P)[0])
    tol_p = 64.0 * P.shape[0] * MACHINE_EPS * max(1.0, float(np.abs(P).max()))
    M, M_abs = (
        lmi_matrix(space, alpha, beta, P, two_r=two_r, delta_sq=delta_sq, tau=tau, a=a, b=b,
                   lam=lam, absolute=absolute)
        for absolute in (False, True)
    )  # fmt: skip
    margin, tol = _scaled_margin(M, M_abs)
    if p_min < tol_p:
        why = f"P is not positive definite (lambda_min {p_min:.3g} < {tol_p:.3g})"
        return CertificateCheck(False, margin, tol, p_min, why), mult
    if margin < tol:
        why = f"lambda_max(D M D) = {-margin:.3g} is not below -{tol:.3g}"
        return CertificateCheck(False, margin, tol, p_min, why), mult
    return CertificateCheck(True, margin, tol, p_min), mult


def _scaled_margin(M: Array, M_abs: Array) -> tuple[float, float]:
    """``-lambda_max(D M D)`` and the tolerance it must exceed, ``D = diag(|M_ii|^{-1/2})``.

    ``D M D`` is congruent to ``M`` (same inertia) and has a unit diagonal, so the margin is
    relative. The tolerance bounds (i) the rounding of forming ``M``, at most
    ``(d + 4) eps (D M_abs D)`` entrywise (``d``, the size of ``M``, is at least the longest
    inner product), hence in spectral norm at most ``(d + 4) eps ||D M_abs D||_2``, and (ii)
    the backward error of the symmetric eigensolver, ``64 d eps ||D M D||_2``.
    """
    dg = np.abs(np.diag(M))
    s = 1.0 / np.sqrt(np.where(dg > 0.0, dg, 1.0))
    Ms, As = M * s[:, None] * s[None, :], M_abs * s[:, None] * s[None, :]
    w = np.linalg.eigvalsh(Ms)
    d = M.shape[0]
    norm = float(max(abs(w[0]), abs(w[-1]), 1.0))
    norm_abs = float(np.linalg.eigvalsh(As)[-1])  # Perron root = spectral norm (As >= 0)
    tol = (d + 4) * MACHINE_EPS * norm_abs + 64.0 * d * MACHINE_EPS * norm
    return -float(w[-1]), tol
