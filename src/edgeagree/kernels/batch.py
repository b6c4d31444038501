# mypy: disable-error-code="no-untyped-def"
# (numba kernels are typed by numba at compile time; their array arguments are documented.)
"""The batch layout: state ``(N, dim, B)``, the batch innermost and contiguous so that the
edge loop vectorises across runs; ``prange`` over blocks of runs, each block integrated over
the whole horizon by one thread with its own scratch arrays.
"""

from __future__ import annotations

import numpy as np
from numba import njit, prange, types
from numba.extending import overload

from .logcells import term8
from .scalar import (
    GRID,
    q_log,
    q_midtread,
    q_uniform,
    q_uniform_r,
    qu_brackets,
    stop_code,
)

__all__ = [
    "block_start",
    "chain_tableau",
    "couple_block",
    "couple_hysteretic",
    "integrate_batch",
]


# ----------------------------------------------------------------------------- batch layout
@njit(cache=True, error_model="numpy")
def _model_block(mcode, mp, X, V, KV):
    """Write ``f(x, v)`` of every node and run into ``KV`` (N, dim, nb)."""
    N, dim, nb = X.shape
    if mcode == 1:
        zeta, tau, chi, a, bb = mp[0], mp[1], mp[2], mp[3], mp[4]
        hab = 0.5 * (a - bb)
        for n in range(N):
            v1s, v2s, v3s = V[n, 0], V[n, 1], V[n, 2]
            k1, k2, k3 = KV[n, 0], KV[n, 1], KV[n, 2]
            for b in range(nb):
                v1, v2, v3 = v1s[b], v2s[b], v3s[b]
                l = bb * v1 + hab * (abs(v1 + 1.0) - abs(v1 - 1.0))
                k1[b] = zeta * (-v1 + v2 - l)
                k2[b] = tau * (v1 - v2 + v3)
                k3[b] = -chi * v2
    elif mcode == 2:
        for n in range(N):
            for r in range(dim):
                kr = KV[n, r]
                for b in range(nb):
                    kr[b] = 0.0
                for c in range(dim):
                    m, xc = mp[r * dim + c], X[n, c]
                    for b in range(nb):
                        kr[b] = kr[b] + m * xc[b]
                for c in range(dim):
                    m, vc = mp[dim * dim + r * dim + c], V[n, c]
                    for b in range(nb):
                        kr[b] = kr[b] + m * vc[b]
    else:
        KV[:] = 0.0


def _at(a, b):
    """``a[b]`` for an array ``a``, ``a`` itself for a number (compiled only)."""
    raise NotImplementedError("_at is compiled into the kernels only")


@overload(_at, inline="always")
def _at_compiled(a, b):
    if isinstance(a, types.Array):
        return lambda a, b: a[b]
    return lambda a, b: a


@njit(cache=True, error_model="numpy", inline="always")
def _uniform_row(xj, xi, vj, vi, kv, T, wk, al, be, de, hd, r1, r2):
    """One edge component's terms for every run of the block by `q_uniform_r`, the sums
    before them kept in ``T``; whether every entry was sure. The gains and the map's data
    are ``(nb,)`` arrays, or numbers where every run of the block has the same (the loop
    then loads six arrays fewer: 1.08x on the paper's uniform batch)."""
    sure = True
    for b in range(T.size):
        d, h, s1, s2 = _at(de, b), _at(hd, b), _at(r1, b), _at(r2, b)
        qx, sx = q_uniform_r(xj[b] - xi[b], d, h, s1, s2)
        qv, sv = q_uniform_r(vj[b] - vi[b], d, h, s1, s2)
        T[b] = kv[b]
        kv[b] = kv[b] + wk * (_at(al, b) * qx + _at(be, b) * qv)
        sure = sure & sx & sv
    return sure


@njit(cache=True, error_model="numpy")
def _couple_uniform(X, V, KV, tails, heads, w, al, be, de, ur, T):
    """`couple_block()` for the uniform quantizer (its own function: compiled inside the
    one for every quantizer it ran about 10 % slower), ``T`` ``(nb,)`` scratch.

    ``ur = (de / 2, r1, r2, fast, same)`` (`recip()`): with ``fast`` the map multiplies by
    brackets of ``1 / de`` instead of dividing (`q_uniform_r`), and a row with an entry it is
    not sure of (a few in 10^15) is quantized again with the division (`q_uniform`) and added
    to the sums it had before, kept in ``T``, so the bits are `q_uniform`'s either way;
    ``same``: every run has the gains and step of the first."""
    dim, nb = X.shape[1], X.shape[2]
    hd, r1, r2, fast, same = ur
    one = same and nb > 0
    a0, e0, d0 = (al[0], be[0], de[0]) if one else (0.0, 0.0, 0.0)
    h0, p0, q0 = (hd[0], r1[0], r2[0]) if one else (0.0, 0.0, 0.0)
    for k in range(tails.size):
        j, i, wk = tails[k], heads[k], w[k]
        for c in range(dim):
            xj, xi, vj, vi, kv = X[j, c], X[i, c], V[j, c], V[i, c], KV[i, c]
            if fast and one:  # T keeps the sums before the terms, for the rows not sure
                sure = _uniform_row(xj, xi, vj, vi, kv, T, wk, a0, e0, d0, h0, p0, q0)
            elif fast:
                sure = _uniform_row(xj, xi, vj, vi, kv, T, wk, al, be, de, hd, r1, r2)
            else:
                sure = False
                for b in range(nb):
                    T[b] = kv[b]
            if not sure:
                for b in range(nb):
                    qx, qv = q_uniform(xj[b] - xi[b], de[b]), q_uniform(vj[b] - vi[b], de[b])
                    kv[b] = T[b] + wk * (al[b] * qx + be[b] * qv)


@njit(cache=True, error_model="numpy")
def recip(de, al, be):
    """The uniform map's multiplication data for the steps ``de`` (`_couple_uniform`):
    ``(de / 2, r1, r2, fast, same)`` (`qu_brackets` of each step), ``fast`` when every step
    lies in the range its proof covers, ``same`` when every run has the first's step and
    gains ``al``, ``be`` (all ``(nb,)``)."""
    hd, r1, r2 = np.empty(de.size), np.empty(de.size), np.empty(de.size)
    fast, same = True, True
    for b in range(de.size):
        hd[b], r1[b], r2[b], ok = qu_brackets(de[b])
        fast = fast and ok
        same = same and de[b] == de[0] and al[b] == al[0] and be[b] == be[0]
    return hd, r1, r2, fast, same


@njit(cache=True, error_model="numpy")
def _couple_log(X, V, KV, tails, heads, w, al, be, de, qx, qv, cells):
    """`couple_block()` for the logarithmic quantizer, ``qx``, ``qv`` ``(nb,)`` scratch:
    one loop per quantized difference (two ``ln``/``exp`` in one loop body spilled registers;
    this is 20 % faster), then the sum. With every run's tables in ``cells`` (see
    `edgeagree.kernels.logcells.batch_cells`) the map is a table lookup instead, eight runs at
    a time (``term8``: the same bits, 3.4x faster); a group of eight with an entry near a cell
    bound, and the runs after the last group, go through ``ln``/``exp``."""
    dim, nb = X.shape[1], X.shape[2]
    entry, soff, level, boff, shift = cells
    tab = shift.size == nb
    for b in range(shift.size):
        tab = tab and shift[b] >= 0
    for k in range(tails.size):
        j, i, wk = tails[k], heads[k], w[k]
        for c in range(dim):
            xj, xi, vj, vi, kv = X[j, c], X[i, c], V[j, c], V[i, c], KV[i, c]
            b0 = 0
            if tab:
                for b in range(0, nb - 7, 8):
                    if term8(kv, xj, xi, vj, vi, b, wk, al, be, entry, soff, level, boff, shift):
                        for r in range(b, b + 8):
                            qx1, qv1 = q_log(xj[r] - xi[r], de[r]), q_log(vj[r] - vi[r], de[r])
                            kv[r] += wk * (al[r] * qx1 + be[r] * qv1)
                b0 = nb // 8 * 8
            for b in range(b0, nb):
                qx[b] = q_log(xj[b] - xi[b], de[b])
            for b in range(b0, nb):
                qv[b] = q_log(vj[b] - vi[b], de[b])
            for b in range(b0, nb):
                kv[b] += wk * (al[b] * qx[b] + be[b] * qv[b])


@njit(cache=True, error_model="numpy")
def _couple_other(X, V, KV, tails, heads, w, al, be, de, qcode):
    """`couple_block()` for the mid-tread quantizer (``qcode`` 2) and exact measurements."""
    dim, nb = X.shape[1], X.shape[2]
    for k in range(tails.size):
        j, i, wk = tails[k], heads[k], w[k]
        for c in range(dim):
            xj, xi, vj, vi, kv = X[j, c], X[i, c], V[j, c], V[i, c], KV[i, c]
            if qcode == 2:
                for b in range(nb):
                    qx = q_midtread(xj[b] - xi[b], de[b])
                    qv = q_midtread(vj[b] - vi[b], de[b])
                    kv[b] += wk * (al[b] * qx + be[b] * qv)
            else:
                for b in range(nb):
                    kv[b] += wk * (al[b] * (xj[b] - xi[b]) + be[b] * (vj[b] - vi[b]))


@njit(cache=True, error_model="numpy", inline="always")
def _couple_any(X, V, KV, tails, heads, w, al, be, de, ur, qcode, qx, qv, cells):
    """`couple_block()` with the uniform map's `recip()`, the scratch and the logarithmic
    tables supplied (the hot loop)."""
    if qcode == 1:
        _couple_uniform(X, V, KV, tails, heads, w, al, be, de, ur, qx)
    elif qcode == 3:
        _couple_log(X, V, KV, tails, heads, w, al, be, de, qx, qv, cells)
    else:
        _couple_other(X, V, KV, tails, heads, w, al, be, de, qcode)


@njit(cache=True, error_model="numpy")
def couple_block(X, V, KV, tails, heads, w, al, be, de, qcode):
    """Add the protocol term of every head to ``KV``; arrays ``(N, dim, nb)``, gains ``(nb,)``.

    The loop over runs ``b`` is innermost, contiguous and branch-free (the quantizer branch is
    outside it), so the compiler vectorises it.
    """
    nb = X.shape[2] if qcode == 1 or qcode == 3 else 0  # scratch only these couplings use
    i0 = np.empty(0, dtype=np.int64)
    cells = (i0, i0, np.empty(0), i0, i0)  # no tables: ln/exp
    n = de.size if qcode == 1 else 0  # the multiplication data only the uniform uses
    ur = recip(de[:n], al[:n], be[:n])
    _couple_any(X, V, KV, tails, heads, w, al, be, de, ur, qcode, np.empty(nb), np.empty(nb), cells)


@njit(cache=True, error_model="numpy")
def chain_tableau(A):
    """Whether the explicit tableau ``A`` (s, s) has only a sub-diagonal, every entry of it
    nonzero (Euler, Heun, RK4): each stage state then needs only the stage before it, ``Z +
    (h a_{i+1,i}) K_i``. A zero there (a stage that restarts from ``y_n``) is not a chain:
    the general path skips zero ``a_ij``, and ``0 * K`` would give NaN for an infinite ``K``
    and ``+0.0`` for ``-0.0``. The CSR kernels take only these tableaux."""
    s = A.shape[0]
    for i in range(s):
        for j in range(s):
            if (A[i, j] != 0.0) != (j == i - 1):
                return False
    return True


@njit(cache=True, error_model="numpy")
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
    cells,
):
    """Integrate one block of runs over the whole horizon (the hot loop; long by necessity).

    Stage ``i`` has state ``(XS_i, VS_i)`` (stage 0: ``(X, V)`` itself) and slopes
    ``(VS_i, KV_i)``; every update is a flat loop over ``N dim nb`` contiguous entries. For a
    tableau with only a sub-diagonal (`chain_tableau()`: Euler, Heun, RK4) measured at every
    stage, each stage's slopes go into the step sums and the next stage state in one pass,
    and only one stage state and one slope array are kept (1.1-1.2x, the same operations in
    the same order); other tableaux and the zero-order hold keep every stage.
    """
    N, dim, nb = X.shape
    s = bw.size
    M = N * dim * nb
    VS = np.empty((s, N, dim, nb))
    KV = np.empty((s, N, dim, nb))
    XS = np.empty((N, dim, nb))
    U = np.zeros((N, dim, nb))
    AX, AV = np.empty(M), np.empty(M)
    QX, QV = np.empty(nb), np.empty(nb)  # scratch of the couplings
    ur = recip(de, al, be)
    ok = np.ones(nb, dtype=np.bool_)
    alive = np.ones(nb, dtype=np.bool_)
    x, v, xs = X.reshape(M), V.reshape(M), XS.reshape(M)
    vsf, kvf = VS.reshape((s, M)), KV.reshape((s, M))
    chain = sample_steps == 0 and chain_tableau(A)
    VS1, kv0 = VS[min(1, s - 1)], KV[0]  # the chain's stage state and slopes
    vs1, kvf0 = vsf[min(1, s - 1)], kvf[0]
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
        if chain:
            # a sub-diagonal tableau, every stage measured: stage i's slopes are folded into
            # the step sums (A, left to right as below) and into stage i + 1's state in one
            # pass, so one stage state and one slope array suffice (VS[1], KV[0])
            _model_block(mcode, mp, X, V, kv0)
            _couple_any(X, V, kv0, tails, heads, w, al, be, de, ur, qcode, QX, QV, cells)
            for i in range(1, s):
                bp, ha = bw[i - 1], dt * A[i, i - 1]
                if i == 1:
                    for m in range(M):
                        AX[m] = bp * v[m]
                        AV[m] = bp * kvf0[m]
                        xs[m] = x[m] + ha * v[m]
                        vs1[m] = v[m] + ha * kvf0[m]
                else:
                    for m in range(M):
                        AX[m] = AX[m] + bp * vs1[m]
                        AV[m] = AV[m] + bp * kvf0[m]
                        xs[m] = x[m] + ha * vs1[m]
                        vs1[m] = v[m] + ha * kvf0[m]
                _model_block(mcode, mp, XS, VS1, kv0)
                _couple_any(XS, VS1, kv0, tails, heads, w, al, be, de, ur, qcode, QX, QV, cells)
            bl = bw[s - 1]
            if s == 1:
                for m in range(M):
                    x[m] = x[m] + dt * (bl * v[m])
                    v[m] = v[m] + dt * (bl * kvf0[m])
            else:
                for m in range(M):
                    x[m] = x[m] + dt * (AX[m] + bl * vs1[m])
                    v[m] = v[m] + dt * (AV[m] + bl * kvf0[m])
        else:
            if sample_steps > 0 and step % sample_steps == 0:
                U[:] = 0.0
                _couple_any(X, V, U, tails, heads, w, al, be, de, ur, qcode, QX, QV, cells)
            for i in range(s):
                if i == 0:
                    Xi, Vi = X, V
                else:
                    # stage state: X + sum_j (h a_ij) K_j over the nonzero a_ij, in j order
                    vi = vsf[i]
                    first = True
                    for jj in range(i):
                        if A[i, jj] != 0.0:
                            ha = dt * A[i, jj]
                            kx = v if jj == 0 else vsf[jj]
                            kv = kvf[jj]
                            if first:
                                for m in range(M):
                                    xs[m] = x[m] + ha * kx[m]
                                    vi[m] = v[m] + ha * kv[m]
                                first = False
                            else:
                                for m in range(M):
                                    xs[m] = xs[m] + ha * kx[m]
                                    vi[m] = vi[m] + ha * kv[m]
                    if first:
                        xs[:] = x
                        vi[:] = v
                    Xi, Vi = XS, VS[i]
                _model_block(mcode, mp, Xi, Vi, KV[i])
                if sample_steps > 0:
                    kvi, uf = kvf[i], U.reshape(M)
                    for m in range(M):
                        kvi[m] = kvi[m] + uf[m]
                else:
                    _couple_any(
                        Xi, Vi, KV[i], tails, heads, w, al, be, de, ur, qcode, QX, QV, cells
                    )
            # X += h (b_0 k_0 + b_1 k_1 + ...), the sum left to right; the check fused in
            for i in range(s):
                bi = bw[i]
                kx = v if i == 0 else vsf[i]
                kv = kvf[i]
                if i == 0:
                    for m in range(M):
                        AX[m] = bi * kx[m]
                        AV[m] = bi * kv[m]
                else:
                    for m in range(M):
                        AX[m] = AX[m] + bi * kx[m]
                        AV[m] = AV[m] + bi * kv[m]
            for m in range(M):
                x[m] = x[m] + dt * AX[m]
                v[m] = v[m] + dt * AV[m]
        for n in range(N):
            for c in range(dim):
                xr, vr = X[n, c], V[n, c]
                for b in range(nb):
                    ok[b] = ok[b] & (abs(xr[b]) <= thr) & (abs(vr[b]) <= thr)
        if not np.all(ok):
            n_alive -= _stop(X, V, thr, ok, alive, stop_step, stop_agent, status, b0, step + 1)
        if (step + 1) % save_every == 0 or step + 1 == n_steps:
            _save(X, V, alive, out_x, out_v, s_idx, b0)
            s_idx += 1
        if n_alive == 0:
            break


@njit(cache=True, error_model="numpy")
def _stop(X, V, thr, ok, alive, stop_step, stop_agent, status, b0, step):
    """Stop the runs flagged in ``ok``: record step and lowest offending agent, zero them."""
    N, dim, nb = X.shape
    stopped = 0
    for b in range(nb):
        if ok[b] or not alive[b]:
            ok[b] = True
            continue
        code = 0
        for n in range(N):
            for c in range(dim):
                code = max(code, stop_code(X[n, c, b], V[n, c, b], thr))
            if code:
                stop_agent[b0 + b] = n
                break
        alive[b] = False
        status[b0 + b] = code
        stop_step[b0 + b] = step
        X[:, :, b] = 0.0
        V[:, :, b] = 0.0
        ok[b] = True
        stopped += 1
    return stopped


@njit(cache=True, error_model="numpy")
def _save(X, V, alive, out_x, out_v, s, b0):
    N, dim, nb = X.shape
    for n in range(N):
        for c in range(dim):
            for b in range(nb):
                if alive[b]:
                    out_x[s, n, c, b0 + b] = X[n, c, b]
                    out_v[s, n, c, b0 + b] = V[n, c, b]


@njit(cache=True, error_model="numpy", inline="always")
def block_start(ib, B, nblocks):
    """The first run of block ``ib`` of ``nblocks`` over ``B`` runs (``B`` for ``ib =
    nblocks``): the even split ``ib B / nblocks``, moved to the nearest multiple of 8 where the
    blocks hold at least 32 runs, so that the vector loops over a block's runs have no scalar
    remainder (blocks of 62 and 63 runs were 1.1x slower than 64 and 56). Each start moves by
    at most 4, so each thread's share stays within 8 runs of ``B / threads``; smaller blocks
    are not moved (aligning them would pile the rest onto the last block)."""
    b = ib * B // nblocks
    if 0 < ib < nblocks and 32 * nblocks <= B:
        b = (b + 4) // 8 * 8
    return b


@njit(cache=True, error_model="numpy", parallel=True)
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
    nblocks,
    out_x,
    out_v,
    status,
    stop_step,
    stop_agent,
    skip_first,
    cells,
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
    nblocks : int
        Thread tasks, each a block of runs (`block_start`): a multiple of the threads gives
        each thread as many runs.
    out_x, out_v : (S, N, dim, B) float64, preset to NaN
        Saved states (written in place).
    status, stop_step, stop_agent : (B,) int64, preset to 0, -1, -1
        Written in place for stopped runs; runs with ``status != 0`` on entry are skipped.
    skip_first : int
        1 to not save the initial state (a continuation chunk: saves start at index 0 with
        the first saved step), else 0.
    cells : tuple
        The logarithmic map's tables, `edgeagree.kernels.logcells.batch_cells` of ``de``
        (``NO_CELLS``: none, the ``ln``/``exp`` map).
    """
    B = X0.shape[2]
    for ib in prange(nblocks):
        b0, b1 = block_start(ib, B, nblocks), block_start(ib + 1, B, nblocks)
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
            (cells[0], cells[1][b0:b1], cells[2], cells[3][b0:b1], cells[4][b0:b1]),
        )
        X0[:, :, b0:b1] = X
        V0[:, :, b0:b1] = V


@njit(cache=True, error_model="numpy", inline="always")
def _hyst(a, k, d, eta):
    """One hysteretic measurement: ``(level, new state)`` (``quantizers.Quantizer.update``)."""
    if not abs(a) < GRID * d:  # beyond the grid, NaN, inf: the value itself, k kept
        return a, k
    lev = (k + 0.5) * d
    w = d * (0.5 + eta)
    if a >= lev + w:  # the lowest level above k whose band holds a (ties as the rule)
        c = np.int64(np.floor(a / d - eta))
        for _ in range(2):
            if a >= (c + 0.5) * d + w:
                c += 1
            if c - 1 >= k and a < (c - 0.5) * d + w:
                c -= 1
        k = c
    elif a <= lev - w:  # the highest level below k whose band holds a
        c = np.int64(np.ceil(a / d + eta)) - 1
        for _ in range(2):
            if a <= (c + 0.5) * d - w:
                c -= 1
            if c + 1 <= k and a > (c + 1.5) * d - w:
                c += 1
        k = c
    return (k + 0.5) * d, k


@njit(cache=True, error_model="numpy", inline="always")
def _hyst_start(a, d):
    """The level index of a first measurement (``quantizers.Quantizer.initial_state``):
    ``floor(a / d)`` clamped to ``[-2^52, 2^52]``, 0 for NaN."""
    k = np.floor(a / d)
    k = k if k >= -GRID else -GRID
    k = k if k <= GRID else GRID
    return np.int64(k) if a == a else np.int64(0)


@njit(cache=True, error_model="numpy")
def couple_hysteretic(X, V, KV, tails, heads, w, al, be, de, et, SX, SV, init):
    """Add the hysteretic coupling of every run to ``KV`` (layout ``(N, dim, B)``).

    ``SX``, ``SV`` ``(L, dim, B)`` int64 hold each channel's level index and are updated in
    place (the quantizer's memory); ``init`` first sets them to the mid-rise cells
    ``floor(a / delta)`` of the current measurements (clamped to ``[-2^52, 2^52]``, NaN: 0,
    as [Quantizer.initial_state][edgeagree.quantizers.Quantizer.initial_state]); ``et``
    ``(B,)`` the runs' hysteresis parameters. The same operations as
    [Quantizer.update][edgeagree.quantizers.Quantizer.update].
    """
    L = tails.size
    dim, B = X.shape[1], X.shape[2]
    for e in range(L):
        j, i = tails[e], heads[e]
        for c in range(dim):
            for b in range(B):
                d = de[b]
                ax = X[j, c, b] - X[i, c, b]
                av = V[j, c, b] - V[i, c, b]
                if init:
                    SX[e, c, b] = _hyst_start(ax, d)
                    SV[e, c, b] = _hyst_start(av, d)
                qx, SX[e, c, b] = _hyst(ax, SX[e, c, b], d, et[b])
                qv, SV[e, c, b] = _hyst(av, SV[e, c, b], d, et[b])
                KV[i, c, b] += w[e] * (al[b] * qx + be[b] * qv)
