"""The compiled kernels against a plain numpy reference written here, for every quantizer,
model and layout (batch-innermost, CSR-by-head, user-model numpy path, zero-order hold)."""

from __future__ import annotations

import itertools
import re
import textwrap

import numpy as np
import pytest

import edgeagree.simulation as S
from edgeagree.graph import Digraph
from edgeagree.integrators import METHODS, ButcherTableau, rk_step
from edgeagree.kernels import logcells
from edgeagree.models import resolve_model
from edgeagree.quantizers import QUANTIZERS, make_quantizer

#: The memoryless kinds the numpy reference below can follow (the hysteretic quantizer keeps a
#: level per channel: its compiled coupling is checked against Quantizer.update in
#: tests/test_hysteretic.py).
MEMORYLESS = sorted(k for k in QUANTIZERS if k != "hysteretic")

# The paper's graph of Sec. 4 (tree e1..e4, co-tree e5)
G = Digraph.from_edges([(1, 2), (2, 3), (3, 4), (3, 5), (5, 1)], [0.12, 0.24, 0.44, 0.43, 0.09])
MODELS = {
    "chua": ({}, 3),
    "double-integrator": ({}, 2),
    "linear": ({"Ax_1_1": -0.3, "Ax_2_1": 0.2, "Av_1_2": 0.5, "Av_2_2": -0.1}, 2),
}


def reference_rhs(g, model, q, alpha, beta, x, v, t, u_held=None):
    """Eq. (quantizedpro): v_i' = f + alpha sum w Q(x_j - x_i) + beta sum w Q(v_j - v_i)."""
    u = np.zeros_like(v)
    if u_held is not None:
        u = u_held
    else:
        for k in range(g.num_edges):
            j, i, w = g.tails[k], g.heads[k], g.weights[k]
            u[i] += w * (alpha * q(x[j] - x[i]) + beta * q(v[j] - v[i]))
    return v, model.f(x, v, t) + u


def reference_run(g, model, q, alpha, beta, x, v, dt, n, method="rk4", hold=0):
    tab = METHODS[method]
    y = np.stack([x, v])
    u = None
    for step in range(n):
        if hold and step % hold == 0:
            u = reference_rhs(g, model, q, alpha, beta, y[0], y[1], 0.0)[1] - model.f(
                y[0], y[1], 0.0
            )
        y = rk_step(
            lambda t, z, u=u: np.stack(reference_rhs(g, model, q, alpha, beta, z[0], z[1], t, u)),
            step * dt,
            y,
            dt,
            tab,
        )
    return y[0], y[1]


def _initial(dim, seed=0):
    rng = np.random.default_rng(seed)
    return rng.uniform(-3, 3, (5, dim)), rng.uniform(-3, 3, (5, dim))


@pytest.mark.parametrize("kind", MEMORYLESS)
@pytest.mark.parametrize("name", sorted(MODELS))
def test_batch_kernel_matches_numpy_reference(kind, name):
    params, dim = MODELS[name]
    model, q = resolve_model(name, params, dim), make_quantizer(kind, 0.3)
    x0, v0 = _initial(dim)
    r = S.simulate_system(G, model, q, x0, v0, t_end=0.3, dt=0.01, sigma=1.64, save_every=30)
    xr, vr = reference_run(G, model, q, 1.64**2, 1.64**3, x0, v0, 0.01, 30)
    assert np.allclose(r["x"][-1], xr, rtol=0, atol=1e-12)
    assert np.allclose(r["v"][-1], vr, rtol=0, atol=1e-12)


@pytest.mark.parametrize("method", sorted(METHODS))
@pytest.mark.parametrize("kind", MEMORYLESS)
def test_single_run_kernels_equal_a_batch_member_bitwise(monkeypatch, method, kind):
    # one run goes through the serial CSR loop (and, from CSR_MIN_NODES agents on, the
    # threaded CSR step); inside a batch through the batch-innermost kernel: same bits
    model, q = resolve_model("chua", {}, 3), make_quantizer(kind, 0.2)
    x0, v0 = _initial(3, seed=4)
    x1, v1 = _initial(3, seed=5)
    kw = {"t_end": 0.2, "dt": 0.01, "sigma": 1.3, "method": method}
    batch = S.simulate_system(G, model, q, np.stack([x1, x0, x1]), np.stack([v1, v0, v1]), **kw)
    serial = S.simulate_system(G, model, q, x0, v0, **kw)
    monkeypatch.setattr(S, "CSR_MIN_NODES", 1)
    threaded = S.simulate_system(G, model, q, x0, v0, **kw)
    for name in ("x", "v"):
        assert np.array_equal(serial[name].values, batch[name].isel(run=1).values)
        assert np.array_equal(threaded[name].values, serial[name].values)
    xr, _ = reference_run(G, model, q, 1.69, 1.3**3, x0, v0, 0.01, 20, method)
    assert np.allclose(serial["x"][-1], xr, rtol=0, atol=1e-12)


def test_uniform_batch_with_shared_and_per_run_gains_equals_single_runs_bitwise():
    # the uniform coupling reads the gains as numbers where every run of a block shares
    # them and per run otherwise: both give each run's single-run bits
    model = resolve_model("chua", {}, 3)
    inits = [_initial(3, seed=s) for s in (1, 2, 3)]
    X, V = np.stack([x for x, _ in inits]), np.stack([v for _, v in inits])
    kw = {"t_end": 0.2, "dt": 0.01}
    cases = [  # (sigma per run, delta per run): shared, then per-run gains and steps
        ([1.3, 1.3, 1.3], [0.2, 0.2, 0.2]),
        ([1.3, 1.7, 1.3], [0.2, 0.2, 0.2]),
        ([1.3, 1.3, 1.3], [0.2, 0.05, 0.2]),
    ]
    for sigmas, deltas in cases:
        qs = [make_quantizer("uniform", d) for d in deltas]
        batch = S.simulate_system(G, model, qs, X, V, sigma=np.array(sigmas), **kw)
        for r, (x0, v0) in enumerate(inits):
            alone = S.simulate_system(G, model, qs[r], x0, v0, sigma=sigmas[r], **kw)
            for name in ("x", "v"):
                assert np.array_equal(
                    _bits(alone[name].values), _bits(batch[name].isel(run=r).values)
                ), (sigmas, deltas, r, name)


def _bits(a):
    """The float64 bit patterns of ``a`` (``-0.0`` differs from ``0.0``, NaN equals NaN)."""
    return np.ascontiguousarray(a, dtype=np.float64).view(np.int64)


#: A valid explicit tableau with a zero on its sub-diagonal (stage 3 restarts from ``y_n``).
_ZSUB_A = np.array([[0.0, 0.0, 0.0], [0.5, 0.0, 0.0], [0.0, 0.0, 0.0]])
ZSUB = ButcherTableau("zsub", _ZSUB_A, np.array([0.5, 0.0, 0.5]), _ZSUB_A.sum(1), 1)


@pytest.mark.parametrize(
    ("edges", "weights", "x0", "v0", "kw"),
    [
        # 0 * inf: the CSR loop's Z + (h a_32) K_2 gave NaN, a stop at agent 0 instead of 1
        ([(2, 1), (1, 0)], [1e10, 1.0], [[0.0], [0.0], [1e298]], [[0.0], [0.0], [0.0]],
         {"t_end": 1.0, "dt": 1.0, "max_state": 1e308}),
        # 0 * (-0.0): the CSR loop's stage 3 state +0.0 where y_n holds -0.0
        ([(0, 1)], [1.0], [[-1.0], [-0.0]], [[0.0], [-0.0]],
         {"t_end": 0.01, "dt": 0.01, "alpha": 600.0, "beta": 250.0}),
    ],
)  # fmt: skip
def test_zero_on_the_sub_diagonal_single_run_equals_its_batch_member(
    monkeypatch, edges, weights, x0, v0, kw
):
    # such a tableau is no chain (kernels.chain_tableau): one run takes the batch kernel's
    # general path, which skips zero a_ij, whether the graph is small or large
    g = Digraph.from_edges(edges, weights=weights, nodes=list(range(len(x0))))
    model, q = resolve_model("double-integrator", {}, 1), make_quantizer("none", 1.0)
    x0, v0 = np.array(x0), np.array(v0)
    kw = {"method": ZSUB, "sigma": None, "alpha": 1.0, "beta": 1.0} | kw
    batch = S.simulate_system(g, model, q, np.stack([x0, x0]), np.stack([v0, v0]), **kw)
    single = S.simulate_system(g, model, q, x0, v0, **kw)
    monkeypatch.setattr(S, "CSR_MIN_NODES", 1)
    threaded = S.simulate_system(g, model, q, x0, v0, **kw)
    for r in (single, threaded):
        for name in ("x", "v", "status", "stop_agent", "stop_reason"):
            want = batch[name].isel(run=0).values
            if name in ("x", "v"):
                assert np.array_equal(_bits(r[name].values), _bits(want)), name
            else:
                assert r[name].values == want, name


def zero_field(x, v, t):
    """A user model ``f = 0`` (``"tests.test_kernel:zero_field"``): the double integrator on
    the numpy path."""
    return np.zeros(np.broadcast_shapes(np.shape(x), np.shape(v)))


@pytest.mark.parametrize("method", [*sorted(METHODS), ZSUB])
@pytest.mark.parametrize("kind", ["none", "uniform"])
def test_user_model_on_the_numpy_path_has_the_compiled_models_bits(method, kind):
    # the numpy path forms the step sum as the kernels do, from b_0 k_0 (a sum from +0.0
    # turned Euler's x = -0.0 + dt (1 * -0.0) into +0.0), so f = 0 as a user model is the
    # compiled double integrator bit for bit, signed zeros included, single runs and batches
    rng = np.random.default_rng(3)
    x0, v0 = rng.uniform(-1, 1, (5, 2)), rng.uniform(-1, 1, (5, 2))
    x0[::2, 0], v0[1::2, 1], v0[0] = -0.0, -0.0, -0.0
    zero = np.full((5, 2), -0.0)
    user = resolve_model("tests.test_kernel:zero_field", {}, 2)
    compiled = resolve_model("double-integrator", {}, 2)
    q = make_quantizer(kind, 0.3)
    kw = {"t_end": 0.3, "dt": 0.1, "sigma": 1.0, "method": method}
    signed = 0
    for xs, vs in [(zero, zero), (np.stack([x0, zero]), np.stack([v0, zero]))]:
        a = S.simulate_system(G, compiled, q, xs, vs, **kw)
        b = S.simulate_system(G, user, q, xs, vs, **kw)
        for name in ("x", "v"):
            assert np.array_equal(_bits(a[name].values), _bits(b[name].values)), name
            late = a[name].values[1:]  # after the start
            signed += int(np.count_nonzero(np.signbit(late) & (late == 0)))
    if (method, kind) == ("euler", "none"):
        assert signed > 0  # x(dt) = -0.0 where x, v start at -0.0 and no coupling acts


def test_csr_kernels_refuse_a_zero_on_the_sub_diagonal():
    from edgeagree import kernels as kernel

    indptr, t_s, h_s, w_s = kernel.csr_by_head(np.array([0]), np.array([1]), np.ones(1), 2)
    X, V, out = np.zeros((2, 1)), np.zeros((2, 1)), np.empty((2, 2, 1))
    args = (1.0, 1.0, 1.0, 0, 0, np.zeros(0), ZSUB.a, ZSUB.b, 0.1, 1, 1, 1e8, out, out.copy())
    assert not kernel.chain_tableau(ZSUB.a) and kernel.chain_tableau(METHODS["rk4"].a)
    with pytest.raises(ValueError, match=r"sub-diagonal, every entry nonzero.*integrate_batch"):
        kernel.integrate_csr(X, V, indptr, t_s, h_s, w_s, *args)


def test_uniform_coupling_on_cell_bounds_takes_the_division_where_the_product_is_unsure():
    # states on the grid of delta = 0.1: their differences are cell bounds, where a * (1/d)
    # and a / d fall in different cells (0.3 * 10 = 3, 0.3 / 0.1 = 2.9999999999999996), so
    # the kernels' multiplication is unsure there and must give way to the division
    from numba import njit

    from edgeagree.kernels import couple_block
    from edgeagree.kernels.scalar import q_uniform_r, qu_brackets

    @njit
    def unsure(a, d):
        n = 0
        h, r1, r2, _ = qu_brackets(d)
        for i in range(a.size):
            n += not q_uniform_r(a[i], d, h, r1, r2)[1]
        return n

    d, model = 0.1, resolve_model("chua", {}, 3)
    q = make_quantizer("uniform", d)
    rng = np.random.default_rng(3)
    x0 = rng.integers(-30, 31, (5, 3)) * d
    v0 = rng.integers(-30, 31, (5, 3)) * d
    dx = (x0[G.tails] - x0[G.heads]).ravel()
    assert unsure(dx, d) > 0
    # the coupling, row by row, against numpy's map in the same order: the same bits
    B = 6
    X = np.repeat(x0[:, :, None], B, axis=2) + np.arange(B) * d  # runs shifted by cells
    V = np.repeat(v0[:, :, None], B, axis=2)
    al, be, de = np.full(B, 2.7), np.full(B, 4.4), np.full(B, d)
    KV, ref = np.zeros_like(X), np.zeros_like(X)
    w = np.asarray(G.weights, dtype=float)
    couple_block(X, V, KV, np.asarray(G.tails), np.asarray(G.heads), w, al, be, de, 1)
    for k in range(G.num_edges):
        j, i = G.tails[k], G.heads[k]
        ref[i] = ref[i] + w[k] * (al * q(X[j] - X[i]) + be * q(V[j] - V[i]))
    assert np.array_equal(KV, ref)
    # whole steps: the batch kernel and the serial CSR loop against the numpy reference (a
    # coupling one cell off would move x by about 1e-6 after the first steps)
    kw = {"t_end": 0.05, "dt": 0.01, "sigma": 1.64}
    one = S.simulate_system(G, model, q, x0, v0, **kw)
    batch = S.simulate_system(G, model, q, np.stack([x0, x0 + d]), np.stack([v0, v0]), **kw)
    xr, _ = reference_run(G, model, q, 1.64**2, 1.64**3, x0, v0, 0.01, 5)
    assert np.allclose(one["x"][-1], xr, rtol=0, atol=1e-13)
    assert np.array_equal(one["x"].values, batch["x"].isel(run=0).values)


def test_compiled_quantizers_equal_the_numpy_maps_bitwise():
    # the kernel evaluates the operations of edgeagree.quantizers in the same order (for the
    # logarithmic map: the same written-out ln and exp), so even cell boundaries, signed zeros,
    # subnormals, inf and nan agree; random bit patterns cover the whole float range
    from numba import njit

    from edgeagree import kernels as kernel

    @njit
    def apply(code, d, a, out):
        for i in range(a.size):
            out[i] = kernel.quantize(code, d, a[i])

    rng = np.random.default_rng(7)
    special = [
        0.0,
        -0.0,
        np.inf,
        -np.inf,
        np.nan,
        5e-324,
        -2.2250738585072014e-308,
        1.7976931348623157e308,
    ]
    for kind in MEMORYLESS:
        for d in (0.01, 0.3, 1.0, 5.0, 1e-300):
            grid = d * np.arange(-50, 51) * 0.5  # cell boundaries and centres of the uniform grid
            logs = np.exp(d * np.arange(-40, 41) * 0.5)  # ... and of the logarithmic one
            a = np.concatenate(
                [special, grid, logs, -logs, rng.uniform(-10, 10, 300),
                 rng.integers(-(2**63), 2**63 - 1, 300).view(np.float64)]
            )  # fmt: skip
            out = np.empty_like(a)
            q = make_quantizer(kind, d)
            apply(q.code, d, a, out)
            ref = q(a)
            same = (out.view(np.int64) == ref.view(np.int64)) | (np.isnan(out) & np.isnan(ref))
            assert same.all(), (kind, d, a[~same][:5], out[~same][:5], ref[~same][:5])


@pytest.mark.parametrize("kind", ["uniform", "none"])
def test_zero_order_hold_matches_reference(kind):
    model, q = resolve_model("chua", {}, 3), make_quantizer(kind, 0.5)
    x0, v0 = _initial(3, seed=2)
    r = S.simulate_system(
        G, model, q, x0, v0, t_end=0.4, dt=0.01, sigma=1.64, sample_period=0.05, save_every=40
    )
    xr, vr = reference_run(G, model, q, 1.64**2, 1.64**3, x0, v0, 0.01, 40, hold=5)
    assert np.allclose(r["x"][-1], xr, rtol=0, atol=1e-12)
    assert np.allclose(r["v"][-1], vr, rtol=0, atol=1e-12)


def test_user_model_numpy_path_matches_reference(tmp_path, monkeypatch):
    (tmp_path / "ea_kernel_user.py").write_text(
        textwrap.dedent("""
        import numpy as np
        def pendulum(x, v, t, k=1.0):
            return -k * np.sin(x) - 0.1 * v + 0.01 * t
        """)
    )
    monkeypatch.syspath_prepend(str(tmp_path))
    model, q = (
        resolve_model("ea_kernel_user:pendulum", {"k": 0.7}, 2),
        make_quantizer("midtread", 0.25),
    )
    x0, v0 = _initial(2, seed=5)
    r = S.simulate_system(G, model, q, x0, v0, t_end=0.3, dt=0.01, sigma=1.2)
    xr, vr = reference_run(G, model, q, 1.44, 1.728, x0, v0, 0.01, 30)
    assert np.allclose(r["x"][-1], xr, rtol=0, atol=1e-12)
    assert np.allclose(r["v"][-1], vr, rtol=0, atol=1e-12)


@pytest.mark.parametrize(
    ("params", "thr", "reason"),
    [
        ({"Ax_1_1": 1.0}, 50.0, "node state magnitude |x_i| > max_state = 50"),
        ({"Av_1_1": 3.0}, 50.0, "node state magnitude |v_i| > max_state = 50"),
        ({"Ax_1_1": 1e6}, 1.7976931348623157e308, "non-finite node state"),
    ],
)
def test_every_layout_stops_at_the_same_step_agent_and_reason(monkeypatch, params, thr, reason):
    # the serial CSR loop, the threaded CSR step and the batch kernel record the same stop
    g = Digraph.from_edges([(0, 1), (1, 2), (2, 0)])
    model, q = resolve_model("linear", params, 1), make_quantizer("uniform", 0.1)
    x0, v0 = np.array([[1.0], [2.0], [-3.0]]), np.array([[0.5], [0.0], [0.0]])
    kw = {"t_end": 10.0, "dt": 0.01, "max_state": thr}
    serial = S.simulate_system(g, model, q, x0, v0, **kw)
    batch = S.simulate_system(g, model, q, np.stack([x0, x0]), np.stack([v0, v0]), **kw)
    monkeypatch.setattr(S, "CSR_MIN_NODES", 1)
    threaded = S.simulate_system(g, model, q, x0, v0, **kw)
    for r in (serial, threaded, batch.ds.isel(run=1)):
        assert str(r["status"].values) == "diverged"
        assert str(r["stop_reason"].values).startswith(reason)
        assert float(r["stop_time"]) == float(serial["stop_time"]) > 0
        assert str(r["stop_agent"].values) == str(serial["stop_agent"].values)


def _cycle_and_random(N, extra, rng):
    """A directed cycle of ``N`` agents and up to ``extra`` random edges (no self-loops):
    ``(tails, heads)``, quasi-strongly connected."""
    tails = np.concatenate([np.arange(N), rng.integers(0, N, extra)])
    heads = np.concatenate([(np.arange(N) + 1) % N, rng.integers(0, N, extra)])
    keep = tails != heads
    return tails[keep], heads[keep]


def _misaligned_zeros(n):
    """Zeros whose data start 8 bytes past a 64-byte boundary (the scalar path of csr_step)."""
    raw = np.zeros(n + 16)
    off = (-raw.ctypes.data % 64) // 8 + 1
    return raw[off : off + n]


@pytest.mark.parametrize("dim", [1, 2, 3, 4, 5])
@pytest.mark.parametrize("kind", MEMORYLESS)
def test_threaded_csr_step_equals_the_serial_loop_for_every_width_alignment_and_split(dim, kind):
    # the threaded step runs lines of 8 with non-temporal stores where the arrays are
    # line-aligned and scalar loops elsewhere (rows of D = 2, 4, 8, 8, 16 entries; chunk
    # bounds that cut lines): every variant must give the serial loop's bits
    from edgeagree import kernels as kernel

    rng = np.random.default_rng(dim)
    N = 61
    tails, heads = _cycle_and_random(N, 90, rng)
    w = rng.uniform(0.1, 1.0, tails.size)
    params = {f"Ax_{r}_{c}": rng.uniform(-0.5, 0.5) for r in range(1, dim + 1)
              for c in range(1, dim + 1)} | {f"Av_{dim}_1": -0.2}  # fmt: skip
    model = resolve_model("chua", {}, 3) if dim == 3 else resolve_model("linear", params, dim)
    q = make_quantizer(kind, 0.05)
    indptr, t_s, h_s, w_s = kernel.csr_by_head(tails, heads, w, N)
    tab = METHODS["rk4"]
    X, V = rng.uniform(-1, 1, (N, dim)), rng.uniform(-1, 1, (N, dim))
    tables = [None]
    if kind == "logarithmic":  # also through the tables, x_0 - x_1 exactly on a transition
        tables.append(kernel.single_cells(q.delta, 1e12, q.code))
        c = logcells.cells_for(q.delta)
        s = np.searchsorted(c.bound, np.float64(0.7).view(np.int64))  # a transition near 0.7
        X[1, 0], X[0, 0] = 0.0, np.int64(c.bound[s]).view(float)
        near = np.empty(1, dtype=np.bool_)
        logcells._quantize_cells(X[:1, 0] - X[1:2, 0], np.empty(1), near, c.bucket, c.bound,
                                 c.level, c.offset, c.shift)  # fmt: skip
        assert near[0]  # its group of eight takes ln/exp at the first stage
    args = (1.7, 2.2, q.delta, q.code, model.code, model.param_vector, tab.a, tab.b, 0.01)
    n = 12
    ox, ov = np.empty((n + 1, N, dim)), np.empty((n + 1, N, dim))
    xs, vs = X.copy(), V.copy()
    kernel.integrate_csr(xs, vs, indptr, t_s, h_s, w_s, *args, n, 1, 1e9, ox, ov)
    dp = kernel.padded_dim(dim)
    for zeros in (kernel.aligned_zeros, _misaligned_zeros):
        for chunks, cells in itertools.product(
            ([0, N], [0, 3, 7, 20, 33, 34, N], list(range(N + 1))), tables
        ):
            Y = zeros(N * 2 * dp).reshape(N, 2 * dp)
            Y[:, :dim], Y[:, dp : dp + dim] = X, V
            B1, B2, ACC = (zeros(Y.size) for _ in range(3))
            for step in range(n):
                bad = kernel.csr_step(Y, kernel.dim_tag(dim), B1, B2, ACC, indptr, t_s, h_s,
                                      w_s, *args, 1e9, np.array(chunks), 2, cells)  # fmt: skip
                assert bad == -1
                at = (zeros.__name__, chunks, cells is None, step)
                assert np.array_equal(Y[:, :dim], ox[step + 1]), at
                assert np.array_equal(Y[:, dp : dp + dim], ov[step + 1])
            assert not Y[:, dim:dp].any() and not Y[:, dp + dim :].any()  # the pads stay 0


@pytest.mark.parametrize("dim", [2, 3, 4, 5])
def test_threaded_csr_step_divides_again_where_the_multiplication_is_not_sure(dim):
    # the threaded step quantizes by the brackets of 1 / delta (q_uniform_r); agents on the
    # grid put differences on cell bounds, where it is not sure, and there the value the
    # multiplication gives (d (floor(a r1) + 1/2)) is wrong for some entry: the chunk must be
    # gathered and divided again, to the serial loop's bits (rows of 4, 8, 8, 16 entries)
    from edgeagree import kernels as kernel
    from edgeagree.kernels.scalar import qu_brackets

    d, N = 0.1, 40
    rng = np.random.default_rng(dim)
    tails, heads = _cycle_and_random(N, 60, rng)
    X, V = rng.integers(-30, 30, (N, dim)) * d, rng.integers(-30, 30, (N, dim)) * d
    _, r1, _, ok = qu_brackets.py_func(d)
    a = np.concatenate([(X[tails] - X[heads]).ravel(), (V[tails] - V[heads]).ravel()])
    assert ok and np.any(np.floor(a * r1) != np.floor(a / d))  # the fast value would be wrong
    params = {f"Av_{r}_{r}": -0.3 for r in range(1, dim + 1)}
    model, q = resolve_model("linear", params, dim), make_quantizer("uniform", d)
    indptr, t_s, h_s, w_s = kernel.csr_by_head(tails, heads, rng.uniform(0.1, 1, tails.size), N)
    tab = METHODS["rk4"]
    args = (1.7, 2.2, q.delta, q.code, model.code, model.param_vector, tab.a, tab.b, 0.01)
    n = 3
    ox, ov = np.empty((n + 1, N, dim)), np.empty((n + 1, N, dim))
    kernel.integrate_csr(X.copy(), V.copy(), indptr, t_s, h_s, w_s, *args, n, 1, 1e9, ox, ov)
    Y = kernel.pack_state(X, V)
    dp = Y.shape[1] // 2
    B1, B2, ACC = (kernel.aligned_zeros(Y.size) for _ in range(3))
    for step in range(n):
        kernel.csr_step(Y, kernel.dim_tag(dim), B1, B2, ACC, indptr, t_s, h_s, w_s, *args, 1e9,
                        np.array([0, 13, N]), 2)  # fmt: skip
        assert np.array_equal(Y[:, :dim], ox[step + 1]), step
        assert np.array_equal(Y[:, dp : dp + dim], ov[step + 1]), step
    # a step outside the range the brackets' proof covers divides from the start: the same
    # agents scaled by 2^-500 (exactly), quantized with the step scaled alike
    tiny, X, V = d * 2.0**-500, X * 2.0**-500, V * 2.0**-500
    assert not qu_brackets.py_func(tiny)[3]
    args = (1.7, 2.2, tiny, *args[3:])
    kernel.integrate_csr(X.copy(), V.copy(), indptr, t_s, h_s, w_s, *args, n, 1, 1e9, ox, ov)
    a = (X[tails] - X[heads]).ravel()
    assert np.all(tiny * (np.floor(a / tiny) + 0.5) != a)  # the map is not the identity here
    Y = kernel.pack_state(X, V)
    for step in range(n):
        kernel.csr_step(Y, kernel.dim_tag(dim), B1, B2, ACC, indptr, t_s, h_s, w_s, *args, 1e9,
                        np.array([0, 13, N]), 2)  # fmt: skip
        assert np.array_equal(Y[:, :dim], ox[step + 1]), step


@pytest.mark.parametrize(
    ("value", "thr"),
    [(1e6, 1e5), (np.inf, 1.7976931348623157e308), (np.nan, 1.7976931348623157e308)],
)
def test_threaded_csr_step_reports_the_lowest_diverged_node_inside_a_line(value, thr):
    # nodes 3 and 7 (one in each chunk) exceed the threshold or are inf or NaN; with rows of 8
    # entries they lie inside the vector part of the update, whose check must see all three
    # (inf and NaN spread along the cycle 3 -> 4 -> ... within the step, never below node 3)
    from edgeagree import kernels as kernel

    N = 12
    tails, heads = np.arange(N), (np.arange(N) + 1) % N
    model, q = resolve_model("chua", {}, 3), make_quantizer("uniform", 0.1)
    indptr, t_s, h_s, w_s = kernel.csr_by_head(tails, heads, np.ones(N), N)
    X, V = np.zeros((N, 3)), np.zeros((N, 3))
    V[3, 1], V[7, 0] = value, value
    Y = kernel.pack_state(X, V)
    B1, B2, ACC = (kernel.aligned_zeros(Y.size) for _ in range(3))
    tab = METHODS["rk4"]
    bad = kernel.csr_step(Y, kernel.dim_tag(3), B1, B2, ACC, indptr, t_s, h_s, w_s, 1.0, 1.0,
                          q.delta, q.code, model.code, model.param_vector, tab.a, tab.b, 0.01,
                          thr, np.array([0, 6, N]), 2)  # fmt: skip
    assert bad == 3


@pytest.mark.parametrize("x86", [True, False])
def test_the_store_fence_compiles_for_x86_and_for_other_targets(monkeypatch, x86):
    # sfence is an x86 instruction: elsewhere (ARM) the kernels emit a seq_cst fence, which on
    # this x86 host LLVM lowers to a locked no-op (or mfence); both must compile and leave the
    # stores in place
    from numba import njit

    from edgeagree.kernels import llvm

    if not llvm._X86:
        pytest.skip("the instruction names below are x86's")
    monkeypatch.setattr(llvm, "_X86", x86)

    @njit
    def store_then_fence(a):
        a[0] = 1.0
        llvm.sfence()
        return a[0]

    assert store_then_fence(np.zeros(1)) == 1.0
    asm = next(iter(store_then_fence.inspect_asm().values()))
    if x86:
        assert "sfence" in asm
    else:
        assert "sfence" not in asm
        assert "mfence" in asm or re.search(r"lock\s+orl\s+\$0,", asm)  # (not the refcounts)


def test_csr_chunks_bound_edges_and_nodes_and_give_every_thread_work():
    from edgeagree import kernels as kernel

    rng = np.random.default_rng(3)
    N = 50_000
    # nodes 0..29,999 have no in-edges (a run no edge count would cut), 49,999 is a hub
    heads = np.concatenate([rng.integers(30_000, 49_999, 40_000), np.full(20_000, 49_999)])
    tails = rng.integers(0, N, heads.size)
    indptr, *_ = kernel.csr_by_head(tails, heads, np.ones(heads.size), N)
    b = kernel.csr_chunks(indptr, edges_per_chunk=4096, nodes_per_chunk=1000, min_chunks=2)
    assert b[0] == 0 and b[-1] == N and np.all(np.diff(b) > 0)
    assert np.diff(b).max() <= 1000  # no chunk of more nodes
    edges = np.diff(indptr[b])
    assert edges[:-1].max() <= 2 * 4096 and edges[-1] >= 20_000  # the hub is not split
    small = kernel.csr_by_head(np.arange(99), np.arange(1, 100), np.ones(99), 100)[0]
    assert kernel.csr_chunks(small).size == 2  # 99 edges: one chunk
    assert kernel.csr_chunks(small, min_chunks=2).size == 3  # unless both threads should work


def test_csr_step_takes_python_ints_for_dt_and_threshold():
    # the vector intrinsics cast their scalar arguments to double (an int dt once failed to
    # compile there) and give the same bits as float arguments
    from edgeagree import kernels as kernel

    N = 40
    model, q = resolve_model("chua", {}, 3), make_quantizer("uniform", 0.1)
    indptr, t, h, w = kernel.csr_by_head(np.arange(N), (np.arange(N) + 1) % N, np.ones(N), N)
    tab = METHODS["rk4"]
    X = np.random.default_rng(0).uniform(-1, 1, (N, 3))
    out = []
    for dt, thr in ((1, 10**5), (1.0, 1e5)):
        Y = kernel.pack_state(X, X)
        B1, B2, ACC = (kernel.aligned_zeros(Y.size) for _ in range(3))
        bad = kernel.csr_step(Y, kernel.dim_tag(3), B1, B2, ACC, indptr, t, h, w, 1, 1, q.delta,
                              q.code, model.code, model.param_vector, tab.a, tab.b, dt, thr,
                              np.array([0, N]), 2)  # fmt: skip
        assert bad == -1
        out.append(Y)
    assert np.array_equal(out[0], out[1])


def test_logarithmic_batch_through_the_cell_tables_equals_ln_exp_bitwise(monkeypatch):
    # the batch kernel's logarithmic coupling reads the tables of edgeagree.kernels.logcells, eight
    # runs at a time, and falls back to ln/exp for a group with a difference near a cell bound,
    # for the runs past the last group of eight, and for a block with a step that has no
    # tables; all of it must give the ln/exp map's bits. Runs 0-2 start with x_1 - x_2 exactly on,
    # and one double either side of, a transition of the map (the fallback's case).
    from edgeagree.kernels import logcells

    model = resolve_model("chua", {}, 3)
    B = 27  # blocks of 14 and 13 runs: one group of eight and a scalar rest each
    x0, v0 = _initial(3, seed=3)
    X, V = np.repeat(x0[None], B, 0), np.repeat(v0[None], B, 0)
    X += np.random.default_rng(4).normal(0, 0.5, X.shape)
    t = logcells.cells_for(0.01).bound[70_000]  # a transition's key (a normal double's bits)
    for r, du in enumerate((0, -1, 1)):
        X[r, 1, 0], X[r, 0, 0] = 0.0, np.int64(t + du).view(np.float64)
    near = np.empty(3, dtype=np.bool_)
    c = logcells.cells_for(0.01)
    logcells._quantize_cells(X[:3, 0, 0] - X[:3, 1, 0], np.empty(3), near, c.bucket, c.bound,
                             c.level, c.offset, c.shift)  # fmt: skip
    assert near.all()  # the edge (1, 2) of those runs takes the fallback at the first stage
    delta = np.full(B, 0.01)
    delta[5], delta[20] = 0.37, 0.001  # 0.001: no tables, its block takes ln/exp throughout
    qs = [make_quantizer("logarithmic", float(d)) for d in delta]

    def run():
        return S.simulate_system(
            G, model, qs, X, V, t_end=0.3, dt=0.01, sigma=1.64, save_every=3
        ).ds

    fast = run()
    monkeypatch.setattr(logcells, "batch_cells", lambda de, nq=0: logcells.NO_CELLS)
    slow = run()
    for name in ("x", "v"):
        assert fast[name].values.tobytes() == slow[name].values.tobytes()


def test_logarithmic_single_run_through_the_cell_tables_equals_ln_exp_bitwise(monkeypatch):
    # the serial CSR loop looks the logarithmic map up in edgeagree.kernels.logcells' tables (ln/exp
    # for an entry near a cell bound: agent 1's x_1 - x_2 starts exactly on a transition)
    from edgeagree.kernels import csr

    model, q = resolve_model("chua", {}, 3), make_quantizer("logarithmic", 0.01)
    x0, v0 = _initial(3, seed=5)
    x0[1, 0], x0[0, 0] = 0.0, np.int64(logcells.cells_for(0.01).bound[70_000]).view(np.float64)

    def run():
        return S.simulate_system(G, model, q, x0, v0, t_end=0.3, dt=0.01, sigma=1.64).ds

    fast = run()
    monkeypatch.setattr(csr, "cells_for", lambda d: None)
    slow = run()
    for name in ("x", "v"):
        assert fast[name].values.tobytes() == slow[name].values.tobytes()


def test_a_single_run_in_time_slices_weighs_the_logarithmic_tables_over_the_whole_run(
    monkeypatch,
):
    # the fixed-step engine integrates a single run in slices of about 0.25 s; whether the
    # tables pay for their build is decided on the whole run's evaluations (as for a batch),
    # not on each slice's, which for a long run of the paper's size never paid
    from edgeagree import kernels as kernel
    from edgeagree.kernels import csr

    d = 0.2717  # a step no other test builds tables for
    logcells._BUILT.discard(d)
    model, q = resolve_model("chua", {}, 3), make_quantizer("logarithmic", d)
    x0, v0 = _initial(3, seed=6)
    seen = []
    real = kernel.integrate_csr

    def spy(*args, **kw):
        seen.append((args[15], kw.get("quantizations")))  # (this slice's steps, the weight)
        return real(*args, **kw)

    monkeypatch.setattr(kernel, "integrate_csr", spy)
    S.simulate_system(G, model, q, x0, v0, t_end=3.0, dt=0.01, sigma=1.64)
    whole = logcells.evaluations(G.num_edges, 3, 4 * 300)
    assert seen and all(nq == whole for _, nq in seen)
    assert sum(n for n, _ in seen) == 300
    # and integrate_csr builds the tables for a short call whose run pays, not otherwise
    indptr, t_s, h_s, w_s = kernel.csr_by_head(G.tails, G.heads, G.weights, 5)
    tab = METHODS["rk4"]
    for nq, built in ((None, False), (1e12, True)):
        ox, ov = np.empty((2, 5, 3)), np.empty((2, 5, 3))
        real(x0.copy(), v0.copy(), indptr, t_s, h_s, w_s, 2.69, 4.41, d, q.code, model.code,
             model.param_vector, tab.a, tab.b, 0.01, 2, 2, 1e8, ox, ov,
             quantizations=nq)  # fmt: skip
        assert (d in logcells._BUILT) == built, nq
    assert csr.single_cells(d, 1.0, q.code)[4] >= 0  # built: every run takes them now
