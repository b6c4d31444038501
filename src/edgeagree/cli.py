"""The ``edgeagree`` command line.

Every subcommand reads a scenario (a TOML file or a built-in name such as ``paper-uniform``).
Bad input never ends in a traceback: any [`EdgeAgreeError`][edgeagree.errors.EdgeAgreeError] (and an
unreadable or unwritable file) is printed as one line on stderr and the exit status is 2.
"""

from __future__ import annotations

import contextlib
import json
import os
import sys
from collections.abc import Iterator, Sequence
from typing import Any

import click
from rich.console import Console
from rich.table import Table

from . import __version__
from ._cf import DOCS_URL
from ._files import dump_json
from .edgespace import EdgeSpace, edge_space_report
from .errors import EdgeAgreeError
from .scenario import BUILTIN_SCENARIOS, SIMULATION_METHODS, Scenario, as_scenario

__all__ = ["cli", "main"]

SCENARIO_HELP = "A scenario TOML file, or a built-in name: " + ", ".join(BUILTIN_SCENARIOS) + "."


def _console(err: bool = False) -> Console:
    stream = sys.stderr if err else sys.stdout
    # rich assumes 80 columns when the output is not a terminal (a pipe, a file, CI): tables
    # would then truncate their cells; use the COLUMNS of the environment or 120.
    width = None if stream.isatty() else int(os.environ.get("COLUMNS", "120"))
    return Console(stderr=err, highlight=False, soft_wrap=False, width=width)


def _load(scenario: str) -> Scenario:
    return as_scenario(scenario)


@contextlib.contextmanager
def _naming(sc: Scenario) -> Iterator[None]:
    """Errors raised while working on ``sc`` name its file (the library's name the field)."""
    try:
        yield
    except EdgeAgreeError as exc:
        if not sc.source or str(exc).startswith(sc.source):
            raise
        raise type(exc)(f"{sc.source}: {exc}") from None


def _dump_json(data: Any) -> None:
    """Strict JSON on stdout: NaN and inf become null (JSON has neither)."""
    click.echo(dump_json(data))


@click.group(context_settings={"help_option_names": ["-h", "--help"], "max_content_width": 100})
@click.version_option(__version__, prog_name="edgeagree")
def cli() -> None:
    """Edge agreement of multi-agent systems with quantized measurements.

    Implements Zeng, Wang and Zheng, "Edge Agreement of Multi-agent System with Quantized
    Measurements via the Directed Edge Laplacian": the edge-space algebra of a digraph, the
    certificate of Theorem 1 (with the corrections listed on the errata page of the
    documentation, https://edgeagree.readthedocs.io/errata/), fast simulations, sweeps, and
    the reproduction of the paper's Sec. 4.

    Shell completion (bash, zsh, fish): eval "$(_EDGEAGREE_COMPLETE=bash_source edgeagree)".
    """


# ============================================================================ graph
def _matrix_table(
    title: str, M: Sequence[Sequence[float]], rows: Sequence[str], cols: Sequence[str]
) -> Table:
    table = Table(title=title, show_edge=False, pad_edge=False)
    table.add_column("")
    for c in cols:
        table.add_column(c, justify="right")
    for name, row in zip(rows, M, strict=True):
        table.add_row(name, *(f"{v: .4f}" for v in row))
    return table


def _brief(items: Sequence[Any], n: int = 16) -> str:
    """``[1, 2, ...]`` with at most ``n`` items shown and the count of the rest."""
    if len(items) <= n:
        return str(list(items))
    shown = ", ".join(str(x) for x in items[:n])
    return f"[{shown}, ... ({len(items) - n} more)]"


def _print_graph_report(report: dict[str, Any], es: EdgeSpace) -> None:
    con = _console()
    con.print(
        f"[bold]Digraph[/bold]: N = {report['num_nodes']} nodes, "
        f"L = {report['num_edges']} edges (edges numbered from 1)"
    )
    con.print(f"root of the spanning tree: {report['root']}")
    con.print(
        f"tree edges: {_brief(report['tree_edges'])}   "
        f"co-tree edges: {_brief(report['cotree_edges'])}"
    )
    if "note" in report:
        con.print(report["note"])
        return
    if report["num_edges"] <= 40:
        names = [f"e{k + 1}" for k in es.order]
        edges = Table(title="edges (tail -> head)", show_edge=False)
        for col in ("edge", "tail", "head", "weight", "part"):
            edges.add_column(col)
        for c, k in enumerate(es.order):
            tail, head = report["edges"][k]
            edges.add_row(
                names[c],
                str(tail),
                str(head),
                f"{report['weights'][k]:g}",
                "tree" if c < es.n_tree else "co-tree",
            )
        con.print(edges)
        tree_names = names[: es.n_tree]
        con.print(
            _matrix_table(
                "essential edge Laplacian L_hat_e = E_T^T E_odot^w R^T",
                report["essential_edge_laplacian"],
                tree_names,
                tree_names,
            )
        )
        con.print(_matrix_table("L_hat_O = E_T^T E_odot^w", report["L_hat_O"], tree_names, names))
        if es.n_cotree:
            con.print(_matrix_table("T (E_T T = E_C)", report["T"], tree_names, names[es.n_tree :]))
    eig = ", ".join(f"{re:.4f}{im:+.4f}j" for re, im in report["laplacian_eigenvalues"][:12])
    con.print(f"eigenvalues of L_G: {eig}")
    lem = Table(title="checks of the paper's lemmas", show_edge=False)
    lem.add_column("check")
    lem.add_column("holds")
    lem.add_column("statement")
    for c in report["lemmas"].values():
        lem.add_row(c["name"], "yes" if c["holds"] else "[red]NO[/red]", c["statement"])
    con.print(lem)


@cli.command("graph", short_help="The edge-space report of the graph: tree, T, L_hat_e, lemmas.")
@click.argument("scenario", metavar="SCENARIO")
@click.option("--json", "as_json", is_flag=True, help="Print the report as JSON.")
def graph_cmd(scenario: str, as_json: bool) -> None:
    """Print the edge-space report of the scenario's graph (Secs. 2 and 3.2).

    SCENARIO is a scenario TOML file or a built-in name (paper-uniform, paper-logarithmic).
    The report gives the nodes, edges, root, tree and co-tree edges, T, L_hat_e, L_hat_O, the
    Laplacian's eigenvalues and the numerical checks of Lemmas 1-3.
    """
    sc = _load(scenario)
    with _naming(sc):
        es = sc.edge_space()
        report = edge_space_report(es)
    if as_json:
        _dump_json(report)
    else:
        _print_graph_report(report, es)


# ============================================================================ reproduce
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

    from .reproduction import ReproduceConfig, check_output_folder, reproduce

    quantity, _, reduction = error.partition(":")
    overrides: dict[str, Any] = {
        "seed": seed,
        "error_quantity": quantity,
        "error_definition": reduction or "tail_mean",
        "events": events,
    }
    if runs is not None:
        overrides["runs"] = runs
    if t_end is not None:
        overrides["t_end"] = t_end
    if table1_t_end is not None:
        overrides["table1_t_end"] = table1_t_end
    cfg = ReproduceConfig.quick(**overrides) if quick else ReproduceConfig(**overrides)
    from .errors import ConfigError

    try:  # before the progress bar opens (one line, no blank one) and before any computation
        check_output_folder(out, force)
    except ConfigError as exc:
        raise ConfigError(exc.message, field="--out" if exc.field == "out" else exc.field) from None
    columns = (TextColumn("{task.description:<12}"), BarColumn(), TimeElapsedColumn())
    with Progress(*columns, console=_console(err=True), transient=False) as bar:
        tasks: dict[str, Any] = {}

        def progress(step: str, frac: float) -> None:
            if step not in tasks:
                tasks[step] = bar.add_task(step, total=1.0)
            bar.update(tasks[step], completed=frac)

        summary = reproduce(out, cfg, force=force, progress=progress)
    pc = summary["theory"]["paper_checks"]
    con = _console()
    con.print(
        f"[bold]reproduced Sec. 4[/bold] into {out}/ (report.html, report.md, "
        "summary.json, table1.csv, figures)"
    )
    con.print(
        f"delta_l bound {pc['delta_l_max_printed_computed']:.4f} (paper < 0.0301), "
        f"pi {pc['pi_printed_computed']:.4f} (paper 0.5387)"
    )
    table = Table(title="Table 1", show_edge=False)
    for col in ("delta_u", "paper", "computed mean", "std"):
        table.add_column(col, justify="right")
    for r in summary["table1"]["rows"]:
        table.add_row(
            f"{r['delta_u']:g}",
            f"{r['paper_error']:g}",
            f"{r['error']['mean']:.4g}",
            f"{r['error']['std']:.3g}",
        )
    con.print(table)


def parse_settings(settings: Sequence[str]) -> dict[str, Any]:
    """``["simulation.t_end=50", "quantizer.kind='none'"]`` -> overrides, values read as TOML
    (a bare word that is not TOML is taken as a string)."""
    import tomllib

    from .errors import ConfigError

    out: dict[str, Any] = {}
    for item in settings:
        field, sep, text = item.partition("=")
        if not sep or not field.strip() or not text.strip():
            raise ConfigError(f"expected FIELD=VALUE, got {item!r}", field="--set")
        try:
            value = tomllib.loads(f"v = {text.strip()}")["v"]
        except tomllib.TOMLDecodeError:
            value = text.strip()
        out[field.strip()] = value
    return out


# ============================================================================ entry point
def _terminated(signum: int, frame: Any) -> None:
    """SIGTERM becomes an exception, so that the cleanup of every write (``except
    BaseException``: remove the temporary file) and of the Dask cluster runs."""
    raise SystemExit(128 + signum)


def main(argv: Sequence[str] | None = None) -> int:
    """Run the command line; bad input gives one line on stderr and exit status 2.

    Ctrl-C (SIGINT) ends with status 130 and SIGTERM with 143, both after the cleanup: an
    interrupted write leaves the old file as it was and no temporary file.
    """
    import signal
    import threading

    main_thread = threading.current_thread() is threading.main_thread()
    previous = signal.signal(signal.SIGTERM, _terminated) if main_thread else None
    try:
        return _run(argv)
    finally:
        if main_thread:
            signal.signal(signal.SIGTERM, previous)


def _run(argv: Sequence[str] | None) -> int:
    import signal

    try:
        status = cli.main(
            args=list(argv) if argv is not None else None,
            prog_name="edgeagree",
            standalone_mode=False,
        )  # a command's click.exceptions.Exit(n) comes back as n (--check)
    except click.exceptions.Abort:
        click.echo("edgeagree: interrupted", err=True)
        return 130
    except SystemExit as exc:
        if exc.code == 128 + signal.SIGTERM:
            click.echo("edgeagree: terminated", err=True)
        raise
    except click.exceptions.Exit as exc:
        return int(exc.exit_code)
    except click.ClickException as exc:
        exc.show()
        return exc.exit_code
    except (EdgeAgreeError, OSError) as exc:
        click.echo(f"edgeagree: error: {_one_line(exc)}", err=True)
        return 2
    return status if isinstance(status, int) else 0


def _one_line(exc: BaseException) -> str:
    return " ".join(str(exc).split())


# ============================================================================ analyze, design
# (block owned by the stability-theory work, issue #3: edgeagree.theory, its design included)
_ANALYZE_ROWS: tuple[tuple[str, str], ...] = (
    ("sigma", "sigma"),
    ("sigma_min", "sigma_min = sqrt(lambda_max(H)/2 + 1)"),
    ("xi", "xi = (xi_1, xi_2)"),
    ("xi_source", "xi from"),
    ("xi_effective", "xi in the margin (max | hypot)"),
    ("lambda_min_Q", "lambda_min(Q)"),
    ("norm_P", "||P||"),
    ("norm_P_LT1", "||P L_T1||"),
    ("norm_RT", "||R^T||"),
    ("stability_margin", "margin lambda_min(Q) - 2 xi ||P||"),
    ("feasible", "certified"),
    ("delta_l_max", "delta_l max, Eq. (lccond)"),
    ("delta_u", "delta_u"),
    ("uniform_radius", "uniform radius, Eq. (uccond)"),
    ("delta_l", "delta_l"),
    ("delta_l_source", "delta_l from"),
    ("pi", "pi"),
    ("decay_rate", "decay rate of Eq. (esm)"),
    ("estimate_gain", "prefactor of Eq. (esm)"),
    ("convergence_time", "convergence time (remark)"),
)


def _fmt(v: Any) -> str:
    if v is None:
        return "-"
    if isinstance(v, bool):
        return "yes" if v else "[red]NO[/red]"
    if isinstance(v, float):
        return f"{v:.6g}"
    if isinstance(v, list | tuple):
        return "(" + ", ".join(_fmt(x) for x in v) + ")"
    return str(v)


def _print_analysis(d: dict[str, Any]) -> None:
    con = _console()
    lyap = d["lyapunov"]
    con.print(
        f"Eq. (edgelyap) as printed, {lyap['printed']}: its solution has "
        f"lambda_max = {lyap['printed_solution_max_eigenvalue']:.6g} < 0. Solved instead: "
        f"{lyap['solved']} (residual {lyap['residual']:.2g})."
    )
    given, computed = d.get("xi_given"), d.get("xi_computed")
    con.print(
        f"xi used: printed {_fmt(d['xi'])} ({d['xi_source']}); corrected "
        f"{_fmt(d['corrected']['xi'])} ({d['corrected']['xi_source']}). Given: {_fmt(given)}; "
        f"computed from the model: {_fmt(computed)} ({d.get('xi_computed_source') or '-'})."
    )
    t = Table(title="Theorem 1: printed formulas vs corrected (errata: " + DOCS_URL + "errata/)")
    t.add_column("figure")
    t.add_column("printed", justify="right")
    t.add_column("corrected", justify="right")
    c = d["corrected"]
    for key, label in _ANALYZE_ROWS:
        if key in d or key in c:
            t.add_row(label, _fmt(d.get(key)), _fmt(c.get(key)))
    con.print(t)
    for name, cert in (("printed", d), ("corrected", c)):
        for f in cert["failing"]:
            if f.get("advice"):
                con.print(f"[red]{name}: {f['statement']} fails[/red]: {f['advice']}")
                continue
            con.print(
                f"[red]{name}: {f['statement']} fails[/red]: value {f['value']:.6g}, "
                f"bound {f['required']:.6g}, short by {f['shortfall']:.6g}"
            )


@cli.command("analyze", short_help="Theorem 1 on the scenario: printed and corrected figures.")
@click.argument("scenario", metavar="SCENARIO")
@click.option("--json", "as_json", is_flag=True, help="Print the analysis as JSON.")
@click.option("--sigma", type=float, default=None, help="Override protocol.sigma.")
@click.option("--delta", type=float, default=None, help="Override quantizer.delta.")
@click.option(
    "--delta-l", "delta_l", type=float, default=None,
    help="Use this relative quantization bound delta_l in (0, 1) instead of the quantizer's.",
)  # fmt: skip
@click.option(
    "--radius", type=float, default=1e-2, show_default=True,
    help="Radius r of the convergence-time estimate.",
)  # fmt: skip
@click.option(
    "--method", type=click.Choice(["paper", "lmi"]), default="paper", show_default=True,
    help="paper: Theorem 1's closed forms, printed and corrected; lmi: the tightest quadratic "
    "certificate by semidefinite programming, checked a posteriori in numpy.",
)  # fmt: skip
@click.option(
    "--check", is_flag=True,
    help="Exit with status 1 when the certificate fails (paper: the corrected one; lmi: "
    "nothing certified), for scripts.",
)  # fmt: skip
def analyze_cmd(
    scenario: str,
    as_json: bool,
    sigma: float | None,
    delta: float | None,
    delta_l: float | None,
    radius: float,
    method: str,
    check: bool,
) -> None:
    """Certify the scenario with Theorem 1: printed formulas and corrected ones.

    Reports sigma_min, the stability margin, the admissible delta_l (Eq. (lccond)), and for
    the scenario's quantizer the uniform radius (Eq. (uccond)) or the rate pi, the decay rate
    of Eq. (esm) and the convergence time. The printed Lyapunov equation has no positive
    definite solution; the one the proof needs (+I) is solved and the output says so. With
    --method lmi: the largest certified delta_l, the certified rate at delta_l and its
    Lyapunov matrix P, or the certified ultimate bound of a uniform quantizer, each checked
    after the solve (docs: Tight LMI certificates).

    Exit status: 0, or with --check 1 when the certificate does not hold (paper: a condition
    of the corrected Theorem 1 fails; lmi: nothing could be certified); 2 for bad input.
    """
    overrides: dict[str, Any] = {}
    if sigma is not None:
        overrides["protocol.sigma"] = sigma
    if delta is not None:
        overrides["quantizer.delta"] = delta
    sc = _load(scenario)
    if method == "lmi":
        from .theory.lmi import analyze_lmi

        with _naming(sc):
            lmi = analyze_lmi(sc, overrides, delta_l=delta_l, radius=radius)
        _dump_json(lmi) if as_json else _print_lmi(lmi)
        if check and not lmi.get("certified", False):
            _console(err=True).print(f"--check: nothing certified ({lmi.get('reason', '')})")
            raise click.exceptions.Exit(1)
        return
    from .theory import analyze_scenario

    with _naming(sc):
        result = analyze_scenario(sc, overrides, delta_l=delta_l, radius=radius)
    d = result.to_dict()
    if as_json:
        _dump_json(d)
    else:
        _print_analysis(d)
    if check and not result.corrected.feasible:
        failing = ", ".join(c.name for c in result.corrected.failing)
        _console(err=True).print(f"--check: the corrected certificate fails ({failing})")
        raise click.exceptions.Exit(1)


def _print_lmi(d: dict[str, Any]) -> None:
    con = _console()
    t = Table(title=f"LMI certificate ({d['quantizer']} quantizer), checked a posteriori")
    t.add_column("figure")
    t.add_column("value", justify="right")
    cert = d.get("certificate") or {}
    rows = [
        ("xi (source)", f"{_fmt(d['xi'])} ({d['xi_source']})"),
        ("alpha, beta", f"{_fmt(d['alpha'])}, {_fmt(d['beta'])}"),
        ("largest certified delta_l", _fmt(d.get("delta_l_max"))),
        ("delta_l of the rate", _fmt(d.get("delta_l"))),
        ("certified rate of |z_T|", _fmt(d.get("rate"))),
        ("gain sqrt(cond P)", _fmt(cert.get("gain"))),
        ("convergence time", _fmt(d.get("convergence_time"))),
        ("ultimate bound on |z_T|", _fmt(d.get("uniform_bound"))),
        ("solver, status", f"{cert.get('solver', '-')}, {cert.get('status', '-')}"),
        ("check margin (tolerance)", f"{_fmt(cert.get('check_margin'))} "
                                     f"({_fmt(cert.get('check_tol'))})"),
    ]  # fmt: skip
    for k, v in rows:
        if v not in ("-", "-, -", "- (-)"):
            t.add_row(k, v)
    con.print(t)
    if not d.get("certified", False):
        con.print(f"[red]nothing certified[/red]: {d.get('reason', '')}")


def _fmt_interval(iv: list[float | None] | None) -> str:
    """``(lo, hi)``; an interval without upper end (``None``, JSON's form of it) as ``inf``."""
    if iv is None:
        return "-"
    lo, hi = iv
    return f"({_fmt(lo)}, {'inf' if hi is None else _fmt(hi)})"


def _print_design(out: dict[str, dict[str, Any]]) -> None:
    con = _console()
    t = Table(title="Gain design for Theorem 1 (alpha = sigma^2, beta = sigma^3)")
    # the value optimised: pi, the decay rate or the radius; none for smallest_sigma (whose
    # internal value, the margin at the infimum, is 0 by construction)
    for col in ("formulas", "objective", "feasible", "sigma", "optimum", "admissible sigma"):
        t.add_column(col)
    for variant, designs in out.items():
        for obj, d in designs.items():
            t.add_row(
                variant, obj, _fmt(d["feasible"]), _fmt(d["sigma"]),
                "-" if obj == "smallest_sigma" else _fmt(d["value"]),
                _fmt_interval(d["admissible_interval"]),
            )  # fmt: skip
    con.print(t)
    for variant, designs in out.items():
        for obj, d in designs.items():
            con.print(f"{variant} / {obj}: {d['advice']}")


@cli.command(
    "design",
    short_help="Choose sigma: smallest admissible, largest pi, fastest decay, smallest ball.",
)
@click.argument("scenario", metavar="SCENARIO")
@click.option("--json", "as_json", is_flag=True, help="Print the designs as JSON.")
@click.option(
    "--delta-l", "delta_l", type=float, default=None,
    help="Relative quantization bound for the sigma maximising pi or the decay rate "
    "(default: the quantizer's).",
)  # fmt: skip
@click.option(
    "--method", type=click.Choice(["paper", "lmi"]), default="paper", show_default=True,
    help="paper: Theorem 1's closed forms; lmi: the sigma maximising the LMI-certified "
    "delta_l and the certified rate at delta_l.",
)  # fmt: skip
def design_cmd(scenario: str, as_json: bool, delta_l: float | None, method: str) -> None:
    """Choose sigma for the scenario: the smallest admissible one; with a logarithmic
    quantizer or --delta-l, the one with the largest pi (max_pi) and the one with the fastest
    certified decay of Eq. (esm) (max_rate, pi / lambda_max(P) printed, pi / (2 lambda_max(P))
    corrected); with a uniform quantizer the one minimising the radius (min_radius). Both the
    printed and the corrected formulas of Theorem 1 are used. An infeasible design says which
    condition fails, by how much, and the largest xi or delta_l that would work. An admissible
    interval without upper end (xi = 0) is shown as (lo, inf), in JSON as [lo, null]. With
    --method lmi: the sigma (alpha = sigma^2, beta = sigma^3) with the largest LMI-certified
    delta_l, and the one with the fastest certified rate at delta_l."""
    if method == "lmi":
        from .theory.lmi import design_scenario_lmi

        out_lmi = design_scenario_lmi(_load(scenario), delta_l=delta_l)
        if as_json:
            _dump_json(out_lmi)
        else:
            t = Table(title="Gain design by LMI certificates (alpha = sigma^2, beta = sigma^3)")
            for col in ("objective", "best sigma", "certified value"):
                t.add_column(col)
            for obj, d in out_lmi["designs"].items():
                t.add_row(obj, _fmt(d["sigma"]), _fmt(d["value"]))
            _console().print(t)
        return
    from .theory import design_scenario

    sc = _load(scenario)
    with _naming(sc):
        res = design_scenario(sc, delta_l=delta_l)
    out = {v: {k: d.to_dict() for k, d in ds.items()} for v, ds in res.items()}
    if as_json:
        _dump_json(out)
    else:
        _print_design(out)


# ========================================================================== end analyze, design


# ============================================================================ simulate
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

    from .simulation import simulate

    over = {
        "quantizer.delta": delta,
        "protocol.sigma": sigma,
        "simulation.t_end": t_end,
        "initial.seed": seed,
        "simulation.dt": dt,
        "simulation.method": method,
        "simulation.save_every": save_every,
        "simulation.max_state": max_state,
        "simulation.max_bytes": max_bytes,
    }
    over = {k: v for k, v in over.items() if v is not None}
    _check_output_file(out, ".nc", force)  # before any integration: a long run is not lost
    sc = _load(scenario)
    sc = sc.with_overrides(over) if over else sc  # validated before the progress bar opens
    start = time.perf_counter()
    with Progress(console=_console(err=True), disable=no_progress, transient=True) as bar:
        task = bar.add_task("simulating", total=1.0)
        res = simulate(sc, progress=lambda f: bar.update(task, completed=f))
    wall = time.perf_counter() - start
    res.to_netcdf(out)  # an OSError becomes one line and exit status 2 in main()
    if as_json:
        _dump_json(_sim_summary(res, out, wall))
    else:
        _print_sim_summary(res, out, wall)
    if check and not res.ok:
        _console(err=True).print(f"--check: the run stopped ({res.ds['status'].values})")
        raise click.exceptions.Exit(1)


def _sim_summary(res: Any, out: str, wall: float) -> dict[str, Any]:
    """The summary of one run as JSON-ready data (NaN becomes null in ``_dump_json``)."""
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


def _check_output_file(out: str, suffix: str, force: bool = False) -> None:
    """Refuse an output path that cannot be written, naming the option and the fix."""
    from pathlib import Path

    from .errors import ConfigError

    path = Path(out)
    if path.suffix != suffix:
        raise ConfigError(f"expected a file name ending in {suffix}, got {out!r}", field="--out")
    if path.is_dir():
        raise ConfigError(f"{out!r} is a folder; give a file name", field="--out")
    if path.exists() and not force:
        raise ConfigError(f"{out!r} exists; pass --force to replace it", field="--out")
    parent = path.parent if str(path.parent) else Path(".")
    if not parent.is_dir():
        raise ConfigError(f"folder {str(parent)!r} does not exist; create it first", field="--out")
    if not os.access(parent, os.W_OK):
        raise ConfigError(f"folder {str(parent)!r} is not writable", field="--out")


def _print_sim_summary(res: Any, out: str, wall: float) -> None:
    ds = res.ds
    t = Table(title=f"simulate {ds.attrs.get('scenario_name', '')}", show_header=False)
    rows = [
        *_sim_status_rows(ds),
        ("stop time", _fmt_num(float(ds["stop_time"]))),
        ("t_end, dt, method", f"{ds.attrs['t_end']:g}, {ds.attrs['dt']:g}, {ds.attrs['method']}"),
        ("quantizer", _quantizer_text(ds)),
        ("sigma", f"{float(ds['sigma']):g}"),
        ("final |z|", _fmt_num(float(ds["z_norm"][-1]))),
        ("final |z_T|", _fmt_num(float(ds["z_T_norm"][-1]))),
        ("saved times", str(ds.sizes["time"])),
        ("wall time", f"{wall:.3f} s"),
        ("output", out),
    ]  # fmt: skip
    for k, v in rows:
        t.add_row(k, v)
    _console().print(t)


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


def _fmt_num(x: float) -> str:
    return "-" if x != x else f"{x:.6g}"


# ============================================================================ end simulate


# ============================================================================ sweep
def _print_sweep(res: Any, metric: str, plots: Sequence[Any]) -> None:
    from .plots.sweep import bound_column

    con = _console()
    rate = f"; {res.runs_per_second:.1f} runs/s" if res.chunks_computed else ""
    con.print(
        f"[bold]sweep[/bold]: {len(res.runs)} runs in {res.chunks_total} chunks "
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
        con.print(
            "printed radius: Eq. (uccond) as printed, not a valid bound (errata E3, "
            f"{DOCS_URL}errata/); "
            "corrected bound: the radius the proof supports"
        )
    if len(res.diverged):
        con.print(f"[red]{len(res.diverged)} runs diverged[/red] (see runs.csv, column diverged)")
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
    from .errors import ConfigError
    from .sweep import check_metric, find_axis, grid_items, parse_axis, run_sweep

    if scheduler is not None and workers is not None:
        raise ConfigError("give --scheduler or --workers, not both", field="--workers")
    check_metric(metric)  # the figures' options, checked before anything runs
    stored: dict[str, Any] = {}
    if resume and not scenarios and not grid:
        from .sweep.store import SweepStore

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
        targets = [_load(name).with_overrides(over) for name in scenarios]
    try:
        res = run_sweep(
            targets, list(grid), seeds, out, scheduler=scheduler, workers=workers,
            processes=not threads, resume=resume, chunk_size=chunk_size, max_runs=max_runs,
            yes=yes, streams=streams,  # type: ignore[arg-type]
            save_trajectories=save_trajectories, progress=not no_progress and not as_json,
            force=force, **stored,
        )  # fmt: skip
    except ConfigError as exc:  # the sweep's Python phrasing (yes=True) becomes the options'
        cli_message = getattr(exc, "cli_message", None)
        if cli_message is None:
            if exc.field not in _SWEEP_OPTIONS:
                raise
            raise ConfigError(
                exc.message, field=_SWEEP_OPTIONS[exc.field], source=exc.source
            ) from None
        raise ConfigError(cli_message, field=getattr(exc, "cli_field", exc.field)) from None
    plots: list[Any] = []
    if not no_plots and axis is not None:
        from .plots.sweep import plot_sweep

        plots = plot_sweep(res.summary, axis.dim, metric, res.out, field=axis.field)
    if as_json:
        _dump_json(json.loads(res.summary.to_json(orient="records")))
    else:
        _print_sweep(res, metric, plots)


# ============================================================================ end sweep


if __name__ == "__main__":  # pragma: no cover
    sys.exit(main())
