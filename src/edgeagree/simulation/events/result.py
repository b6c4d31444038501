"""The result of an event-driven run: states at the save times and the event log."""

from __future__ import annotations

from dataclasses import dataclass, field

import numpy as np
from numpy.typing import NDArray

__all__ = ["EVENT_DTYPE", "EVENT_KINDS", "STATUSES", "EventRun"]

#: Kinds of logged events.
EVENT_KINDS = ("crossing", "slide_start", "slide_end", "kink", "sample")

#: Possible values of [EventRun.status][edgeagree.simulation.events.result.EventRun].
STATUSES = ("ok", "zeno", "diverged", "interrupted")

#: Columns of the event log: time, edge (0-based, -1 for kinks and samples), component
#: (-1 for samples), variable (``"x"``, ``"v"``, or ``""``; for kinks the agent is in ``edge``
#: and the variable is ``"a"``), kind (one of ``EVENT_KINDS``) and where: the value of the
#: surface (the cell boundary crossed or slid on; the kink ``v_1 = +-1``; NaN for samples).
EVENT_DTYPE = np.dtype(
    [
        ("time", "f8"),
        ("edge", "i8"),
        ("component", "i8"),
        ("variable", "U1"),
        ("kind", "U11"),
        ("where", "f8"),
    ]
)


@dataclass(frozen=True, eq=False)
class EventRun:
    """One run of the event-driven Filippov engine.

    Attributes
    ----------
    t : (S,) ndarray of float64
        The requested save times.
    x, v : (S, N, dim) ndarray of float64
        Node states at ``t`` (NaN after ``stop_time`` if the run stopped early).
    qx, qv : (S, L, dim) ndarray of float64
        The quantized measurements ``Q(x_e)``, ``Q(v_e)`` in force just after each save time
        (Filippov equivalent values on sliding channels; NaN after a stop).
    status : str
        ``"ok"``, ``"zeno"``, ``"diverged"`` or ``"interrupted"``.
    stop_time : float
        Where the run ended (``t[-1]`` when ``status == "ok"``).
    message : str
        Why it stopped, empty when ``"ok"``.
    events : (M,) structured ndarray of ``EVENT_DTYPE``
        The event log in time order.
    counts : dict of str to int
        Number of events of each kind in ``EVENT_KINDS``.
    sliding_fraction : float
        Fraction of ``[0, stop_time]`` with at least one channel sliding.
    channel_sliding : (L, dim) ndarray of float64
        Fraction of ``[0, stop_time]`` that each velocity channel ``v_e[k, c]`` slides.
    steps : int
        Propagation steps taken (events and save/sample stops included).
    """

    t: NDArray[np.float64]
    x: NDArray[np.float64]
    v: NDArray[np.float64]
    qx: NDArray[np.float64]
    qv: NDArray[np.float64]
    status: str
    stop_time: float
    message: str
    events: NDArray[np.void]
    counts: dict[str, int] = field(default_factory=dict)
    sliding_fraction: float = 0.0
    channel_sliding: NDArray[np.float64] = field(default_factory=lambda: np.zeros((0, 0)))
    steps: int = 0

    @property
    def ok(self) -> bool:
        """True when the run reached the last save time."""
        return self.status == "ok"

    @property
    def n_events(self) -> int:
        """Number of logged events (samples included)."""
        return int(self.events.shape[0])

    def x_e_norm(self, tails: NDArray[np.int64], heads: NDArray[np.int64]) -> NDArray[np.float64]:
        """``|x_e|`` at the save times: the Euclidean norm of all ``x_tail - x_head``, (S,)."""
        xe = self.x[:, tails, :] - self.x[:, heads, :]
        return np.sqrt(np.sum(xe**2, axis=(1, 2)))
