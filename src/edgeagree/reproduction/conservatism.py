"""The conservatism map: what each certificate guarantees on the paper's example, beside what
the simulations show.

For the logarithmic quantizer of Sec. 4.2 (``sigma = 1.64``, Chua's circuit with its computed
Lipschitz constant), three certificates bound the admissible ``delta_l`` and the decay rate of
``|z_T|`` at ``delta_l = 0.01``: Theorem 1 as printed, Theorem 1 corrected (errata), and the LMI
certificate of [edgeagree.theory.lmi][]. The empirical boundary is the largest ``delta_l`` at
which every one of ``boundary_runs`` random starts converges: ``|z_T(T)| <= 10^{-3}
|z_T(0)|`` at ``T = boundary_t_end``, with the exact quantizer step
$\\delta = 2 \\ln(1 + \\delta_l)$ (the step whose relative bound is ``delta_l``). It is found by
doubling ``delta_l`` from 0.01 until a start fails, then by bisection in ``log delta_l``. The
empirical rate is the rate sweep's, measured on the same system.
"""

from __future__ import annotations

import math
from collections.abc import Callable
from typing import Any

import numpy as np

from ..scenario import load_scenario
from .config import ReproduceConfig

__all__ = ["BOUNDARY_TOLERANCE", "conservatism_map", "empirical_boundary"]

#: A start converges when ``|z_T(T)|`` falls below this fraction of ``|z_T(0)|``.
BOUNDARY_TOLERANCE = 1e-3
#: The largest ``delta_l`` the doubling tries.
_DELTA_L_CAP = 1000.0
_BISECTIONS = 6


def _converges(cfg: ReproduceConfig, delta_l: float) -> tuple[bool, float]:
    """Whether every start converges at ``delta_l``; the worst ``|z_T(T)| / |z_T(0)|``."""
    from ..simulation import simulate_batch

    sc = load_scenario("paper-logarithmic").with_overrides(
        {
            "simulation.t_end": cfg.boundary_t_end,
            "simulation.dt": cfg.dt,
            "simulation.save_every": max(1, round(cfg.boundary_t_end / cfg.dt / 10)),
            "initial.low": cfg.low,
            "initial.high": cfg.high,
        }
    )
    seeds = [cfg.seed + r for r in range(cfg.boundary_runs)]
    step = 2.0 * math.log1p(delta_l)
    ds = simulate_batch(sc, seeds=seeds, delta=[step] * len(seeds)).ds
    z = np.asarray(ds["z_T_norm"])
    last = np.asarray(ds["last_index"])
    ratio = np.array([z[b, last[b]] / z[b, 0] for b in range(z.shape[0])])
    ok = np.asarray(ds["status"]) == "ok"
    worst = float(np.max(np.where(ok, ratio, np.inf)))
    return bool(ok.all() and worst <= BOUNDARY_TOLERANCE), worst


def empirical_boundary(
    cfg: ReproduceConfig, tick: Callable[[float], None] | None = None
) -> dict[str, Any]:
    """The largest ``delta_l`` at which every random start converges (see the module).

    Returns
    -------
    dict
        ``delta_l`` (the largest converging value tried), ``failing`` (the smallest failing
        one, ``None`` if none failed up to the cap), ``tested`` (every value with its verdict
        and worst ratio), ``criterion``, ``runs`` and ``t_end``.
    """
    tested: list[dict[str, Any]] = []

    def test(dl: float) -> bool:
        ok, worst = _converges(cfg, dl)
        tested.append({"delta_l": dl, "converges": ok, "worst_ratio": worst})
        if tick is not None:
            tick(min(1.0, len(tested) / 16))
        return ok

    lo, hi = 0.01, None
    if not test(lo):
        return _boundary(None, lo, tested, cfg)
    while hi is None and lo < _DELTA_L_CAP:
        nxt = lo * 2.0
        if test(nxt):
            lo = nxt
        else:
            hi = nxt
    if hi is None:
        return _boundary(lo, None, tested, cfg)
    for _ in range(_BISECTIONS):
        mid = math.sqrt(lo * hi)
        lo, hi = (mid, hi) if test(mid) else (lo, mid)
    return _boundary(lo, hi, tested, cfg)


def _boundary(
    lo: float | None, hi: float | None, tested: list[dict[str, Any]], cfg: ReproduceConfig
) -> dict[str, Any]:
    return {
        "delta_l": lo,
        "failing": hi,
        "tested": sorted(tested, key=lambda r: r["delta_l"]),
        "criterion": f"|z_T(T)| <= {BOUNDARY_TOLERANCE:g} |z_T(0)| for every start",
        "runs": cfg.boundary_runs,
        "t_end": cfg.boundary_t_end,
    }


def conservatism_map(
    cfg: ReproduceConfig,
    theory: dict[str, Any],
    rates: dict[str, Any],
    tick: Callable[[float], None] | None = None,
) -> dict[str, Any]:
    """The certified ``delta_l`` and rate of each certificate beside the empirical ones.

    Parameters
    ----------
    cfg : ReproduceConfig
    theory : dict
        The reproduction's ``theory`` section (Theorem 1's certificates).
    rates : dict
        The rate sweep (its measured rate at ``delta_l = 0.01`` is the empirical rate).
    tick : callable, optional
        Progress.

    Returns
    -------
    dict
        ``rows``: one per certificate (``printed, published xi``, ``printed, computed xi``,
        ``corrected, computed xi``, ``LMI, computed xi``, ``simulation``) with ``delta_l_max``
        and ``rate``; ``lmi`` (the LMI analysis, its certificate included) and
        ``boundary`` (the empirical search).
    """
    from ..theory.lmi import analyze_lmi

    pub = theory["published_xi"]["logarithmic_delta_l_0.01"]
    comp = theory["computed_xi"]["logarithmic_delta_l_0.01"]
    lmi = _untimed(analyze_lmi("paper-logarithmic", delta_l=0.01))
    boundary = empirical_boundary(cfg, tick)
    measured = next((r["measured_rate"]["median"] for r in rates["rows"]
                     if math.isclose(r["delta_l"], 0.01)), None)  # fmt: skip
    rows = [
        _row("Theorem 1 printed, published xi", pub["delta_l_max"], pub["decay_rate"]),
        _row("Theorem 1 printed, computed xi", comp["delta_l_max"], comp["decay_rate"]),
        _row(
            "Theorem 1 corrected, computed xi",
            comp["corrected"]["delta_l_max"],
            comp["corrected"]["decay_rate"],
        ),
        _row("LMI, computed xi", lmi.get("delta_l_max"), lmi.get("rate")),
        _row("simulation (every start converges)", boundary["delta_l"], measured),
    ]
    return {"rows": rows, "lmi": lmi, "boundary": boundary, "delta_l_of_rates": 0.01}


def _row(name: str, delta_l_max: float | None, rate: float | None) -> dict[str, Any]:
    return {"certificate": name, "delta_l_max": delta_l_max, "rate": rate}


def _untimed(obj: Any) -> Any:
    """``obj`` without its solve times (the summary is the same bytes on every run)."""
    if isinstance(obj, dict):
        return {k: _untimed(v) for k, v in obj.items() if k != "solve_time"}
    if isinstance(obj, list):
        return [_untimed(v) for v in obj]
    return obj
