"""Input checks with one wording.

Every check that a user's value can fail goes through this module, so that every
message reads the same way: the name, the bad value, and what is accepted::

    v_max = -1.0 is not accepted; accepted: a number > 0 [m/s]

The functions return the value converted to what the caller stores (a float, an
int, a tuple) and raise the error class the caller names (``ParameterError`` by
default, ``ConfigError`` for scenario and file settings).
"""

from __future__ import annotations

import math
import numbers
from collections.abc import Iterable
from typing import Any

import numpy as np

from .errors import MmqpError, ParameterError

__all__ = [
    "accepted_number",
    "check_choice",
    "check_flag",
    "check_integer",
    "check_number",
    "check_string",
    "one_of",
    "reject",
    "show",
]


def reject(
    name: str,
    value: Any,
    accepted: str,
    *,
    error: type[MmqpError] = ParameterError,
    where: str = "",
) -> MmqpError:
    """Return (not raise) the error for a value that is not accepted.

    Args:
        name: What the value sets (a field, key or flag name).
        value: The bad value, shown with ``repr``.
        accepted: What is accepted, e.g. ``"a number > 0 [m/s]"``.
        error: The exception class to build.
        where: A prefix naming the place (``"file.toml:3: [speed] "``).

    Returns:
        The exception, for the caller to raise.
    """
    return error(f"{where}{name} = {show(value)} is not accepted; accepted: {accepted}")


def show(value: Any) -> str:
    """Return ``value`` as a message shows it: ``repr``, but NumPy values plainly.

    ``np.float64(0.5)`` reads ``0.5``, an array reads as a list, a NumPy integer
    or boolean as the Python one, so no message carries NumPy's type names.
    """
    if isinstance(value, np.ndarray):
        return repr(value.tolist())
    if isinstance(value, np.generic):
        return repr(value.item())
    if isinstance(value, (list, tuple)):
        parts = [show(v) for v in value]
        if isinstance(value, tuple):
            return "(" + ", ".join(parts) + ("," if len(parts) == 1 else "") + ")"
        return "[" + ", ".join(parts) + "]"
    return repr(value)


def one_of(options: Iterable[Any]) -> str:
    """Return ``"one of a, b, c"`` for a list of options."""
    return "one of " + ", ".join(str(o) for o in options)


def accepted_number(
    low: float | None = None,
    high: float | None = None,
    *,
    low_open: bool = False,
    high_open: bool = False,
    unit: str = "",
    integer: bool = False,
) -> str:
    """Return the words for a range: ``"a number > 0 [m/s]"``, ``"a number in (0, 1)"``.

    Args:
        low: Lower bound, or None for none.
        high: Upper bound, or None for none.
        low_open: The lower bound itself is excluded.
        high_open: The upper bound itself is excluded.
        unit: Unit text, e.g. ``"m/s"`` (shown in brackets).
        integer: Say "an integer" instead of "a number".
    """
    noun = "an integer" if integer else "a number"
    if low is not None and high is not None:
        text = (
            f"{noun} in {'(' if low_open else '['}{_g(low)}, {_g(high)}{')' if high_open else ']'}"
        )
    elif low is not None:
        text = f"{noun} {'>' if low_open else '>='} {_g(low)}"
    elif high is not None:
        text = f"{noun} {'<' if high_open else '<='} {_g(high)}"
    else:
        text = f"a finite {noun[2:].lstrip()}" if not integer else noun
    return f"{text} [{unit}]" if unit else text


def _g(x: float) -> str:
    return f"{x:g}"


def check_number(
    name: str,
    value: Any,
    low: float | None = None,
    high: float | None = None,
    *,
    low_open: bool = False,
    high_open: bool = False,
    unit: str = "",
    error: type[MmqpError] = ParameterError,
    where: str = "",
) -> float:
    """Return ``value`` as a float if it is a finite real number within the range.

    Raises:
        MmqpError: (of class ``error``) a non-number, a boolean, NaN, ±inf, or a
            value outside the range.
    """
    accepted = accepted_number(low, high, low_open=low_open, high_open=high_open, unit=unit)
    if isinstance(value, bool) or not isinstance(value, numbers.Real):
        raise reject(name, value, accepted, error=error, where=where)
    x = float(value)
    if not math.isfinite(x):
        raise reject(name, value, accepted, error=error, where=where)
    if low is not None and (x < low or (low_open and x == low)):
        raise reject(name, value, accepted, error=error, where=where)
    if high is not None and (x > high or (high_open and x == high)):
        raise reject(name, value, accepted, error=error, where=where)
    return x


def check_integer(
    name: str,
    value: Any,
    low: int | None = None,
    high: int | None = None,
    *,
    error: type[MmqpError] = ParameterError,
    where: str = "",
) -> int:
    """Return ``value`` as an int if it is an integer (not a boolean) within [low, high].

    Raises:
        MmqpError: (of class ``error``) a non-integer or a value outside the range.
    """
    accepted = accepted_number(low, high, integer=True)
    if isinstance(value, bool) or not isinstance(value, numbers.Integral):
        raise reject(name, value, accepted, error=error, where=where)
    number = int(value)  # exact for an Integral; typeshed's Integral has no comparisons
    if (low is not None and number < low) or (high is not None and number > high):
        raise reject(name, value, accepted, error=error, where=where)
    return number


def check_flag(
    name: str, value: Any, *, error: type[MmqpError] = ParameterError, where: str = ""
) -> bool:
    """Return ``value`` if it is a boolean.

    Raises:
        MmqpError: (of class ``error``) anything but True or False.
    """
    if not isinstance(value, bool):
        raise reject(name, value, "true or false", error=error, where=where)
    return value


def check_string(
    name: str,
    value: Any,
    accepted: str = "a non-empty string",
    *,
    error: type[MmqpError] = ParameterError,
    where: str = "",
) -> str:
    """Return ``value`` if it is a non-empty string.

    Raises:
        MmqpError: (of class ``error``) a non-string or an empty one.
    """
    if not isinstance(value, str) or not value:
        raise reject(name, value, accepted, error=error, where=where)
    return value


def check_choice(
    name: str,
    value: Any,
    options: Iterable[Any],
    *,
    error: type[MmqpError] = ParameterError,
    where: str = "",
) -> Any:
    """Return ``value`` if it is one of ``options``.

    Raises:
        MmqpError: (of class ``error``) a value outside the options, listing them.
    """
    options = tuple(options)
    if isinstance(value, (list, dict, set)) or value not in options:
        raise reject(name, value, one_of(options), error=error, where=where)
    return value
