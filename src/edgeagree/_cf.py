"""CF-1.10 metadata for the package's netCDF files (a simulation result, a sweep's results.nc).

One place writes what the CF conventions ask of a file: the global attributes ``Conventions``,
``title``, ``history``, ``source`` and ``references``; ``long_name`` on every variable and
coordinate and ``units`` on every numeric one (``"1"`` where a quantity is dimensionless); the
time coordinate with ``standard_name = "time"`` and ``axis = "T"``. Text variables (``status``,
labels) carry a ``long_name`` only: CF gives strings no units.
"""

from __future__ import annotations

from typing import Any

__all__ = ["CONVENTIONS", "DOCS_URL", "add_cf_attrs"]

CONVENTIONS = "CF-1.10"
#: The documentation site (``site_url`` of mkdocs.yml); files and messages cite pages under it.
DOCS_URL = "https://edgeagree.readthedocs.io/"
_REFERENCE = (
    "Zeng, Wang, Zheng: edge agreement of multi-agent systems with quantized measurements "
    "via the directed edge Laplacian; errata: " + DOCS_URL + "errata/"
)


#: The dtype kinds of ``np.issubdtype(dtype, np.number)`` (timedelta included) and bool.
_NUMERIC_KINDS = "biufcm"


def add_cf_attrs(ds: Any, title: str, history: str) -> Any:
    """``ds`` (an ``xarray.Dataset``) with the CF attributes of the module docstring, in place.

    A variable that has no ``long_name`` gets its name; a numeric one without ``units`` gets
    ``"1"``. ``history`` is one line saying what made the file (no date: the files of a run are
    reproducible byte for byte).
    """
    from . import __version__

    for name, var in ds.variables.items():
        var.attrs.setdefault("long_name", str(name).replace("_", " "))
        if var.dtype.kind in _NUMERIC_KINDS:
            var.attrs.setdefault("units", "1")
    if "time" in ds.variables:
        ds.variables["time"].attrs.update(standard_name="time", axis="T", units="s")
    ds.attrs.update(
        Conventions=CONVENTIONS,
        title=title,
        history=history,
        source=f"edgeagree {__version__} ({DOCS_URL})",
        references=_REFERENCE,
    )
    return ds
