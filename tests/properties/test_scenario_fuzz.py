"""Issue 12: random scenario documents give a result or a clean refusal, never a traceback.

Hypothesis writes scenario TOML files whose fields are drawn from valid values and from the
values users get wrong (strings for numbers, booleans, NaN, inf, 0, negatives, 1e300, 10^23,
unknown names, ragged lists). Each file goes through the real command line
(``edgeagree.cli.main``, in process so that many documents fit in a short test): the
command either succeeds or exits with status 2 and one line on stderr, within a time bound,
and the process's peak resident memory stays under a bound (a refused size estimate never
allocates).
"""

from __future__ import annotations

import contextlib
import io
import math
import resource
import tempfile
import time
from pathlib import Path
from typing import Any

import pytest
from hypothesis import HealthCheck, event, given, settings
from hypothesis import strategies as st

from edgeagree.cli import main

#: Seconds one command may take (a tiny horizon is integrated in milliseconds; the first
#: call may compile the kernels).
TIME_BOUND = 120.0
#: Peak resident memory of the test process (``ru_maxrss``, KiB on Linux).
MEMORY_BOUND_KIB = 3 * 2**20

BAD = st.sampled_from(
    ["1.0", "abc", True, False, 0, -1, -1e-3, 1e300, -1e300, math.nan, math.inf, 10**23, [], [1]]
)


def _maybe(good: st.SearchStrategy[Any]) -> st.SearchStrategy[Any]:
    """Mostly a good value, sometimes one users get wrong."""
    return st.one_of(good, good, good, good, good, good, good, BAD)


EDGES = st.one_of(
    st.just([[1, 2], [2, 3], [3, 1]]),
    st.just([[1, 2], [2, 3], [3, 4], [4, 1], [1, 3]]),
    st.just([[1, 2], [2, 3], [3, 1]]),
    st.just([[1, 2], [2, 3], [3, 4], [4, 1], [1, 3]]),
    st.lists(st.lists(st.integers(0, 4), min_size=2, max_size=2), min_size=1, max_size=6),
    st.just([[1, 1]]),
    st.just([["a", "b"], ["b", "a"]]),
    st.just([[99999999999999999999, 1], [1, 99999999999999999999]]),
)

SECTIONS: dict[str, dict[str, st.SearchStrategy[Any]]] = {
    "agents": {
        "dim": _maybe(st.integers(1, 3)),
        "model": st.sampled_from(
            ["chua", "double-integrator", "linear"] * 4 + ["nope", "os:getcwd", "nosuchmodule:f"]
        ),
    },
    "protocol": {"sigma": _maybe(st.floats(0.5, 3.0)), "alpha": _maybe(st.floats(0.1, 4))},
    "quantizer": {
        "kind": st.sampled_from(["uniform", "midtread", "logarithmic", "none"] * 3 + ["bogus"]),
        "delta": _maybe(st.floats(1e-3, 2.0)),
    },
    "initial": {
        "low": _maybe(st.floats(-5, 0)),
        "high": _maybe(st.floats(0.1, 5)),
        "seed": _maybe(st.integers(0, 2**32)),
    },
    "simulation": {
        "t_end": _maybe(st.floats(0.01, 0.5)),
        "dt": _maybe(st.floats(1e-3, 0.05)),
        "method": st.sampled_from(["rk4", "euler", "heun"] * 3 + ["leapfrog"]),
        "save_every": _maybe(st.integers(1, 50)),
        "max_state": _maybe(st.floats(1.0, 1e9)),
        "sample_period": _maybe(st.sampled_from([0.01, 0.02, 0.05, 0.013])),
    },
}


@st.composite
def documents(draw: st.DrawFn) -> dict[str, Any]:
    doc: dict[str, Any] = {"graph": {"edges": draw(EDGES)}, "simulation": {"t_end": 0.2}}
    if draw(st.booleans()):
        n = len(doc["graph"]["edges"]) + draw(st.sampled_from([0] * 9 + [1]))
        doc["graph"]["weights"] = draw(
            st.lists(_maybe(st.floats(0.1, 2.0)), min_size=n, max_size=n)
        )
    for section, fields in SECTIONS.items():
        chosen = draw(st.lists(st.sampled_from(sorted(fields)), unique=True, max_size=3))
        if chosen:
            doc[section] = {**doc.get(section, {}), **{f: draw(fields[f]) for f in chosen}}
    if draw(st.sampled_from([False] * 9 + [True])):
        doc["simulation"] = {**doc.get("simulation", {}), "unknown_key": 1}
    return doc


def toml_value(v: Any) -> str:
    if isinstance(v, bool):
        return "true" if v else "false"
    if isinstance(v, str):
        return '"' + v.replace("\\", "\\\\").replace('"', '\\"') + '"'
    if isinstance(v, float):
        return "nan" if math.isnan(v) else ("inf" if v == math.inf else
                                            "-inf" if v == -math.inf else repr(v))  # fmt: skip
    if isinstance(v, list):
        return "[" + ", ".join(toml_value(x) for x in v) + "]"
    return str(v)


def to_toml(doc: dict[str, Any]) -> str:
    return "".join(
        f"[{name}]\n" + "".join(f"{k} = {toml_value(v)}\n" for k, v in table.items())
        for name, table in doc.items()
    )


def run_cli(argv: list[str]) -> tuple[int, str, float, int]:
    """``main(argv)`` in process: status, stderr, seconds, peak resident KiB so far."""
    err, out = io.StringIO(), io.StringIO()
    start = time.perf_counter()
    with contextlib.redirect_stderr(err), contextlib.redirect_stdout(out):
        code = main(argv)
    seconds = time.perf_counter() - start
    return code, err.getvalue(), seconds, resource.getrusage(resource.RUSAGE_SELF).ru_maxrss


@pytest.mark.slow
@settings(max_examples=40, deadline=None, suppress_health_check=[HealthCheck.too_slow])
@given(doc=documents(), command=st.sampled_from(["simulate", "graph"]))
def test_random_scenarios_give_a_result_or_one_line(doc: dict[str, Any], command: str) -> None:
    with tempfile.TemporaryDirectory() as tmp:
        path = Path(tmp) / "fuzz.toml"
        path.write_text(to_toml(doc))
        argv = [command, str(path)]
        argv += (
            ["--out", str(Path(tmp) / "r.nc"), "--no-progress"]
            if command == "simulate"
            else ["--json"]
        )
        code, err, seconds, peak = run_cli(argv)
    assert code in (0, 2), (code, err, doc)
    event("result" if code == 0 else "refused")
    if code == 2:
        lines = err.strip().splitlines()
        assert len(lines) == 1 and lines[0].startswith("edgeagree: error: "), (err, doc)
        assert "Traceback" not in err
    assert seconds < TIME_BOUND, (seconds, doc)
    assert peak < MEMORY_BOUND_KIB, (peak, doc)
