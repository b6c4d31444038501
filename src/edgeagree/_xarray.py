"""xarray without ``dask.array`` until something uses Dask (the cold start of a command).

xarray asks for Dask's array type whenever it wraps data in a ``Variable`` without its fast
path (``xarray.namedarray.pycompat.array_type("dask")``, in ``as_compatible_data``): the
netCDF writer's string coder does so for every variable it writes. The answer is cached per
process, and computing it imports ``dask.array`` (0.4-1.7 s, most of what ``edgeagree
simulate`` spends outside the run) even where no dataset holds a Dask array.

No object can be a Dask array before ``dask.array`` is imported, so until then the array type
is answered with ``()`` (the isinstance check is False, as the real type would make it); the
first question after ``dask.array`` is imported (a sweep's Dask-backed dataset), or any other
question (the version), builds xarray's own record in its place. Where xarray's private cache
is not the one known here, nothing is changed.
"""

from __future__ import annotations

import sys
from typing import Any

__all__ = ["defer_dask_array"]


class _DaskRecord:
    """Stands in for xarray's ``DuckArrayModule("dask")`` while ``dask.array`` is not imported."""

    def __init__(self, pycompat: Any) -> None:
        self._pycompat = pycompat

    def __getattr__(self, name: str) -> Any:
        if name == "type" and "dask.array" not in sys.modules:
            return ()
        real = self._pycompat.DuckArrayModule("dask")
        self._pycompat._cached_duck_array_modules["dask"] = real
        return getattr(real, name)


def defer_dask_array() -> bool:
    """Install the stand-in (once, before xarray has asked); True where it is in place."""
    from xarray.namedarray import pycompat

    cache = getattr(pycompat, "_cached_duck_array_modules", None)
    if not callable(getattr(pycompat, "DuckArrayModule", None)) or not isinstance(cache, dict):
        return False
    record = cache.setdefault("dask", _DaskRecord(pycompat))
    return isinstance(record, _DaskRecord)
