"""Exceptions of edgeagree.

Every error the library raises on purpose derives from
[`EdgeAgreeError`][edgeagree.errors.EdgeAgreeError], and each leaf
also derives from the builtin that fits it (``ValueError``, ``MemoryError``, ...), so that code
written against the builtins keeps working. Messages name the parameter (or the dotted config
field), the expected and the actual value, and what to do next. The command line prints them in
one line and exits with status 2.

[`interrupt_in`][edgeagree.errors.interrupt_in] finds a Ctrl-C that another exception carries
(numba reports one that arrives while it boxes a compiled function's result as a
``SystemError``).
"""

from __future__ import annotations

from typing import TypeVar

__all__ = [
    "ArgumentTypeError",
    "ConfigError",
    "EdgeAgreeError",
    "GraphError",
    "NotQuasiStronglyConnectedError",
    "SimulationError",
    "Terminated",
    "TooLargeError",
    "UnknownChoiceError",
    "interrupt_in",
    "terminated_in",
]


_E = TypeVar("_E", bound=BaseException)


class EdgeAgreeError(Exception):
    """Root of every error edgeagree raises on purpose."""


class ConfigError(EdgeAgreeError, ValueError):
    """A parameter or a scenario field has a bad value.

    Parameters
    ----------
    message : str
        What is wrong, what was expected and how to fix it.
    field : str, optional
        The dotted path of the offending field (``"graph.weights[2]"``) or the parameter name.
    source : str, optional
        The file the value came from, if any.
    """

    def __init__(self, message: str, *, field: str | None = None, source: str | None = None):
        self.field = field
        self.source = source
        self.message = message
        prefix = ""
        if source:
            prefix += f"{source}: "
        if field:
            prefix += f"{field}: "
        super().__init__(prefix + message)


class ArgumentTypeError(ConfigError, TypeError):
    """A parameter got the wrong kind of object (a string where a graph is expected ...)."""


class UnknownChoiceError(ConfigError, KeyError):
    """A name is not one of the registered choices (quantizer, model, method ...)."""

    def __str__(self) -> str:  # KeyError would quote the message; keep it readable
        return str(self.args[0]) if self.args else ""


class GraphError(EdgeAgreeError, ValueError):
    """The graph is malformed: self-loop, duplicate edge, unknown node, bad weight."""


class NotQuasiStronglyConnectedError(GraphError):
    """The digraph has no directed spanning tree (no node reaches every other node)."""


class TooLargeError(EdgeAgreeError, MemoryError):
    """A dense object or an O(N^3) computation was asked for a graph too large to hold it."""


class SimulationError(EdgeAgreeError, RuntimeError):
    """A simulation could not be carried out (bad model output, failed integration)."""


class Terminated(SystemExit):
    """SIGTERM, as the command line's handler raises it (exit status ``128 + SIGTERM``), so
    that every cleanup runs (a write's temporary file, the Dask cluster).

    Attributes
    ----------
    cli_message : str or None
        What the terminated command kept, where it says (a sweep's stored chunks and the
        command that completes it); the command line prints it after "terminated".
    """

    cli_message: str | None = None


def interrupt_in(exc: BaseException) -> KeyboardInterrupt | None:
    """The `KeyboardInterrupt` in ``exc`` or in its chain of causes and contexts, if any.

    A Ctrl-C that arrives while a compiled (numba) function runs is handled by Python at the
    next bytecode it executes, which is then inside the function's return: numba calls back
    into Python (``numba.core.serialize._numba_unpickle``) to box an array it returns, the
    `KeyboardInterrupt` is raised there, and where the array is part of a returned tuple
    numba does not check for it and raises ``SystemError: CPUDispatcher(<function ...>)
    returned a result with an exception set``, with the interrupt as its cause.

    Examples
    --------
    >>> try:
    ...     try:
    ...         raise KeyboardInterrupt
    ...     except KeyboardInterrupt as ki:
    ...         raise SystemError("returned a result with an exception set") from ki
    ... except SystemError as exc:
    ...     print(type(interrupt_in(exc)).__name__, interrupt_in(ValueError()))
    KeyboardInterrupt None
    """
    return _in_chain(exc, KeyboardInterrupt)


def terminated_in(exc: BaseException) -> Terminated | None:
    """The [Terminated][edgeagree.errors.Terminated] (SIGTERM in the command line) in
    ``exc`` or its chain of causes and contexts, if any: a SIGTERM that lands in a compiled
    function's return reaches Python as numba's ``SystemError``, as a Ctrl-C does (see
    [interrupt_in][edgeagree.errors.interrupt_in])."""
    return _in_chain(exc, Terminated)


def _in_chain(exc: BaseException, kind: type[_E]) -> _E | None:
    """The first exception of type ``kind`` in ``exc``'s chain of causes and contexts."""
    todo: list[BaseException] = [exc]
    seen: set[int] = set()
    while todo:
        e = todo.pop()
        if isinstance(e, kind):
            return e
        if id(e) in seen:
            continue
        seen.add(id(e))
        todo.extend(x for x in (e.__context__, e.__cause__) if x is not None)
    return None
