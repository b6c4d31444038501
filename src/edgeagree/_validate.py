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

from .errors import ConfigError

__all__ = [
    "finite_number",
    "fraction",
    "nonnegative_int",
    "not_bool",
    "one_of",
    "positive_int",
    "positive_number",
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
