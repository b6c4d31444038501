"""The ``simulate`` command: one run into a netCDF file."""

from __future__ import annotations

from typing import Any

import click
from rich.table import Table

from ..reorder import ORDERINGS
from ..scenario import SIMULATION_METHODS
from .app import (
    check_output_file,
    cli,
    console,
    fmt_num,
    load,
    print_json,
)

__all__: list[str] = []


@cli.command("simulate", short_help="Simulate the quantized closed loop and write netCDF.")
@click.argument("scenario", metavar="SCENARIO")
@click.option(
    "--out", "out", required=True, type=click.Path(dir_okay=False, writable=False),
    help="Output netCDF file (.nc).",
)  # fmt: skip
@click.option("--delta", type=float, default=None, help="Override quantizer.delta.")
@click.option("--sigma", type=float, default=None, help="Override protocol.sigma.")
@click.option("--t-end", "t_end", type=float, default=None, help="Override simulation.t_end.")
@click.option("--seed", type=int, default=None, help="Override initial.seed.")
@click.option("--dt", type=float, default=None, help="Override simulation.dt.")
@click.option(
    "--method", type=click.Choice(SIMULATION_METHODS), default=None,
    help="Override simulation.method: a fixed-step tableau, or 'events' for the event-driven "
    "Filippov engine (exact switching and sliding).",
)  # fmt: skip
@click.option(
    "--reorder", type=click.Choice(ORDERINGS), default=None,
    help="Override simulation.reorder: 'rcm' integrates on the agents renumbered by reverse "
    "Cuthill-McKee (memory locality on large graphs); the file is in the graph's numbering.",
)  # fmt: skip
@click.option(
    "--save-every", "save_every", type=int, default=None, help="Override simulation.save_every."
)
@click.option(
    "--max-state",
    "max_state",
    type=float,
    default=None,
    help="Override simulation.max_state (divergence bound on |x_i|, |v_i|).",
)
@click.option(
    "--max-bytes", "max_bytes", type=float, default=None,
    help="Override simulation.max_bytes (the limit on a run's estimated memory, default 4 GiB).",
)  # fmt: skip
@click.option("--no-progress", is_flag=True, help="No progress bar.")
@click.option("--force", is_flag=True, help="Replace FILE.nc if it exists.")
@click.option("--json", "as_json", is_flag=True, help="Print the summary as strict JSON.")
@click.option("--check", is_flag=True, help="Exit with status 1 when the run diverged.")
def simulate_cmd(
    scenario: str,
    out: str,
    delta: float | None,
    sigma: float | None,
    t_end: float | None,
    seed: int | None,
    dt: float | None,
    method: str | None,
    reorder: str | None,
    save_every: int | None,
    max_state: float | None,
    max_bytes: float | None,
    no_progress: bool,
    force: bool,
    as_json: bool,
    check: bool,
) -> None:
    """Integrate the scenario's quantized closed loop (Eq. (dyn1)) and write FILE.nc.

    Exit status: 0, or with --check 1 when the run did not finish (diverged or stopped);
    2 for bad input.
    """
    import time

    from rich.progress import Progress

    from ..simulation import simulate

    over = {
        "quantizer.delta": delta,
        "protocol.sigma": sigma,
        "simulation.t_end": t_end,
        "initial.seed": seed,
        "simulation.dt": dt,
        "simulation.method": method,
        "simulation.reorder": reorder,
        "simulation.save_every": save_every,
        "simulation.max_state": max_state,
        "simulation.max_bytes": max_bytes,
    }
    over = {k: v for k, v in over.items() if v is not None}
    check_output_file(out, ".nc", force)  # before any integration: a long run is not lost
    sc = load(scenario)
    sc = sc.with_overrides(over) if over else sc  # validated before the progress bar opens
    start = time.perf_counter()
    with Progress(console=console(err=True), disable=no_progress, transient=True) as bar:
        task = bar.add_task("simulating", total=1.0)
        res = simulate(sc, progress=lambda f: bar.update(task, completed=f))
    wall = time.perf_counter() - start
    res.to_netcdf(out)  # an OSError becomes one line and exit status 2 in main()
    if as_json:
        print_json(_sim_summary(res, out, wall))
    else:
        _print_sim_summary(res, out, wall)
    if check and not res.ok:
        console(err=True).print(f"--check: the run stopped ({res.ds['status'].values})")
        raise click.exceptions.Exit(1)


def _sim_summary(res: Any, out: str, wall: float) -> dict[str, Any]:
    """The summary of one run as JSON-ready data (NaN becomes null in ``print_json``)."""
    ds = res.ds
    return {
        "scenario": ds.attrs.get("scenario_name", ""),
        "status": str(ds["status"].values),
        "stop_reason": str(ds["stop_reason"].values),
        "stop_time": float(ds["stop_time"]),
        "t_end": float(ds.attrs["t_end"]),
        "dt": float(ds.attrs["dt"]),
        "method": str(ds.attrs["method"]),
        "quantizer": str(ds.attrs["quantizer"]),
        "delta": float(ds["delta"]),
        "sigma": float(ds["sigma"]),
        "final_z": float(ds["z_norm"][-1]),
        "final_zT": float(ds["z_T_norm"][-1]),
        "saved_times": int(ds.sizes["time"]),
        "wall_seconds": wall,
        "output": out,
    }


def _print_sim_summary(res: Any, out: str, wall: float) -> None:
    ds = res.ds
    t = Table(title=f"simulate {ds.attrs.get('scenario_name', '')}", show_header=False)
    rows = [
        *_sim_status_rows(ds),
        ("stop time", fmt_num(float(ds["stop_time"]))),
        ("t_end, dt, method", f"{ds.attrs['t_end']:g}, {ds.attrs['dt']:g}, {ds.attrs['method']}"),
        ("quantizer", _quantizer_text(ds)),
        ("sigma", f"{float(ds['sigma']):g}"),
        ("final |z|", fmt_num(float(ds["z_norm"][-1]))),
        ("final |z_T|", fmt_num(float(ds["z_T_norm"][-1]))),
        ("saved times", str(ds.sizes["time"])),
        ("wall time", f"{wall:.3f} s"),
        ("output", out),
    ]  # fmt: skip
    for k, v in rows:
        t.add_row(k, v)
    console().print(t)


def _sim_status_rows(ds: Any) -> list[tuple[str, str]]:
    """``status``, and for a stopped run what was exceeded and what to do about it."""
    status = str(ds["status"].values)
    if status == "ok":
        return [("status", status)]
    reason = str(ds["stop_reason"].values) if "stop_reason" in ds else ""
    hint = "the edge states may still converge: raise simulation.max_state (--max-state)"
    if "non-finite" in reason:  # NaN or inf: a larger bound would change nothing
        hint = (
            "a state became NaN or inf: check the agent model (agents.model) for NaN or "
            "overflow, or shorten the step (simulation.dt)"
        )
    return [("status", f"{status}: {reason} (agent {ds['stop_agent'].values})"), ("hint", hint)]


def _quantizer_text(ds: Any) -> str:
    kind = str(ds.attrs["quantizer"])
    return kind if kind == "none" else f"{kind} (delta = {float(ds['delta']):g})"
