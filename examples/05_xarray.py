"""Tutorial 5: reading simulation results with xarray, and plotting them.

Writes a single run with the command line (``edgeagree simulate ... --out run.nc``) and a
batch with the Python API (``SimulationResult.to_netcdf``), opens both with
``xarray.open_dataset``, selects by label, reduces over time and runs, fits a decay rate with
xarray alone, and plots ``|z(t)|`` and the edge states into PNG files.

Run: ``python examples/05_xarray.py [--out DIR]`` (writes ``run.nc``, ``batch.nc`` and two
PNG figures into DIR).
"""

from __future__ import annotations

import json

import matplotlib

matplotlib.use("Agg")  # files only, no window

import matplotlib.pyplot as plt
import numpy as np
import xarray as xr
from _common import out_dir, result

from edgeagree.cli import main as edgeagree_cli
from edgeagree.scenario import load_scenario
from edgeagree.simulation import simulate_batch


def single_run(out):
    path = out / "run.nc"
    args = ["simulate", "paper-logarithmic", "--out", str(path), "--t-end", "60"]
    print("$ edgeagree", " ".join(args))
    assert edgeagree_cli([*args, "--no-progress"]) == 0
    ds = xr.open_dataset(path, engine="h5netcdf").load()
    print(ds)
    sc = json.loads(ds.attrs["scenario"])  # the scenario that produced the file
    print("scenario:", ds.attrs["scenario_name"], "quantizer:", sc["quantizer"])
    # label-based selection: edge e5 (0-based position 4) is the co-tree edge 5 -> 1
    e5 = ds["x_e"].sel(edge=4)
    tail, head = (str(ds[c].sel(edge=4).item()) for c in ("edge_tail", "edge_head"))
    print(f"edge 4 is {tail} -> {head}")
    norms = np.linalg.norm(e5.sel(time=[0.0, 10.0, 60.0]), axis=1)
    print("|x_e| of that edge at t = 0, 10, 60:", norms)
    # a decay rate from a straight-line fit of ln |z_T| over t in [0, 30]
    early = np.log(ds["z_T_norm"].sel(time=slice(0.0, 30.0)))
    slope = early.polyfit("time", deg=1)["polyfit_coefficients"].sel(degree=1).item()
    print(f"fitted decay rate of |z_T| on [0, 30] s: {-slope:.4f} per second")
    result("status", str(ds["status"].item()))
    result("fitted_rate", -slope)
    result("final_z", float(ds["z_norm"].isel(time=-1)))
    return ds


def batch(out):
    sc = load_scenario("paper-uniform").with_overrides({"simulation.t_end": 60.0})
    deltas = [0.1, 0.1, 1.0, 1.0, 2.0, 2.0]
    res = simulate_batch(sc, delta=deltas, seeds=[0, 1, 0, 1, 0, 1])
    path = out / "batch.nc"
    res.to_netcdf(str(path))
    ds = xr.open_dataset(path, engine="h5netcdf").load()
    # per-run variables (delta, sigma, status) have the dimension "run"
    tail = ds["z_norm"].sel(time=slice(48.0, None)).mean("time")  # mean |z| over the last 20 %
    by_delta = tail.groupby(ds["delta"]).mean()
    print("\nmean |z| over the last 12 s, by quantizer step:")
    print(by_delta.to_series().to_string())
    result("tail_by_delta", [round(float(v), 4) for v in by_delta.values])
    return ds


def plot(single, many, out):
    fig, axes = plt.subplots(1, 2, figsize=(10, 3.5), constrained_layout=True)
    single["z_norm"].plot(ax=axes[0], yscale="log")
    axes[0].set_title("logarithmic quantizer: |z(t)|")
    for r in range(many.sizes["run"]):
        run = many.isel(run=r)
        run["z_norm"].plot(ax=axes[1], yscale="log", label=f"delta = {float(run['delta'])}")
    axes[1].set_title("uniform quantizer: |z(t)| per run")
    axes[1].legend(fontsize=7)
    fig.savefig(out / "z_norm.png", dpi=100)
    grid = single["x_e"].plot(col="component", hue="edge", figsize=(10, 3))
    grid.fig.savefig(out / "x_e.png", dpi=100)
    plt.close("all")
    result("figures", sorted(p.name for p in out.glob("*.png")))


def main():
    out = out_dir(__doc__.splitlines()[0])
    single = single_run(out)
    many = batch(out)
    plot(single, many, out)


if __name__ == "__main__":
    main()
