# mypy: disable-error-code="no-untyped-def"
# (numba kernels are typed by numba at compile time; their array arguments are documented.)
"""One run, in-edges sorted by head (CSR): state interleaved per node ``Y = [x_i, v_i]`` of
shape ``(N, 2 dp)``, ``dim`` fixed at compile time ([dim_tag][edgeagree.kernels.csr.dim_tag]).
Small graphs run the whole horizon in one compiled serial loop; large ones split every stage
over the threads by node ranges (see the package docstring).
"""

from __future__ import annotations

import numba
import numpy as np
from numba import njit, prange

from .batch import chain_tableau
from .llvm import (
    PREFETCH,
    addr,
    copy4,
    diff8,
    prefetch,
    put4,
    rows_first,
    rows_last,
    rows_stage,
    sfence,
    term4,
)
from .logcells import cells8, cells_for, evaluations, worth_building
from .scalar import (
    agent_stop_code,
    q_log,
    q_midtread,
    q_none,
    q_uniform,
    q_uniform_r,
    qu_brackets,
    stop_code,
)

__all__ = [
    "aligned_zeros",
    "csr_by_head",
    "csr_chunks",
    "csr_step",
    "dim_tag",
    "integrate_csr",
    "pack_state",
    "padded_dim",
    "single_cells",
]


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
    (compiled so that `_dims()` folds it into a constant; callable from Python too)."""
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
def _chua(zeta, tau, chi, a, b, v1, v2, v3):
    """Chua's ``f(v)`` (`_f_node()`'s expressions, in its order), of scalars only."""
    l = b * v1 + 0.5 * (a - b) * (abs(v1 + 1.0) - abs(v1 - 1.0))
    return zeta * (-v1 + v2 - l), tau * (v1 - v2 + v3), -chi * v2


@njit(cache=True, error_model="numpy", inline="always")
def _slope_row(mcode, mp, Ys, o, K, ko, dim, dp):
    """``K[ko : ko + 2 dp] = [v, f(x, v)]`` for the node row at ``Ys[o]`` (the v pads copied as
    0; the f pads left alone, 0)."""
    for c in range(dp):
        K[ko + c] = Ys[o + dp + c]
    if mcode == 1:  # Chua: the three components at once (_f_node's expressions)
        v1, v2, v3 = Ys[o + dp], Ys[o + dp + 1], Ys[o + dp + 2]
        f1, f2, f3 = _chua(mp[0], mp[1], mp[2], mp[3], mp[4], v1, v2, v3)
        K[ko + dp], K[ko + dp + 1], K[ko + dp + 2] = f1, f2, f3
    else:
        for c in range(dim):
            K[ko + dp + c] = _f_node(mcode, mp, Ys, o, c, dim, dp)


@njit(cache=True, error_model="numpy", inline="always")
def _edge_terms_r(G, ne, dim, w, q0, al, be, de, hd, r1, r2):
    """`_edge_terms()` of the uniform map by the brackets ``(hd, r1, r2)`` of ``1 / de``
    (`qu_brackets`; `q_uniform_r`: two multiplications instead of a division); returns
    whether every entry was sure (else ``G`` holds unspecified values, and the caller gathers
    and divides again)."""
    sure = True
    ww = w[q0 : q0 + ne]
    for c in range(dim):
        gx = G[c * ne : (c + 1) * ne]
        gv = G[(dim + c) * ne : (dim + c + 1) * ne]
        for t in range(ne):
            qx, sx = q_uniform_r(gx[t], de, hd, r1, r2)
            qv, sv = q_uniform_r(gv[t], de, hd, r1, r2)
            gx[t] = ww[t] * (al * qx + be * qv)
            sure = sure & sx & sv
    return sure


@njit(cache=True, error_model="numpy", inline="always")
def _csr_gather(Ys, tails, heads, q0, q1, G, dim, dp, D):
    """`_csr_terms()`' first pass: the differences of the in-edges ``q0 <= p < q1``,
    component-major in ``G``, each tail's row prefetched ``PREFETCH`` edges ahead (so many
    cache misses are in flight)."""
    ne = q1 - q0
    for p in range(q0, q1):  # (a node-major loop here measured 15-20 % slower)
        prefetch(Ys, tails[min(p + PREFETCH, q1 - 1)] * D)
        oj, oi, t = tails[p] * D, heads[p] * D, p - q0
        for c in range(dim):
            G[c * ne + t] = Ys[oj + c] - Ys[oi + c]
            G[(dim + c) * ne + t] = Ys[oj + dp + c] - Ys[oi + dp + c]


@njit(cache=True, error_model="numpy", inline="always")
def _csr_terms(qcode, Ys, tails, heads, w, q0, q1, al, be, de, G, dim, dp, D):
    """Rows ``0..dim-1`` of ``G`` become the protocol terms of the in-edges ``q0 <= p < q1``
    (CSR order), ``G[c (q1 - q0) + p - q0] = w (alpha Q(x_j - x_i) + beta Q(v_j - v_i))`` of
    component ``c``, in two passes:

    1. a loop over the edges gathers each tail's row and stores the differences
       component-major (`_csr_gather()`);
    2. one flat, vectorised loop per quantizer turns them into the terms (inside the gather
       loop the quantizers ran scalar). The uniform map multiplies (`_edge_terms_r()`); where
       it was not sure of some entry of the chunk (a few in 10^15), the chunk is gathered
       again and divided, so the bits are `q_uniform`'s either way.
    """
    ne = q1 - q0
    _csr_gather(Ys, tails, heads, q0, q1, G, dim, dp, D)
    if qcode == 1:
        hd, r1, r2, fast = qu_brackets(de)
        if not (fast and _edge_terms_r(G, ne, dim, w, q0, al, be, de, hd, r1, r2)):
            if fast:  # G holds the terms: the differences again
                _csr_gather(Ys, tails, heads, q0, q1, G, dim, dp, D)
            _edge_terms(q_uniform, G, ne, dim, w, q0, al, be, de)
    elif qcode == 2:
        _edge_terms(q_midtread, G, ne, dim, w, q0, al, be, de)
    elif qcode == 3:
        _edge_terms(q_log, G, ne, dim, w, q0, al, be, de)
    else:
        _edge_terms(q_none, G, ne, dim, w, q0, al, be, de)


@njit(cache=True, error_model="numpy", inline="always")
def _csr_diffs8(Ys, tails, heads, q0, q1, G):
    """Rows of eight (``D = 8``: ``dim`` 3 or 4): ``G[8 t : 8 t + 8]`` becomes the row
    difference ``[dx, dv]`` of in-edge ``p = q0 + t`` (`edgeagree.kernels.llvm.diff8`: two
    vector loads per row instead of a scalar load per component), each tail's row prefetched
    ``PREFETCH`` edges ahead."""
    for p in range(q0, q1):
        prefetch(Ys, tails[min(p + PREFETCH, q1 - 1)] * 8)
        diff8(G, (p - q0) * 8, Ys, tails[p] * 8, heads[p] * 8)


@njit(cache=True, error_model="numpy", inline="always")
def _csr_rows8(qcode, Ys, tails, heads, q0, q1, de, G, cells):
    """`_csr_diffs8()` and ``G = Q(G)`` over its ``8 (q1 - q0)`` entries in one flat
    vectorised loop (the pad lanes too: their terms are masked in `term4`). The uniform map
    multiplies by the brackets of ``1 / de``; where it was not sure of some entry (a few in
    10^15), the rows are gathered again and divided, so the bits are `q_uniform`'s either
    way. The logarithmic map reads its tables ``cells`` (`single_cells()`) eight entries at a
    time, ``ln``/``exp`` for a group with an entry near a cell bound, or without tables."""
    n8 = 8 * (q1 - q0)
    _csr_diffs8(Ys, tails, heads, q0, q1, G)
    if qcode == 1:
        hd, r1, r2, fast = qu_brackets(de)
        sure = fast
        if fast:
            for t in range(n8):
                q, st = q_uniform_r(G[t], de, hd, r1, r2)
                G[t] = q
                sure = sure & st
        if not sure:
            if fast:  # G holds the quantized values: the differences again
                _csr_diffs8(Ys, tails, heads, q0, q1, G)
            for t in range(n8):
                G[t] = q_uniform(G[t], de)
    elif qcode == 2:
        for t in range(n8):
            G[t] = q_midtread(G[t], de)
    elif qcode == 3:
        entry, _, level, off, sh = cells
        if sh >= 0:
            for t in range(0, n8, 8):
                if cells8(G, t, entry, level, off, sh):  # some entry near a bound
                    for r in range(t, t + 8):
                        G[r] = q_log(G[r], de)
        else:
            for t in range(n8):
                G[t] = q_log(G[t], de)


@njit(cache=True, error_model="numpy", inline="always")
def _csr_scatter(K, heads, q0, q1, kb, G, dim, dp, D):
    """Add the terms of `_csr_terms()` onto their heads' slopes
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
    bi, first, last, h, thr, G, K, cells,
):  # fmt: skip
    """One stage for the nodes ``lo <= n < hi``: slopes ``k`` at the stage state ``Ys``.

    All state arrays are flat ``(N D,)`` views of ``(N, D)`` rows ``[x, 0.., v, 0..]``. Passes
    over the chunk (its edge and node data stay in cache between them): the quantized
    differences of its in-edges, for rows of one line (``D = 8``) as row differences
    (`_csr_rows8()`), else the protocol terms component-major (`_csr_terms()`); the slopes
    ``K = [v, f]`` of its nodes and the terms added onto them (``term4`` per edge, or
    `_csr_scatter()`); the stage update over its rows, flat:
    ``Yn = Y + ha k`` and ``ACC (+)= bi k``, at the last stage ``Y = Y + h (ACC + bi k)`` in
    place; eight entries at a time with non-temporal stores where the arrays are line-aligned
    (the rows are written once and read back only at the next stage, from memory anyway).

    Returns the lowest node whose new state is not finite or exceeds ``thr`` (last stage),
    else ``-1``.
    """
    dim, dp, D = _dims(dim_tag)
    b0, b1 = lo * D, hi * D
    q0, q1 = indptr[lo], indptr[hi]
    if D == 8:  # rows of one line: the quantized row differences, edge-major
        _csr_rows8(qcode, Ys, tails, heads, q0, q1, de, G, cells)
    else:
        _csr_terms(qcode, Ys, tails, heads, w, q0, q1, al, be, de, G, dim, dp, D)
    for n in range(lo, hi):  # K = [v, f] (K's pads are never written: they stay 0)
        _slope_row(mcode, mp, Ys, n * D, K, n * D - b0, dim, dp)
    if D == 8:  # each edge's terms onto its head, in edge order (+0.0 on the pad lanes)
        for p in range(q0, q1):
            term4(K, heads[p] * 8 - b0 + dp, G, (p - q0) * 8, w[p], al, be, dim)
    else:
        _csr_scatter(K, heads, q0, q1, b0, G, dim, dp, D)
    # the update: scalar up to the first line boundary, lines of 8, scalar after the last one
    lines = ((addr(Y) | addr(Yn) | addr(ACC)) & 63) == 0
    m0 = min(b1, (b0 + 7) // 8 * 8) if lines else b1
    m1 = max(m0, b1 // 8 * 8) if lines else b1
    ok = True
    for part in range(3):
        s0, s1 = (b0, m0) if part == 0 else ((m0, m1) if part == 1 else (m1, b1))
        if part == 1:
            if last:
                for m in range(s0, s1, 8):
                    ok = ok & rows_last(ACC, Y, K, m, m - b0, bi, h, thr, first)
            elif first:
                for m in range(s0, s1, 8):
                    rows_first(ACC, Yn, Y, K, m, m - b0, bi, ha)
            else:
                for m in range(s0, s1, 8):
                    rows_stage(ACC, Yn, Y, K, m, m - b0, bi, ha)
        elif last:
            for m in range(s0, s1):
                y = Y[m] + h * (bi * K[m - b0] if first else ACC[m] + bi * K[m - b0])
                Y[m] = y
                ok = ok & (abs(y) <= thr)
        else:
            for m in range(s0, s1):
                ACC[m] = bi * K[m - b0] if first else ACC[m] + bi * K[m - b0]
                Yn[m] = Y[m] + ha * K[m - b0]
    sfence()
    if not ok:
        for m in range(b0, b1):
            if not (abs(Y[m]) <= thr):
                return m // D
    return -1


@njit(cache=True, error_model="numpy")
def _csr_serial(
    Y2, dim_tag, B1, B2, ACC, indptr, tails, heads, w, al, be, de, qcode, mcode, mp, A, bw, dt,
    n_steps, save_every, thr, out_x, out_v, s_idx, cells,
):  # fmt: skip
    """The whole horizon of one small-graph run in one serial compiled loop.

    The same arithmetic as `_csr_chunk()`, organised for small graphs, where a stage is a
    few hundred operations and any per-stage cost shows: the state and the two stage states
    in one work array ``Z`` (``[Y, B1, B2]``, addressed by offsets: an array variable
    reassigned in the loop costs reference counting at every stage), the slopes of all nodes
    in one flat array ``K`` (``K = [v_s, f + coupling]`` per node); the coupling in three
    passes: the differences of all edges and components gathered into one flat array ``G``,
    quantized in one vectorised loop (the divisions four at a time, the logarithmic tables
    eight entries at a time: 1.7x and 4x the scalar edge loop on the paper's run), then
    weighted, ``w (alpha Q(dx) + beta Q(dv))``, and added onto the heads in CSR order (so
    each head's sum runs in edge order); every update one flat loop over ``N 2 dp``; the
    save test a countdown. ``B1``, ``B2`` are unused (the loop has its own scratch).

    For ``D = 8`` (``dim`` 3 or 4) ``G`` holds each edge's row difference ``[dx, dv]``
    (`edgeagree.kernels.llvm.diff8`) and ``K``'s rows are written a vector of four at a time
    (``copy4``, ``put4``, ``term4``: the terms four lanes at once): the flat loops read them
    back as vectors, and a vector load of data
    just written by scalar stores cannot be forwarded from them (it waits until they reach
    the cache, which cost about as much as the arithmetic). Otherwise ``G`` is
    ``[dx, 0.., dv, 0..]`` component-major, ``dim L`` entries each, padded to a multiple of 8.
    """
    dim, dp, D = _dims(dim_tag)
    N = Y2.shape[0]
    M = N * D
    Y = Y2.reshape(M)
    s = bw.size
    entry, _, level, off, sh = cells
    zeta, tau, chi, ca, cb = (mp[0], mp[1], mp[2], mp[3], mp[4]) if mcode == 1 else (0.0,) * 5
    Z = np.zeros(3 * M)
    Z[:M] = Y
    K = np.zeros(M)
    L = tails.size
    nl = dim * L
    P = (nl + 7) // 8 * 8
    NG = 8 * L if D == 8 else 2 * P
    # G[:NG]: D = 8: the edges' row differences; else [dx, 0.., dv, 0..]. The uniform map
    # writes its result to G[NG:] (it reads G[:NG] again where it was not sure), the others
    # in place: the quantized values start at qo.
    G = np.zeros(2 * NG)
    qo = NG if qcode == 1 else 0
    hde, r1e, r2e, fast = qu_brackets(de)
    T = np.zeros(P)
    WE = np.zeros(P)  # the weights, one per entry of G's first half
    TO, HO = np.empty(L, dtype=np.int64), np.empty(L, dtype=np.int64)
    for p in range(L):
        TO[p], HO[p] = tails[p] * D, heads[p] * D
        for c in range(dim):
            WE[c * L + p] = w[p]
    ok = True
    until_save = save_every
    for step in range(n_steps):
        co = 0
        if s == 1:  # Euler updates Y in its only stage: neighbours must read a copy
            for m in range(M):
                Z[2 * M + m] = Z[m]
            co = 2 * M
        for i in range(s):
            no = M if i % 2 == 0 else 2 * M
            if D == 8:  # rows of two vectors of four: K written a vector at a time
                for n in range(N):
                    o, ko = co + n * 8, n * 8
                    copy4(K, ko, Z, o + 4)
                    if mcode == 1:
                        v1, v2, v3 = Z[o + 4], Z[o + 5], Z[o + 6]
                        f1, f2, f3 = _chua(zeta, tau, chi, ca, cb, v1, v2, v3)
                        put4(K, ko + 4, f1, f2, f3, 0.0)
                    else:
                        put4(K, ko + 4, _f_node(mcode, mp, Z, o, 0, dim, dp),
                             _f_node(mcode, mp, Z, o, 1, dim, dp),
                             _f_node(mcode, mp, Z, o, 2, dim, dp),
                             _f_node(mcode, mp, Z, o, 3, dim, dp) if dim > 3 else 0.0)  # fmt: skip
            else:
                for n in range(N):
                    _slope_row(mcode, mp, Z, co + n * D, K, n * D, dim, dp)
            if D == 8:  # rows of one vector: the edge's row difference in one store
                for p in range(L):
                    diff8(G, p * 8, Z, co + TO[p], co + HO[p])
            else:
                for p in range(L):
                    oj, oi = co + TO[p], co + HO[p]
                    for c in range(dim):
                        G[c * L + p] = Z[oj + c] - Z[oi + c]
                        G[P + c * L + p] = Z[oj + dp + c] - Z[oi + dp + c]
            # G = Q(G): one flat loop per quantizer, vectorised (four or eight entries
            # at a time); written out here, not in a function: an array passed to an inlined
            # function is reference-counted at every call, which cost more than the loop
            if qcode == 1:  # by the brackets of 1 / de, and divided again where not sure
                sure = fast
                if fast:
                    for t in range(NG):
                        q, st = q_uniform_r(G[t], de, hde, r1e, r2e)
                        G[NG + t] = q
                        sure = sure & st
                if not sure:
                    for t in range(NG):
                        G[NG + t] = q_uniform(G[t], de)
            elif qcode == 2:
                for t in range(NG):
                    G[t] = q_midtread(G[t], de)
            elif qcode == 3 and sh >= 0:  # the tables, eight entries at a time
                for t in range(0, NG, 8):
                    if cells8(G, t, entry, level, off, sh):  # some entry near a bound
                        for r in range(t, t + 8):
                            G[r] = q_log(G[r], de)
            elif qcode == 3:
                for t in range(NG):
                    G[t] = q_log(G[t], de)
            if D == 8:  # (+0.0 on the pad lane of dim 3: it stays 0)
                for p in range(L):
                    term4(K, HO[p] + dp, G, qo + p * 8, w[p], al, be, dim)
            else:
                for t in range(P):
                    T[t] = WE[t] * (al * G[qo + t] + be * G[qo + P + t])
                for p in range(L):
                    kh = HO[p] + dp
                    for c in range(dim):
                        K[kh + c] += T[c * L + p]
            bi = bw[i]
            if i == s - 1:  # the update and the divergence check in one pass (pads stay 0)
                ok = True
                if i == 0:
                    for m in range(M):
                        y = Z[m] + dt * (bi * K[m])
                        Z[m] = y
                        ok = ok & (abs(y) <= thr)
                else:
                    for m in range(M):
                        y = Z[m] + dt * (ACC[m] + bi * K[m])
                        Z[m] = y
                        ok = ok & (abs(y) <= thr)
            else:
                ha = dt * A[i + 1, i]
                if i == 0:
                    for m in range(M):
                        ACC[m] = bi * K[m]
                        Z[no + m] = Z[m] + ha * K[m]
                else:
                    for m in range(M):
                        ACC[m] = ACC[m] + bi * K[m]
                        Z[no + m] = Z[m] + ha * K[m]
            co = no
        if not ok:  # find the lowest offending agent (rare: only at the stop)
            Y[:] = Z[:M]
            bad = -1
            for n in range(N):
                for c in range(dim):
                    if not (abs(Y[n * D + c]) <= thr and abs(Y[n * D + dp + c]) <= thr):
                        bad = n
                if bad >= 0:
                    code = 0
                    for c in range(dim):
                        code = max(code, stop_code(Y[bad * D + c], Y[bad * D + dp + c], thr))
                    return code, step + 1, bad, s_idx
        until_save -= 1
        if until_save == 0 or step + 1 == n_steps:
            until_save = save_every
            for n in range(N):
                for c in range(dim):
                    out_x[s_idx, n, c] = Z[n * D + c]
                    out_v[s_idx, n, c] = Z[n * D + dp + c]
            s_idx += 1
    Y[:] = Z[:M]
    return 0, -1, -1, s_idx


def csr_step(Y2, dim_tag, B1, B2, ACC, indptr, tails, heads, w, al, be, de, qcode, mcode, mp, A,
             bw, dt, thr, chunks, nt, cells=None):  # fmt: skip
    """One step of a large-graph run, every stage split over threads by node ranges.

    ``cells``: the logarithmic map's tables (`single_cells()`; ``None``: ``ln``/``exp``).
    The rest is `_csr_step`'s; ``A`` as for `integrate_csr()`."""
    _check_chain(A)
    if cells is None:
        cells = single_cells(de, 0.0, 0)
    return _csr_step(Y2, dim_tag, B1, B2, ACC, indptr, tails, heads, w, al, be, de, qcode, mcode,
                     mp, A, bw, dt, thr, chunks, nt, cells)  # fmt: skip


def _check_chain(A):
    """Refuse a tableau the CSR kernels do not integrate (see `chain_tableau()`)."""
    if not chain_tableau(np.ascontiguousarray(A, dtype=np.float64)):
        raise ValueError(
            f"the CSR kernels take a tableau whose a has only a sub-diagonal, every entry "
            f"nonzero (Euler, Heun, RK4), got a = {np.asarray(A).tolist()}; integrate it "
            "with integrate_batch (the fixed-step engine does so for such tableaux)"
        )


def single_cells(de, quantizations, qcode):
    """The logarithmic tables of one run's step ``de`` as the CSR kernels take them,
    ``(entry, 0, level, offset, shift)``, where ``qcode`` is the logarithmic map's (3) and
    they pay for themselves over ``quantizations`` evaluations (`worth_building`); else the
    empty tuple of the same types, ``shift = -1`` (``ln``/``exp``)."""
    c = cells_for(de) if qcode == 3 and worth_building(de, quantizations) else None
    if c is not None:
        return (c.entry, 0, c.level, c.offset, c.shift)
    i0 = np.zeros(0, dtype=np.int64)
    return (i0, 0, np.zeros(0), 0, -1)


@njit(cache=True, error_model="numpy", parallel=True)
def _csr_step(Y2, dim_tag, B1, B2, ACC, indptr, tails, heads, w, al, be, de, qcode, mcode, mp, A,
              bw, dt, thr, chunks, nt, cells):  # fmt: skip
    """One step of a large-graph run, every stage split over threads by node ranges.

    ``Y2`` ``(N, 2 dp)`` (see `pack_state()`) is updated in place; ``B1``, ``B2``, ``ACC``
    are flat zero-initialised scratch of its size (line-aligned, see `aligned_zeros()`, for
    the non-temporal stores; other arrays take the scalar path); ``dim_tag`` is a tuple of
    ``dim`` floats (`dim_tag()`), whose length fixes ``dim`` at compile time; ``chunks``
    ``(C + 1,)`` node-range bounds (about equal edge counts, small enough that a chunk's edge
    data stay in cache). Returns the lowest diverged node or ``-1``.
    """
    _, dp, D = _dims(dim_tag)
    Y = Y2.reshape(Y2.size)
    s = bw.size
    nch = chunks.size - 1
    bad = np.full(nch, -1, dtype=np.int64)
    most, most_nodes = 0, 0
    for ch in range(nch):
        most = max(most, indptr[chunks[ch + 1]] - indptr[chunks[ch]])
        most_nodes = max(most_nodes, chunks[ch + 1] - chunks[ch])
    GG = np.empty((nt, 2 * dp * most))  # per-thread scratch: edge differences and terms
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
                    cells,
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
    dp = padded_dim.py_func(dim)  # not the compiled one: its cache load is 0.1-0.3 s cold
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
    quantizations=None,
):
    """Integrate one run, in place; in-edges sorted by head (CSR, see `csr_by_head()`).

    ``X``, ``V`` are ``(N, dim)``; ``indptr`` ``(N+1,)``, ``tails``, ``heads`` and ``w`` the
    in-edges in head order; ``A`` must have only a sub-diagonal, every entry nonzero
    (`chain_tableau()`; else ``ValueError``: integrate such a tableau with
    `integrate_batch()`). ``out_x``/``out_v`` are
    ``(S, N, dim)``; the initial state goes to index 0 (``save_initial``; a continuation chunk
    passes False), saves to ``s_idx, s_idx + 1, ...``. ``parallel``: split every stage over the
    threads (large graphs; a Python loop over steps drives the compiled step, which costs
    nothing there); otherwise the whole horizon is one serial compiled loop.
    ``quantizations``: the evaluations of the logarithmic map that decide whether its tables
    pay for themselves (`single_cells()`); default this call's, and a caller that integrates
    a run in time slices passes the whole run's. Returns
    ``(status, stop_step, stop_agent, next_s_idx)``; ``X``, ``V`` hold the final state.
    """
    _check_chain(A)
    dim = X.shape[1]
    Y = pack_state(X, V)
    dp = Y.shape[1] // 2
    B1, B2, ACC = aligned_zeros(Y.size), aligned_zeros(Y.size), aligned_zeros(Y.size)
    tag = dim_tag(dim)
    if save_initial:
        out_x[0], out_v[0] = X, V
    res = (0, -1, -1, s_idx)
    nq = evaluations(tails.size, dim, bw.size * n_steps) if quantizations is None else quantizations
    cells = single_cells(de, nq, qcode)
    if not parallel:
        res = _csr_serial(
            Y, tag, B1, B2, ACC, indptr, tails, heads, w, al, be, de, qcode, mcode, mp, A, bw, dt,
            n_steps, save_every, thr, out_x, out_v, s_idx, cells,
        )  # fmt: skip
    else:
        nt = numba.get_num_threads()
        chunks = csr_chunks(indptr, min_chunks=nt)
        for step in range(n_steps):
            bad = _csr_step(Y, tag, B1, B2, ACC, indptr, tails, heads, w, al, be, de, qcode, mcode,
                            mp, A, bw, dt, thr, chunks, nt, cells)  # fmt: skip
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
