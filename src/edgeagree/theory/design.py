"""Gain design for Theorem 1: choosing ``sigma`` (``alpha = sigma^2``, ``beta = sigma^3``).

All figures of the theorem are closed-form functions of ``sigma`` once ``H`` is known (see
[edgeagree.theory][edgeagree.theory]), so a design costs one eigendecomposition plus ``O(N)`` per
``sigma``:

* ``margin(sigma) = lambda_min(Q(sigma)) - 2 xi (sigma + 1) lambda_max(H)``;
* ``pi(sigma) = margin(sigma) - 2 delta_l sigma^2 (1 + sigma^2) ||H L_hat_O|| ||R^T||``;
* ``r0(sigma) = 2 sqrt(2nL) delta_u sigma^2 (1 + sigma^2) ||H L_hat_O|| / margin(sigma)``
  (times ``sqrt(kappa(sigma))`` when corrected).

* ``rate(sigma) = pi(sigma) / lambda_max(P)`` printed, ``pi / (2 lambda_max(P))`` corrected,
  the exponent of Eq. (esm), with ``lambda_max(P) = (sigma + 1) lambda_max(H)``.

``lambda_min(Q)`` stays bounded as ``sigma`` grows (it tends to ``2 lambda_min(H)``) while
``||P||`` grows linearly, so with ``xi > 0`` the admissible gains form a bounded set (beyond
``sigma = max(sqrt(2 h_min), 2 h_min / (xi lambda_max(H)))`` the margin is negative, since
there ``lambda_min(Q) <= 4 h_min``) which need not be an interval. With ``xi = 0`` (e.g. the
double integrator) the margin is ``lambda_min(Q) > 0`` for *every* ``sigma > sigma_min``: the
admissible interval has no upper end and is reported as ``(sigma_min, inf)``. Every search
below scans a log-spaced grid first and only then refines (``brentq`` on a sign change of the
margin, bounded scalar minimisation around the best grid point); where the objective's best
point is the grid's last one, the grid is extended tenfold (up to
`SIGMA_CAP`).

Objectives (``OBJECTIVES``): ``"smallest_sigma"``, ``"max_pi"`` (largest ``pi``, given
``delta_l``), ``"max_rate"`` (fastest certified decay of Eq. (esm), given ``delta_l``; its
maximiser is smaller than that of ``pi`` since ``lambda_max(P)`` grows with ``sigma``),
``"min_radius"`` (given ``delta_u``). An infeasible design is a
[GainDesign][edgeagree.theory.GainDesign] that says
which condition fails, by how much at the best ``sigma`` found, and what would have to change.
"""

from __future__ import annotations

import math
from collections.abc import Callable
from dataclasses import dataclass, replace
from typing import Any, Literal

import numpy as np
from numpy.typing import NDArray
from scipy.optimize import brentq, minimize_scalar

from ..edgespace import EdgeSpace
from ..errors import UnknownChoiceError
from ..graph import Digraph
from ..scenario import ScenarioLike, as_scenario
from .certificate import quantizer_bounds
from .inputs import Variant, as_edge_space, validate_delta_l, validate_positive, validate_xi
from .lipschitz import ESTIMATED, scenario_xi
from .lyapunov import LyapunovSolution, lambda_min_Q, solve_edge_lyapunov

__all__ = ["OBJECTIVES", "GainDesign", "design_gain", "design_scenario"]

#: The design objectives, each with a short description.
OBJECTIVES: dict[str, str] = {
    "smallest_sigma": "smallest sigma with sigma > 1, sigma > sigma_min and a positive margin",
    "max_pi": "sigma giving the largest pi (Theorem 1 (2)) for a given delta_l",
    "max_rate": "sigma giving the fastest certified decay, the exponent of Eq. (esm), for a "
    "given delta_l",
    "min_radius": "sigma minimising the uniform agreement radius for a given delta_u",
}

#: Largest gain any search considers (the grid is extended up to here, never beyond).
SIGMA_CAP = 1e8

Array = NDArray[np.float64]
Objective = Literal["smallest_sigma", "max_pi", "max_rate", "min_radius"]


@dataclass(frozen=True)
class _Problem:
    """The closed forms of the theorem's figures as functions of ``sigma``."""

    h: Array
    lam_max: float
    lam_min: float
    norm_HLO: float
    norm_RT: float
    xi_eff: float
    n: int
    L: int
    variant: Variant

    @property
    def sigma_lo(self) -> float:
        return max(1.0, math.sqrt(self.lam_max / 2.0 + 1.0))

    def margin(self, s: Array) -> Array:
        return np.asarray(lambda_min_Q(self.h, s) - 2.0 * self.xi_eff * (s + 1.0) * self.lam_max)

    def norm_PLT1(self, s: Array) -> Array:
        return np.asarray(s**2 * (1.0 + s**2) * self.norm_HLO)

    def pi(self, s: Array, delta_l: float) -> Array:
        return self.margin(s) - 2.0 * delta_l * self.norm_PLT1(s) * self.norm_RT

    def rate(self, s: Array, delta_l: float) -> Array:
        """Exponent of Eq. (esm): ``pi / lambda_max(P)`` (printed) or half of it."""
        r = self.pi(s, delta_l) / ((s + 1.0) * self.lam_max)
        return np.asarray(r if self.variant == "printed" else 0.5 * r)

    def radius(self, s: Array, delta_u: float) -> Array:
        m = self.margin(s)
        with np.errstate(divide="ignore", invalid="ignore"):
            r = 2.0 * math.sqrt(2.0 * self.n * self.L) * delta_u * self.norm_PLT1(s) / m
            if self.variant == "corrected":
                r = r * np.sqrt((s + 1.0) * self.lam_max / ((s - 1.0) * self.lam_min))
        return np.where((m > 0) & (s > self.sigma_lo), r, np.inf)

    def max_xi(self, s: Array) -> Array:
        """Largest ``xi_effective`` for which ``sigma`` gives a positive margin."""
        return np.asarray(lambda_min_Q(self.h, s) / (2.0 * (s + 1.0) * self.lam_max))

    def margin_end(self) -> float:
        """A gain beyond which the margin is provably negative (``inf`` when ``xi = 0``).

        For ``sigma^2 >= 2 h_min`` the 2 x 2 block of ``h_min`` has ``lambda_min <= 2 det /
        trace <= 4 h_min``, while ``2 xi ||P|| = 2 xi (sigma + 1) lambda_max(H)``.
        """
        if self.xi_eff <= 0:
            return math.inf
        h_min = float(self.h[0])
        return max(math.sqrt(2.0 * h_min), 2.0 * h_min / (self.xi_eff * self.lam_max), 1.0)

    def sigma_hi(self) -> float:
        """The end of the first search grid: past the margin's end, or ``20 sigma_lo``."""
        end = self.margin_end()
        hi = 1.5 * end if math.isfinite(end) else 20.0 * self.sigma_lo
        return min(max(hi, 2.0 * self.sigma_lo), SIGMA_CAP)

    def grid(self, points: int = 4000, hi: float | None = None) -> Array:
        lo = self.sigma_lo
        top = self.sigma_hi() if hi is None else hi
        return lo * np.geomspace(1.0 + 1e-9, top / lo, points)


@dataclass(frozen=True)
class GainDesign:
    """The result of a gain design.

    Attributes
    ----------
    objective : str
        One of ``OBJECTIVES``.
    variant : {"printed", "corrected"}
        Which formulas of Theorem 1 were used.
    feasible : bool
        Whether some ``sigma`` satisfies every condition.
    sigma : float or None
        The designed gain. For ``"smallest_sigma"`` the infimum of the admissible gains (the
        conditions are strict: every slightly larger gain is admissible).
    value : float or None
        The objective at ``sigma``: the margin, ``pi``, the decay rate or the radius.
    sigma_min : float
        ``max(1, sqrt(lambda_max(H)/2 + 1))``.
    admissible_interval : (float, float) or None
        The range of admissible gains found by the scan (its first connected piece); the
        upper end is ``inf`` when there is none (``xi = 0``; ``None`` in
        [to_dict][edgeagree.theory.design.GainDesign.to_dict]).
    best_sigma : float
        Where the failing quantity came closest to holding (infeasible designs).
    failing : str or None
        The condition that fails at ``best_sigma``.
    shortfall : float
        How much it misses by (0 when feasible).
    max_xi, max_delta_l : float
        The largest ``xi_effective`` (``max(xi)`` printed, ``hypot(xi)`` corrected), and the
        largest ``delta_l``, for which some ``sigma`` works.
    advice : str
        What would have to change, in words.
    """

    objective: str
    variant: Variant
    feasible: bool
    sigma: float | None
    value: float | None
    sigma_min: float
    admissible_interval: tuple[float, float] | None
    best_sigma: float
    failing: str | None
    shortfall: float
    max_xi: float
    max_delta_l: float
    advice: str

    def to_dict(self) -> dict[str, Any]:
        """JSON-ready form (an interval without upper end ends in ``None``)."""
        d = dict(self.__dict__)
        if self.admissible_interval is not None:
            lo, hi = self.admissible_interval
            d["admissible_interval"] = [lo, hi if math.isfinite(hi) else None]
        return d


def _problem(
    es: EdgeSpace, sol: LyapunovSolution, xi: tuple[float, float], n: int, variant: Variant
) -> _Problem:
    xi_eff = max(xi) if variant == "printed" else math.hypot(*xi)
    T = es.T
    norm_RT = math.sqrt(1.0 + (float(np.linalg.norm(T, 2)) ** 2 if T.size else 0.0))
    return _Problem(
        np.asarray(sol.eigenvalues), sol.lambda_max, sol.lambda_min, sol.norm_H_LO, norm_RT,
        xi_eff, n, es.graph.num_edges, variant,
    )  # fmt: skip


def _refine_max(f: Callable[[Array], Array], grid: Array) -> tuple[float, float]:
    """Maximise ``f`` on the grid, then by bounded minimisation around the best point.

    Where the best grid point is the last one, the grid is extended tenfold (up to
    `SIGMA_CAP`) until the maximum lies inside it.
    """
    vals = f(grid)
    while int(np.nanargmax(np.where(np.isfinite(vals), vals, -np.inf))) == grid.size - 1:
        if grid[-1] >= SIGMA_CAP:
            break
        top = min(10.0 * float(grid[-1]), SIGMA_CAP)
        grid = np.concatenate([grid, np.geomspace(grid[-1], top, 1000)[1:]])
        vals = f(grid)
    k = int(np.nanargmax(np.where(np.isfinite(vals), vals, -np.inf)))
    lo, hi = grid[max(k - 1, 0)], grid[min(k + 1, grid.size - 1)]
    best_s, best_v = float(grid[k]), float(vals[k])
    if hi > lo:
        res = minimize_scalar(
            lambda s: -float(f(np.asarray(s))), bounds=(lo, hi), method="bounded",
            options={"xatol": 1e-12 * hi},
        )  # fmt: skip
        if -res.fun > best_v:
            best_s, best_v = float(res.x), float(-res.fun)
    return best_s, best_v


def _interval(
    ok: NDArray[np.bool_], grid: Array, margin: Callable[[Array], Array], end: float = math.nan
) -> tuple[float, float]:
    """First connected piece of admissible gains, ends refined by ``brentq`` on the margin.

    ``end`` is where the margin provably turns negative: ``inf`` (``xi = 0``) makes an
    admissible last grid point an open upper end, ``(lo, inf)``.
    """
    k0 = int(np.argmax(ok))
    k1 = k0 + int(np.argmin(ok[k0:])) - 1 if not ok[k0:].all() else grid.size - 1

    def root(a: float, b: float) -> float:
        fa, fb = float(margin(np.asarray(a))), float(margin(np.asarray(b)))
        if fa * fb >= 0:
            return b if fa <= 0 else a
        return float(brentq(lambda s: float(margin(np.asarray(s))), a, b, xtol=1e-14))

    lo = float(grid[k0]) if k0 == 0 else root(float(grid[k0 - 1]), float(grid[k0]))
    if k1 == grid.size - 1:
        hi = math.inf if math.isinf(end) else float(grid[k1])
    else:
        hi = root(float(grid[k1 + 1]), float(grid[k1]))
    return lo, hi


def _max_delta_l(p: _Problem, grid: Array) -> float:
    def dl(s: Array) -> Array:
        return p.margin(s) / (2.0 * p.norm_PLT1(s) * p.norm_RT)

    return max(_refine_max(dl, grid)[1], 0.0)


def design_gain(
    space: EdgeSpace | Digraph,
    xi: tuple[float, float],
    *,
    n: int = 1,
    objective: str = "smallest_sigma",
    delta_l: float | None = None,
    delta_u: float | None = None,
    variant: Variant = "corrected",
    lyapunov: LyapunovSolution | None = None,
) -> GainDesign:
    """Choose ``sigma`` for Theorem 1.

    Parameters
    ----------
    space : EdgeSpace or Digraph
        A quasi-strongly connected digraph or its decomposition.
    xi : (float, float)
        Lipschitz constants of the agent model (Assumption 1).
    n : int
        Agent dimension (enters the uniform radius).
    objective : {"smallest_sigma", "max_pi", "max_rate", "min_radius"}
        ``"max_pi"`` maximises ``pi``; ``"max_rate"`` the certified decay rate of Eq. (esm),
        ``pi / lambda_max(P)`` (printed) or ``pi / (2 lambda_max(P))`` (corrected).
    delta_l : float, optional
        Relative quantization bound, required by ``"max_pi"`` and ``"max_rate"``.
    delta_u : float, optional
        Absolute quantization bound, required by ``"min_radius"``.
    variant : {"printed", "corrected"}
        Which formulas of Theorem 1 to design with (see [edgeagree.theory][edgeagree.theory]).
    lyapunov : LyapunovSolution, optional
        A precomputed ``H`` for ``space``.

    Returns
    -------
    GainDesign

    Raises
    ------
    UnknownChoiceError
        For an unknown ``objective`` or ``variant``.
    ConfigError
        For a missing or invalid ``delta_l`` / ``delta_u`` or bad ``xi``.

    Examples
    --------
    >>> from edgeagree.graph import Digraph
    >>> g = Digraph.from_edges([(1, 2), (2, 3), (3, 4), (3, 5), (5, 1)],
    ...                        weights=[0.12, 0.24, 0.44, 0.43, 0.09])
    >>> d = design_gain(g, (0.0, 4.3871e-3), variant="printed")
    >>> d.feasible, round(d.sigma, 4)
    (True, 1.5957)
    """
    if objective not in OBJECTIVES:
        raise UnknownChoiceError(
            f"objective: expected one of {sorted(OBJECTIVES)}, got {objective!r}"
        )
    if variant not in ("printed", "corrected"):
        raise UnknownChoiceError(
            f"variant: expected one of ['corrected', 'printed'], got {variant!r}"
        )
    es = as_edge_space(space)
    xi_v = validate_xi(xi)
    sol = solve_edge_lyapunov(es) if lyapunov is None else lyapunov
    p = _problem(es, sol, xi_v, int(n), variant)
    grid = p.grid()
    if objective in ("max_pi", "max_rate"):
        return _design_pi(p, grid, validate_delta_l(delta_l), objective)
    if objective == "min_radius":
        return _design_radius(p, grid, validate_positive(delta_u, "delta_u"))
    return _design_smallest(p, grid)


def _common(p: _Problem, grid: Array) -> dict[str, Any]:
    return {
        "variant": p.variant,
        "sigma_min": p.sigma_lo,
        "max_xi": _refine_max(p.max_xi, grid)[1],
        "max_delta_l": _max_delta_l(p, grid),
    }


def _infeasible_margin(p: _Problem, grid: Array, objective: str) -> GainDesign:
    c = _common(p, grid)
    s, m = _refine_max(p.margin, grid)
    what = "max(xi_1, xi_2)" if p.variant == "printed" else "sqrt(xi_1^2 + xi_2^2)"
    advice = (
        f"no sigma gives lambda_min(Q) - 2 xi ||P|| > 0: the best, sigma = {s:.6g}, misses by "
        f"{-m:.6g}; {what} = {p.xi_eff:.6g} must fall below {c['max_xi']:.6g} for this graph "
        "(or choose a graph / weights with a smaller lambda_max(H) relative to lambda_min(H))"
    )
    return GainDesign(
        objective, feasible=False, sigma=None, value=None, admissible_interval=None,
        best_sigma=s, failing="margin_positive", shortfall=-m, advice=advice, **c,
    )  # fmt: skip


def _design_smallest(p: _Problem, grid: Array) -> GainDesign:
    m = p.margin(grid)
    ok = m > 0
    if not ok.any():
        return _infeasible_margin(p, grid, "smallest_sigma")
    lo, hi = _interval(ok, grid, p.margin, p.margin_end())
    c = _common(p, grid)
    advice = (
        f"any sigma in ({lo:.6g}, {hi:.6g}) satisfies sigma > 1, sigma > sigma_min and a "
        "positive margin (the bounds are strict)"
    )
    if math.isinf(hi):
        advice += (
            ": with xi = 0 the margin lambda_min(Q) is positive for every sigma > sigma_min, "
            "so there is no upper end"
        )
    return GainDesign(
        "smallest_sigma", feasible=True, sigma=lo, value=max(float(p.margin(np.asarray(lo))), 0.0),
        admissible_interval=(lo, hi), best_sigma=lo, failing=None, shortfall=0.0,
        advice=advice, **c,
    )  # fmt: skip


def _design_pi(p: _Problem, grid: Array, delta_l: float, objective: str) -> GainDesign:
    ok = p.margin(grid) > 0
    if not ok.any():
        return _infeasible_margin(p, grid, objective)
    c = _common(p, grid)
    f = p.pi if objective == "max_pi" else p.rate
    s, v = _refine_max(lambda x: np.where(p.margin(x) > 0, f(x, delta_l), -np.inf), grid)
    interval = _interval(ok, grid, p.margin, p.margin_end())
    if v <= 0:
        advice = (
            f"delta_l = {delta_l:.6g} is too coarse: the best sigma = {s:.6g} gives "
            f"pi = {float(p.pi(np.asarray(s), delta_l)):.6g}; some sigma works only for "
            f"delta_l < {c['max_delta_l']:.6g}"
        )
        return GainDesign(
            objective, feasible=False, sigma=None, value=None, admissible_interval=interval,
            best_sigma=s, failing="delta_l_below_max", shortfall=-v, advice=advice, **c,
        )  # fmt: skip
    if objective == "max_pi":
        advice = f"sigma = {s:.6g} gives the largest pi = {v:.6g} at delta_l = {delta_l:g}"
    else:
        formula = "pi / lambda_max(P)" if p.variant == "printed" else "pi / (2 lambda_max(P))"
        advice = (
            f"sigma = {s:.6g} gives the fastest certified decay, rate {formula} = {v:.6g} "
            f"(Eq. (esm)) at delta_l = {delta_l:g}"
        )
    return GainDesign(
        objective, feasible=True, sigma=s, value=v, admissible_interval=interval, best_sigma=s,
        failing=None, shortfall=0.0, advice=advice, **c,
    )  # fmt: skip


def _design_radius(p: _Problem, grid: Array, delta_u: float) -> GainDesign:
    ok = p.margin(grid) > 0
    if not ok.any():
        return _infeasible_margin(p, grid, "min_radius")
    c = _common(p, grid)
    s, v = _refine_max(lambda x: -p.radius(x, delta_u), grid)
    advice = f"sigma = {s:.6g} minimises the uniform agreement radius, {-v:.6g}"
    return GainDesign(
        "min_radius", feasible=True, sigma=s, value=-v,
        admissible_interval=_interval(ok, grid, p.margin, p.margin_end()), best_sigma=s,
        failing=None, shortfall=0.0, advice=advice, **c,
    )  # fmt: skip


def design_scenario(
    sc: ScenarioLike, *, delta_l: float | None = None
) -> dict[str, dict[str, GainDesign]]:
    """All designs for a scenario, with the printed and the corrected formulas.

    Parameters
    ----------
    sc : Scenario, str or path
        A scenario, a built-in name or a TOML file.
    delta_l : float, optional
        Relative bound for ``"max_pi"`` and ``"max_rate"``; by default that of a logarithmic
        quantizer (printed: ``1 - exp(-delta)``, corrected: ``exp(delta/2) - 1``).

    Returns
    -------
    dict
        ``{"printed": {objective: GainDesign}, "corrected": {...}}`` with ``"smallest_sigma"``
        always, ``"min_radius"`` for uniform quantizers and ``"max_pi"``, ``"max_rate"`` when
        a relative bound is known. The printed designs use ``agents.lipschitz`` when given,
        the corrected ones the model's own constants when computed exactly (as
        [analyze_scenario][edgeagree.theory.analyze_scenario]). Constants only estimated by sampling
        certify nothing: every design is then infeasible with ``failing = "xi_is_a_bound"``.
    """
    sc = as_scenario(sc)
    x = scenario_xi(sc)
    es = as_edge_space(sc.edge_space())
    sol = solve_edge_lyapunov(es)
    kind, delta = sc.quantizer.kind, sc.quantizer.delta
    bounds = quantizer_bounds(kind, delta, delta_l)
    out: dict[str, dict[str, GainDesign]] = {}
    for v, xi, src in (("printed", x.printed, x.printed_source),
                       ("corrected", x.corrected, x.corrected_source)):  # fmt: skip
        variant: Variant = "printed" if v == "printed" else "corrected"
        args: dict[str, Any] = {"n": sc.agents.dim, "variant": variant, "lyapunov": sol}
        res = {"smallest_sigma": design_gain(es, xi, **args)}
        _, d_u, d_l, _ = bounds[variant]
        if d_l is not None and d_l > 0:
            for obj in ("max_pi", "max_rate"):
                res[obj] = design_gain(es, xi, objective=obj, delta_l=d_l, **args)
        if kind in ("uniform", "midtread") and d_u:
            res["min_radius"] = design_gain(es, xi, objective="min_radius", delta_u=d_u, **args)
        if src == ESTIMATED:
            res = {k: _not_a_bound(d, xi) for k, d in res.items()}
        out[v] = res
    return out


def _not_a_bound(d: GainDesign, xi: tuple[float, float]) -> GainDesign:
    """The design ``d`` made with sampled constants: shown, but certifying nothing."""
    advice = (
        f"not certified: xi = ({xi[0]:.6g}, {xi[1]:.6g}) is only estimated by sampling (a lower "
        "bound of the Lipschitz constants); give proven constants as agents.lipschitz = "
        f"[xi_1, xi_2]. With the estimate: {d.advice}"
    )
    return replace(d, feasible=False, failing="xi_is_a_bound", advice=advice)
