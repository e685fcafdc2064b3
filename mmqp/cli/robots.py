"""``mmqp robots``: list the registered robots, or check a robot file."""

from __future__ import annotations

import argparse
import sys
from typing import Any

from ._shared import EXIT_BAD_INPUT, EXIT_OK
from .commands import COMMANDS

__all__ = ["add_robots_parser"]


def add_robots_parser(sub: Any) -> None:
    """Add the ``robots`` sub-command to the ``mmqp`` parser's sub-parsers ``sub``."""
    p = sub.add_parser(
        "robots",
        help=COMMANDS["robots"].help,
        description=(
            "List the robots that --robot accepts by name, with their joints. Any robot file "
            "(robot.toml beside a URDF, docs/own-robot.md) is accepted by --robot too; "
            "--check FILE prints its model's summary (controlled velocities, reach envelope, "
            "joint limits, mass, actuators and whether they are estimated), or one line per "
            "problem and exit status 2."
        ),
    )
    p.add_argument(
        "--check", metavar="ROBOT.toml", default=None, help="check a robot file and summarise it"
    )
    p.set_defaults(func=_cmd_robots)


def _cmd_robots(args: argparse.Namespace) -> int:
    if args.check is not None:
        return _check(args.check)
    from ..robot.robot import load_robot
    from ..robot.spec import ROBOTS

    for entry in ROBOTS.entries():  # the shipped robots, then those of plugins
        robot = load_robot(entry.name)
        origin = "" if entry.origin == "mmqp" else f" (from {entry.origin})"
        print(
            f"{entry.name:<6} n = {robot.n}: [u, omega, {', '.join(robot.arm_joint_names)}]; "
            f"end effector {robot.spec.ee_frame!r}; urdf {robot.spec.urdf}{origin}"
        )
        doc = ROBOTS.doc(entry.name)  # the factory's first docstring line unless given
        if doc:
            print(f"       {doc}")
    print("any robot file: --robot path/to/robot.toml (check one with mmqp robots --check FILE)")
    return EXIT_OK


def _check(path: str) -> int:
    from ..robot.report import check_robot_file

    result = check_robot_file(path)
    if isinstance(result, list):
        for line in result:
            print(f"mmqp robots: error: {line}", file=sys.stderr)
        return EXIT_BAD_INPUT
    print("\n".join(result.lines()))
    return EXIT_OK
