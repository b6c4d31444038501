"""mkdocs hook: the site's math as MathML, converted at build time (no JavaScript, no CDN).

`pymdownx.arithmatex` (generic mode) wraps `$...$` in `<span class="arithmatex">\\(...\\)</span>`
and `$$...$$` in `<div class="arithmatex">\\[...\\]</div>`, in the pages and in the docstrings
mkdocstrings renders. This hook replaces each by the MathML of `latex2mathml` (the converter
that also writes the formulas of `report.html`), which browsers render natively, so the site
shows its math offline. A formula the converter cannot read fails the build.
"""

from __future__ import annotations

import html
import re
from typing import Any

from latex2mathml.converter import convert

_INLINE = re.compile(r'<span class="arithmatex">\\\((.*?)\\\)</span>', re.DOTALL)
_BLOCK = re.compile(r'<div class="arithmatex">\\\[(.*?)\\\]</div>', re.DOTALL)


def _mathml(latex: str, display: str, where: str) -> str:
    tex = html.unescape(latex).strip()
    try:
        return convert(tex, display=display)
    except Exception as exc:  # the converter raises assorted types; name the page and formula
        raise ValueError(f"{where}: latex2mathml cannot convert {tex!r}: {exc}") from exc


def to_mathml(content: str, where: str = "page") -> str:
    """Every arithmatex span and div of `content` as MathML."""
    content = _BLOCK.sub(lambda m: _mathml(m.group(1), "block", where), content)
    return _INLINE.sub(lambda m: _mathml(m.group(1), "inline", where), content)


def on_page_content(html_text: str, page: Any, **kwargs: Any) -> str:
    return to_mathml(html_text, page.file.src_path)
