"""`reorder="rcm"` on random digraphs: the dataset of the renumbered run, mapped back, is the
unreordered one bit for bit (states, edge states, norms, per-run variables), whatever the
quantizer, the tableau and the batch size; only the `reorder` attribute differs."""

from __future__ import annotations

import numpy as np
from hypothesis import HealthCheck, given, settings
from hypothesis import strategies as st

import edgeagree.simulation as S
from edgeagree.models import resolve_model
from edgeagree.quantizers import make_quantizer
from tests.strategies import qsc_digraphs

SETTINGS = settings(max_examples=30, deadline=None, suppress_health_check=[HealthCheck.too_slow])


def assert_same_bits(a, b) -> None:
    """Every variable and coordinate of datasets `a` and `b` equal byte for byte."""
    assert set(a.variables) == set(b.variables)
    for name in a.variables:
        va, vb = a[name].values, b[name].values
        assert va.shape == vb.shape and va.dtype == vb.dtype, name
        assert va.tobytes() == vb.tobytes(), name


@SETTINGS
@given(
    qsc_digraphs(max_nodes=30),
    st.sampled_from(["uniform", "logarithmic", "hysteretic", "none"]),
    st.sampled_from(["euler", "heun", "rk4"]),
    st.sampled_from([1, 3]),
    st.integers(0, 2**32 - 1),
)
def test_rcm_run_mapped_back_is_the_unreordered_run_bit_for_bit(g, kind, method, B, seed):
    rng = np.random.default_rng(seed)
    X, V = rng.uniform(-3, 3, (B, g.num_nodes, 3)), rng.uniform(-3, 3, (B, g.num_nodes, 3))
    if B == 1:
        X, V = X[0], V[0]
    q = make_quantizer(kind, 0.1, 0.25 if kind == "hysteretic" else None)
    kw = {"t_end": 0.2, "dt": 0.01, "sigma": 1.64, "save_every": 5, "method": method}
    model = resolve_model("chua", {}, 3)
    ref = S.simulate_system(g, model, q, X, V, **kw).ds
    new = S.simulate_system(g, model, q, X, V, reorder="rcm", **kw).ds
    assert ref.attrs.pop("reorder") == "none" and new.attrs.pop("reorder") == "rcm"
    assert ref.attrs == new.attrs
    assert_same_bits(ref, new)
