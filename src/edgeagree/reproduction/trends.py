"""The paper's qualitative claims checked on the data of a reproduction (step 6).

Whether Table 1 has settled and how far it is from the paper's row
([table1_checks][edgeagree.reproduction.trends.table1_checks]), and whether the error and the
rates move with the quantizer's step as Sec. 4 says
([trends][edgeagree.reproduction.trends.trends]). Pure functions of the summary's numbers.
"""

from __future__ import annotations

import math
from collections.abc import Sequence
from typing import Any

import numpy as np

__all__ = ["STEADY_TOL", "TREND_TOL", "table1_checks", "trend", "trends"]


#: Relative change of the mean |z| between the last two checkpoints under which Table 1 counts
#: as settled.
STEADY_TOL = 0.2


def table1_checks(rows: list[dict[str, Any]]) -> dict[str, Any]:
    """Whether Table 1 has settled, and how far each step's errors are from the paper's row.

    ``settled``: the mean ``|z|`` changed by less than
    [STEADY_TOL][edgeagree.reproduction.trends.STEADY_TOL] (relative) between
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


#: Relative change of a measured rate below which a trend is "within noise".
TREND_TOL = 0.005


def trend(values: Sequence[float | None], tol: float = TREND_TOL) -> dict[str, Any]:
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


def trends(table1: dict[str, Any], rates: dict[str, Any]) -> dict[str, Any]:
    """The trends of Sec. 4: the error grows with ``delta_u`` and goes to zero with it, the
    radius bound grows with it, the measured rate falls with ``delta_l``."""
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
        "rate_decreases_with_delta_l_all": trend([r["measured_rate"]["mean"] for r in rr]),
        "rate_decreases_with_delta_l_certified_range": trend(
            [r["measured_rate"]["mean"] for r in certified]
        ),
        "certified_delta_l": [r["delta_l"] for r in certified],
        "measured_rate_over_certified_min": float(min(ratios)) if ratios else None,
    }
