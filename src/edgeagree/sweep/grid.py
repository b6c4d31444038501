"""The grid of a sweep: axes (a dotted numeric scenario field and its values) and their types.

An axis is written ``"quantizer.delta=0.01,0.1,1"`` or ``"protocol.sigma=1.6:2.4:5"``
(``a:b:n`` is ``numpy.linspace(a, b, n)``). A *point* is one value per axis; the grid is the
product of its axes. An axis' values are cast to the type of the field they replace (read with
[field_value][edgeagree.scenario.field_value]): integers stay integers.
"""

from __future__ import annotations

import math
from collections.abc import Mapping, Sequence
from dataclasses import dataclass
from typing import Any

import numpy as np

from ..errors import ArgumentTypeError, ConfigError
from ..scenario import Scenario, field_value

__all__ = [
    "GridAxis",
    "GridSpec",
    "find_axis",
    "grid_items",
    "parse_axis",
    "parse_values",
    "typed_axis",
]


#: The most values one axis may have; ``a:b:n`` with a larger ``n`` is refused before the
#: values are made (a sweep's ``max_runs`` bounds the whole grid later).
MAX_AXIS_VALUES = 1_000_000


@dataclass(frozen=True)
class GridAxis:
    """One grid axis: a dotted scenario field and its values.

    Attributes
    ----------
    field : str
        Dotted path, e.g. ``"quantizer.delta"``.
    values : tuple of float or int
        Distinct values, in the order given.
    """

    field: str
    values: tuple[float | int, ...]

    @property
    def dim(self) -> str:
        """Name of the axis in tables and datasets: the field with ``_`` for ``.``."""
        return self.field.replace(".", "_")


#: What the sweep functions take as a grid: ``"FIELD=VALUES"`` strings, ``(field, values)``
#: pairs, [GridAxis][edgeagree.sweep.GridAxis] objects, a mapping of fields to values, or one
#: string or axis.
GridSpec = (
    Sequence[str | tuple[str, Sequence[float]] | GridAxis]
    | Mapping[str, Sequence[float]]
    | str
    | GridAxis
)


def parse_values(text: str, field: str = "grid") -> tuple[float, ...]:
    """Parse ``"0.01,0.1,1"`` or ``"a:b:n"`` (``linspace(a, b, n)``) into floats.

    Examples
    --------
    >>> parse_values("1.6:2.4:5")
    (1.6, 1.8, 2.0, 2.2, 2.4)
    >>> parse_values("0.01, 0.1,1")
    (0.01, 0.1, 1.0)
    """
    text = text.strip()
    try:
        if ":" in text:
            a, b, n = text.split(":")
            count = int(n)
            if count < 1:
                raise ValueError
            if count > MAX_AXIS_VALUES:
                raise ConfigError(
                    f"'{text}' asks for {count} values, more than the {MAX_AXIS_VALUES} an axis "
                    "may have; use fewer points (start:stop:count with a smaller count)",
                    field=field,
                )
            vals = np.linspace(float(a), float(b), count)
            out = tuple(round(float(v), 12) for v in vals)
        else:
            out = tuple(float(v) for v in text.split(",") if v.strip())
    except ConfigError:
        raise
    except ValueError:
        raise ConfigError(
            f"expected comma-separated numbers or 'start:stop:count', got {text!r}", field=field
        ) from None
    return _check_values(out, field)


def _check_values(values: tuple[float, ...], field: str) -> tuple[float, ...]:
    if not values:
        raise ConfigError("the grid axis has no values; give at least one", field=field)
    if not all(math.isfinite(v) for v in values):
        raise ConfigError(f"expected finite numbers, got {list(values)}", field=field)
    if len(set(values)) != len(values):
        raise ConfigError(f"values must be distinct, got {list(values)}", field=field)
    return values


def parse_axis(spec: str | tuple[str, Sequence[float]] | GridAxis) -> GridAxis:
    """Parse ``"field=values"`` (or ``(field, values)``) into a
    [GridAxis][edgeagree.sweep.GridAxis].

    Examples
    --------
    >>> parse_axis("quantizer.delta=0.01,0.1,1")
    GridAxis(field='quantizer.delta', values=(0.01, 0.1, 1.0))
    """
    if isinstance(spec, GridAxis):
        return spec
    if isinstance(spec, str):
        name, sep, text = spec.partition("=")
        if not sep or not name.strip():
            raise ConfigError(
                f"expected FIELD=VALUES such as 'quantizer.delta=0.01,0.1,1', got {spec!r}",
                field="grid",
            )
        return GridAxis(name.strip(), parse_values(text, name.strip()))
    if not (isinstance(spec, tuple | list) and len(spec) == 2 and isinstance(spec[0], str)):
        raise ArgumentTypeError(
            f"expected a 'FIELD=VALUES' string, a (field, values) pair or a GridAxis, got "
            f"{type(spec).__name__} {spec!r:.60}",
            field="grid",
        )
    name, values = spec
    try:
        if isinstance(values, str | bytes):
            raise TypeError
        vals = tuple(float(v) for v in np.atleast_1d(np.asarray(values, dtype=float)))
    except (TypeError, ValueError):
        raise ArgumentTypeError(
            f"expected a sequence of numbers, got {type(values).__name__} {values!r:.60}",
            field=name,
        ) from None
    return GridAxis(str(name), _check_values(vals, str(name)))


def grid_items(grid: Any) -> list[Any]:
    """The axes of ``grid``: a single ``"field=values"`` string,
    [GridAxis][edgeagree.sweep.GridAxis] or ``(field, values)`` pair is one axis (not a
    sequence of characters or of two items)."""
    if isinstance(grid, Mapping):
        return list(grid.items())
    if isinstance(grid, str | GridAxis):
        return [grid]
    if (
        isinstance(grid, tuple)
        and len(grid) == 2
        and isinstance(grid[0], str)
        and "=" not in grid[0]
        and not isinstance(grid[1], str)
    ):
        return [grid]
    if not isinstance(grid, Sequence) or isinstance(grid, bytes):
        raise ArgumentTypeError(
            f"expected a sequence of axes ('FIELD=VALUES' strings, (field, values) pairs or "
            f"GridAxis), a mapping of fields to values, or one axis; got {type(grid).__name__} "
            f"{grid!r:.60}",
            field="grid",
        )
    return list(grid)


def typed_axis(sc: Scenario, axis: GridAxis) -> GridAxis:
    """Check that ``axis.field`` is a numeric field of ``sc``; cast the values to its type.

    Raises
    ------
    ConfigError
        An unknown field (the message lists the valid ones), a field that is not a number, or
        non-integer values for an integer field.
    """
    try:
        current = field_value(sc, axis.field)
    except ConfigError as exc:
        raise ConfigError(f"unknown grid field: {exc.message}", field=axis.field) from None
    if isinstance(current, bool) or not isinstance(current, int | float | type(None)):
        raise ConfigError(
            f"grid axes must be numeric fields; {axis.field!r} holds "
            f"{type(current).__name__} {current!r}",
            field=axis.field,
        )
    if isinstance(current, int):
        if not all(float(v).is_integer() for v in axis.values):
            raise ConfigError(
                f"{axis.field!r} is an integer field; got non-integer values {list(axis.values)}",
                field=axis.field,
            )
        return GridAxis(axis.field, tuple(int(v) for v in axis.values))
    return GridAxis(axis.field, tuple(float(v) for v in axis.values))


def find_axis(
    axes: Sequence[GridAxis], name: str | None, field: str = "plot_axis"
) -> GridAxis | None:
    """The axis named ``name`` (its dotted field or its ``dim``); the first axis for ``None``,
    and ``None`` when there are no axes.

    Raises
    ------
    ConfigError
        If no axis has that name; the message lists the grid's fields.
    """
    if name is None:
        return axes[0] if axes else None
    for a in axes:
        if name in (a.field, a.dim):
            return a
    raise ConfigError(
        f"expected one of the grid fields {[a.field for a in axes]}, got {name!r}", field=field
    )
