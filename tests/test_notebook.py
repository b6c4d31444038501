"""The example notebook runs top to bottom and shows what it promises (issue #16).

``examples/06_notebook.ipynb`` is executed with nbclient in a fresh kernel; its outputs must
hold the compact tables of ``_repr_html_`` (not a dataset dump) and the figures as PNG.
"""

from __future__ import annotations

from pathlib import Path

import pytest

nbformat = pytest.importorskip("nbformat", reason="the test extra installs nbformat")
nbclient = pytest.importorskip("nbclient", reason="the test extra installs nbclient")
pytest.importorskip("ipykernel", reason="the test extra installs ipykernel")

NOTEBOOK = Path(__file__).resolve().parents[1] / "examples" / "06_notebook.ipynb"


def test_notebook_executes_and_shows_tables_and_figures(
    tmp_path: Path, monkeypatch: pytest.MonkeyPatch
) -> None:
    nb = nbformat.read(NOTEBOOK, as_version=4)
    assert not any(c.get("outputs") for c in nb.cells if c.cell_type == "code"), "commit it clean"
    monkeypatch.setenv("PYDEVD_DISABLE_FILE_VALIDATION", "1")  # the kernel's debugger note
    nbclient.NotebookClient(nb, timeout=300, kernel_name="python3", resources={
        "metadata": {"path": str(tmp_path)}}).execute()  # fmt: skip
    outputs = [o for c in nb.cells if c.cell_type == "code" for o in c.outputs]
    assert not [o for o in outputs if o.output_type == "error"]
    html = [o.data["text/html"] for o in outputs if "text/html" in o.get("data", {})]
    assert [h.split("<b>")[1].split("</b>")[0] for h in html] == [
        "EdgeSpace",
        "TheoremAnalysis",
        "SimulationResult",
    ]
    assert all(len(h) < 3000 for h in html)
    pngs = [o for o in outputs if "image/png" in o.get("data", {})]
    assert len(pngs) == 2  # res.plot() and plot_certificate()
    last = nb.cells[-1].outputs[0].data["text/plain"]
    assert float(last) > 0
