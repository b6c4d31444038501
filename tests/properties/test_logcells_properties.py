"""Property test: the table lookup of edgeagree.kernels.logcells is the logarithmic map, bit for
bit, at any double (subnormals, signed zeros, inf and nan included) for any tabled step."""

from __future__ import annotations

import numpy as np
from hypothesis import given, settings
from hypothesis import strategies as st

from edgeagree.kernels.logcells import cells_for, quantize_cells
from edgeagree.quantizers import make_quantizer

# a few fixed steps (a table is built once per step) and drawn ones on a coarse grid
steps = st.sampled_from([0.01, 0.1, 1.0, 3.0]) | st.integers(4, 500).map(lambda i: i / 100)


@settings(max_examples=300, deadline=None)
@given(a=st.lists(st.floats(allow_subnormal=True), min_size=1, max_size=64), delta=steps)
def test_lookup_equals_the_map_bitwise(a, delta):
    x = np.array(a, dtype=np.float64)
    out = quantize_cells(x, cells_for(delta))
    ref = make_quantizer("logarithmic", delta)(x)
    assert ((out.view(np.int64) == ref.view(np.int64)) | (np.isnan(out) & np.isnan(ref))).all()
