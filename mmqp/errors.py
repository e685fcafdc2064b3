"""The exceptions mmqp raises for bad input.

Every error derives from :class:`MmqpError`, so a caller can catch one type.
Each message names the bad value and what is accepted.
"""

from __future__ import annotations

from typing import Any

__all__ = [
    "ActuatorError",
    "ConfigError",
    "FrameNotFoundError",
    "MmqpError",
    "ParameterError",
    "PathError",
    "PresetNotFoundError",
    "RobotModelError",
    "RunFileError",
    "SimulationError",
    "UnreachablePathError",
]


class MmqpError(Exception):
    """Root of every error raised by mmqp for bad input or an impossible request."""


class RobotModelError(MmqpError):
    """A robot description (URDF, joint names, base geometry) is unreadable or inconsistent."""


class FrameNotFoundError(RobotModelError):
    """A frame named by the user does not exist in the robot model."""


class ActuatorError(MmqpError):
    """An actuator table is missing, malformed, or holds a non-physical value."""


class PathError(MmqpError):
    """A path (point set, file) cannot be used: bad shape, non-finite values, too few points."""


class PresetNotFoundError(PathError):
    """A path preset name is not one of the shipped presets."""


class UnreachablePathError(MmqpError):
    """The path leaves the region the robot's end effector can reach."""


class ParameterError(MmqpError):
    """A numeric parameter (gain, period, speed, weight) is outside its accepted range."""


class ConfigError(MmqpError):
    """A scenario or configuration file is malformed, or names an unknown key or value."""


class RunFileError(MmqpError):
    """A saved Run is missing, truncated, or of another format version."""


class SimulationError(MmqpError):
    """A simulation could not go on (its state went non-finite, a solve failed).

    Attributes:
        run: What was computed up to the failing tick (a :class:`mmqp.results.Run`),
            or None. Not typed as one here: the exceptions are the foundation every
            layer raises from, the Run is a result two layers up.
    """

    def __init__(self, message: str, run: Any = None) -> None:
        super().__init__(message)
        self.run = run
