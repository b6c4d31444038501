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
  the edge loop vectorises across runs (the quantizers are branch-free for that). ``prange``
  runs over blocks of runs; each block is integrated over the whole horizon by one thread with
  its own scratch arrays (no synchronisation per step).
* :func:`integrate_csr` - one run, state interleaved per node ``Y = [x_i, v_i]`` of shape
  ``(N, 2 dp)`` (padded so that a row of a 3-D agent is one cache line, and one gather brings
  both of a tail's states), in-edges sorted by head (CSR); ``dim`` is fixed at compile time
  (:func:`dim_tag`), so the component loops unroll. Tableaux whose ``a`` has only a
  sub-diagonal (Euler, Heun, RK4). Small graphs run the whole horizon in one compiled serial
  loop; large ones (``parallel=True``) split every stage over the threads by node ranges
  (chunks of about 8192 in-edges, no atomics: each chunk owns its nodes' sums), and a stage
  of a chunk is a few passes that stay in cache: gather the differences, quantize and weight
  them in one vectorised loop, scatter the terms onto the heads, and update the rows with
  whole-line non-temporal stores (:func:`_csr_chunk`).

The quantizers evaluate exactly the operations of :mod:`edgeagree.quantizers` (the
logarithmic one through fdlibm's ``ln``/``exp`` written out there, not libm), so they agree
with it bit for bit. Both layouts evaluate the same floating-point expressions in the same
order (the sum over a head's in-edges in increasing edge index, the stage sums
``b_1 k_1 + b_2 k_2 + ...`` left to right), so a CSR run equals a batch run bit for bit,
whatever the number of threads. ``fastmath`` is off (floor must be exact, results
deterministic); ``error_model="numpy"`` (a division by zero gives inf instead of a Python
exception: the check that raises it kept every loop with a division from vectorising).
Compilation is cached on disk (``cache=True``).

Divergence: after every step each run is checked (fused with the final stage update); a run
with a state entry that is not finite or exceeds ``thr`` in magnitude is stopped
(``status`` 1, 2 or 3: see ``STOP_REASONS``), its stopping step and lowest offending agent
are recorded, nothing is saved
for it afterwards and (in a batch) its state is zeroed so that it costs no further NaN
arithmetic.
"""

from __future__ import annotations

import math
from typing import Any

import numba
import numpy as np
from llvmlite import binding as llvm  # type: ignore[import-untyped]
from llvmlite import ir
from numba import njit, prange, types
from numba.core import cgutils
from numba.extending import intrinsic

from .quantizers import (
    _INV_LN2,
    _LG1,
    _LG2,
    _LG3,
    _LG4,
    _LG5,
    _LG6,
    _LG7,
    _LN2_HI,
    _LN2_LO,
    _LOG_CLIP,
    _MANT,
    _ONE_BITS,
    _P1,
    _P2,
    _P3,
    _P4,
    _P5,
    _SQRT2,
    _TINY,
)

__all__ = [
    "STOP_REASONS",
    "agent_stop_code",
    "aligned_zeros",
    "couple_block",
    "csr_by_head",
    "csr_chunks",
    "csr_step",
    "dim_tag",
    "integrate_batch",
    "integrate_csr",
    "pack_state",
    "padded_dim",
    "quantize",
]

#: What a kernel's ``status`` code means (0: the run finished).
STOP_REASONS = {
    1: "node state magnitude |x_i| > threshold",
    2: "node state magnitude |v_i| > threshold",
    3: "non-finite node state (overflow to inf, or NaN)",
}

_GRID = 2.0**52
_FMAX = 1.7976931348623157e308


# ----------------------------------------------------------------------------- quantizers
# Branch-free (the conditionals below compile to selects), so that loops over runs vectorise.
@njit(cache=True, error_model="numpy", inline="always")
def _q_uniform(a, d):
    q = d * (np.floor(a / d) + 0.5)
    q = q if q >= -_FMAX else -_FMAX
    q = q if q <= _FMAX else _FMAX
    return q if abs(a) < _GRID * d else a


@njit(cache=True, error_model="numpy", inline="always")
def _q_midtread(a, d):
    q = d * math.copysign(np.floor(abs(a) / d + 0.5), a)
    q = q if q >= -_FMAX else -_FMAX
    q = q if q <= _FMAX else _FMAX
    return q if abs(a) < _GRID * d else a


def _f2i_typing(typingctx, x):
    """The bits of a float64 as an int64 (an LLVM bitcast, which vectorises)."""
    return types.int64(types.float64), lambda ctx, b, sig, args: b.bitcast(args[0], ir.IntType(64))


def _i2f_typing(typingctx, x):
    """The float64 with the bits of an int64."""
    return types.float64(types.int64), lambda ctx, b, sig, args: b.bitcast(args[0], ir.DoubleType())


_f2i: Any = intrinsic(_f2i_typing)
_i2f: Any = intrinsic(_i2f_typing)


def _prefetch_typing(typingctx, arr, idx):
    """Hint the cache to fetch ``arr[idx]`` (``llvm.prefetch``, read, keep): a random gather
    issued this way ``_PREFETCH`` edges ahead overlaps its memory latency with the work."""

    def codegen(context, builder, sig, args):
        ary = context.make_array(sig.args[0])(context, builder, args[0])
        i8p = ir.PointerType(ir.IntType(8))
        fnty = ir.FunctionType(ir.VoidType(), [i8p, ir.IntType(32), ir.IntType(32), ir.IntType(32)])
        fn = cgutils.get_or_insert_function(builder.module, fnty, "llvm.prefetch.p0")
        ptr = builder.bitcast(builder.gep(ary.data, [args[1]]), i8p)
        builder.call(fn, [ptr, *(ir.Constant(ir.IntType(32), v) for v in (0, 3, 1))])
        return context.get_dummy_value()

    return types.void(arr, idx), codegen


_prefetch: Any = intrinsic(_prefetch_typing)
#: How many in-edges ahead the CSR kernels prefetch the tail's state row.
_PREFETCH = 32


_V8 = ir.VectorType(ir.DoubleType(), 8)
_I32 = ir.IntType(32)


def _addr_typing(typingctx, arr):
    """The address of ``arr``'s first element (to test the alignment the stores below need)."""

    def codegen(context, builder, sig, args):
        ary = context.make_array(sig.args[0])(context, builder, args[0])
        return builder.ptrtoint(ary.data, ir.IntType(64))

    return types.int64(arr), codegen


#: Whether the kernels compile for x86 (``sfence`` exists there; elsewhere a full fence).
_ARCH = llvm.get_process_triple().split("-")[0]
_X86 = _ARCH.startswith("x86") or _ARCH in ("amd64", "i386", "i486", "i586", "i686")


def _sfence_typing(typingctx):
    """Order this thread's non-temporal stores before what follows (the barrier at the end of
    a stage, after which other threads read the rows): ``sfence`` on x86, a sequentially
    consistent fence elsewhere (``dmb ish`` on ARM, which orders ``stnp`` too)."""

    def codegen(context, builder, sig, args):
        if _X86:
            fn = cgutils.get_or_insert_function(
                builder.module, ir.FunctionType(ir.VoidType(), []), "llvm.x86.sse.sfence"
            )
            builder.call(fn, [])
        else:
            builder.fence("seq_cst")
        return context.get_dummy_value()

    return types.void(), codegen


def _v8(context, builder, aryty, ary, idx):
    """Pointer to the 8 doubles ``ary[idx : idx + 8]`` as one ``<8 x double>``."""
    a = context.make_array(aryty)(context, builder, ary)
    return builder.bitcast(builder.gep(a.data, [idx]), _V8.as_pointer())


def _splat(builder, x):
    v = builder.insert_element(ir.Constant(_V8, ir.Undefined), x, ir.Constant(_I32, 0))
    mask = ir.Constant(ir.VectorType(_I32, 8), [0] * 8)
    return builder.shuffle_vector(v, ir.Constant(_V8, ir.Undefined), mask)


def _store_nt(builder, val, ptr):
    """A whole-line (64-byte aligned) store that bypasses the cache: no read for ownership,
    no eviction of the rows the next chunks still need."""
    st = builder.store(val, ptr, align=64)
    st.set_metadata("nontemporal", builder.module.add_metadata([ir.Constant(_I32, 1)]))


def _f64(context, builder, sig, args, i):
    """Argument ``i`` of an intrinsic as a double (a Python int ``dt`` or ``thr`` is typed
    int64)."""
    return context.cast(builder, args[i], sig.args[i], types.float64)


def _rows_stage_typing(first):
    """Eight entries of a non-final stage: ``ACC[m:m+8] = [ACC +] bi K[km:km+8]`` (no ``ACC +``
    when ``first``, the first stage) and ``Yn[m:m+8] = Y + ha K``; the same IEEE operations as
    the scalar loop, lane by lane (no contraction), stored non-temporally (``m`` a multiple of
    8 on line-aligned arrays; after the first stage ``ACC`` is read first, so its line is in
    cache and a plain store costs nothing more). ``first`` is fixed per intrinsic: with a
    runtime branch LLVM merged the two ``ACC`` stores into one, without ``!nontemporal``."""

    def typing(typingctx, acc, yn, y, k, m, km, bi, ha):
        def codegen(context, builder, sig, args):
            acc_, yn_, y_, k_, m_, km_ = args[:6]
            bi_, ha_ = _f64(context, builder, sig, args, 6), _f64(context, builder, sig, args, 7)
            kv = builder.load(_v8(context, builder, sig.args[3], k_, km_), align=8)
            pa = _v8(context, builder, sig.args[0], acc_, m_)
            bk = builder.fmul(_splat(builder, bi_), kv)
            if first:  # ACC's line is not in cache: no read for ownership
                _store_nt(builder, bk, pa)
            else:  # ACC's line was just read: a plain store costs no extra traffic
                builder.store(builder.fadd(builder.load(pa, align=64), bk), pa, align=64)
            yv = builder.load(_v8(context, builder, sig.args[2], y_, m_), align=64)
            nv = builder.fadd(yv, builder.fmul(_splat(builder, ha_), kv))
            _store_nt(builder, nv, _v8(context, builder, sig.args[1], yn_, m_))
            return context.get_dummy_value()

        return types.void(acc, yn, y, k, m, km, bi, ha), codegen

    return typing


def _rows_last_typing(typingctx, acc, y, k, m, km, bi, h, thr, first):
    """Eight entries of the final stage: ``Y[m:m+8] = Y + h ([ACC +] bi K[km:km+8])``, stored
    non-temporally; returns whether all eight new entries satisfy ``|y| <= thr`` (false for
    NaN)."""

    def codegen(context, builder, sig, args):
        acc_, y_, k_, m_, km_ = args[:5]
        bi_, h_, thr_ = (_f64(context, builder, sig, args, i) for i in (5, 6, 7))
        first_ = args[8]
        kv = builder.load(_v8(context, builder, sig.args[2], k_, km_), align=8)
        bk = builder.fmul(_splat(builder, bi_), kv)
        av = builder.load(_v8(context, builder, sig.args[0], acc_, m_), align=64)
        sv = builder.select(first_, bk, builder.fadd(av, bk))
        py = _v8(context, builder, sig.args[1], y_, m_)
        nv = builder.fadd(builder.load(py, align=64), builder.fmul(_splat(builder, h_), sv))
        _store_nt(builder, nv, py)
        fabs = cgutils.get_or_insert_function(
            builder.module, ir.FunctionType(_V8, [_V8]), "llvm.fabs.v8f64"
        )
        within = builder.fcmp_ordered("<=", builder.call(fabs, [nv]), _splat(builder, thr_))
        bits = builder.bitcast(within, ir.IntType(8))
        return builder.icmp_unsigned("==", bits, ir.Constant(ir.IntType(8), 255))

    return types.boolean(acc, y, k, m, km, bi, h, thr, first), codegen


_addr: Any = intrinsic(_addr_typing)
_sfence: Any = intrinsic(_sfence_typing)
_rows_first: Any = intrinsic(_rows_stage_typing(first=True))
_rows_stage: Any = intrinsic(_rows_stage_typing(first=False))
_rows_last: Any = intrinsic(_rows_last_typing)


@njit(cache=True, error_model="numpy", inline="always")
def _q_log(a, d):
    """``sign(a) exp(q_u(ln |a|))``: the operations of ``quantizers._q_logarithmic``, in order."""
    mag = abs(a)
    ok = mag > 0.0 and mag < math.inf
    m = mag if ok else 1.0
    sub = m < _TINY
    m = m * 2.0**54 if sub else m
    bits = _f2i(m)
    e = (bits >> 52) - (1023 + 54 if sub else 1023)
    f = _i2f((bits & _MANT) | _ONE_BITS)
    big = f > _SQRT2
    f = f * 0.5 if big else f
    k = float(e + 1 if big else e)
    f = f - 1.0
    s = f / (2.0 + f)
    z = s * s
    w = z * z
    t1 = w * (_LG2 + w * (_LG4 + w * _LG6))
    t2 = z * (_LG1 + w * (_LG3 + w * (_LG5 + w * _LG7)))
    hfsq = 0.5 * f * f
    ln = k * _LN2_HI - ((hfsq - (s * (hfsq + (t2 + t1)) + k * _LN2_LO)) - f)
    y = d * (np.floor(ln / d) + 0.5)
    y = y if y >= -_LOG_CLIP else -_LOG_CLIP
    y = y if y <= _LOG_CLIP else _LOG_CLIP
    kk = np.floor(y * _INV_LN2 + 0.5)
    hi = y - kk * _LN2_HI
    lo = kk * _LN2_LO
    r = hi - lo
    t = r * r
    c = r - t * (_P1 + t * (_P2 + t * (_P3 + t * (_P4 + t * _P5))))
    ex = 1.0 - ((lo - (r * c) / (2.0 - c)) - hi)
    ki = int(kk)
    ka = ki >> 1
    q = (ex * _i2f((ka + 1023) << 52)) * _i2f((ki - ka + 1023) << 52)
    q = math.copysign(q if q <= _FMAX else _FMAX, a)
    return q if ok else a


@njit(cache=True, error_model="numpy", inline="always")
def _qz(qcode, a, d):
    if qcode == 1:
        return _q_uniform(a, d)
    if qcode == 2:
        return _q_midtread(a, d)
    if qcode == 3:
        return _q_log(a, d)
    return a


@njit(cache=True, error_model="numpy")
def quantize(code: int, d: float, a: float) -> float:
    """Scalar quantizer ``code`` (see ``QUANTIZER_CODES``) of step ``d`` at ``a``."""
    return _qz(code, a, d)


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


@njit(cache=True, error_model="numpy")
def _couple_uniform(X, V, KV, tails, heads, w, al, be, de):
    """:func:`couple_block` for the uniform quantizer (its own function: compiled inside the
    one for every quantizer it ran about 10 % slower)."""
    dim, nb = X.shape[1], X.shape[2]
    for k in range(tails.size):
        j, i, wk = tails[k], heads[k], w[k]
        for c in range(dim):
            xj, xi, vj, vi, kv = X[j, c], X[i, c], V[j, c], V[i, c], KV[i, c]
            for b in range(nb):
                qx = _q_uniform(xj[b] - xi[b], de[b])
                qv = _q_uniform(vj[b] - vi[b], de[b])
                kv[b] += wk * (al[b] * qx + be[b] * qv)


@njit(cache=True, error_model="numpy")
def _couple_log(X, V, KV, tails, heads, w, al, be, de, qx, qv):
    """:func:`couple_block` for the logarithmic quantizer, ``qx``, ``qv`` ``(nb,)`` scratch:
    one loop per quantized difference (two ``ln``/``exp`` in one loop body spilled registers;
    this is 20 % faster), then the sum."""
    dim, nb = X.shape[1], X.shape[2]
    for k in range(tails.size):
        j, i, wk = tails[k], heads[k], w[k]
        for c in range(dim):
            xj, xi, vj, vi, kv = X[j, c], X[i, c], V[j, c], V[i, c], KV[i, c]
            for b in range(nb):
                qx[b] = _q_log(xj[b] - xi[b], de[b])
            for b in range(nb):
                qv[b] = _q_log(vj[b] - vi[b], de[b])
            for b in range(nb):
                kv[b] += wk * (al[b] * qx[b] + be[b] * qv[b])


@njit(cache=True, error_model="numpy")
def _couple_other(X, V, KV, tails, heads, w, al, be, de, qcode):
    """:func:`couple_block` for the mid-tread quantizer (``qcode`` 2) and exact measurements."""
    dim, nb = X.shape[1], X.shape[2]
    for k in range(tails.size):
        j, i, wk = tails[k], heads[k], w[k]
        for c in range(dim):
            xj, xi, vj, vi, kv = X[j, c], X[i, c], V[j, c], V[i, c], KV[i, c]
            if qcode == 2:
                for b in range(nb):
                    qx = _q_midtread(xj[b] - xi[b], de[b])
                    qv = _q_midtread(vj[b] - vi[b], de[b])
                    kv[b] += wk * (al[b] * qx + be[b] * qv)
            else:
                for b in range(nb):
                    kv[b] += wk * (al[b] * (xj[b] - xi[b]) + be[b] * (vj[b] - vi[b]))


@njit(cache=True, error_model="numpy", inline="always")
def _couple_any(X, V, KV, tails, heads, w, al, be, de, qcode, qx, qv):
    """:func:`couple_block` with the scratch of the logarithmic one supplied (the hot loop)."""
    if qcode == 1:
        _couple_uniform(X, V, KV, tails, heads, w, al, be, de)
    elif qcode == 3:
        _couple_log(X, V, KV, tails, heads, w, al, be, de, qx, qv)
    else:
        _couple_other(X, V, KV, tails, heads, w, al, be, de, qcode)


@njit(cache=True, error_model="numpy")
def couple_block(X, V, KV, tails, heads, w, al, be, de, qcode):
    """Add the protocol term of every head to ``KV``; arrays ``(N, dim, nb)``, gains ``(nb,)``.

    The loop over runs ``b`` is innermost, contiguous and branch-free (the quantizer branch is
    outside it), so the compiler vectorises it.
    """
    nb = X.shape[2] if qcode == 3 else 0  # scratch only the logarithmic coupling uses
    _couple_any(X, V, KV, tails, heads, w, al, be, de, qcode, np.empty(nb), np.empty(nb))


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
):
    """Integrate one block of runs over the whole horizon (the hot loop; long by necessity).

    Stage ``i`` has state ``(XS_i, VS_i)`` (stage 0: ``(X, V)`` itself) and slopes
    ``(VS_i, KV_i)``; every update is a flat loop over ``N dim nb`` contiguous entries.
    """
    N, dim, nb = X.shape
    s = bw.size
    M = N * dim * nb
    VS = np.empty((s, N, dim, nb))
    KV = np.empty((s, N, dim, nb))
    XS = np.empty((N, dim, nb))
    U = np.zeros((N, dim, nb))
    AX, AV = np.empty(M), np.empty(M)
    QX, QV = np.empty(nb), np.empty(nb)  # scratch of _couple_log
    ok = np.ones(nb, dtype=np.bool_)
    alive = np.ones(nb, dtype=np.bool_)
    x, v, xs = X.reshape(M), V.reshape(M), XS.reshape(M)
    vsf, kvf = VS.reshape((s, M)), KV.reshape((s, M))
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
            _couple_any(X, V, U, tails, heads, w, al, be, de, qcode, QX, QV)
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
                _couple_any(Xi, Vi, KV[i], tails, heads, w, al, be, de, qcode, QX, QV)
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


@njit(cache=True, error_model="numpy", inline="always")
def _stop_code(x, v, thr):
    """Why an entry pair stops a run: 0 in bounds, 1 ``|x| > thr``, 2 ``|v| > thr``,
    3 not finite (``STOP_REASONS``; the highest code of an agent's entries is reported)."""
    if not (math.isfinite(x) and math.isfinite(v)):
        return 3
    if abs(x) > thr:
        return 1
    return 2 if abs(v) > thr else 0


@njit(cache=True, error_model="numpy")
def agent_stop_code(x, v, thr):
    """:func:`_stop_code` of one agent: the highest over its entries ``x``, ``v`` ``(dim,)``."""
    code = 0
    for c in range(x.size):
        code = max(code, _stop_code(x[c], v[c], thr))
    return code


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
                code = max(code, _stop_code(X[n, c, b], V[n, c, b], thr))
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


# ------------------------------------------------------------------- one run (CSR by head)
@njit(cache=True, error_model="numpy", inline="always")
def _f_node(mcode, mp, Y, o, r, dim, dp):
    """``f_r`` of the node whose ``x`` starts at ``Y[o]`` and ``v`` at ``Y[o + dp]``."""
    if mcode == 1:
        v1 = Y[o + dp]
        if r == 0:
            l = mp[4] * v1 + 0.5 * (mp[3] - mp[4]) * (abs(v1 + 1.0) - abs(v1 - 1.0))
            return mp[0] * (-v1 + Y[o + dp + 1] - l)
        if r == 1:
            return mp[1] * (v1 - Y[o + dp + 1] + Y[o + dp + 2])
        return -mp[2] * Y[o + dp + 1]
    if mcode == 2:
        s = 0.0
        for c in range(dim):
            s = s + mp[r * dim + c] * Y[o + c]
        for c in range(dim):
            s = s + mp[dim * dim + r * dim + c] * Y[o + dp + c]
        return s
    return 0.0


@njit(cache=True, error_model="numpy", inline="always")
def padded_dim(dim):
    """Slots per half-row of the interleaved state: ``dim`` padded so ``2 dp`` fills vectors
    (compiled so that :func:`_dims` folds it into a constant; callable from Python too)."""
    return dim if dim <= 2 else (dim + 3) // 4 * 4


@njit(cache=True, error_model="numpy", inline="always")
def _dims(dim_tag):
    """``(dim, dp, D)`` fixed at compile time by the length of ``dim_tag``: the component loops
    unroll (a runtime ``dim`` made the gather 2.5 times slower)."""
    dim = len(dim_tag)
    dp = padded_dim(dim)
    return dim, dp, 2 * dp


@njit(cache=True, error_model="numpy", inline="always")
def _edge_terms(qf, G, ne, dim, w, q0, al, be, de):
    """Rows ``0..dim-1`` of ``G`` become the edge terms ``w (alpha qf(dx) + beta qf(dv))``
    (``G`` holds ``dx`` in rows ``0..dim-1``, ``dv`` in ``dim..2 dim-1``): flat, vectorised."""
    ww = w[q0 : q0 + ne]
    for c in range(dim):
        gx = G[c * ne : (c + 1) * ne]
        gv = G[(dim + c) * ne : (dim + c + 1) * ne]
        for t in range(ne):
            gx[t] = ww[t] * (al * qf(gx[t], de) + be * qf(gv[t], de))


@njit(cache=True, error_model="numpy", inline="always")
def _q_none(a, d):
    return a


@njit(cache=True, error_model="numpy", inline="always")
def _slope_row(mcode, mp, Ys, o, K, ko, dim, dp):
    """``K[ko : ko + 2 dp] = [v, f(x, v)]`` for the node row at ``Ys[o]`` (the v pads copied as
    0; the f pads left alone, 0)."""
    for c in range(dp):
        K[ko + c] = Ys[o + dp + c]
    if mcode == 1:  # Chua: the three components at once (_f_node's expressions)
        v1, v2, v3 = Ys[o + dp], Ys[o + dp + 1], Ys[o + dp + 2]
        l = mp[4] * v1 + 0.5 * (mp[3] - mp[4]) * (abs(v1 + 1.0) - abs(v1 - 1.0))
        K[ko + dp] = mp[0] * (-v1 + v2 - l)
        K[ko + dp + 1] = mp[1] * (v1 - v2 + v3)
        K[ko + dp + 2] = -mp[2] * v2
    else:
        for c in range(dim):
            K[ko + dp + c] = _f_node(mcode, mp, Ys, o, c, dim, dp)


@njit(cache=True, error_model="numpy", inline="always")
def _csr_terms(qcode, Ys, tails, heads, w, q0, q1, al, be, de, G, dim, dp, D):
    """Rows ``0..dim-1`` of ``G`` become the protocol terms of the in-edges ``q0 <= p < q1``
    (CSR order), ``G[c (q1 - q0) + p - q0] = w (alpha Q(x_j - x_i) + beta Q(v_j - v_i))`` of
    component ``c``, in two passes:

    1. a loop over the edges gathers each tail's row (prefetched ``_PREFETCH`` edges ahead, so
       many cache misses are in flight) and stores the differences component-major;
    2. one flat, vectorised loop per quantizer turns them into the terms (inside the gather
       loop the quantizers ran scalar).
    """
    ne = q1 - q0
    for p in range(q0, q1):  # (a node-major loop here measured 15-20 % slower)
        _prefetch(Ys, tails[min(p + _PREFETCH, q1 - 1)] * D)
        oj, oi, t = tails[p] * D, heads[p] * D, p - q0
        for c in range(dim):
            G[c * ne + t] = Ys[oj + c] - Ys[oi + c]
            G[(dim + c) * ne + t] = Ys[oj + dp + c] - Ys[oi + dp + c]
    if qcode == 1:
        _edge_terms(_q_uniform, G, ne, dim, w, q0, al, be, de)
    elif qcode == 2:
        _edge_terms(_q_midtread, G, ne, dim, w, q0, al, be, de)
    elif qcode == 3:
        _edge_terms(_q_log, G, ne, dim, w, q0, al, be, de)
    else:
        _edge_terms(_q_none, G, ne, dim, w, q0, al, be, de)


@njit(cache=True, error_model="numpy", inline="always")
def _csr_scatter(K, heads, q0, q1, kb, G, dim, dp, D):
    """Add the terms of :func:`_csr_terms` onto their heads' slopes
    ``K[heads[p] D - kb + dp + c]`` (which hold ``f``) in edge order: a scatter, no per-node
    loop of variable length to mispredict, and ``k_v = f + term_1 + term_2 + ...`` in
    increasing edge index, as in every other kernel."""
    ne = q1 - q0
    for t in range(ne):
        kh = heads[q0 + t] * D - kb + dp
        for c in range(dim):
            K[kh + c] += G[c * ne + t]


@njit(cache=True, error_model="numpy", inline="always")
def _csr_chunk(
    lo, hi, dim_tag, Ys, Y, Yn, ACC, indptr, tails, heads, w, al, be, de, qcode, mcode, mp, ha,
    bi, first, last, h, thr, G, K,
):  # fmt: skip
    """One stage for the nodes ``lo <= n < hi``: slopes ``k`` at the stage state ``Ys``.

    All state arrays are flat ``(N D,)`` views of ``(N, D)`` rows ``[x, 0.., v, 0..]``. Passes
    over the chunk (its edge and node data stay in cache between them): the protocol terms of
    its in-edges (:func:`_csr_terms`); the slopes ``K = [v, f]`` of its nodes and the terms
    added onto them (:func:`_csr_scatter`); the stage update over its rows, flat:
    ``Yn = Y + ha k`` and ``ACC (+)= bi k``, at the last stage ``Y = Y + h (ACC + bi k)`` in
    place; eight entries at a time with non-temporal stores where the arrays are line-aligned
    (the rows are written once and read back only at the next stage, from memory anyway).

    Returns the lowest node whose new state is not finite or exceeds ``thr`` (last stage),
    else ``-1``.
    """
    dim, dp, D = _dims(dim_tag)
    b0, b1 = lo * D, hi * D
    q0, q1 = indptr[lo], indptr[hi]
    _csr_terms(qcode, Ys, tails, heads, w, q0, q1, al, be, de, G, dim, dp, D)
    for n in range(lo, hi):  # K = [v, f] (K's pads are never written: they stay 0)
        _slope_row(mcode, mp, Ys, n * D, K, n * D - b0, dim, dp)
    _csr_scatter(K, heads, q0, q1, b0, G, dim, dp, D)
    # the update: scalar up to the first line boundary, lines of 8, scalar after the last one
    lines = ((_addr(Y) | _addr(Yn) | _addr(ACC)) & 63) == 0
    m0 = min(b1, (b0 + 7) // 8 * 8) if lines else b1
    m1 = max(m0, b1 // 8 * 8) if lines else b1
    ok = True
    for part in range(3):
        s0, s1 = (b0, m0) if part == 0 else ((m0, m1) if part == 1 else (m1, b1))
        if part == 1:
            if last:
                for m in range(s0, s1, 8):
                    ok = ok & _rows_last(ACC, Y, K, m, m - b0, bi, h, thr, first)
            elif first:
                for m in range(s0, s1, 8):
                    _rows_first(ACC, Yn, Y, K, m, m - b0, bi, ha)
            else:
                for m in range(s0, s1, 8):
                    _rows_stage(ACC, Yn, Y, K, m, m - b0, bi, ha)
        elif last:
            for m in range(s0, s1):
                y = Y[m] + h * (bi * K[m - b0] if first else ACC[m] + bi * K[m - b0])
                Y[m] = y
                ok = ok & (abs(y) <= thr)
        else:
            for m in range(s0, s1):
                ACC[m] = bi * K[m - b0] if first else ACC[m] + bi * K[m - b0]
                Yn[m] = Y[m] + ha * K[m - b0]
    _sfence()
    if not ok:
        for m in range(b0, b1):
            if not (abs(Y[m]) <= thr):
                return m // D
    return -1


@njit(cache=True, error_model="numpy")
def _csr_serial(
    Y2, dim_tag, B1, B2, ACC, indptr, tails, heads, w, al, be, de, qcode, mcode, mp, A, bw, dt,
    n_steps, save_every, thr, out_x, out_v, s_idx,
):  # fmt: skip
    """The whole horizon of one small-graph run in one serial compiled loop.

    The same arithmetic as :func:`_csr_chunk`, organised for small graphs: the slopes of all
    nodes in one flat array ``K`` (``K = [v_s, f + coupling]`` per node), the edges in CSR order
    (so each head's sum runs in edge order) and every update one flat loop over ``N 2 dp``.
    """
    dim, dp, D = _dims(dim_tag)
    N = Y2.shape[0]
    M = N * D
    Y = Y2.reshape(M)
    s = bw.size
    K = np.zeros(M)
    L = tails.size
    G = np.empty(2 * dim * L if qcode == 3 else 0)  # the logarithmic coupling's _csr_terms
    ok = True
    for step in range(n_steps):
        cur = Y
        if s == 1:  # Euler updates Y in its only stage: neighbours must read a copy
            B2[:] = Y
            cur = B2
        for i in range(s):
            nxt = B1 if i % 2 == 0 else B2
            for n in range(N):
                _slope_row(mcode, mp, cur, n * D, K, n * D, dim, dp)
            # one loop per quantizer (a branch inside the hot loop costs about 20 %)
            if qcode == 1:
                for p in range(tails.size):
                    oj, oi, wp = tails[p] * D, heads[p] * D, w[p]
                    for c in range(dim):
                        qx = _q_uniform(cur[oj + c] - cur[oi + c], de)
                        qv = _q_uniform(cur[oj + dp + c] - cur[oi + dp + c], de)
                        K[oi + dp + c] += wp * (al * qx + be * qv)
            elif qcode == 2:
                for p in range(tails.size):
                    oj, oi, wp = tails[p] * D, heads[p] * D, w[p]
                    for c in range(dim):
                        qx = _q_midtread(cur[oj + c] - cur[oi + c], de)
                        qv = _q_midtread(cur[oj + dp + c] - cur[oi + dp + c], de)
                        K[oi + dp + c] += wp * (al * qx + be * qv)
            elif qcode == 3:  # the vectorised passes (scalar ln/exp were 4x slower)
                _csr_terms(qcode, cur, tails, heads, w, 0, L, al, be, de, G, dim, dp, D)
                _csr_scatter(K, heads, 0, L, 0, G, dim, dp, D)
            else:
                for p in range(tails.size):
                    oj, oi, wp = tails[p] * D, heads[p] * D, w[p]
                    for c in range(dim):
                        qx = cur[oj + c] - cur[oi + c]
                        qv = cur[oj + dp + c] - cur[oi + dp + c]
                        K[oi + dp + c] += wp * (al * qx + be * qv)
            bi = bw[i]
            if i == s - 1:  # the update and the divergence check in one pass (pads stay 0)
                ok = True
                if i == 0:
                    for m in range(M):
                        y = Y[m] + dt * (bi * K[m])
                        Y[m] = y
                        ok = ok & (abs(y) <= thr)
                else:
                    for m in range(M):
                        y = Y[m] + dt * (ACC[m] + bi * K[m])
                        Y[m] = y
                        ok = ok & (abs(y) <= thr)
            else:
                ha = dt * A[i + 1, i]
                if i == 0:
                    for m in range(M):
                        ACC[m] = bi * K[m]
                        nxt[m] = Y[m] + ha * K[m]
                else:
                    for m in range(M):
                        ACC[m] = ACC[m] + bi * K[m]
                        nxt[m] = Y[m] + ha * K[m]
            cur = nxt
        if not ok:  # find the lowest offending agent (rare: only at the stop)
            bad = -1
            for n in range(N):
                for c in range(dim):
                    if not (abs(Y[n * D + c]) <= thr and abs(Y[n * D + dp + c]) <= thr):
                        bad = n
                if bad >= 0:
                    code = 0
                    for c in range(dim):
                        code = max(code, _stop_code(Y[bad * D + c], Y[bad * D + dp + c], thr))
                    return code, step + 1, bad, s_idx
        if (step + 1) % save_every == 0 or step + 1 == n_steps:
            for n in range(N):
                for c in range(dim):
                    out_x[s_idx, n, c] = Y2[n, c]
                    out_v[s_idx, n, c] = Y2[n, dp + c]
            s_idx += 1
    return 0, -1, -1, s_idx


@njit(cache=True, error_model="numpy", parallel=True)
def csr_step(Y2, dim_tag, B1, B2, ACC, indptr, tails, heads, w, al, be, de, qcode, mcode, mp, A,
             bw, dt, thr, chunks, nt):  # fmt: skip
    """One step of a large-graph run, every stage split over threads by node ranges.

    ``Y2`` ``(N, 2 dp)`` (see :func:`pack_state`) is updated in place; ``B1``, ``B2``, ``ACC``
    are flat zero-initialised scratch of its size (line-aligned, see :func:`aligned_zeros`, for
    the non-temporal stores; other arrays take the scalar path); ``dim_tag`` is a tuple of
    ``dim`` floats (:func:`dim_tag`), whose length fixes ``dim`` at compile time; ``chunks``
    ``(C + 1,)`` node-range bounds (about equal edge counts, small enough that a chunk's edge
    data stay in cache). Returns the lowest diverged node or ``-1``.
    """
    dim, _, D = _dims(dim_tag)
    Y = Y2.reshape(Y2.size)
    s = bw.size
    nch = chunks.size - 1
    bad = np.full(nch, -1, dtype=np.int64)
    most, most_nodes = 0, 0
    for ch in range(nch):
        most = max(most, indptr[chunks[ch + 1]] - indptr[chunks[ch]])
        most_nodes = max(most_nodes, chunks[ch + 1] - chunks[ch])
    GG = np.empty((nt, 2 * dim * most))  # per-thread scratch: edge differences and terms
    KK = np.zeros((nt, D * most_nodes + 8))  # per-thread slopes of a chunk's rows
    cur = Y
    if s == 1:  # Euler updates Y in its only stage: neighbours must read a copy
        B2[:] = Y
        cur = B2
    for i in range(s):
        nxt = B1 if i % 2 == 0 else B2
        ha = dt * A[i + 1, i] if i + 1 < s else 0.0
        for th in prange(nt):  # thread-task th owns chunks th, th + nt, ... and scratch th
            G, K = GG[th], KK[th]
            for ch in range(th, nch, nt):
                bad[ch] = _csr_chunk(
                    chunks[ch], chunks[ch + 1], dim_tag, cur, Y, nxt, ACC, indptr, tails, heads,
                    w, al, be, de, qcode, mcode, mp, ha, bw[i], i == 0, i == s - 1, dt, thr, G, K,
                )  # fmt: skip
        cur = nxt
    for ch in range(nch):
        if bad[ch] >= 0:
            return bad[ch]
    return -1


def csr_chunks(indptr, edges_per_chunk=8192, nodes_per_chunk=8192, min_chunks=1):
    """Node-range bounds ``(C + 1,)``: chunks of about ``edges_per_chunk`` in-edges, at least
    ``min_chunks`` of them (one per thread, where the edges allow) and none of more than
    ``nodes_per_chunk`` nodes (a run of nodes without in-edges would otherwise make one chunk,
    and the per-thread slopes buffer, as large as the graph). A node's in-edges are never
    split: a hub's chunk holds them all."""
    N, L = indptr.size - 1, int(indptr[-1])
    nch = max(1, min(N, max(L // edges_per_chunk, min_chunks)))
    targets = np.linspace(0, L, nch + 1)
    b = np.searchsorted(indptr, targets, side="left").astype(np.int64)
    b[0], b[-1] = 0, N
    return np.unique(np.concatenate([b, np.arange(0, N, nodes_per_chunk, dtype=np.int64)]))


def dim_tag(dim):
    """The tuple whose length tells the CSR kernels ``dim`` at compile time."""
    return (0.0,) * dim


def aligned_zeros(n):
    """``np.zeros(n)`` whose data start on a 64-byte boundary (a padded row is one line)."""
    raw = np.zeros(n + 8)
    off = (-raw.ctypes.data % 64) // 8
    return raw[off : off + n]


def pack_state(X, V):
    """Interleave ``X``, ``V`` ``(N, dim)`` into ``Y`` ``(N, 2 dp)``: ``[x, 0.., v, 0..]``.

    For ``dim = 3`` a row is 8 floats, one 64-byte cache line (``Y`` is line-aligned): one
    gather brings both states of a tail.
    """
    N, dim = X.shape
    dp = padded_dim(dim)
    Y = aligned_zeros(N * 2 * dp).reshape(N, 2 * dp)
    Y[:, :dim], Y[:, dp : dp + dim] = X, V
    return Y


def csr_by_head(tails, heads, w, N):
    """In-edges sorted by head, stably (so a head's sum runs in edge order): CSR arrays.

    Returns ``indptr`` ``(N + 1,)``, ``tails``, ``heads`` (``int32`` when ``N`` and ``L`` are
    below ``2^31``, else ``int64``) and ``w`` in head order.
    """
    order = np.argsort(heads, kind="stable")
    small = max(N, len(tails)) < 2**31  # int32 indices: half the index traffic of a stage
    itype = np.int32 if small else np.int64
    indptr = np.zeros(N + 1, dtype=itype)
    np.cumsum(np.bincount(heads, minlength=N), out=indptr[1:])
    sort = lambda a, t=None: np.ascontiguousarray(a[order], dtype=t)  # noqa: E731
    return indptr, sort(tails, itype), sort(heads, itype), sort(w)


def integrate_csr(
    X,
    V,
    indptr,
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
    thr,
    out_x,
    out_v,
    parallel=False,
    s_idx=1,
    save_initial=True,
):
    """Integrate one run, in place; in-edges sorted by head (CSR, see :func:`csr_by_head`).

    ``X``, ``V`` are ``(N, dim)``; ``indptr`` ``(N+1,)``, ``tails``, ``heads`` and ``w`` the
    in-edges in head order; ``A`` must have only a sub-diagonal. ``out_x``/``out_v`` are
    ``(S, N, dim)``; the initial state goes to index 0 (``save_initial``; a continuation chunk
    passes False), saves to ``s_idx, s_idx + 1, ...``. ``parallel``: split every stage over the
    threads (large graphs; a Python loop over steps drives the compiled step, which costs
    nothing there); otherwise the whole horizon is one serial compiled loop. Returns
    ``(status, stop_step, stop_agent, next_s_idx)``; ``X``, ``V`` hold the final state.
    """
    dim = X.shape[1]
    Y = pack_state(X, V)
    dp = Y.shape[1] // 2
    B1, B2, ACC = aligned_zeros(Y.size), aligned_zeros(Y.size), aligned_zeros(Y.size)
    tag = dim_tag(dim)
    if save_initial:
        out_x[0], out_v[0] = X, V
    res = (0, -1, -1, s_idx)
    if not parallel:
        res = _csr_serial(
            Y, tag, B1, B2, ACC, indptr, tails, heads, w, al, be, de, qcode, mcode, mp, A, bw, dt,
            n_steps, save_every, thr, out_x, out_v, s_idx,
        )  # fmt: skip
    else:
        nt = numba.get_num_threads()
        chunks = csr_chunks(indptr, min_chunks=nt)
        for step in range(n_steps):
            bad = csr_step(Y, tag, B1, B2, ACC, indptr, tails, heads, w, al, be, de, qcode, mcode,
                           mp, A, bw, dt, thr, chunks, nt)  # fmt: skip
            if bad >= 0:
                code = agent_stop_code(Y[bad, :dim], Y[bad, dp : dp + dim], thr)
                res = (int(code), step + 1, int(bad), s_idx)
                break
            if (step + 1) % save_every == 0 or step + 1 == n_steps:
                out_x[s_idx], out_v[s_idx] = Y[:, :dim], Y[:, dp : dp + dim]
                s_idx += 1
            res = (0, -1, -1, s_idx)
    X[:], V[:] = Y[:, :dim], Y[:, dp : dp + dim]
    return res
