"""A small document model rendered to Markdown and to self-contained HTML.

A report is a list of blocks (headings, paragraphs, tables, figures, notes). The same blocks
render to ``report.md`` (figures linked) and ``report.html`` (figures embedded as base64 PNG,
no external resource), so the two never disagree. Numbers enter the blocks already formatted
by [fmt][edgeagree.reproduction.document.fmt], from the data that is also written to
``summary.json``.

Text may hold ``code`` in backticks and formulas in ``$...$`` (LaTeX). Markdown keeps the
``$...$`` (GitHub and the documentation site render it); HTML writes each formula as MathML
(converted by ``latex2mathml``), which browsers render natively: ``report.html`` needs no
script and no network.
"""

from __future__ import annotations

import base64
import html
import math
from collections.abc import Sequence
from dataclasses import dataclass, field
from pathlib import Path
from typing import Any

from latex2mathml.converter import convert as _latex_to_mathml

__all__ = ["Document", "Figure", "Heading", "Note", "Paragraph", "Table", "fmt"]


def fmt(value: Any, digits: int = 4) -> str:
    """Format a number for a report: ``digits`` significant digits, ``-`` for None.

    >>> fmt(0.030064993), fmt(1234567.0), fmt(None), fmt(True), fmt(3)
    ('0.03006', '1.235e+06', '-', 'yes', '3')
    """
    if value is None:
        return "-"
    if isinstance(value, bool):
        return "yes" if value else "no"
    if isinstance(value, int):
        return str(value)
    if isinstance(value, float):
        if math.isnan(value):
            return "nan"
        if math.isinf(value):
            return "inf" if value > 0 else "-inf"
        return f"{value:.{digits}g}"
    return str(value)


@dataclass(frozen=True)
class Heading:
    """A section heading of ``level`` 1-3."""

    text: str
    level: int = 2


@dataclass(frozen=True)
class Paragraph:
    """A paragraph of plain text (``code`` in backticks is kept)."""

    text: str


@dataclass(frozen=True)
class Note:
    """A highlighted remark (a correction, a warning)."""

    text: str


@dataclass(frozen=True)
class Table:
    """A table with a header row."""

    header: Sequence[str]
    rows: Sequence[Sequence[str]]
    caption: str = ""


@dataclass(frozen=True)
class Figure:
    """A figure: a PNG (and its PDF twin) relative to the report's folder."""

    png: str
    caption: str


Block = Heading | Paragraph | Note | Table | Figure


@dataclass
class Document:
    """An ordered list of blocks with a title."""

    title: str
    blocks: list[Block] = field(default_factory=list)

    def add(self, *blocks: Block) -> None:
        """Append blocks."""
        self.blocks.extend(blocks)

    # ---------------------------------------------------------------- Markdown
    def to_markdown(self) -> str:
        """Render as GitHub-flavoured Markdown."""
        out = [f"# {self.title}", ""]
        for b in self.blocks:
            out.extend(_md(b))
            out.append("")
        return "\n".join(out)

    # ---------------------------------------------------------------- HTML
    def to_html(self, folder: Path) -> str:
        """Render as one self-contained HTML page; figures are read from ``folder``."""
        body = "\n".join(_html(b, folder) for b in self.blocks)
        return _PAGE.format(title=html.escape(self.title), body=body)


def _md(b: Block) -> list[str]:
    if isinstance(b, Heading):
        return ["#" * max(b.level, 2) + " " + b.text]
    if isinstance(b, Paragraph):
        return [b.text]
    if isinstance(b, Note):
        return ["> **Note.** " + b.text]
    if isinstance(b, Table):
        cell = lambda c: c.replace("|", "\\|")  # noqa: E731 - pipes would split the cell
        lines = ["| " + " | ".join(map(cell, b.header)) + " |", "|" + "---|" * len(b.header)]
        lines += ["| " + " | ".join(map(cell, r)) + " |" for r in b.rows]
        return ([f"*{b.caption}*", ""] if b.caption else []) + lines
    pdf = b.png.removesuffix(".png") + ".pdf"
    return [f"![{b.caption}]({b.png})", "", f"*{b.caption}* ([PDF]({pdf}))"]


def _math(text: str) -> str:
    """Escaped ``text`` with each ``$...$`` as inline MathML."""
    parts = text.split("$")
    if len(parts) % 2 == 0:
        raise ValueError(f"unbalanced $ in report text {text!r}")
    return "".join(_latex_to_mathml(p) if i % 2 else html.escape(p) for i, p in enumerate(parts))


def _inline(text: str) -> str:
    """HTML of a text: ``code`` in backticks as ``<code>``, ``$...$`` as MathML."""
    parts = text.split("`")
    return "".join(
        f"<code>{html.escape(p)}</code>" if i % 2 else _math(p) for i, p in enumerate(parts)
    )


def _html(b: Block, folder: Path) -> str:
    if isinstance(b, Heading):
        level = min(b.level, 3)
        return f"<h{level}>{_inline(b.text)}</h{level}>"
    if isinstance(b, Paragraph):
        return f"<p>{_inline(b.text)}</p>"
    if isinstance(b, Note):
        return f'<p class="note"><b>Note.</b> {_inline(b.text)}</p>'
    if isinstance(b, Table):
        head = "".join(f"<th>{_inline(h)}</th>" for h in b.header)
        rows = "".join(
            "<tr>" + "".join(f"<td>{_inline(c)}</td>" for c in r) + "</tr>" for r in b.rows
        )
        cap = f"<caption>{_inline(b.caption)}</caption>" if b.caption else ""
        return f"<table>{cap}<thead><tr>{head}</tr></thead><tbody>{rows}</tbody></table>"
    data = base64.b64encode((folder / b.png).read_bytes()).decode("ascii")
    return (
        f'<figure><img alt="{html.escape(b.caption.replace("$", ""))}" '
        f'src="data:image/png;base64,{data}"/><figcaption>{_inline(b.caption)}'
        "</figcaption></figure>"
    )


_PAGE = """<!DOCTYPE html>
<html lang="en"><head><meta charset="utf-8"><title>{title}</title>
<style>
body {{ font-family: Georgia, serif; max-width: 980px; margin: 2em auto; line-height: 1.45;
       color: #222; padding: 0 1em; }}
h1, h2, h3 {{ font-family: Helvetica, Arial, sans-serif; }}
table {{ border-collapse: collapse; margin: 1em 0; font-size: 0.9em; }}
th, td {{ border: 1px solid #bbb; padding: 3px 8px; text-align: right; }}
th {{ background: #eee; }}
td:first-child, th:first-child {{ text-align: left; }}
caption {{ caption-side: top; font-style: italic; text-align: left; padding-bottom: 4px; }}
figure {{ margin: 1.5em 0; }}
figure img {{ max-width: 100%; }}
figcaption {{ font-style: italic; font-size: 0.9em; }}
code {{ background: #f4f4f4; padding: 0 3px; }}
.note {{ border-left: 4px solid #c60; background: #fff6ee; padding: 6px 10px; }}
</style></head>
<body><h1>{title}</h1>
{body}
</body></html>
"""
