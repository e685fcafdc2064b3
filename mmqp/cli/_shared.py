"""What every ``mmqp`` subcommand shares: exit codes, the help formatter, flag parsers."""

from __future__ import annotations

import argparse
import importlib.util
import math

from ..errors import MmqpError
from ..scenario import (
    LIMIT_FAMILIES,
    Scenario,
)

#: Exit codes.
EXIT_OK = 0


EXIT_FAILED = 1


EXIT_BAD_INPUT = 2


EXIT_INTERRUPTED = 130


DEFAULTS = Scenario()


def _require_extra(module: str, extra: str, what: str) -> None:
    """Stop before any work, naming the extra, when ``module`` is not installed.

    Raises:
        MmqpError: ``module`` cannot be found (``main`` prints it as one line).
    """
    if importlib.util.find_spec(module) is None:
        raise MmqpError(f'{what} needs {module}; install it with `pip install "mmqp[{extra}]"`')


class _DefaultsFormatter(argparse.HelpFormatter):
    """Append "(default: X)" to options that take a value and have a default."""

    def _get_help_string(self, action: argparse.Action) -> str:
        text = action.help or ""
        takes_value = action.nargs != 0
        if (
            takes_value
            and action.default not in (None, argparse.SUPPRESS)
            and "default" not in text
        ):
            default = action.default
            if isinstance(default, (list, tuple)):
                default = " ".join(str(x) for x in default)
            text += f" (default: {default})"
        return text


def _limit_list(text: str) -> tuple[str, ...]:
    """Parse ``--limits``: a comma-separated list of bound families, or ``none``."""
    items = tuple(item.strip() for item in text.split(",") if item.strip())
    if items == ("none",):
        return ()
    bad = [item for item in items if item not in LIMIT_FAMILIES]
    if bad:
        raise argparse.ArgumentTypeError(
            f"unknown bound family {bad[0]!r}; choose from {', '.join(LIMIT_FAMILIES)} or none"
        )
    return items


#: Namespace attribute holding the dests of the options typed on the command line.
TYPED_OPTIONS = "_typed_options"


def _typed_action(base: type[argparse.Action]) -> type[argparse.Action]:
    """Return a subclass of ``base`` that notes its dest in the namespace when typed."""

    class Typed(base):  # type: ignore[valid-type, misc]
        def __call__(self, parser, namespace, values, option_string=None):
            typed = getattr(namespace, TYPED_OPTIONS, None)
            if typed is None:
                typed = set()
                setattr(namespace, TYPED_OPTIONS, typed)
            typed.add(self.dest)
            super().__call__(parser, namespace, values, option_string)

    Typed.__name__ = f"Typed{base.__name__}"
    return Typed


def _record_typed(parser: argparse.ArgumentParser) -> None:
    """Make every option of ``parser`` record that it was typed (for ``--config``).

    argparse keeps no record of which options the user gave, and a typed value may
    equal the default; ``--config`` needs to know, since a typed flag overrides the
    file and an untyped one does not.
    """
    classes: dict[type, type] = {}
    for action in parser._actions:
        if action.option_strings and action.dest not in ("help", "config"):
            kind = type(action)
            if kind not in classes:
                classes[kind] = _typed_action(kind)
            action.__class__ = classes[kind]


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
