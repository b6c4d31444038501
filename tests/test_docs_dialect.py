"""The docstrings are written in the dialect the documentation site renders (STYLE.md, point 7).

mkdocstrings renders Markdown: a Sphinx role (``:func:`x```), a reST directive (``.. math::``)
or a reST simple table (rows of ``=====``) shows up raw on the API pages. Every docstring of
every module of the package (private ones included, walked with ``ast`` so that nothing
has to be imported) is checked, so that none can come back.
"""

from __future__ import annotations

import ast
import re
from pathlib import Path

import pytest

SRC = Path(__file__).resolve().parents[1] / "src" / "edgeagree"
ROLE = re.compile(r":(?:py:)?(?:func|class|mod|meth|attr|data|obj|exc|ref|const|term|doc):`")
DIRECTIVE = re.compile(r"^\s*\.\. [\w:-]+::", re.MULTILINE)
REST_TABLE = re.compile(r"^\s*=+(?: +=+)+\s*$", re.MULTILINE)
# an inline link to an object path, ``[x](edgeagree.y)``: mkdocs takes it for a page and
# warns (a failure under --strict); cross-references are ``[x][edgeagree.y]``
OBJECT_LINK = re.compile(r"\]\(edgeagree\.[\w.]+\)")


def _docstrings(path: Path) -> list[tuple[str, str]]:
    """``(where, docstring)`` for the module and every class and function of ``path``."""
    tree = ast.parse(path.read_text(encoding="utf-8"))
    found = []
    for node in ast.walk(tree):
        if isinstance(node, ast.Module | ast.ClassDef | ast.FunctionDef | ast.AsyncFunctionDef):
            doc = ast.get_docstring(node, clean=False)
            if doc:
                found.append((getattr(node, "name", "<module>"), doc))
    return found


FILES = sorted(SRC.rglob("*.py"))


def test_every_module_is_walked() -> None:
    assert len(FILES) > 40
    assert SRC / "simulation" / "result.py" in FILES


@pytest.mark.parametrize("path", FILES, ids=lambda p: str(p.relative_to(SRC)))
def test_no_sphinx_roles_or_rest_directives(path: Path) -> None:
    bad = [
        f"{path.relative_to(SRC)}:{where}: {kind} {m.group(0).strip()!r}"
        for where, doc in _docstrings(path)
        for kind, pattern in (
            ("role", ROLE),
            ("directive", DIRECTIVE),
            ("table", REST_TABLE),
            ("inline link to an object", OBJECT_LINK),
        )
        for m in pattern.finditer(doc)
    ]
    assert not bad, "write Markdown (see STYLE.md point 7):\n" + "\n".join(bad)


@pytest.mark.parametrize(
    ("text", "pattern"),
    [
        ("see :func:`simulate`", ROLE),
        ("a :class:`~edgeagree.graph.Digraph`", ROLE),
        ("Notes\n-----\n.. math::\n    x", DIRECTIVE),
        ("=====  =====\na      b\n=====  =====", REST_TABLE),
        ("with [`scenario_xi`](edgeagree.theory.scenario_xi)", OBJECT_LINK),
    ],
)
def test_the_patterns_catch_the_old_dialect(text: str, pattern: re.Pattern[str]) -> None:
    assert pattern.search(text)


def test_markdown_is_not_caught() -> None:
    text = "See [`simulate()`][edgeagree.simulation.runs.simulate].\n\n$$\nx = 1\n$$\n|a|b|\n|-|-|"
    assert not any(p.search(text) for p in (ROLE, DIRECTIVE, REST_TABLE, OBJECT_LINK))
