"""The package map: every name of ``edgeagree.__all__`` resolves, core names eagerly."""

from __future__ import annotations

import subprocess
import sys

import pytest

import edgeagree


@pytest.mark.parametrize("name", edgeagree.__all__)
def test_public_name_resolves(name: str) -> None:
    assert getattr(edgeagree, name) is not None


def test_unknown_name() -> None:
    with pytest.raises(AttributeError, match="has no attribute 'nope'"):
        edgeagree.nope  # noqa: B018


def test_import_is_light() -> None:
    code = (
        "import sys, edgeagree; heavy = [m for m in ('numba', 'dask', 'matplotlib', "
        "'xarray') if m in sys.modules]; print(heavy)"
    )
    out = subprocess.run(
        [sys.executable, "-c", code], capture_output=True, text=True, check=True
    ).stdout.strip()
    assert out == "[]"


def test_lazy_names_are_the_module_objects() -> None:
    from edgeagree import theory

    assert edgeagree.analyze is theory.analyze
    assert "analyze" in dir(edgeagree)
