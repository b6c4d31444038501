"""The netCDF files follow CF-1.10: a simulation result and a sweep's ``results.nc``.

Checked by opening the written files with xarray (no CF checker needed): the global
attributes, ``long_name`` on every variable and coordinate, ``units`` on every numeric one,
the time coordinate's ``standard_name``/``axis``, and the sweep file's names and types equal
to those of its run table (``runs.parquet``).
"""

from __future__ import annotations

from pathlib import Path
from typing import Any

import numpy as np
import pandas as pd
import pytest
import xarray as xr

from edgeagree.scenario import load_scenario
from edgeagree.simulation import simulate, simulate_batch

from .test_sweep import fake_runner, sweep

GLOBALS = ("Conventions", "title", "history", "source")


def _check_cf(ds: xr.Dataset) -> None:
    assert ds.attrs["Conventions"] == "CF-1.10"
    for key in GLOBALS:
        assert isinstance(ds.attrs[key], str) and ds.attrs[key], key
    for name, var in ds.variables.items():
        assert var.attrs.get("long_name"), f"{name} has no long_name"
        if np.issubdtype(var.dtype, np.number) or var.dtype == bool:
            assert "units" in var.attrs, f"{name} has no units"
    assert "description" not in {k for v in ds.variables.values() for k in v.attrs}


@pytest.fixture
def short() -> Any:
    return load_scenario("paper-uniform").with_overrides({"simulation.t_end": 0.5})


@pytest.mark.parametrize("batch", [False, True])
def test_simulation_file_is_cf(short: Any, tmp_path: Path, batch: bool) -> None:
    res = simulate_batch(short, seeds=[0, 1]) if batch else simulate(short)
    res.to_netcdf(tmp_path / "run.nc")
    with xr.open_dataset(tmp_path / "run.nc", engine="h5netcdf") as ds:
        _check_cf(ds)
        assert ds["time"].attrs["standard_name"] == "time"
        assert ds["time"].attrs["axis"] == "T"
        assert ds["time"].attrs["units"] == "s"
        assert ds["x_e"].attrs["units"] == "1" and ds["v_e"].attrs["units"] == "1/s"
        assert "edge state" in ds["x_e"].attrs["long_name"]
        assert "simulation" in ds.attrs["title"]
        assert ds.attrs["source"].startswith("edgeagree ")
    # written without xarray's to_netcdf (which imports distributed): the very same bytes
    res.ds.to_netcdf(tmp_path / "xarray.nc", engine="h5netcdf")
    assert (tmp_path / "run.nc").read_bytes() == (tmp_path / "xarray.nc").read_bytes()


def test_a_dask_backed_result_is_written_by_xarray(short: Any, tmp_path: Path) -> None:
    res = simulate(short)
    chunked = type(res)(res.ds.chunk({"time": 2}))
    chunked.to_netcdf(tmp_path / "c.nc")
    with xr.open_dataset(tmp_path / "c.nc", engine="h5netcdf") as ds:
        xr.testing.assert_identical(ds.load(), res.ds)


def test_sweep_file_is_cf_with_the_run_tables_names_and_types(short: Any, tmp_path: Path) -> None:
    sweep(short, tmp_path / "o", runner=fake_runner, grid=["quantizer.delta=0.1,6"], seeds=3)
    table = pd.read_parquet(tmp_path / "o" / "runs.parquet")
    with xr.open_dataset(tmp_path / "o" / "results.nc", engine="h5netcdf") as ds:
        _check_cf(ds)
        assert set(ds.dims) == {"scenario", "quantizer_delta", "seed_index"}
        assert ds["diverged"].dtype == table["diverged"].dtype == bool
        assert ds["seed"].dtype == table["seed"].dtype
        assert sorted(ds["seed"].values.ravel()) == sorted(table["seed"])
        assert int(ds["diverged"].sel(quantizer_delta=6.0).sum()) == 3  # delta > 5 diverges
        assert ds["quantizer_delta"].attrs["field"] == "quantizer.delta"
