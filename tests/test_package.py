"""The package map: every name of ``edgeagree.__all__`` resolves, core names eagerly."""

from __future__ import annotations

import json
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


# ------------------------------------------------------------------ cold start (issue 15)
#: What no command needs at import: the optimisers, figures and the cluster.
NEVER_AT_START = ("cvxpy", "matplotlib", "distributed")
#: What ``import edgeagree`` and ``--help`` do not need either.
NOT_FOR_HELP = (
    *NEVER_AT_START, "numba", "dask", "xarray", "pandas", "networkx", "scipy.sparse",
    "scipy.linalg", "scipy.optimize", "scipy.integrate",
)  # fmt: skip


def modules_after(code: str, wanted: tuple[str, ...]) -> list[str]:
    """Run ``code`` in a fresh interpreter; which of ``wanted`` it imported."""
    found = f"[m for m in {wanted!r} if m in sys.modules]"
    probe = f"{code}\nimport json, sys\nprint(json.dumps({found}))"
    out = subprocess.run(
        [sys.executable, "-c", probe], capture_output=True, text=True, check=True
    ).stdout.strip()
    return json.loads(out.splitlines()[-1])


def test_import_and_help_import_no_optimiser_figure_cluster_or_kernel() -> None:
    assert modules_after("import edgeagree", NOT_FOR_HELP) == []
    code = (
        "from edgeagree.cli import main\ntry:\n    main(['--help'])\nexcept SystemExit:\n    pass"
    )
    assert modules_after(code, NOT_FOR_HELP) == []


def test_graph_command_imports_no_kernel_dataset_or_cluster() -> None:
    code = "from edgeagree.cli import main; assert main(['graph', 'paper-uniform']) == 0"
    assert modules_after(code, (*NEVER_AT_START, "numba", "xarray", "networkx")) == []


def test_simulate_command_imports_only_what_a_fixed_step_run_needs(tmp_path) -> None:
    out = tmp_path / "r.nc"
    code = (
        "from edgeagree.cli import main\n"
        f"assert main(['simulate', 'paper-uniform', '--t-end', '0.5', '--out', {str(out)!r}, "
        "'--no-progress']) == 0"
    )
    unneeded = (
        *NEVER_AT_START, "networkx", "scipy.optimize", "scipy.integrate", "scipy.sparse",
        "dask.array",
    )  # fmt: skip
    assert modules_after(code, unneeded) == []
    assert out.is_file()


def test_dask_arrays_are_still_seen_after_a_run_without_dask() -> None:
    # the stand-in for xarray's record of dask answers "no Dask array type" only while
    # dask.array is not imported; then xarray's own record (and a masked Dask array is
    # filled as xarray fills it)
    code = (
        "import numpy as np, xarray as xr\n"
        "from xarray.namedarray.pycompat import array_type\n"
        "from edgeagree.simulation import simulate\n"
        "ds = simulate('paper-uniform', t_end=0.1).ds\n"
        "assert array_type('dask') == () and 'dask.array' not in __import__('sys').modules\n"
        "import dask.array as da\n"
        "assert array_type('dask') == (da.Array,)\n"
        "m = da.ma.masked_array(da.arange(3.0), mask=[False, True, False])\n"
        "v = xr.Variable(('x',), m)\n"
        "assert v.chunks is not None and np.isnan(v.values[1]) and v.values[2] == 2.0\n"
        "assert xr.Dataset({'a': ds['x'].chunk()}).chunks"
    )
    assert modules_after(code, ("dask.array",)) == ["dask.array"]


def test_the_event_engine_is_found_on_first_use() -> None:
    code = (
        "from edgeagree.simulation import engine_for, method_names\n"
        "assert 'events' in method_names() and engine_for('events').name == 'events'\n"
        "from edgeagree.simulation import EventEngine\n"
        "assert isinstance(engine_for('events'), EventEngine)"
    )
    assert modules_after(code, ("scipy.integrate",)) == ["scipy.integrate"]
