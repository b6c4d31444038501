"""Compact HTML tables for notebooks (``_repr_html_`` of the result objects).

A notebook shows an object's ``_repr_html_``: a short table of what matters (sizes, status,
the key figures) instead of a dataset dump or pages of matrices. Text is escaped; nothing here
imports a plotting or notebook library.
"""

from __future__ import annotations

import html
import math
from collections.abc import Iterable
from typing import Any

__all__ = ["html_table"]


def _cell(value: Any) -> str:
    if isinstance(value, float):
        text = "-" if math.isnan(value) else f"{value:.6g}"
    elif value is None:
        text = "-"
    else:
        text = str(value)
    return html.escape(text)


def html_table(title: str, rows: Iterable[tuple[str, Any]]) -> str:
    """A two-column table ``name | value`` under the caption ``title``, as an HTML string.

    Examples
    --------
    >>> html_table("run", [("status", "ok"), ("t_end", 2.5)])[:36]
    '<table class="edgeagree-summary"><ca'
    """
    body = "".join(f"<tr><th>{html.escape(k)}</th><td>{_cell(v)}</td></tr>" for k, v in rows)
    caption = f"<caption><b>{html.escape(title)}</b></caption>"
    return f'<table class="edgeagree-summary">{caption}{body}</table>'
