"""The command group and what every command shares: the scenario argument, consoles,
strict JSON on stdout, number formatting, output-file checks, ``--set`` parsing."""

from __future__ import annotations

import contextlib
import os
import sys
from collections.abc import Iterator, Sequence
from pathlib import Path
from typing import Any

import click
from rich.console import Console

from .. import __version__
from .._files import dump_json
from ..errors import EdgeAgreeError
from ..scenario import BUILTIN_SCENARIOS, Scenario, as_scenario

__all__ = [
    "SCENARIO_HELP",
    "check_output_file",
    "cli",
    "console",
    "fmt",
    "fmt_num",
    "load",
    "naming",
    "parse_settings",
    "print_json",
]

SCENARIO_HELP = "A scenario TOML file, or a built-in name: " + ", ".join(BUILTIN_SCENARIOS) + "."


def console(err: bool = False) -> Console:
    """A rich console on stdout (or stderr) that does not truncate tables in a pipe."""
    stream = sys.stderr if err else sys.stdout
    # rich assumes 80 columns when the output is not a terminal (a pipe, a file, CI): tables
    # would then truncate their cells; use the COLUMNS of the environment or 120.
    width = None if stream.isatty() else int(os.environ.get("COLUMNS", "120"))
    return Console(stderr=err, highlight=False, soft_wrap=False, width=width)


def load(scenario: str) -> Scenario:
    """The scenario named on the command line (a file or a built-in name)."""
    return as_scenario(scenario)


@contextlib.contextmanager
def naming(sc: Scenario) -> Iterator[None]:
    """Errors raised while working on ``sc`` name its file (the library's name the field)."""
    try:
        yield
    except EdgeAgreeError as exc:
        if not sc.source or str(exc).startswith(sc.source):
            raise
        raise type(exc)(f"{sc.source}: {exc}") from None


def print_json(data: Any) -> None:
    """Strict JSON on stdout: NaN and inf become null (JSON has neither)."""
    click.echo(dump_json(data))


@click.group(context_settings={"help_option_names": ["-h", "--help"], "max_content_width": 100})
@click.version_option(__version__, prog_name="edgeagree")
def cli() -> None:
    """Edge agreement of multi-agent systems with quantized measurements.

    Implements Zeng, Wang and Zheng, "Edge Agreement of Multi-agent System with Quantized
    Measurements via the Directed Edge Laplacian": the edge-space algebra of a digraph, the
    certificate of Theorem 1 (with the corrections listed on the errata page of the
    documentation, https://edgeagree.readthedocs.io/errata/), fast simulations, sweeps, and
    the reproduction of the paper's Sec. 4.

    Shell completion (bash, zsh, fish): eval "$(_EDGEAGREE_COMPLETE=bash_source edgeagree)".
    """


def fmt(v: Any) -> str:
    """A value as the tables print it (``-`` for none, 6 significant digits)."""
    if v is None:
        return "-"
    if isinstance(v, bool):
        return "yes" if v else "[red]NO[/red]"
    if isinstance(v, float):
        return f"{v:.6g}"
    if isinstance(v, list | tuple):
        return "(" + ", ".join(fmt(x) for x in v) + ")"
    return str(v)


def fmt_num(x: float) -> str:
    """A number, or ``-`` for NaN."""
    return "-" if x != x else f"{x:.6g}"


def check_output_file(out: str, suffix: str, force: bool = False) -> None:
    """Refuse an output path that cannot be written, naming the option and the fix."""
    from ..errors import ConfigError

    path = Path(out)
    if path.suffix != suffix:
        raise ConfigError(f"expected a file name ending in {suffix}, got {out!r}", field="--out")
    if path.is_dir():
        raise ConfigError(f"{out!r} is a folder; give a file name", field="--out")
    if path.exists() and not force:
        raise ConfigError(f"{out!r} exists; pass --force to replace it", field="--out")
    parent = path.parent if str(path.parent) else Path(".")
    if not parent.is_dir():
        raise ConfigError(f"folder {str(parent)!r} does not exist; create it first", field="--out")
    if not os.access(parent, os.W_OK):
        raise ConfigError(f"folder {str(parent)!r} is not writable", field="--out")
    _probe_write(path)


def _probe_write(path: Path) -> None:
    """Create and remove the write's temporary file: ``os.access`` says yes to root in
    ``/proc``, where the write fails only after the run."""
    from .._files import temporary_sibling
    from ..errors import ConfigError

    tmp = temporary_sibling(path)
    try:
        tmp.open("xb").close()
        tmp.unlink()
    except OSError as exc:
        reason = exc.strerror or str(exc)
        raise ConfigError(
            f"{str(path)!r} cannot be written ({reason}); choose a folder you can write to",
            field="--out",
        ) from None


def parse_settings(settings: Sequence[str]) -> dict[str, Any]:
    """``["simulation.t_end=50", "quantizer.kind='none'"]`` -> overrides, values read as TOML
    (a bare word that is not TOML is taken as a string)."""
    import tomllib

    from ..errors import ConfigError

    out: dict[str, Any] = {}
    for item in settings:
        field, sep, text = item.partition("=")
        if not sep or not field.strip() or not text.strip():
            raise ConfigError(f"expected FIELD=VALUE, got {item!r}", field="--set")
        try:
            value = tomllib.loads(f"v = {text.strip()}")["v"]
        except tomllib.TOMLDecodeError:
            value = text.strip()
        out[field.strip()] = value
    return out
