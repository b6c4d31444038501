"""Agent models: the unknown nonlinear term ``f(x_i, v_i, t)`` of Eq. (6) of the paper.

Each agent obeys ``x_i' = v_i``, ``v_i' = f(x_i, v_i, t) + u_i`` (Eqs. (5)-(6)), with ``x_i``,
``v_i`` in ``R^n`` (``n = dim``). Assumption 1 asks for constants ``xi_1``, ``xi_2`` with
``|f(x, v, t) - f(y, z, t)| <= xi_1 |x - y| + xi_2 |v - z|``;
[`AgentModel.lipschitz()`][edgeagree.models.AgentModel.lipschitz]
returns them with a flag that says whether they are exact.

Registered models (``MODELS``):

``"chua"``
    Chua's circuit of Sec. 4 (``dim = 3``), params ``zeta, tau, chi, a, b`` (defaults
    ``0.01, 0.001, 0.018, -4/3, -3/4``). ``f`` depends on ``v`` only and is piecewise linear,
    so ``xi_1 = 0`` and ``xi_2 = max`` over its two linear pieces of the spectral norm of the
    Jacobian, both exact. For the defaults ``xi_2 = 0.0206765...``, not the ``4.3871e-3`` the
    paper quotes.
``"double-integrator"``
    ``f = 0``; ``xi_1 = xi_2 = 0``.
``"linear"``
    ``f = A_x x + A_v v``, entries given as params ``Ax_i_j`` / ``Av_i_j`` (1-based row ``i``,
    column ``j``; missing entries are 0); ``xi = (||A_x||_2, ||A_v||_2)``, exact.
``"module:function"``
    A user function ``f(x, v, t, **params)`` returning an array shaped like ``x`` (``x``, ``v``
    of shape ``(..., dim)``). Its output shape is checked once on a probe input. Lipschitz
    constants are estimated from seeded difference quotients (``exact=False``). The compiled
    kernel does not call it: user models run on the numpy path (the coupling is still
    compiled; ``f`` is evaluated by numpy once per stage).

Built-in models carry an integer `code` and a float64 parameter vector
`param_vector` that the numba kernel reads.
"""

from __future__ import annotations

import contextlib
import importlib
import math
import os
import sys
from collections.abc import Callable, Mapping, Sequence
from dataclasses import dataclass, field
from pathlib import Path
from typing import Any

import numpy as np
from numpy.typing import NDArray

from ._validate import real_scalar
from .errors import ConfigError, UnknownChoiceError

__all__ = [
    "CHUA_DEFAULTS",
    "MODELS",
    "MODEL_CODES",
    "AgentModel",
    "LipschitzInfo",
    "chua_lipschitz",
    "resolve_model",
]

Array = NDArray[np.float64]

#: Chua parameters of Sec. 4 of the paper (the chaotic regime).
CHUA_DEFAULTS: dict[str, float] = {
    "zeta": 0.01,
    "tau": 0.001,
    "chi": 0.018,
    "a": -4.0 / 3.0,
    "b": -3.0 / 4.0,
}

#: Integer codes of the models the compiled kernel evaluates itself (-1: numpy path).
MODEL_CODES: dict[str, int] = {"double-integrator": 0, "chua": 1, "linear": 2, "user": -1}


@dataclass(frozen=True)
class LipschitzInfo:
    """Constants of Assumption 1: ``|f(x,v,t) - f(y,z,t)| <= xi1 |x-y| + xi2 |v-z|``.

    Attributes
    ----------
    xi1, xi2 : float
        The constants.
    exact : bool
        True when they are the smallest valid constants, False for an estimate.
    method : str
        How they were obtained.
    """

    xi1: float
    xi2: float
    exact: bool
    method: str


@dataclass(frozen=True, eq=False)
class AgentModel:
    """An agent model ``f(x, v, t)``; build one with
    [`resolve_model()`][edgeagree.models.resolve_model].

    Attributes
    ----------
    name : str
        Registry name (or ``"module:function"``).
    dim : int
        ``n``, the dimension of ``x_i`` and ``v_i``.
    params : mapping of str to float
        The parameters (defaults filled in).
    code : int
        Kernel code (``MODEL_CODES``); ``-1`` for user models (numpy path).
    param_vector : (P,) ndarray of float64
        Parameters in the kernel's order: chua ``[zeta, tau, chi, a, b]``; linear
        ``[A_x.ravel(), A_v.ravel()]``; empty otherwise.
    """

    name: str
    dim: int
    params: Mapping[str, float]
    code: int
    param_vector: Array
    _func: Callable[..., Any] | None = field(default=None, repr=False)

    @property
    def compiled(self) -> bool:
        """True when the numba kernel evaluates ``f`` itself."""
        return self.code >= 0

    def f(self, x: Array, v: Array, t: float) -> Array:
        """Evaluate ``f``.

        Parameters
        ----------
        x, v : (..., dim) ndarray of float
        t : float

        Returns
        -------
        (..., dim) ndarray of float64
        """
        x = np.asarray(x, dtype=np.float64)
        v = np.asarray(v, dtype=np.float64)
        if self.code == 0:
            return np.zeros(np.broadcast_shapes(x.shape, v.shape))
        if self.code == 1:
            return _chua(v, *self.param_vector)
        if self.code == 2:
            A_x, A_v = self._matrices()
            return x @ A_x.T + v @ A_v.T
        assert self._func is not None
        return np.asarray(self._func(x, v, t, **self.params), dtype=np.float64)

    def _matrices(self) -> tuple[Array, Array]:
        n = self.dim
        p = self.param_vector
        return p[: n * n].reshape(n, n), p[n * n :].reshape(n, n)

    def lipschitz(self, samples: int = 2000, seed: int = 0) -> LipschitzInfo:
        """The constants ``(xi_1, xi_2)`` of Assumption 1.

        Parameters
        ----------
        samples : int
            Number of sample pairs for user models (ignored otherwise).
        seed : int
            Seed of the sampling for user models.
        """
        if self.code == 0:
            return LipschitzInfo(0.0, 0.0, True, "f = 0")
        if self.code == 1:
            return chua_lipschitz(**dict(self.params))
        if self.code == 2:
            A_x, A_v = self._matrices()
            return LipschitzInfo(
                float(np.linalg.norm(A_x, 2)),
                float(np.linalg.norm(A_v, 2)),
                True,
                "spectral norms of A_x and A_v",
            )
        return _sampled_lipschitz(self, samples, seed)


def _chua(v: Array, zeta: float, tau: float, chi: float, a: float, b: float) -> Array:
    v1, v2, v3 = v[..., 0], v[..., 1], v[..., 2]
    l = b * v1 + 0.5 * (a - b) * (np.abs(v1 + 1.0) - np.abs(v1 - 1.0))
    return np.stack([zeta * (-v1 + v2 - l), tau * (v1 - v2 + v3), -chi * v2], axis=-1)


def chua_lipschitz(
    zeta: float = 0.01, tau: float = 0.001, chi: float = 0.018, a: float = -4 / 3, b: float = -3 / 4
) -> LipschitzInfo:
    """Exact Lipschitz constants of Chua's ``f`` (Sec. 4 of the paper).

    Notes
    -----
    ``f`` does not depend on ``x`` (``xi_1 = 0``) and is continuous and piecewise linear in
    ``v`` with Jacobian

    $$
    J_s = \\begin{pmatrix} -\\zeta (1 + s) & \\zeta & 0 \\\\
          \\tau & -\\tau & \\tau \\\\ 0 & -\\chi & 0 \\end{pmatrix},
    \\quad s = a \\ (|v_1| < 1), \\quad s = b \\ (|v_1| > 1),
    $$

    so the smallest ``xi_2`` is ``max_s ||J_s||_2`` (integrate the Jacobian along the segment;
    the bound is attained inside either piece).

    Examples
    --------
    >>> round(chua_lipschitz().xi2, 6)
    0.020677
    """
    norms = [np.linalg.norm(_chua_jacobian(zeta, tau, chi, s), 2) for s in (a, b)]
    return LipschitzInfo(0.0, float(max(norms)), True, "max spectral norm of the linear pieces")


def _chua_jacobian(zeta: float, tau: float, chi: float, s: float) -> Array:
    return np.array([[-zeta * (1 + s), zeta, 0.0], [tau, -tau, tau], [0.0, -chi, 0.0]])


def _sampled_lipschitz(model: AgentModel, samples: int, seed: int) -> LipschitzInfo:
    rng = np.random.default_rng(seed)
    n = model.dim
    x, v = rng.normal(0, 3, (samples, n)), rng.normal(0, 3, (samples, n))
    scale = 10.0 ** rng.uniform(-6, 0, (samples, 1))
    dx, dv = rng.normal(size=(samples, n)) * scale, rng.normal(size=(samples, n)) * scale
    t = float(rng.uniform(0, 10))
    f0 = model.f(x, v, t)
    xi1 = np.linalg.norm(model.f(x + dx, v, t) - f0, axis=1) / np.linalg.norm(dx, axis=1)
    xi2 = np.linalg.norm(model.f(x, v + dv, t) - f0, axis=1) / np.linalg.norm(dv, axis=1)
    return LipschitzInfo(
        float(np.max(xi1)),
        float(np.max(xi2)),
        False,
        f"max of {samples} sampled difference quotients (seed={seed}); a lower estimate",
    )


# ---------------------------------------------------------------------- registry
def _params(
    name: str, given: Mapping[str, float], defaults: Mapping[str, float]
) -> dict[str, float]:
    out = dict(defaults)
    for key, value in given.items():
        if key not in defaults:
            raise ConfigError(
                f"unknown parameter {key!r} for model {name!r}; valid parameters are "
                f"{', '.join(defaults) or '(none)'}",
                field=f"agents.params.{key}",
            )
        out[key] = _finite(key, value)
    return out


def _finite(key: str, value: Any) -> float:
    real_scalar(f"agents.params.{key}", value)
    try:
        x = float(value)
    except (TypeError, ValueError):
        x = math.nan
    if not math.isfinite(x):
        raise ConfigError(f"expected a finite number, got {value!r}", field=f"agents.params.{key}")
    return x


def _make_double_integrator(params: Mapping[str, float], dim: int) -> AgentModel:
    p = _params("double-integrator", params, {})
    return AgentModel("double-integrator", dim, p, 0, np.zeros(0))


def _make_chua(params: Mapping[str, float], dim: int) -> AgentModel:
    if dim != 3:
        raise ConfigError(
            f"Chua's circuit has 3 components; expected agents.dim = 3, got {dim}",
            field="agents.dim",
        )
    p = _params("chua", params, CHUA_DEFAULTS)
    vec = np.array([p[k] for k in CHUA_DEFAULTS], dtype=np.float64)
    return AgentModel("chua", dim, p, 1, _ro(vec))


def _make_linear(params: Mapping[str, float], dim: int) -> AgentModel:
    names = [
        f"{m}_{i}_{j}" for m in ("Ax", "Av") for i in range(1, dim + 1) for j in range(1, dim + 1)
    ]
    p = _params("linear", params, dict.fromkeys(names, 0.0))
    vec = np.array([p[k] for k in names], dtype=np.float64)
    return AgentModel("linear", dim, p, 2, _ro(vec))


def _ro(a: Array) -> Array:
    a.setflags(write=False)
    return a


#: Registered model names, each mapped to its constructor ``(params, dim) -> AgentModel``.
MODELS: dict[str, Callable[[Mapping[str, float], int], AgentModel]] = {
    "chua": _make_chua,
    "double-integrator": _make_double_integrator,
    "linear": _make_linear,
}


def _import_user(module_name: str, search: Sequence[str]) -> Any:
    """Import ``module_name`` with the folders of ``search`` first on ``sys.path``."""
    folders = [str(Path(f).resolve()) for f in search]
    added = [f for f in folders if f not in sys.path]
    sys.path[:0] = added
    try:
        return importlib.import_module(module_name)
    finally:
        for f in added:
            with contextlib.suppress(ValueError):
                sys.path.remove(f)


def _load_user(
    name: str, params: Mapping[str, float], dim: int, search: Sequence[str] = ()
) -> AgentModel:
    module_name, _, func_name = name.partition(":")
    where = "the scenario's folder, the current folder or PYTHONPATH"
    try:
        module = _import_user(module_name, (*search, os.getcwd()))
    except ImportError as exc:
        raise ConfigError(
            f"cannot load user model {name!r} ({exc}); give 'module:function' with the module "
            f"in {where}",
            field="agents.model",
        ) from None
    except Exception as exc:  # the module's own error: SyntaxError, or any raise on import
        line = f" (line {exc.lineno})" if isinstance(exc, SyntaxError) and exc.lineno else ""
        raise ConfigError(
            f"user module {module_name!r} failed on import with {type(exc).__name__}{line}: "
            f"{exc}; fix the module",
            field="agents.model",
        ) from None
    func = getattr(module, func_name, None)
    if func is None:
        raise ConfigError(
            f"module {module_name!r} has no function {func_name!r}", field="agents.model"
        )
    if not callable(func):
        raise ConfigError(f"{name!r} is not callable", field="agents.model")
    p = {k: _finite(k, v) for k, v in params.items()}
    model = AgentModel(name, dim, p, -1, np.zeros(0), func)
    _probe(model)
    return model


def _probe(model: AgentModel) -> None:
    rng = np.random.default_rng(12345)
    x, v = rng.normal(size=(2, model.dim)), rng.normal(size=(2, model.dim))
    try:
        out = np.asarray(model.f(x, v, 0.0))
    except Exception as exc:
        raise ConfigError(
            f"user model {model.name!r} failed on a probe input x, v of shape (2, {model.dim}): "
            f"{type(exc).__name__}: {exc}",
            field="agents.model",
        ) from exc
    if out.shape != x.shape:
        raise ConfigError(
            f"user model {model.name!r} must return an array shaped like x; for x, v of shape "
            f"{x.shape} it returned shape {out.shape}. Make f(x, v, t) work on (..., dim) "
            "arrays (use x[..., k] for component k)",
            field="agents.model",
        )


def resolve_model(
    name: str, params: Mapping[str, float], dim: int, search: Sequence[str] = ()
) -> AgentModel:
    """Return the agent model ``name`` with parameters ``params`` and dimension ``dim``.

    Parameters
    ----------
    name : str
        A key of ``MODELS`` or ``"module:function"`` for a user model.
    params : mapping of str to float
        Model parameters; unknown names are refused (user models get them as keywords).
    dim : int
        ``n``, the dimension of each agent's ``x_i`` and ``v_i``.
    search : sequence of str, optional
        Folders searched first for the module of a ``"module:function"`` model (a scenario
        passes its own folder); the current folder is searched after them, then
        ``sys.path``.

    Raises
    ------
    UnknownChoiceError
        If ``name`` is neither registered nor of the form ``module:function``.
    ConfigError
        For an unknown or non-finite parameter (field ``agents.params.<name>``), a ``dim`` the
        model cannot have (``agents.dim``), or a user model that cannot be loaded or returns
        the wrong shape (``agents.model``).

    Examples
    --------
    >>> m = resolve_model("chua", {}, 3)
    >>> m.f([[0.0, 0.0, 0.0]], [[0.5, 0.0, 0.0]], 0.0).round(6).tolist()
    [[0.001667, 0.0005, -0.0]]
    """
    if isinstance(dim, bool) or not isinstance(dim, int | np.integer) or dim < 1:
        raise ConfigError(f"expected a positive integer, got {dim!r}", field="agents.dim")
    if name in MODELS:
        return MODELS[name](params, int(dim))
    if ":" in name:
        return _load_user(name, params, int(dim), search)
    raise UnknownChoiceError(
        f"unknown model {name!r}; valid models are {', '.join(sorted(MODELS))} or "
        "'module:function' for a user model",
        field="agents.model",
    )
