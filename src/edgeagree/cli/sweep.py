"""The ``sweep`` command: grids, seeds, Dask, resume."""

from __future__ import annotations

import contextlib
import json
import sys
from collections.abc import Iterator, Sequence
from typing import Any

import click
from rich.table import Table

from .._cf import DOCS_URL
from .app import (
    cli,
    console,
    load,
    parse_settings,
    print_json,
)

__all__: list[str] = []


def _print_sweep(res: Any, metric: str, plots: Sequence[Any]) -> None:
    from ..plots.sweep import bound_column
    from ..sweep.run import plural

    con = console()
    rate = f"; {res.runs_per_second:.1f} runs/s" if res.chunks_computed else ""
    con.print(
        f"[bold]sweep[/bold]: {plural(len(res.runs), 'run')} in "
        f"{plural(res.chunks_total, 'chunk')} "
        f"({res.chunks_computed} computed, {res.chunks_reused} reused) on {res.executor}{rate}"
    )
    dims = [a.dim for a in res.plan.axes]
    bound = bound_column(metric)
    bounds: list[tuple[str, str]] = []
    if bound is not None:
        bounds = [(bound, "printed radius"), (f"{bound}_corrected", "corrected bound")]
    cols = ("scenario", *dims, "runs", "diverged", "median", "q05", "q95", *(b[1] for b in bounds))
    rows = [_sweep_row(row, dims, metric, bounds) for _, row in res.summary.head(40).iterrows()]
    table = Table(title=f"{metric} over seeds (runs that did not diverge)", show_edge=False)
    for col in cols:  # never truncated: names and grid values are read in full
        table.add_column(col, justify="left" if col == "scenario" else "right", overflow="fold")
    for r in rows:
        table.add_row(*r)
    if not sys.stdout.isatty():  # a pipe or a file: one line per row, however wide
        widths = [max(len(c), *(len(r[i]) for r in rows)) for i, c in enumerate(cols)]
        con.width = max(con.width, sum(widths) + 3 * len(cols))
    con.print(table)
    if bounds:
        on = (
            "on |z| (the radius on |z_T| that edgeagree analyze prints, times ||R^T||: "
            "|z| <= ||R^T|| |z_T|, Eq. (xext))"
            if bound == "bound_z"
            else "on |z_T| (as edgeagree analyze prints it)"
        )
        con.print(
            f"bounds {on}; printed radius: Eq. (uccond) as printed, not a valid bound "
            f"(errata E3, {DOCS_URL}errata/); corrected bound: the radius the proof supports"
        )
    if len(res.diverged):
        n = plural(len(res.diverged), "run")
        con.print(f"[red]{n} diverged[/red] (see runs.csv, column diverged)")
    con.print(f"results in {res.out}: " + ", ".join(p.name for p in (*res.files, *plots)))


def _sweep_row(row: Any, dims: list[str], metric: str, bounds: list[tuple[str, str]]) -> list[str]:
    stats = (f"{row[f'{metric}_{s}']:.4g}" for s in ("median", "q05", "q95"))
    radii = (f"{row[b]:.4g}" if b in row and row[b] == row[b] else "-" for b, _ in bounds)
    return [
        str(row["scenario"]), *(f"{row[d]:g}" for d in dims), str(row["n_runs"]),
        f"{row['fraction_diverged']:.0%}", *stats, *radii,
    ]  # fmt: skip


#: The parameters of run_sweep named in its errors, and the options that set them.
_SWEEP_OPTIONS = {
    "out": "--out", "workers": "--workers", "scheduler": "--scheduler",
    "chunk_size": "--chunk-size", "save_trajectories": "--save-trajectories",
    "seeds": "--seeds", "streams": "--streams", "resume": "--resume", "max_runs": "--max-runs",
}  # fmt: skip


@contextlib.contextmanager
def _option_phrasing() -> Iterator[None]:
    """The sweep's errors in the command line's words: its ``cli_message`` where it has one
    (``--yes`` for ``yes=True``), else the option that sets the parameter it names."""
    from ..errors import ConfigError

    try:
        yield
    except ConfigError as exc:
        cli_message = getattr(exc, "cli_message", None)
        if cli_message is None:
            if exc.field not in _SWEEP_OPTIONS:
                raise
            raise ConfigError(
                exc.message, field=_SWEEP_OPTIONS[exc.field], source=exc.source
            ) from None
        raise ConfigError(cli_message, field=getattr(exc, "cli_field", exc.field)) from None


@cli.command("sweep")
@click.argument("scenarios", nargs=-1, required=False, metavar="SCENARIO...")
@click.option("--grid", "grid", multiple=True, metavar="FIELD=VALUES",
              help="A grid axis: 'quantizer.delta=0.01,0.1,1' or 'protocol.sigma=1.6:2.4:5' "
              "(a:b:n = linspace). Repeat for more axes.")  # fmt: skip
@click.option("--set", "settings", multiple=True, metavar="FIELD=VALUE",
              help="Override a scenario field for the whole sweep, e.g. 'simulation.t_end=50' "
              "(a TOML value). Repeat for more fields.")  # fmt: skip
@click.option("--seeds", type=int, default=1, show_default=True,
              help="Random initial states per grid point.")  # fmt: skip
@click.option(
    "--out", "out", required=True, type=click.Path(file_okay=False), help="Output folder."
)
@click.option("--scheduler", default=None, metavar="ADDRESS",
              help="A running Dask scheduler (tcp://host:port), or 'synchronous' for no Dask. "
              "Default: a local cluster.")  # fmt: skip
@click.option("--workers", type=int, default=None,
              help="Workers of the local cluster (default: the CPU cores).")  # fmt: skip
@click.option("--threads", is_flag=True, help="Local workers as threads, not processes.")
@click.option("--resume", is_flag=True, help="Complete the sweep stored in --out.")
@click.option("--force", is_flag=True,
              help="Write into --out although it holds files and no sweep (or replace the "
              "sweep there).")  # fmt: skip
@click.option("--chunk-size", "chunk_size", type=int, default=None,
              help="Runs per task (default 64, or the stored one on --resume).")  # fmt: skip
@click.option("--max-runs", "max_runs", type=int, default=100_000, show_default=True,
              help="Refuse larger sweeps unless --yes.")  # fmt: skip
@click.option("--yes", is_flag=True, help="Run a sweep larger than --max-runs.")
@click.option("--metric", default="ss_z_tail_mean", show_default=True,
              help="Metric of the plots and the printed table.")  # fmt: skip
@click.option("--plot-axis", "plot_axis", default=None, help="Grid field on the plots' x axis.")
@click.option("--streams", type=click.Choice(["common", "independent"]), default="common",
              show_default=True, help="Same initial states at each point, or not.")  # fmt: skip
@click.option("--save-trajectories", "save_trajectories", type=int, default=0,
              help="Keep each run's trajectory thinned to at most N samples.")  # fmt: skip
@click.option("--no-plots", "no_plots", is_flag=True, help="Do not write plots.")
@click.option("--no-progress", "no_progress", is_flag=True, help="No progress bar.")
@click.option("--json", "as_json", is_flag=True, help="Print the summary as JSON.")
def sweep_cmd(
    scenarios: tuple[str, ...], grid: tuple[str, ...], settings: tuple[str, ...], seeds: int,
    out: str,
    scheduler: str | None, workers: int | None, threads: bool, resume: bool,
    chunk_size: int | None, max_runs: int, yes: bool, metric: str, plot_axis: str | None,
    streams: str, save_trajectories: int, no_plots: bool, no_progress: bool, as_json: bool,
    force: bool,
) -> None:  # fmt: skip
    """Sweep scenario fields over a grid, with SEEDS random initial states per point.

    Runs go in chunks through the batched kernel on Dask; each finished chunk is stored in
    OUT at once, so an interrupted sweep is completed with --resume. OUT gets runs.parquet,
    runs.csv, results.nc, summary.csv and plots of --metric with Theorem 1's bound.

    With --resume and no SCENARIO or --grid, the scenarios, grid, seeds and --set overrides
    are read from OUT/sweep.json: 'edgeagree sweep --resume --out OUT' completes it.
    """
    from ..errors import ConfigError
    from ..sweep import check_metric, find_axis, grid_items, parse_axis, run_sweep

    if scheduler is not None and workers is not None:
        raise ConfigError("give --scheduler or --workers, not both", field="--workers")
    check_metric(metric)  # the figures' options, checked before anything runs
    stored: dict[str, Any] = {}
    if resume and not scenarios and not grid:
        from ..sweep.store import SweepStore

        with _option_phrasing():
            stored = SweepStore(out).stored_arguments()
        scenarios, grid, seeds = (), tuple(stored.pop("grid")), stored.pop("seeds")
        streams, save_trajectories = stored.pop("streams"), stored.pop("save_trajectories")
    elif not scenarios:
        raise ConfigError("give at least one SCENARIO (or --resume --out OUT)", field="scenario")
    axis = find_axis([parse_axis(g) for g in grid_items(list(grid))], plot_axis)
    targets: list[Any] = list(scenarios) or stored.pop("scenarios", [])
    if settings and stored:
        raise ConfigError("--set with a stored sweep: the overrides are in sweep.json", field="set")
    if settings:
        over = parse_settings(settings)
        targets = [load(name).with_overrides(over) for name in scenarios]
    with _option_phrasing():
        res = run_sweep(
            targets, list(grid), seeds, out, scheduler=scheduler, workers=workers,
            processes=not threads, resume=resume, chunk_size=chunk_size, max_runs=max_runs,
            yes=yes, streams=streams,  # type: ignore[arg-type]
            save_trajectories=save_trajectories, progress=not no_progress and not as_json,
            force=force, **stored,
        )  # fmt: skip
    plots: list[Any] = []
    if not no_plots and axis is not None:
        from ..plots.sweep import plot_sweep

        plots = plot_sweep(res.summary, axis.dim, metric, res.out, field=axis.field)
    if as_json:
        print_json(json.loads(res.summary.to_json(orient="records")))
    else:
        _print_sweep(res, metric, plots)
