"""Reproduce Sec. 4 of the paper end to end: ``edgeagree reproduce``.

[reproduce][edgeagree.reproduction.reproduce] regenerates, from nothing but the package, every
result of the paper's simulation section next to what the paper printed
([edgeagree.paper][edgeagree.paper]), with the corrections of
[the errata](https://edgeagree.readthedocs.io/errata/), into one
folder. The modules, in the order they build on each other:

* [config][edgeagree.reproduction.config]: the settings,
  [ReproduceConfig][edgeagree.reproduction.ReproduceConfig];
* [steps][edgeagree.reproduction.steps] and [trends][edgeagree.reproduction.trends]: the
  computation, [compute_summary][edgeagree.reproduction.compute_summary] (no files, no
  figures);
* [document][edgeagree.reproduction.document]: a block document rendered to Markdown and
  self-contained HTML;
* [text][edgeagree.reproduction.text]: the report's wording,
  [build_report][edgeagree.reproduction.build_report];
* [outputs][edgeagree.reproduction.outputs]: the files, written atomically, and the figures
  through [edgeagree.plots][edgeagree.plots] (imported only when they are drawn).

Examples
--------
>>> from edgeagree.reproduction import ReproduceConfig
>>> ReproduceConfig.quick().runs
8
"""

from __future__ import annotations

from .config import ReproduceConfig
from .outputs import check_output_folder, reproduce
from .steps import compute_summary
from .text import build_report

__all__ = ["ReproduceConfig", "build_report", "check_output_folder", "compute_summary", "reproduce"]
