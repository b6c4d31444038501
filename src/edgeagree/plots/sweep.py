"""Plots of a sweep: a metric against one grid axis, with spread bands and Theorem 1's bound.

Plotting only: every number comes from the ``summary`` table of
[summarize][edgeagree.sweep.summarize] (columns ``<metric>_median``, ``_q05``/``_q95``,
``_q25``/``_q75`` over the runs that did not diverge, and the radii ``bound_zT``/``bound_z``
of Eq. (uccond), ``|z| <= ||R^T|| |z_T|`` by Eq. (xext): as printed, which
[the errata](https://edgeagree.readthedocs.io/errata/) (E3)
shows is *not* a valid bound, dashed and labelled "printed"; the corrected bound
``*_corrected`` solid). The module is the only one of the sweep machinery that imports
matplotlib, and uses its object-oriented API only (``matplotlib.figure.Figure``, no
``pyplot`` state). The sweep itself draws nothing: ``edgeagree sweep`` calls
[plot_sweep][edgeagree.plots.sweep.plot_sweep] after [run_sweep][edgeagree.sweep.run_sweep]
returns.

One figure per scenario and per combination of the other axes' values (at most
[MAX_LINES][edgeagree.plots.sweep.MAX_LINES] lines per figure: the other axes beyond the first
are fixed at each of their values in turn). Each line is the median over seeds; the light
band spans the 5-95 % quantiles and the darker one the 25-75 % quantiles. The y label is the
metric in words, its symbols in matplotlib mathtext (``METRIC_LABELS``); the x axis is logarithmic
when its values are positive
and span more than a decade (e.g. ``quantizer.delta = 0.01 ... 3``). Files:
``plot_<metric>_vs_<axis>[_<scenario>].png`` and ``.pdf`` in the output folder, written
atomically and without dates in their metadata (the same summary gives the same bytes).
"""

from __future__ import annotations

import itertools
import re
from collections.abc import Sequence
from pathlib import Path
from typing import Any

import numpy as np
import pandas as pd
from matplotlib.figure import Figure

from .._files import write_with

__all__ = ["MAX_LINES", "bound_column", "metric_label", "plot_metric", "plot_sweep", "wants_log_x"]

#: Lines (values of the second axis) drawn on one figure at most.
MAX_LINES = 8

#: Axis labels of the metrics of [METRICS][edgeagree.metrics.METRICS].
METRIC_LABELS: dict[str, str] = {
    "ss_z_tail_mean": "steady-state $|z|$ (mean over the tail)",
    "ss_z_tail_max": "steady-state $|z|$ (max over the tail)",
    "ss_z_final": "steady-state $|z|$ (last sample)",
    "ss_zT_tail_mean": "steady-state $|z_T|$ (mean over the tail)",
    "ss_zT_tail_max": "steady-state $|z_T|$ (max over the tail)",
    "ss_zT_final": "steady-state $|z_T|$ (last sample)",
    "final_z": "$|z|$ at the last sample",
    "final_zT": "$|z_T|$ at the last sample",
    "max_z": "largest $|z|$ over the run",
    "decay_rate_zT": "decay rate of $|z_T|$ (1/s)",
}

#: Legend labels of the two radii of Theorem 1 (1).
PRINTED_LABEL = "Eq. (uccond) as printed (not a bound, errata E3)"
CORRECTED_LABEL = "Theorem 1 bound, corrected"


def metric_label(metric: str) -> str:
    """A readable axis label for ``metric`` (its name if unknown).

    >>> metric_label("ss_z_tail_mean")
    'steady-state $|z|$ (mean over the tail)'
    """
    return METRIC_LABELS.get(metric, metric)


def wants_log_x(values: Any) -> bool:
    """Whether an axis with these values reads better on a log scale: all positive, spanning
    more than a decade.

    >>> wants_log_x([0.01, 0.1, 1, 3]), wants_log_x([1.6, 2.4]), wants_log_x([0, 1, 100])
    (True, False, False)
    """
    x = np.asarray(values, dtype=float)
    x = x[np.isfinite(x)]
    return bool(x.size and (x > 0).all() and x.max() > 10.0 * x.min())


_BOUND_OF = {"z": "bound_z", "zT": "bound_zT"}


def bound_column(metric: str) -> str | None:
    """The summary column bounding ``metric``: ``bound_z`` for ``|z|`` metrics, ``bound_zT``
    for ``|z_T|`` ones, ``None`` for the others (decay rate).

    Examples
    --------
    >>> bound_column("ss_z_tail_max"), bound_column("final_zT"), bound_column("decay_rate_zT")
    ('bound_z', 'bound_zT', None)
    """
    if metric.startswith("decay"):
        return None
    m = re.search(r"(?:^|_)(zT|z)(?:_|$)", metric)
    return _BOUND_OF[m.group(1)] if m else None


#: Metadata of each file format without dates or versions: the same figure, the same bytes.
_METADATA: dict[str, dict[str, None]] = {
    "png": {"Software": None},
    "pdf": {"CreationDate": None, "Producer": None},
    "svg": {"Date": None, "Creator": None},
}


def plot_metric(
    ax: Any,
    summary: pd.DataFrame,
    axis: str,
    metric: str,
    group: str | None = None,
    label_field: str | None = None,
) -> None:
    """Draw ``metric`` against ``axis`` on ``ax``: median lines, bands, the bound.

    Parameters
    ----------
    ax : matplotlib Axes
    summary : pandas.DataFrame
        Rows of one scenario (and fixed values of the axes other than ``axis`` and ``group``).
    axis : str
        Summary column on the x axis (a grid axis' ``dim``).
    metric : str
        A metric of [METRICS][edgeagree.metrics.METRICS].
    group : str, optional
        Summary column with one line per value.
    label_field : str, optional
        The dotted field of ``axis``, for the x label.
    """
    groups = [(None, summary)] if group is None else list(summary.groupby(group, sort=True))
    for i, (value, rows) in enumerate(groups[:MAX_LINES]):
        rows = rows.sort_values(axis)
        x = rows[axis].to_numpy(dtype=float)
        color = f"C{i % 10}"
        label = "median" if group is None else f"{group} = {value:g}"
        ax.fill_between(x, rows[f"{metric}_q05"], rows[f"{metric}_q95"], color=color, alpha=0.15,
                        lw=0)  # fmt: skip
        ax.fill_between(x, rows[f"{metric}_q25"], rows[f"{metric}_q75"], color=color, alpha=0.3,
                        lw=0)  # fmt: skip
        ax.plot(x, rows[f"{metric}_median"], "o-", color=color, label=label, ms=3)
        _plot_bound(ax, rows, axis, metric, color, first=i == 0)
    ax.set_xlabel(label_field or axis)
    ax.set_ylabel(metric_label(metric))
    if wants_log_x(summary[axis]):
        ax.set_xscale("log")
    ax.grid(True, alpha=0.3)
    ax.legend(fontsize="small")


def _plot_bound(
    ax: Any, rows: pd.DataFrame, axis: str, metric: str, color: str, first: bool
) -> None:
    """Draw the printed radius (dashed) and the corrected bound (solid) of each line; each is
    labelled once per axes, on the first line where it is finite."""
    col = bound_column(metric)
    if col is None:
        return
    labelled = {line.get_label() for line in ax.get_lines()}
    for name, style, label in ((col, "--", PRINTED_LABEL), (f"{col}_corrected", "-",
                                                             CORRECTED_LABEL)):  # fmt: skip
        if name not in rows or not np.any(np.isfinite(rows[name].to_numpy(float))):
            continue
        ax.plot(rows[axis], rows[name], style, color=color, lw=1, alpha=0.8,
                label=None if label in labelled else label)  # fmt: skip


def plot_sweep(
    summary: pd.DataFrame,
    axis: str,
    metric: str,
    out: str | Path,
    *,
    field: str | None = None,
    formats: Sequence[str] = ("png", "pdf"),
) -> list[Path]:
    """Write the plots of ``metric`` against ``axis`` for every scenario; return the files.

    Parameters
    ----------
    summary : pandas.DataFrame
        The sweep's summary ([summarize][edgeagree.sweep.summarize]).
    axis : str
        The grid axis' column (``GridAxis.dim``).
    metric : str
    out : path
        Folder.
    field : str, optional
        The axis' dotted field (x label).
    formats : sequence of str
        File formats.
    """
    others = [c for c in _axis_columns(summary) if c != axis]
    group, fixed = (others[0], others[1:]) if others else (None, [])
    files: list[Path] = []
    for scenario, rows in summary.groupby("scenario", sort=False):
        for combo in itertools.product(*(sorted(rows[c].unique()) for c in fixed)):
            sel = rows
            for c, v in zip(fixed, combo, strict=True):
                sel = sel[sel[c] == v]
            fig = Figure(figsize=(6.0, 4.0), layout="constrained")
            ax = fig.add_subplot()
            plot_metric(ax, sel, axis, metric, group, field)
            ax.set_title(_title(str(scenario), fixed, combo), fontsize="medium")
            if (sel[f"{metric}_median"].to_numpy(float) > 0).all() and metric != "decay_rate_zT":
                ax.set_yscale("log")
            stem = _stem(metric, axis, str(scenario), summary, fixed, combo)
            files += [_save(fig, Path(out) / f"{stem}.{fmt}", fmt) for fmt in formats]
    return files


def _save(fig: Figure, path: Path, fmt: str) -> Path:
    """Write ``fig`` to ``path`` atomically, with no date in the file's metadata."""
    meta = _METADATA.get(fmt)
    write_with(path, lambda tmp: fig.savefig(tmp, format=fmt, dpi=150, metadata=meta))
    return path


def _axis_columns(summary: pd.DataFrame) -> list[str]:
    skip = {"scenario", "n_runs", "n_diverged", "fraction_diverged"}
    return [
        c
        for c in summary.columns
        if c not in skip
        and not c.startswith("bound_")
        and not any(c.startswith(f"{m}_") for m in _metric_prefixes(summary))
    ]


def _metric_prefixes(summary: pd.DataFrame) -> set[str]:
    return {c[: -len("_median")] for c in summary.columns if c.endswith("_median")}


def _title(scenario: str, fixed: Sequence[str], combo: Sequence[Any]) -> str:
    extra = ", ".join(f"{c} = {v:g}" for c, v in zip(fixed, combo, strict=True))
    return f"{scenario}" + (f" ({extra})" if extra else "")


def _stem(
    metric: str, axis: str, scenario: str, summary: pd.DataFrame, fixed: Sequence[str],
    combo: Sequence[Any],
) -> str:  # fmt: skip
    stem = f"plot_{metric}_vs_{axis}"
    if summary["scenario"].nunique() > 1:
        stem += f"_{scenario}"
    for c, v in zip(fixed, combo, strict=True):
        stem += f"_{c}-{v:g}"
    return re.sub(r"[^A-Za-z0-9_.+-]", "_", stem)
