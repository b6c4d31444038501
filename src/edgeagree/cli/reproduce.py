"""The ``reproduce`` command: the paper's Sec. 4 into a report."""

from __future__ import annotations

import os
from typing import Any

import click
from rich.table import Table

from .app import (
    cli,
    console,
)

__all__: list[str] = []


@cli.command("reproduce", short_help="Reproduce the paper's simulation section into a report.")
@click.option(
    "--out",
    "out",
    default="reproduce-out",
    show_default=True,
    type=click.Path(file_okay=False),
    help="Output folder (must not exist).",
)
@click.option(
    "--quick",
    is_flag=True,
    help="Reduced Monte-Carlo and horizon (for tests and CI); theory values exact.",
)
@click.option("--force", is_flag=True, help="Replace an existing output folder.")
@click.option(
    "--runs",
    type=int,
    default=None,
    help="Monte-Carlo runs per delta_u for Table 1 [default: 100, quick: 8].",
)
@click.option("--seed", type=int, default=0, show_default=True, help="Base seed.")
@click.option(
    "--t-end",
    "t_end",
    type=float,
    default=None,
    help="Horizon of the figures' runs and of the rate sweep, in s [default: 300, quick: 120].",
)
@click.option(
    "--table1-t-end",
    "table1_t_end",
    type=float,
    default=None,
    help="Horizon of the Table 1 Monte-Carlo, in s [default: 1000, quick: 200].",
)
@click.option(
    "--error",
    "error",
    default="z:tail_mean",
    show_default=True,
    help="Steady-state error of Table 1 as QUANTITY:REDUCTION, QUANTITY in z, x_e, "
    "z_T and REDUCTION in tail_mean, tail_max, final (see edgeagree.metrics).",
)
@click.option(
    "--events/--no-events", default=True, show_default=True,
    help="Also compute Table 1 in the continuous-time limit and Figs. 2-3 with the "
    "event-driven Filippov engine.",
)  # fmt: skip
def reproduce_cmd(
    out: str,
    quick: bool,
    force: bool,
    runs: int | None,
    seed: int,
    t_end: float | None,
    table1_t_end: float | None,
    error: str,
    events: bool,
) -> None:
    """Reproduce Sec. 4 of the paper: Table 1, Figs. 1-4, the certificate, the trends.

    Writes OUT/report.html (self-contained), OUT/report.md, OUT/summary.json (every number),
    OUT/table1.csv and the figures as PNG and PDF. The folder is written atomically. Table 1
    is computed twice: with the fixed RK4 step, and in the continuous-time limit with the
    event-driven Filippov engine (--no-events skips that); the conservatism map sets the
    certified delta_l and rates of Theorem 1 and of the LMI certificate beside the simulations.
    """
    from rich.progress import BarColumn, Progress, TextColumn, TimeElapsedColumn

    from ..reproduction import ReproduceConfig, check_output_folder, reproduce

    quantity, _, reduction = error.partition(":")
    overrides: dict[str, Any] = {
        "seed": seed,
        "error_quantity": quantity,
        "error_definition": reduction or "tail_mean",
        "events": events,
        "workers": min(8, os.cpu_count() or 1),
    }
    if runs is not None:
        overrides["runs"] = runs
    if t_end is not None:
        overrides["t_end"] = t_end
    if table1_t_end is not None:
        overrides["table1_t_end"] = table1_t_end
    cfg = ReproduceConfig.quick(**overrides) if quick else ReproduceConfig(**overrides)
    from ..errors import ConfigError

    try:  # before the progress bar opens (one line, no blank one) and before any computation
        check_output_folder(out, force)
    except ConfigError as exc:
        raise ConfigError(exc.message, field="--out" if exc.field == "out" else exc.field) from None
    columns = (TextColumn("{task.description:<12}"), BarColumn(), TimeElapsedColumn())
    with Progress(*columns, console=console(err=True), transient=False) as bar:
        tasks: dict[str, Any] = {}

        def progress(step: str, frac: float) -> None:
            if step not in tasks:
                tasks[step] = bar.add_task(step, total=1.0)
            bar.update(tasks[step], completed=frac)

        summary = reproduce(out, cfg, force=force, progress=progress)
    print_summary(summary, out, console())


def print_summary(summary: dict[str, Any], out: str, con: Any) -> None:
    """The terminal's digest of a reproduction: the theory checks and Table 1, the fixed-step
    figures beside the event engine's continuous-time ones where they were computed (the
    fixed step's errors at small ``delta_u`` are a property of the step: the closed loop
    chatters on the switching surfaces; docs/reproduction.md)."""
    pc = summary["theory"]["paper_checks"]
    con.print(
        f"[bold]reproduced Sec. 4[/bold] into {out}/ (report.html, report.md, "
        "summary.json, table1.csv, figures)"
    )
    con.print(
        f"delta_l bound {pc['delta_l_max_printed_computed']:.4f} (paper < 0.0301), "
        f"pi {pc['pi_printed_computed']:.4f} (paper 0.5387)"
    )
    lim = summary.get("table1_limit")
    events = {r["delta_u"]: r for r in lim["rows"]} if lim else {}
    table = Table(title="Table 1 (mean |z| over the tail of each run)", show_edge=False)
    columns = ["delta_u", "paper", "fixed step", "std"]
    columns += ["continuous time", "std"] if events else []
    for col in columns:
        table.add_column(col, justify="right")
    for r in summary["table1"]["rows"]:
        cells = [
            f"{r['delta_u']:g}",
            f"{r['paper_error']:g}",
            f"{r['error']['mean']:.4g}",
            f"{r['error']['std']:.3g}",
        ]
        if events:
            e = events.get(r["delta_u"])
            cells += [f"{e['error']['mean']:.4g}", f"{e['error']['std']:.3g}"] if e else ["", ""]
        table.add_row(*cells)
    con.print(table)
    if lim and events:
        far = [lim["distance_to_paper"], lim["distance_to_paper_fixed_step"]]
        a, b = ("n/a" if d is None else f"{d:.3g}" for d in far)
        con.print(
            f"mean |ln(computed / paper)| over delta_u: continuous time {a}, fixed step {b} "
            '("continuous time": the Filippov solution, from the event engine; report.md '
            "section 3b)"
        )
    else:
        con.print(
            "fixed-step figures only (--no-events): the continuous-time column needs the "
            "event engine (report.md section 3)"
        )
