"""What ``mmqp robots --check`` reports about a robot: its model in a few lines.

:func:`check_robot_file` reads a robot file and returns either the problems
(one line each: the robot file's first error, or every URDF physics problem
:func:`mmqp.robot.urdf_check.urdf_problems` finds, or the model's error) or a
:class:`RobotReport` of the built model: degrees of freedom, the reach envelope,
joint limits, mass and actuators (and whether they are estimated).
"""

from __future__ import annotations

import math
from dataclasses import dataclass
from pathlib import Path

import numpy as np

from ..errors import MmqpError
from .actuator_estimate import estimate_actuators
from .file import read_robot_file
from .model import ESTIMATED
from .robot import HEIGHT_SEED, Robot
from .urdf_check import urdf_problems

__all__ = ["REACH_SAMPLES", "RobotReport", "check_robot_file", "reach_envelope", "robot_report"]

#: Seeded arm configurations sampled for the reach envelope.
REACH_SAMPLES = 4096


@dataclass(frozen=True)
class RobotReport:
    """A built robot's summary.

    Attributes:
        name: The robot's name.
        dofs: Controlled velocities n (2 base + arm joints).
        arm_joints: The arm joints' names.
        lower: (n − 2,) lower position limits [rad or m].
        upper: (n − 2,) upper position limits [rad or m].
        velocity_limit: (n,) velocity limits: u [m/s], ω [rad/s], arm [rad/s or m/s].
        effort_limit: (n − 2,) effort limits [N·m or N].
        mass: Total mass of the model [kg].
        height: (lowest, highest) end-effector height over the joint ranges [m].
        radius: Largest horizontal distance of the end effector from the base centre [m].
        actuators: Actuator name -> its servo model (or estimated class).
        estimated: The actuators are estimated from the URDF.
        urdf: The URDF's path.
    """

    name: str
    dofs: int
    arm_joints: tuple[str, ...]
    lower: tuple[float, ...]
    upper: tuple[float, ...]
    velocity_limit: tuple[float, ...]
    effort_limit: tuple[float, ...]
    mass: float
    height: tuple[float, float]
    radius: float
    actuators: dict[str, str]
    estimated: bool
    urdf: str

    def lines(self) -> list[str]:
        """Return the report as the lines ``mmqp robots --check`` prints."""
        kind = "estimated from the URDF" if self.estimated else "from a table"
        out = [
            f"robot {self.name}: {self.dofs} controlled velocities [u, omega, "
            f"{', '.join(self.arm_joints)}]",
            f"  urdf {self.urdf}",
            f"  mass {self.mass:.2f} kg",
            f"  reach: end-effector height {self.height[0]:.3f} .. {self.height[1]:.3f} m, "
            f"up to {self.radius:.3f} m from the base centre",
            f"  base: |u| <= {self.velocity_limit[0]:.3g} m/s, |omega| <= "
            f"{self.velocity_limit[1]:.3g} rad/s",
        ]
        for k, joint in enumerate(self.arm_joints):
            out.append(
                f"  {joint}: [{self.lower[k]:.4g}, {self.upper[k]:.4g}], "
                f"|v| <= {self.velocity_limit[2 + k]:.4g}, effort {self.effort_limit[k]:.4g}"
            )
        if not self.actuators:
            out.append("  actuators: none (kinematic plant only)")
        else:
            out.append(f"  actuators ({kind}):")
            out += [f"    {name}: {model}" for name, model in self.actuators.items()]
        return out


def reach_envelope(robot: Robot, samples: int = REACH_SAMPLES) -> tuple[float, float, float]:
    """Return (lowest z, highest z, largest horizontal radius) of the end effector [m].

    Sampled over seeded uniform arm configurations within the joint limits,
    with the base at the origin.
    """
    rng = np.random.default_rng(HEIGHT_SEED)
    points = np.array(
        [
            robot.fk(robot.configuration(0.0, 0.0, 0.0, qa))
            for qa in rng.uniform(robot.arm_lower, robot.arm_upper, (samples, robot.arm_dofs))
        ]
    )
    radius = float(np.max(np.hypot(points[:, 0], points[:, 1])))
    return float(points[:, 2].min()), float(points[:, 2].max()), radius


def robot_report(robot: Robot) -> RobotReport:
    """Build the :class:`RobotReport` of ``robot`` (its actuators estimated if so asked)."""
    low, high, radius = reach_envelope(robot)
    estimated = robot.spec.actuator_table == ESTIMATED
    table = estimate_actuators(robot).table if estimated else robot.actuators()
    actuators = {} if table is None else {a.name: a.model for a in table.actuators}
    return RobotReport(
        name=robot.spec.name,
        dofs=robot.n,
        arm_joints=robot.arm_joint_names,
        lower=tuple(robot.arm_lower.tolist()),
        upper=tuple(robot.arm_upper.tolist()),
        velocity_limit=tuple(robot.velocity_limit.tolist()),
        effort_limit=tuple(robot.effort_limit.tolist()),
        mass=float(sum(inertia.mass for inertia in robot.model.inertias)),
        height=(low, high),
        radius=radius if math.isfinite(radius) else float("nan"),
        actuators=actuators,
        estimated=estimated,
        urdf=robot.spec.urdf,
    )


def check_robot_file(path: str) -> RobotReport | list[str]:
    """Check the robot file at ``path``: its report, or its problems (one line each).

    Returns:
        A :class:`RobotReport` when the robot builds, else a non-empty list of lines.
    """
    try:
        spec = read_robot_file(path)
    except MmqpError as exc:
        return [str(exc)]
    text = spec.urdf_text if spec.urdf_text is not None else Path(spec.urdf).read_text("utf-8")
    problems = urdf_problems(text, repr(spec.urdf))
    if problems:
        return [f"{path}: URDF {spec.urdf!r}: {line}" for line in problems]
    try:
        return robot_report(Robot(spec))
    except MmqpError as exc:
        return [f"{path}: {exc}"]
