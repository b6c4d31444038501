"""Reverse Cuthill-McKee renumbering: a permutation with its inverse, a smaller bandwidth, and
a simulation on the renumbered graph that, mapped back, is the original one bit for bit."""

from __future__ import annotations

import numpy as np
import pytest

import edgeagree.simulation as S
from edgeagree.graph import Digraph
from edgeagree.models import resolve_model
from edgeagree.quantizers import make_quantizer
from edgeagree.reorder import bandwidth, permute_graph, rcm_order


def shuffled_ring_lattice(N, k, seed=0, extra=0):
    """Agents on a ring, each hearing its `k` neighbours on either side (both directions),
    numbered at random; `extra` random edges on top."""
    rng = np.random.default_rng(seed)
    i = np.repeat(np.arange(N), 2 * k)
    off = np.tile(np.concatenate([np.arange(-k, 0), np.arange(1, k + 1)]), N)
    t, h = (i + off) % N, i
    if extra:
        a, b = rng.integers(0, N, extra), rng.integers(0, N, extra)
        keep = a != b
        t, h = np.concatenate([t, a[keep]]), np.concatenate([h, b[keep]])
    key = np.unique(t * N + h)
    label = rng.permutation(N)
    return Digraph(tuple(range(N)), label[key // N], label[key % N],
                   rng.uniform(0.1, 1.0, key.size))  # fmt: skip


def test_rcm_is_a_permutation_with_its_inverse_and_shrinks_the_bandwidth():
    g = shuffled_ring_lattice(2000, 3)
    perm, inverse = rcm_order(g)
    assert np.array_equal(np.sort(perm), np.arange(2000))
    assert np.array_equal(inverse[perm], np.arange(2000))
    assert bandwidth(g) > 1000  # shuffled
    assert bandwidth(permute_graph(g, perm)) <= 4 * 3  # a ring of width 2k, folded


def test_permuted_graph_keeps_labels_edges_and_weights():
    g = shuffled_ring_lattice(50, 2, seed=1)
    perm, _ = rcm_order(g)
    p = permute_graph(g, perm)
    assert p.nodes == tuple(g.nodes[n] for n in perm)
    assert np.array_equal(perm[p.tails], g.tails) and np.array_equal(perm[p.heads], g.heads)
    assert np.array_equal(p.weights, g.weights)


@pytest.mark.parametrize("B", [1, 3])
@pytest.mark.parametrize("kind", ["uniform", "logarithmic"])
def test_simulation_on_the_renumbered_graph_maps_back_bit_for_bit(B, kind):
    # same in-edge order per head, same expressions per agent: the same bits, not just 1e-12
    g = shuffled_ring_lattice(300, 2, seed=2, extra=200)
    model, q = resolve_model("chua", {}, 3), make_quantizer(kind, 0.1)
    rng = np.random.default_rng(3)
    X, V = rng.uniform(-3, 3, (B, 300, 3)), rng.uniform(-3, 3, (B, 300, 3))
    perm, inverse = rcm_order(g)
    kw = {"t_end": 0.5, "dt": 0.01, "sigma": 1.64, "save_every": 10}
    ref = S.simulate_system(g, model, q, X, V, **kw).ds
    new = S.simulate_system(permute_graph(g, perm), model, q, X[:, perm], V[:, perm], **kw).ds
    for name in ("x", "v"):
        a = ref[name].values
        b = new[name].values[..., inverse, :]
        assert a.shape == b.shape and a.tobytes() == b.tobytes()
