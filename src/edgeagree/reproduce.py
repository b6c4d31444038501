"""Reproduce Sec. 4 of the paper end to end: ``edgeagree reproduce``.

:func:`reproduce` regenerates, from nothing but the package, every result of the paper's
simulation section next to what the paper printed, with the corrections of
``docs/errata.md``, into one folder:

``summary.json``
    Every number of the report (deterministic: the same seed gives the same file, bit for bit,
    on the same machine; no timings in it).
``report.md``, ``report.html``
    The report; the HTML is self-contained (figures embedded). Both are rendered from
    ``summary.json`` alone, so the numbers agree by construction.
``table1.csv``
    Table 1: the steady-state agreement error over ``delta_u``, Monte-Carlo mean and spread,
    beside the paper's row and the theorem's radius bounds.
``fig*.png``, ``fig*.pdf``
    The graph (the paper's missing Fig. 1), Figs. 2-4, Table 1 as a figure, and the rates of
    the logarithmic-quantizer sweep.

The steps (each reported to a ``progress`` callback):

1. *setup* - the graph, its spanning tree, ``W``, ``sigma``, Chua's parameters, the printed
   ``L_hat_e`` and ``L_hat_O`` beside the computed ones;
2. *certificate* - Theorem 1 as printed and as corrected, with the published Lipschitz
   constants and with the ones computed from the printed Chua parameters;
3. *table 1* - a Monte-Carlo over random initial states for each ``delta_u``;
4. *Figs. 2 and 3* - one run each, uniform ``delta_u = 1`` and logarithmic ``delta_l = 0.01``;
5. *Fig. 4* - ``|z_T(t)|`` with the published and the corrected trajectory estimates, and
   whether each holds along the simulated trajectory;
6. *trends* - the paper's qualitative claims checked on the data.

The output folder is written atomically: everything goes to a sibling staging folder that is
renamed into place only when complete. An existing folder is not replaced without
``force=True``.
"""

from __future__ import annotations

import csv
import json
import math
import os
import shutil
import tempfile
from collections.abc import Callable, Sequence
from dataclasses import asdict, dataclass, field
from pathlib import Path
from typing import Any

import numpy as np

from .errors import ConfigError
from .metrics import STEADY_STATE_DEFINITIONS, decay_rate, steady_state_error
from .scenario import Scenario, load_scenario

__all__ = [
    "PAPER_L_HAT_E",
    "PAPER_L_HAT_O",
    "PAPER_TABLE1",
    "ReproduceConfig",
    "build_report",
    "check_output_folder",
    "compute_summary",
    "reproduce",
]

#: Sec. 4 of the paper, printed to two decimals.
PAPER_L_HAT_E = [
    [0.21, 0.09, 0.00, 0.09],
    [-0.12, 0.24, 0.00, 0.00],
    [0.00, -0.24, 0.44, 0.00],
    [0.00, -0.24, 0.00, 0.43],
]
PAPER_L_HAT_O = [
    [0.12, 0.00, 0.00, 0.00, -0.09],
    [-0.12, 0.24, 0.00, 0.00, 0.00],
    [0.00, -0.24, 0.44, 0.00, -0.00],
    [0.00, -0.24, 0.00, 0.43, 0.00],
]
#: Table 1 of the paper: delta_u -> agreement error.
PAPER_TABLE1 = {0.01: 0.005, 0.1: 0.05, 1.0: 0.62, 2.0: 1.98, 3.0: 4.45}
#: Sec. 4.2 of the paper.
PAPER_DELTA_L_MAX = 0.0301
PAPER_PI = 0.5387
PAPER_XI = (0.0, 4.3871e-3)

QUANTITIES = {
    "z": ("z_norm", "|z| = |[x_e; v_e]|"),
    "x_e": ("x_e_norm", "|x_e|"),
    "z_T": ("z_T_norm", "|z_T|"),
}

Progress = Callable[[str, float], None]


@dataclass(frozen=True)
class ReproduceConfig:
    """Settings of a reproduction; :meth:`quick` gives the reduced one for tests and CI.

    Attributes
    ----------
    runs : int
        Monte-Carlo runs per ``delta_u`` for Table 1 (random initial states).
    seed : int
        Base seed; run ``r`` draws its initial state from ``SeedSequence(seed).spawn``.
    t_end : float
        Horizon of the figures' runs and of the rate sweep [s].
    table1_t_end : float
        Horizon of the Table 1 Monte-Carlo [s]. Under the mid-rise quantizer the error keeps
        falling for several hundred seconds on the paper's example, so the steady state needs
        a longer horizon than the figures.
    checkpoints : tuple of float
        Times at which the mean ``|z|`` of the Table 1 runs is also reported, to show how far
        the error is from its steady state at shorter horizons.
    dt : float
        Fixed RK4 step [s].
    deltas : tuple of float
        The ``delta_u`` of Table 1.
    error_quantity, error_definition : str
        The steady-state error reported in Table 1: the norm (``"z"``, ``"x_e"``, ``"z_T"``)
        and its reduction (``"tail_mean"``, ``"tail_max"``, ``"final"``, see
        :mod:`edgeagree.metrics`). The others are reported beside it.
    delta_l_sweep : tuple of float
        ``delta_l`` values of the logarithmic-quantizer sweep (quantizer step
        ``delta_u = -ln(1 - delta_l)``, the relation of Sec. 4.2).
    rate_runs : int
        Runs per ``delta_l`` for the measured rate.
    refinement_runs, refinement_factors : int, tuple of int
        Step-refinement check of Table 1: the first ``refinement_runs`` runs are repeated with
        ``dt / f`` for each ``f`` (same sampling times), and the error reported again. The
        mid-rise quantizer makes the right-hand side discontinuous; this shows how much of the
        error is set by the step.
    low, high : float
        Initial states uniform in ``[low, high)`` for every component.
    """

    runs: int = 100
    seed: int = 0
    t_end: float = 300.0
    table1_t_end: float = 1000.0
    checkpoints: tuple[float, ...] = (100.0, 300.0, 600.0, 1000.0)
    dt: float = 0.01
    deltas: tuple[float, ...] = (0.01, 0.1, 1.0, 2.0, 3.0)
    error_quantity: str = "z"
    error_definition: str = "tail_mean"
    delta_l_sweep: tuple[float, ...] = (0.005, 0.01, 0.02, 0.03, 0.1, 0.3)
    rate_runs: int = 20
    refinement_runs: int = 8
    refinement_factors: tuple[int, ...] = (2, 4)
    low: float = -3.0
    high: float = 3.0
    save_every: int = 50
    figure_save_every: int = 10

    def __post_init__(self) -> None:
        _positive_int("runs", self.runs)
        _positive_int("rate_runs", self.rate_runs)
        _positive_int("refinement_runs", self.refinement_runs)
        if any(not (isinstance(f, int) and f >= 2) for f in self.refinement_factors):
            raise ConfigError(
                f"expected integers >= 2, got {self.refinement_factors}", field="refinement_factors"
            )
        _positive_int("save_every", self.save_every)
        _positive_int("figure_save_every", self.figure_save_every)
        if not (isinstance(self.seed, int) and self.seed >= 0):
            raise ConfigError(f"expected an integer >= 0, got {self.seed!r}", field="seed")
        for name in ("t_end", "table1_t_end", "dt"):
            value = getattr(self, name)
            if not (isinstance(value, (int, float)) and math.isfinite(value) and value > 0):
                raise ConfigError(f"expected a positive number, got {value!r}", field=name)
        if self.t_end < 10 * self.dt:
            raise ConfigError(f"expected t_end >= 10 dt, got {self.t_end}", field="t_end")
        if self.error_quantity not in QUANTITIES:
            raise ConfigError(
                f"expected one of {sorted(QUANTITIES)}, got {self.error_quantity!r}",
                field="error_quantity",
            )
        if self.error_definition not in STEADY_STATE_DEFINITIONS:
            raise ConfigError(
                f"expected one of {sorted(STEADY_STATE_DEFINITIONS)}, got "
                f"{self.error_definition!r}",
                field="error_definition",
            )
        if not self.deltas or any(not d > 0 for d in self.deltas):
            raise ConfigError(f"expected positive steps, got {self.deltas}", field="deltas")
        if not self.delta_l_sweep or any(not 0 < d < 1 for d in self.delta_l_sweep):
            raise ConfigError(
                f"expected values in (0, 1), got {self.delta_l_sweep}", field="delta_l_sweep"
            )
        if not self.low < self.high:
            raise ConfigError(f"expected low < high, got {self.low}, {self.high}", field="low")

    @classmethod
    def quick(cls, **overrides: Any) -> ReproduceConfig:
        """A reduced reproduction (a few runs, a shorter horizon) for tests and CI."""
        base: dict[str, Any] = {
            "runs": 8,
            "t_end": 120.0,
            "table1_t_end": 200.0,
            "checkpoints": (50.0, 100.0, 200.0),
            "rate_runs": 4,
            "refinement_runs": 2,
            "refinement_factors": (2,),
            "delta_l_sweep": (0.005, 0.01, 0.03, 0.3),
        }
        base.update(overrides)
        return cls(**base)


def _positive_int(name: str, value: Any) -> None:
    if not (isinstance(value, int) and not isinstance(value, bool) and value >= 1):
        raise ConfigError(f"expected an integer >= 1, got {value!r}", field=name)


# ============================================================================ helpers
def _initial_states(
    cfg: ReproduceConfig, n_runs: int, shape: tuple[int, int], stream: int
) -> tuple[np.ndarray, np.ndarray]:
    """``(B, N, dim)`` initial states; run ``r`` uses ``SeedSequence(seed, spawn_key=(s, r))``."""
    xs, vs = [], []
    for r in range(n_runs):
        rng = np.random.default_rng(np.random.SeedSequence(cfg.seed, spawn_key=(stream, r)))
        xs.append(rng.uniform(cfg.low, cfg.high, shape))
        vs.append(rng.uniform(cfg.low, cfg.high, shape))
    return np.stack(xs), np.stack(vs)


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


def _floats(a: Any) -> list[Any]:
    return [
        None if (isinstance(v, float) and not math.isfinite(v)) else v
        for v in np.asarray(a, dtype=float).ravel().tolist()
    ]


def _stats(values: np.ndarray) -> dict[str, Any]:
    ok = values[np.isfinite(values)]
    if ok.size == 0:
        return {"mean": None, "std": None, "q05": None, "median": None, "q95": None, "n": 0}
    return {
        "mean": float(ok.mean()),
        "std": float(ok.std(ddof=1)) if ok.size > 1 else 0.0,
        "q05": float(np.quantile(ok, 0.05)),
        "median": float(np.median(ok)),
        "q95": float(np.quantile(ok, 0.95)),
        "n": int(ok.size),
    }


def _simulate_batch(sc: Scenario, x0: np.ndarray, v0: np.ndarray) -> Any:
    from .simulation import simulate_batch

    return simulate_batch(sc, x0=x0, v0=v0)


# ============================================================================ step 1: setup
def _against_printed(computed: np.ndarray, printed: list[list[float]]) -> dict[str, Any]:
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
    from .theory import analyze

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
    from .theory import analyze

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
    N = len(load_scenario("paper-uniform").digraph().nodes)
    x0, v0 = _initial_states(cfg, cfg.runs, (N, 3), stream=1)
    for k, delta in enumerate(cfg.deltas):
        sc = _scenario(
            "paper-uniform",
            cfg,
            cfg.save_every,
            t_end=cfg.table1_t_end,
            **{"quantizer.delta": delta},
        )
        ds = _simulate_batch(sc, x0, v0).ds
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
                errors[f"{q}:{d}"] = _stats(steady_state_error(t, norm, definition=d))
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
        rows[-1]["refinement"] = _refine(cfg, delta, x0, v0, key)
        tick((k + 1) / len(cfg.deltas))
    return {
        **_table1_checks(rows),
        "definition": {
            "quantity": cfg.error_quantity,
            "reduction": cfg.error_definition,
            "label": f"{QUANTITIES[cfg.error_quantity][1]}, {cfg.error_definition}",
        },
        "runs": cfg.runs,
        "t_end": cfg.table1_t_end,
        "rows": rows,
    }


#: Relative change of the mean |z| between the last two checkpoints under which Table 1 counts
#: as settled.
STEADY_TOL = 0.2


def _table1_checks(rows: list[dict[str, Any]]) -> dict[str, Any]:
    """Whether Table 1 has settled, and how far each step's errors are from the paper's row.

    ``settled``: the mean ``|z|`` changed by less than :data:`STEADY_TOL` (relative) between
    the last two checkpoints, for every ``delta_u``. ``distance_to_paper``: for each step of
    the refinement, the mean over ``delta_u`` of ``|ln(error / paper)|`` (0 is a perfect
    match; ln 2 = 0.69 is a factor of 2 on average); ``distance_to_paper_at``: the same for
    the mean ``|z|`` at each checkpoint time.
    """
    settled = []
    for r in rows:
        at = list(r["z_mean_at"].values())
        settled.append(len(at) >= 2 and abs(at[-1] - at[-2]) <= STEADY_TOL * abs(at[-2]))
    steps = [k for k in rows[0]["refinement"] if k != "runs"]
    distance = {}
    for k in steps:
        logs = [
            abs(math.log(r["refinement"][k]["error_mean"] / r["paper_error"]))
            for r in rows
            if r["paper_error"] and r["refinement"][k]["error_mean"] > 0
        ]
        distance[k] = float(np.mean(logs)) if logs else None
    at_times = {}
    for m in rows[0]["z_mean_at"]:
        logs = [
            abs(math.log(r["z_mean_at"][m] / r["paper_error"]))
            for r in rows
            if r["paper_error"] and r["z_mean_at"].get(m, 0) > 0
        ]
        at_times[m] = float(np.mean(logs)) if logs else None
    return {
        "settled": bool(all(settled)),
        "settled_by_delta": settled,
        "distance_to_paper": distance,
        "distance_to_paper_at": at_times,
    }


def _refine(
    cfg: ReproduceConfig, delta: float, x0: np.ndarray, v0: np.ndarray, key: str
) -> dict[str, Any]:
    """Table 1's error on the first runs at ``dt`` and at each ``dt / f``."""
    n = min(cfg.refinement_runs, x0.shape[0])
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
        ds = _simulate_batch(sc, x0[:n], v0[:n]).ds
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
    from .simulation import simulate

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


# ============================================================================ step 6: trends
def _rate_sweep(cfg: ReproduceConfig, tick: Callable[[float], None]) -> dict[str, Any]:
    sc0 = load_scenario("paper-logarithmic")
    N = sc0.digraph().num_nodes
    x0, v0 = _initial_states(cfg, cfg.rate_runs, (N, 3), stream=2)
    rows = []
    for k, dl in enumerate(cfg.delta_l_sweep):
        delta_u = -math.log1p(-dl)
        sc = _scenario("paper-logarithmic", cfg, cfg.save_every, **{"quantizer.delta": delta_u})
        ds = _simulate_batch(sc, x0, v0).ds
        rates = decay_rate(np.asarray(ds["time"]), np.asarray(ds["z_T_norm"]))
        certs = _log_certificates(delta_u, dl)
        rows.append(
            {
                "delta_l": dl,
                "delta_u": delta_u,
                "exact_relative_bound": float(math.expm1(delta_u / 2.0)),
                "measured_rate": _stats(np.asarray(rates, dtype=float)),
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


#: Relative change of a measured rate below which a trend is "within noise".
TREND_TOL = 0.005


def _trend(values: Sequence[float | None], tol: float = TREND_TOL) -> dict[str, Any]:
    """Whether ``values`` decrease: ``"yes"``, ``"no"`` or ``"within noise"``."""
    v = np.array([np.nan if x is None else x for x in values], dtype=float)
    if v.size < 2 or not np.all(np.isfinite(v)) or v[0] == 0:
        return {"verdict": "not enough data", "relative_change": None}
    rel = float((v[0] - v[-1]) / abs(v[0]))
    steps = np.diff(v) / abs(v[0])
    if np.all(steps <= tol) and rel > tol:
        verdict = "yes"
    elif np.all(np.abs(steps) <= tol):
        verdict = f"within noise (changes below {tol:.1%})"
    else:
        verdict = "no"
    return {"verdict": verdict, "relative_change": rel}


def _trends(table1: dict[str, Any], rates: dict[str, Any]) -> dict[str, Any]:
    rows = sorted(table1["rows"], key=lambda r: r["delta_u"])
    m = np.array([np.nan if r["error"]["mean"] is None else r["error"]["mean"] for r in rows])
    radii = [r["radius_printed"] for r in rows]
    rr = rates["rows"]
    certified = [r for r in rr if r["certified"]]
    ratios = [
        r["measured_rate"]["mean"] / r["certified_rate_corrected"]
        for r in rr
        if r["certified_rate_corrected"] and r["measured_rate"]["mean"] is not None
    ]
    mono_error = bool(np.all(np.diff(m) > 0))
    return {
        "error_increases_with_delta_u": mono_error,
        "error_ratio_smallest_to_largest_delta": float(m[0] / m[-1]) if m[-1] else None,
        "error_goes_to_zero": bool(mono_error and m[0] < 0.05 * m[-1]),
        "radius_increases_with_delta_u": bool(
            all(r is not None for r in radii) and np.all(np.diff(np.array(radii)) > 0)
        ),
        "rate_decreases_with_delta_l_all": _trend([r["measured_rate"]["mean"] for r in rr]),
        "rate_decreases_with_delta_l_certified_range": _trend(
            [r["measured_rate"]["mean"] for r in certified]
        ),
        "certified_delta_l": [r["delta_l"] for r in certified],
        "measured_rate_over_certified_min": float(min(ratios)) if ratios else None,
    }


# ============================================================================ driver
@dataclass
class _Steps:
    progress: Progress | None
    names: Sequence[str] = field(
        default=("setup", "certificate", "table 1", "figures", "rate sweep", "report")
    )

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
    summary: dict[str, Any] = {"config": _config_dict(cfg)}
    summary["setup"] = _setup(cfg)
    steps.tick("setup")(1.0)
    summary["theory"] = _theory()
    steps.tick("certificate")(1.0)
    summary["table1"] = _table1(cfg, summary["theory"], steps.tick("table 1"))
    ds_u = _single_run("paper-uniform", cfg)
    ds_l = _single_run("paper-logarithmic", cfg)
    summary["fig2"] = _run_summary(ds_u)
    summary["fig3"] = _run_summary(ds_l)
    summary["fig4"] = _fig4(ds_l)
    steps.tick("figures")(1.0)
    summary["rates"] = _rate_sweep(cfg, steps.tick("rate sweep"))
    summary["trends"] = _trends(summary["table1"], summary["rates"])
    return _clean(summary), {"fig2": _series(ds_u), "fig3": _series(ds_l)}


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


def _config_dict(cfg: ReproduceConfig) -> dict[str, Any]:
    return {k: list(v) if isinstance(v, tuple) else v for k, v in asdict(cfg).items()}


def _clean(obj: Any) -> Any:
    """Make ``obj`` strict JSON: numpy scalars to Python, non-finite floats to None."""
    if isinstance(obj, dict):
        return {str(k): _clean(v) for k, v in obj.items()}
    if isinstance(obj, (list, tuple)):
        return [_clean(v) for v in obj]
    if isinstance(obj, np.generic):
        obj = obj.item()
    if isinstance(obj, np.ndarray):
        return _clean(obj.tolist())
    if isinstance(obj, float) and not math.isfinite(obj):
        return None
    return obj


def _write_figures(folder: Path, summary: dict[str, Any], series: dict[str, Any]) -> None:
    from .plots import (
        plot_decay,
        plot_error_vs_delta,
        plot_graph,
        plot_rates,
        plot_states,
        save_figure,
    )

    s = summary["setup"]
    save_figure(
        plot_graph(
            s["nodes"],
            [tuple(e) for e in s["edges"]],
            s["weights"],
            [k - 1 for k in s["tree_edges"]],
            s["root"],
        ),
        folder / "fig1_graph",
    )
    for key, title in (
        ("fig2", "Fig. 2: uniform quantizer, delta_u = 1"),
        ("fig3", "Fig. 3: logarithmic quantizer, delta_l = 0.01"),
    ):
        d = series[key]
        save_figure(
            plot_states(d["time"], d["x"], d["v"], d["x_e"], d["v_e"], title),
            folder / f"{key}_states",
        )
    d = series["fig3"]
    f4 = summary["fig4"]
    t = np.asarray(d["time"])
    estimates = {
        f"estimate Eq. (esm): {f4[k]['label']}": f4[k]["gain"]
        * np.exp(-f4[k]["rate"] * t)
        * f4["z0_norm"]
        for k in VARIANT_LABELS
        if f4[k]["rate"] is not None
    }
    save_figure(
        plot_decay(
            t,
            d["z_T_norm"],
            estimates,
            title="Fig. 4: |z_T(t)|, logarithmic quantizer, delta_l = 0.01",
        ),
        folder / "fig4_decay",
    )
    rows = summary["table1"]["rows"]
    delta = [r["delta_u"] for r in rows]
    refs: dict[str, list[Any]] = {
        "paper Table 1": [r["paper_error"] for r in rows],
        f"radius bound: {VARIANT_LABELS['printed']}": [r["radius_printed"] for r in rows],
        f"radius bound: {VARIANT_LABELS['corrected']}": [r["radius_corrected"] for r in rows],
        "radius bound: corrected formulas, computed xi": [
            r["radius_corrected_computed_xi"] for r in rows
        ],
    }
    save_figure(
        plot_error_vs_delta(
            delta,
            [r["error"]["mean"] for r in rows],
            [r["error"]["q05"] for r in rows],
            [r["error"]["q95"] for r in rows],
            {k: _floats(v) for k, v in refs.items()},
            ylabel=summary["table1"]["definition"]["label"],
        ),
        folder / "table1_error",
    )
    rr = summary["rates"]["rows"]
    save_figure(
        plot_rates(
            [r["delta_l"] for r in rr],
            [r["measured_rate"]["mean"] for r in rr],
            {
                f"certified pi/lambda_max(P): {VARIANT_LABELS['printed']}": _floats(
                    [r["certified_rate_printed"] for r in rr]
                ),
                f"certified pi/(2 lambda_max(P)): {VARIANT_LABELS['corrected']}": _floats(
                    [r["certified_rate_corrected"] for r in rr]
                ),
                "certified pi/(2 lambda_max(P)): corrected formulas, computed xi": _floats(
                    [r["certified_rate_corrected_computed_xi"] for r in rr]
                ),
            },
        ),
        folder / "rates_delta_l",
    )


def _write_table1(path: Path, summary: dict[str, Any]) -> None:
    fields = [
        "delta_u",
        "paper_error",
        "error_mean",
        "error_std",
        "error_q05",
        "error_median",
        "error_q95",
        "runs",
        "radius_printed",
        "radius_corrected",
        "radius_corrected_computed_xi",
        "diverged",
    ]
    with path.open("w", newline="") as fh:
        w = csv.writer(fh)
        w.writerow(fields)
        for r in summary["table1"]["rows"]:
            e = r["error"]
            w.writerow(
                [
                    r["delta_u"],
                    r["paper_error"],
                    e["mean"],
                    e["std"],
                    e["q05"],
                    e["median"],
                    e["q95"],
                    e["n"],
                    r["radius_printed"],
                    r["radius_corrected"],
                    r["radius_corrected_computed_xi"],
                    r["diverged"],
                ]
            )


def build_report(summary: dict[str, Any]) -> Any:
    """The report document, built from ``summary`` alone (see :mod:`edgeagree.reprotext`)."""
    from .reprotext import build_document

    return build_document(summary)


def reproduce(
    out: str | Path,
    config: ReproduceConfig | None = None,
    *,
    force: bool = False,
    progress: Progress | None = None,
) -> dict[str, Any]:
    """Reproduce Sec. 4 of the paper into the folder ``out``; return the summary.

    Parameters
    ----------
    out : path
        Output folder; must not exist unless ``force``.
    config : ReproduceConfig, optional
        Defaults to the full reproduction; :meth:`ReproduceConfig.quick` for a short one.
    force : bool
        Replace an existing ``out`` (only once the new one is complete).
    progress : callable (step: str, fraction: float), optional
        Called as each step advances.

    Raises
    ------
    ConfigError
        If ``out`` exists and ``force`` is false, or is not a folder.
    """
    cfg = config or ReproduceConfig()
    out = check_output_folder(out, force)
    stage = Path(tempfile.mkdtemp(prefix=f".{out.name}.partial-", dir=out.parent))
    try:
        summary, series = compute_summary(cfg, progress)
        _write_outputs(stage, summary, series)
        if progress is not None:
            progress("report", 1.0)
        _swap_into_place(stage, out)
    except BaseException:
        shutil.rmtree(stage, ignore_errors=True)
        raise
    return summary


def check_output_folder(out: str | Path, force: bool = False) -> Path:
    """The output folder, if it may be written: new (in an existing folder), or ``force``.

    Raises
    ------
    ConfigError
        If ``out`` exists and ``force`` is false, is not a folder, or its parent is missing.
    """
    out = Path(out)
    if out.exists() and not force:
        raise ConfigError(
            f"{str(out)!r} exists; pass --force to replace it (or choose another folder)",
            field="out",
        )
    if out.exists() and not out.is_dir():
        raise ConfigError(f"{str(out)!r} exists and is not a folder", field="out")
    if not out.parent.is_dir():
        raise ConfigError(
            f"folder {str(out.parent)!r} does not exist; create it first", field="out"
        )
    return out


def _write_outputs(folder: Path, summary: dict[str, Any], series: dict[str, Any]) -> None:
    text = json.dumps(summary, indent=2, allow_nan=False)
    (folder / "summary.json").write_text(text + "\n")
    _write_table1(folder / "table1.csv", summary)
    _write_figures(folder, summary, series)
    doc = build_report(json.loads(text))
    (folder / "report.md").write_text(doc.to_markdown())
    (folder / "report.html").write_text(doc.to_html(folder))


def _swap_into_place(stage: Path, out: Path) -> None:
    if out.exists():
        old = out.with_name(f".{out.name}.old-{os.getpid()}")
        os.replace(out, old)
        os.replace(stage, out)
        shutil.rmtree(old, ignore_errors=True)
    else:
        os.replace(stage, out)
