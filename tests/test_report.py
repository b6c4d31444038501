"""Tests of edgeagree.reproduction.document: the same blocks render to Markdown and HTML."""

from __future__ import annotations

import base64
from pathlib import Path

from edgeagree.reproduction.document import Document, Figure, Heading, Note, Paragraph, Table, fmt

# 1x1 transparent PNG
PNG = base64.b64decode(
    "iVBORw0KGgoAAAANSUhEUgAAAAEAAAABCAQAAAC1HAwCAAAAC0lEQVR42mNkYAAAAAYAAjCB0C8AAAAASUVORK5CYII="
)


def make(tmp_path: Path) -> Document:
    (tmp_path / "fig.png").write_bytes(PNG)
    doc = Document("Title <1>")
    doc.add(
        Heading("Setup"),
        Paragraph("sigma = `1.64` & more"),
        Note("the printed equation is wrong"),
        Table(["a", "b"], [["1", "2"], ["3", "4"]], caption="cap"),
        Figure("fig.png", "a figure"),
    )
    return doc


def test_markdown(tmp_path: Path) -> None:
    md = make(tmp_path).to_markdown()
    assert md.startswith("# Title <1>\n")
    assert "## Setup" in md
    assert "| a | b |\n|---|---|\n| 1 | 2 |\n| 3 | 4 |" in md
    assert "![a figure](fig.png)" in md
    assert "([PDF](fig.pdf))" in md
    assert "> **Note.** the printed equation is wrong" in md


def test_html_is_self_contained_and_escaped(tmp_path: Path) -> None:
    page = make(tmp_path).to_html(tmp_path)
    assert "<title>Title &lt;1&gt;</title>" in page
    assert "<code>1.64</code> &amp; more" in page
    assert "data:image/png;base64," + base64.b64encode(PNG).decode() in page
    assert 'src="fig.png"' not in page
    assert "<td>3</td><td>4</td>" in page


def test_fmt() -> None:
    assert fmt(0.5387165) == "0.5387"
    assert fmt(float("inf")) == "inf"
    assert fmt(float("nan")) == "nan"
    assert fmt(2.0e-7, 3) == "2e-07"
    assert fmt(False) == "no"


def test_formulas_are_mathml_in_html_and_latex_in_markdown(tmp_path: Path) -> None:
    doc = Document("t")
    doc.add(Paragraph("radius $\\sqrt{\\lambda_{\\max}(P)}$ and `a$b` & $x_e$"))
    page = doc.to_html(tmp_path)
    assert page.count("<math") == 2 and "<msqrt>" in page and "<msub>" in page
    assert "\\lambda" not in page and "$" not in page.replace("<code>a$b</code>", "")
    assert "&amp;" in page
    assert "$\\sqrt{\\lambda_{\\max}(P)}$" in doc.to_markdown()
