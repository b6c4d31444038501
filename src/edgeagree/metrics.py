"""Per-run metrics of a simulation: agreement error, decay rate, divergence.

Notation (Sec. 3 of the paper): the edge state ``z = [x_e; v_e]`` with ``x_e = (E^T ⊗ I_n) x``
and the spanning-tree state ``z_T = [x_T; v_T]`` of Eq. (STsubsys); ``|.|`` is the Euclidean
norm of the stacked vector. A run is sampled at times ``t_0 < t_1 < ... < t_K`` (the horizon is
``H = t_K - t_0``); the metrics below reduce the sampled norms ``|z(t_k)|`` and ``|z_T(t_k)|``
of each run to one number.

Steady-state agreement error (``STEADY_STATE_DEFINITIONS``), the ``|e_ss|`` of Table 1 of the
paper, which does not say how it was measured:

``"tail_mean"`` (the default)
    Mean of ``|z(t_k)|`` over the samples of the last ``tail`` fraction of the horizon
    (``t_k >= t_K - tail H``, ``tail = 0.2``). Under a uniform quantizer the state does not
    settle but keeps moving in the ball of Theorem 1 (1); the mean is a stable summary of it.
``"tail_max"``
    Maximum over the same samples: the empirical radius of the ball, the figure that Eq.
    (uccond) bounds (for ``|z_T|``).
``"final"``
    ``|z(t_K)|``: the last sample only.

Decay rate: ``-slope`` of the least-squares line through ``(t_k, ln |z_T(t_k)|)`` over a window
of the horizon (fractions ``window = (a, b)``: ``t_0 + a H <= t_k <= t_0 + b H``), leaving out
samples below ``floor`` times the run's largest ``|z_T|`` (round-off, or an exact zero). It is
the rate the trajectory estimate Eq. (esm) bounds from below (``|z_T(t)| <= c e^{-r t}``)
under a logarithmic quantizer. ``nan`` when fewer than two samples are left.

A run is *diverged* if the simulator says so (status ``"diverged"``) or any sampled norm is
not finite; all its other metrics are then ``nan``.

The table of metrics a sweep records per run is [`METRICS`][edgeagree.metrics.METRICS];
[`run_metrics()`][edgeagree.metrics.run_metrics] computes
all of them for a batch of runs at once.
"""

from __future__ import annotations

from collections.abc import Callable, Mapping, Sequence
from typing import Any

import numpy as np
from numpy.typing import ArrayLike, NDArray

from .errors import ConfigError, UnknownChoiceError

__all__ = [
    "DEFAULT_DEFINITION",
    "DEFAULT_TAIL",
    "DEFAULT_WINDOW",
    "METRICS",
    "QUANTILES",
    "STEADY_STATE_DEFINITIONS",
    "decay_rate",
    "describe",
    "is_diverged",
    "metrics_from_result",
    "run_metrics",
    "steady_state_error",
]

Array = NDArray[np.float64]

#: Default definition of the steady-state error.
DEFAULT_DEFINITION = "tail_mean"
#: Default fraction of the horizon that makes up the "tail".
DEFAULT_TAIL = 0.2
#: Default window (fractions of the horizon) of the decay-rate fit.
DEFAULT_WINDOW = (0.0, 0.5)
#: Default relative floor of the decay-rate fit.
DEFAULT_FLOOR = 1e-12


def _tail_mean(y: Array, mask: NDArray[np.bool_]) -> Array:
    return np.asarray(np.sum(np.where(mask, y, 0.0), axis=-1) / np.sum(mask))


def _tail_max(y: Array, mask: NDArray[np.bool_]) -> Array:
    return np.asarray(np.max(np.where(mask, y, -np.inf), axis=-1))


def _final(y: Array, mask: NDArray[np.bool_]) -> Array:
    return np.asarray(y[..., -1])


#: Definitions of the steady-state error: name -> (reduction, one-line description).
STEADY_STATE_DEFINITIONS: dict[str, tuple[Callable[[Array, NDArray[np.bool_]], Array], str]] = {
    "tail_mean": (_tail_mean, "mean of the norm over the last `tail` fraction of the horizon"),
    "tail_max": (_tail_max, "maximum of the norm over the last `tail` fraction of the horizon"),
    "final": (_final, "the norm at the last sample"),
}

#: The per-run metrics a sweep records: column name -> description.
METRICS: dict[str, str] = {
    **{
        f"ss_z_{d}": f"steady-state |z|, {desc}"
        for d, (_, desc) in STEADY_STATE_DEFINITIONS.items()
    },
    **{
        f"ss_zT_{d}": f"steady-state |z_T|, {desc}"
        for d, (_, desc) in STEADY_STATE_DEFINITIONS.items()
    },
    "final_z": "|z| at the last sample",
    "final_zT": "|z_T| at the last sample",
    "max_z": "largest |z| over the run",
    "decay_rate_zT": "fitted exponential decay rate of |z_T| over the window (1/time)",
}


def _validate_series(t: ArrayLike, y: ArrayLike, name: str) -> tuple[Array, Array]:
    tt = np.asarray(t, dtype=np.float64)
    yy = np.asarray(y, dtype=np.float64)
    if tt.ndim != 1 or tt.size < 1 or yy.ndim < 1 or yy.shape[-1] != tt.size:
        raise ConfigError(
            f"expected times of shape (K,) and {name} of shape (..., K) with K >= 1, got "
            f"{tt.shape} and {yy.shape}",
            field=name,
        )
    if tt.size > 1 and not np.all(np.diff(tt) > 0):
        raise ConfigError("expected strictly increasing sample times", field="t")
    return tt, yy


def validate_fraction(value: Any, name: str) -> float:
    """Return ``value`` as a float in ``(0,
    1]``, or raise [`ConfigError`][edgeagree.errors.ConfigError] naming it."""
    v = float(value)
    if not 0.0 < v <= 1.0:
        raise ConfigError(
            f"expected a fraction of the horizon in (0, 1], got {value!r}", field=name
        )
    return v


def tail_mask(t: ArrayLike, tail: float = DEFAULT_TAIL) -> NDArray[np.bool_]:
    """The samples in the last ``tail`` fraction of the horizon (always at least the last).

    Parameters
    ----------
    t : (K,) array_like of float
        Increasing sample times.
    tail : float
        Fraction of the horizon, in ``(0, 1]``.

    Returns
    -------
    (K,) ndarray of bool

    Examples
    --------
    >>> tail_mask([0.0, 1.0, 2.0, 3.0, 4.0, 5.0], 0.2).tolist()
    [False, False, False, False, True, True]
    """
    tt = np.asarray(t, dtype=np.float64)
    frac = validate_fraction(tail, "tail")
    start = tt[-1] - frac * (tt[-1] - tt[0])
    mask = tt >= start - 1e-12 * max(1.0, abs(tt[-1]))
    mask[-1] = True
    return mask


def steady_state_error(
    t: ArrayLike,
    norm: ArrayLike,
    definition: str = DEFAULT_DEFINITION,
    tail: float = DEFAULT_TAIL,
) -> Array:
    """Steady-state agreement error of sampled norms (the ``|e_ss|`` of Table 1).

    Parameters
    ----------
    t : (K,) array_like of float
        Increasing sample times.
    norm : (..., K) array_like of float
        ``|z(t_k)|`` (or ``|z_T(t_k)|``) of one run or a batch of runs.
    definition : {"tail_mean", "tail_max", "final"}
        See the module docstring
        ([`STEADY_STATE_DEFINITIONS`][edgeagree.metrics.STEADY_STATE_DEFINITIONS]).
    tail : float
        Fraction of the horizon, in ``(0, 1]``, for the ``tail_*`` definitions.

    Returns
    -------
    (...) ndarray of float

    Raises
    ------
    UnknownChoiceError
        If ``definition`` is not a known one (the message lists them).

    Examples
    --------
    >>> t = [0.0, 1.0, 2.0, 3.0, 4.0]
    >>> float(steady_state_error(t, [9.0, 5.0, 3.0, 1.0, 2.0], tail=0.5))
    2.0
    >>> float(steady_state_error(t, [9.0, 5.0, 3.0, 1.0, 2.0], "tail_max", tail=0.5))
    3.0
    """
    if definition not in STEADY_STATE_DEFINITIONS:
        raise UnknownChoiceError(
            f"definition: unknown steady-state definition {definition!r}; valid names are "
            f"{sorted(STEADY_STATE_DEFINITIONS)}",
            field="definition",
        )
    tt, y = _validate_series(t, norm, "norm")
    reduce, _ = STEADY_STATE_DEFINITIONS[definition]
    return reduce(y, tail_mask(tt, tail))


def decay_rate(
    t: ArrayLike,
    norm: ArrayLike,
    window: Sequence[float] = DEFAULT_WINDOW,
    floor: float = DEFAULT_FLOOR,
) -> Array:
    """Fitted exponential decay rate ``r`` of ``|z_T(t)| ~ c e^{-r t}`` over a window.

    Parameters
    ----------
    t : (K,) array_like of float
        Increasing sample times.
    norm : (..., K) array_like of float
        Sampled norms, one row per run.
    window : (float, float)
        Start and end of the fit as fractions of the horizon, ``0 <= a < b <= 1``.
    floor : float
        Samples below ``floor * max_k norm`` (per run) are left out of the fit.

    Returns
    -------
    (...) ndarray of float
        ``-slope`` of the least-squares line through ``(t_k, ln norm_k)``; ``nan`` where fewer
        than two samples remain.

    Notes
    -----
    With ``w_k`` the 0/1 weights of the kept samples,

    $$
    r = -\\frac{\\sum_k w_k (t_k - \\bar t)(\\ln y_k - \\bar{\\ell})}
             {\\sum_k w_k (t_k - \\bar t)^2}.
    $$

    Examples
    --------
    >>> t = np.linspace(0.0, 10.0, 101)
    >>> round(float(decay_rate(t, 3.0 * np.exp(-0.7 * t))), 12)
    0.7
    """
    tt, y = _validate_series(t, norm, "norm")
    a, b = _validate_window(window)
    t0, horizon = tt[0], tt[-1] - tt[0]
    in_window = (tt >= t0 + a * horizon - 1e-12) & (tt <= t0 + b * horizon + 1e-12)
    with np.errstate(invalid="ignore", divide="ignore"):
        peak = np.max(np.where(np.isfinite(y), y, -np.inf), axis=-1, keepdims=True)
        w = in_window & np.isfinite(y) & (y > floor * peak) & (y > 0.0)
        n = np.sum(w, axis=-1)
        logy = np.where(w, np.log(np.where(w, y, 1.0)), 0.0)
        t_bar = np.sum(w * tt, axis=-1, keepdims=True) / np.maximum(n, 1)[..., None]
        l_bar = np.sum(logy, axis=-1, keepdims=True) / np.maximum(n, 1)[..., None]
        dt = np.where(w, tt - t_bar, 0.0)
        slope = np.sum(dt * (logy - l_bar), axis=-1) / np.sum(dt * dt, axis=-1)
    return np.asarray(np.where(n >= 2, -slope, np.nan))


def _validate_window(window: Sequence[float]) -> tuple[float, float]:
    try:
        a, b = (float(w) for w in window)
    except (TypeError, ValueError):
        raise ConfigError(
            f"expected two fractions (a, b), got {window!r}", field="window"
        ) from None
    if not 0.0 <= a < b <= 1.0:
        raise ConfigError(f"expected 0 <= a < b <= 1, got ({a}, {b})", field="window")
    return a, b


def is_diverged(norm: ArrayLike, status: ArrayLike | None = None) -> NDArray[np.bool_]:
    """Whether each run diverged: status ``"diverged"`` or a non-finite sampled norm.

    Parameters
    ----------
    norm : (..., K) array_like of float
        Sampled norms.
    status : (...) array_like of str, optional
        The simulator's per-run status (``"ok"`` or ``"diverged"``).

    Returns
    -------
    (...) ndarray of bool

    Examples
    --------
    >>> is_diverged([[1.0, 0.5], [1.0, np.inf]]).tolist()
    [False, True]
    """
    y = np.asarray(norm, dtype=np.float64)
    bad = ~np.all(np.isfinite(y), axis=-1)
    if status is not None:
        bad = bad | (np.asarray(status).astype(str) == "diverged")
    return np.asarray(bad)


def run_metrics(
    t: ArrayLike,
    z_norm: ArrayLike,
    zT_norm: ArrayLike,
    status: ArrayLike | None = None,
    *,
    tail: float = DEFAULT_TAIL,
    window: Sequence[float] = DEFAULT_WINDOW,
) -> dict[str, NDArray[Any]]:
    """Every metric of [`METRICS`][edgeagree.metrics.METRICS] plus ``diverged``, for a batch of
    runs.

    Parameters
    ----------
    t : (K,) array_like of float
        Sample times.
    z_norm, zT_norm : (B, K) array_like of float
        ``|z(t_k)|`` and ``|z_T(t_k)|`` of each run.
    status : (B,) array_like of str, optional
        The simulator's per-run status.
    tail, window : float, (2,) sequence of float
        See [`steady_state_error()`][edgeagree.metrics.steady_state_error] and
        [`decay_rate()`][edgeagree.metrics.decay_rate].

    Returns
    -------
    dict of str to (B,) ndarray
        Float metrics (``nan`` for diverged runs) and the bool ``"diverged"``.

    Examples
    --------
    >>> t = np.linspace(0.0, 4.0, 5)
    >>> m = run_metrics(t, [[4.0, 3.0, 2.0, 1.0, 1.0]], [[2.0, 1.0, 0.5, 0.25, 0.25]])
    >>> float(m["ss_z_tail_mean"][0]), float(m["final_zT"][0]), bool(m["diverged"][0])
    (1.0, 0.25, False)
    """
    tt, z = _validate_series(t, z_norm, "z_norm")
    _, zT = _validate_series(tt, zT_norm, "zT_norm")
    z, zT = np.atleast_2d(z), np.atleast_2d(zT)
    diverged = is_diverged(z, status) | is_diverged(zT)
    out: dict[str, NDArray[Any]] = {}
    for name, y in (("z", z), ("zT", zT)):
        for d in STEADY_STATE_DEFINITIONS:
            out[f"ss_{name}_{d}"] = steady_state_error(tt, y, d, tail)
    out["final_z"], out["final_zT"] = z[:, -1].copy(), zT[:, -1].copy()
    with np.errstate(invalid="ignore"):
        out["max_z"] = np.max(z, axis=-1)
    out["decay_rate_zT"] = decay_rate(tt, zT, window)
    for key in METRICS:
        out[key] = np.where(diverged, np.nan, out[key])
    out["diverged"] = diverged
    return out


def metrics_from_result(
    result: Any,
    *,
    tail: float = DEFAULT_TAIL,
    window: Sequence[float] = DEFAULT_WINDOW,
) -> dict[str, NDArray[Any]]:
    """[`run_metrics()`][edgeagree.metrics.run_metrics] of a simulation result (batched or single).

    Parameters
    ----------
    result : SimulationResult or xarray.Dataset or mapping
        Anything with a time coordinate ``t`` (or ``time``), variables ``z_norm`` and
        ``z_T_norm`` with time last (``(B, K)`` or ``(K,)``) and, optionally, ``status``.
    tail, window : see [`run_metrics()`][edgeagree.metrics.run_metrics].

    Returns
    -------
    dict of str to (B,) ndarray
    """
    ds = _as_mapping(result)
    t = ds["t"] if "t" in ds else ds["time"]
    status = ds.get("status")
    if status is not None:
        status = np.atleast_1d(np.asarray(status))
    return run_metrics(
        np.asarray(t), np.asarray(ds["z_norm"]), np.asarray(ds["z_T_norm"]), status,
        tail=tail, window=window,
    )  # fmt: skip


def _as_mapping(result: Any) -> Mapping[str, Any]:
    """The arrays [`metrics_from_result()`][edgeagree.metrics.metrics_from_result] needs, from a
    SimulationResult (``.ds``), an
    ``xarray.Dataset`` or a plain mapping."""
    ds = getattr(result, "ds", result)
    keys = ("t", "time", "z_norm", "z_T_norm", "status")
    return {k: np.asarray(ds[k]) for k in keys if k in ds}


#: The quantiles every summary of runs reports, by column suffix.
QUANTILES = {"q05": 0.05, "q25": 0.25, "median": 0.5, "q75": 0.75, "q95": 0.95}


def describe(values: ArrayLike) -> dict[str, float | int | None]:
    """Summary statistics of the finite values of a set of runs (one rule for every report).

    Parameters
    ----------
    values : (R,) array_like of float
        One value per run; NaN and inf (diverged runs, undefined metrics) are left out.

    Returns
    -------
    dict
        ``mean``, ``std`` (the sample standard deviation, ``ddof = 1``; ``0`` for one value),
        the quantiles of [QUANTILES][edgeagree.metrics.QUANTILES], and ``n`` (the number of
        finite values). Statistics of no values are ``None``.

    Examples
    --------
    >>> d = describe([1.0, 2.0, 3.0, float("nan")])
    >>> d["mean"], d["std"], d["median"], d["n"]
    (2.0, 1.0, 2.0, 3)
    """
    arr = np.asarray(values, dtype=np.float64).ravel()
    ok = arr[np.isfinite(arr)]
    if ok.size == 0:
        return {"mean": None, "std": None, **dict.fromkeys(QUANTILES), "n": 0}
    qs = np.quantile(ok, list(QUANTILES.values()))
    return {
        "mean": float(ok.mean()),
        "std": float(ok.std(ddof=1)) if ok.size > 1 else 0.0,
        **{k: float(q) for k, q in zip(QUANTILES, qs, strict=True)},
        "n": int(ok.size),
    }
