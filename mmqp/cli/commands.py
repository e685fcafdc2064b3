"""The commands of ``mmqp``, each with the module that holds it and one line of help.

``mmqp`` builds in full only the parser of the command it runs, and imports only
that command's module: the other commands are listed by name and help (what
``mmqp --help`` shows), so that ``mmqp run`` imports nothing of
``mmqp.experiments`` or ``mmqp.bound``. :func:`command_in` finds the command in
the arguments; :func:`add_commands` adds the sub-parsers.
"""

from __future__ import annotations

import argparse
import importlib
from collections.abc import Sequence
from typing import NamedTuple

__all__ = ["COMMANDS", "Command", "add_commands", "command_in"]


class Command(NamedTuple):
    """One command of ``mmqp``.

    Attributes:
        module: Its module in :mod:`mmqp.cli`.
        adder: The function of that module that adds its sub-parser.
        help: One line for ``mmqp --help``.
    """

    module: str
    adder: str
    help: str


#: The commands, in the order ``mmqp --help`` lists them.
COMMANDS: dict[str, Command] = {
    "run": Command("run", "_add_run_parser", "simulate one scenario and save its Run"),
    "compare": Command(
        "compare",
        "_add_compare_parser",
        "the matrix: who saves energy against the paper's law, and where it comes from",
    ),
    "sweep": Command(
        "compare",
        "_add_sweep_parser",
        "run a grid or random sweep over scenario keys, in parallel and resumable",
    ),
    "paper": Command(
        "paper",
        "_add_paper_parser",
        "reproduce the paper's experiments of section 5.2 (Tables 1, 2)",
    ),
    "bound": Command(
        "bound",
        "_add_bound_parser",
        "the optimal-control lower bound of a path's energy, saved as a Run",
    ),
    "presets": Command("run", "_add_presets_parser", "list the path presets and their formulas"),
    "robots": Command(
        "robots", "add_robots_parser", "list the robots mmqp knows by name, or check a robot file"
    ),
    "params": Command(
        "params",
        "_add_params_parser",
        "list the energy model's constants, their sources and the estimated ranges",
    ),
    "view": Command(
        "view",
        "_add_view_parser",
        "show one or two Runs in the browser (meshcat): ghosts, traces, playback",
    ),
    "bench": Command(
        "bench",
        "_add_bench_parser",
        "benchmark the tick stages, every QP backend, Pink and the simulations",
    ),
}


def command_in(argv: Sequence[str]) -> str:
    """Return the command ``argv`` names: its first word that is not an option ("" if none).

    ``mmqp``'s own options (``-v``, ``--version``, ``-h``) take no value, so the
    first other word is the command (or a word argparse will refuse).
    """
    return next((arg for arg in argv if not arg.startswith("-")), "")


def add_commands(
    sub: argparse._SubParsersAction[argparse.ArgumentParser], command: str | None = None
) -> None:
    """Add the commands' sub-parsers to ``sub``.

    Args:
        sub: The sub-parsers of the ``mmqp`` parser.
        command: The command to build in full (its module is imported); the others
            get a sub-parser with their name and help only. None builds them all.
    """
    for name, entry in COMMANDS.items():
        if command is None or name == command:
            add = getattr(importlib.import_module(f"{__package__}.{entry.module}"), entry.adder)
            add(sub)
        else:
            sub.add_parser(name, help=entry.help)
