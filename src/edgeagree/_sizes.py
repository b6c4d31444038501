"""Size estimates made before anything is allocated: steps, saved samples and bytes of a run.

A run of ``n_steps = floor(t_end / dt)`` steps keeps ``S = ceil(n_steps / save_every) + 1``
samples per run. Building its dataset holds, in float64, the node states ``x, v`` (``(S, B,
N, dim)`` each), the edge states ``x_e, v_e`` (``(S, B, L, dim)`` each), the spanning-tree
states ``z_T``, the disagreement ``[x - 1 xbar; v - 1 vbar]`` and the temporaries of their
norms: at its peak about ``8 S B dim (9 N + 3 L)`` bytes (`RunSize.of`, measured with
``tracemalloc`` in ``tests/test_hardening.py``). `check_run_size` refuses a
run whose estimate exceeds the limit (``simulation.max_bytes``, default
`DEFAULT_MAX_BYTES`) with the estimate, the limit and the
ways to change it. The checks use Python integers, so no horizon overflows them.
"""

from __future__ import annotations

import math
from dataclasses import dataclass

from .errors import TooLargeError

__all__ = [
    "DEFAULT_MAX_BYTES",
    "MAX_STEPS",
    "RunSize",
    "check_event_size",
    "check_run_size",
    "event_bytes",
    "format_bytes",
    "is_whole",
    "whole_steps",
]

#: Default limit on the estimated memory of one simulation call (4 GiB).
DEFAULT_MAX_BYTES = 4 * 2**30

#: The kernels count steps in int64; a horizon of more steps is refused whatever the memory.
MAX_STEPS = 2**62


@dataclass(frozen=True)
class RunSize:
    """The estimate of one simulation call.

    Attributes
    ----------
    n_steps, n_saved, n_bytes : int
        Steps integrated, samples kept per run, bytes of the result (all runs).
    """

    n_steps: int
    n_saved: int
    n_bytes: int

    @classmethod
    def of(
        cls, n_steps: int, save_every: int, nodes: int, edges: int, dim: int, runs: int = 1
    ) -> RunSize:
        """The estimate for ``runs`` runs of ``n_steps`` steps on ``nodes`` agents of ``dim``
        components and ``edges`` edges, keeping every ``save_every``-th step and the last:
        the peak while the dataset is built, ``8 S B dim (9 N + 3 L)`` bytes (the module
        docstring; the former ``32 S B dim (N + L)`` fell a third short where ``L`` is about
        ``N``)."""
        n_saved = -(-n_steps // save_every) + 1
        return cls(n_steps, n_saved, 8 * n_saved * runs * dim * (9 * nodes + 3 * edges))


def format_bytes(n: float) -> str:
    """``1.5 GiB``, ``12 KiB`` ... (binary units)."""
    for unit in ("B", "KiB", "MiB", "GiB", "TiB", "PiB", "EiB"):
        if abs(n) < 1024 or unit == "EiB":
            return f"{n:.3g} {unit}" if unit != "B" else f"{int(n)} B"
        n /= 1024
    return f"{n:.3g} EiB"  # pragma: no cover


def check_run_size(
    size: RunSize, max_bytes: float | None, *, what: str = "the run", raise_with: str
) -> RunSize:
    """Refuse ``size`` if it exceeds ``max_bytes`` (``None``: the default) or
    `MAX_STEPS`.

    Parameters
    ----------
    size : RunSize
    max_bytes : float or None
    what : str
        What is estimated, in the message (``"the run"``, ``"a chunk of 64 runs"``).
    raise_with : str
        How to raise the limit, in the message (``"simulation.max_bytes"``, ``"--max-bytes"``).

    Raises
    ------
    TooLargeError
        (a `MemoryError`) naming the estimate, the limit and the fixes.
    """
    limit = DEFAULT_MAX_BYTES if max_bytes is None else max_bytes
    if size.n_steps > MAX_STEPS:
        raise TooLargeError(
            f"{what} has {size.n_steps:.3g} steps, more than the {MAX_STEPS:.3g} the kernels "
            "can count; shorten the horizon (simulation.t_end) or lengthen the step "
            "(simulation.dt)"
        )
    if size.n_bytes > limit:
        raise TooLargeError(
            f"{what} would need about {format_bytes(size.n_bytes)} ({size.n_steps:.4g} steps, "
            f"{size.n_saved:.4g} saved samples per run), more than the limit of "
            f"{format_bytes(limit)}; save less often (simulation.save_every), shorten the "
            f"horizon (simulation.t_end), or raise the limit ({raise_with})"
        )
    return size


def is_whole(ratio: float) -> bool:
    """Whether ``ratio`` (a length over ``dt``) is a whole number up to a relative ``1e-9``
    (decimal inputs: ``0.3 / 0.1`` is ``2.9999999999999996``)."""
    return abs(ratio - round(ratio)) <= 1e-9 * max(1.0, ratio)


def whole_steps(t_end: float, dt: float) -> int:
    """``t_end / dt`` as a whole number of steps (with a relative slack of ``1e-9`` for
    decimal inputs, ``0.3 / 0.1``); ``ValueError`` (its message names no field: the caller
    adds it) where the horizon is not a whole number of steps. A fixed-step run would end
    at ``floor(t_end / dt) dt``, short of the ``t_end`` asked for, without a word."""
    ratio = t_end / dt
    n = math.floor(ratio + 1e-9)
    if not is_whole(ratio):
        raise ValueError(
            f"expected a whole number of steps of dt = {dt:g}, got t_end = {t_end:g} "
            f"({ratio:.6g} steps: the run would end at {n * dt:.6g}); give t_end = "
            f"{n * dt:.6g} or {(n + 1) * dt:.6g}, or a dt that divides it"
        )
    return n


def event_bytes(nodes: int, edges: int, dim: int) -> int:
    """The dense matrices the event engine holds for one run: ``8 (2 n^2 + 5 m n)`` bytes with
    ``n = 2 nodes dim`` states and ``m = 2 edges dim`` channels (see the module docstring)."""
    n, m = 2 * nodes * dim, 2 * edges * dim
    return 8 * (2 * n * n + 5 * m * n)


def check_event_size(
    nodes: int, edges: int, dim: int, max_bytes: float | None, *, processes: int = 1,
    raise_with: str,
) -> int:  # fmt: skip
    """Refuse an event-engine run whose dense matrices (`event_bytes`, times the
    ``processes`` that each hold one run) exceed ``max_bytes`` (``None``: the default).

    Returns
    -------
    int
        The estimate in bytes.

    Raises
    ------
    TooLargeError
        (a `MemoryError`) naming the graph's size, the estimate, the limit and the fixes.
    """
    limit = DEFAULT_MAX_BYTES if max_bytes is None else max_bytes
    need = processes * event_bytes(nodes, edges, dim)
    if need > limit:
        n, m = 2 * nodes * dim, 2 * edges * dim
        each = f" in each of {processes} processes (simulation.workers)" if processes > 1 else ""
        raise TooLargeError(
            f"the event engine (method = 'events') holds the loop as dense matrices: "
            f"{nodes} agents, {edges} edges and dim = {dim} give n = {n} states and m = {m} "
            f"channels, about {format_bytes(need)} (8 (2 n^2 + 5 m n) bytes{each}), more than "
            f"the limit of {format_bytes(limit)}; use the fixed-step engine (--method rk4, "
            f"simulation.method = 'rk4'), a smaller graph, or raise the limit ({raise_with})"
        )
    return need
