"""mkdocs hook: the figures of the tutorials and of the reproduction page, drawn at build time.

Nothing is committed: each build draws, with small settings, what the page's example script
produces (the same API calls, a shorter horizon), and adds the PNGs to the site as
``figures/<name>.png``; a tutorial shows one with ``![...](../figures/<name>.png)``. The
reproduction page's figures come from ``edgeagree reproduce --quick`` (its ``fig*.png``).
Set ``EDGEAGREE_DOCS_FIGURES`` to a folder to keep the drawn files there (e.g. to look at
them) and reuse them on the next build.
"""

from __future__ import annotations

import os
import tempfile
from collections.abc import Callable
from pathlib import Path
from typing import Any

from mkdocs.structure.files import File, Files

_DRAWN: dict[str, Callable[[Path], None]] = {}


def _figure(name: str) -> Callable[[Callable[[Path], Any]], Callable[[Path], Any]]:
    def register(draw: Callable[[Path], Any]) -> Callable[[Path], Any]:
        _DRAWN[name] = draw
        return draw

    return register


def _save(fig: Any, path: Path) -> None:
    fig.savefig(path, format="png", dpi=110, bbox_inches="tight", metadata={"Software": None})


@_figure("own-graph")
def _own_graph(path: Path) -> None:
    from edgeagree.graph import Digraph
    from edgeagree.plots import plot_graph

    edges = [("A", "B"), ("B", "C"), ("C", "D"), ("D", "E"), ("E", "A")]
    _save(plot_graph(Digraph.from_edges(edges, weights=[1.0, 0.5, 0.8, 1.2, 0.3])), path)


@_figure("own-model")
def _own_model(path: Path) -> None:
    from edgeagree.scenario import load_scenario
    from edgeagree.simulation import simulate

    sc = load_scenario("paper-logarithmic").with_overrides({"simulation.t_end": 20.0})
    _save(simulate(sc).plot("all"), path)


@_figure("choose-sigma")
def _choose_sigma(path: Path) -> None:
    from edgeagree.plots import plot_certificate
    from edgeagree.scenario import load_scenario
    from edgeagree.simulation import simulate
    from edgeagree.theory import analyze_scenario

    sc = load_scenario("paper-logarithmic").with_overrides({"simulation.t_end": 40.0})
    title = "paper-logarithmic, sigma = 1.64"
    fig = plot_certificate(simulate(sc), analyze_scenario(sc), title=title)
    _save(fig, path)


@_figure("sweep")
def _sweep(path: Path) -> None:
    from edgeagree.scenario import load_scenario
    from edgeagree.sweep import run_sweep

    sc = load_scenario("paper-uniform").with_overrides({"simulation.t_end": 20.0})
    out = path.parent / "sweep-run"
    res = run_sweep(sc, ["quantizer.delta=0.1,0.5,2"], 3, out, scheduler="synchronous",
                    resume=out.exists())  # fmt: skip
    _save(res.plot("ss_z_tail_mean", "quantizer_delta"), path)


@_figure("xarray")
def _xarray(path: Path) -> None:
    from edgeagree.scenario import load_scenario
    from edgeagree.simulation import simulate

    sc = load_scenario("paper-logarithmic").with_overrides({"simulation.t_end": 60.0})
    _save(simulate(sc).plot("norms"), path)


_REPRODUCTION = ("fig1_graph", "fig2_states", "fig3_states", "fig4_decay", "table1_error")


def _reproduction(folder: Path) -> None:
    if all((folder / f"repro-{n}.png").is_file() for n in _REPRODUCTION):
        return
    from edgeagree.reproduction import ReproduceConfig, reproduce

    out = folder / "reproduce-quick"
    reproduce(out, ReproduceConfig.quick(), force=True)
    for n in _REPRODUCTION:
        (folder / f"repro-{n}.png").write_bytes((out / f"{n}.png").read_bytes())


def draw_all(folder: Path) -> list[Path]:
    """Draw every figure missing from ``folder``; return the PNGs."""
    folder.mkdir(parents=True, exist_ok=True)
    for name, draw in _DRAWN.items():
        if not (folder / f"{name}.png").is_file():
            draw(folder / f"{name}.png")
    _reproduction(folder)
    return sorted(folder.glob("*.png"))


def on_files(files: Files, config: Any, **kwargs: Any) -> Files:
    keep = os.environ.get("EDGEAGREE_DOCS_FIGURES")
    folder = Path(keep) if keep else Path(tempfile.mkdtemp(prefix="edgeagree-docs-figures-"))
    for png in draw_all(folder):
        files.append(File.generated(config, f"figures/{png.name}", content=png.read_bytes()))
    return files
