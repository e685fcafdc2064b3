"""``mmqp params``: every constant of a robot's actuator table with its provenance."""

from __future__ import annotations

import argparse
import json
from pathlib import Path as FilePath

from ..errors import ConfigError
from ._shared import EXIT_OK, _DefaultsFormatter
from .commands import COMMANDS

#: The parser and command functions are private: ``mmqp.cli`` assembles them.
__all__: list[str] = []


def _add_params_parser(sub: argparse._SubParsersAction[argparse.ArgumentParser]) -> None:
    p = sub.add_parser(
        "params",
        help=COMMANDS["params"].help,
        description=(
            "List every constant of a robot's actuator table (bus, drive, platform and "
            "ground, each servo) with its value, unit and provenance: sourced (the "
            "datasheet, the paper or a derivation, quoted from the table) or ESTIMATED "
            "(no source; the table states a range [low, high] and the reasoning). A "
            "table is checked as it loads: an estimated value outside its range, low > "
            "high, an efficiency range outside (0, 1] or an unknown constant name is one "
            "line and exit 2. docs/energy.md explains each estimate."
        ),
        formatter_class=_DefaultsFormatter,
    )
    p.add_argument("--robot", default="paper", help="a robot name (mmqp robots lists them)")
    p.add_argument(
        "--table",
        type=FilePath,
        default=None,
        metavar="FILE.toml",
        help="an actuator table to check and list instead of the robot's",
    )
    p.add_argument(
        "--params",
        default="default",
        metavar="NAME|FILE",
        help="show the values under a parameter set (default, paper-fit or a TOML file)",
    )
    p.add_argument("--json", action="store_true", help="print JSON with every text in full")
    p.set_defaults(func=_cmd_params)


def _cmd_params(args: argparse.Namespace) -> int:
    from ..actuators.constants import format_parameters, parameter_rows, parameters_document
    from ..actuators.param_sets import check_parameter_set, parameter_table
    from ..actuators.table import load_actuator_table
    from ..robot.spec import robot_spec

    if args.table is not None:
        origin = str(args.table)
    else:
        spec = robot_spec(args.robot)
        if spec.actuator_table is None:
            raise ConfigError(
                f"robot = {args.robot!r} is not accepted; accepted: a robot with an "
                "actuator table (its constants are what mmqp params lists), or --table FILE"
            )
        origin = spec.actuator_table
    table = parameter_table(load_actuator_table(origin), check_parameter_set(args.params))
    rows = parameter_rows(table)
    if args.json:
        print(json.dumps(parameters_document(rows, origin), indent=1))
    else:
        print(format_parameters(rows, origin))
    return EXIT_OK
