"""Tests of edgeagree.models: Chua's circuit of Sec. 4, linear models, user models."""

from __future__ import annotations

import math
import textwrap

import numpy as np
import pytest

from edgeagree.errors import ConfigError, UnknownChoiceError
from edgeagree.models import CHUA_DEFAULTS, MODELS, chua_lipschitz, resolve_model


def test_chua_matches_the_formula_of_sec_4_by_hand():
    # v = (2, 1, -1): l(2) = b*2 + 0.5 (a - b)(3 - 1) = -1.5 + (-4/3 + 3/4) = -2.0833...
    m = resolve_model("chua", {}, 3)
    l = -0.75 * 2 + 0.5 * (-4 / 3 + 0.75) * (3 - 1)
    want = [0.01 * (-2 + 1 - l), 0.001 * (2 - 1 - 1), -0.018 * 1]
    got = m.f(np.zeros(3), np.array([2.0, 1.0, -1.0]), 0.0)
    assert np.allclose(got, want, rtol=1e-15, atol=0)


def test_chua_defaults_are_the_papers():
    assert CHUA_DEFAULTS == {"zeta": 0.01, "tau": 0.001, "chi": 0.018, "a": -4 / 3, "b": -0.75}


def test_chua_lipschitz_is_exact_and_not_the_printed_value():
    info = resolve_model("chua", {}, 3).lipschitz()
    assert info.exact and info.xi1 == 0.0
    # Jacobian of the inner piece (|v1| < 1, slope a): its largest singular value
    J = np.array([[-0.01 * (1 - 4 / 3), 0.01, 0], [0.001, -0.001, 0.001], [0, -0.018, 0]])
    assert info.xi2 == pytest.approx(np.linalg.svd(J, compute_uv=False)[0], rel=1e-14)
    assert info.xi2 == pytest.approx(0.0206765245, rel=1e-9)
    assert abs(info.xi2 - 4.3871e-3) > 1e-2  # the paper's Sec. 4 value is smaller


def test_chua_xi2_bounds_sampled_quotients_and_is_nearly_attained():
    m = resolve_model("chua", {}, 3)
    rng = np.random.default_rng(0)
    v, z = rng.normal(0, 2, (20000, 3)), rng.normal(0, 2, (20000, 3))
    q = np.linalg.norm(m.f(0 * v, v, 0) - m.f(0 * z, z, 0), axis=1) / np.linalg.norm(v - z, axis=1)
    xi2 = chua_lipschitz().xi2
    assert q.max() <= xi2 * (1 + 1e-12)
    assert q.max() >= 0.95 * xi2


def test_double_integrator_and_linear():
    f0 = resolve_model("double-integrator", {}, 2).f(np.ones((4, 2)), np.ones((4, 2)), 0)
    assert f0.shape == (4, 2) and not f0.any()
    m = resolve_model("linear", {"Ax_1_2": 2.0, "Av_2_2": -3.0}, 2)
    x, v = np.array([1.0, 5.0]), np.array([7.0, 11.0])
    assert m.f(x, v, 0.0).tolist() == [10.0, -33.0]
    info = m.lipschitz()
    assert (info.xi1, info.xi2, info.exact) == (2.0, 3.0, True)


def _user_module(tmp_path, monkeypatch, body, name):
    (tmp_path / f"{name}.py").write_text(textwrap.dedent(body))
    monkeypatch.syspath_prepend(str(tmp_path))


def test_user_model_loads_and_its_lipschitz_is_estimated(tmp_path, monkeypatch):
    _user_module(
        tmp_path,
        monkeypatch,
        """
        import numpy as np
        def damp(x, v, t, k=1.0):
            return -k * np.sin(x)
    """,
        "usermod_ea_good",
    )
    m = resolve_model("usermod_ea_good:damp", {"k": 2.0}, 2)
    assert not m.compiled
    assert np.allclose(m.f(np.array([0.5, 0.0]), np.zeros(2), 0.0), [-2 * math.sin(0.5), 0])
    info = m.lipschitz(seed=3)
    assert not info.exact and "seed=3" in info.method
    assert 1.9 < info.xi1 <= 2.0 + 1e-9 and info.xi2 == 0.0


def test_user_model_with_wrong_output_shape_is_refused(tmp_path, monkeypatch):
    _user_module(
        tmp_path,
        monkeypatch,
        """
        def bad(x, v, t):
            return x.sum(axis=-1)
    """,
        "usermod_ea_bad",
    )
    with pytest.raises(ConfigError, match=r"agents\.model.*shaped like x.*\(2, 3\).*\(2,\)"):
        resolve_model("usermod_ea_bad:bad", {}, 3)


def test_unimportable_user_model():
    with pytest.raises(ConfigError, match="cannot load user model 'no_such_mod_xyz:f'"):
        resolve_model("no_such_mod_xyz:f", {}, 3)


def test_unknown_model_lists_the_valid_names():
    with pytest.raises(UnknownChoiceError, match="chua, double-integrator, linear"):
        resolve_model("lorenz", {}, 3)
    assert sorted(MODELS) == ["chua", "double-integrator", "linear"]


def test_bad_params_name_the_field():
    with pytest.raises(ConfigError, match=r"agents\.params\.zeta2.*valid parameters are zeta"):
        resolve_model("chua", {"zeta2": 1.0}, 3)
    with pytest.raises(ConfigError, match=r"agents\.params\.tau: expected a finite number"):
        resolve_model("chua", {"tau": math.nan}, 3)
    with pytest.raises(ConfigError, match=r"agents\.dim.*expected agents\.dim = 3, got 2"):
        resolve_model("chua", {}, 2)
    with pytest.raises(ConfigError, match=r"agents\.params\.tau: .*the string '0\.1'; write it"):
        resolve_model("chua", {"tau": "0.1"}, 3)  # float() parsed it
    with pytest.raises(ConfigError, match=r"agents\.params\.tau: .*the boolean True"):
        resolve_model("chua", {"tau": True}, 3)
