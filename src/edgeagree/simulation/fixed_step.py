"""The fixed-step engine: an explicit Runge-Kutta tableau on the compiled kernels.

The quantized vector field jumps where a measured difference crosses a cell boundary. A fixed
step integrates the field *as sampled by the stages*: between switches the method keeps its
order, across a switch the local error is ``O(dt)``, and where the exact solution would slide
along a switching surface the numerical one chatters with amplitude ``O(dt)``. The trajectory
is therefore the one of a digital implementation that measures at the stage times, not the
Filippov solution (the ``"events"`` engine computes that one);
[step_refinement_check][edgeagree.simulation.step_refinement_check] reruns at ``dt/2`` and
reports how much the quantities of interest moved.

Three drivers, chosen per call: user models (numpy ``f``, compiled coupling), one run with a
chain tableau (only a nonzero sub-diagonal: the CSR kernels, threaded over nodes from
``CSR_MIN_NODES`` agents on), and batches and other single runs (the batch kernel, threads
over blocks of runs). Sampled-data mode (``sample_period = h``): each agent
measures and quantizes at ``t = m h`` and holds ``u_i`` until the next sample.
"""

from __future__ import annotations

import math
import time
from collections.abc import Callable
from typing import Any

import numba
import numpy as np
from numpy.typing import NDArray

from .. import kernels
from ..errors import ConfigError
from ..integrators import ButcherTableau
from ..kernels import logcells
from ..quantizers import QUANTIZER_CODES
from .engine import ENGINES, Engine, Progress, RawRun
from .problem import Gains, Problem

__all__ = ["CSR_MIN_NODES", "FixedStepEngine"]

Array = NDArray[np.float64]

#: Single runs on graphs with at least this many agents split each stage over the threads
#: (measured on 2 cores, random digraphs with 2 edges per agent, one chunk per thread at
#: least: the threaded step breaks even with the serial loop at 300-600 agents for the uniform
#: quantizer and is 1.6-1.8x faster from 2,000; for the logarithmic one it is faster from 100,
#: 2.3-2.7x from 600).
CSR_MIN_NODES = 500

#: Runs per thread task of the batch kernel, at most (`batch_blocks`).
BATCH_BLOCK = 64

#: Wall-clock length aimed at for one call of a compiled kernel. A kernel call cannot be
#: interrupted (Python handles Ctrl-C and SIGTERM between calls only), so the horizon is cut
#: into time slices of about this duration whether or not a progress bar is shown: Ctrl-C
#: stops a run within about a second.
SLICE_SECONDS = 0.25


class FixedStepEngine(Engine):
    """Explicit Runge-Kutta with a fixed step ``dt`` (``simulation.method`` a tableau name)."""

    name = "fixed-step"

    def run(
        self, problem: Problem, X: Array, V: Array, gains: Gains, progress: Progress = None
    ) -> RawRun:
        """Integrate with the problem's tableau and step on the compiled kernels."""
        al = np.ascontiguousarray(gains.alpha)
        be = np.ascontiguousarray(gains.beta)
        de = np.ascontiguousarray(gains.delta)
        et = gains.of_quantizers("eta")
        xs, vs, status, stop_step, stop_agent, _ = _integrate(
            problem, X, V, al, be, de, progress, et
        )
        # the kernels save no state of the step a run stops at (it is out of bounds): its
        # last state is that of the last saved step before it
        steps = problem.save_steps()
        stopped_at = np.searchsorted(steps, stop_step, "left") - 1
        last = np.where(status == 0, len(steps) - 1, stopped_at).astype(np.int64)
        stop_time = np.where(status != 0, stop_step * problem.dt, np.nan)
        return RawRun(xs, vs, status, stop_time, stop_agent, last)

    def attrs(self, problem: Problem) -> dict[str, Any]:
        """The tableau and the step."""
        return {"method": _tableau(problem).name, "dt": problem.dt}


ENGINES["fixed-step"] = FixedStepEngine()


def _tableau(p: Problem) -> ButcherTableau:
    assert p.tableau is not None, "the fixed-step engine needs a tableau"
    return p.tableau


def batch_blocks(B: int, threads: int) -> int:
    """How many blocks the batch kernel cuts ``B`` runs into for ``threads`` threads: a
    multiple of the threads, of about `BATCH_BLOCK` runs at most (`kernels.batch.block_start`
    moves their starts to multiples of 8), so that every thread gets as many runs, within 8
    (16 blocks of 56-64 for 1,000 runs on 2 threads: 504 and 496 runs, where blocks of 64
    gave 512 and 488), and no more blocks than runs.

    >>> batch_blocks(1000, 2), batch_blocks(100, 16), batch_blocks(3, 2)
    (16, 16, 2)
    """
    return max(1, min(B, threads * -(-B // (threads * BATCH_BLOCK))))


def _is_chain(tab: ButcherTableau) -> bool:
    """Whether the CSR kernels take ``tab``: only a sub-diagonal, every entry of it nonzero
    (`edgeagree.kernels.chain_tableau`, the batch kernel's own test). A zero there goes to
    the batch kernel's general path, which skips zero ``a_ij``, even for one run, so that a
    single run and its member of a batch agree bit for bit."""
    return bool(kernels.chain_tableau(tab.a))


def _integrate(
    p: Problem,
    X: Array,
    V: Array,
    al: Array,
    be: Array,
    de: Array,
    progress: Callable[[float], None] | None,
    et: Array | None = None,
) -> tuple[Array, Array, NDArray[np.int64], NDArray[np.int64], NDArray[np.int64], int]:
    """Run the kernels. ``X``, ``V`` are (B, N, dim). Returns saved (S, B, N, dim) and status."""
    B, N, dim = X.shape
    S = p.n_steps // p.save_every + 1 + (1 if p.n_steps % p.save_every else 0)
    status = np.zeros(B, dtype=np.int64)
    stop_step = np.full(B, -1, dtype=np.int64)
    stop_agent = np.full(B, -1, dtype=np.int64)
    g, qcode, tab = p.graph, QUANTIZER_CODES[p.kind], _tableau(p)
    if not p.model.compiled or p.kind == "hysteretic":
        et = np.zeros(B) if et is None else et
        return _integrate_numpy(p, X, V, al, be, de, S, status, stop_step, stop_agent, et)
    if B == 1 and p.sample_steps == 0 and _is_chain(tab):
        return _integrate_csr(p, X, V, al, be, de, S, status, stop_step, stop_agent, progress)
    out_x = np.full((S, N, dim, B), np.nan)
    out_v = np.full((S, N, dim, B), np.nan)
    X0 = np.moveaxis(X, 0, -1).copy(order="C")  # the kernel overwrites it: never the caller's
    V0 = np.moveaxis(V, 0, -1).copy(order="C")
    nblocks = batch_blocks(B, numba.get_num_threads())
    slices = _TimeSlices(p)
    nq = logcells.evaluations(g.tails.size, dim, tab.b.size * p.n_steps)  # per run
    cells = logcells.batch_cells(de, nq) if qcode == 3 else logcells.NO_CELLS
    done, s0 = 0, 0
    while done < p.n_steps:
        n = min(slices.next(), p.n_steps - done)
        n_saved = n // p.save_every + (1 if n % p.save_every else 0) + (1 if done == 0 else 0)
        ox, ov = out_x[s0 : s0 + n_saved], out_v[s0 : s0 + n_saved]
        before = status.copy()
        kernels.integrate_batch(
            X0,
            V0,
            g.tails,
            g.heads,
            g.weights,
            al,
            be,
            de,
            qcode,
            p.model.code,
            p.model.param_vector,
            tab.a,
            tab.b,
            p.dt,
            n,
            p.save_every,
            p.sample_steps,
            p.max_state,
            nblocks,
            ox,
            ov,
            status,
            stop_step,
            stop_agent,
            1 if done else 0,
            cells,
        )
        stop_step[(status != 0) & (before == 0)] += done  # the kernel counts from the chunk
        slices.done(n)
        done += n
        s0 += n_saved
        if progress is not None:
            progress(done / p.n_steps)
    return (
        np.moveaxis(out_x, -1, 1),
        np.moveaxis(out_v, -1, 1),
        status,
        stop_step,
        stop_agent,
        S,
    )


class _TimeSlices:
    """Chunk lengths, in steps, of about ``SLICE_SECONDS`` each: a first short chunk is
    timed, and each next one is scaled to the measured rate
    (growing at most 4-fold, so a first call slowed by compilation cannot make a long one).
    Every length is a multiple of ``save_every`` and of the sampling period, as the kernels'
    output indexing requires."""

    def __init__(self, p: Problem, first: int = 256):
        self.unit = math.lcm(p.save_every, max(p.sample_steps, 1))
        self.n = self._round(first)
        self.start = time.perf_counter()

    def _round(self, n: float) -> int:
        return max(1, int(n) // self.unit) * self.unit

    def next(self) -> int:
        """The length of the next chunk (the clock starts now)."""
        self.start = time.perf_counter()
        return self.n

    def done(self, n: int) -> None:
        """Record that the chunk of ``n`` steps just finished; size the next one."""
        elapsed = max(time.perf_counter() - self.start, 1e-6)
        self.n = self._round(min(4.0 * n, n * SLICE_SECONDS / elapsed))


def _integrate_csr(
    p: Problem,
    X: Array,
    V: Array,
    al: Array,
    be: Array,
    de: Array,
    S: int,
    status: NDArray[np.int64],
    stop_step: NDArray[np.int64],
    stop_agent: NDArray[np.int64],
    progress: Callable[[float], None] | None = None,
) -> tuple[Array, Array, NDArray[np.int64], NDArray[np.int64], NDArray[np.int64], int]:
    """One run: the CSR kernel (serial for small graphs, threads over nodes from
    ``CSR_MIN_NODES`` agents on)."""
    g, qcode, tab = p.graph, QUANTIZER_CODES[p.kind], _tableau(p)
    indptr, tails, heads, w = kernels.csr_by_head(g.tails, g.heads, g.weights, g.num_nodes)
    x, v = X[0].copy(), V[0].copy()
    N, dim = x.shape
    out_x, out_v = np.full((S, N, dim), np.nan), np.full((S, N, dim), np.nan)
    slices = _TimeSlices(p)
    done, s_idx = 0, 1
    # the logarithmic tables pay or not over the whole run, not over one slice (as a batch)
    nq = logcells.evaluations(g.tails.size, dim, tab.b.size * p.n_steps)
    while done < p.n_steps:
        n = min(slices.next(), p.n_steps - done)
        st, step, agent, s_idx = kernels.integrate_csr(
            x,
            v,
            indptr,
            tails,
            heads,
            w,
            float(al[0]),
            float(be[0]),
            float(de[0]),
            qcode,
            p.model.code,
            p.model.param_vector,
            tab.a,
            tab.b,
            p.dt,
            n,
            p.save_every,
            p.max_state,
            out_x,
            out_v,
            parallel=N >= CSR_MIN_NODES,
            s_idx=s_idx,
            save_initial=done == 0,
            quantizations=nq,
        )
        if st:
            status[0], stop_step[0], stop_agent[0] = st, step + done, agent
            break
        slices.done(n)
        done += n
        if progress is not None:
            progress(done / p.n_steps)
    return out_x[:, None], out_v[:, None], status, stop_step, stop_agent, S


def _model_output(p: Problem, out: Any, layout: tuple[int, ...]) -> Array:
    """A user model's ``f`` output checked at every call (the probe saw one shape only)."""
    want = (layout[2], layout[0], layout[1])
    try:
        arr = np.asarray(out, dtype=np.float64)
    except (TypeError, ValueError):
        arr = np.zeros(0)
    if arr.shape != want:
        raise ConfigError(
            f"user model {p.model.name!r} returned shape {np.shape(out)} (type "
            f"{type(out).__name__}) for x, v of shape {want}; f(x, v, t) must return an array "
            "shaped like x for any leading axes (use x[..., k] for component k)",
            field="agents.model",
        )
    return arr


def _coupling(
    p: Problem, shape: tuple[int, ...], al: Array, be: Array, de: Array, et: Array, qcode: int
) -> Callable[[Array, Array, Array], None]:
    """``couple(x, v, kv)``: add the quantized coupling to ``kv`` (state ``(N, dim, B)``)."""
    g = p.graph
    if p.kind != "hysteretic":
        return lambda xs, vs, kv: kernels.couple_block(
            xs, vs, kv, g.tails, g.heads, g.weights, al, be, de, qcode
        )
    SX = np.zeros((g.num_edges, shape[1], shape[2]), dtype=np.int64)
    SV = np.zeros_like(SX)
    first = [True]

    def couple(xs: Array, vs: Array, kv: Array) -> None:
        kernels.couple_hysteretic(
            xs, vs, kv, g.tails, g.heads, g.weights, al, be, de, et, SX, SV, first[0]
        )
        first[0] = False

    return couple


def _step_sum(b: Array, k: list[Array]) -> Array:
    """``b_0 k_0 + b_1 k_1 + ...``, from ``b_0 k_0`` and left to right: the compiled kernels'
    order (`kernels.batch._block`, `kernels.csr._csr_serial`), so that the step ``x + h sum``
    has their bits, signed zeros included (a sum started from ``+0.0`` turns ``-0.0`` into
    ``+0.0``)."""
    acc = b[0] * k[0]
    for bi, ki in zip(b[1:], k[1:], strict=True):
        acc = acc + bi * ki
    return acc


def _integrate_numpy(
    p: Problem,
    X: Array,
    V: Array,
    al: Array,
    be: Array,
    de: Array,
    S: int,
    status: NDArray[np.int64],
    stop_step: NDArray[np.int64],
    stop_agent: NDArray[np.int64],
    et: Array,
) -> tuple[Array, Array, NDArray[np.int64], NDArray[np.int64], NDArray[np.int64], int]:
    """User models and the hysteretic quantizer: numpy ``f`` once per stage, compiled coupling
    (layout (N, dim, B)). The hysteretic quantizer's memory is updated at every evaluation of
    the coupling (every stage, or every sample in sampled-data mode), the measurements of a
    digital implementation that measures at the stage times. The stage states and the step
    sum are formed in the kernels' order (`_step_sum`): a user model equal to a compiled one
    gives its bits."""
    tab, dt, qcode = _tableau(p), p.dt, QUANTIZER_CODES[p.kind]
    x = np.moveaxis(X, 0, -1).copy(order="C")
    v = np.moveaxis(V, 0, -1).copy(order="C")
    B = x.shape[2]
    out_x, out_v = np.full((S, *X.shape), np.nan), np.full((S, *X.shape), np.nan)
    out_x[0], out_v[0] = X, V
    alive = np.ones(B, dtype=bool)

    couple = _coupling(p, x.shape, al, be, de, et, qcode)

    def rhs(t: float, xs: Array, vs: Array) -> Array:
        if p.sample_steps:
            return f_of(t, xs, vs) + held
        kv = f_of(t, xs, vs)
        couple(xs, vs, kv)
        return kv

    def f_of(t: float, xs: Array, vs: Array) -> Array:
        out = p.model.f(np.moveaxis(xs, -1, 0), np.moveaxis(vs, -1, 0), t)
        return np.ascontiguousarray(np.moveaxis(_model_output(p, out, xs.shape), 0, -1))

    held = np.zeros_like(v)
    s_idx = 1
    for step in range(p.n_steps):
        t = step * dt
        if p.sample_steps and step % p.sample_steps == 0:
            held = np.zeros_like(v)
            couple(x, v, held)
        kx: list[Array] = []
        kv: list[Array] = []
        for i in range(tab.stages):
            xs, vs = x.copy(), v.copy()
            for j in range(i):
                if tab.a[i, j] != 0.0:
                    xs += (dt * tab.a[i, j]) * kx[j]
                    vs += (dt * tab.a[i, j]) * kv[j]
            kx.append(vs)
            kv.append(rhs(t + tab.c[i] * dt, xs, vs))
        x = x + dt * _step_sum(tab.b, kx)
        v = v + dt * _step_sum(tab.b, kv)
        bad = ~(
            np.all(np.abs(x) <= p.max_state, axis=(0, 1))
            & np.all(np.abs(v) <= p.max_state, axis=(0, 1))
        )
        for b in np.flatnonzero(bad & alive):
            alive[b] = False
            rows = ~(
                np.all(np.abs(x[:, :, b]) <= p.max_state, axis=1)
                & np.all(np.abs(v[:, :, b]) <= p.max_state, axis=1)
            )
            n = int(np.flatnonzero(rows)[0])
            code = kernels.agent_stop_code(x[n, :, b].copy(), v[n, :, b].copy(), p.max_state)
            status[b], stop_step[b], stop_agent[b] = code, step + 1, n
        x[:, :, ~alive] = 0.0
        v[:, :, ~alive] = 0.0
        if (step + 1) % p.save_every == 0 or step + 1 == p.n_steps:
            out_x[s_idx][alive], out_v[s_idx][alive] = (
                np.moveaxis(x, -1, 0)[alive],
                np.moveaxis(v, -1, 0)[alive],
            )
            s_idx += 1
        if not alive.any():
            break
    return out_x, out_v, status, stop_step, stop_agent, S
