"""Event-driven Filippov engine for the quantized closed loop, Eq. (dyn1) of the paper.

* `cells` - quantizer cells as switching geometry;
* `system` - the loop as a piecewise-affine system in one stacked state;
* `engine` - exact propagation, event location, Filippov sliding;
* `result` - the [EventRun][edgeagree.simulation.events.result.EventRun] result.

The engine behind the simulation interface (``simulation.method = "events"``) is
[EventEngine][edgeagree.simulation.events.adapter.EventEngine].
"""

from __future__ import annotations

from .adapter import STATUS_CODES, EventEngine
from .cells import CellGrid
from .engine import integrate_events, integrate_events_batch
from .result import EVENT_DTYPE, EVENT_KINDS, STATUSES, EventRun

__all__ = [
    "EVENT_DTYPE",
    "EVENT_KINDS",
    "STATUSES",
    "STATUS_CODES",
    "CellGrid",
    "EventEngine",
    "EventRun",
    "integrate_events",
    "integrate_events_batch",
]
