# mypy: disable-error-code="no-untyped-def"
# (the numba functions are typed by numba at compile time; their arguments are documented.)
r"""The logarithmic quantizer's cell found from the bits of `|a|`: no `ln`/`exp` per call.

The logarithmic map of Sec. 4.2, $q_l(a) = \operatorname{sign}(a)\,
e^{\delta(\lfloor \ln|a| / \delta \rfloor + 1/2)}$ ([edgeagree.quantizers][], with fdlibm's
`ln`/`exp` written out), depends on `a` only through its sign and the cell index
`n(a) = floor(L(a) / delta)` of the computed `L(a) ~ ln |a|`. Its cells are geometric: their
bounds `exp(k delta)` are evenly spaced in `ln |a|`, and so, nearly, in the bits of `|a|`.
For a given `delta` this module precomputes (once per `delta`, cached):

* `bound`: the transitions `B_1 < ... < B_S` of the current map, as keys (below): `B_j` is the
  smallest double at which the map's output moves to the next level, found by bisection on the
  map itself; bounds where the output does not move (the saturated ends, and among the sparse
  subnormals several bounds between two neighbouring doubles) give one transition or none;
* `level`: the map's output on each segment between transitions, computed by the map;
* `bucket`: for every bucket of keys (the binary exponent and the top `m` mantissa bits,
  `m = ceil(log2(4 / delta))`: a bucket spans at most `delta / 4` in `ln`), the index `s` of
  the one transition that can lie in it or within `GUARD` keys of it.

The key of a positive finite `|a|` is its bit pattern; for a subnormal, the bits of the exact
`|a| 2**54` (as the map normalises it) less `54 << 52`, which is negative: keys increase
strictly with `|a|` and have 52 mantissa bits everywhere. Then

$$ s = \mathrm{bucket}[(\mathrm{key} \gg (52 - m)) + (54 \ll m)], \quad
   q = \operatorname{sign}(a)\, \mathrm{level}[s - 1 + (\mathrm{key} \ge \mathrm{bound}[s])], $$

three table reads, a shift and a comparison; `0`, `inf` and `nan` map to themselves. The
vector lookups (`term8`, `cells8`) read `bucket[..]` and `bound[s]` as one packed `entry` per
bucket (`pack_entries`): two dependent reads instead of three, the same `s`, the same
comparisons.

**Why this is the current map for every double.** Let `t = ln |a| / delta`. fdlibm's `ln` errs
by less than 1 ulp (its error analysis), so `|L - ln |a|| <= 2**-52 |L|`; the division rounds,
`fl(L / delta) = (L / delta)(1 + e)` with `|e| <= 2**-53`; `floor` is exact. As `|L| <= 745.2`
over the float range, the computed cell is `floor(t)` wherever `t` lies farther than `H / delta`
from an integer, `H = 2.5 * 745.2 * 2**-52` (twice fdlibm's bound, for margin). A key step moves
`ln |a|` by `2**-53` to `2**-52`, so the band of width `H` on each side of a true bound `k
delta` spans at most `H 2**53 < 3727` keys on each side. Outside the bands the map is the
monotone `floor(t)`; so the transition `B` that bisection finds between doubles outside the band
(brackets of `3 GUARD` keys) lies in the band, or is the first double above it when no double
lies in it (sparse subnormals). Every double in the band is then within `2 H 2**53 < GUARD =
8192` keys of `B`, and every double farther than `GUARD` from every transition is outside all
bands, on the side of each `B` where the map's output is its segment's level: exactly what the
table returns. So the table can differ from the map only within `GUARD` keys of a transition.
There it is not trusted: `q_cells` (and `term8`) also returns `near` (`|key - bound[s]| <=
GUARD`), and the caller evaluates the map itself (its `ln`/`exp`) for any entry that is near; a
uniformly spread input is near with probability about `2 GUARD / (delta 2**52)`, `4e-10` at
`delta = 0.01`. (The tests find the table right inside the guards too, i.e. the computed map is
monotone there; the proof does not rely on it.)

**The buckets.** In the normal range found transitions lie within `H` of true bounds, which are
`delta` apart; among subnormals two distinct transitions are at least one double spacing `sp`
apart and, each lying at most `sp + H` above its bound, at least `delta - sp - 2 H` apart: at
least `delta / 2 - H` in every case. A bucket with its guards spans at most `delta / 4 + 2 GUARD
2**-52` in `ln`, less than that, so at most one transition lies in it or within `GUARD` of it
(also checked when a table is built): `s` is the first transition whose guard reaches the
bucket, and a key of the bucket below `bound[s]` is in segment `s - 1`, at or above it in
segment `s`.

Tables exist for `delta >= 2**-(MAX_BITS - 2)` (`MAX_BITS = 11`: `delta` from about `0.00195`,
`2101 << m` buckets of 4 bytes, 17 MB at most, 4.3 MB at `delta = 0.01`); for a smaller `delta`
`cells_for` returns `None` and callers keep the `ln`/`exp` map.
"""

from __future__ import annotations

import contextlib
import functools
import hashlib
import io
import math
import os
import zipfile
from dataclasses import dataclass
from pathlib import Path
from typing import Any

import numpy as np
from llvmlite import binding as llvm  # type: ignore[import-untyped]
from llvmlite import ir
from numba import njit, types
from numba.core import cgutils
from numba.extending import intrinsic
from numpy.typing import ArrayLike, NDArray

from .. import _files
from ..quantizers import make_quantizer
from .llvm import f2i

__all__ = [
    "GUARD",
    "MAX_BITS",
    "NO_CELLS",
    "LogCells",
    "batch_cells",
    "cells_for",
    "evaluations",
    "pack_entries",
    "q_packed",
    "quantize_cells",
    "worth_building",
]

#: Keys within this distance of a transition are left to the ``ln``/``exp`` map (see above).
GUARD = 8192
#: Largest number of mantissa bits in a bucket index (tables of ``2101 << MAX_BITS`` buckets).
MAX_BITS = 11

_TINY = 2.0**-1022
_SUB_EXP = 54  # subnormals are scaled by 2**54, as in the map
_SCALE_BITS = _SUB_EXP << 52
_H = 2.5 * 745.2 * 2.0**-52  # the band's half-width in ln |a|
_NBINADES = 2101  # key exponents -51 .. 2046: subnormals (scaled) to float max


@dataclass(frozen=True)
class LogCells:
    """The tables of the logarithmic map of one ``delta`` (see the module docstring).

    Attributes
    ----------
    delta : float
    shift : int
        ``52 - m``: ``(key >> shift) + offset`` is the bucket.
    offset : int
        ``54 << m`` (subnormals have negative keys).
    bucket : (2101 << m,) ndarray of int32
        Per bucket, the index ``s`` into ``bound``.
    bound : (S + 2,) ndarray of int64
        ``[-2**62, B_1, ..., B_S, bits(inf) + 2 GUARD]``: the transitions as keys, with
        sentinels.
    level : (S + 2,) ndarray of float64
        ``level[j]`` is the map's output (``>= 0``) on ``bound[j] <= key < bound[j + 1]``
        (the last entry, unused, pads it to the length of ``bound``).
    entry : (2101 << m,) ndarray of int64
        ``bucket`` and ``bound`` packed for the vector lookups (`pack_entries`): per bucket
        ``(s << (shift + 1)) | (bound[s] - first + GUARD)``, ``first`` the bucket's lowest
        key, so one read gives both ``s`` and the key of its transition.
    """

    delta: float
    shift: int
    offset: int
    bucket: NDArray[np.int32]
    bound: NDArray[np.int64]
    level: NDArray[np.float64]
    entry: NDArray[np.int64]


def _keys(a: NDArray[np.float64]) -> NDArray[np.int64]:
    """Keys of positive finite doubles: their bits, or for a subnormal the bits of ``a 2**54``
    less ``54 << 52`` (negative keys)."""
    sub = a < _TINY
    with np.errstate(over="ignore"):
        bits = np.where(sub, a * 2.0**54, a).view(np.int64)
    return bits - np.where(sub, _SCALE_BITS, 0)


#: Above every key by more than GUARD: the bits of inf plus 2 GUARD.
_TOP = int(np.float64(np.inf).view(np.int64)) + 2 * GUARD
_UMAX = int(np.float64(np.finfo(np.float64).max).view(np.int64))


def _double_at(key: NDArray[np.int64], up: bool) -> NDArray[np.int64]:
    """The bits of the largest positive double whose key is ``<= key`` (``up``: the smallest
    whose key is ``>= key``), within the positive finite doubles. Keys fall between subnormals,
    whose grid is coarser than the keys'."""
    normal = key >= (1 << 52)
    with np.errstate(all="ignore"):
        x = np.where(normal, 1.0, (key + _SCALE_BITS).view(np.float64) * 2.0**-54)  # rounds
    u = np.where(normal, key, x.view(np.int64))
    ku = _keys(np.clip(u, 1, _UMAX).view(np.float64))
    u = np.where(normal, u, np.where(ku < key, u + 1, u) if up else np.where(ku > key, u - 1, u))
    return np.clip(u, 1, _UMAX)


def _bisect(ref: Any, lo: NDArray[np.int64], hi: NDArray[np.int64], qh: NDArray[np.float64]):
    """The smallest double (bits) in ``(lo, hi]`` whose ``|ref|`` is ``>= qh``, given that
    ``lo``'s is below and ``hi``'s is not."""
    while np.any(hi - lo > 1):
        mid = lo + (hi - lo) // 2
        up = np.abs(ref(mid.view(np.float64))) >= qh
        hi, lo = np.where(up, mid, hi), np.where(up, lo, mid)
    return hi


def _transitions(delta: float) -> tuple[NDArray[np.int64], NDArray[np.float64]]:
    """The map's transitions (keys, increasing) and the levels below the first and above each.

    For every bound ``k delta`` of the float range: a bracket of ``3 GUARD`` keys on each side
    of its estimated key (outside the band of the module docstring, so in the cells below and
    above it), bisection on the map between the doubles at its ends. Deep among the subnormals
    several bounds fall between two neighbouring doubles: their brackets, and transitions,
    coincide and are kept once."""
    ref = make_quantizer("logarithmic", delta)
    lo_ln, hi_ln = -1074 * math.log(2.0) - delta, math.log(np.finfo(np.float64).max) + delta
    k = np.arange(math.floor(lo_ln / delta), math.ceil(hi_ln / delta) + 1, dtype=np.float64)
    e2 = k * delta / math.log(2.0)  # the true bound exp(k delta) = 2**e2, as a key
    E = np.floor(e2)
    est = ((E.astype(np.int64) + 1023) << 52) + np.floor((np.exp2(e2 - E) - 1.0) * 2.0**52).astype(
        np.int64
    )
    lo, hi = _double_at(est - 3 * GUARD, up=False), _double_at(est + 3 * GUARD, up=True)
    ql, qh = np.abs(ref(lo.view(np.float64))), np.abs(ref(hi.view(np.float64)))
    moves = ql != qh
    lo, hi, ql, qh = lo[moves], hi[moves], ql[moves], qh[moves]
    if np.any(ql > qh):
        raise AssertionError("logcells: the map decreases across a cell bound")
    B = _bisect(ref, lo, hi, qh)
    B, first = np.unique(B, return_index=True)
    ql, qh = ql[first], qh[first]
    if np.any(qh[:-1] != ql[1:]):
        raise AssertionError("logcells: neighbouring bounds disagree on a cell's level")
    return _keys(B.view(np.float64)), np.concatenate([ql[:1], qh])


def _firsts(m: int) -> NDArray[np.int64]:
    """The lowest key of every bucket of a table with ``m`` mantissa bits."""
    return (np.arange(_NBINADES << m, dtype=np.int64) - (_SUB_EXP << m)) << (52 - m)


def pack_entries(bucket: NDArray[np.int32], bound: NDArray[np.int64], m: int) -> NDArray[np.int64]:
    """``bucket`` and ``bound`` in one ``int64`` per bucket, ``(s << P) | r`` with
    ``P = shift + 1``, ``s = bucket[i]`` and ``r = bound[s] - first_i + GUARD`` clipped to
    ``[0, 2^P - 1]``: the vector lookups (`term8`, `cells8`) then read the transition's key with
    ``s`` instead of gathering ``bound[s]`` (3 -> 2 dependent gathers per map evaluation, the
    same bits). ``r >= 0`` because ``s`` is the first transition whose guard reaches the
    bucket; where ``bound[s]`` lies farther above, the clipped key ``first + 2^P - 1 - GUARD``
    still lies more than ``GUARD`` above every key of the bucket (``2^shift > 2 GUARD``), so
    ``key >= b`` and ``|key - b| <= GUARD`` are false for both, as for the true key. ``s`` fits
    in the ``63 - P = 10 + m`` bits left: a table has at most ``1500 / delta + 2 < 2^(9 + m)``
    transitions."""
    shift = 52 - m
    P = shift + 1
    s = bucket.astype(np.int64)
    r = bound[s] - _firsts(m) + GUARD
    if np.any(r < 0) or s.max(initial=0) >= 1 << (63 - P):
        raise AssertionError("logcells: a bucket's transition does not pack")
    return (s << P) | np.minimum(r, (1 << P) - 1)


#: The environment variable naming the folder where built tables are kept between processes
#: (default ``$XDG_CACHE_HOME/edgeagree``, else ``~/.cache/edgeagree``); ``off`` keeps them
#: in memory only.
CACHE_ENV = "EDGEAGREE_CACHE_DIR"


def cache_dir() -> Path | None:
    """The folder of the tables kept on disk (``<cache>/logcells``), or ``None`` when
    ``EDGEAGREE_CACHE_DIR`` is ``off`` (or empty) or no home folder is known."""
    v = os.environ.get(CACHE_ENV)
    if v is not None:
        return None if v.strip().lower() in ("", "off", "none", "0") else Path(v) / "logcells"
    base = os.environ.get("XDG_CACHE_HOME") or os.path.join(os.path.expanduser("~"), ".cache")
    if base.startswith("~"):  # no home folder to expand
        return None
    return Path(base) / "edgeagree" / "logcells"


@functools.cache
def _fingerprint() -> str | None:
    """What the tables depend on: the sources of the map (`edgeagree.quantizers`, the written-out
    ``ln``/``exp``) and of this module, numpy's version and the file format. A change of any
    gives other file names, so stale tables are never read. ``None`` where the sources cannot
    be read (a frozen application): no tables on disk then."""
    h = hashlib.sha256(b"logcells-v1\0" + np.__version__.encode())
    here = Path(__file__).resolve()
    try:
        for src in (here, here.parents[1] / "quantizers.py", here.parents[1] / "_fdlibm.py"):
            h.update(src.read_bytes())
    except OSError:
        return None
    return h.hexdigest()[:24]


def _cache_file(delta: float) -> Path | None:
    root, fp = cache_dir(), _fingerprint()
    return None if root is None or fp is None else root / f"{fp}_{float(delta).hex()}.npz"


def _delta_bits(delta: float) -> int:
    return int(np.float64(delta).view(np.int64))


def _digest(bucket, bound, level, meta) -> NDArray[np.uint8]:
    h = hashlib.sha256()
    for a in (bucket, bound, level, meta):
        h.update(np.ascontiguousarray(a).tobytes())
    return np.frombuffer(h.digest(), dtype=np.uint8)


def _save(c: LogCells) -> None:
    """Keep ``c`` on disk (atomically); a folder that cannot be written is left alone (the
    tables are only a speed-up)."""
    path = _cache_file(c.delta)
    if path is None:
        return
    meta = np.array([c.shift, c.offset, _delta_bits(c.delta)], dtype=np.int64)
    buf = io.BytesIO()
    np.savez(buf, bucket=c.bucket, bound=c.bound, level=c.level, meta=meta,
             digest=_digest(c.bucket, c.bound, c.level, meta))  # fmt: skip
    try:
        path.parent.mkdir(parents=True, exist_ok=True)
        _files.atomic_write_bytes(path, buf.getvalue())
    except OSError:
        return
    _prune(path.parent, keep=path)


#: The most the folder of tables may hold (bytes); past it the least recently used files go,
#: those of older fingerprints (a previous version) first in practice, as nothing reads them.
CACHE_MAX_BYTES = 256 * 2**20


def _prune(folder: Path, keep: Path) -> None:
    """Delete the least recently used tables (by modification time: `_load` touches a file
    it reads) until the folder holds at most `CACHE_MAX_BYTES`; never ``keep``."""
    files = []
    try:
        for f in folder.glob("*.npz"):
            st = f.stat()
            files.append((st.st_mtime, st.st_size, f))
    except OSError:
        return
    total = sum(size for _, size, _ in files)
    for _, size, f in sorted(files, key=lambda e: e[0]):
        if total <= CACHE_MAX_BYTES:
            break
        if f != keep:
            try:
                f.unlink()
                total -= size
            except OSError:
                pass


def _load(delta: float, m: int) -> LogCells | None:
    """The tables of ``delta`` from disk, or ``None`` if absent or not exactly what `cells_for`
    would build: wrong names, types, sizes, offsets, step or checksum (a damaged file is
    rebuilt)."""
    path = _cache_file(delta)
    if path is None or not path.is_file():
        return None
    try:
        with open(path, "rb") as fh, np.load(fh, allow_pickle=False) as z:  # closed on errors
            bucket, bound, level, meta, digest = (
                z[k] for k in ("bucket", "bound", "level", "meta", "digest")
            )
        shapes_ok = (
            bucket.dtype == np.int32
            and bound.dtype == np.int64
            and level.dtype == np.float64
            and meta.dtype == np.int64
            and bucket.shape == (_NBINADES << m,)
            and bound.ndim == 1
            and bound.shape == level.shape
            and meta.tolist() == [52 - m, _SUB_EXP << m, _delta_bits(delta)]
        )
        if not shapes_ok or not np.array_equal(digest, _digest(bucket, bound, level, meta)):
            return None
    except (OSError, ValueError, KeyError, EOFError, zipfile.BadZipFile):
        return None
    with contextlib.suppress(OSError):
        os.utime(path)  # recently used: kept by `_prune`
    return _cells(delta, m, bucket, bound, level)


def _cells(delta: float, m: int, bucket, bound, level) -> LogCells:
    """The `LogCells` of these tables (built or loaded), their packed entries derived."""
    entry = pack_entries(bucket, bound, m)
    return LogCells(float(delta), 52 - m, _SUB_EXP << m, bucket, bound, level, entry)


def _bits(delta: float) -> int:
    return max(0, math.ceil(math.log2(4.0 / delta)))


@functools.lru_cache(maxsize=64)
def cells_for(delta: float) -> LogCells | None:
    """The tables of the logarithmic map of step ``delta`` (cached in memory and on disk, see
    `cache_dir`), or ``None`` when ``delta < 2**-(MAX_BITS - 2)`` (the ``ln``/``exp`` map is
    kept for those).

    Parameters
    ----------
    delta : float
        The step ``delta_u`` in the log domain (as in
        [make_quantizer][edgeagree.quantizers.make_quantizer]).

    Examples
    --------
    >>> c = cells_for(0.01)
    >>> c.shift, quantize_cells([0.5, -3.0], c).tolist()
    (43, [0.49907444798513595, -2.9891826833933632])
    """
    m = _bits(delta)
    if m > MAX_BITS:
        return None
    _BUILT.add(float(delta))
    kept = _load(float(delta), m)
    if kept is not None:
        return kept
    shift = 52 - m
    bk, lev = _transitions(float(delta))
    first = _firsts(m)
    s = np.searchsorted(bk + GUARD, first, side="left")  # 0-based: bound[s + 1] in the table
    bound = np.concatenate([[-(2**62)], bk, [_TOP]]).astype(np.int64)
    s1 = s + 1
    last = first + (1 << shift) - 1
    if np.any(bound[np.minimum(s1 + 1, bound.size - 1)] <= last + GUARD):
        raise AssertionError("logcells: two transitions reach one bucket")
    c = _cells(delta, m, s1.astype(np.int32), bound, np.concatenate([lev, [0.0]]))
    _save(c)
    return c


_V8 = 8
_I1, _I32, _I64, _F64 = ir.IntType(1), ir.IntType(32), ir.IntType(64), ir.DoubleType()


def _vec(t):
    return ir.VectorType(t, _V8)


def _splat(builder, x, t):
    return builder.shuffle_vector(
        builder.insert_element(ir.Constant(_vec(t), ir.Undefined), x, ir.Constant(_I32, 0)),
        ir.Constant(_vec(t), ir.Undefined),
        ir.Constant(_vec(_I32), [0] * _V8),
    )


def _cvec(t, x):
    return ir.Constant(_vec(t), [x] * _V8)


def _data(context, builder, aryty, ary):
    return context.make_array(aryty)(context, builder, ary).data


def _has_avx512() -> bool:
    """Whether the kernels compile for a host with AVX-512 gathers (numba targets the host
    unless ``NUMBA_CPU_NAME`` names another CPU)."""
    if os.environ.get("NUMBA_CPU_NAME"):
        return False
    try:
        return bool(llvm.get_host_cpu_features().get("avx512f", False))
    except RuntimeError:  # features unknown on this platform
        return False


_GATHER = _has_avx512()


def _gather(builder, base, idx, t, hw):
    """``base[idx]``: one AVX-512 gather where the target has them, else lane by lane, eight
    scalar loads (the loads happen inside the intrinsic, so no store of the caller's loop can
    alias them and block vectorisation)."""
    if hw:
        name = {_I32: "qpi", _I64: "qpq", _F64: "qpd"}[t]
        i8p = ir.PointerType(ir.IntType(8))
        fn = cgutils.get_or_insert_function(
            builder.module,
            ir.FunctionType(_vec(t), [_vec(t), i8p, _vec(_I64), _vec(_I1), _I32]),
            f"llvm.x86.avx512.mask.gather.{name}.512",
        )
        return builder.call(fn, [
            ir.Constant(_vec(t), ir.Undefined), builder.bitcast(base, i8p), idx,
            ir.Constant(_vec(_I1), [1] * _V8), ir.Constant(_I32, t.width // 8 if t != _F64 else 8),
        ])  # fmt: skip
    v = ir.Constant(_vec(t), ir.Undefined)
    for lane in range(_V8):
        li = ir.Constant(_I32, lane)
        v = builder.insert_element(
            v, builder.load(builder.gep(base, [builder.extract_element(idx, li)])), li
        )
    return v


def _ptr8(context, builder, aryty, ary, i, t):
    """Pointer to ``ary[i : i + 8]`` as one ``<8 x t>``."""
    return builder.bitcast(
        builder.gep(_data(context, builder, aryty, ary), [i]), _vec(t).as_pointer()
    )


def _q8(context, builder, x, tabs, hw):
    """`q_cells` of the eight lanes of ``x`` in vector IR, through the packed entries
    (`pack_entries`, as `q_packed`): ``(q, near)``, ``near`` an ``<8 x i1>``. ``tabs``:
    ``(entry, level)`` data pointers and the ``boff``, ``soff`` (the table's offset into
    ``level``), ``shift`` vectors."""
    en, lv, bo, so, sh = tabs
    v8d = _vec(_F64)
    fabs = cgutils.get_or_insert_function(
        builder.module, ir.FunctionType(v8d, [v8d]), "llvm.fabs.v8f64"
    )
    csgn = cgutils.get_or_insert_function(
        builder.module, ir.FunctionType(v8d, [v8d, v8d]), "llvm.copysign.v8f64"
    )
    mag = builder.call(fabs, [x])
    ok = builder.and_(
        builder.fcmp_ordered(">", mag, _cvec(_F64, 0.0)),
        builder.fcmp_ordered("<", mag, _cvec(_F64, math.inf)),
    )
    m = builder.select(ok, mag, _cvec(_F64, 1.0))
    sub = builder.fcmp_ordered("<", m, _cvec(_F64, _TINY))
    ms = builder.select(sub, builder.fmul(m, _cvec(_F64, 2.0**54)), m)
    key = builder.sub(
        builder.bitcast(ms, _vec(_I64)),
        builder.select(sub, _cvec(_I64, _SCALE_BITS), _cvec(_I64, 0)),
    )
    hi = builder.ashr(key, sh)
    e = _gather(builder, en, builder.add(bo, hi), _I64, hw)
    p = builder.add(sh, _cvec(_I64, 1))
    s = builder.add(builder.ashr(e, p), so)
    r = builder.and_(e, builder.sub(builder.shl(_cvec(_I64, 1), p), _cvec(_I64, 1)))
    b = builder.sub(builder.add(builder.shl(hi, sh), r), _cvec(_I64, GUARD))
    up = builder.zext(builder.icmp_signed(">=", key, b), _vec(_I64))
    lev = _gather(builder, lv, builder.add(builder.sub(s, _cvec(_I64, 1)), up), _F64, hw)
    q = builder.select(ok, builder.call(csgn, [lev, x]), x)
    d = builder.sub(key, b)
    ad = builder.select(builder.icmp_signed("<", d, _cvec(_I64, 0)), builder.neg(d), d)
    return q, builder.and_(ok, builder.icmp_signed("<=", ad, _cvec(_I64, GUARD)))


def _term8(hw):
    def typing(typingctx, kv, xj, xi, vj, vi, i, wk, al, be, entry, soff, level, boff, shift):
        """Eight runs ``i .. i + 7`` of one edge term of the batch coupling, in vector IR:
        ``kv += wk (al Q(xj - xi) + be Q(vj - vi))`` with ``Q`` the table lookup (the same
        IEEE operations, lane by lane, as the scalar loop; a loop of the scalar lookup does
        not vectorise, since its table reads may alias ``kv``). All arrays but the tables are
        per run (``soff``, ``boff``, ``shift`` too: `batch_cells`). If any lane is near a
        transition nothing is written and it returns true: the caller then does these eight
        runs with the ``ln``/``exp`` map."""

        def codegen(context, builder, sig, args):
            ty = sig.args
            i_ = args[5]
            ld = lambda n, t: builder.load(_ptr8(context, builder, ty[n], args[n], i_, t), align=8)  # noqa: E731
            tabs = (
                *(_data(context, builder, ty[n], args[n]) for n in (9, 11)),
                ld(12, _I64),
                ld(10, _I64),
                ld(13, _I64),
            )
            qx, nx = _q8(context, builder, builder.fsub(ld(1, _F64), ld(2, _F64)), tabs, hw)
            qv, nv = _q8(context, builder, builder.fsub(ld(3, _F64), ld(4, _F64)), tabs, hw)
            wk = _splat(builder, context.cast(builder, args[6], ty[6], types.float64), _F64)
            term = builder.fmul(
                wk, builder.fadd(builder.fmul(ld(7, _F64), qx), builder.fmul(ld(8, _F64), qv))
            )
            pk = _ptr8(context, builder, ty[0], args[0], i_, _F64)
            old = builder.load(pk, align=8)
            near = builder.or_(nx, nv)
            anyn = builder.icmp_unsigned(
                "!=", builder.bitcast(near, ir.IntType(_V8)), ir.Constant(ir.IntType(_V8), 0)
            )
            builder.store(builder.select(anyn, old, builder.fadd(old, term)), pk, align=8)
            return anyn

        sig = types.boolean(kv, xj, xi, vj, vi, i, wk, al, be, entry, soff, level, boff, shift)
        return sig, codegen

    return typing


#: ``term8(kv, xj, xi, vj, vi, i, wk, al, be, entry, soff, level, boff, shift)``: eight
#: runs of a batch edge term through the tables (see `_term8`); true: none written.
term8: Any = intrinsic(_term8(_GATHER))


def _cells8(hw):
    def typing(typingctx, g, i, entry, level, boff, shift):
        """``g[i : i + 8] = q_l(g[i : i + 8])`` through the tables, in vector IR (one run's
        entries eight at a time; `q_cells` lane by lane, the same bits). If any lane is near a
        transition nothing is written and it returns true: the caller then maps these eight
        entries with ``ln``/``exp``."""

        def codegen(context, builder, sig, args):
            ty = sig.args
            pg = _ptr8(context, builder, ty[0], args[0], args[1], _F64)
            tabs = (
                *(_data(context, builder, ty[n], args[n]) for n in (2, 3)),
                _splat(builder, context.cast(builder, args[4], ty[4], types.int64), _I64),
                _cvec(_I64, 0),
                _splat(builder, context.cast(builder, args[5], ty[5], types.int64), _I64),
            )
            x = builder.load(pg, align=8)
            q, near = _q8(context, builder, x, tabs, hw)
            anyn = builder.icmp_unsigned(
                "!=", builder.bitcast(near, ir.IntType(_V8)), ir.Constant(ir.IntType(_V8), 0)
            )
            builder.store(builder.select(anyn, x, q), pg, align=8)
            return anyn

        return types.boolean(g, i, entry, level, boff, shift), codegen

    return typing


#: ``cells8(g, i, entry, level, boff, shift)``: the map through the tables on
#: ``g[i : i + 8]`` in place (see `_cells8`); true: none written, some lane is near a bound.
cells8: Any = intrinsic(_cells8(_GATHER))


@njit(cache=True, error_model="numpy", inline="always")
def _key(a):
    """``(ok, key)``: whether ``|a|`` is positive and finite, and its key (for ``|a|``, or 1
    where it is not ok)."""
    mag = abs(a)
    ok = mag > 0.0 and mag < math.inf
    m = mag if ok else 1.0
    sub = m < _TINY
    return ok, f2i(m * 2.0**54 if sub else m) - (_SCALE_BITS if sub else 0)


@njit(cache=True, error_model="numpy", inline="always")
def q_cells(a, bucket, bound, level, boff, shift):
    """``(q_l(a), near)`` from the tables: ``q_l(a)`` is the logarithmic map's value unless
    ``near`` (``a`` within ``GUARD`` keys of a transition), when the caller must evaluate the
    map itself. ``boff`` is the offset of this ``delta``'s buckets in ``bucket`` (``0`` for one
    table, see `batch_cells`). Branch-free: loops over it vectorise (gathers)."""
    ok, key = _key(a)
    s = bucket[boff + (key >> shift)]
    b = bound[s]
    q = level[s - 1 + (1 if key >= b else 0)]
    q = math.copysign(q, a)
    return (q if ok else a), ok and abs(key - b) <= GUARD


@njit(cache=True, error_model="numpy", inline="always")
def q_packed(a, entry, soff, level, boff, shift):
    """`q_cells` through the packed entries (`pack_entries`), as the vector lookups do it:
    ``soff`` is the offset of this ``delta``'s transitions in ``level`` (`batch_cells`)."""
    ok, key = _key(a)
    hi = key >> shift
    e = entry[boff + hi]
    p = shift + 1
    s = (e >> p) + soff
    b = (hi << shift) + (e & ((1 << p) - 1)) - GUARD
    q = level[s - 1 + (1 if key >= b else 0)]
    q = math.copysign(q, a)
    return (q if ok else a), ok and abs(key - b) <= GUARD


@njit(cache=True, error_model="numpy")
def _quantize_cells(a, out, near, bucket, bound, level, boff, shift):
    for i in range(a.size):
        out[i], near[i] = q_cells(a[i], bucket, bound, level, boff, shift)


@njit(cache=True, error_model="numpy")
def _quantize_packed(a, out, near, entry, soff, level, boff, shift):
    for i in range(a.size):
        out[i], near[i] = q_packed(a[i], entry, soff, level, boff, shift)


def quantize_cells(a: ArrayLike, cells: LogCells) -> NDArray[np.float64]:
    """The logarithmic map through the tables ``cells``; entries near a transition through
    [make_quantizer][edgeagree.quantizers.make_quantizer]'s map (equal to it bit for bit).

    Parameters
    ----------
    a : array_like of float, any shape
    cells : LogCells

    Returns
    -------
    ndarray of float64, the shape of ``a``
    """
    x = np.ascontiguousarray(a, dtype=np.float64)
    flat = x.reshape(-1)
    out, near = np.empty_like(flat), np.empty(flat.size, dtype=np.bool_)
    c = cells
    _quantize_cells(flat, out, near, c.bucket, c.bound, c.level, c.offset, c.shift)
    if near.any():
        out[near] = make_quantizer("logarithmic", cells.delta)(flat[near])
    return out.reshape(x.shape)


#: The empty tables (no run uses them) that a caller without a logarithmic batch passes.
NO_CELLS = (
    np.zeros(0, dtype=np.int64),
    np.zeros(0, dtype=np.int64),
    np.zeros(0),
    np.zeros(0, dtype=np.int64),
    np.zeros(0, dtype=np.int64),
)


#: Seconds saved per quantization by the tables (measured: 6-7 ns, single runs and batches)
#: and seconds to build them per cell bound (about 4.5 us: 0.65 s for ``delta = 0.01``).
_SAVED_S, _BUILD_S_PER_BOUND = 6e-9, 4.5e-6
_BUILT: set[float] = set()


def _on_disk(delta: float) -> bool:
    if _bits(delta) > MAX_BITS:
        return False
    path = _cache_file(delta)
    return path is not None and path.is_file()


def evaluations(edges: int, dim: int, samples: float) -> float:
    """Evaluations of the map one run makes: two (``x`` and ``v``) per edge component at each
    of ``samples`` measurements (every stage of every step, or every sampling instant); what
    `worth_building` weighs."""
    return 2.0 * edges * dim * samples


def worth_building(delta: float, quantizations: float) -> bool:
    """Whether the tables of ``delta`` pay for themselves over ``quantizations`` evaluations
    of the map: they are built already (in this process) or kept on disk (`cache_dir`; a load
    takes milliseconds), or building them (about ``1455 / delta`` bisections) costs less
    than half of what they save. So the paper's single run (``3.6e6`` evaluations) builds
    none for ``delta = 0.0123`` where no earlier process left them on disk, and a batch of
    1,000 such runs always does.

    Examples
    --------
    >>> worth_building(0.0123, 3.6e9)  # 1,000 paper runs
    True
    """
    if delta in _BUILT or _on_disk(delta):
        return True
    return quantizations * _SAVED_S > 2.0 * _BUILD_S_PER_BOUND * 1455.0 / delta


def batch_cells(de: ArrayLike, quantizations: float = math.inf) -> tuple[Any, ...]:
    """The tables of every run's ``delta``, stacked for a batch kernel.

    Parameters
    ----------
    de : (B,) array_like of float
        Per-run logarithmic steps.
    quantizations : float, optional
        Evaluations of the map per run: a step whose tables are not
        `worth_building` for its runs gets none.

    Returns
    -------
    tuple ``(entry, soff, level, boff, shift)``
        The packed entries (`pack_entries`) and the levels of the distinct steps concatenated
        and, per run, ``soff`` ``(B,)``, its table's offset into ``level``, ``boff`` ``(B,)``,
        its buckets' offset into ``entry``, and ``shift`` ``(B,)``, ``-1`` for a run whose step
        has no tables (see `cells_for`).
    """
    de = np.asarray(de, dtype=np.float64)
    B = de.size
    steps, inv = np.unique(de, return_inverse=True)
    runs = np.bincount(inv, minlength=steps.size)
    tabs = [
        cells_for(float(d)) if worth_building(float(d), n * quantizations) else None
        for d, n in zip(steps, runs, strict=True)
    ]
    have = [t for t in tabs if t is not None]
    zeros = np.zeros(B, dtype=np.int64)
    if len(tabs) == len(have) == 1:  # one step: its own arrays, no copies
        one = have[0]
        full = lambda v: np.full(B, v, dtype=np.int64)  # noqa: E731
        return one.entry, zeros, one.level, full(one.offset), full(one.shift)
    if not have:
        return NO_CELLS[0], zeros, NO_CELLS[2], zeros, np.full(B, -1, dtype=np.int64)
    boffs, soffs, shifts, off_b, off_s = [], [], [], 0, 0
    entries, levels = [], []
    for t in tabs:
        if t is None:
            boffs.append(0)
            soffs.append(0)
            shifts.append(-1)
            continue
        entries.append(t.entry)
        levels.append(t.level)
        boffs.append(off_b + t.offset)
        soffs.append(off_s)
        shifts.append(t.shift)
        off_b += t.entry.size
        off_s += t.level.size
    return (
        np.concatenate(entries),
        np.asarray(soffs, dtype=np.int64)[inv],
        np.concatenate(levels),
        np.asarray(boffs, dtype=np.int64)[inv],
        np.asarray(shifts, dtype=np.int64)[inv],
    )
