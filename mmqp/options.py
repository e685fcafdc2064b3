"""What one Scenario field accepts, and how it is written in TOML and on the command line.

Each field of :class:`~mmqp.scenario.Scenario` carries an :class:`Option` in its
dataclass metadata: the TOML table and key, the command-line flag, the help
text, the unit, and what the value may be (a kind, the choices or a registry,
a range). The scenario's own checks, the TOML rules of :mod:`mmqp.config` and
the flags of ``mmqp run`` (and the overrides of ``compare`` and ``sweep``) are
all generated from these, so an option is written once.

:func:`convert` is the one check of a value: it converts what TOML, Python or
argparse gave into what the Scenario stores, and raises a
:class:`~mmqp.errors.ConfigError` in the wording of :mod:`mmqp.checks`.
"""

from __future__ import annotations

import importlib
import numbers
from collections.abc import Callable
from dataclasses import dataclass
from typing import Any, cast

from .checks import accepted_number, check_number, one_of, reject
from .errors import ConfigError

__all__ = ["AUTO_VALUE", "KINDS", "NONE_VALUE", "Option", "convert"]

#: The string that clears ``distance`` or ``duration`` (TOML has no null).
NONE_VALUE = "none"

#: The string that leaves an ``auto_number`` or ``auto_bool`` to be decided from the data.
AUTO_VALUE = "auto"

#: The kinds of value an option may hold.
KINDS = (
    "str", "choice", "number", "int", "bool", "vector", "families", "length",
    "auto_number", "auto_bool",
)  # fmt: skip


@dataclass(frozen=True)
class Option:
    """Metadata of one Scenario field.

    Attributes:
        section: TOML table the field lives in (``"speed"``).
        key: Key in that table (``"law"`` for ``speed_law``).
        help: One line for ``--help`` and the docs.
        kind: One of :data:`KINDS`: ``str`` (a non-empty string), ``choice``
            (one of ``choices``), ``number``/``int`` (within the range), ``bool``,
            ``vector`` (``size`` numbers within the range), ``families`` (a
            subset of ``choices``, or ``"none"``), ``length`` (a number in the
            range, ``"none"`` or one of ``words``), ``auto_number`` / ``auto_bool`` (a number in
            the range / true or false, or ``"auto"``, stored as None).
        unit: SI unit shown after the value (``"m/s"``), or ``""``.
        choices: The accepted names: a tuple, an object with ``names()`` (a
            :class:`~mmqp.registry.Registry`), or ``"module:attribute"`` naming
            either (imported when first needed).
        low: Lower end of the range, or None.
        high: Upper end of the range, or None.
        low_open: The lower end itself is excluded.
        high_open: The upper end itself is excluded.
        size: Number of entries of a ``vector``.
        accepted: Words for what a ``str`` accepts (``"a robot name"``).
        flag: The command-line flag (default ``--`` + the field with ``-``).
        aliases: Other spellings of the flag.
        negative: For a ``bool`` that is on by default: the flag that turns it
            off (``--no-saturate``).
        metavar: Placeholder(s) in ``--help``.
        also: Other keys of the same table that set this field (``path.file``).
        words: Words a ``length`` also accepts, stored as written (``"paper"``).
    """

    section: str
    key: str
    help: str
    kind: str = "number"
    unit: str = ""
    choices: tuple[str, ...] | Any | None = None
    low: float | None = None
    high: float | None = None
    low_open: bool = False
    high_open: bool = False
    size: int = 0
    accepted: str = "a non-empty string"
    flag: str | None = None
    aliases: tuple[str, ...] = ()
    negative: str | None = None
    metavar: str | tuple[str, ...] | None = None
    also: tuple[str, ...] = ()
    words: tuple[str, ...] = ()

    def __post_init__(self) -> None:
        if self.kind not in KINDS:
            raise ValueError(f"Option kind {self.kind!r}; accepted: {one_of(KINDS)}")

    def names(self) -> tuple[str, ...]:
        """Return the accepted names of a ``choice`` or ``families`` option."""
        source: Any = self.choices
        if isinstance(source, str):
            module, _, attribute = source.partition(":")
            source = getattr(importlib.import_module(module), attribute)
        if hasattr(source, "names"):
            return tuple(source.names())
        return tuple(source or ())

    def describe(self) -> str:
        """Return what the option accepts, in words (``"a number > 0 [m/s]"``)."""
        if self.kind == "str":
            return self.accepted
        if self.kind == "bool":
            return "true or false"
        if self.kind == "auto_bool":
            return f'true, false or "{AUTO_VALUE}"'
        if self.kind == "choice":
            return one_of(self.names())
        if self.kind == "families":
            return f'a list of any of {", ".join(self.names())} (or "{NONE_VALUE}")'
        number = accepted_number(
            self.low,
            self.high,
            low_open=self.low_open,
            high_open=self.high_open,
            unit=self.unit,
            integer=self.kind == "int",
        )
        if self.kind == "vector":
            return f"a list of {self.size} numbers, each {number.removeprefix('a number ')}"
        if self.kind == "length":
            words = [f'"{w}"' for w in (NONE_VALUE, *self.words)]
            return f"{', '.join([number, *words[:-1]])} or {words[-1]}"
        if self.kind == "auto_number":
            return f'{number} or "{AUTO_VALUE}"'
        return number


def convert(option: Option, name: str, value: Any, where: str = "") -> Any:
    """Check one field's value and return it as the Scenario stores it.

    Args:
        option: The field's metadata.
        name: The name to show (the field, or the TOML key as written).
        value: The value from Python, TOML or the command line.
        where: Prefix naming the place (``"run.toml:4: [speed] "``).

    Returns:
        The value: a float for numbers, a tuple for vectors and families, None
        for ``"none"`` lengths.

    Raises:
        ConfigError: The value is of the wrong type or outside what is accepted;
            the message names the value and :meth:`Option.describe`.
    """
    handler = _CONVERTERS[option.kind]
    return handler(option, name, value, where)


def _fail(option: Option, name: str, value: Any, where: str) -> ConfigError:
    # reject builds an instance of the class it is given.
    return cast(ConfigError, reject(name, value, option.describe(), error=ConfigError, where=where))


def _string(option: Option, name: str, value: Any, where: str) -> str:
    if not isinstance(value, str) or not value:
        raise _fail(option, name, value, where)
    return value


def _choice(option: Option, name: str, value: Any, where: str) -> str:
    if not isinstance(value, str) or value not in option.names():
        raise _fail(option, name, value, where)
    return value


def _flag(option: Option, name: str, value: Any, where: str) -> bool:
    if not isinstance(value, bool):
        raise _fail(option, name, value, where)
    return value


def _integer(option: Option, name: str, value: Any, where: str) -> int:
    if isinstance(value, bool) or not isinstance(value, numbers.Integral):
        raise _fail(option, name, value, where)
    number = int(value)  # exact for an Integral; typeshed's Integral has no comparisons
    if (option.low is not None and number < option.low) or (
        option.high is not None and number > option.high
    ):
        raise _fail(option, name, value, where)
    return number


def _number(option: Option, name: str, value: Any, where: str) -> float:
    try:
        return check_number(
            name,
            value,
            option.low,
            option.high,
            low_open=option.low_open,
            high_open=option.high_open,
            error=ConfigError,
        )
    except ConfigError:
        raise _fail(option, name, value, where) from None


def _length(option: Option, name: str, value: Any, where: str) -> float | str | None:
    if value is None or (isinstance(value, str) and value.strip().lower() == NONE_VALUE):
        return None
    if isinstance(value, str) and value.strip().lower() in option.words:
        return value.strip().lower()
    return _number(option, name, value, where)


def _is_auto(value: Any) -> bool:
    return value is None or (isinstance(value, str) and value.strip().lower() == AUTO_VALUE)


def _auto_number(option: Option, name: str, value: Any, where: str) -> float | None:
    return None if _is_auto(value) else _number(option, name, value, where)


def _auto_flag(option: Option, name: str, value: Any, where: str) -> bool | None:
    return None if _is_auto(value) else _flag(option, name, value, where)


def _vector(option: Option, name: str, value: Any, where: str) -> tuple[float, ...]:
    if isinstance(value, (str, bytes)) or not hasattr(value, "__len__"):
        raise _fail(option, name, value, where)
    values = list(value)
    if len(values) != option.size:
        raise _fail(option, name, value, where)
    for x in values:
        try:
            _number(option, name, x, where)
        except ConfigError:
            raise _fail(option, name, value, where) from None
    return tuple(float(x) for x in values)


def _families(option: Option, name: str, value: Any, where: str) -> tuple[str, ...]:
    items = [value] if isinstance(value, str) else value
    if isinstance(items, (bytes, dict)) or not hasattr(items, "__iter__"):
        raise _fail(option, name, value, where)
    items = list(items)
    if items == [NONE_VALUE]:
        return ()
    accepted = option.names()
    for item in items:
        if not isinstance(item, str) or item not in accepted:
            raise _fail(option, name, value, where)
    return tuple(f for f in accepted if f in items)


_CONVERTERS: dict[str, Callable[[Option, str, Any, str], Any]] = {
    "str": _string,
    "choice": _choice,
    "bool": _flag,
    "int": _integer,
    "number": _number,
    "length": _length,
    "vector": _vector,
    "families": _families,
    "auto_number": _auto_number,
    "auto_bool": _auto_flag,
}
