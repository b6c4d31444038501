"""Tests of edgeagree.metrics: steady-state error definitions, decay-rate fit, divergence.

References are hand-worked on short series (each test states its arithmetic) and analytic
exponentials, whose rate is known exactly.
"""

from __future__ import annotations

import numpy as np
import pytest

from edgeagree.errors import ConfigError, UnknownChoiceError
from edgeagree.metrics import (
    METRICS,
    STEADY_STATE_DEFINITIONS,
    decay_rate,
    is_diverged,
    metrics_from_result,
    run_metrics,
    steady_state_error,
    tail_mask,
)

T = np.linspace(0.0, 10.0, 11)  # t = 0, 1, ..., 10; horizon 10
Y = np.array([10.0, 9, 8, 7, 6, 5, 4, 3, 2.5, 1.5, 2.0])


def test_tail_is_the_last_fifth_of_the_horizon() -> None:
    # last 20% of [0, 10] is t >= 8: samples 8, 9, 10
    assert tail_mask(T, 0.2).nonzero()[0].tolist() == [8, 9, 10]
    # a tail shorter than one sample still keeps the last sample
    assert tail_mask(T, 1e-6).nonzero()[0].tolist() == [10]


@pytest.mark.parametrize(
    ("definition", "expected"),
    [
        ("tail_mean", (2.5 + 1.5 + 2.0) / 3),  # mean over t = 8, 9, 10
        ("tail_max", 2.5),  # max over t = 8, 9, 10
        ("final", 2.0),  # last sample
    ],
)
def test_steady_state_definitions_hand_worked(definition: str, expected: float) -> None:
    assert steady_state_error(T, Y, definition) == pytest.approx(expected, rel=1e-15)


def test_steady_state_is_batched_over_leading_axes() -> None:
    batch = np.stack([Y, 2 * Y, Y[::-1].copy()])
    got = steady_state_error(T, batch[None], "tail_mean")
    loop = [steady_state_error(T, row, "tail_mean") for row in batch]
    assert got.shape == (1, 3)
    np.testing.assert_allclose(got[0], loop, rtol=1e-15)
    assert got[0, 1] == pytest.approx(2 * 2.0, rel=1e-15)  # scales with the series


def test_unknown_definition_lists_the_valid_ones() -> None:
    with pytest.raises(
        UnknownChoiceError, match=r"'tail_median'.*\['final', 'tail_max', 'tail_mean'\]"
    ):
        steady_state_error(T, Y, "tail_median")


@pytest.mark.parametrize("tail", [0.0, 1.5, -0.2])
def test_tail_out_of_range_is_rejected(tail: float) -> None:
    with pytest.raises(ConfigError, match=r"tail: expected a fraction"):
        steady_state_error(T, Y, tail=tail)


def test_shape_mismatch_names_the_argument() -> None:
    with pytest.raises(ConfigError, match=r"norm: expected times of shape \(K,\)"):
        steady_state_error(T, Y[:-1])


def test_decay_rate_of_an_exact_exponential() -> None:
    t = np.linspace(0.0, 50.0, 501)
    y = 4.0 * np.exp(-0.5387 * t)  # the paper's pi = 0.5387 (Sec. 4.2) used as a rate
    assert decay_rate(t, y, window=(0.0, 1.0)) == pytest.approx(0.5387, rel=1e-10)


def test_decay_rate_window_selects_the_phase() -> None:
    # rate 1 on [0, 5], rate 0.2 on [5, 10] (continuous at t = 5)
    t = np.linspace(0.0, 10.0, 1001)
    y = np.where(t <= 5, np.exp(-t), np.exp(-5.0 - 0.2 * (t - 5)))
    assert decay_rate(t, y, window=(0.0, 0.5)) == pytest.approx(1.0, rel=1e-9)
    assert decay_rate(t, y, window=(0.5, 1.0)) == pytest.approx(0.2, rel=1e-9)


def test_decay_rate_leaves_out_the_floor_and_zeros() -> None:
    # decays at rate 2 then sits at an exact zero: the zeros must not enter the fit
    t = np.linspace(0.0, 10.0, 101)
    y = np.where(t < 6, np.exp(-2.0 * t), 0.0)
    assert decay_rate(t, y, window=(0.0, 1.0)) == pytest.approx(2.0, rel=1e-9)


def test_decay_rate_nan_with_fewer_than_two_points() -> None:
    t = np.linspace(0.0, 1.0, 3)
    assert np.isnan(decay_rate(t, [1.0, 0.0, 0.0], window=(0.0, 1.0)))


@pytest.mark.parametrize("window", [(0.5, 0.5), (-0.1, 0.5), (0.2, 1.2), (1.0,)])
def test_bad_window_is_rejected(window: tuple[float, ...]) -> None:
    with pytest.raises(ConfigError, match=r"window: expected"):
        decay_rate(T, Y, window=window)


def test_diverged_from_status_or_non_finite() -> None:
    norms = np.array([[1.0, 0.1], [1.0, np.nan], [1.0, 0.2]])
    assert is_diverged(norms).tolist() == [False, True, False]
    assert is_diverged(norms, ["ok", "ok", "diverged"]).tolist() == [False, True, True]


def test_run_metrics_hand_worked_and_nan_for_diverged() -> None:
    z = np.stack([Y, np.full(11, np.inf)])
    zT = np.stack([Y / 2, Y / 2])
    m = run_metrics(T, z, zT, ["ok", "ok"])
    assert set(m) == {*METRICS, "diverged"}
    assert m["diverged"].tolist() == [False, True]
    assert m["ss_z_tail_mean"][0] == pytest.approx(2.0, rel=1e-15)  # (2.5+1.5+2)/3
    assert m["ss_zT_tail_max"][0] == pytest.approx(1.25, rel=1e-15)  # 2.5 / 2
    assert m["final_zT"][0] == 1.0
    assert m["max_z"][0] == 10.0
    assert all(np.isnan(m[k][1]) for k in METRICS)


def test_every_definition_has_both_columns() -> None:
    for d in STEADY_STATE_DEFINITIONS:
        assert f"ss_z_{d}" in METRICS and f"ss_zT_{d}" in METRICS


def test_metrics_from_an_xarray_dataset() -> None:
    xr = pytest.importorskip("xarray")
    ds = xr.Dataset(
        {
            "z_norm": (("run", "t"), np.stack([Y, 3 * Y])),
            "z_T_norm": (("run", "t"), np.stack([Y, Y])),
            "status": (("run",), np.array(["ok", "diverged"])),
        },
        coords={"t": T},
    )
    m = metrics_from_result(ds)
    assert m["ss_z_final"].tolist()[0] == 2.0
    assert m["diverged"].tolist() == [False, True]
