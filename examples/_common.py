"""Helpers shared by the example scripts: the ``--out`` folder and a result line.

Every example writes only into the folder given with ``--out`` (a fresh temporary folder when
omitted), never into the repository, and ends each finding with a ``RESULT key=value`` line
that ``tests/test_examples.py`` checks.
"""

from __future__ import annotations

import argparse
import tempfile
from pathlib import Path
from typing import Any


def out_dir(description: str) -> Path:
    """Parse ``--out DIR`` and return the folder, created (a temporary one by default)."""
    parser = argparse.ArgumentParser(description=description)
    parser.add_argument("--out", type=Path, default=None, help="folder for the files written")
    args = parser.parse_args()
    out = args.out if args.out is not None else Path(tempfile.mkdtemp(prefix="edgeagree-"))
    out.mkdir(parents=True, exist_ok=True)
    return out


def result(key: str, value: Any) -> None:
    """Print one ``RESULT key=value`` line (floats with 6 significant digits)."""
    text = f"{value:.6g}" if isinstance(value, float) else str(value)
    print(f"RESULT {key}={text}")
