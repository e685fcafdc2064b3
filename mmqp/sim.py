"""The simulation: a Scenario in, a Run out.

Each tick the kinematic controller computes v_c from the measured configuration;
the robot then follows it for T0 (:mod:`mmqp.tracking`): perfectly with the
``kinematic`` plant (``pin.integrate``: the base follows the exact arc of its
constant twist), or through eq. (24), the servos' velocity loops and the
rigid-body plant with the ``dynamic`` one, which the energy meter integrates on
the plant's 1 ms step. The run stops when the progress along the path reaches ``distance``, when the
simulated time reaches ``duration``, at the end of an open path, or when the
progress stalls (no 1 cm of progress in :data:`STALL_TIME` seconds).

Ctrl-C (KeyboardInterrupt) ends the loop cleanly: the Run holds every tick
computed so far with status ``interrupted``. A non-finite command raises
:class:`~mmqp.errors.SimulationError` naming the tick, with the partial Run
attached.
"""

from __future__ import annotations

import logging
import math
from collections.abc import Callable
from dataclasses import dataclass

import numpy as np

from .dynamic import Compensator
from .energy import EnergyMeter, EnergyModel
from .errors import ConfigError, ParameterError, SimulationError, UnreachablePathError
from .kinematic import KinematicController
from .limits import Limits, default_accel_limit
from .path import Path
from .plant import InputModel, Plant, PlantOptions
from .presets import load_path  # re-exported: it moved to mmqp.presets
from .provenance import package_versions
from .resolve import PseudoInverse, Resolver
from .resolve.qp import NoSolutionFound, WeightedQP
from .robot import Robot, load_robot
from .run import Run, summarize
from .scenario import Scenario
from .secondary import (
    ManipulabilityGradient,
    NoSecondary,
    PaperSecondary,
    Secondary,
    max_manipulability_posture,
)
from .speed import make_speed_law
from .tracking import DynamicTracking, PerfectTracking
from .weights import weights as weighting

__all__ = [
    "Simulation",
    "build_simulation",
    "check_reachable",
    "initial_configuration",
    "load_path",
    "simulate",
]

logger = logging.getLogger(__name__)

#: A run whose progress grows by less than STALL_PROGRESS in STALL_TIME stops.
STALL_TIME = 20.0
STALL_PROGRESS = 0.01

#: Newton iterations and tolerance placing the end effector on the path start.
PLACEMENT_ITERATIONS = 200
PLACEMENT_TOLERANCE = 1e-9

#: Packages whose versions every Run records.
VERSIONED_PACKAGES = ("mmqp", "pin", "numpy", "scipy", "qpsolvers")


@dataclass(frozen=True)
class Simulation:
    """The objects a Scenario names, built and ready to run.

    Attributes:
        scenario: The settings.
        robot: The robot.
        path: The path.
        controller: The kinematic controller.
        q0: (nq,) initial configuration (end effector on the path start).
        tracking: How the robot follows v_c (perfectly, or the dynamic plant).
    """

    scenario: Scenario
    robot: Robot
    path: Path
    controller: KinematicController
    q0: np.ndarray
    tracking: PerfectTracking | DynamicTracking


#: Codes of the resolver statuses logged per tick in the Run's ``status`` array.
STATUS_CODES = {
    "ok": 0,
    "saturated": 1,
    "clipped": 2,
    "slack": 3,
    "fallback-slack": 4,
    "fallback-pinv": 5,
}


def _resolver(scenario: Scenario, robot: Robot) -> Resolver:
    # W = I is passed as None: the resolvers then evaluate eq. (11) exactly.
    w = None
    if scenario.weights != "identity":
        w = weighting(
            scenario.weights, robot, robot.actuators(), platform_weight=scenario.platform_weight
        )
    if scenario.resolver == "qp":
        return WeightedQP(
            weights=w, backend=scenario.solver, slack=scenario.slack, fallback=scenario.fallback
        )
    return PseudoInverse(weights=w, damping=scenario.damping, saturate=scenario.saturate)


def _limits(scenario: Scenario, robot: Robot) -> Limits | None:
    if not scenario.limits:
        return None
    accel = "acceleration" in scenario.limits
    return Limits(
        velocity="velocity" in scenario.limits,
        position="position" in scenario.limits,
        acceleration=accel,
        accel_limit=default_accel_limit(robot, robot.actuators()) if accel else None,
    )


def _secondary(scenario: Scenario, robot: Robot, path: Path) -> Secondary:
    if scenario.secondary == "none":
        return NoSecondary()
    if scenario.secondary == "gradient":
        return ManipulabilityGradient()
    q_dm = max_manipulability_posture(robot, float(np.mean(path.points[:, 2])))
    return PaperSecondary(q_dm=q_dm, u_max=scenario.v_max, k_u=scenario.k)


def _tracking(scenario: Scenario, robot: Robot) -> PerfectTracking | DynamicTracking:
    if scenario.plant == "kinematic":
        return PerfectTracking(robot, scenario.T0)
    table = robot.actuators()
    if table is None:
        raise ConfigError(
            f"robot {robot.spec.name!r} has no actuator table (RobotSpec.actuator_table), so it "
            "cannot run on the dynamic plant; use plant = kinematic (--plant kinematic) for it"
        )
    disturbance = None
    if scenario.disturbance > 0:
        disturbance = (scenario.disturbance,) * robot.n
    options = PlantOptions(
        ground=scenario.ground,
        mass_scale=scenario.mass_scale,
        disturbance=disturbance,
        seed=scenario.seed,
    )
    try:
        plant = Plant(robot.copy(), table, options)
    except ParameterError as exc:
        raise ConfigError(
            f"robot {robot.spec.name!r} cannot run on the dynamic plant: {exc}. Use "
            "plant = kinematic (--plant kinematic) for it"
        ) from exc
    model = InputModel(robot.copy(), table, options)
    compensator = Compensator(model, scenario.W_v, scenario.T0, enabled=scenario.compensation)
    meter = EnergyMeter(EnergyModel(table, regeneration=scenario.regeneration))
    return DynamicTracking(plant, compensator, meter, scenario.T0)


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


def build_simulation(
    scenario: Scenario, *, robot: Robot | None = None, path: Path | None = None
) -> Simulation:
    """Build the robot, path and controller a scenario names (pass prebuilt ones to reuse them)."""
    robot = robot if robot is not None else load_robot(scenario.robot)
    path = path if path is not None else load_path(scenario.path)
    check_reachable(robot, path)
    secondary = _secondary(scenario, robot, path)
    controller = KinematicController(
        robot,
        path,
        make_speed_law(scenario.speed_law, scenario.v_max, scenario.k),
        secondary,
        _resolver(scenario, robot),
        T0=scenario.T0,
        gains=scenario.gains,
        limits=_limits(scenario, robot),
    )
    if isinstance(secondary, PaperSecondary):
        q_arm = secondary.q_dm
    else:
        q_arm = max_manipulability_posture(robot, float(path.points[0, 2]))
    q0 = initial_configuration(robot, path, q_arm)
    return Simulation(scenario, robot, path, controller, q0, _tracking(scenario, robot))


class _Log:
    """Preallocated per-tick buffers that grow by doubling."""

    def __init__(self, shapes: dict[str, tuple[tuple[int, ...], type]], capacity: int) -> None:
        self._shapes = shapes
        self._data = {k: np.zeros((capacity, *s), dtype=d) for k, (s, d) in shapes.items()}
        self.size = 0

    def append(self, **row: object) -> None:
        if self.size == next(iter(self._data.values())).shape[0]:
            for key, array in self._data.items():
                self._data[key] = np.concatenate([array, np.zeros_like(array)])
        k = self.size
        for key, value in row.items():
            self._data[key][k] = value
        self.size += 1

    def arrays(self) -> dict[str, np.ndarray]:
        out = {}
        for key, array in self._data.items():
            a = array[: self.size].copy()
            a.flags.writeable = False
            out[key] = a
        return out


def simulate(
    scenario: Scenario | Simulation,
    *,
    progress: Callable[[float], None] | None = None,
) -> Run:
    """Run a scenario kinematically and return its Run.

    Args:
        scenario: The settings, or a prebuilt :class:`Simulation`.
        progress: Called now and then with the progress along the path [m]
            (e.g. to drive a progress bar).

    Raises:
        SimulationError: The command went non-finite (the partial Run is attached).
    """
    sim = scenario if isinstance(scenario, Simulation) else build_simulation(scenario)
    sc, robot, path, ctrl = sim.scenario, sim.robot, sim.path, sim.controller
    T0, n = sc.T0, robot.n
    target = sc.distance if sc.distance is not None else math.inf
    max_ticks = math.inf if sc.duration is None else round(sc.duration / T0)
    est = target / (0.5 * sc.v_max) / T0 if math.isfinite(target) else max_ticks
    capacity = int(min(max(est, 64), 5_000_000))
    tracking = sim.tracking
    fields = {
            "t": ((), float),
            "q": ((robot.model.nq,), float),
            "v_c": ((n,), float),
            "v": ((n,), float),
            "v0": ((n,), float),
            "h": ((3,), float),
            "h_d": ((3,), float),
            "s_d": ((), float),
            "curvature": ((), float),
            "v_d": ((), float),
            "base": ((3,), float),
            "w": ((), float),
            "w_arm": ((), float),
            "solve_time": ((), float),
            "active": ((n,), bool),
            "slack": ((3,), float),
            "status": ((), np.int8),
    }  # fmt: skip
    if tracking.metered:
        n_act = len(tracking.actuator_names)
        fields.update(
            v_ref=((n,), float), tau_m=((n_act,), float), bus_current=((n_act,), float),
            bus_power=((), float), energy=((), float),
        )  # fmt: skip
    log = _Log(fields, capacity)
    q = sim.q0.copy()
    v_meas = tracking.reset(q)
    v_prev = None
    s_prev = 0.0
    theta_prev = robot.base_pose(q)[2]
    theta_unwrapped = theta_prev
    status = "completed"
    stall_ticks = max(1, round(STALL_TIME / T0))
    history: list[float] = []
    k = 0
    failure: str | None = None
    logger.info(
        "simulating %s on %s: %s law, v_max %.3g m/s, T0 %.3g s",
        robot.spec.name, path.name, sc.speed_law, sc.v_max, T0,
    )  # fmt: skip
    try:
        while k < max_ticks:
            try:
                tick = ctrl.step(q, s_prev, v_prev)
            except NoSolutionFound as exc:
                failure = (
                    f"tick {k} (t = {k * T0:.3f} s): {exc}. Give the QP a task slack "
                    "(slack = true, --slack) or a fallback (--fallback slack|pinv)"
                )
                break
            res = tick.resolution
            v = res.v
            x, y, theta = robot.base_pose(q)
            theta_unwrapped += math.remainder(theta - theta_prev, math.tau)
            theta_prev = theta
            if not np.all(np.isfinite(v)):
                failure = (
                    f"tick {k} (t = {k * T0:.3f} s): the commanded velocity is not finite "
                    f"({v.tolist()}); the run stopped there"
                )
                break
            try:
                step = tracking.advance(q, v_meas, v)
            except SimulationError as exc:
                failure = f"tick {k} (t = {k * T0:.3f} s): {exc}"
                break
            extras = {}
            if tracking.metered:
                extras = dict(
                    v_ref=step.v_ref, tau_m=step.tau_m, bus_current=step.bus_current,
                    bus_power=step.bus_power, energy=step.energy,
                )  # fmt: skip
            log.append(
                **extras,
                t=k * T0, q=q, v_c=v, v=v_meas if tracking.metered else v, v0=tick.v0,
                h=tick.h, h_d=tick.sample.point,
                s_d=tick.s_d, curvature=tick.sample.curvature, v_d=tick.v_d,
                base=(x, y, theta_unwrapped), w=robot.manipulability(tick.J),
                w_arm=robot.arm_manipulability(tick.J),
                solve_time=res.solve_time, active=res.active,
                slack=0.0 if res.slack is None else res.slack,
                status=STATUS_CODES.get(res.status, -1),
            )  # fmt: skip
            progress_m = tick.s_d
            if progress is not None and k % 20 == 0:
                progress(progress_m)
            if progress_m >= target:
                break
            if path.end_reached(tick.s_d):
                status = "end-of-path"
                break
            history.append(progress_m)
            if len(history) > stall_ticks:
                if progress_m - history[-stall_ticks - 1] < STALL_PROGRESS:
                    status = "stalled"
                    logger.warning(
                        "progress stalled at s = %.3f m after %.1f s; stopping", progress_m, k * T0
                    )
                    break
                history = history[-stall_ticks - 1 :]
            q, v_meas = step.q, step.v
            s_prev = tick.s_d
            v_prev = v
            k += 1
    except KeyboardInterrupt:
        status = "interrupted"
        logger.warning("interrupted after %d ticks; keeping what was computed", log.size)
    if progress is not None and log.size:
        progress(float(log._data["s_d"][log.size - 1]))
    arrays = log.arrays()
    energy = None
    if tracking.metered and log.size:
        energy = tracking.energy_summary(max(float(arrays["s_d"][-1]), 0.0)).to_dict()
    run = _make_run(sim, arrays, "failed" if failure else status, energy)
    if failure:
        raise SimulationError(failure, run=run)
    return run


def _make_run(
    sim: Simulation, arrays: dict[str, np.ndarray], status: str, energy: dict | None
) -> Run:
    robot, path = sim.robot, sim.path
    summary = summarize(
        arrays,
        energy=energy,
        status=status,
        T0=sim.scenario.T0,
        path_length=path.length,
        closed=path.closed,
        arm_lower=robot.arm_lower,
        arm_upper=robot.arm_upper,
        velocity_limit=robot.velocity_limit,
        arm_index=robot.arm_q_index,
    )
    meta = {
        "robot": robot.spec.name,
        "urdf": robot.spec.urdf,
        "ee_frame": robot.spec.ee_frame,
        "arm_joints": list(robot.spec.arm_joints),
        "nq": robot.model.nq,
        "n": robot.n,
        "path": path.name,
        "path_length": path.length,
        "path_closed": path.closed,
        "T0": sim.scenario.T0,
        "kind": sim.tracking.kind,
        "actuators": list(getattr(sim.tracking, "actuator_names", ())),
        "versions": package_versions(VERSIONED_PACKAGES),
    }
    return Run(sim.scenario.to_dict(), arrays, summary, meta)
