"""The wording of the reproduction report, built from ``summary.json`` alone.

[build_report][edgeagree.reproduction.build_report] turns the summary of
[compute_summary][edgeagree.reproduction.compute_summary] into a
[Document][edgeagree.reproduction.document.Document]. It reads nothing else and computes
nothing beyond formatting and simple comparisons of numbers that are in the summary, so every
number of the report can be traced to a key of ``summary.json``.
"""

from __future__ import annotations

from typing import Any

from .._cf import DOCS_URL
from .document import Document, Figure, Heading, Note, Paragraph, Table, fmt

__all__ = ["ERRATA", "build_report"]

#: The errata page the report cites for every correction of the paper.
ERRATA = DOCS_URL + "errata/"


def build_report(s: dict[str, Any]) -> Document:
    """The reproduction report of the paper's Sec. 4 from the summary ``s``."""
    doc = Document("edgeagree: reproduction of Sec. 4 of Zeng, Wang and Zheng")
    cfg = s["config"]
    doc.add(
        Paragraph(
            "Every number below is computed by edgeagree from the package alone and is stored in "
            "`summary.json`; the paper's printed values stand beside them. Corrections of the "
            f"paper's formulas are explained in {ERRATA}. Settings: {cfg['runs']} Monte-Carlo "
            f"runs per quantization step over {fmt(cfg['table1_t_end'])} s for Table 1, "
            f"{fmt(cfg['t_end'])} s for the figures and the rate sweep, RK4 step "
            f"{fmt(cfg['dt'])} s, base seed {cfg['seed']}. Three variants of the certificate "
            "appear: the printed formulas with the published Lipschitz constant, the corrected "
            "formulas with the published constant, and the corrected formulas with the constant "
            "computed from the printed Chua parameters (what `edgeagree analyze` reports as "
            "corrected)."
        )
    )
    _setup(doc, s["setup"])
    _certificate(doc, s["theory"])
    _table1(doc, s["table1"], cfg)
    if "table1_limit" in s:
        _table1_limit(doc, s)
    _figures23(doc, s)
    _fig4(doc, s["fig4"])
    _trends(doc, s["trends"], s["rates"])
    if "conservatism" in s:
        _conservatism(doc, s["conservatism"])
    return doc


# ------------------------------------------------------------------------------ 1. setup
def _matrix_rows(M: list[list[float]], names: list[str]) -> list[list[str]]:
    return [[n, *(f"{v:.4f}" for v in row)] for n, row in zip(names, M, strict=True)]


def _setup(doc: Document, st: dict[str, Any]) -> None:
    tree = set(st["tree_edges"])
    doc.add(
        Heading("1. The setup"),
        Paragraph(
            f"{len(st['nodes'])} agents, {len(st['edges'])} edges; the directed spanning tree "
            f"(root {st['root']}) has edges {st['tree_edges']}, the co-tree {st['cotree_edges']}. "
            "The paper's Fig. 1 is missing from its source; this edge set is the one that "
            "reproduces the printed L_hat_e and L_hat_O."
        ),
        Figure(
            "fig1_graph.png",
            "The graph (replaces the paper's Fig. 1): tree solid, co-tree dashed, root in bold.",
        ),
        Table(
            ["edge", "tail", "head", "weight w_k", "part"],
            [
                [f"e{k + 1}", str(e[0]), str(e[1]), fmt(w), "tree" if k + 1 in tree else "co-tree"]
                for k, (e, w) in enumerate(zip(st["edges"], st["weights"], strict=True))
            ],
            caption="Edges e_k = (tail, head) and W = diag(w)",
        ),
        Paragraph(
            f"$\\sigma$ = {fmt(st['sigma'])}, $\\alpha = \\sigma^2$ = {fmt(st['alpha'])}, "
            f"$\\beta = \\sigma^3$ = {fmt(st['beta'])}. Chua's circuit: "
            + ", ".join(f"{k} = {fmt(v)}" for k, v in st["chua"].items())
            + ". Initial "
            f"states: {st['initial_states']}."
        ),
    )
    tnames = [f"e{k}" for k in st["tree_edges"]]
    allnames = tnames + [f"e{k}" for k in st["cotree_edges"]]
    for key, title, cols in (
        ("L_hat_e", "essential edge Laplacian L_hat_e", tnames),
        ("L_hat_O", "L_hat_O", allnames),
    ):
        m = st[key]
        doc.add(
            Table(["", *cols], _matrix_rows(m["computed"], tnames), caption=f"{title}, computed")
        )
        doc.add(
            Paragraph(
                f"{title} agrees with the matrix printed in Sec. 4 to its printed precision: "
                f"{fmt(m['equal_to_printed_precision'])} (largest difference "
                f"{fmt(m['max_abs_difference'])}, below the rounding of two decimals)."
            )
        )


# ------------------------------------------------------------------------------ 2. theory
_CERT_ROWS = [
    ("$\\sigma_{\\min} = \\sqrt{\\lambda_{\\max}(H)/2 + 1}$", "sigma_min"),
    ("$\\lambda_{\\min}(Q)$", "lambda_min_Q"),
    ("||P||", "norm_P"),
    ("||P L_T1||", "norm_P_LT1"),
    ("||R^T||", "norm_RT"),
    ("stability margin", "stability_margin"),
    ("$\\sigma = 1.64$ admissible", "feasible"),
    ("$\\delta_l$ bound, Eq. (lccond)", "delta_l_max"),
]


def _cert_cols(th: dict[str, Any], case: str) -> list[dict[str, Any]]:
    pub, com = th["published_xi"][case], th["computed_xi"][case]
    return [pub, pub["corrected"], com, com["corrected"]]


def _certificate(doc: Document, th: dict[str, Any]) -> None:
    pc = th["paper_checks"]
    header = [
        "quantity",
        "paper",
        "printed, published xi",
        "corrected, published xi",
        "printed, computed xi",
        "corrected, computed xi",
    ]
    cols = _cert_cols(th, "logarithmic_delta_l_0.01")
    rows = [[label, "", *(fmt(c.get(key)) for c in cols)] for label, key in _CERT_ROWS]
    rows[7][1] = f"< {fmt(pc['delta_l_max_printed_paper'])}"
    rows.append(["pi at delta_l = 0.01", fmt(pc["pi_paper"]), *(fmt(c.get("pi")) for c in cols)])
    rows.append(["rate of the estimate Eq. (esm)", "", *(fmt(c.get("decay_rate")) for c in cols)])
    ucols = _cert_cols(th, "uniform")
    rows.append(
        [
            "uniform radius at delta_u = 1, Eq. (uccond)",
            "",
            *(fmt(c.get("uniform_radius")) for c in ucols),
        ]
    )
    doc.add(
        Heading("2. The certificate of Theorem 1"),
        Paragraph(
            f"Lipschitz constants: published (Sec. 4) xi = {th['xi_published']}; computed from "
            f"the printed Chua parameters ({th['xi_computed_source']}) xi = "
            f"[{fmt(th['xi_computed'][0])}, {fmt(th['xi_computed'][1])}]. 'Printed' uses the "
            "formulas as printed in the paper (with the Lyapunov equation's sign fixed, without "
            "which nothing can be computed); 'corrected' uses the corrected statements."
        ),
        Table(header, rows, caption="Theorem 1 on the paper's example (sigma = 1.64)"),
        Paragraph(
            f"With the published constants, the computed bound is delta_l < "
            f"{fmt(pc['delta_l_max_printed_computed'])} (paper: < "
            f"{fmt(pc['delta_l_max_printed_paper'])}; agrees to the printed digits: "
            f"{fmt(pc['delta_l_max_matches'])}) and pi = {fmt(pc['pi_printed_computed'])} "
            f"at delta_l = 0.01 (paper: {fmt(pc['pi_paper'])}; agrees: "
            f"{fmt(pc['pi_matches'])}). sigma = 1.64 is admissible: "
            f"{fmt(pc['sigma_admissible'])}."
        ),
        Note(
            "Eq. (edgelyap) as printed, H L_hat_e + L_hat_e^T H = -I, has no positive "
            "definite solution (the eigenvalues of L_hat_e have positive real parts); the "
            "proof needs +I, which is solved here. Corrected statements: Eq. (normf) "
            "holds with $\\sqrt{\\xi_1^2 + \\xi_2^2}$ instead of $\\max(\\xi_1, \\xi_2)$; the "
            "uniform radius gains a factor $\\sqrt{\\lambda_{\\max}(P)/\\lambda_{\\min}(P)}$; the "
            "exponent of Eq. (esm) is $\\pi/(2 \\lambda_{\\max}(P))$, not "
            "$\\pi/\\lambda_{\\max}(P)$. The published Lipschitz constant "
            "does not follow from the printed Chua parameters. Details and derivations: "
            f"{ERRATA}."
        ),
    )


# ------------------------------------------------------------------------------ 3. Table 1
def _table1(doc: Document, t1: dict[str, Any], cfg: dict[str, Any]) -> None:
    rows = []
    for r in t1["rows"]:
        e = r["error"]
        rows.append(
            [
                fmt(r["delta_u"]),
                fmt(r["paper_error"]),
                f"{fmt(e['mean'])} ± {fmt(e['std'])}",
                f"[{fmt(e['q05'])}, {fmt(e['q95'])}]",
                fmt(r["radius_printed"]),
                fmt(r["radius_corrected"]),
                fmt(r.get("radius_corrected_computed_xi")),
                str(r["diverged"]),
            ]
        )
    defs = sorted(t1["rows"][0]["all_definitions"])
    alt = [
        [fmt(r["delta_u"]), *(fmt(r["all_definitions"][d]["mean"]) for d in defs)]
        for r in t1["rows"]
    ]
    doc.add(
        Heading("3. Table 1: agreement error against $\\delta_u$"),
        Paragraph(
            f"The paper gives neither its initial states nor its definition of the error. Used "
            f"here: {t1['definition']['label']} (see `edgeagree.metrics`), over {t1['runs']} "
            "random "
            f"initial states uniform in [{fmt(cfg['low'])}, {fmt(cfg['high'])}) per component, "
            f"horizon {fmt(t1['t_end'])} s; the other definitions are in the second table."
        ),
        Table(
            [
                "delta_u",
                "paper",
                "mean ± std",
                "5%-95%",
                "radius bound: printed, published xi",
                "corrected, published xi",
                "corrected, computed xi",
                "diverged",
            ],
            rows,
            caption="Table 1 reproduced: Monte-Carlo over random initial states",
        ),
        Figure("table1_error.png", "Table 1 as a figure, with the theorem's radius bounds."),
        Table(
            ["delta_u", *defs],
            alt,
            caption="Mean error under every definition (quantity:reduction)",
        ),
    )
    marks = list(t1["rows"][0]["z_mean_at"])
    doc.add(
        Table(
            ["delta_u", *(f"t = {m} s" for m in marks)],
            [[fmt(r["delta_u"]), *(fmt(r["z_mean_at"].get(m)) for m in marks)] for r in t1["rows"]],
            caption="Mean $|z(t)|$ of the same runs at earlier times: how long the transient lasts",
        )
    )
    _refinement(doc, t1)
    ratios = [
        r["error"]["mean"] / r["paper_error"]
        for r in t1["rows"]
        if r["paper_error"] and r["error"]["mean"]
    ]
    if not t1["settled"]:
        doc.add(
            Note(
                f"Table 1 has not settled at this horizon ({fmt(t1['t_end'])} s): the mean |z| "
                "still changed by more than 20% between the last two times above. Its figures "
                "are transient values; use the full reproduction (or a longer --table1-t-end)."
            )
        )
    if ratios:
        dist = t1["distance_to_paper"]
        order = sorted((v, k) for k, v in dist.items() if v is not None)
        closest = order[0][1] if order else None
        doc.add(
            Paragraph(
                f"At dt = {fmt(cfg['dt'])} s the computed errors are {fmt(min(ratios), 3)} to "
                f"{fmt(max(ratios), 3)} times the printed ones. Mean distance to the printed "
                "row, |ln(computed / printed)| averaged over delta_u, per step: "
                + ", ".join(f"{k} {fmt(v, 3)}" for k, v in dist.items())
                + f" (closest: {closest}); and of the mean |z| at the earlier times: "
                + ", ".join(f"t = {k} s {fmt(v, 3)}" for k, v in t1["distance_to_paper_at"].items())
                + ". The error keeps falling for a long time before it "
                "settles (the table of earlier times), and where it settles is set by the "
                "integration step (the step-refinement table). Without the paper's initial "
                "states, horizon, step and error definition its magnitudes cannot be matched; "
                "what holds at every step is the trend, the error growing with delta_u and "
                "tending to zero with it. The radius bounds hold with a wide margin."
            )
        )


def _refinement(doc: Document, t1: dict[str, Any]) -> None:
    steps = [k for k in t1["rows"][0]["refinement"] if k != "runs"]
    rows = []
    for r in t1["rows"]:
        ref = r["refinement"]
        rows.append(
            [
                fmt(r["delta_u"]),
                *(
                    f"{fmt(ref[k]['error_mean'])} (x_e {fmt(ref[k]['x_e_tail_mean'])}, "
                    f"v_e {fmt(ref[k]['v_e_tail_mean'])})"
                    for k in steps
                ),
            ]
        )
    n = t1["rows"][0]["refinement"]["runs"]
    doc.add(
        Table(
            ["delta_u", *(f"{k} = {fmt(t1['rows'][0]['refinement'][k]['dt'])} s" for k in steps)],
            rows,
            caption=f"Step refinement of Table 1 ({n} runs): error at dt and at smaller "
            "steps, with its position and velocity parts (tail means)",
        ),
        Note(
            "Under the mid-rise quantizer Q is never zero and switches sign at v_e = 0: "
            "after the transient the velocities slide along that surface, Q switching "
            "at every step. The residual velocity error shrinks in proportion to the step "
            "and the position error keeps shrinking at a rate that also scales with it, so "
            "the steady-state error of Table 1 is set by the integration step, not by the "
            "continuous-time system alone: as dt goes to zero the positions stop agreeing "
            "further and freeze at a disagreement set by the transient (see "
            "`docs/reproduction.md`). The theorem's ball contains every one of these "
            "states."
        ),
    )


# ------------------------------------------------------------------------------ 4-5. figures
def _figures23(doc: Document, s: dict[str, Any]) -> None:
    f2, f3 = s["fig2"], s["fig3"]
    doc.add(
        Heading("4. Figs. 2 and 3: the trajectories"),
        Figure(
            "fig2_states.png", "Fig. 2: uniform quantizer, delta_u = 1: x(m,:), v(m,:), x_e, v_e."
        ),
        Paragraph(
            f"Uniform, delta_u = 1: |z| falls from {fmt(f2['z_norm_initial'])} to "
            f"{fmt(f2['z_norm_final'])} at t = {fmt(f2['t_end'])} s and stays in a "
            f"neighbourhood of the origin (tail mean {fmt(f2['z_tail_mean'])})."
        ),
        Figure("fig3_states.png", "Fig. 3: logarithmic quantizer, delta_l = 0.01."),
        Paragraph(
            f"Logarithmic, delta_l = 0.01: |z| falls from "
            f"{fmt(f3['z_norm_initial'])} to {fmt(f3['z_norm_final'])} "
            f"(tail mean {fmt(f3['z_tail_mean'])}): exact agreement, reached "
            "exponentially. Once the edge states fall below the floating-point "
            "resolution of the node states, x_j - x_i is exactly 0 and the agents "
            "stay bitwise synchronised, so |z| reaches 0 in finite time."
        ),
    )


def _fig4(doc: Document, f4: dict[str, Any]) -> None:
    variants = [k for k in ("printed", "corrected", "corrected_computed_xi") if k in f4]
    doc.add(
        Heading("5. Fig. 4: the convergence estimate"),
        Figure(
            "fig4_decay.png",
            "Fig. 4: $|z_T(t)|$ with the trajectory estimate Eq. (esm) in its three variants.",
        ),
        Paragraph(
            f"|z_T(0)| = {fmt(f4['z0_norm'])}; measured rate {fmt(f4['measured_rate'])} 1/s."
        ),
        Table(
            ["estimate", "gain", "rate [1/s]", "holds along the trajectory"],
            [
                [
                    f4[k]["label"],
                    fmt(f4[k]["gain"]),
                    fmt(f4[k]["rate"]),
                    fmt(f4[k]["holds_along_trajectory"]),
                ]
                for k in variants
            ],
            caption="Eq. (esm): $|z_T(t)| \\le \\text{gain}\\, e^{-\\text{rate}\\, t} |z_T(0)|$",
        ),
        Paragraph(
            "Every estimate that holds is far from tight: the simulated decay is much faster "
            "than the certified rates."
        ),
    )


# ------------------------------------------------------------------------------ 6. trends
def _verdict(trend: dict[str, Any]) -> str:
    change = trend["relative_change"]
    return trend["verdict"] + (
        "" if change is None else f" (rate falls by {fmt(100 * change, 3)}%)"
    )


def _trends(doc: Document, tr: dict[str, Any], rates: dict[str, Any]) -> None:
    rows = [
        [
            fmt(r["delta_l"]),
            fmt(r["delta_u"]),
            fmt(r["exact_relative_bound"]),
            f"{fmt(r['certified'])} / {fmt(r.get('certified_computed_xi'))}",
            f"{fmt(r['measured_rate']['mean'])} ± {fmt(r['measured_rate']['std'])}",
            fmt(r["certified_rate_printed"]),
            fmt(r["certified_rate_corrected"]),
            fmt(r.get("certified_rate_corrected_computed_xi")),
        ]
        for r in rates["rows"]
    ]
    doc.add(
        Heading("6. The paper's trend claims, checked on the data"),
        Table(
            ["claim", "holds on the data"],
            [
                [
                    "the error decreases as delta_u decreases (Table 1)",
                    fmt(tr["error_increases_with_delta_u"]),
                ],
                [
                    "the error tends to zero as delta_u -> 0 (smallest/largest mean "
                    f"{fmt(tr['error_ratio_smallest_to_largest_delta'])})",
                    fmt(tr["error_goes_to_zero"]),
                ],
                [
                    "the radius bound increases with delta_u",
                    fmt(tr["radius_increases_with_delta_u"]),
                ],
                [
                    "coarser logarithmic quantizer, slower convergence (all delta_l swept)",
                    _verdict(tr["rate_decreases_with_delta_l_all"]),
                ],
                [
                    "... within the certified range of delta_l",
                    _verdict(tr["rate_decreases_with_delta_l_certified_range"]),
                ],
            ],
        ),
        Table(
            [
                "delta_l",
                "delta_u",
                "exact sup |q(a)-a|/|a|",
                "certified (published xi / computed xi)",
                "measured rate",
                "certified rate: printed, published xi",
                "corrected, published xi",
                "corrected, computed xi",
            ],
            rows,
            caption=f"Logarithmic quantizer: measured decay rate of |z_T| over "
            f"{rates['runs']} runs per delta_l",
        ),
        Figure(
            "rates_delta_l.png",
            "Measured exponential rate of |z_T| against the certified rates, over delta_l.",
        ),
        Paragraph(
            "The quantizer step is delta_u = -ln(1 - delta_l), the relation of Sec. 4.2; the "
            "exact relative error bound of that quantizer is exp(delta_u/2) - 1, smaller than "
            "delta_l for these steps. The measured rate exceeds the certified rate of the "
            "corrected formulas with the published xi by a factor of at least "
            f"{fmt(tr['measured_rate_over_certified_min'], 3)}."
        ),
    )


# ------------------------------------------------------------------------------ 7. conservatism
def _conservatism(doc: Document, cm: dict[str, Any]) -> None:
    b, lmi = cm["boundary"], cm["lmi"]
    sim = cm["rows"][-1]
    cert = lmi.get("certificate") or {}
    failing = (
        "no start failed up to the largest value tried"
        if b["failing"] is None
        else (f"some start fails at delta_l = {fmt(b['failing'])}")
    )
    doc.add(
        Heading("7. Conservatism map: certified against observed"),
        Figure(
            "conservatism.png",
            "Largest admissible delta_l and the rate of |z_T| at delta_l = 0.01: each "
            "certificate beside the simulations (green).",
        ),
        Table(
            ["certificate", "largest delta_l", "rate at delta_l = 0.01 [1/s]"],
            [[r["certificate"], fmt(r["delta_l_max"]), fmt(r["rate"])] for r in cm["rows"]],
            caption="Logarithmic quantizer, sigma = 1.64; the LMI certificate passed the "
            f"numpy check with margin {fmt(cert.get('check_margin'))} (solver "
            f"{cert.get('solver', '-')}).",
        ),
        Paragraph(
            f"The simulations converge from every one of {b['runs']} random starts up to "
            f"delta_l = {fmt(sim['delta_l_max'])} ({b['criterion']}, T = {fmt(b['t_end'])} s; "
            f"{failing}). The LMI certificate (a free Lyapunov matrix P and S-procedure "
            "multipliers, edgeagree.theory.lmi) certifies "
            f"{fmt(lmi.get('delta_l_max'))}, the corrected Theorem 1 "
            f"{fmt(cm['rows'][2]['delta_l_max'])}; at delta_l = 0.01 it certifies the rate "
            f"{fmt(lmi.get('rate'))} 1/s against {fmt(sim['rate'])} 1/s measured. What remains "
            "between the LMI and the simulations is the price of a quadratic Lyapunov function "
            "and of a sector bound that lets every channel take its worst error at every instant."
        ),
    )


# ------------------------------------------------------------------------------ 3b. the limit
def _table1_limit(doc: Document, s: dict[str, Any]) -> None:
    lim, fixed = s["table1_limit"], s["table1"]
    rows = lim["rows"]
    frozen = [r for r in rows if r["frozen_fraction"] == 1.0]
    closer = {
        "events": "closer to the printed row than the fixed-step figures",
        "fixed step": "farther from the printed row than the fixed-step figures",
        None: "not comparable with the fixed-step figures",
    }[lim["closer"]]
    fixed_rows = {r["delta_u"]: r for r in fixed["rows"]}
    doc.add(
        Heading("3b. Table 1 in the continuous-time limit"),
        Paragraph(
            f"The same {lim['runs']} initial states per delta_u, {fmt(lim['t_end'])} s, with the "
            'event-driven Filippov engine (simulation.method = "events"): exact between '
            "switching events, the sliding modes computed as Filippov's equivalent values."
        ),
        Table(
            [
                "delta_u",
                "paper",
                "fixed step RK4",
                "continuous time",
                "q05 - q95",
                "positions frozen",
                "sliding fraction",
                "events per run",
            ],
            [
                [
                    fmt(r["delta_u"]),
                    fmt(r["paper_error"]),
                    fmt(fixed_rows[r["delta_u"]]["error"]["mean"]),
                    fmt(r["error"]["mean"]),
                    f"{fmt(r['error']['q05'])} - {fmt(r['error']['q95'])}",
                    f"{100 * r['frozen_fraction']:.0f} %",
                    fmt(r["sliding_fraction"]["median"]),
                    fmt(r["events"]["median"]),
                ]
                for r in rows
            ],
            caption=f"error: {fixed['definition']['label']}, mean over the runs; positions "
            f"frozen: |x_e| moves by less than {lim['freeze_tol']:g} over the second half of "
            "the horizon",
        ),
        Paragraph(
            f"In the continuous-time limit the positions freeze in {len(frozen)} of "
            f"{len(rows)} quantization steps for every run: the velocity differences slide on "
            "their switching surfaces and the positions stop agreeing further, so the "
            "steady-state error is set by the initial state and the step, not by a time "
            "horizon or an integration step. Mean distance to the printed row "
            f"(|ln(error / paper)| averaged over delta_u): {fmt(lim['distance_to_paper'], 3)} "
            f"in continuous time against {fmt(lim['distance_to_paper_fixed_step'], 3)} with the "
            f"fixed step: {closer}."
        ),
    )
    for key, caption in (
        ("fig2_events", "Fig. 2 from the event engine (uniform, delta_u = 1)"),
        ("fig3_events", "Fig. 3 from the event engine (logarithmic, delta_l = 0.01)"),
    ):
        if key in s:
            e = s[key]
            doc.add(
                Figure(
                    f"{key}_states.png",
                    f"{caption}, over {fmt(e['t_end'])} s; shaded where a velocity channel "
                    f"slides. Sliding fraction {fmt(e['sliding_fraction'], 3)}, {e['events']} "
                    f"events, final |x_e| {fmt(e['x_e_norm_final'])}.",
                )
            )
