"""Event-driven Filippov engine for the quantized closed loop, Eq. (dyn1) of the paper.

* ``edgeagree.events.cells`` - quantizer cells as switching geometry;
* ``edgeagree.events.hysteresis`` - the hysteretic quantizer and its stateful numpy map;
* ``edgeagree.events.system`` - the loop as a piecewise-affine system in one stacked state;
* ``edgeagree.events.engine`` - exact propagation, event location, Filippov sliding;
* ``edgeagree.events.result`` - the [EventRun][edgeagree.events.result.EventRun] result.
"""

from __future__ import annotations

from .cells import CellGrid
from .engine import integrate_events, integrate_events_batch
from .hysteresis import HystereticQuantizer, hysteretic_update, make_hysteretic
from .result import EVENT_DTYPE, EVENT_KINDS, STATUSES, EventRun

__all__ = [
    "EVENT_DTYPE",
    "EVENT_KINDS",
    "STATUSES",
    "CellGrid",
    "EventRun",
    "HystereticQuantizer",
    "hysteretic_update",
    "integrate_events",
    "integrate_events_batch",
    "make_hysteretic",
]
