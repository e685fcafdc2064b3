"""``compute_bound``: scenario → warm start → Ipopt → the bound as a Run."""

from __future__ import annotations

import dataclasses
import logging
from collections.abc import Callable
from types import MappingProxyType
from typing import TYPE_CHECKING, Any, NamedTuple

import numpy as np

from ..errors import ConfigError, MmqpError
from ..limits.families import default_accel_limit
from ..plant.drive import build_drive
from ..plant.ground import ground_forces
from ..plant.tracking import DynamicTracking
from .casadi_import import require_casadi
from .model import ReducedModel
from .problem import BoundLimits, BoundSettings, BoundSolution, solve_bound
from .to_run import bound_run
from .warm import warm_run, warm_trajectory

if TYPE_CHECKING:
    from ..build import Simulation
    from ..results.run import Run
    from ..scenario import Scenario

__all__ = [
    "BOUND_KIND",
    "INFEASIBLE_STATUSES",
    "BoundResult",
    "BoundSolveError",
    "bound_limits",
    "compute_bound",
    "reduced_model",
]

logger = logging.getLogger(__name__)

#: ``meta["kind"]`` of a bound's Run (a simulated Run holds its plant's kind there).
BOUND_KIND = "bound"

#: Ipopt statuses that mean the tolerance, cap and limits cannot all be met.
INFEASIBLE_STATUSES = ("Infeasible_Problem_Detected", "Restoration_Failed")

#: Scenario options the reduced model does not represent, with their neutral values.
_UNMODELLED = MappingProxyType({"mass_scale": 1.0, "disturbance": 0.0})


class BoundSolveError(MmqpError):
    """Ipopt did not converge; the best iterate is attached (``run``)."""

    def __init__(self, message: str, run: Run | None = None) -> None:
        super().__init__(message)
        self.run = run


class BoundResult(NamedTuple):
    """A bound and how it was found.

    Attributes:
        run: The bound as a metered Run (``meta["kind"] == "bound"``).
        solution: Ipopt's answer (status, iterations, solve time, the motion).
        warm: The warm-start Run (pinv + constant, kinematic plant).
    """

    run: Run
    solution: BoundSolution
    warm: Run


def reduced_model(sim: Simulation) -> ReducedModel:
    """The reduced model of a built simulation on the dynamic plant (its own constants).

    Raises:
        ConfigError: The simulation is on another plant.
    """
    tracking = sim.tracking
    if not isinstance(tracking, DynamicTracking):
        raise ConfigError(
            f"plant = {sim.scenario.plant!r} is not accepted for the bound; accepted: dynamic"
        )
    plant = tracking.plant
    drive = build_drive(sim.robot, plant.table, plant.options)
    ground = ground_forces(drive, plant.wheel_loads(sim.q0))
    return ReducedModel.build(sim.robot, drive, ground, tracking.meter.model, sim.q0)


def bound_limits(sim: Simulation, model: ReducedModel) -> BoundLimits:
    """The limits the bound (and the planner) respect: the robot's and its motors'."""
    robot = sim.robot
    table = model.energy.table
    return BoundLimits(
        velocity=np.asarray(robot.velocity_limit, dtype=float),
        accel=default_accel_limit(robot, table),
        motor_speed=np.array([spec.speed_limit for spec in table.actuators], dtype=float),
        arm_lower=np.asarray(robot.arm_lower, dtype=float),
        arm_upper=np.asarray(robot.arm_upper, dtype=float),
    )


def _check(scenario: Scenario) -> None:
    if scenario.plant != "dynamic":
        raise ConfigError(
            f"plant = {scenario.plant!r} is not accepted by the bound; accepted: dynamic "
            "(the bound needs the robot's actuators and ground model)"
        )
    for name, neutral in _UNMODELLED.items():
        if getattr(scenario, name) != neutral:
            raise ConfigError(
                f"{name} = {getattr(scenario, name)!r} is not accepted by the bound; "
                f"accepted: {neutral} (the reduced model does not represent it)"
            )


def compute_bound(
    scenario: Scenario,
    settings: BoundSettings,
    progress: Callable[[int], None] | None = None,
) -> BoundResult:
    """Compute the optimal-control lower bound of a scenario's path, robot and plant.

    The scenario gives the robot, path, T0, gains (for the warm start) and the plant's
    options (ground model, parameter set, regeneration); ``settings`` the distance, cap
    and tolerance (they replace the scenario's distance and v_max).

    Args:
        scenario: The scenario.
        settings: The bound's distance, cap, tolerance, grid and solver settings.
        progress: Called with Ipopt's iteration number after every iteration.

    Raises:
        MissingCasadiError: CasADi is not installed.
        ConfigError: The scenario holds an option the bound cannot represent.
        BoundSolveError: Ipopt did not converge (or was interrupted); the best iterate's
            Run is attached.
    """
    from ..build import build

    require_casadi()
    scenario = dataclasses.replace(scenario, distance=settings.distance, v_max=settings.v_max)
    _check(scenario)
    sim = build(scenario)
    model = reduced_model(sim)
    logger.info("bound: warm start (pinv + constant, %s m)", settings.distance)
    warm = warm_run(scenario)
    N = settings.n_intervals
    guess = warm_trajectory(warm, sim.robot, N, settings.distance)
    logger.info("bound: %d intervals, tolerance %.3g m; solving with Ipopt", N, settings.tolerance)
    solution = solve_bound(
        model, sim.path, (sim.q0, 0.0), bound_limits(sim, model), settings, guess, progress
    )
    status = "completed" if solution.success else (
        "interrupted" if solution.status == "interrupted" else "failed"
    )  # fmt: skip
    meta: dict[str, Any] = {
        **warm.meta,
        "kind": BOUND_KIND,
        "actuators": list(model.energy.names),
        "bound": {
            "path": sim.path.name,
            "distance": settings.distance,
            "v_max": settings.v_max,
            "tolerance": settings.tolerance,
            "intervals": N,
            "ipopt_status": solution.status,
            "iterations": solution.iterations,
            "solve_time": solution.solve_time,
            "duration": float(solution.trajectory.t[-1]),
            "ground": scenario.ground,
        },
    }
    run = bound_run(
        model, sim.path, solution.trajectory, scenario=scenario.to_dict(), meta=meta, status=status
    )
    if not solution.success:
        what = "did not converge"
        if solution.status == "interrupted":
            what = "was interrupted (the last iterate is kept)"
        elif solution.status in INFEASIBLE_STATUSES:
            what = (
                f"is infeasible: tolerance {settings.tolerance:g} m, cap {settings.v_max:g} "
                "m/s and the limits cannot all be held"
            )
        raise BoundSolveError(
            f"the bound {what} on path {sim.path.name!r}: Ipopt status "
            f"{solution.status} after {solution.iterations} iterations",
            run=run,
        )
    return BoundResult(run, solution, warm)
