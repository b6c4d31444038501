"""mkdocs hook: the example notebook ``examples/06_notebook.ipynb`` as the page
``tutorials/notebook``, executed when the site is built (the notebook is committed clean).

The notebook is run with nbclient in a fresh kernel and exported to Markdown by nbconvert:
its cells become code blocks, its tables (``_repr_html_``) raw HTML and its figures PNG files
next to the page. The page then goes through the same Markdown as every other page, so its
math is MathML (``hooks/mathml.py``) and it loads nothing from the network.
"""

from __future__ import annotations

import tempfile
from pathlib import Path
from typing import Any

from mkdocs.plugins import event_priority
from mkdocs.structure.files import File, Files

NOTEBOOK = Path(__file__).resolve().parents[1] / "examples" / "06_notebook.ipynb"
PAGE = "tutorials/notebook.md"


def render(notebook: Path = NOTEBOOK) -> tuple[str, dict[str, bytes]]:
    """The executed notebook as Markdown, and its figures by file name (``notebook_files/``)."""
    import nbformat
    from nbclient import NotebookClient
    from nbconvert import MarkdownExporter

    nb = nbformat.read(notebook, as_version=4)
    with tempfile.TemporaryDirectory(prefix="edgeagree-notebook-") as cwd:
        NotebookClient(nb, timeout=300, resources={"metadata": {"path": cwd}}).execute()
    body, resources = MarkdownExporter().from_notebook_node(
        nb, resources={"output_files_dir": "notebook_files"}
    )
    note = (
        "\n\n*This page is the notebook "
        "[`examples/06_notebook.ipynb`](https://github.com/edgeagree/edgeagree/blob/main/examples/06_notebook.ipynb),"
        " executed when the site is built.*\n"
    )
    return body + note, dict(resources.get("outputs", {}))


@event_priority(100)
def on_files(files: Files, config: Any, **kwargs: Any) -> Files:
    body, outputs = render()
    files.append(File.generated(config, PAGE, content=body))
    for name, data in outputs.items():
        files.append(File.generated(config, f"tutorials/{name}", content=data))
    return files
