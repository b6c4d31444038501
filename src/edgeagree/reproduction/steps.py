"""The computation of a reproduction of Sec. 4 of the paper: every number of ``summary.json``.

[compute_summary][edgeagree.reproduction.compute_summary] runs the steps in order, each
reported to a ``progress`` callback:

1. *setup* - the graph, its spanning tree, ``W``, ``sigma``, Chua's parameters, the printed
   ``L_hat_e`` and ``L_hat_O`` beside the computed ones;
2. *certificate* - Theorem 1 as printed and as corrected, with the published Lipschitz
   constants and with the ones computed from the printed Chua parameters;
3. *table 1* - a Monte-Carlo over random initial states for each ``delta_u``;
4. *Figs. 2 and 3* - one run each, uniform ``delta_u = 1`` and logarithmic ``delta_l = 0.01``;
5. *Fig. 4* - ``|z_T(t)|`` with the published and the corrected trajectory estimates, and
   whether each holds along the simulated trajectory;
6. *trends* - the paper's qualitative claims checked on the data
   ([edgeagree.reproduction.trends][edgeagree.reproduction.trends]).

Seeds: Monte-Carlo run ``r`` has the seed ``cfg.seed + r`` and its initial state follows the
one seeding rule of [initial_states][edgeagree.scenario.initial_states] (the Table 1 runs and
the rate sweep's share their seeds); the figures' runs have the seed ``cfg.seed``. Any run can
be rerun alone with ``edgeagree simulate paper-uniform --seed S``. The statistics over runs are
those of [describe][edgeagree.metrics.describe]. Nothing here draws a figure or writes a file.
"""

from __future__ import annotations

import math
from collections.abc import Callable, Sequence
from dataclasses import dataclass, field
from typing import Any

import numpy as np

from .._files import to_jsonable
from ..metrics import STEADY_STATE_DEFINITIONS, decay_rate, describe, steady_state_error
from ..paper import (
    PAPER_DELTA_L_MAX,
    PAPER_L_HAT_E,
    PAPER_L_HAT_O,
    PAPER_PI,
    PAPER_TABLE1,
    PAPER_XI,
)
from ..scenario import Scenario, load_scenario
from ..theory import analyze
from .config import QUANTITIES, Progress, ReproduceConfig, config_dict
from .conservatism import conservatism_map
from .limit import table1_limit
from .trends import table1_checks, trends

__all__ = ["EVENT_FIG3_T_END", "STEP_NAMES", "VARIANT_LABELS", "compute_summary", "run_seeds"]

#: The steps reported to the ``progress`` callback, in order.
STEP_NAMES = (
    "setup",
    "certificate",
    "table 1",
    "table 1, continuous time",
    "figures",
    "rate sweep",
    "conservatism",
    "report",
)


# ============================================================================ helpers
#: Horizon of Fig. 3 from the event engine [s] (see compute_summary).
EVENT_FIG3_T_END = 30.0


def run_seeds(cfg: ReproduceConfig, n_runs: int) -> list[int]:
    """The seeds of the first ``n_runs`` Monte-Carlo runs: ``cfg.seed + r``."""
    return [cfg.seed + r for r in range(n_runs)]


def _scenario(
    name: str, cfg: ReproduceConfig, save_every: int, t_end: float | None = None, **extra: Any
) -> Scenario:
    overrides = {
        "simulation.t_end": cfg.t_end if t_end is None else t_end,
        "simulation.dt": cfg.dt,
        "simulation.save_every": save_every,
        "initial.low": cfg.low,
        "initial.high": cfg.high,
        "initial.seed": cfg.seed,
        **extra,
    }
    return load_scenario(name).with_overrides(overrides)


def _simulate_seeds(sc: Scenario, seeds: Sequence[int]) -> Any:
    """The runs of ``sc`` with the given seeds (initial states by the one seeding rule)."""
    from ..simulation import simulate_batch

    return simulate_batch(sc, seeds=list(seeds)).ds


# ============================================================================ step 1: setup
def _against_printed(computed: np.ndarray, printed: Sequence[Sequence[float]]) -> dict[str, Any]:
    """A computed matrix beside the one printed in Sec. 4 (two decimals)."""
    P = np.array(printed)
    return {
        "printed": printed,
        "computed": computed.tolist(),
        "max_abs_difference": float(np.abs(computed - P).max()),
        # + 0.0 turns the printed -0.00 into 0.00
        "equal_to_printed_precision": bool(np.array_equal(np.round(computed, 2) + 0.0, P + 0.0)),
    }


def _setup(cfg: ReproduceConfig) -> dict[str, Any]:
    sc = load_scenario("paper-uniform")
    es = sc.edge_space()
    g = es.graph
    L_hat_e, L_hat_O = es.L_hat_e, es.L_hat_O
    return {
        "nodes": list(g.nodes),
        "edges": [list(e) for e in g.edges],
        "weights": g.weights.tolist(),
        "tree_edges": (es.tree_edges + 1).tolist(),
        "cotree_edges": (es.cotree_edges + 1).tolist(),
        "root": es.root,
        "sigma": sc.protocol.sigma,
        "alpha": sc.protocol.alpha_value,
        "beta": sc.protocol.beta_value,
        "chua": dict(sc.model().params),
        "dim": sc.agents.dim,
        "L_hat_e": _against_printed(L_hat_e, PAPER_L_HAT_E),
        "L_hat_O": _against_printed(L_hat_O, PAPER_L_HAT_O),
        "T": es.T.tolist(),
        "initial_states": f"uniform in [{cfg.low}, {cfg.high}) per component, positions and "
        f"velocities; the paper does not state its initial states",
    }


# ============================================================================ step 2: theory


def _certificates(
    name: str, xi: tuple[float, float], xi_source: str, delta_l: float | None = None
) -> dict[str, Any]:
    sc = load_scenario(name)
    res = analyze(
        sc.edge_space(),
        sc.protocol.sigma,
        xi,
        n=sc.agents.dim,
        quantizer=sc.quantizer.kind,
        delta=sc.quantizer.delta,
        delta_l=delta_l,
        xi_source=xi_source,
        xi_corrected=xi,
        xi_corrected_source=xi_source,
    )
    return res.to_dict()


def _computed_xi() -> tuple[tuple[float, float], str]:
    info = load_scenario("paper-uniform").model().lipschitz()
    return (float(info.xi1), float(info.xi2)), ("computed exactly" if info.exact else "estimated")


def _theory() -> dict[str, Any]:
    xi_c, src_c = _computed_xi()
    out: dict[str, Any] = {
        "xi_published": list(PAPER_XI),
        "xi_computed": list(xi_c),
        "xi_computed_source": src_c,
    }
    for label, xi, src in (
        ("published_xi", PAPER_XI, "published (Sec. 4)"),
        ("computed_xi", xi_c, src_c),
    ):
        out[label] = {
            "uniform": _certificates("paper-uniform", xi, src),
            "logarithmic": _certificates("paper-logarithmic", xi, src),
            # the certificate at delta_l = 0.01 exactly, as quoted in Sec. 4.2 (pi = 0.5387)
            "logarithmic_delta_l_0.01": _certificates("paper-logarithmic", xi, src, 0.01),
        }
    pub = out["published_xi"]["logarithmic_delta_l_0.01"]
    out["paper_checks"] = {
        "delta_l_max_printed_paper": PAPER_DELTA_L_MAX,
        "delta_l_max_printed_computed": pub["delta_l_max"],
        "delta_l_max_matches": pub["delta_l_max"] is not None
        and round(pub["delta_l_max"], 4) == PAPER_DELTA_L_MAX,
        "pi_paper": PAPER_PI,
        "pi_printed_computed": pub["pi"],
        "pi_matches": pub["pi"] is not None and round(pub["pi"], 4) == PAPER_PI,
        "sigma_admissible": bool(pub["feasible"]),
    }
    return out


def _radius(
    theory: dict[str, Any], variant: str, delta: float, xi: str = "published_xi"
) -> float | None:
    """Radius bound of Theorem 1 (1) at ``delta`` (it is linear in ``delta_u``)."""
    base = theory[xi]["uniform"]
    cert = base if variant == "printed" else base["corrected"]
    r, d = cert.get("uniform_radius"), cert.get("delta_u")
    if r is None or not d:
        return None
    return float(r) * delta / float(d)


def _log_certificates(delta_u: float, delta_l: float) -> dict[str, Any]:
    """Theorem 1 (2) on the paper's graph at ``delta_l``: the three variants the report shows.

    ``printed`` (printed formulas, published xi), ``corrected`` (corrected formulas,
    published xi: the errata's E4 alone) and ``corrected_computed_xi`` (corrected formulas and
    the Lipschitz constant computed from the printed Chua parameters: what
    ``edgeagree analyze`` calls corrected).
    """
    sc = load_scenario("paper-logarithmic")
    xi_c, src_c = _computed_xi()
    kw: dict[str, Any] = {
        "n": sc.agents.dim,
        "quantizer": "logarithmic",
        "delta": delta_u,
        "delta_l": delta_l,
    }
    pub = analyze(
        sc.edge_space(),
        sc.protocol.sigma,
        PAPER_XI,
        xi_source="published (Sec. 4)",
        xi_corrected=PAPER_XI,
        xi_corrected_source="published (Sec. 4)",
        **kw,
    )
    com = analyze(
        sc.edge_space(),
        sc.protocol.sigma,
        xi_c,
        xi_source=src_c,
        xi_corrected=xi_c,
        xi_corrected_source=src_c,
        **kw,
    )
    return {
        "printed": pub.printed,
        "corrected": pub.corrected,
        "corrected_computed_xi": com.corrected,
    }


#: Labels of the three certificate variants in figures and tables.
VARIANT_LABELS = {
    "printed": "printed formulas, published xi",
    "corrected": "corrected formulas, published xi",
    "corrected_computed_xi": "corrected formulas, computed xi (as edgeagree analyze)",
}


# ============================================================================ step 3: Table 1
def _table1(
    cfg: ReproduceConfig, theory: dict[str, Any], tick: Callable[[float], None]
) -> dict[str, Any]:
    rows = []
    seeds = run_seeds(cfg, cfg.runs)
    for k, delta in enumerate(cfg.deltas):
        sc = _scenario(
            "paper-uniform",
            cfg,
            cfg.save_every,
            t_end=cfg.table1_t_end,
            **{"quantizer.delta": delta},
        )
        ds = _simulate_seeds(sc, seeds)
        t = np.asarray(ds["time"])
        z = np.asarray(ds["z_norm"])
        at = {
            f"{c:g}": float(np.nanmean(z[:, int(np.searchsorted(t, c - 1e-9))]))
            for c in cfg.checkpoints
            if c <= t[-1] + 1e-9
        }
        errors: dict[str, dict[str, Any]] = {}
        for q, (var, _) in QUANTITIES.items():
            norm = np.asarray(ds[var])
            for d in STEADY_STATE_DEFINITIONS:
                errors[f"{q}:{d}"] = describe(steady_state_error(t, norm, definition=d))
        key = f"{cfg.error_quantity}:{cfg.error_definition}"
        diverged = int(np.sum(np.asarray(ds["status"]) != "ok"))
        rows.append(
            {
                "delta_u": delta,
                "paper_error": PAPER_TABLE1.get(delta),
                "error": errors[key],
                "all_definitions": errors,
                "radius_printed": _radius(theory, "printed", delta),
                "radius_corrected": _radius(theory, "corrected", delta),
                "radius_corrected_computed_xi": _radius(theory, "corrected", delta, "computed_xi"),
                "z_mean_at": at,
                "diverged": diverged,
            }
        )
        rows[-1]["refinement"] = _refine(cfg, delta, seeds, key)
        tick((k + 1) / len(cfg.deltas))
    return {
        **table1_checks(rows),
        "definition": {
            "quantity": cfg.error_quantity,
            "reduction": cfg.error_definition,
            "label": f"{QUANTITIES[cfg.error_quantity][1]}, {cfg.error_definition}",
        },
        "runs": cfg.runs,
        "t_end": cfg.table1_t_end,
        "rows": rows,
    }


def _refine(cfg: ReproduceConfig, delta: float, seeds: Sequence[int], key: str) -> dict[str, Any]:
    """Table 1's error on the first runs at ``dt`` and at each ``dt / f``."""
    n = min(cfg.refinement_runs, len(seeds))
    quantity, definition = key.split(":")
    var = QUANTITIES[quantity][0]
    out: dict[str, Any] = {"runs": n}
    for f in (1, *cfg.refinement_factors):
        sc = _scenario(
            "paper-uniform",
            cfg,
            cfg.save_every * f,
            t_end=cfg.table1_t_end,
            **{"quantizer.delta": delta, "simulation.dt": cfg.dt / f},
        )
        ds = _simulate_seeds(sc, seeds[:n])
        t = np.asarray(ds["time"])
        out[f"dt/{f}" if f > 1 else "dt"] = {
            "dt": cfg.dt / f,
            "error_mean": float(
                np.nanmean(steady_state_error(t, np.asarray(ds[var]), definition=definition))
            ),
            "x_e_tail_mean": float(np.nanmean(steady_state_error(t, np.asarray(ds["x_e_norm"])))),
            "v_e_tail_mean": float(np.nanmean(steady_state_error(t, np.asarray(ds["v_e_norm"])))),
        }
    return out


# ============================================================================ steps 4-5: figures
def _single_run(name: str, cfg: ReproduceConfig, **extra: Any) -> Any:
    from ..simulation import simulate

    return simulate(_scenario(name, cfg, cfg.figure_save_every, **extra)).ds


def _series(ds: Any) -> dict[str, Any]:
    return {k: np.asarray(ds[k]) for k in ("time", "x", "v", "x_e", "v_e", "z_T_norm")}


def _fig4(ds_log: Any) -> dict[str, Any]:
    t = np.asarray(ds_log["time"])
    zt = np.asarray(ds_log["z_T_norm"])
    sc = load_scenario("paper-logarithmic")
    out: dict[str, Any] = {
        "z0_norm": float(zt[0]),
        "measured_rate": float(decay_rate(t, zt)),
        "z_T_final": float(zt[-1]),
    }
    for label, cert in _log_certificates(sc.quantizer.delta, 0.01).items():
        bound = cert.z_bound(t, float(zt[0]))
        ok = np.isfinite(bound)
        slack = 1.0 + 1e-9
        out[label] = {
            "label": VARIANT_LABELS[label],
            "gain": cert.estimate_gain,
            "rate": cert.decay_rate,
            "pi": cert.pi,
            "holds_along_trajectory": bool(ok.all() and np.all(zt <= bound * slack)),
            "min_margin_ratio": float(np.min(bound[ok] / np.maximum(zt[ok], 1e-300)))
            if ok.any()
            else None,
        }
    return out


# ============================================================================ step 6: rates
def _rate_sweep(cfg: ReproduceConfig, tick: Callable[[float], None]) -> dict[str, Any]:
    seeds = run_seeds(cfg, cfg.rate_runs)
    rows = []
    for k, dl in enumerate(cfg.delta_l_sweep):
        delta_u = -math.log1p(-dl)
        sc = _scenario("paper-logarithmic", cfg, cfg.save_every, **{"quantizer.delta": delta_u})
        ds = _simulate_seeds(sc, seeds)
        rates = decay_rate(np.asarray(ds["time"]), np.asarray(ds["z_T_norm"]))
        certs = _log_certificates(delta_u, dl)
        rows.append(
            {
                "delta_l": dl,
                "delta_u": delta_u,
                "exact_relative_bound": float(math.expm1(delta_u / 2.0)),
                "measured_rate": describe(np.asarray(rates, dtype=float)),
                "certified_rate_printed": certs["printed"].decay_rate,
                "certified_rate_corrected": certs["corrected"].decay_rate,
                "certified_rate_corrected_computed_xi": certs["corrected_computed_xi"].decay_rate,
                "pi_printed": certs["printed"].pi,
                "certified": certs["printed"].feasible,
                "certified_computed_xi": certs["corrected_computed_xi"].feasible,
            }
        )
        tick((k + 1) / len(cfg.delta_l_sweep))
    return {"runs": cfg.rate_runs, "rows": rows}


# ============================================================================ driver
@dataclass
class _Steps:
    progress: Progress | None
    names: Sequence[str] = field(default=STEP_NAMES)

    def tick(self, name: str) -> Callable[[float], None]:
        def f(frac: float) -> None:
            if self.progress is not None:
                self.progress(name, frac)

        return f


def compute_summary(
    cfg: ReproduceConfig, progress: Progress | None = None
) -> tuple[dict[str, Any], dict[str, Any]]:
    """Compute every number of the reproduction.

    Returns
    -------
    summary : dict
        JSON-ready numbers (what ``summary.json`` holds).
    series : dict
        The time series the figures need (not written to ``summary.json``).
    """
    steps = _Steps(progress)
    summary: dict[str, Any] = {"config": config_dict(cfg)}
    summary["setup"] = _setup(cfg)
    steps.tick("setup")(1.0)
    summary["theory"] = _theory()
    steps.tick("certificate")(1.0)
    summary["table1"] = _table1(cfg, summary["theory"], steps.tick("table 1"))
    if cfg.events:
        summary["table1_limit"] = table1_limit(
            cfg, summary["table1"], steps.tick("table 1, continuous time")
        )
    ds_u = _single_run("paper-uniform", cfg)
    ds_l = _single_run("paper-logarithmic", cfg)
    summary["fig2"] = _run_summary(ds_u)
    summary["fig3"] = _run_summary(ds_l)
    series: dict[str, Any] = {"fig2": _series(ds_u), "fig3": _series(ds_l)}
    if cfg.events:
        # the logarithmic run switches about rate / delta_u times a second per channel all the
        # way down to the fine zone (~4,000 events/s here): its horizon is capped
        for key, name, t_end in (
            ("fig2_events", "paper-uniform", cfg.t_end),
            ("fig3_events", "paper-logarithmic", min(cfg.t_end, EVENT_FIG3_T_END)),
        ):
            over = {"simulation.method": "events", "simulation.t_end": t_end}
            ds_e = _single_run(name, cfg, **over)
            summary[key] = {
                **_run_summary(ds_e),
                "sliding_fraction": float(ds_e["sliding_fraction"]),
                "events": int(np.asarray(ds_e["event_count"]).sum()),
                "x_e_norm_final": float(np.asarray(ds_e["x_e_norm"])[-1]),
            }
            series[key] = {**_series(ds_e), "sliding": np.asarray(ds_e["sliding_channels"])}
    summary["fig4"] = _fig4(ds_l)
    steps.tick("figures")(1.0)
    summary["rates"] = _rate_sweep(cfg, steps.tick("rate sweep"))
    summary["trends"] = trends(summary["table1"], summary["rates"])
    if cfg.conservatism:
        summary["conservatism"] = conservatism_map(
            cfg, summary["theory"], summary["rates"], steps.tick("conservatism")
        )
    return to_jsonable(summary), series


def _run_summary(ds: Any) -> dict[str, Any]:
    t = np.asarray(ds["time"])
    return {
        "status": str(np.asarray(ds["status"])),
        "z_norm_initial": float(np.asarray(ds["z_norm"])[0]),
        "z_norm_final": float(np.asarray(ds["z_norm"])[-1]),
        "z_T_norm_final": float(np.asarray(ds["z_T_norm"])[-1]),
        "z_tail_mean": float(steady_state_error(t, np.asarray(ds["z_norm"]))),
        "t_end": float(t[-1]),
    }
