"""The engine interface: what every way of integrating Eq. (dyn1) takes and returns.

An engine turns a [Problem][edgeagree.simulation.problem.Problem], the ``(B, N, dim)`` initial
states and the per-run [Gains][edgeagree.simulation.problem.Gains] into a
[RawRun][edgeagree.simulation.engine.RawRun]: the states at the problem's save times (which do
not depend on the engine) and how each run ended. The dataset is built from it by
[edgeagree.simulation.result][], the same for every engine.

Engines are found by ``simulation.method`` through
[engine_for][edgeagree.simulation.engine.engine_for]: a fixed-step tableau name (``"euler"``,
``"heun"``, ``"rk4"``: the fixed-step engine) or the name of a registered engine
(``ENGINES``). To add one, subclass [Engine][edgeagree.simulation.engine.Engine] and register
an instance in ``ENGINES``. An engine whose module is heavy to import (the event engine pulls in
``scipy.integrate``) is named in ``LAZY_ENGINES`` instead and imported on first use.
"""

from __future__ import annotations

import importlib
from collections.abc import Callable, Mapping
from dataclasses import dataclass, field
from typing import Any, ClassVar

import numpy as np
from numpy.typing import NDArray

from ..errors import UnknownChoiceError
from ..integrators import METHODS
from .problem import Gains, Problem

__all__ = ["ENGINES", "LAZY_ENGINES", "Engine", "RawRun", "engine_for", "method_names"]

Array = NDArray[np.float64]
Progress = Callable[[float], None] | None


@dataclass(frozen=True, eq=False)
class RawRun:
    """What an engine returns for a batch of ``B`` runs saved at ``S`` times.

    Attributes
    ----------
    x, v : (S, B, N, dim) ndarray of float
        States at [Problem.save_times][edgeagree.simulation.problem.Problem.save_times]; NaN
        after a run stopped.
    status : (B,) ndarray of int
        0 finished; otherwise a code of ``STOP_REASONS`` (diverged) or of the engine.
    stop_time : (B,) ndarray of float
        When a run stopped (NaN if it finished).
    stop_agent : (B,) ndarray of int
        The agent (position) that stopped it, ``-1`` if none.
    last_index : (B,) ndarray of int
        The last saved index that holds a state of the run: the last index for a finished
        run; for a stopped one the last saved time before the stop (the fixed-step kernels
        save no state of the step they stop at, the state that left the bounds), at or
        before it for the event engine (whose stop time is that of its last accepted state).
    extra : mapping of str to (dims, values, attrs)
        Per-run variables the engine adds to the dataset: ``values`` ``(B, ...)``, ``dims``
        the names of the axes after the run axis (``()`` for one number per run).
    tables : mapping of str to (dims, values, attrs)
        Variables added as they are (an event log along its own dimension).
    stop_messages : tuple of str, optional
        Per run, why it stopped, in the engine's words (``""`` if it finished); default: the
        text of its status code.
    """

    x: Array
    v: Array
    status: NDArray[np.int64]
    stop_time: Array
    stop_agent: NDArray[np.int64]
    last_index: NDArray[np.int64]
    extra: Mapping[str, tuple[tuple[str, ...], Any, Mapping[str, Any]]] = field(
        default_factory=dict
    )
    tables: Mapping[str, tuple[tuple[str, ...], Any, Mapping[str, Any]]] = field(
        default_factory=dict
    )
    stop_messages: tuple[str, ...] | None = None


class Engine:
    """Base of the engines. Subclasses set ``name`` and implement ``run``."""

    name: str = ""
    #: The ``status`` codes (other than 0 and the divergence codes) this engine reports.
    status_names: ClassVar[Mapping[int, str]] = {}

    def run(
        self, problem: Problem, X: Array, V: Array, gains: Gains, progress: Progress = None
    ) -> RawRun:
        """Integrate the ``(B, N, dim)`` initial states ``X``, ``V``."""
        raise NotImplementedError

    def attrs(self, problem: Problem) -> dict[str, Any]:
        """Dataset attributes that describe how this engine integrated ``problem``."""
        return {}

    def check_size(
        self, nodes: int, edges: int, dim: int, processes: int, max_bytes: float | None
    ) -> None:
        """Refuse, before anything is allocated, a graph whose working memory in this engine
        exceeds ``max_bytes`` (``None``: the default limit of ``edgeagree._sizes``), with
        ``processes`` runs held at once. The base checks nothing: the result's own size is
        estimated by the caller for every engine.

        Raises
        ------
        TooLargeError
        """


#: The registered engines by name (the fixed-step engine is found by its tableau names).
ENGINES: dict[str, Engine] = {}

#: Engines registered by their module when first asked for: name -> the module that registers
#: it in ``ENGINES`` (``edgeagree simulate`` of a fixed-step run does not import scipy.integrate).
LAZY_ENGINES: dict[str, str] = {"events": "edgeagree.simulation.events.adapter"}


def method_names() -> list[str]:
    """Every valid ``simulation.method``: the tableaux and the registered engines."""
    return sorted({*METHODS, *LAZY_ENGINES, *(k for k in ENGINES if k != "fixed-step")})


def engine_for(method: str) -> Engine:
    """The engine that integrates with ``simulation.method = method``."""
    if method in METHODS:
        return ENGINES["fixed-step"]
    if method in LAZY_ENGINES and method not in ENGINES:
        importlib.import_module(LAZY_ENGINES[method])  # registers it
    if method in ENGINES and method != "fixed-step":
        return ENGINES[method]
    raise UnknownChoiceError(
        f"unknown integration method {method!r}; valid methods are {', '.join(method_names())}",
        field="simulation.method",
    )
