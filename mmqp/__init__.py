"""mmqp: energy-aware redundancy resolution for mobile manipulators.

The names a user needs, importable from the package itself::

    import mmqp

    run = mmqp.simulate(mmqp.Scenario(path="chair", distance=30.0))
    mmqp.save_run(run, "runs/chair")

Everything but the errors is imported on first use (PEP 562), so ``import
mmqp`` loads neither Pinocchio nor a QP backend until a name that needs them
is used.
"""

from __future__ import annotations

import importlib
import logging
from typing import TYPE_CHECKING, Any

from ._version import __version__
from .errors import (
    ActuatorError,
    ConfigError,
    FrameNotFoundError,
    MmqpError,
    ParameterError,
    PathError,
    PresetNotFoundError,
    RobotModelError,
    RunFileError,
    SimulationError,
    UnreachablePathError,
)

logging.getLogger(__name__).addHandler(logging.NullHandler())

#: Public name -> the module that defines it (imported on first use).
_LAZY = {
    "PLANTS": "plant.base",
    "RESOLVERS": "resolve",
    "ROBOTS": "robot.spec",
    "SECONDARIES": "secondary.base",
    "SPEED_LAWS": "speed.base",
    "Bounds": "limits.box",
    "Path": "path.path",
    "PseudoInverse": "resolve.pseudoinverse",
    "Resolution": "resolve.base",
    "Resolver": "resolve.base",
    "Robot": "robot.robot",
    "RobotSpec": "robot.spec",
    "Run": "results.run",
    "Scenario": "scenario",
    "SpeedLaw": "speed.base",
    "Secondary": "secondary.base",
    "Simulation": "build",
    "Status": "resolve.base",
    "WeightedQP": "resolve.qp",
    "build": "build",
    "load_path": "path.presets",
    "load_robot": "robot.robot",
    "load_run": "results.io",
    "load_scenario": "config",
    "preset": "path.presets",
    "save_run": "results.io",
    "simulate": "sim",
}

if TYPE_CHECKING:
    from .build import Simulation, build
    from .config import load_scenario
    from .limits.box import Bounds
    from .path.path import Path
    from .path.presets import load_path, preset
    from .plant.base import PLANTS
    from .resolve import RESOLVERS
    from .resolve.base import Resolution, Resolver, Status
    from .resolve.pseudoinverse import PseudoInverse
    from .resolve.qp import WeightedQP
    from .results.io import load_run, save_run
    from .results.run import Run
    from .robot.robot import Robot, load_robot
    from .robot.spec import ROBOTS, RobotSpec
    from .scenario import Scenario
    from .secondary.base import SECONDARIES, Secondary
    from .sim import simulate
    from .speed.base import SPEED_LAWS, SpeedLaw

__all__ = [
    "PLANTS",
    "RESOLVERS",
    "ROBOTS",
    "SECONDARIES",
    "SPEED_LAWS",
    "ActuatorError",
    "Bounds",
    "ConfigError",
    "FrameNotFoundError",
    "MmqpError",
    "ParameterError",
    "Path",
    "PathError",
    "PresetNotFoundError",
    "PseudoInverse",
    "Resolution",
    "Resolver",
    "Robot",
    "RobotModelError",
    "RobotSpec",
    "Run",
    "RunFileError",
    "Scenario",
    "Secondary",
    "Simulation",
    "SimulationError",
    "SpeedLaw",
    "Status",
    "UnreachablePathError",
    "WeightedQP",
    "__version__",
    "build",
    "load_path",
    "load_robot",
    "load_run",
    "load_scenario",
    "preset",
    "save_run",
    "simulate",
]


def __getattr__(name: str) -> Any:
    if name in _LAZY:
        value = getattr(importlib.import_module(f".{_LAZY[name]}", __name__), name)
        globals()[name] = value
        return value
    raise AttributeError(f"module {__name__!r} has no attribute {name!r}")


def __dir__() -> list[str]:
    return sorted(set(globals()) | set(__all__))
