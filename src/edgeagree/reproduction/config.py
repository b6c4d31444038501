"""The settings of a reproduction of Sec. 4 of the paper, validated once.

[ReproduceConfig][edgeagree.reproduction.ReproduceConfig] holds every setting of
[reproduce][edgeagree.reproduction.reproduce]; each field is checked by the named validators of
`edgeagree._validate` when the object is made, so a bad value fails at once, naming the field.
"""

from __future__ import annotations

from collections.abc import Callable
from dataclasses import asdict, dataclass
from typing import Any

from .._validate import nonnegative_int, positive_int, positive_number
from ..errors import ConfigError
from ..metrics import STEADY_STATE_DEFINITIONS

__all__ = ["QUANTITIES", "ReproduceConfig", "config_dict"]

#: The norms Table 1 may report: ``name -> (variable of the simulation result, label)``.
QUANTITIES = {
    "z": ("z_norm", "|z| = |[x_e; v_e]|"),
    "x_e": ("x_e_norm", "|x_e|"),
    "z_T": ("z_T_norm", "|z_T|"),
}

#: The progress callback: ``progress(step, fraction)``.
Progress = Callable[[str, float], None]


@dataclass(frozen=True)
class ReproduceConfig:
    """Settings of a reproduction; [quick][edgeagree.reproduction.config.ReproduceConfig.quick]
    gives
    the reduced one for tests and CI.

    Attributes
    ----------
    runs : int
        Monte-Carlo runs per ``delta_u`` for Table 1 (random initial states).
    seed : int
        Base seed: Monte-Carlo run ``r`` (Table 1, the rate sweep) has the seed ``seed + r``
        and draws its initial state by the one seeding rule,
        [initial_states][edgeagree.scenario.initial_states], so ``edgeagree simulate
        paper-uniform --seed S`` (with the same horizon and step) reruns the run of seed ``S``;
        the figures' single runs have the seed ``seed``.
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
        [edgeagree.metrics][edgeagree.metrics]). The others are reported beside it.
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
    conservatism : bool
        Also compute the conservatism map (the LMI certificate and the empirical boundary).
    workers : int
        Processes for the continuous-time Table 1 (``edgeagree reproduce`` uses the cores; 1
        runs in this process, and the result does not depend on it).
    events : bool
        Also compute Table 1 in the continuous-time limit and Figs. 2-3 with the event-driven
        Filippov engine (``simulation.method = "events"``).
    boundary_runs, boundary_t_end : int, float
        The conservatism map's empirical boundary: the largest ``delta_l`` for which every one
        of ``boundary_runs`` random starts converges (``|z_T|`` below ``1e-3`` of its start
        at ``boundary_t_end``), found by bisection.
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
    boundary_runs: int = 100
    boundary_t_end: float = 300.0
    events: bool = True
    conservatism: bool = True
    workers: int = 1

    def __post_init__(self) -> None:
        for name in (
            "runs",
            "rate_runs",
            "refinement_runs",
            "save_every",
            "figure_save_every",
            "boundary_runs",
            "workers",
        ):
            positive_int(name, getattr(self, name))
        if any(not (isinstance(f, int) and f >= 2) for f in self.refinement_factors):
            raise ConfigError(
                f"expected integers >= 2, got {self.refinement_factors}", field="refinement_factors"
            )
        nonnegative_int("seed", self.seed)
        for name in ("events", "conservatism"):
            if not isinstance(getattr(self, name), bool):
                raise ConfigError(
                    f"expected true or false, got {getattr(self, name)!r}", field=name
                )
        for name in ("t_end", "table1_t_end", "dt", "boundary_t_end"):
            positive_number(name, getattr(self, name))
        if self.t_end < 10 * self.dt:
            raise ConfigError(f"expected t_end >= 10 dt, got {self.t_end}", field="t_end")
        self._check_choices()
        self._check_steps()

    def _check_choices(self) -> None:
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

    def _check_steps(self) -> None:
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
            "boundary_runs": 8,
            "boundary_t_end": 100.0,
        }
        base.update(overrides)
        return cls(**base)


def config_dict(cfg: ReproduceConfig) -> dict[str, Any]:
    """``cfg`` as JSON-ready data (tuples as lists), as ``summary.json`` records it."""
    return {k: list(v) if isinstance(v, tuple) else v for k, v in asdict(cfg).items()}
