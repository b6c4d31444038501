"""The Lipschitz constants ``(xi_1, xi_2)`` of Assumption 1: given, computed or estimated.

A scenario may give constants (``agents.lipschitz``, e.g. the published ones of Sec. 4); its
agent model may compute them exactly (Chua's circuit) or only estimate them by sampling
difference quotients (a lower bound, not a proof). [scenario_xi][edgeagree.theory.scenario_xi]
decides which constants each certificate uses and says where they came from.
"""

from __future__ import annotations

from dataclasses import dataclass
from typing import Any

from ..errors import ConfigError
from ..scenario import Scenario
from .inputs import validate_xi

__all__ = ["ESTIMATED", "ScenarioXi", "model_lipschitz", "scenario_xi"]

#: ``xi_source`` of Lipschitz constants obtained by sampling (a lower bound, not a proof).
ESTIMATED = "estimated"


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


def scenario_xi(sc: Scenario) -> ScenarioXi:
    """The Lipschitz constants of a scenario for the printed and the corrected certificates.

    ``agents.lipschitz``, when given, is used by the printed certificate; the corrected one
    uses the model's constants when they are computed exactly (e.g. Chua's,
    [the errata](https://edgeagree.readthedocs.io/errata/) E6),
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
