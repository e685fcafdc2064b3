"""From a Scenario to the objects of one simulation.

:func:`build` loads the robot and the path the scenario names, checks that the
arm can reach the path, and asks each kind's registry for its object: the speed
law (:data:`mmqp.speed.SPEED_LAWS`), the secondary objective
(:data:`mmqp.secondary.SECONDARIES`), the resolver
(:data:`mmqp.resolve.RESOLVERS`) and how the robot follows the command
(:data:`mmqp.plant.PLANTS`). It places the robot with its end effector on
the path's start. :func:`mmqp.sim.simulate` runs the result.
"""

from __future__ import annotations

import math
from dataclasses import dataclass

import numpy as np

from .controller import KinematicController
from .errors import UnreachablePathError
from .limits.families import Limits, default_accel_limit
from .path.path import Path
from .path.presets import load_path
from .plant.base import PLANTS, Tracking
from .resolve import RESOLVERS
from .robot.file import open_robot
from .robot.robot import Robot
from .sanity import check_sanity
from .scenario import Scenario
from .secondary.base import SECONDARIES
from .secondary.objectives import max_manipulability_posture
from .speed.base import SPEED_LAWS

__all__ = [
    "PLACEMENT_ITERATIONS",
    "PLACEMENT_TOLERANCE",
    "Simulation",
    "build",
    "check_reachable",
    "initial_configuration",
    "limits_for",
]

#: Newton iterations and tolerance placing the end effector on the path start.
PLACEMENT_ITERATIONS = 200
PLACEMENT_TOLERANCE = 1e-9


@dataclass(frozen=True)
class Simulation:
    """The objects a Scenario names, built and ready to run.

    Attributes:
        scenario: The settings.
        robot: The robot.
        path: The path.
        controller: The kinematic controller.
        q0: (nq,) initial configuration (end effector on the path start).
        tracking: How the robot follows v_c (a :data:`~mmqp.plant.base.PLANTS` kind).
    """

    scenario: Scenario
    robot: Robot
    path: Path
    controller: KinematicController
    q0: np.ndarray
    tracking: Tracking


def limits_for(scenario: Scenario, robot: Robot) -> Limits | None:
    """Return the bound families a scenario switches on, or None for none."""
    if not scenario.limits:
        return None
    accel = "acceleration" in scenario.limits
    return Limits(
        velocity="velocity" in scenario.limits,
        position="position" in scenario.limits,
        acceleration=accel,
        accel_limit=default_accel_limit(robot, robot.actuators()) if accel else None,
    )


def check_reachable(robot: Robot, path: Path) -> None:
    """Raise UnreachablePathError if a path point lies outside the robot's height range."""
    low, high = robot.height_range()
    z = path.points[:, 2]
    bad = np.flatnonzero((z < low) | (z > high))
    if bad.size:
        i = int(bad[0])
        raise UnreachablePathError(
            f"path {path.name!r}: point {i} at height {z[i]:.3f} m is outside the end-effector "
            f"height range [{low:.3f}, {high:.3f}] m that robot {robot.spec.name!r} can reach"
        )


def initial_configuration(robot: Robot, path: Path, q_arm: np.ndarray) -> np.ndarray:
    """Place the robot so that its end effector sits on the path's first point.

    The base heads along the path's tangent at s = 0 and is placed so the end
    effector's horizontal position matches; then Newton steps on the arm joints
    and the base's position along its heading close the remaining error.

    Args:
        robot: The robot.
        path: The path.
        q_arm: (n_arm,) starting arm posture (e.g. q_dm) [rad].

    Returns:
        (nq,) configuration with the end effector on the path start.

    Raises:
        UnreachablePathError: The arm cannot put the end effector on the start point.
    """
    start = path.sample(0.0)
    theta = math.atan2(start.tangent[1], start.tangent[0])
    h = robot.fk(robot.configuration(0.0, 0.0, theta, q_arm))
    x, y = start.point[0] - h[0], start.point[1] - h[1]
    qa = np.asarray(q_arm, dtype=float).copy()
    for _ in range(PLACEMENT_ITERATIONS):
        q = robot.configuration(x, y, theta, qa)
        h, J = robot.kinematics(q)
        err = start.point - h
        if np.linalg.norm(err) < PLACEMENT_TOLERANCE:
            return q
        # Newton on the arm joints and the base's forward position (its heading stays).
        Jr = np.delete(J, 1, axis=1)
        step = Jr.T @ np.linalg.solve(Jr @ Jr.T + 1e-9 * np.eye(3), err)
        x += step[0] * math.cos(theta)
        y += step[0] * math.sin(theta)
        qa = np.clip(qa + step[1:], robot.arm_lower, robot.arm_upper)
    raise UnreachablePathError(
        f"robot {robot.spec.name!r} cannot put its end effector on the start point "
        f"{start.point.round(3).tolist()} m of path {path.name!r} "
        f"(error {np.linalg.norm(err):.3g} m left)"
    )


def build(
    scenario: Scenario, *, robot: Robot | None = None, path: Path | None = None
) -> Simulation:
    """Build the robot, path, controller and plant a scenario names.

    Args:
        scenario: The settings.
        robot: A prebuilt robot to reuse (default: load ``scenario.robot``).
        path: A prebuilt path to reuse (default: load ``scenario.path``).

    Raises:
        MmqpError: A name no registry knows, a path the arm cannot reach, a robot
            the plant cannot simulate (subclasses name the value).
    """
    robot = robot if robot is not None else open_robot(scenario.robot)
    if path is None:
        path = load_path(scenario.path, noise=scenario.path_noise, closed=scenario.path_closed)
    check_reachable(robot, path)
    check_sanity(scenario, robot, path, _internal_step(scenario))
    secondary = SECONDARIES.create(scenario.secondary, scenario, robot, path)
    controller = KinematicController(
        robot,
        path,
        SPEED_LAWS.create(scenario.speed_law, scenario),
        secondary,
        RESOLVERS.create(scenario.resolver, scenario, robot),
        T0=scenario.T0,
        gains=scenario.gains,
        limits=limits_for(scenario, robot),
    )
    q_arm = getattr(secondary, "start_posture", lambda: None)()
    if q_arm is None:
        q_arm = max_manipulability_posture(robot, float(path.points[0, 2]))
    q0 = initial_configuration(robot, path, q_arm)
    tracking = PLANTS.create(scenario.plant, scenario, robot)
    return Simulation(scenario, robot, path, controller, q0, tracking)


def _internal_step(scenario: Scenario) -> float | None:
    """The dynamic plant's internal step [s], or None for another plant."""
    if scenario.plant != "dynamic":
        return None
    from .plant.options import DEFAULT_DT

    return DEFAULT_DT
