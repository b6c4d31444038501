# mypy: disable-error-code="no-untyped-def"
# (numba kernels are typed by numba at compile time; their array arguments are documented.)
"""Compiled (numba) kernels for the quantized closed loop of Eq. (dyn1).

The right-hand side of agent ``i`` (the head of its in-edges ``e_k = (j, i)``) is

.. math::

    \\dot x_i = v_i, \\qquad
    \\dot v_i = f(x_i, v_i, t) + \\sum_{k:\\, head(k) = i} w_k
        \\big(\\alpha\\, Q(x_j - x_i) + \\beta\\, Q(v_j - v_i)\\big),

Eq. (quantizedpro). Since ``x_e = E^T x`` has entries ``x_tail - x_head = x_j - x_i``, this is
also Eq. (dyn1), ``-sigma^2 (E_odot^w (x) I_n) Q(x_e) - ...``, term by term.

Two layouts, chosen by :mod:`edgeagree.simulate`:

* :func:`integrate_batch` - state ``(N, dim, B)``, the batch innermost and contiguous so that
  the edge loop vectorises across runs. ``prange`` runs over blocks of runs; each block is
  integrated over the whole horizon by one thread with its own scratch arrays (no
  synchronisation per step). A single run is a batch of one (serial).
* :func:`integrate_csr` - one large graph, state ``(N, dim)``; in-edges sorted by head (CSR).
  Each stage is one ``prange`` over nodes that gathers the tails' states, quantizes, sums and
  writes the next stage state and the weighted stage sum in the same pass (fused gather /
  quantize / scatter; tableaux whose ``a`` has only a sub-diagonal, as Euler, Heun and RK4).

Both evaluate the same floating-point expressions in the same order (the sum over a head's
in-edges in increasing edge index), so a CSR run equals a batch run bit for bit. ``fastmath`` is
off: floor, log and exp must be the correctly rounded library ones and results deterministic.
Compilation is cached on disk (``cache=True``).

Divergence: after every step each run is checked; a run with a state entry that is not finite
or exceeds ``thr`` in magnitude is stopped (``status = 1``), its stopping step and agent are
recorded, nothing is saved for it afterwards and its state is zeroed so that it costs no
further NaN arithmetic.
"""

from __future__ import annotations

import math

import numpy as np
from numba import njit, prange

__all__ = ["couple_block", "integrate_batch", "integrate_csr", "quantize"]

_GRID = 2.0**52
_FMAX = 1.7976931348623157e308


@njit(cache=True, inline="always")
def _q_uniform(a: float, d: float) -> float:
    if abs(a) >= _GRID * d:
        return a
    q = d * (math.floor(a / d) + 0.5)
    return min(max(q, -_FMAX), _FMAX)


@njit(cache=True, inline="always")
def _q_midtread(a: float, d: float) -> float:
    if abs(a) >= _GRID * d:
        return a
    q = d * (math.copysign(1.0, a) * math.floor(abs(a) / d + 0.5))
    if a == 0.0:
        q = 0.0 * a
    return min(max(q, -_FMAX), _FMAX)


@njit(cache=True, inline="always")
def _q_log(a: float, d: float) -> float:
    m = abs(a)
    if m == 0.0 or m == math.inf or m != m:
        return a
    q = math.exp(d * (math.floor(math.log(m) / d) + 0.5))
    return math.copysign(min(q, _FMAX), a)


@njit(cache=True)
def quantize(code: int, d: float, a: float) -> float:
    """Scalar quantizer ``code`` (see ``QUANTIZER_CODES``) of step ``d`` at ``a``."""
    if code == 1:
        return _q_uniform(a, d)
    if code == 2:
        return _q_midtread(a, d)
    if code == 3:
        return _q_log(a, d)
    return a


@njit(cache=True)
def _model_block(mcode, mp, X, V, KV):
    """Write ``f(x, v)`` of every node and run into ``KV`` (N, dim, nb)."""
    N, dim, nb = X.shape
    if mcode == 1:
        zeta, tau, chi, a, bb = mp[0], mp[1], mp[2], mp[3], mp[4]
        for n in range(N):
            for b in range(nb):
                v1, v2, v3 = V[n, 0, b], V[n, 1, b], V[n, 2, b]
                l = bb * v1 + 0.5 * (a - bb) * (abs(v1 + 1.0) - abs(v1 - 1.0))
                KV[n, 0, b] = zeta * (-v1 + v2 - l)
                KV[n, 1, b] = tau * (v1 - v2 + v3)
                KV[n, 2, b] = -chi * v2
    elif mcode == 2:
        for n in range(N):
            for r in range(dim):
                for b in range(nb):
                    s = 0.0
                    for c in range(dim):
                        s += mp[r * dim + c] * X[n, c, b]
                    for c in range(dim):
                        s += mp[dim * dim + r * dim + c] * V[n, c, b]
                    KV[n, r, b] = s
    else:
        KV[:] = 0.0


@njit(cache=True)
def couple_block(X, V, KV, tails, heads, w, al, be, de, qcode):
    """Add the protocol term of every head to ``KV``; arrays ``(N, dim, nb)``, gains ``(nb,)``.

    The loop over runs ``b`` is innermost and the quantizer branch is outside it, so the
    compiler vectorises it.
    """
    dim, nb = X.shape[1], X.shape[2]
    for k in range(tails.size):
        j, i, wk = tails[k], heads[k], w[k]
        for c in range(dim):
            if qcode == 1:
                for b in range(nb):
                    qx = _q_uniform(X[j, c, b] - X[i, c, b], de[b])
                    qv = _q_uniform(V[j, c, b] - V[i, c, b], de[b])
                    KV[i, c, b] += wk * (al[b] * qx + be[b] * qv)
            elif qcode == 2:
                for b in range(nb):
                    qx = _q_midtread(X[j, c, b] - X[i, c, b], de[b])
                    qv = _q_midtread(V[j, c, b] - V[i, c, b], de[b])
                    KV[i, c, b] += wk * (al[b] * qx + be[b] * qv)
            elif qcode == 3:
                for b in range(nb):
                    qx = _q_log(X[j, c, b] - X[i, c, b], de[b])
                    qv = _q_log(V[j, c, b] - V[i, c, b], de[b])
                    KV[i, c, b] += wk * (al[b] * qx + be[b] * qv)
            else:
                for b in range(nb):
                    qx = X[j, c, b] - X[i, c, b]
                    qv = V[j, c, b] - V[i, c, b]
                    KV[i, c, b] += wk * (al[b] * qx + be[b] * qv)


@njit(cache=True)
def _stage_state(X, KX, A, i, h, Xs):
    """``Xs = X + sum_j (h a_ij) K_j`` (only nonzero ``a_ij``; explicit loops, no temporaries)."""
    N, dim, nb = X.shape
    Xs[:] = X
    for jj in range(i):
        if A[i, jj] != 0.0:
            ha = h * A[i, jj]
            K = KX[jj]
            for n in range(N):
                for c in range(dim):
                    for b in range(nb):
                        Xs[n, c, b] = Xs[n, c, b] + ha * K[n, c, b]


@njit(cache=True)
def _advance(X, KX, bw, h, SX):
    """``X = X + h sum_i b_i K_i`` with the sum accumulated first (in stage order)."""
    N, dim, nb = X.shape
    for n in range(N):
        for c in range(dim):
            for b in range(nb):
                SX[n, c, b] = 0.0
    for i in range(bw.size):
        bi = bw[i]
        K = KX[i]
        for n in range(N):
            for c in range(dim):
                for b in range(nb):
                    SX[n, c, b] = SX[n, c, b] + bi * K[n, c, b]
    for n in range(N):
        for c in range(dim):
            for b in range(nb):
                X[n, c, b] = X[n, c, b] + h * SX[n, c, b]


@njit(cache=True)
def _check(X, V, thr, alive, stop_step, stop_agent, status, b0, step):
    """Stop runs whose state left ``[-thr, thr]`` or is NaN; return how many stopped."""
    N, dim, nb = X.shape
    stopped = 0
    for b in range(nb):
        if not alive[b]:
            continue
        for n in range(N):
            bad = False
            for c in range(dim):
                if not (abs(X[n, c, b]) <= thr and abs(V[n, c, b]) <= thr):
                    bad = True
            if bad:
                alive[b] = False
                status[b0 + b] = 1
                stop_step[b0 + b] = step
                stop_agent[b0 + b] = n
                X[:, :, b] = 0.0
                V[:, :, b] = 0.0
                stopped += 1
                break
    return stopped


@njit(cache=True)
def _save(X, V, alive, out_x, out_v, s, b0):
    N, dim, nb = X.shape
    for n in range(N):
        for c in range(dim):
            for b in range(nb):
                if alive[b]:
                    out_x[s, n, c, b0 + b] = X[n, c, b]
                    out_v[s, n, c, b0 + b] = V[n, c, b]


@njit(cache=True)
def _block(
    X,
    V,
    tails,
    heads,
    w,
    al,
    be,
    de,
    qcode,
    mcode,
    mp,
    A,
    bw,
    dt,
    n_steps,
    save_every,
    sample_steps,
    thr,
    out_x,
    out_v,
    status,
    stop_step,
    stop_agent,
    b0,
    s0,
):
    """Integrate one block of runs over the whole horizon (the hot loop; long by necessity)."""
    N, dim, nb = X.shape
    s_count = bw.size
    KX = np.zeros((s_count, N, dim, nb))
    KV = np.zeros((s_count, N, dim, nb))
    Xs, Vs = np.empty_like(X), np.empty_like(V)
    U = np.zeros_like(V)
    SX, SV = np.empty_like(X), np.empty_like(V)
    alive = np.ones(nb, dtype=np.bool_)
    n_alive = nb
    for b in range(nb):
        if status[b0 + b] != 0:
            alive[b] = False
            X[:, :, b] = 0.0
            V[:, :, b] = 0.0
            n_alive -= 1
    if s0 == 0:
        _save(X, V, alive, out_x, out_v, 0, b0)
    s_idx = 1 - s0
    for step in range(n_steps):
        if sample_steps > 0 and step % sample_steps == 0:
            U[:] = 0.0
            couple_block(X, V, U, tails, heads, w, al, be, de, qcode)
        for i in range(s_count):
            _stage_state(X, KX, A, i, dt, Xs)
            _stage_state(V, KV, A, i, dt, Vs)
            KX[i] = Vs
            _model_block(mcode, mp, Xs, Vs, KV[i])
            if sample_steps > 0:
                KV[i] += U
            else:
                couple_block(Xs, Vs, KV[i], tails, heads, w, al, be, de, qcode)
        _advance(X, KX, bw, dt, SX)
        _advance(V, KV, bw, dt, SV)
        n_alive -= _check(X, V, thr, alive, stop_step, stop_agent, status, b0, step + 1)
        if (step + 1) % save_every == 0 or step + 1 == n_steps:
            _save(X, V, alive, out_x, out_v, s_idx, b0)
            s_idx += 1
        if n_alive == 0:
            break


@njit(cache=True, parallel=True)
def integrate_batch(
    X0,
    V0,
    tails,
    heads,
    w,
    al,
    be,
    de,
    qcode,
    mcode,
    mp,
    A,
    bw,
    dt,
    n_steps,
    save_every,
    sample_steps,
    thr,
    block,
    out_x,
    out_v,
    status,
    stop_step,
    stop_agent,
    skip_first,
):
    """Integrate ``B`` runs sharing one graph; batch innermost.

    Parameters
    ----------
    X0, V0 : (N, dim, B) float64
        Initial states; overwritten with the final states.
    tails, heads : (L,) int64
    w : (L,) float64
    al, be, de : (B,) float64
        Per-run ``alpha``, ``beta`` and quantizer step.
    qcode, mcode : int
        Quantizer and model codes; ``mp`` the model's parameter vector.
    A, bw : (s, s), (s,) float64
        Butcher tableau.
    dt : float
    n_steps, save_every, sample_steps : int
        Steps, thinning, zero-order-hold period in steps (0: measure at every stage).
    thr : float
        Divergence threshold on ``|x|``, ``|v|``.
    block : int
        Runs per thread task.
    out_x, out_v : (S, N, dim, B) float64, preset to NaN
        Saved states (written in place).
    status, stop_step, stop_agent : (B,) int64, preset to 0, -1, -1
        Written in place for stopped runs; runs with ``status != 0`` on entry are skipped.
    skip_first : int
        1 to not save the initial state (a continuation chunk: saves start at index 0 with
        the first saved step), else 0.
    """
    B = X0.shape[2]
    nblocks = (B + block - 1) // block
    for ib in prange(nblocks):
        b0 = ib * block
        b1 = min(B, b0 + block)
        X = X0[:, :, b0:b1].copy()
        V = V0[:, :, b0:b1].copy()
        _block(
            X,
            V,
            tails,
            heads,
            w,
            al[b0:b1],
            be[b0:b1],
            de[b0:b1],
            qcode,
            mcode,
            mp,
            A,
            bw,
            dt,
            n_steps,
            save_every,
            sample_steps,
            thr,
            out_x,
            out_v,
            status,
            stop_step,
            stop_agent,
            b0,
            skip_first,
        )
        X0[:, :, b0:b1] = X
        V0[:, :, b0:b1] = V


# ------------------------------------------------------------------- one large graph (CSR)
@njit(cache=True, inline="always")
def _f_node(mcode, mp, X, V, n, r):
    dim = X.shape[1]
    if mcode == 1:
        v1 = V[n, 0]
        if r == 0:
            l = mp[4] * v1 + 0.5 * (mp[3] - mp[4]) * (abs(v1 + 1.0) - abs(v1 - 1.0))
            return mp[0] * (-v1 + V[n, 1] - l)
        if r == 1:
            return mp[1] * (v1 - V[n, 1] + V[n, 2])
        return -mp[2] * V[n, 1]
    if mcode == 2:
        s = 0.0
        for c in range(dim):
            s += mp[r * dim + c] * X[n, c]
        for c in range(dim):
            s += mp[dim * dim + r * dim + c] * V[n, c]
        return s
    return 0.0


@njit(cache=True, parallel=True)
def _csr_stage(
    Xs,
    Vs,
    X,
    V,
    NX,
    NV,
    SX,
    SV,
    indptr,
    tails,
    w,
    al,
    be,
    de,
    qcode,
    mcode,
    mp,
    ha,
    bi,
    first,
    last,
    h,
):
    """One fused stage: k = F(Xs, Vs); next stage state and weighted sum in the same pass."""
    N, dim = Xs.shape
    for n in prange(N):
        for c in range(dim):
            kv = _f_node(mcode, mp, Xs, Vs, n, c)
            xi, vi = Xs[n, c], Vs[n, c]
            for p in range(indptr[n], indptr[n + 1]):
                j = tails[p]
                if qcode == 1:
                    qx = _q_uniform(Xs[j, c] - xi, de)
                    qv = _q_uniform(Vs[j, c] - vi, de)
                elif qcode == 2:
                    qx = _q_midtread(Xs[j, c] - xi, de)
                    qv = _q_midtread(Vs[j, c] - vi, de)
                elif qcode == 3:
                    qx = _q_log(Xs[j, c] - xi, de)
                    qv = _q_log(Vs[j, c] - vi, de)
                else:
                    qx = Xs[j, c] - xi
                    qv = Vs[j, c] - vi
                kv += w[p] * (al * qx + be * qv)
            kx = vi
            if first:
                sx, sv = bi * kx, bi * kv
            else:
                sx, sv = SX[n, c] + bi * kx, SV[n, c] + bi * kv
            if last:
                X[n, c] = X[n, c] + h * sx
                V[n, c] = V[n, c] + h * sv
            else:
                SX[n, c], SV[n, c] = sx, sv
                NX[n, c] = X[n, c] + ha * kx
                NV[n, c] = V[n, c] + ha * kv


@njit(cache=True)
def _finite_max(X, V):
    m = 0.0
    where = -1
    for n in range(X.shape[0]):
        for c in range(X.shape[1]):
            a = max(abs(X[n, c]), abs(V[n, c]))
            if not a <= m:
                m = a
                where = n
                if a != a:
                    return math.inf, n
    return m, where


def integrate_csr(
    X,
    V,
    indptr,
    tails,
    w,
    al,
    be,
    de,
    qcode,
    mcode,
    mp,
    A,
    bw,
    dt,
    n_steps,
    save_every,
    thr,
    out_x,
    out_v,
    check_every=1,
):
    """Integrate one run on a large graph, in place; in-edges sorted by head (CSR).

    ``X``, ``V`` are ``(N, dim)``; ``indptr`` ``(N+1,)``, ``tails`` and ``w`` the in-edges in
    head order; ``A`` must have only a sub-diagonal. ``out_x``/``out_v`` are ``(S, N, dim)``.
    Returns ``(status, stop_step, stop_agent, n_saved)``. A Python loop over steps drives compiled
    stages (a step of a large graph is long, so the loop costs nothing).
    """
    s = bw.size
    bufs = [np.empty_like(X) for _ in range(6)]
    SX, SV = np.empty_like(X), np.empty_like(V)
    out_x[0], out_v[0] = X, V
    s_idx = 1
    for step in range(n_steps):
        cx, cv = X, V
        if s == 1:  # Euler updates X in its only stage: neighbours must read a copy
            bufs[4][:], bufs[5][:] = X, V
            cx, cv = bufs[4], bufs[5]
        for i in range(s):
            nx, nv = bufs[2 * (i % 2)], bufs[2 * (i % 2) + 1]
            ha = dt * A[i + 1, i] if i + 1 < s else 0.0
            _csr_stage(
                cx,
                cv,
                X,
                V,
                nx,
                nv,
                SX,
                SV,
                indptr,
                tails,
                w,
                al,
                be,
                de,
                qcode,
                mcode,
                mp,
                ha,
                bw[i],
                i == 0,
                i == s - 1,
                dt,
            )
            cx, cv = nx, nv
        if (step + 1) % check_every == 0 or step + 1 == n_steps:
            m, where = _finite_max(X, V)
            if not m <= thr:
                return 1, step + 1, where, s_idx
        if (step + 1) % save_every == 0 or step + 1 == n_steps:
            out_x[s_idx], out_v[s_idx] = X, V
            s_idx += 1
    return 0, -1, -1, s_idx
