"""The simulation loop: a built Simulation (or a Scenario) in, a Run out.

Each tick the kinematic controller computes v_c from the measured configuration;
the robot then follows it for T0 (:mod:`mmqp.plant.tracking`): perfectly with the
``kinematic`` plant (``pin.integrate``: the base follows the exact arc of its
constant twist), or through eq. (24), the servos' velocity loops and the
rigid-body plant with the ``dynamic`` one, which the energy meter integrates on
the plant's 1 ms step. The run stops when the progress along the path reaches
``distance``, when the simulated time reaches ``duration``, at the end of an
open path (the controller's speed is capped so that its last step lands on
the end; the tick after that step, measured against the path, is the last
one logged), or when the progress stalls (no 1 cm of progress in
:data:`STALL_TIME` seconds).

The per-tick log keeps at most one chunk in memory and spills the rest to a
temporary folder (:mod:`mmqp.results.ticklog`), so memory stays flat however long the
run. Ctrl-C (KeyboardInterrupt) ends the loop cleanly: the Run holds every tick
computed so far with status ``interrupted``. A non-finite command raises
:class:`~mmqp.errors.SimulationError` naming the tick, with the partial Run
attached. :mod:`mmqp.build` makes the objects; this module only runs them.
"""

from __future__ import annotations

import dataclasses
import logging
import math
from collections.abc import Callable, Mapping
from typing import TYPE_CHECKING, Any

import numpy as np

from .build import Simulation, build
from .errors import SimulationError
from .files.provenance import numerics, package_versions
from .resolve.base import NoSolutionFound, Status
from .results.columns import log_shapes
from .results.run import Run, summarize
from .results.ticklog import CHUNK_TICKS, TickLog
from .robot.file import robot_meta
from .robot.model import ESTIMATED
from .scenario import Scenario

if TYPE_CHECKING:
    from .controller import Tick
    from .plant.base import Advance

__all__ = ["STALL_PROGRESS", "STALL_TIME", "VERSIONED_PACKAGES", "simulate"]

logger = logging.getLogger(__name__)

#: A run whose progress grows by less than STALL_PROGRESS [m] in STALL_TIME [s] stops.
STALL_TIME = 20.0
STALL_PROGRESS = 0.01

#: Packages whose versions every Run records.
VERSIONED_PACKAGES = ("mmqp", "pin", "numpy", "scipy", "qpsolvers")

#: Ticks between two calls of the progress callback.
PROGRESS_EVERY = 20


class _Stall:
    """Detects a progress that grows by less than STALL_PROGRESS in STALL_TIME."""

    def __init__(self, T0: float) -> None:
        self._ticks = max(1, round(STALL_TIME / T0))
        self._history: list[float] = []

    def stalled(self, progress: float) -> bool:
        history = self._history
        history.append(progress)
        if len(history) > self._ticks:
            if progress - history[-self._ticks - 1] < STALL_PROGRESS:
                return True
            self._history = history[-self._ticks - 1 :]
        return False


def _capacity(scenario: Scenario) -> int:
    """Ticks to preallocate: the estimated length of the run, at most one log chunk."""
    target = scenario.distance if scenario.distance is not None else math.inf
    max_ticks = math.inf if scenario.duration is None else round(scenario.duration / scenario.T0)
    est = target / (0.5 * scenario.v_max) / scenario.T0 if math.isfinite(target) else max_ticks
    return int(min(est, CHUNK_TICKS))


def simulate(
    scenario: Scenario | Simulation,
    *,
    progress: Callable[[float], None] | None = None,
    log_chunk: int = CHUNK_TICKS,
) -> Run:
    """Run a scenario (or a prebuilt :class:`~mmqp.build.Simulation`) and return its Run.

    Args:
        scenario: The settings, or a prebuilt simulation.
        progress: Called now and then with the progress along the path [m]
            (e.g. to drive a progress bar).
        log_chunk: Ticks of the per-tick log held in memory; past that the log is
            spilled to a temporary folder chunk by chunk (:class:`mmqp.results.ticklog.TickLog`).
            The Run's figures do not depend on it.

    Raises:
        SimulationError: The command went non-finite or the resolver failed
            (the partial Run is attached).
    """
    sim = scenario if isinstance(scenario, Simulation) else build(scenario)
    tracking, robot = sim.tracking, sim.robot
    n_act = len(tracking.actuator_names) if tracking.metered else 0
    shapes = log_shapes(robot.model.nq, robot.n, n_act, metered=tracking.metered)
    log = TickLog(shapes, _capacity(sim.scenario), chunk=log_chunk)
    logger.info(
        "simulating %s on %s: %s law, v_max %.3g m/s, T0 %.3g s",
        robot.spec.name, sim.path.name, sim.scenario.speed_law, sim.scenario.v_max,
        sim.scenario.T0,
    )  # fmt: skip
    try:
        status, failure = _loop(sim, log, progress)
    except KeyboardInterrupt:
        status, failure = "interrupted", None
        logger.warning("interrupted after %d ticks; keeping what was computed", log.size)
    reached = log.last("s_d") if log.size else 0.0
    if progress is not None and log.size:
        progress(reached)
    arrays = log.arrays()
    energy = None
    if tracking.metered and log.size:
        summary = tracking.energy_summary(max(reached, 0.0))
        energy = None if summary is None else summary.to_dict()
    run = _make_run(sim, arrays, "failed" if failure else status, energy)
    if failure:
        raise SimulationError(failure, run=run)
    return run


def _loop(
    sim: Simulation, log: TickLog, progress: Callable[[float], None] | None
) -> tuple[str, str | None]:
    """Run the ticks; return the status and, if the run failed, why."""
    sc, robot, path, ctrl, tracking = (
        sim.scenario,
        sim.robot,
        sim.path,
        sim.controller,
        sim.tracking,
    )
    T0 = sc.T0
    target = sc.distance if sc.distance is not None else math.inf
    max_ticks = math.inf if sc.duration is None else round(sc.duration / T0)
    q = sim.q0.copy()
    v_meas = tracking.reset(q)
    v_prev = None
    s_prev = 0.0
    heading = _Heading(robot.base_pose(q)[2])
    stall = _Stall(T0)
    landed = False  # the previous command's step was the last one of an open path
    # A speed law with an observe() method (energy-online) is fed each metered tick.
    observe = getattr(ctrl.speed_law, "observe", None) if tracking.metered else None
    k = 0
    while k < max_ticks:
        when = f"tick {k} (t = {k * T0:.3f} s)"
        try:
            tick = ctrl.step(q, s_prev, v_prev)
        except NoSolutionFound as exc:
            return "failed", (
                f"{when}: {exc}. Give the QP a task slack (slack = true, --slack) or a "
                "fallback (--fallback slack|pinv)"
            )
        v = tick.resolution.v
        x, y, theta = robot.base_pose(q)
        theta_unwrapped = heading.unwrap(theta)
        if not np.all(np.isfinite(v)):
            return "failed", (
                f"{when}: the commanded velocity is not finite ({v.tolist()}); "
                "the run stopped there"
            )
        try:
            step = tracking.advance(q, v_meas, v)
        except SimulationError as exc:
            return "failed", f"{when}: {exc}"
        if observe is not None:  # mean end-effector speed along the path over the tick
            speed = float(tick.sample.tangent @ (tick.J @ (0.5 * (v_meas + step.v))))
            observe(tick.s_d, speed, tick.sample.curvature, step.bus_power)
        _record(log, k * T0, q, v_meas, tick, step, (x, y, theta_unwrapped), sim)
        if progress is not None and k % PROGRESS_EVERY == 0:
            progress(tick.s_d)
        if tick.s_d >= target:
            return "completed", None
        if path.end_reached(tick.s_d) or landed:
            return "end-of-path", None
        if stall.stalled(tick.s_d):
            logger.warning(
                "progress stalled at s = %.3f m after %.1f s; stopping", tick.s_d, k * T0
            )
            return "stalled", None
        q, v_meas = step.q, step.v
        landed = path.end_reached(tick.s_d + tick.v_d * T0)
        s_prev = tick.s_d
        v_prev = v
        k += 1
    return "completed", None


class _Heading:
    """Unwraps the base's heading θ tick by tick."""

    def __init__(self, theta: float) -> None:
        self._previous = theta
        self._unwrapped = theta

    def unwrap(self, theta: float) -> float:
        self._unwrapped += math.remainder(theta - self._previous, math.tau)
        self._previous = theta
        return self._unwrapped


def _record(
    log: TickLog,
    t: float,
    q: np.ndarray,
    v_meas: np.ndarray,
    tick: Tick,
    step: Advance,
    base: tuple[float, float, float],
    sim: Simulation,
) -> None:
    """Log one tick (the columns of :data:`mmqp.results.columns.COLUMNS`)."""
    res, robot, metered = tick.resolution, sim.robot, sim.tracking.metered
    extras = {}
    if metered:
        extras = dict(
            v_ref=step.v_ref, tau_m=step.tau_m, bus_current=step.bus_current,
            bus_power=step.bus_power, energy=step.energy,
        )  # fmt: skip
    log.append(
        **extras,
        t=t, q=q, v_c=res.v, v=v_meas if metered else res.v, v0=tick.v0,
        h=tick.h, h_d=tick.sample.point,
        s_d=tick.s_d, curvature=tick.sample.curvature, v_d=tick.v_d,
        base=base, w=robot.manipulability(tick.J),
        w_arm=robot.arm_manipulability(tick.J),
        solve_time=res.solve_time, active=res.active,
        slack=0.0 if res.slack is None else res.slack,
        status=Status.code_of(res.status),
    )  # fmt: skip


def _make_run(
    sim: Simulation, arrays: Mapping[str, np.ndarray], status: str, energy: dict[str, Any] | None
) -> Run:
    robot, path = sim.robot, sim.path
    table = robot.actuators() if energy is not None else None
    if energy is not None and table is not None and table.estimated:
        energy = {**energy, "actuators": ESTIMATED}  # every summary says so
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
    if path.smoothing is not None:
        summary = dataclasses.replace(
            summary,
            path_noise=path.smoothing.noise,
            path_smoothing_rms=path.smoothing.rms_deviation,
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
        "numerics": numerics(),
        **robot_meta(robot),
    }
    return Run(sim.scenario.to_dict(), arrays, summary, meta)
