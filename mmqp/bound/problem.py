"""The bound's nonlinear program: direct multiple shooting on the reduced model, by Ipopt.

N intervals of one free duration T/N each. Decision variables: at the N + 1 nodes the
base pose (x, y, θ), the arm joints, the velocity v = [u, ω, q̇_arm] and the progress s
along the path; on each interval the acceleration a (held); and T. Constraints:

* dynamics: v_{k+1} = v_k + a_k T/N; the arm joints and θ by the trapezoid (exact for
  a held acceleration); x, y by the midpoint rule on the heading;
* start at the given configuration at rest; progress from s_0 to s_0 + D, monotone,
  at most v_max per second (the speed cap of every speed law);
* tracking: ‖h(q) − p(s)‖ ≤ tolerance at every node and interval midpoint, h the
  symbolic end effector and p the path (a cubic B-spline through the path sampled
  every :data:`PATH_STEP` metres);
* limits: |v| within the robot's velocity limits, every motor's output speed |A v|
  within its speed limit (the wheel speeds on the effective track), |a| within the
  acceleration limits, the arm joints within their ranges.

Cost: Σ_k P(midpoint state, a_k)·T/N, P the reduced model's smoothed bus power
(:meth:`mmqp.bound.model.ReducedModel.bus_power`), plus a tiny acceleration
regulariser (:data:`ACCEL_REGULARISER`) that only picks among equal-energy motions.
"""

from __future__ import annotations

import contextlib
import logging
import math
import signal
import threading
import time
from collections.abc import Callable, Iterator
from dataclasses import dataclass
from typing import TYPE_CHECKING, Any, NamedTuple

import numpy as np

from .casadi_import import require_casadi

if TYPE_CHECKING:
    from ..path.path import Path
    from .model import ReducedModel

__all__ = [
    "ACCEL_REGULARISER",
    "DEFAULT_TOLERANCE",
    "PATH_STEP",
    "BoundLimits",
    "BoundSettings",
    "BoundSolution",
    "Trajectory",
    "solve_bound",
]

logger = logging.getLogger(__name__)

#: Default tracking tolerance: the largest distance of the end effector from its
#: path point [m]; the paper law's largest error on the compare presets is 4–5 mm.
DEFAULT_TOLERANCE = 0.005

#: Default number of intervals per metre of path.
INTERVALS_PER_METRE = 20.0

#: Fewest intervals of a bound.
MIN_INTERVALS = 20

#: Where inside each interval the tracking tolerance is also imposed [-].
TRACKING_FRACTIONS = (0.25, 0.5, 0.75)

#: Spacing of the path samples the B-spline interpolates [m].
PATH_STEP = 0.01

#: Weight of Σ‖a‖² T/N in the cost [J·s³/m² or J·s³/rad²]: a tie-breaker only.
ACCEL_REGULARISER = 1e-4

#: Default Ipopt iteration limit and convergence tolerance.
DEFAULT_MAX_ITER = 400
DEFAULT_SOLVER_TOL = 1e-6

#: Ipopt's "acceptable" stop: this (scaled) optimality error held for ACCEPTABLE_ITER
#: iterations in a row (status Solved_To_Acceptable_Level).
ACCEPTABLE_TOL = 1e-4
ACCEPTABLE_ITER = 10

#: Ipopt statuses that count as converged.
CONVERGED_STATUSES = ("Solve_Succeeded", "Solved_To_Acceptable_Level")

#: Bounds of the free duration, as multiples of the warm start's [-].
DURATION_RANGE = (0.25, 4.0)


@dataclass(frozen=True)
class BoundSettings:
    """What the bound solves for (units SI).

    Attributes:
        distance: Progress along the path to cover [m], > 0.
        v_max: Speed cap of the progress along the path [m/s], > 0.
        tolerance: Largest end-effector distance from its path point [m], > 0.
        intervals: Number of shooting intervals N (None: 20 per metre, at least 20).
        max_iter: Ipopt's iteration limit.
        solver_tol: Ipopt's convergence tolerance.
    """

    distance: float
    v_max: float
    tolerance: float = DEFAULT_TOLERANCE
    intervals: int | None = None
    max_iter: int = DEFAULT_MAX_ITER
    solver_tol: float = DEFAULT_SOLVER_TOL

    @property
    def n_intervals(self) -> int:
        """N, the number of intervals."""
        if self.intervals is not None:
            return int(self.intervals)
        return max(MIN_INTERVALS, math.ceil(INTERVALS_PER_METRE * self.distance))


class BoundLimits(NamedTuple):
    """The limits the bound respects.

    Attributes:
        velocity: (n,) largest |v_i| [m/s, rad/s].
        accel: (n,) largest |a_i| [m/s², rad/s²].
        motor_speed: (n_act,) largest motor output speed [rad/s].
        arm_lower: (n_arm,) arm position limits [rad or m].
        arm_upper: (n_arm,) arm position limits [rad or m].
    """

    velocity: np.ndarray
    accel: np.ndarray
    motor_speed: np.ndarray
    arm_lower: np.ndarray
    arm_upper: np.ndarray


class Trajectory(NamedTuple):
    """A motion at N + 1 nodes (a held acceleration on each of the N intervals).

    Attributes:
        t: (N + 1,) node times [s], evenly spaced from 0.
        pose: (N + 1, 3) base pose x, y [m], θ [rad] (unwrapped).
        q_arm: (N + 1, n_arm) arm joints [rad or m].
        v: (N + 1, n) velocity [u, ω, q̇_arm].
        a: (N, n) acceleration held on each interval.
        s: (N + 1,) progress along the path (unwrapped arc length) [m].
    """

    t: np.ndarray
    pose: np.ndarray
    q_arm: np.ndarray
    v: np.ndarray
    a: np.ndarray
    s: np.ndarray


class BoundSolution(NamedTuple):
    """What Ipopt returned.

    Attributes:
        trajectory: The optimal motion, or the best iterate when Ipopt did not converge.
        status: Ipopt's return status (``Solve_Succeeded``, ``Maximum_Iterations_Exceeded``,
            ``Infeasible_Problem_Detected``, ``interrupted``...).
        success: Whether Ipopt converged.
        iterations: Ipopt iterations.
        solve_time: Wall time of the solve [s].
        cost: The solver's cost at the returned motion [J] (smoothed model).
    """

    trajectory: Trajectory
    status: str
    success: bool
    iterations: int
    solve_time: float
    cost: float


def _path_function(ca: Any, path: Path, s0: float, distance: float) -> Any:
    """A B-spline p(s) (3,) through the path sampled every PATH_STEP over the stretch."""
    margin = 0.5
    lo, hi = s0 - margin, s0 + distance + margin
    if not path.closed:
        lo, hi = max(lo, 0.0), min(hi, path.length)
    grid = np.linspace(lo, hi, max(4, math.ceil((hi - lo) / PATH_STEP) + 1))
    points = np.array([path.sample(s).point for s in grid])
    return ca.interpolant("path", "bspline", [grid], points.ravel(order="C"))


class _Variables(NamedTuple):
    pose: Any
    q: Any
    v: Any
    a: Any
    s: Any
    T: Any


def _inside(x: _Variables, frac: float, dt: Any) -> tuple[Any, Any, Any, Any]:
    """(pose, q_arm, v, s) at ``frac`` of every interval, each with N columns.

    The held acceleration's exact motion for v, the arm joints and θ; x, y and s
    linearly between the nodes (as :func:`mmqp.bound.to_run.motion_at`).
    """
    tau = frac * dt
    v0, a = x.v[:, :-1], x.a
    v = v0 + tau * a
    step = tau * v0 + 0.5 * tau * tau * a
    q = x.q[:, :-1] + step[2:, :]
    theta = x.pose[2, :-1] + step[1, :]
    xy = (1.0 - frac) * x.pose[:2, :-1] + frac * x.pose[:2, 1:]
    s = (1.0 - frac) * x.s[:-1] + frac * x.s[1:]
    return _vertcat(xy, theta), q, v, s


def _vertcat(*parts: Any) -> Any:
    return require_casadi().vertcat(*parts)


def _constrain(
    opti: Any, ca: Any, x: _Variables, model: ReducedModel, path_fn: Any,
    start: tuple[np.ndarray, float], limits: BoundLimits, settings: BoundSettings,
    start_velocity: np.ndarray | None = None,
) -> Any:  # fmt: skip
    """Add every constraint of the module docstring; return the cost.

    ``start_velocity`` (n,) replaces the start at rest (a window of :mod:`mmqp.plan`
    that continues the previous one).
    """
    N = settings.n_intervals
    dt = x.T / N
    q0, s0 = start
    robot = model.robot
    pose0 = np.array(robot.base_pose(q0))
    opti.subject_to(x.pose[:, 0] == pose0)
    opti.subject_to(x.q[:, 0] == robot.arm_configuration(q0))
    v_start = 0 if start_velocity is None else np.asarray(start_velocity, dtype=float)
    opti.subject_to(x.v[:, 0] == v_start)
    opti.subject_to(x.s[0] == s0)
    opti.subject_to(x.s[N] == s0 + settings.distance)
    opti.subject_to(x.v[:, 1:] == x.v[:, :-1] + dt * x.a)
    v_mid = 0.5 * (x.v[:, 1:] + x.v[:, :-1])
    opti.subject_to(x.q[:, 1:] == x.q[:, :-1] + dt * v_mid[2:, :])
    opti.subject_to(x.pose[2, 1:] == x.pose[2, :-1] + dt * v_mid[1, :])
    heading = 0.5 * (x.pose[2, 1:] + x.pose[2, :-1])
    opti.subject_to(x.pose[0, 1:] == x.pose[0, :-1] + dt * v_mid[0, :] * ca.cos(heading))
    opti.subject_to(x.pose[1, 1:] == x.pose[1, :-1] + dt * v_mid[0, :] * ca.sin(heading))
    ds = x.s[1:] - x.s[:-1]
    opti.subject_to(ds >= 0)
    opti.subject_to(ds <= settings.v_max * dt)
    # Tracking at the nodes and at TRACKING_FRACTIONS of every interval.
    tol2 = settings.tolerance**2
    err = model.kin.ee.map(N + 1)(x.pose, x.q) - path_fn.map(N + 1)(x.s.T)
    opti.subject_to(ca.sum1(err * err) <= tol2)
    ee, p = model.kin.ee.map(N), path_fn.map(N)
    for frac in TRACKING_FRACTIONS:
        pose, q, _, s = _inside(x, frac, dt)
        err = ee(pose, q) - p(s.T)
        opti.subject_to(ca.sum1(err * err) <= tol2)
    # Limits.
    vel = np.asarray(limits.velocity, dtype=float).reshape(-1, 1)
    acc = np.asarray(limits.accel, dtype=float).reshape(-1, 1)
    motor = np.asarray(limits.motor_speed, dtype=float).reshape(-1, 1)
    opti.subject_to(opti.bounded(-vel, x.v, vel))
    opti.subject_to(opti.bounded(-acc, x.a, acc))
    A = ca.DM(np.asarray(model.drive.A))
    opti.subject_to(opti.bounded(-motor, A @ x.v, motor))
    lower = np.asarray(limits.arm_lower, dtype=float).reshape(-1, 1)
    upper = np.asarray(limits.arm_upper, dtype=float).reshape(-1, 1)
    opti.subject_to(opti.bounded(lower, x.q, upper))
    # Cost: the smoothed bus power at each interval's midpoint, times its duration.
    pose_mid, q_mid, v_mid, _ = _inside(x, 0.5, dt)
    P, Q = ca.SX.sym("p", 3), ca.SX.sym("q", robot.arm_dofs)
    V, Acc = ca.SX.sym("v", robot.n), ca.SX.sym("a", robot.n)
    power = ca.Function("P", [P, Q, V, Acc], [model.bus_power(ca, P, Q, V, Acc)]).map(N)
    energy = ca.sum2(power(pose_mid, q_mid, v_mid, x.a)) * dt
    return energy + ACCEL_REGULARISER * ca.sum2(ca.sum1(x.a * x.a)) * dt


def _initial_guess(opti: Any, x: _Variables, warm: Trajectory) -> None:
    opti.set_initial(x.pose, warm.pose.T)
    opti.set_initial(x.q, warm.q_arm.T)
    opti.set_initial(x.v, warm.v.T)
    opti.set_initial(x.a, warm.a.T)
    opti.set_initial(x.s, warm.s)
    opti.set_initial(x.T, float(warm.t[-1]))


def _trajectory(value: Any, x: _Variables) -> Trajectory:
    T = float(value(x.T))
    pose = np.atleast_2d(np.array(value(x.pose))).T
    N = pose.shape[0] - 1
    return Trajectory(
        t=np.linspace(0.0, T, N + 1),
        pose=pose,
        q_arm=np.atleast_2d(np.array(value(x.q))).T,
        v=np.atleast_2d(np.array(value(x.v))).T,
        a=np.atleast_2d(np.array(value(x.a))).T,
        s=np.array(value(x.s)).ravel(),
    )


def _ipopt_options(settings: BoundSettings) -> dict[str, Any]:
    return {
        "max_iter": settings.max_iter,
        "tol": settings.solver_tol,
        "print_level": 0,
        "sb": "yes",
        "mu_strategy": "adaptive",
        # Stop once the cost has settled (ACCEPTABLE_* below) but never on a looser
        # feasibility than the strict test's: the constraints hold to solver_tol.
        "acceptable_tol": ACCEPTABLE_TOL,
        "acceptable_iter": ACCEPTABLE_ITER,
        "acceptable_constr_viol_tol": settings.solver_tol,
    }


def solve_bound(
    model: ReducedModel,
    path: Path,
    start: tuple[np.ndarray, float],
    limits: BoundLimits,
    settings: BoundSettings,
    warm: Trajectory,
    progress: Callable[[int], None] | None = None,
    start_velocity: np.ndarray | None = None,
) -> BoundSolution:
    """Solve the bound's program by Ipopt from a warm start.

    Ipopt's iterations are logged at INFO every few iterations. Ctrl-C stops the solve
    and returns the last iterate (status ``interrupted``); so does any failure, with
    Ipopt's own status.

    Args:
        model: The reduced model.
        path: The path.
        start: (q0 (nq,), s0 [m]): the starting configuration (at rest) and progress.
        limits: The limits.
        settings: Distance, cap, tolerance, grid and solver settings.
        warm: The warm start, on N + 1 nodes (:func:`mmqp.bound.warm.warm_trajectory`).
        progress: Called with Ipopt's iteration number after every iteration.
        start_velocity: (n,) the velocity at the start (None: at rest).

    Raises:
        MissingCasadiError: CasADi is not installed.
    """
    ca = require_casadi()
    N = settings.n_intervals
    robot = model.robot
    opti = ca.Opti()
    x = _Variables(
        pose=opti.variable(3, N + 1),
        q=opti.variable(robot.arm_dofs, N + 1),
        v=opti.variable(robot.n, N + 1),
        a=opti.variable(robot.n, N),
        s=opti.variable(1, N + 1),
        T=opti.variable(),
    )
    path_fn = _path_function(ca, path, start[1], settings.distance)
    cost = _constrain(opti, ca, x, model, path_fn, start, limits, settings, start_velocity)
    T_warm = float(warm.t[-1])
    opti.subject_to(opti.bounded(DURATION_RANGE[0] * T_warm, x.T, DURATION_RANGE[1] * T_warm))
    opti.minimize(cost)
    _initial_guess(opti, x, warm)
    opti.solver("ipopt", {"print_time": False}, _ipopt_options(settings))
    best: dict[str, Any] = {"trajectory": warm, "iteration": 0}

    def on_iteration(iteration: int) -> None:
        best["trajectory"] = _trajectory(opti.debug.value, x)
        best["iteration"] = iteration
        if progress is not None:
            progress(iteration)
        if iteration % 10 == 0:
            logger.info(
                "Ipopt iteration %d: cost %.6g J, T %.4g s",
                iteration, float(opti.debug.value(cost)), float(opti.debug.value(x.T)),
            )  # fmt: skip

    opti.callback(on_iteration)
    return _run_ipopt(opti, x, cost, best)


@contextlib.contextmanager
def _noting_interrupts(interrupts: list[int]) -> Iterator[None]:
    """Note each Ctrl-C in ``interrupts`` (then raise it as usual), in the main thread."""
    if threading.current_thread() is not threading.main_thread():
        yield
        return
    previous = signal.getsignal(signal.SIGINT)

    def note(signum: int, frame: Any) -> None:
        interrupts.append(signum)
        raise KeyboardInterrupt

    signal.signal(signal.SIGINT, note)
    try:
        yield
    finally:
        signal.signal(signal.SIGINT, previous)


def _run_ipopt(opti: Any, x: _Variables, cost: Any, best: dict[str, Any]) -> BoundSolution:
    """Solve; on Ctrl-C keep the last iterate the callback saw, on a failure Ipopt's."""
    started = time.perf_counter()
    status, success = "Solve_Succeeded", True
    interrupts: list[int] = []
    try:
        with _noting_interrupts(interrupts):
            solution = opti.solve()
        trajectory = _trajectory(solution.value, x)
        value = float(solution.value(cost))
    except KeyboardInterrupt:
        status, success = "interrupted", False
        trajectory = best["trajectory"]
        value = math.nan
    except RuntimeError:
        status = str(opti.stats().get("return_status", "unknown"))
        if interrupts:
            status = "interrupted"  # CasADi turns Ctrl-C inside Ipopt into an error
        success = status in CONVERGED_STATUSES
        trajectory = _trajectory(opti.debug.value, x)
        value = float(opti.debug.value(cost))
    elapsed = time.perf_counter() - started
    stats = opti.stats()
    iterations = int(stats.get("iter_count", best["iteration"]))
    if success:
        status = str(stats.get("return_status", status))
    return BoundSolution(trajectory, status, success, iterations, elapsed, value)
