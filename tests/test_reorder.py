"""Reverse Cuthill-McKee renumbering: a permutation with its inverse, a smaller bandwidth, and
a simulation on the renumbered graph that, mapped back, is the original one bit for bit."""

from __future__ import annotations

import json

import numpy as np
import pandas as pd
import pytest

import edgeagree.simulation as S
from edgeagree.cli import main
from edgeagree.errors import ConfigError
from edgeagree.graph import Digraph
from edgeagree.models import resolve_model
from edgeagree.quantizers import make_quantizer
from edgeagree.reorder import bandwidth, permute_graph, rcm_order
from edgeagree.scenario import scenario_from_dict
from edgeagree.simulation import load_result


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


# ---------------------------------------------------------------- simulation.reorder = "rcm"


def ring_scenario(N=600, t_end=0.3, **simulation):
    """A scenario on a shuffled ring lattice with random chords: 600 agents (the threaded CSR
    path of single runs starts at 500), labels not 0..N-1 so that the mapping back shows."""
    g = shuffled_ring_lattice(N, 2, seed=4, extra=N // 2)
    edges = [(f"a{int(j)}", f"a{int(i)}") for j, i in zip(g.tails, g.heads, strict=True)]
    return scenario_from_dict({
        "name": "ring", "graph": {"edges": edges, "weights": g.weights.tolist()},
        "simulation": {"t_end": t_end, "dt": 0.01, "save_every": 10, **simulation},
    })  # fmt: skip


def same_bits(a, b):
    """Every variable of datasets `a`, `b` byte for byte; attributes equal but `reorder` (and
    the scenario JSON, which records it)."""
    assert set(a.variables) == set(b.variables)
    for name in a.variables:
        assert a[name].values.tobytes() == b[name].values.tobytes(), name
    skip = {"reorder", "scenario"}
    assert {k: v for k, v in a.attrs.items() if k not in skip} == {
        k: v for k, v in b.attrs.items() if k not in skip
    }


def test_simulate_with_rcm_is_the_plain_run_in_the_users_numbering():
    sc = ring_scenario()
    ref, new = S.simulate(sc).ds, S.simulate(sc, reorder="rcm").ds
    same_bits(ref, new)
    assert (ref.attrs["reorder"], new.attrs["reorder"]) == ("none", "rcm")
    assert json.loads(new.attrs["scenario"])["simulation"]["reorder"] == "rcm"
    assert list(new["agent"].values) == [str(n) for n in sc.digraph().nodes]
    assert np.array_equal(new["edge_tail"].values, ref["edge_tail"].values)


@pytest.mark.parametrize("kind", ["uniform", "logarithmic"])
def test_batch_and_scenario_field_with_rcm_bit_for_bit(kind):
    sc = ring_scenario(300).with_overrides({"quantizer.kind": kind, "quantizer.delta": 0.1})
    rcm = sc.with_overrides({"simulation.reorder": "rcm"})
    ref = S.simulate_batch(sc, seeds=[1, 2, 3], sigma=[1.0, 1.64, 2.0]).ds
    same_bits(ref, S.simulate_batch(rcm, seeds=[1, 2, 3], sigma=[1.0, 1.64, 2.0]).ds)
    same_bits(ref, S.simulate_batch(sc, seeds=[1, 2, 3], sigma=[1.0, 1.64, 2.0],
                                    reorder="rcm").ds)  # fmt: skip


def test_stop_agent_is_named_in_the_users_numbering():
    sc = ring_scenario(300)
    x0, v0 = sc.initial_state()
    k = 123
    # agent k alone crosses max_state in the first step (its neighbours get <= 0.044 w 1e4)
    x0[k], v0[k] = 0.0, 1e4
    kw = {"max_state": 1e3}
    ref = S.run_scenario(sc, x0, v0, **kw).ds
    new = S.run_scenario(sc.with_overrides({"simulation.reorder": "rcm"}), x0, v0, **kw).ds
    assert str(ref["status"].values) == "diverged"
    assert (
        str(new["stop_agent"].values) == str(ref["stop_agent"].values) == str(sc.digraph().nodes[k])
    )
    same_bits(ref, new)


def test_a_bad_reorder_names_the_field_the_choices_and_the_fix():
    sc = ring_scenario(50)
    with pytest.raises(ConfigError, match=r"simulation\.reorder: expected one of \['none', "
                       r"'rcm'\], got 'amd'; write reorder = \"rcm\""):  # fmt: skip
        sc.with_overrides({"simulation.reorder": "amd"})
    with pytest.raises(ConfigError, match=r"simulation\.reorder: expected 'none' with method "
                       r"= 'events', got 'rcm'.*use a fixed-step method"):  # fmt: skip
        sc.with_overrides({"simulation.reorder": "rcm", "simulation.method": "events"})
    with pytest.raises(ConfigError, match=r"\.reorder: expected a valid string, got True"):
        S.simulate(sc, reorder=True)
    g, m = sc.digraph(), resolve_model("chua", {}, 3)
    x = np.zeros((50, 3))
    with pytest.raises(ConfigError, match=r"expected one of \['none', 'rcm'\], got 'RCM'") as e:
        S.simulate_system(g, m, make_quantizer("uniform", 1.0), x, x, t_end=0.1, dt=0.01,
                          reorder="RCM")  # fmt: skip
    assert e.value.field == "reorder"
    with pytest.raises(ConfigError, match="expected 'none' with the 'events' engine") as e:
        S.simulate_system(g, m, make_quantizer("uniform", 1.0), x, x, t_end=0.1, dt=0.01,
                          method="events", reorder="rcm")  # fmt: skip
    assert e.value.field == "reorder"


def test_cli_simulate_and_sweep_take_the_ordering(tmp_path, capsys):
    sc = ring_scenario(200)
    path = tmp_path / "ring.toml"
    g = sc.digraph()
    edges = ", ".join(
        f'["{g.nodes[j]}", "{g.nodes[i]}"]' for j, i in zip(g.tails, g.heads, strict=True)
    )
    path.write_text(
        f'name = "ring"\n[graph]\nedges = [{edges}]\nweights = {g.weights.tolist()}\n'
        "[simulation]\nt_end = 0.3\ndt = 0.01\nsave_every = 10\n"
    )
    a, b = tmp_path / "a.nc", tmp_path / "b.nc"
    assert main(["simulate", str(path), "--out", str(a), "--no-progress"]) == 0
    assert main(["simulate", str(path), "--out", str(b), "--no-progress", "--reorder", "rcm"]) == 0
    ra, rb = load_result(a).ds, load_result(b).ds
    assert rb.attrs["reorder"] == "rcm"
    same_bits(ra, rb)
    assert main(["simulate", str(path), "--out", str(b), "--reorder", "amd"]) == 2
    assert "'amd' is not one of 'none', 'rcm'" in capsys.readouterr().err
    runs = []
    for over, out in ((), "s0"), (("--set", "simulation.reorder=rcm"), "s1"):
        code = main(["sweep", str(path), "--grid", "quantizer.delta=0.5,2", "--seeds", "2",
                     "--out", str(tmp_path / out), "--scheduler", "synchronous",
                     "--no-progress", "--no-plots", *over])  # fmt: skip
        assert code == 0, capsys.readouterr().err
        runs.append(pd.read_parquet(tmp_path / out / "runs.parquet"))
    num = runs[0].select_dtypes("number").columns.drop(["wall_seconds"], errors="ignore")
    assert runs[0][num].equals(runs[1][num])
