# mypy: disable-error-code="no-untyped-def"
# (numba kernels are typed by numba at compile time; their array arguments are documented.)
"""Hand-written LLVM IR for the CSR kernels: bitcasts, prefetch, alignment, fences and
the eight-wide non-temporal row stores of a stage (x86: ``sfence``; other targets: a
sequentially consistent fence).
"""

from __future__ import annotations

from typing import Any

from llvmlite import binding as llvm  # type: ignore[import-untyped]
from llvmlite import ir
from numba import types
from numba.core import cgutils
from numba.extending import intrinsic

__all__ = [
    "PREFETCH",
    "addr",
    "copy4",
    "diff8",
    "f2i",
    "fma",
    "i2f",
    "prefetch",
    "put4",
    "rows_first",
    "rows_last",
    "rows_stage",
    "sfence",
    "term4",
]


def _f2i_typing(typingctx, x):
    """The bits of a float64 as an int64 (an LLVM bitcast, which vectorises)."""
    return types.int64(types.float64), lambda ctx, b, sig, args: b.bitcast(args[0], ir.IntType(64))


def _i2f_typing(typingctx, x):
    """The float64 with the bits of an int64."""
    return types.float64(types.int64), lambda ctx, b, sig, args: b.bitcast(args[0], ir.DoubleType())


f2i: Any = intrinsic(_f2i_typing)


i2f: Any = intrinsic(_i2f_typing)


def _fma_typing(typingctx, a, b, c):
    """``a b + c`` rounded once (``llvm.fma.f64``; the loop vectoriser widens it), where
    numba, which does not contract without ``fastmath``, would round twice."""

    def codegen(context, builder, sig, args):
        fnty = ir.FunctionType(ir.DoubleType(), [ir.DoubleType()] * 3)
        fn = cgutils.get_or_insert_function(builder.module, fnty, "llvm.fma.f64")
        return builder.call(fn, args)

    return types.float64(types.float64, types.float64, types.float64), codegen


fma: Any = intrinsic(_fma_typing)


def _prefetch_typing(typingctx, arr, idx):
    """Hint the cache to fetch ``arr[idx]`` (``llvm.prefetch``, read, keep): a random gather
    issued this way ``PREFETCH`` edges ahead overlaps its memory latency with the work."""

    def codegen(context, builder, sig, args):
        ary = context.make_array(sig.args[0])(context, builder, args[0])
        i8p = ir.PointerType(ir.IntType(8))
        fnty = ir.FunctionType(ir.VoidType(), [i8p, ir.IntType(32), ir.IntType(32), ir.IntType(32)])
        fn = cgutils.get_or_insert_function(builder.module, fnty, "llvm.prefetch.p0")
        ptr = builder.bitcast(builder.gep(ary.data, [args[1]]), i8p)
        builder.call(fn, [ptr, *(ir.Constant(ir.IntType(32), v) for v in (0, 3, 1))])
        return context.get_dummy_value()

    return types.void(arr, idx), codegen


prefetch: Any = intrinsic(_prefetch_typing)


#: How many in-edges ahead the CSR kernels prefetch the tail's state row.
PREFETCH = 32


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


addr: Any = intrinsic(_addr_typing)


sfence: Any = intrinsic(_sfence_typing)


rows_first: Any = intrinsic(_rows_stage_typing(first=True))
rows_first.__doc__ = "The first stage's eight entries (see `_rows_stage_typing`)."


rows_stage: Any = intrinsic(_rows_stage_typing(first=False))
rows_stage.__doc__ = "A later non-final stage's eight entries (see `_rows_stage_typing`)."


rows_last: Any = intrinsic(_rows_last_typing)


_V4 = ir.VectorType(ir.DoubleType(), 4)


def _v4(context, builder, aryty, ary, idx):
    """Pointer to the 4 doubles ``ary[idx : idx + 4]`` as one ``<4 x double>``."""
    a = context.make_array(aryty)(context, builder, ary)
    return builder.bitcast(builder.gep(a.data, [idx]), _V4.as_pointer())


# The small-graph loop's rows move as vectors of four (the width the loop vectoriser picks for
# its flat loops): a vector load of data just written by narrower stores cannot be forwarded
# from them and waits until they reach the cache, about the cost of a whole stage's arithmetic.
def _diff8_typing(typingctx, out, o, z, j, i):
    """``out[o : o + 8] = z[j : j + 8] - z[i : i + 8]``: two rows' difference, the same IEEE
    subtractions lane by lane, in two vectors of four."""

    def codegen(context, builder, sig, args):
        out_, o_, z_, j_, i_ = args
        for h in (0, 4):
            off = lambda x, h=h: builder.add(x, ir.Constant(x.type, h))  # noqa: E731
            a = builder.load(_v4(context, builder, sig.args[2], z_, off(j_)), align=8)
            b = builder.load(_v4(context, builder, sig.args[2], z_, off(i_)), align=8)
            pout = _v4(context, builder, sig.args[0], out_, off(o_))
            builder.store(builder.fsub(a, b), pout, align=8)
        return context.get_dummy_value()

    return types.void(out, o, z, j, i), codegen


def _put4_typing(typingctx, k, o, a, b, c, d):
    """``k[o : o + 4] = [a, b, c, d]`` as one vector store."""

    def codegen(context, builder, sig, args):
        v = ir.Constant(_V4, ir.Undefined)
        for r in range(4):
            x = context.cast(builder, args[2 + r], sig.args[2 + r], types.float64)
            v = builder.insert_element(v, x, ir.Constant(_I32, r))
        builder.store(v, _v4(context, builder, sig.args[0], args[0], args[1]), align=8)
        return context.get_dummy_value()

    return types.void(k, o, a, b, c, d), codegen


def _term4_typing(typingctx, k, o, g, i, w, al, be, lanes):
    """``k[o : o + 4] += w (al g[i : i + 4] + be g[i + 4 : i + 8])`` on the first ``lanes``
    lanes (the others get ``+0.0``): one edge's coupling terms from its quantized row
    difference ``[Q(dx), Q(dv)]``, the IEEE operations of ``k[o + c] += w (al qx + be qv)``
    lane by lane."""

    def codegen(context, builder, sig, args):
        k_, o_, g_, i_ = args[:4]
        w_, al_, be_ = (
            context.cast(builder, args[n], sig.args[n], types.float64) for n in (4, 5, 6)
        )
        lanes_ = context.cast(builder, args[7], sig.args[7], types.int64)
        ty = sig.args[2]
        qx = builder.load(_v4(context, builder, ty, g_, i_), align=8)
        qv = builder.load(
            _v4(context, builder, ty, g_, builder.add(i_, ir.Constant(i_.type, 4))), align=8
        )

        def splat(x, t=_V4):
            v = builder.insert_element(ir.Constant(t, ir.Undefined), x, ir.Constant(_I32, 0))
            return builder.shuffle_vector(
                v, ir.Constant(t, ir.Undefined), ir.Constant(ir.VectorType(_I32, 4), [0] * 4)
            )

        t = builder.fmul(
            splat(w_), builder.fadd(builder.fmul(splat(al_), qx), builder.fmul(splat(be_), qv))
        )
        i64x4 = ir.VectorType(ir.IntType(64), 4)
        live = builder.icmp_signed("<", ir.Constant(i64x4, [0, 1, 2, 3]), splat(lanes_, i64x4))
        t = builder.select(live, t, ir.Constant(_V4, [0.0] * 4))
        pk = _v4(context, builder, sig.args[0], k_, o_)
        builder.store(builder.fadd(builder.load(pk, align=8), t), pk, align=8)
        return context.get_dummy_value()

    return types.void(k, o, g, i, w, al, be, lanes), codegen


def _copy4_typing(typingctx, k, o, z, j):
    """``k[o : o + 4] = z[j : j + 4]``, one vector load and store."""

    def codegen(context, builder, sig, args):
        v = builder.load(_v4(context, builder, sig.args[2], args[2], args[3]), align=8)
        builder.store(v, _v4(context, builder, sig.args[0], args[0], args[1]), align=8)
        return context.get_dummy_value()

    return types.void(k, o, z, j), codegen


copy4: Any = intrinsic(_copy4_typing)


diff8: Any = intrinsic(_diff8_typing)


term4: Any = intrinsic(_term4_typing)


put4: Any = intrinsic(_put4_typing)
