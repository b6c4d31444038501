"""Exceptions of edgeagree.

Every error the library raises on purpose derives from
[`EdgeAgreeError`][edgeagree.errors.EdgeAgreeError], and each leaf
also derives from the builtin that fits it (``ValueError``, ``MemoryError``, ...), so that code
written against the builtins keeps working. Messages name the parameter (or the dotted config
field), the expected and the actual value, and what to do next. The command line prints them in
one line and exits with status 2.
"""

from __future__ import annotations

__all__ = [
    "ArgumentTypeError",
    "ConfigError",
    "EdgeAgreeError",
    "GraphError",
    "NotQuasiStronglyConnectedError",
    "SimulationError",
    "TooLargeError",
    "UnknownChoiceError",
]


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
