"""The searches: the largest certified ``delta_l``, the largest certified rate, the
uniform ultimate bound, the gain design, and the side-by-side summary with Theorem 1.
"""

from __future__ import annotations

import math
import time
from collections.abc import Callable, Sequence
from typing import Any

import numpy as np

from ..._files import to_jsonable
from ...edgespace import EdgeSpace, decompose
from ...errors import ConfigError, UnknownChoiceError
from ...graph import Digraph
from ...scenario import ScenarioLike, as_scenario
from ..analysis import analyze_scenario, z0_norm_of
from ..inputs import validate_delta_l, validate_positive
from ..lipschitz import scenario_xi
from .results import LmiCertificate, LmiResult
from .sdp import feasible_log, make_certificate, polished_delta, polished_rate, recheck, sdp
from .system import lmi_system

__all__ = [
    "analyze_lmi",
    "design_lmi_gains",
    "design_scenario_lmi",
    "max_delta_l",
    "max_rate",
    "scenario_summary",
    "uniform_bound",
]


def _log_entry(x: float, res: LmiCertificate | str) -> dict[str, Any]:
    if isinstance(res, str):
        return {"value": x, "status": res, "passed": False}
    return {"value": x, "status": res.status, "solver": res.solver, "passed": res.certified,
            "check_margin": res.check.margin, "reason": res.check.reason}  # fmt: skip


def _bisect(
    try_at: Callable[[float], tuple[LmiCertificate | None, list[dict[str, Any]]]],
    lo: float,
    hi: float,
    rtol: float,
) -> tuple[float | None, LmiCertificate | None, list[dict[str, Any]]]:
    """Largest ``x`` in ``(lo, hi)`` whose certificate passes; ``try_at`` may return one for a
    value above ``x`` (polishing), whose ``value`` is then used."""
    log: list[dict[str, Any]] = []
    best: LmiCertificate | None = None
    best_x: float | None = None
    a, b = lo, hi
    x = lo
    while True:
        cert, entries = try_at(x)
        log += entries
        if cert is not None:
            best, best_x = cert, entries[-1]["value"]
            a = max(a, float(best_x))
        else:
            b = min(b, x)
        if best is None and x == lo:
            break
        if b - a <= rtol * max(b, 1e-12):
            break
        x = 0.5 * (a + b)
    return best_x, best, log


def max_rate(
    space: EdgeSpace | Digraph,
    xi: tuple[float, float],
    delta_l: float,
    *,
    sigma: float | None = 1.0,
    alpha: float | None = None,
    beta: float | None = None,
    rtol: float = 1e-3,
    p_family: str = "auto",
) -> LmiResult:
    """The largest certified decay rate ``r`` (``V' <= -2 r V``) under the sector ``delta_l``.

    Parameters
    ----------
    space : EdgeSpace or Digraph
    xi : (float, float)
        Proven Lipschitz constants (Assumption 1).
    delta_l : float
        Relative bound ``0 < delta_l < 1`` of every scalar channel (``0`` is accepted: exact
        measurements).
    sigma, alpha, beta : float, optional
        Gains (``alpha = sigma^2``, ``beta = sigma^3`` unless both are given).
    rtol : float
        Relative width of the final bisection bracket.
    p_family : {"auto", "full", "structured"}
        The family of ``P`` (``"auto"``: free up to
        [FULL_P_MAX_NODES][edgeagree.theory.lmi.FULL_P_MAX_NODES] agents, structured above; see
        [lmi_system][edgeagree.theory.lmi.lmi_system]).

    Returns
    -------
    LmiResult
        ``quantity = "rate"``; the certificate gives ``|z_T(t)| <= sqrt(cond P) e^{-rt}
        |z_T(0)|``.

    Notes
    -----
    A generalised eigenvalue problem, quasi-convex in ``r``: bisection on the feasibility of the
    SDP in ``[0, -max Re lambda(L_T)]`` (no quadratic ``V`` certifies more than the spectral
    abscissa of ``L_T``). After each passing solve the rate is polished exactly for that ``P``
    and those multipliers (``S + 2 r P <= 0`` with ``S`` the Schur complement of ``M``) and
    rechecked.
    """
    sysm = lmi_system(space, xi, sigma=sigma, alpha=alpha, beta=beta, p_family=p_family)
    d = 0.0 if delta_l == 0 else validate_delta_l(delta_l)
    rt = validate_positive(rtol, "rtol")
    hi = -float(np.linalg.eigvals(sysm.L_T).real.max())
    t0 = time.perf_counter()
    if hi <= 0.0:
        return LmiResult("rate", None, None, "L_T is not Hurwitz: no gain certifies anything")

    def try_at(r: float) -> tuple[LmiCertificate | None, list[dict[str, Any]]]:
        r = max(r, 1e-9 * hi)
        t1 = time.perf_counter()
        res = feasible_log(sysm, d, r)
        entries = [_log_entry(r, res) | {"time": time.perf_counter() - t1}]
        if isinstance(res, str) or not res.certified:
            return None, entries
        rp = polished_rate(res)
        if rp is not None and rp > r:
            r2 = r + 0.99 * (rp - r)
            pol = recheck(sysm, res, r2, d)
            entries.append(_log_entry(r2, pol))
            if pol.certified:
                return pol, entries
            entries.pop()
        return res, entries

    x, cert, log = _bisect(try_at, 0.0, hi, rt)
    why = "" if cert is not None else _why(log, "no positive rate is certified")
    return LmiResult("rate", x, cert, why, tuple(log), time.perf_counter() - t0)


def _why(log: list[dict[str, Any]], what: str) -> str:
    last = log[-1] if log else {}
    return f"{what}: the solver returned {last.get('status')!r}" + (
        f" and the numpy check said {last['reason']!r}" if last.get("reason") else ""
    )


def max_delta_l(
    space: EdgeSpace | Digraph,
    xi: tuple[float, float],
    *,
    rate: float = 1e-3,
    sigma: float | None = 1.0,
    alpha: float | None = None,
    beta: float | None = None,
    rtol: float = 1e-3,
    p_family: str = "auto",
) -> LmiResult:
    """The largest sector bound ``delta_l`` certified with decay rate at least ``rate``.

    Parameters
    ----------
    space : EdgeSpace or Digraph
    xi : (float, float)
    rate : float
        The rate ``r > 0`` required (``V' <= -2 r V``): exponential convergence.
    sigma, alpha, beta : float, optional
    rtol : float
    p_family : {"auto", "full", "structured"}
        The family of ``P`` (``"auto"``: free up to
        [FULL_P_MAX_NODES][edgeagree.theory.lmi.FULL_P_MAX_NODES] agents, structured above; see
        [lmi_system][edgeagree.theory.lmi.lmi_system]).

    Returns
    -------
    LmiResult
        ``quantity = "delta_l_max"``. Map it to the project's quantizer step with
        [`log_step`][edgeagree.theory.lmi.log_step].

    Notes
    -----
    Bisection on ``delta_l`` in ``[0, 1)`` (``delta_l >= 1`` lets a channel read 0); after each
    passing solve ``delta_l`` is polished exactly for that ``P`` and those multipliers (largest
    ``d`` with ``S + (d^2 - delta_l^2) C^T Lambda C <= 0``) and rechecked.
    """
    sysm = lmi_system(space, xi, sigma=sigma, alpha=alpha, beta=beta, p_family=p_family)
    r = validate_positive(rate, "rate")
    rt = validate_positive(rtol, "rtol")
    t0 = time.perf_counter()

    def try_at(dl: float) -> tuple[LmiCertificate | None, list[dict[str, Any]]]:
        t1 = time.perf_counter()
        res = feasible_log(sysm, dl, r)
        entries = [_log_entry(dl, res) | {"time": time.perf_counter() - t1}]
        if isinstance(res, str) or not res.certified:
            return None, entries
        dp = polished_delta(res, sysm.space)
        if dp is not None and dp > dl:
            d2 = min(dl + 0.99 * (dp - dl), 1.0 - 1e-12)
            pol = recheck(sysm, res, r, d2)
            entries.append(_log_entry(d2, pol))
            if pol.certified:
                return pol, entries
            entries.pop()
        return res, entries

    x, cert, log = _bisect(try_at, 0.0, 1.0, rt)
    if cert is None:
        why = _why(log, f"not even exact measurements are certified at rate {r:g}")
        return LmiResult("delta_l_max", None, None, why, tuple(log), time.perf_counter() - t0)
    return LmiResult("delta_l_max", x, cert, "", tuple(log), time.perf_counter() - t0)


def uniform_bound(
    space: EdgeSpace | Digraph,
    xi: tuple[float, float],
    delta_u: float,
    *,
    n: int = 1,
    sigma: float | None = 1.0,
    alpha: float | None = None,
    beta: float | None = None,
    decays: Sequence[float] | None = None,
    p_family: str = "auto",
) -> LmiResult:
    """The smallest certified ultimate bound on ``|z_T|`` for the uniform quantizer.

    Parameters
    ----------
    space : EdgeSpace or Digraph
    xi : (float, float)
    delta_u : float
        Step of the mid-rise quantizer: every scalar channel errs by at most ``delta_u / 2``.
    n : int
        Agent dimension (the bound grows as ``sqrt(n)``: ``n`` channels per edge and part).
    sigma, alpha, beta : float, optional
    decays : sequence of float, optional
        Decays ``a`` to try (default: 12 log-spaced in ``(0, -2 max Re lambda(L_T))``, then 8
        golden-section steps around the best; with the structured ``P``, 6 and 4).
    p_family : {"auto", "full", "structured"}
        The family of ``P`` (``"auto"``: free up to
        [FULL_P_MAX_NODES][edgeagree.theory.lmi.FULL_P_MAX_NODES] agents, structured above; see
        [lmi_system][edgeagree.theory.lmi.lmi_system]).

    Returns
    -------
    LmiResult
        ``quantity = "uniform_bound"``;
        $\\limsup |z_T| \\le \\sqrt{n \\sum \\lambda_{cp} \\delta_u^2 / (4 a \\lambda_{\\min}(P))}$.
    """
    sysm = lmi_system(space, xi, sigma=sigma, alpha=alpha, beta=beta, p_family=p_family)
    du = validate_positive(delta_u, "delta_u")
    if isinstance(n, bool) or int(n) != n or n < 1:
        raise ConfigError(f"expected an agent dimension n >= 1, got {n!r}", field="n")
    hi = -2.0 * float(np.linalg.eigvals(sysm.L_T).real.max())
    t0 = time.perf_counter()
    if hi <= 0.0:
        return LmiResult("uniform_bound", None, None, "L_T is not Hurwitz")
    log: list[dict[str, Any]] = []
    found: dict[float, LmiCertificate] = {}

    def bound_at(a: float) -> float:
        t1 = time.perf_counter()
        sol = sdp(sysm, a, None, "lambda")
        if isinstance(sol, str):
            log.append({"value": a, "status": sol, "passed": False,
                        "time": time.perf_counter() - t1})  # fmt: skip
            return math.inf
        cert = make_certificate(sysm, sol, "uniform", a, du, int(n))
        log.append(_log_entry(a, cert) | {"bound": cert.ultimate_bound, "time": sol.time})
        if not cert.certified or cert.ultimate_bound is None:
            return math.inf
        found[a] = cert
        return cert.ultimate_bound

    # the structured P (large graphs): 6 decays and 4 golden steps instead of 12 and 8
    small = sysm.p_family == "structured"
    count = 6 if small else 12
    grid = list(decays) if decays is not None else list(hi * np.geomspace(1e-3, 0.95, count))
    values = [bound_at(float(a)) for a in grid]
    if decays is None and np.isfinite(values).any():
        _golden(bound_at, grid, values, 4 if small else 8)
    if not found:
        return LmiResult("uniform_bound", None, None, _why(log, "no decay certified"),
                         tuple(log), time.perf_counter() - t0)  # fmt: skip
    best = min(found.values(), key=lambda c: c.ultimate_bound or math.inf)
    return LmiResult("uniform_bound", best.ultimate_bound, best, "", tuple(log),
                     time.perf_counter() - t0)  # fmt: skip


def _golden(
    f: Callable[[float], float], grid: list[float], values: list[float], steps: int = 8
) -> None:
    """Golden-section refinement (in ``log a``) around the best grid point."""
    i = int(np.argmin(values))
    lo = math.log(grid[max(i - 1, 0)])
    hi = math.log(grid[min(i + 1, len(grid) - 1)])
    g = (math.sqrt(5.0) - 1.0) / 2.0
    c, d = hi - g * (hi - lo), lo + g * (hi - lo)
    fc, fd = f(math.exp(c)), f(math.exp(d))
    for _ in range(steps):
        if fc <= fd:
            hi, d, fd = d, c, fc
            c = hi - g * (hi - lo)
            fc = f(math.exp(c))
        else:
            lo, c, fc = c, d, fd
            d = lo + g * (hi - lo)
            fd = f(math.exp(d))


_DESIGN_OBJECTIVES = ("delta_l", "rate")


def design_lmi_gains(
    space: EdgeSpace | Digraph,
    xi: tuple[float, float],
    *,
    objective: str = "delta_l",
    delta_l: float | None = None,
    sigmas: Sequence[float] | None = None,
    betas: Sequence[float] | None = None,
    rate: float = 1e-3,
    rtol: float = 1e-2,
) -> LmiResult:
    """Choose the gains that maximise the certified ``delta_l`` or rate.

    Parameters
    ----------
    space : EdgeSpace or Digraph
    xi : (float, float)
    objective : {"delta_l", "rate"}
        ``"rate"`` needs ``delta_l``.
    delta_l : float, optional
    sigmas : sequence of float, optional
        ``sigma`` values to scan (``alpha = sigma^2``, ``beta = sigma^3``); default 9 values
        in ``[0.5, 3]``, then a golden-section refinement around the best. With ``betas``,
        ``alpha = sigma^2`` and every ``beta`` in ``betas`` is tried (a 2-D grid, no
        refinement).
    betas : sequence of float, optional
    rate : float
        Required rate for ``objective = "delta_l"``.
    rtol : float
        Bisection tolerance of each evaluation.

    Returns
    -------
    LmiResult
        The best certified result; its certificate carries ``alpha`` and ``beta``.
    """
    if objective not in _DESIGN_OBJECTIVES:
        raise UnknownChoiceError(
            f"unknown objective {objective!r}; valid objectives are "
            f"{', '.join(_DESIGN_OBJECTIVES)}",
            field="objective",
        )
    if objective == "rate" and delta_l is None:
        raise ConfigError("objective 'rate' needs delta_l, e.g. delta_l=0.01", field="delta_l")
    es = decompose(space) if isinstance(space, Digraph) else space
    t0 = time.perf_counter()
    results: list[LmiResult] = []
    gains: list[tuple[float, float]] = []

    def evaluate(alpha: float, beta: float) -> float:
        if objective == "delta_l":
            res = max_delta_l(es, xi, rate=rate, alpha=alpha, beta=beta, rtol=rtol)
        else:
            assert delta_l is not None
            res = max_rate(es, xi, delta_l, alpha=alpha, beta=beta, rtol=rtol)
        results.append(res)
        gains.append((alpha, beta))
        return -math.inf if res.value is None else res.value

    if betas is not None:
        for s in sigmas if sigmas is not None else np.linspace(0.5, 3.0, 6):
            for b in betas:
                evaluate(float(s) ** 2, validate_positive(b, "betas"))
    else:
        grid = [float(s) for s in (sigmas if sigmas is not None else np.linspace(0.5, 3.0, 9))]
        vals = [evaluate(s**2, s**3) for s in grid]
        if sigmas is None and np.isfinite(vals).any():
            _golden(lambda s: -evaluate(s**2, s**3), grid, [-v for v in vals])
    ok = [r for r in results if r.value is not None]
    log = tuple({"alpha": a, "beta": b, "value": r.value, "reason": r.reason}
                for (a, b), r in zip(gains, results, strict=True))  # fmt: skip
    if not ok:
        return LmiResult(objective, None, None, "no gain certified anything", log,
                         time.perf_counter() - t0)  # fmt: skip
    best = max(ok, key=lambda r: r.value or -math.inf)
    q = "delta_l_max" if objective == "delta_l" else "rate"
    return LmiResult(q, best.value, best.certificate, "", log, time.perf_counter() - t0)


def scenario_summary(
    sc: ScenarioLike, *, delta_l: float = 0.01, delta_u: float = 1.0, radius: float = 0.01
) -> dict[str, Any]:
    """The printed, corrected and LMI figures of a scenario side by side (JSON-ready).

    Parameters
    ----------
    sc : Scenario or str
        A scenario or a built-in name (``"paper-logarithmic"``); its gain ``sigma``, agent
        dimension and initial state are used, with the Lipschitz constants of
        [`scenario_xi`][edgeagree.theory.scenario_xi] (the LMI uses the corrected ones).
    delta_l : float
        Relative bound for the rates.
    delta_u : float
        Uniform step for the ultimate bounds.
    radius : float
        Radius of the convergence times.

    Returns
    -------
    dict
        ``{"printed": {...}, "corrected": {...}, "lmi": {...}, "xi": ..., "sigma": ...}`` with
        ``delta_l_max``, ``rate``, ``convergence_time`` and ``uniform_bound`` in each.
    """
    sc = as_scenario(sc)
    es = sc.edge_space()
    xi = scenario_xi(sc).corrected
    sigma, n = float(sc.protocol.sigma), int(sc.agents.dim)
    log = analyze_scenario(sc, delta_l=delta_l, radius=radius)
    uni = analyze_scenario(sc, {"quantizer.kind": "uniform", "quantizer.delta": delta_u})
    x0, v0 = sc.initial_state()
    z0 = z0_norm_of(es, x0, v0)
    out: dict[str, Any] = {"xi": list(xi), "sigma": sigma, "n": n, "z0_norm": z0}
    for variant in ("printed", "corrected"):
        c, u = getattr(log, variant), getattr(uni, variant)
        out[variant] = {"delta_l_max": c.delta_l_max, "rate": c.decay_rate,
                        "convergence_time": c.convergence_time,
                        "uniform_bound": u.uniform_radius}  # fmt: skip
    dmax = max_delta_l(es, xi, sigma=sigma)
    rate = max_rate(es, xi, delta_l, sigma=sigma)
    ub = uniform_bound(es, xi, delta_u, n=n, sigma=sigma)
    cert = rate.certificate
    out["lmi"] = {
        "delta_l_max": dmax.value, "rate": rate.value,
        "convergence_time": None if cert is None else cert.convergence_time(radius, z0),
        "uniform_bound": ub.value, "gain": None if cert is None else cert.gain,
    }  # fmt: skip
    return dict(to_jsonable(out))


def analyze_lmi(
    scenario: ScenarioLike,
    overrides: dict[str, Any] | None = None,
    *,
    delta_l: float | None = None,
    radius: float = 0.01,
) -> dict[str, Any]:
    """The LMI certificates of a scenario, for its quantizer (what ``analyze --method lmi``
    prints).

    Parameters
    ----------
    scenario : Scenario, str or path
    overrides : mapping, optional
        Dotted scenario fields to override first (``{"protocol.sigma": 2.0}``).
    delta_l : float, optional
        Logarithmic quantizer: the relative bound of the rate certificate (default: the
        quantizer's exact ``rel_bound``).
    radius : float
        Radius of the convergence-time estimate.

    Returns
    -------
    dict
        Strict-JSON-ready: ``method``, ``quantizer``, ``xi`` (and its source), ``alpha``,
        ``beta``, ``tree_edges`` (1-based); for a logarithmic quantizer (or none)
        ``delta_l_max`` with its certificate and, at ``delta_l``, ``rate`` with
        ``certificate`` (``P`` with rows and columns ``[x_T; v_T]`` in the order of
        ``tree_edges``, ``rate``, ``delta_l``, ``xi``, the multipliers, ``solver``,
        ``check_margin``) and ``convergence_time``; for the uniform, mid-tread and hysteretic
        quantizers ``uniform_bound`` (the certified ultimate bound on $|z_T|$ for
        $|\\omega| \\le$ the quantizer's ``abs_bound`` per channel) with its certificate.
        ``certified`` is false, with ``reason``, where nothing could be certified (an
        estimated Lipschitz constant certifies nothing).
    """
    sc = as_scenario(scenario)
    sc = sc.with_overrides(overrides) if overrides else sc
    es = sc.edge_space()
    sx = scenario_xi(sc)
    xi = sx.corrected
    alpha, beta = float(sc.protocol.alpha_value), float(sc.protocol.beta_value)
    q = sc.make_quantizer()
    out: dict[str, Any] = {
        "method": "lmi", "scenario": sc.name, "quantizer": q.kind, "quantizer_delta": q.delta,
        "xi": list(xi), "xi_source": sx.corrected_source, "alpha": alpha, "beta": beta,
        "sigma": float(sc.protocol.sigma), "tree_edges": (es.tree_edges + 1).tolist(),
    }  # fmt: skip
    if sx.is_estimate:
        out.update(certified=False, reason="xi is a sampled estimate, not a bound: give "
                   "agents.lipschitz = [xi_1, xi_2] to certify anything")  # fmt: skip
        return dict(to_jsonable(out))
    if q.kind in ("logarithmic", "none"):
        dl = (q.rel_bound if q.kind == "logarithmic" else 0.0) if delta_l is None else delta_l
        dl = validate_delta_l(dl) if dl > 0 else 0.0
        dmax = max_delta_l(es, xi, sigma=None, alpha=alpha, beta=beta)
        rate = max_rate(es, xi, dl, sigma=None, alpha=alpha, beta=beta)
        cert = rate.certificate
        x0, v0 = sc.initial_state()
        z0 = z0_norm_of(es, x0, v0)
        out.update(
            delta_l_max=dmax.value, delta_l_max_certificate=_cert(dmax), delta_l=dl,
            rate=rate.value, certificate=_cert(rate), z0_norm=z0,
            convergence_time=None if cert is None else cert.convergence_time(radius, z0),
            radius=radius, certified=rate.value is not None,
            reason=rate.reason if rate.value is None else "",
        )  # fmt: skip
    else:
        n = int(sc.agents.dim)
        ub = uniform_bound(es, xi, 2.0 * q.abs_bound, n=n, sigma=None, alpha=alpha, beta=beta)
        out.update(uniform_bound=ub.value, certificate=_cert(ub), certified=ub.value is not None,
                   reason=ub.reason if ub.value is None else "")  # fmt: skip
    return dict(to_jsonable(out))


def _cert(res: LmiResult) -> dict[str, Any] | None:
    return None if res.certificate is None else res.certificate.to_dict()


def design_scenario_lmi(scenario: ScenarioLike, *, delta_l: float | None = None) -> dict[str, Any]:
    """``sigma`` chosen by LMI certificates for a scenario (what ``design --method lmi`` prints).

    Parameters
    ----------
    scenario : Scenario, str or path
    delta_l : float, optional
        The relative bound of the rate objective (default: the quantizer's ``rel_bound`` for
        a logarithmic quantizer, else 0.01).

    Returns
    -------
    dict
        ``designs``: ``{"max_delta_l": {...}, "max_rate": {...}}``, each with ``sigma``,
        ``alpha``, ``beta``, the certified ``value`` and its ``certificate``; ``xi`` and its
        source; strict-JSON-ready.
    """
    sc = as_scenario(scenario)
    sx = scenario_xi(sc)
    if sx.is_estimate:
        raise ConfigError(
            "an estimated Lipschitz constant certifies nothing; give agents.lipschitz",
            field="agents.lipschitz",
        )
    es, xi, q = sc.edge_space(), sx.corrected, sc.make_quantizer()
    if delta_l is None:
        delta_l = q.rel_bound if q.kind == "logarithmic" else 0.01
    dl = validate_delta_l(delta_l)
    designs: dict[str, Any] = {}
    for name, res in (
        ("max_delta_l", design_lmi_gains(es, xi, objective="delta_l")),
        ("max_rate", design_lmi_gains(es, xi, objective="rate", delta_l=dl)),
    ):
        cert = res.certificate
        alpha = None if cert is None else cert.alpha
        designs[name] = {
            "sigma": None if alpha is None else math.sqrt(alpha),
            "alpha": alpha, "beta": None if cert is None else cert.beta,
            "value": res.value, "reason": res.reason, "certificate": _cert(res),
        }  # fmt: skip
    out = {"method": "lmi", "xi": list(xi), "xi_source": sx.corrected_source, "delta_l": dl,
           "designs": designs}  # fmt: skip
    return dict(to_jsonable(out))
