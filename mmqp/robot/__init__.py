"""The robot: a mobile manipulator on a unicycle base, loaded from a URDF into Pinocchio.

The package's modules, each one idea:

* ``spec`` — :class:`RobotSpec`, the built-in robots and :data:`ROBOTS`;
* ``robot`` — :class:`Robot`: the Pinocchio model, the unicycle map S, kinematics, limits;
* ``file`` — robot files: a ``robot.toml`` beside a URDF;
* ``model`` — the Pinocchio model of a spec, built in named steps;
* ``urdf_check`` — checks of a URDF's physics that Pinocchio's parser does not make;
* ``urdf_mount`` — a URDF mounted on the mobile base, with an optional chassis;
* ``actuator_estimate`` — estimated actuators for a robot with no actuator table;
* ``report`` — what ``mmqp robots --check`` reports about a robot.

The names below are loaded lazily (PEP 562): ``from mmqp.robot import ROBOTS``
imports :mod:`mmqp.robot.spec` and what it needs, nothing else.
"""

from __future__ import annotations

from typing import TYPE_CHECKING

from ..registry import lazy_face

if TYPE_CHECKING:
    from .actuator_estimate import estimate_actuators
    from .file import open_robot, read_robot_file, robot_from_meta, robot_meta
    from .report import RobotReport, check_robot_file, robot_report
    from .robot import Dynamics, Robot, load_robot
    from .spec import (
        ROBOT_NAMES,
        ROBOTS,
        TIAGO_ARM_JOINTS,
        TIAGO_LOCKED,
        RobotSpec,
        paper_robot_spec,
        robot_names,
        robot_spec,
        tiago_spec,
    )
    from .urdf_check import check_urdf, urdf_problems
    from .urdf_mount import Chassis, mounted_urdf

__all__ = [
    "ROBOTS",
    "ROBOT_NAMES",
    "TIAGO_ARM_JOINTS",
    "TIAGO_LOCKED",
    "Chassis",
    "Dynamics",
    "Robot",
    "RobotReport",
    "RobotSpec",
    "check_robot_file",
    "check_urdf",
    "estimate_actuators",
    "load_robot",
    "mounted_urdf",
    "open_robot",
    "paper_robot_spec",
    "read_robot_file",
    "robot_from_meta",
    "robot_meta",
    "robot_names",
    "robot_report",
    "robot_spec",
    "tiago_spec",
    "urdf_problems",
]

#: Public name -> the submodule that defines it.
_SOURCES = {
    "ROBOTS": "spec",
    "ROBOT_NAMES": "spec",
    "TIAGO_ARM_JOINTS": "spec",
    "TIAGO_LOCKED": "spec",
    "Chassis": "urdf_mount",
    "Dynamics": "robot",
    "Robot": "robot",
    "RobotReport": "report",
    "RobotSpec": "spec",
    "check_robot_file": "report",
    "check_urdf": "urdf_check",
    "estimate_actuators": "actuator_estimate",
    "load_robot": "robot",
    "mounted_urdf": "urdf_mount",
    "open_robot": "file",
    "paper_robot_spec": "spec",
    "read_robot_file": "file",
    "robot_from_meta": "file",
    "robot_meta": "file",
    "robot_names": "spec",
    "robot_report": "report",
    "robot_spec": "spec",
    "tiago_spec": "spec",
    "urdf_problems": "urdf_check",
}

__getattr__, __dir__ = lazy_face(__name__, _SOURCES)
