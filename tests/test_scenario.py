"""Tests of edgeagree.scenario: the built-in scenarios, strict validation, overrides."""

from __future__ import annotations

import re
import textwrap
from pathlib import Path

import numpy as np
import pytest

from edgeagree.errors import ConfigError
from edgeagree.scenario import BUILTIN_SCENARIOS, load_scenario, scenario_from_dict

GOOD = textwrap.dedent(
    """
    [graph]
    edges = [[1, 2], [2, 3], [3, 4], [3, 5], [5, 1]]
    weights = [0.12, 0.24, 0.44, 0.43, 0.09]

    [agents]
    dim = 3
    model = "chua"

    [protocol]
    sigma = 1.64

    [quantizer]
    kind = "uniform"
    delta = 1.0

    [initial]
    low = -3.0
    high = 3.0
    seed = 0

    [simulation]
    t_end = 10.0
    dt = 0.01
    method = "rk4"
    """
)


def write(tmp_path: Path, text: str, name: str = "s.toml") -> Path:
    path = tmp_path / name
    path.write_text(text)
    return path


@pytest.mark.parametrize("name", BUILTIN_SCENARIOS)
def test_builtin_scenarios_load(name: str) -> None:
    sc = load_scenario(name)
    assert sc.name == name
    es = sc.edge_space()
    assert es.tree_edges.tolist() == [0, 1, 2, 3]
    assert sc.agents.lipschitz == (0.0, 4.3871e-3)  # Sec. 4, as published
    assert sc.protocol.alpha_value == pytest.approx(1.64**2)
    assert sc.protocol.beta_value == pytest.approx(1.64**3)


def test_paper_logarithmic_delta() -> None:
    sc = load_scenario("paper-logarithmic")
    assert sc.quantizer.kind == "logarithmic"
    # Sec. 4.2: delta_u = 0.01, delta_l = 1 - exp(-0.01) ~ 0.01
    assert 1 - np.exp(-sc.quantizer.delta) == pytest.approx(0.00995, abs=1e-5)


def test_file_scenario_and_initial_state(tmp_path: Path) -> None:
    sc = load_scenario(write(tmp_path, GOOD))
    assert sc.name == "s"
    x0, v0 = sc.initial_state()
    assert x0.shape == v0.shape == (5, 3)
    assert (x0 >= -3).all() and (x0 < 3).all()
    x1, _ = sc.initial_state()
    np.testing.assert_array_equal(x0, x1)  # deterministic
    x2, _ = sc.with_overrides({"initial.seed": 1}).initial_state()
    assert not np.array_equal(x0, x2)


def test_edge_list_relative_to_file(tmp_path: Path) -> None:
    (tmp_path / "edges.csv").write_text("tail,head,weight\n1,2,0.5\n2,3,0.25\n3,1,1\n")
    text = GOOD.replace(
        "edges = [[1, 2], [2, 3], [3, 4], [3, 5], [5, 1]]\n"
        "weights = [0.12, 0.24, 0.44, 0.43, 0.09]",
        'edge_list = "edges.csv"',
    )
    sc = load_scenario(write(tmp_path, text))
    assert sc.digraph().edges == [(1, 2), (2, 3), (3, 1)]
    np.testing.assert_array_equal(sc.digraph().weights, [0.5, 0.25, 1.0])


def test_explicit_initial_state(tmp_path: Path) -> None:
    x = [[float(i + j) for j in range(3)] for i in range(5)]
    text = GOOD.replace("low = -3.0\nhigh = 3.0\nseed = 0", f"x = {x}\nv = {x}")
    x0, v0 = load_scenario(write(tmp_path, text)).initial_state()
    np.testing.assert_array_equal(x0, x)
    np.testing.assert_array_equal(v0, x)


@pytest.mark.parametrize(
    ("old", "new", "match"),
    [
        ("dt = 0.01", "dt = 0.01\nfoo = 1", r"simulation\.foo: unknown key"),
        (
            "dt = 0.01",
            "dt = -0.01",
            r"simulation\.dt: expected a number > 0, got -0\.01; give a "
            r"number > 0, or leave dt out for its default 0\.01$",
        ),
        ("dt = 0.01", "dt = nan", r"simulation\.dt: expected a finite number, got nan"),
        ("sigma = 1.64", "sigma = inf", r"protocol\.sigma: expected a finite number, got inf"),
        ("t_end = 10.0", "t_end = 0.001", r"simulation: expected t_end >= dt"),
        (
            "0.43, 0.09]",
            "0.43, 0.0]",
            r"graph\.weights\[4\]: expected a number > 0, got 0\.0; "
            r"give a number > 0; an edge of weight 0 is no edge: remove it instead$",
        ),
        (
            "[[1, 2], [2, 3], [3, 4], [3, 5], [5, 1]]\nweights = [0.12, 0.24, 0.44, 0.43, 0.09]",
            "[]",
            r"graph\.edges: expected at least one \[tail, head\] pair, got \[\]; list the edges",
        ),
        ("0.43, 0.09]", "0.43]", r"graph: weights: expected 5 values \(one per edge\), got 4"),
        ("[5, 1]]", "[5, 5]]", r"graph\.edges\[4\]: self-loop at node 5"),
        ("[5, 1]]", "[3, 4]]", r"graph\.edges\[4\]: duplicate of edges\[2\]"),
        (
            "dim = 3",
            "dim = 0",
            r"agents\.dim: expected a number >= 1, got 0; give a number >= 1, "
            r"or leave dim out for its default 3$",
        ),
        ("dim = 3", "dim = 2.5", r"agents\.dim: expected a valid integer, got 2\.5"),
        ("low = -3.0", "low = 4.0", r"initial: expected low < high"),
        ('method = "rk4"', 'method = "rk45"', r"simulation\.method: expected one of"),
        ('kind = "uniform"', 'kind = "cubic"', r"quantizer"),
        ('model = "chua"', 'model = "duffing"', r"agents"),
        ("[graph]", "[graphs]", r"graphs: unknown key; did you mean 'graph'\?"),
        ("sigma = 1.64", "sigmaa = 1.64", r"protocol\.sigmaa: unknown key; did you mean 'sigma'\?"),
        (
            "dt = 0.01",
            "dt = 0.01\ntend = 1",
            r"simulation\.tend: unknown key; did you mean 't_end'",
        ),
        (
            "dt = 0.01",
            "dt = 0.01\nxyzzy = 1",
            r"simulation\.xyzzy: unknown key; the fields of "
            r"\[simulation\] are dt, event_tol, log_floor, .*, t_end, workers$",
        ),
        ("dt = 0.01", "dt = true", r"simulation\.dt: expected a number, got true"),
        ("low = -3.0", "low = false", r"initial\.low: expected a number, got false"),
        ("0.09]", "0.09]\nnodes = [1, 2, 3, 4]", r"graph\.edges\[3\]: unknown head node 5"),
        ("[5, 1]]", "[5, 1.5]]", r"graph\.edges\[4\]"),
    ],
)
def test_bad_fields_name_file_and_path(tmp_path: Path, old: str, new: str, match: str) -> None:
    assert old in GOOD
    path = write(tmp_path, GOOD.replace(old, new, 1))
    with pytest.raises(ConfigError, match=match) as info:
        load_scenario(path)
    assert str(path) in str(info.value)


@pytest.mark.parametrize(
    ("old", "new", "match"),
    [
        ("[5, 1]]", '[5, "1"]]', r"graph: node labels mix integers and strings: edges\[0\]\[0\] = "
         r"1 and edges\[4\]\[1\] = '1' \('1' is not the node 1\); write every label the same way"),
        ("0.09]", '0.09]\nnodes = [1, 2, 3, 4, "5"]', r"edges\[0\]\[0\] = 1 and nodes\[4\] = '5'"),
        ("0.09]", '0.09]\nroot = "a"', r"edges\[0\]\[0\] = 1 and root = 'a'; write every"),
    ],
)  # fmt: skip
def test_labels_that_mix_integers_and_strings(tmp_path: Path, old: str, new: str, match) -> None:
    # [5, "1"] made a sixth node "1" beside the node 1, without a word
    path = write(tmp_path, GOOD.replace(old, new, 1))
    with pytest.raises(ConfigError, match=match):
        load_scenario(path)
    text = GOOD.replace("[[1, 2], [2, 3], [3, 4], [3, 5], [5, 1]]",
                        '[["1", "2"], ["2", "3"], ["3", "4"], ["3", "5"], ["5", "1"]]')  # fmt: skip
    assert load_scenario(write(tmp_path, text)).digraph().nodes == ("1", "2", "3", "4", "5")


def test_not_quasi_strongly_connected_scenario(tmp_path: Path) -> None:
    # two cycles {1, 2} and {3, 4, 5} with no edge between them
    text = GOOD.replace(
        "[[1, 2], [2, 3], [3, 4], [3, 5], [5, 1]]", "[[1, 2], [2, 1], [4, 3], [3, 5], [5, 4]]"
    )
    sc = load_scenario(write(tmp_path, text))  # loads: simulating it is allowed
    with pytest.raises(ConfigError, match=r"s\.toml: graph: the digraph is not quasi-strongly"):
        sc.edge_space()


def test_bad_spanning_tree(tmp_path: Path) -> None:
    path = write(tmp_path, GOOD.replace("0.09]", "0.09]\nspanning_tree = [1, 2, 3]"))
    with pytest.raises(ConfigError, match=r"graph\.spanning_tree: .*has 4 edges, got 3"):
        load_scenario(path)
    for tree, match in (
        ("[1, 2, 3, 3]", r"edge numbers repeat in \[1, 2, 3, 3\]"),
        ("[0, 1, 2, 3]", r"1-based, in \[1, 5\]; got \[0\]"),
        ("[1, 2, 3, 9]", r"got \[9\] in \[1, 2, 3, 9\]"),
    ):
        path = write(tmp_path, GOOD.replace("0.09]", f"0.09]\nspanning_tree = {tree}"))
        with pytest.raises(ConfigError, match=match):
            load_scenario(path)


def test_wrong_initial_shape(tmp_path: Path) -> None:
    text = GOOD.replace("low = -3.0\nhigh = 3.0\nseed = 0", "x = [[0.0, 1.0]]\nv = [[0.0, 1.0]]")
    with pytest.raises(ConfigError, match=r"initial\.x: expected 5 rows .* got shape \(1, 2\)"):
        load_scenario(write(tmp_path, text))


def test_malformed_toml_and_missing_file(tmp_path: Path) -> None:
    with pytest.raises(ConfigError, match="malformed TOML"):
        load_scenario(write(tmp_path, "[graph\nedges = 1"))
    with pytest.raises(ConfigError, match="built-in names are"):
        load_scenario(tmp_path / "nope.toml")
    folder = re.escape(str(tmp_path))
    with pytest.raises(ConfigError, match=rf"edge list file 'missing\.csv' does not exist: looked "
                       rf"for '{folder}/missing\.csv', relative to the scenario file's folder "
                       rf"'{folder}'; check the name, or give an absolute path"):  # fmt: skip
        load_scenario(
            write(
                tmp_path,
                GOOD.replace(
                    "edges = [[1, 2], [2, 3], [3, 4], [3, 5], [5, 1]]\n"
                    "weights = [0.12, 0.24, 0.44, 0.43, 0.09]",
                    'edge_list = "missing.csv"',
                ),
            )
        )


def test_overrides_are_validated() -> None:
    sc = load_scenario("paper-uniform")
    assert sc.with_overrides({"protocol.sigma": 2.0}).protocol.sigma == 2.0
    assert sc.protocol.sigma == 1.64  # the original is untouched
    with pytest.raises(ConfigError, match=r"no field 'sigmaa' in protocol; valid fields"):
        sc.with_overrides({"protocol.sigmaa": 2.0})
    with pytest.raises(ConfigError, match=r"quantizer\.delta: expected a number > 0, got -1\.0"):
        sc.with_overrides({"quantizer.delta": -1.0})


@pytest.mark.parametrize(
    ("text", "match"),
    [
        (
            "[graph]\nedges = [[true, 2]]\n",
            r"graph\.edges\[0\]\[0\]: expected a node label \(an integer or a string\), got True$",
        ),
        (
            "[graph]\nedges = [[1, 2, 3]]\n",
            r"graph\.edges\[0\]: expected a \[tail, head\] pair of node labels, got \[1, 2, 3\]",
        ),
        (
            "[graph]\nedges = [[1, 2]]\n[agents]\nlipschitz = [0.0]\n",
            r"agents\.lipschitz\[1\]: expected two numbers \[xi_1, xi_2\] >= 0, got too few",
        ),
        ("", r"graph: the \[graph\] section is required$"),
        ("graph = 3\n", r"graph: expected a table"),
    ],
)
def test_messages_speak_the_file_format(tmp_path: Path, text: str, match: str) -> None:
    with pytest.raises(ConfigError, match=match):
        load_scenario(write(tmp_path, text))


def test_round_trip_through_dict() -> None:
    sc = load_scenario("paper-logarithmic")
    again = scenario_from_dict(sc.to_dict())
    assert again.model_dump() == sc.model_dump()
    assert '"kind": "logarithmic"' in sc.to_json()
