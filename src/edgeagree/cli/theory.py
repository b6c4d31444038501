"""The ``analyze`` and ``design`` commands: Theorem 1 (printed and corrected) and the
LMI certificates; the choice of sigma."""

from __future__ import annotations

from typing import Any

import click
from rich.table import Table

from .._cf import DOCS_URL
from .app import (
    cli,
    console,
    fmt,
    load,
    naming,
    print_json,
)

__all__: list[str] = []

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


def _print_analysis(d: dict[str, Any]) -> None:
    con = console()
    lyap = d["lyapunov"]
    con.print(
        f"Eq. (edgelyap) as printed, {lyap['printed']}: its solution has "
        f"lambda_max = {lyap['printed_solution_max_eigenvalue']:.6g} < 0. Solved instead: "
        f"{lyap['solved']} (residual {lyap['residual']:.2g})."
    )
    given, computed = d.get("xi_given"), d.get("xi_computed")
    con.print(
        f"xi used: printed {fmt(d['xi'])} ({d['xi_source']}); corrected "
        f"{fmt(d['corrected']['xi'])} ({d['corrected']['xi_source']}). Given: {fmt(given)}; "
        f"computed from the model: {fmt(computed)} ({d.get('xi_computed_source') or '-'})."
    )
    t = Table(title="Theorem 1: printed formulas vs corrected (errata: " + DOCS_URL + "errata/)")
    t.add_column("figure")
    t.add_column("printed", justify="right")
    t.add_column("corrected", justify="right")
    c = d["corrected"]
    for key, label in _ANALYZE_ROWS:
        if key in d or key in c:
            t.add_row(label, fmt(d.get(key)), fmt(c.get(key)))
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
    sc = load(scenario)
    if method == "lmi":
        from ..theory.lmi import analyze_lmi

        with naming(sc):
            lmi = analyze_lmi(sc, overrides, delta_l=delta_l, radius=radius)
        print_json(lmi) if as_json else _print_lmi(lmi)
        if check and not lmi.get("certified", False):
            console(err=True).print(f"--check: nothing certified ({lmi.get('reason', '')})")
            raise click.exceptions.Exit(1)
        return
    from ..theory import analyze_scenario

    with naming(sc):
        result = analyze_scenario(sc, overrides, delta_l=delta_l, radius=radius)
    d = result.to_dict()
    if as_json:
        print_json(d)
    else:
        _print_analysis(d)
    if check and not result.corrected.feasible:
        failing = ", ".join(c.name for c in result.corrected.failing)
        console(err=True).print(f"--check: the corrected certificate fails ({failing})")
        raise click.exceptions.Exit(1)


def _print_lmi(d: dict[str, Any]) -> None:
    con = console()
    t = Table(title=f"LMI certificate ({d['quantizer']} quantizer), checked a posteriori")
    t.add_column("figure")
    t.add_column("value", justify="right")
    cert = d.get("certificate") or {}
    rows = [
        ("xi (source)", f"{fmt(d['xi'])} ({d['xi_source']})"),
        ("alpha, beta", f"{fmt(d['alpha'])}, {fmt(d['beta'])}"),
        ("largest certified delta_l", fmt(d.get("delta_l_max"))),
        ("delta_l of the rate", fmt(d.get("delta_l"))),
        ("certified rate of |z_T|", fmt(d.get("rate"))),
        ("gain sqrt(cond P)", fmt(cert.get("gain"))),
        ("convergence time", fmt(d.get("convergence_time"))),
        ("ultimate bound on |z_T|", fmt(d.get("uniform_bound"))),
        ("solver, status", f"{cert.get('solver', '-')}, {cert.get('status', '-')}"),
        ("check margin (tolerance)", f"{fmt(cert.get('check_margin'))} "
                                     f"({fmt(cert.get('check_tol'))})"),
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
    return f"({fmt(lo)}, {'inf' if hi is None else fmt(hi)})"


def _print_design(out: dict[str, dict[str, Any]]) -> None:
    con = console()
    t = Table(title="Gain design for Theorem 1 (alpha = sigma^2, beta = sigma^3)")
    # the value optimised: pi, the decay rate or the radius; none for smallest_sigma (whose
    # internal value, the margin at the infimum, is 0 by construction)
    for col in ("formulas", "objective", "feasible", "sigma", "optimum", "admissible sigma"):
        t.add_column(col)
    for variant, designs in out.items():
        for obj, d in designs.items():
            t.add_row(
                variant, obj, fmt(d["feasible"]), fmt(d["sigma"]),
                "-" if obj == "smallest_sigma" else fmt(d["value"]),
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
        from ..theory.lmi import design_scenario_lmi

        out_lmi = design_scenario_lmi(load(scenario), delta_l=delta_l)
        if as_json:
            print_json(out_lmi)
        else:
            t = Table(title="Gain design by LMI certificates (alpha = sigma^2, beta = sigma^3)")
            for col in ("objective", "best sigma", "certified value"):
                t.add_column(col)
            for obj, d in out_lmi["designs"].items():
                t.add_row(obj, fmt(d["sigma"]), fmt(d["value"]))
            console().print(t)
        return
    from ..theory import design_scenario

    sc = load(scenario)
    with naming(sc):
        res = design_scenario(sc, delta_l=delta_l)
    out = {v: {k: d.to_dict() for k, d in ds.items()} for v, ds in res.items()}
    if as_json:
        print_json(out)
    else:
        _print_design(out)
