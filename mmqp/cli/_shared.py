"""What every ``mmqp`` subcommand shares: exit codes, the help formatter, flag parsers."""

from __future__ import annotations

import argparse
import importlib.util
import math
from collections.abc import Callable
from typing import Any

from ..errors import MmqpError
from ..options import AUTO_VALUE, NONE_VALUE, Option
from ..scenario import OPTIONS, Scenario

__all__ = [
    "DEFAULTS",
    "EXIT_BAD_INPUT",
    "EXIT_FAILED",
    "EXIT_INTERRUPTED",
    "EXIT_OK",
    "EXIT_STALLED",
    "FLAG_GROUPS",
    "add_option",
    "add_scenario_options",
    "scenario_overrides",
]

#: Exit codes.
EXIT_OK = 0


EXIT_FAILED = 1


EXIT_BAD_INPUT = 2

#: A run that stopped because its progress along the path stalled (the Run is saved).
EXIT_STALLED = 3

EXIT_INTERRUPTED = 130


DEFAULTS = Scenario()

#: Argument group of each TOML table's flags in ``mmqp run --help``.
FLAG_GROUPS = {
    "robot": "robot and path",
    "path": "robot and path",
    "speed": "speed",
    "run": "how far",
    "controller": "controller",
    "resolver": "controller",
    "plant": "plant and energy",
}


def _require_extra(module: str, extra: str, what: str) -> None:
    """Stop before any work, naming the extra, when ``module`` is not installed.

    Raises:
        MmqpError: ``module`` cannot be found (``main`` prints it as one line).
    """
    if importlib.util.find_spec(module) is None:
        raise MmqpError(f'{what} needs {module}; install it with `pip install "mmqp[{extra}]"`')


class _DefaultsFormatter(argparse.HelpFormatter):
    """Append "(default: X)" to options that take a value and have a default.

    Scenario flags default to ``argparse.SUPPRESS`` (so that only typed flags
    reach the namespace and override a scenario file); the default they show
    is the Scenario's, kept on the action as ``shown_default``.
    """

    def _get_help_string(self, action: argparse.Action) -> str:
        text = action.help or ""
        takes_value = action.nargs != 0
        default = getattr(action, "shown_default", action.default)
        if takes_value and default not in (None, argparse.SUPPRESS) and "default" not in text:
            if isinstance(default, (list, tuple)):
                default = (",".join if action.nargs is None else " ".join)(str(x) for x in default)
            text += f" (default: {default})"
        return text


def _length(text: str) -> float | None:
    """Parse a distance or duration: a number, or ``none``."""
    if text.strip().lower() == NONE_VALUE:
        return None
    try:
        return float(text)
    except ValueError:
        raise argparse.ArgumentTypeError(
            f"{text!r} is not accepted; accepted: a number or {NONE_VALUE}"
        ) from None


def _length_or_word(words: tuple[str, ...]) -> Callable[[str], float | str | None]:
    """Return the parser of a ``length`` that also takes ``words``."""

    def parse(text: str) -> float | str | None:
        if text.strip().lower() in words:
            return text.strip().lower()
        try:
            return _length(text)
        except argparse.ArgumentTypeError:
            raise argparse.ArgumentTypeError(
                f"{text!r} is not accepted; accepted: a number, {NONE_VALUE} or "
                + " or ".join(words)
            ) from None

    return parse


def _auto_number(text: str) -> float | None:
    """Parse a number, or ``auto``."""
    if text.strip().lower() == AUTO_VALUE:
        return None
    try:
        return float(text)
    except ValueError:
        raise argparse.ArgumentTypeError(
            f"{text!r} is not accepted; accepted: a number or {AUTO_VALUE}"
        ) from None


def _families(text: str) -> tuple[str, ...]:
    """Parse a comma-separated list of names (``none`` for the empty list)."""
    return tuple(item.strip() for item in text.split(",") if item.strip())


def _option_help(option: Option) -> str:
    text = option.help
    if option.unit and option.kind in ("number", "length", "auto_number"):
        text += f" [{option.unit}]"
    entries = getattr(option.choices, "entries", None)
    if entries is not None:
        text += ": " + "; ".join(_entry_help(e.name, e.doc) for e in entries())
    return text


def _entry_help(name: str, doc: str) -> str:
    doc = doc.strip().rstrip(".")
    return f"{name}: {doc[:1].lower()}{doc[1:]}" if doc else name


def add_option(parser: Any, name: str, *, help: str | None = None) -> argparse.Action:
    """Add the flag of the Scenario field ``name`` to a parser or argument group.

    The flag's name, type, help and shown default come from the field's
    :class:`~mmqp.options.Option`; its value is checked by the Scenario (one
    wording for every bad value). The flag is absent from the namespace unless
    typed.

    Args:
        parser: An ``ArgumentParser`` or argument group.
        name: A Scenario field.
        help: Help text replacing the generated one.

    Returns:
        The argparse action.
    """
    option = OPTIONS[name]
    flag = option.flag or "--" + name.replace("_", "-")
    kwargs: dict[str, Any] = {
        "dest": name,
        "default": argparse.SUPPRESS,
        "help": help or _option_help(option),
    }
    flags = [flag, *option.aliases]
    if option.kind == "bool":
        if option.negative:
            flags = [option.negative]
            kwargs["action"] = "store_false"
        else:
            kwargs["action"] = "store_true"
    elif option.kind == "vector":
        kwargs.update(type=float, nargs=option.size, metavar=option.metavar)
    elif option.kind == "number":
        kwargs["type"] = float
    elif option.kind == "int":
        kwargs["type"] = int
    elif option.kind == "length":
        kwargs["type"] = _length_or_word(option.words) if option.words else _length
    elif option.kind == "auto_number":
        kwargs.update(type=_auto_number, metavar=f"X|{AUTO_VALUE}")
    elif option.kind == "auto_bool":  # one flag for true, its `negative` for false
        kwargs.update(action="store_const", const=True)
    elif option.kind == "families":
        kwargs.update(type=_families, metavar="LIST")
    elif option.kind == "choice":
        registry = hasattr(option.choices, "entries")
        kwargs["metavar"] = "NAME" if registry else "{" + ",".join(option.names()) + "}"
    action = parser.add_argument(*flags, **kwargs)
    action.shown_default = getattr(DEFAULTS, name)
    if option.kind == "auto_bool" and option.negative:
        parser.add_argument(
            option.negative, dest=name, action="store_const", const=False,
            default=argparse.SUPPRESS, help=f"the opposite of {flag}",
        )  # fmt: skip
    return action


def add_scenario_options(parser: argparse.ArgumentParser) -> None:
    """Add a flag for every Scenario field, grouped as in :data:`FLAG_GROUPS`."""
    groups: dict[str, Any] = {}
    for name, option in OPTIONS.items():
        title = FLAG_GROUPS[option.section]
        if title not in groups:
            groups[title] = parser.add_argument_group(title)
        add_option(groups[title], name)


def scenario_overrides(args: argparse.Namespace) -> dict[str, Any]:
    """Return the Scenario fields whose flags were typed, as the Scenario takes them."""
    return {name: getattr(args, name) for name in OPTIONS if hasattr(args, name)}


def _name_list(text: str) -> tuple[str, ...]:
    """Parse a comma-separated list of names."""
    items = tuple(item.strip() for item in text.split(",") if item.strip())
    if not items:
        raise argparse.ArgumentTypeError("give at least one name (comma-separated)")
    return items


def _positive_int(text: str) -> int:
    try:
        value = int(text)
    except ValueError:
        raise argparse.ArgumentTypeError(f"{text!r} is not an integer") from None
    if value < 1:
        raise argparse.ArgumentTypeError(f"{value} is not accepted; give an integer >= 1")
    return value


def _positive_float(text: str) -> float:
    try:
        value = float(text)
    except ValueError:
        raise argparse.ArgumentTypeError(f"{text!r} is not a number") from None
    if not (math.isfinite(value) and value > 0):
        raise argparse.ArgumentTypeError(f"{value:g} is not accepted; give a distance > 0 m")
    return value
