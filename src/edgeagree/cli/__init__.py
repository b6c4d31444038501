"""The ``edgeagree`` command line: a thin shell over the Python API (parse, call, print).

Every subcommand reads a scenario (a TOML file or a built-in name such as ``paper-uniform``).
Bad input never ends in a traceback: any [`EdgeAgreeError`][edgeagree.errors.EdgeAgreeError] (and an
unreadable or unwritable file) is printed as one line on stderr and the exit status is 2.

One module per command (`graph`, `simulate`, `theory` for ``analyze`` and ``design``, `sweep`,
`reproduce`), each registered on the group of `app`, which holds what they share.
"""

from __future__ import annotations

from collections.abc import Sequence
from typing import Any

import click

from ..errors import EdgeAgreeError, Terminated, interrupt_in, terminated_in
from . import graph, reproduce, simulate, sweep, theory
from .app import cli

__all__ = ["cli", "main"]

#: The command modules, imported for the commands they register on the group.
COMMANDS = (graph, reproduce, simulate, sweep, theory)


#: click >= 8.2 raises it (a UsageError whose message is the help) for a bare group.
_NO_ARGS_IS_HELP: Any = getattr(click.exceptions, "NoArgsIsHelpError", ())


def _terminated(signum: int, frame: Any) -> None:
    """SIGTERM becomes an exception (`Terminated`, a `SystemExit`), so that the cleanup of
    every write (``except BaseException``: remove the temporary file) and of the Dask cluster
    runs."""
    raise Terminated(128 + signum)


def main(argv: Sequence[str] | None = None) -> int:
    """Run the command line; bad input gives one line on stderr and exit status 2.

    Ctrl-C (SIGINT) ends with status 130 and SIGTERM with 143, both after the cleanup: an
    interrupted write leaves the old file as it was and no temporary file. An error that
    carries a Ctrl-C in its causes (numba's ``SystemError`` for one that lands in a compiled
    kernel's return, see [interrupt_in][edgeagree.errors.interrupt_in]) is an interruption too.
    """
    import signal
    import threading

    main_thread = threading.current_thread() is threading.main_thread()
    previous = signal.signal(signal.SIGTERM, _terminated) if main_thread else None
    try:
        return _run(argv)
    finally:
        if main_thread:
            signal.signal(signal.SIGTERM, previous)


def _run(argv: Sequence[str] | None) -> int:
    import signal

    try:
        status = cli.main(
            args=list(argv) if argv is not None else None,
            prog_name="edgeagree",
            standalone_mode=False,
        )  # a command's click.exceptions.Exit(n) comes back as n (--check)
    except click.exceptions.Abort as exc:  # click's KeyboardInterrupt
        _stopped("interrupted", interrupt_in(exc))
        return 130
    except SystemExit as exc:
        if exc.code == 128 + signal.SIGTERM:
            _stopped("terminated", exc)
        raise
    except click.exceptions.Exit as exc:
        return int(exc.exit_code)
    except click.UsageError as exc:  # click's own three lines (Usage, Try, Error) become one
        if isinstance(exc, _NO_ARGS_IS_HELP):  # a bare `edgeagree` prints the help, as before
            exc.show()
            return exc.exit_code
        cmd = exc.ctx.command_path if exc.ctx is not None else "edgeagree"
        click.echo(
            f"edgeagree: error: {_one_line(exc.format_message())} (see {cmd} --help)", err=True
        )
        return 2
    except click.ClickException as exc:
        exc.show()
        return exc.exit_code
    except Exception as exc:
        term = terminated_in(exc)  # a SIGTERM that another error carries (numba's)
        if term is not None:
            _stopped("terminated", term)
            return 128 + signal.SIGTERM
        ki = interrupt_in(exc)  # a Ctrl-C that another error carries
        if ki is not None:
            _stopped("interrupted", ki)
            return 130
        if not isinstance(exc, EdgeAgreeError | OSError):
            raise
        click.echo(f"edgeagree: error: {_one_line(exc)}", err=True)
        return 2
    return status if isinstance(status, int) else 0


def _stopped(how: str, signal_exc: BaseException | None) -> None:
    """Say how the command stopped, and what it kept (a sweep's stored chunks) where the
    exception of the signal says (its ``cli_message``)."""
    click.echo(f"edgeagree: {how}", err=True)
    kept = getattr(signal_exc, "cli_message", None)
    if kept:
        click.echo(f"edgeagree: {kept}", err=True)


def _one_line(exc: BaseException | str) -> str:
    return " ".join(str(exc).split())
