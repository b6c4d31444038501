"""Named validators for the public API: each checks one kind of value and returns it.

Every validator raises [`ConfigError`][edgeagree.errors.ConfigError] whose ``field`` is the
parameter
(or the dotted scenario field) it was given, and whose message says what was expected, what
was found, and, where it is not obvious, what to do. Booleans are refused wherever a number is
meant: Python would otherwise take ``dt=True`` as ``1.0`` without a word.
"""

from __future__ import annotations

import math
from collections.abc import Sequence
from typing import Any

import numpy as np
from numpy.typing import NDArray

from .errors import ConfigError

__all__ = [
    "finite_number",
    "fraction",
    "nonnegative_int",
    "not_bool",
    "not_real",
    "one_of",
    "positive_int",
    "positive_number",
    "real_array",
    "real_scalar",
]


def not_bool(name: str, value: Any, kind: str = "a number") -> None:
    """Refuse ``True``/``False`` (and sequences holding them) where ``kind`` is meant."""
    is_bool = isinstance(value, bool | np.bool_)
    if not is_bool and isinstance(value, list | tuple | np.ndarray):
        is_bool = any(isinstance(a, bool | np.bool_) for a in np.asarray(value, object).flat)
    if is_bool:
        raise ConfigError(
            f"expected {kind}, got {value!r} (a boolean); give the value itself", field=name
        )


_NOT_REAL = (bool, np.bool_, str, bytes, complex, np.complexfloating)


def not_real(a: Any) -> str | None:
    """Why ``a`` is not a real number that numpy would convert faithfully (``"a boolean"``,
    ``"a string"``, ``"a complex number"``), or None."""
    if isinstance(a, bool | np.bool_):
        return "a boolean"
    if isinstance(a, str | bytes):
        return "a string"
    if isinstance(a, complex | np.complexfloating):
        return "a complex number"
    return None


#: What to do instead, for one value and for the entries of an array.
_FIXES = {
    "a boolean": "give the number itself",
    "a string": "write it without quotes",
    "a complex number": "give a real number",
}
_ARRAY_FIXES = {
    "a boolean": "give numbers (if 1.0 and 0.0 are meant, convert the array with .astype(float))",
    "a string": "give numbers, not text (if the text is meant, convert it with .astype(float))",
    "a complex number": "give real values (if the imaginary parts are 0, pass the array's .real)",
}


def real_scalar(name: str, value: Any, kind: str = "a number") -> Any:
    """``value`` unchanged unless it is a boolean, a string or a complex number, which are
    refused where ``kind`` is meant (``float()`` would take ``True`` and ``"0.01"``)."""
    why = not_real(value)
    if why is not None:
        item = value.item() if isinstance(value, np.generic) else value
        the = why.replace("a ", "the ", 1)
        raise ConfigError(f"expected {kind}, got {the} {item!r}; {_FIXES[why]}", field=name)
    return value


def real_array(name: str, value: Any, what: str = "real numbers") -> NDArray[np.float64]:
    """``value`` as a float64 array; booleans, strings and complex entries are refused, not
    converted (numpy would parse ``"0.3"``, count ``True`` as 1 and drop an imaginary part).

    Raises
    ------
    ConfigError
        Naming ``name``, the first offending entry and its index, or a ragged nesting.
    """
    real_scalar(name, value, f"an array of {what}")
    try:
        arr = np.asarray(value)
    except ValueError:  # numpy refuses ragged nested sequences
        raise ConfigError(
            f"expected a rectangular array of {what}, got rows of different lengths; give "
            "every row the same number of entries",
            field=name,
        ) from None
    _refuse_not_real(name, value, arr, what)
    try:
        return arr.astype(np.float64)
    except (TypeError, ValueError):
        raise ConfigError(f"expected an array of {what}, got {value!r:.60}", field=name) from None


def _refuse_not_real(name: str, value: Any, arr: NDArray[Any], what: str) -> None:
    """Refuse the first boolean, string or complex entry of ``value`` (converted: ``arr``)."""
    if not isinstance(value, np.ndarray):  # [True, 2.5] converts to floats: look at the items
        cells: NDArray[Any] | None = np.asarray(value, dtype=object)
    else:
        cells = arr if arr.dtype.kind in "bcUSO" else None
    if cells is None or not any(issubclass(t, _NOT_REAL) for t in set(map(type, cells.flat))):
        return  # the set of types is built at C speed: a million floats take milliseconds
    for n, a in enumerate(cells.flat):
        why = not_real(a)
        if why is not None:
            item = a.item() if isinstance(a, np.generic) else a
            idx = [int(i) for i in np.unravel_index(n, cells.shape)]
            raise ConfigError(
                f"expected {what}, got {why} {item!r} at index {idx}; {_ARRAY_FIXES[why]}",
                field=name,
            )


def finite_number(name: str, value: Any) -> float:
    """``value`` as a finite float (strings are refused: ``"1.0"`` is not a number)."""
    not_bool(name, value)
    if isinstance(value, str | bytes) or not isinstance(value, int | float | np.number):
        raise ConfigError(f"expected a finite number, got {value!r}", field=name)
    try:
        x = float(value)
    except OverflowError:
        x = math.inf
    if not math.isfinite(x):
        raise ConfigError(f"expected a finite number, got {value!r}", field=name)
    return x


def positive_number(name: str, value: Any) -> float:
    """``value`` as a finite float ``> 0``."""
    not_bool(name, value)
    try:
        x = finite_number(name, value)
    except ConfigError:
        x = math.nan
    if not (math.isfinite(x) and x > 0):
        raise ConfigError(f"expected a positive finite number, got {value!r}", field=name)
    return x


def _integer(name: str, value: Any, low: int, words: str) -> int:
    if isinstance(value, bool | np.bool_) or not isinstance(value, int | np.integer):
        raise ConfigError(f"expected an integer {words}, got {value!r}", field=name)
    if int(value) < low:
        raise ConfigError(f"expected an integer {words}, got {int(value)}", field=name)
    return int(value)


def positive_int(name: str, value: Any) -> int:
    """``value`` as an ``int >= 1`` (``2.5`` and ``True`` are refused, not truncated)."""
    return _integer(name, value, 1, ">= 1")


def nonnegative_int(name: str, value: Any) -> int:
    """``value`` as an ``int >= 0``."""
    return _integer(name, value, 0, ">= 0")


def fraction(name: str, value: Any) -> float:
    """``value`` as a float in ``(0, 1]``."""
    x = finite_number(name, value)
    if not 0.0 < x <= 1.0:
        raise ConfigError(f"expected a number in (0, 1], got {value!r}", field=name)
    return x


def one_of(name: str, value: Any, choices: Sequence[str], fix: str) -> str:
    """``value`` if it is one of the strings ``choices``; ``fix`` says what to write instead."""
    if not isinstance(value, str) or value not in choices:
        raise ConfigError(f"expected one of {list(choices)}, got {value!r}; {fix}", field=name)
    return value
