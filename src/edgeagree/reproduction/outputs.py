"""The files of a reproduction, written into one folder atomically.

[reproduce][edgeagree.reproduction.reproduce] computes the summary
([compute_summary][edgeagree.reproduction.compute_summary]) and writes, into one folder:

``summary.json``
    Every number of the report (deterministic: the same seed gives the same file, bit for bit,
    on the same machine; no timings in it).
``report.md``, ``report.html``
    The report; the HTML is self-contained (figures embedded). Both are rendered from
    ``summary.json`` alone ([build_report][edgeagree.reproduction.build_report]), so the
    numbers agree by construction.
``table1.csv``
    Table 1: the steady-state agreement error over ``delta_u``, Monte-Carlo mean and spread,
    beside the paper's row and the theorem's radius bounds.
``fig*.png``, ``fig*.pdf``
    The graph (the paper's missing Fig. 1), Figs. 2-4, Table 1 as a figure, and the rates of
    the logarithmic-quantizer sweep, drawn by [edgeagree.plots][edgeagree.plots].

The output folder is written atomically: everything goes to a sibling staging folder that is
renamed into place only when complete (`swap_into_place` of `edgeagree._files`); each file in
it is written by the atomic writers of the same module. An existing folder is not replaced
without ``force=True``.
"""

from __future__ import annotations

import csv
import json
import math
import shutil
import tempfile
from pathlib import Path
from typing import Any

import numpy as np

from .._files import atomic_write_text, dump_json, swap_into_place, write_with
from ..errors import ConfigError
from .config import Progress, ReproduceConfig
from .steps import VARIANT_LABELS, compute_summary
from .text import build_report

__all__ = ["check_output_folder", "reproduce", "write_figures", "write_outputs", "write_table1"]


def reproduce(
    out: str | Path,
    config: ReproduceConfig | None = None,
    *,
    force: bool = False,
    progress: Progress | None = None,
) -> dict[str, Any]:
    """Reproduce Sec. 4 of the paper into the folder ``out``; return the summary.

    Parameters
    ----------
    out : path
        Output folder; must not exist unless ``force``.
    config : ReproduceConfig, optional
        Defaults to the full reproduction;
        [ReproduceConfig.quick][edgeagree.reproduction.config.ReproduceConfig.quick] for a short
        one.
    force : bool
        Replace an existing ``out`` (only once the new one is complete).
    progress : callable (step: str, fraction: float), optional
        Called as each step advances.

    Raises
    ------
    ConfigError
        If ``out`` exists and ``force`` is false, or is not a folder.
    """
    cfg = config or ReproduceConfig()
    out = check_output_folder(out, force)
    stage = Path(tempfile.mkdtemp(prefix=f".{out.name}.partial-", dir=out.parent))
    try:
        summary, series = compute_summary(cfg, progress)
        write_outputs(stage, summary, series)
        if progress is not None:
            progress("report", 1.0)
        swap_into_place(stage, out)
    except BaseException:
        shutil.rmtree(stage, ignore_errors=True)
        raise
    return summary


def check_output_folder(out: str | Path, force: bool = False) -> Path:
    """The output folder, if it may be written: new (in an existing folder), or ``force``.

    Raises
    ------
    ConfigError
        If ``out`` exists and ``force`` is false, is not a folder, or its parent is missing.
    """
    if not str(out).strip():
        raise ConfigError("expected a folder name, got ''", field="out")
    out = Path(out)
    here = Path.cwd().resolve()
    if out.resolve() == here or out.resolve() in here.parents:
        raise ConfigError(
            f"{str(out)!r} is the current folder or holds it; the reproduction replaces its "
            "output folder as a whole: name a new folder, e.g. reproduce-out",
            field="out",
        )
    if out.exists() and not force:
        raise ConfigError(
            f"{str(out)!r} exists; pass --force to replace it (or choose another folder)",
            field="out",
        )
    if out.exists() and not out.is_dir():
        raise ConfigError(f"{str(out)!r} exists and is not a folder", field="out")
    if not out.parent.is_dir():
        raise ConfigError(
            f"folder {str(out.parent)!r} does not exist; create it first", field="out"
        )
    return out


def write_outputs(folder: Path, summary: dict[str, Any], series: dict[str, Any]) -> None:
    """Write every file of the reproduction into ``folder`` (the staging folder)."""
    text = dump_json(summary, indent=2)
    atomic_write_text(folder / "summary.json", text + "\n")
    write_table1(folder / "table1.csv", summary)
    write_figures(folder, summary, series)
    doc = build_report(json.loads(text))
    atomic_write_text(folder / "report.md", doc.to_markdown())
    atomic_write_text(folder / "report.html", doc.to_html(folder))


def write_figures(folder: Path, summary: dict[str, Any], series: dict[str, Any]) -> None:
    """Draw the figures of the reproduction into ``folder`` (PNG and PDF each)."""
    from ..plots import (
        plot_conservatism,
        plot_decay,
        plot_error_vs_delta,
        plot_graph,
        plot_rates,
        plot_states,
        save_figure,
    )

    s = summary["setup"]
    save_figure(
        plot_graph(
            s["nodes"],
            [tuple(e) for e in s["edges"]],
            s["weights"],
            [k - 1 for k in s["tree_edges"]],
            s["root"],
        ),
        folder / "fig1_graph",
    )
    for key, title in (
        ("fig2", "Fig. 2: uniform quantizer, delta_u = 1"),
        ("fig3", "Fig. 3: logarithmic quantizer, delta_l = 0.01"),
    ):
        d = series[key]
        save_figure(
            plot_states(d["time"], d["x"], d["v"], d["x_e"], d["v_e"], title),
            folder / f"{key}_states",
        )
    for key, title in (
        ("fig2_events", "Fig. 2, event-driven (Filippov): uniform quantizer, delta_u = 1"),
        ("fig3_events", "Fig. 3, event-driven (Filippov): logarithmic quantizer, delta_l = 0.01"),
    ):
        if key in series:
            d = series[key]
            save_figure(
                plot_states(d["time"], d["x"], d["v"], d["x_e"], d["v_e"], title, d["sliding"]),
                folder / f"{key}_states",
            )
    d = series["fig3"]
    f4 = summary["fig4"]
    t = np.asarray(d["time"])
    estimates = {
        f"estimate Eq. (esm): {f4[k]['label']}": f4[k]["gain"]
        * np.exp(-f4[k]["rate"] * t)
        * f4["z0_norm"]
        for k in VARIANT_LABELS
        if f4[k]["rate"] is not None
    }
    save_figure(
        plot_decay(
            t,
            d["z_T_norm"],
            estimates,
            title="Fig. 4: |z_T(t)|, logarithmic quantizer, delta_l = 0.01",
        ),
        folder / "fig4_decay",
    )
    rows = summary["table1"]["rows"]
    delta = [r["delta_u"] for r in rows]
    refs: dict[str, list[Any]] = {
        "paper Table 1": [r["paper_error"] for r in rows],
        f"radius bound: {VARIANT_LABELS['printed']}": [r["radius_printed"] for r in rows],
        f"radius bound: {VARIANT_LABELS['corrected']}": [r["radius_corrected"] for r in rows],
        "radius bound: corrected formulas, computed xi": [
            r["radius_corrected_computed_xi"] for r in rows
        ],
    }
    save_figure(
        plot_error_vs_delta(
            delta,
            [r["error"]["mean"] for r in rows],
            [r["error"]["q05"] for r in rows],
            [r["error"]["q95"] for r in rows],
            {k: _floats(v) for k, v in refs.items()},
            ylabel=summary["table1"]["definition"]["label"],
        ),
        folder / "table1_error",
    )
    rr = summary["rates"]["rows"]
    save_figure(
        plot_rates(
            [r["delta_l"] for r in rr],
            [r["measured_rate"]["mean"] for r in rr],
            {
                f"certified pi/lambda_max(P): {VARIANT_LABELS['printed']}": _floats(
                    [r["certified_rate_printed"] for r in rr]
                ),
                f"certified pi/(2 lambda_max(P)): {VARIANT_LABELS['corrected']}": _floats(
                    [r["certified_rate_corrected"] for r in rr]
                ),
                "certified pi/(2 lambda_max(P)): corrected formulas, computed xi": _floats(
                    [r["certified_rate_corrected_computed_xi"] for r in rr]
                ),
            },
        ),
        folder / "rates_delta_l",
    )
    if "conservatism" in summary:
        save_figure(plot_conservatism(summary["conservatism"]["rows"]), folder / "conservatism")


def write_table1(path: Path, summary: dict[str, Any]) -> None:
    """Write Table 1 of ``summary`` to the CSV file ``path`` (atomically)."""
    fields = [
        "delta_u",
        "paper_error",
        "error_mean",
        "error_std",
        "error_q05",
        "error_median",
        "error_q95",
        "runs",
        "radius_printed",
        "radius_corrected",
        "radius_corrected_computed_xi",
        "diverged",
    ]
    write_with(path, lambda tmp: _write_table1_rows(tmp, fields, summary["table1"]["rows"]))


def _write_table1_rows(path: Path, fields: list[str], rows: list[dict[str, Any]]) -> None:
    with path.open("w", newline="") as fh:
        w = csv.writer(fh)
        w.writerow(fields)
        for r in rows:
            e = r["error"]
            w.writerow(
                [
                    r["delta_u"],
                    r["paper_error"],
                    e["mean"],
                    e["std"],
                    e["q05"],
                    e["median"],
                    e["q95"],
                    e["n"],
                    r["radius_printed"],
                    r["radius_corrected"],
                    r["radius_corrected_computed_xi"],
                    r["diverged"],
                ]
            )


def _floats(a: Any) -> list[Any]:
    return [
        None if (isinstance(v, float) and not math.isfinite(v)) else v
        for v in np.asarray(a, dtype=float).ravel().tolist()
    ]
