"""The whole-path plan: the bound's program solved window by window, with warm starts.

The path from s = 0 to the scenario's distance D is cut into windows of
:attr:`PlanSettings.window` metres. Each window is the program of
:mod:`mmqp.bound.problem` (the meter's own power as the cost, the ground model, the
joint, motor and acceleration limits, the path as a tube) from the state the previous
window reached at its commit point, with its end velocity free. Only its first
``window − overlap`` metres are kept; the overlap stops the free end (a window that
would brake to a stop at its end, say) from shaping the motion that is kept. The cost of
a window does not depend on D, so the plan's cost grows linearly with distance.

The initial guess of every window is one pseudo-inverse run at constant speed over the
whole distance (kinematic plant), cut at the window's progress and shifted to the
state the plan has reached.
"""

from __future__ import annotations

import dataclasses
import logging
import math
import time
from dataclasses import dataclass
from typing import TYPE_CHECKING, NamedTuple

import numpy as np

from ..checks import check_number

if TYPE_CHECKING:
    from ..bound.model import ReducedModel
    from ..bound.problem import BoundLimits, Trajectory
    from ..build import Simulation
    from ..results.run import Run
    from ..scenario import Scenario

__all__ = [
    "CONTROLLER_FIELDS",
    "DEFAULT_OVERLAP",
    "DEFAULT_PLAN_TOLERANCE",
    "DEFAULT_WINDOW",
    "Plan",
    "PlanSettings",
    "WindowReport",
    "plan_limits",
    "plan_scenario",
    "solve_plan",
]

logger = logging.getLogger(__name__)

#: Default window length [m].
DEFAULT_WINDOW = 3.0

#: Default overlap of consecutive windows [m] (the part of each window thrown away).
DEFAULT_OVERLAP = 1.0

#: Default tube: the largest end-effector distance from its path point in the plan [m].
#: Below the paper law's largest error on every compare preset (1.2–6.4 mm), so that a
#: controller tracking the plan is held to the fairness rule by the plan itself.
DEFAULT_PLAN_TOLERANCE = 0.001

#: A window whose start is farther from the path than the tube is solved in a tube this
#: much wider than the start's distance [m] (the program's B-spline path is µm off).
START_MARGIN = 2e-5

#: Width of the tube a failed window is tried again in, as a multiple of the tube [-].
RETRY_TUBE = 2.0

#: Length of the window tried again, as a fraction of the window, when one fails [-].
RETRY_FRACTION = 0.7

#: Default number of intervals per metre of each window (the bound: 20; at 10 the 6 m
#: ellipse plan costs +0.5 % energy and a fifth of the time, docs/planner.md).
DEFAULT_INTERVALS_PER_METRE = 10.0


@dataclass(frozen=True)
class PlanSettings:
    """How the plan is solved (units SI).

    Attributes:
        window: Length of each window [m], > overlap.
        overlap: Length of each window thrown away [m], ≥ 0.
        tolerance: The tube: largest end-effector distance from the path [m], > 0.
        intervals_per_metre: Shooting intervals per metre of window, > 0.
        max_iter: Ipopt's iteration limit per window.
        solver_tol: Ipopt's convergence tolerance (its KKT test).
    """

    window: float = DEFAULT_WINDOW
    overlap: float = DEFAULT_OVERLAP
    tolerance: float = DEFAULT_PLAN_TOLERANCE
    intervals_per_metre: float = DEFAULT_INTERVALS_PER_METRE
    max_iter: int = 200
    solver_tol: float = 1e-6

    def __post_init__(self) -> None:
        check_number("plan window", self.window, 0.0, low_open=True, unit="m")
        check_number("plan overlap", self.overlap, 0.0, self.window, high_open=True, unit="m")
        check_number("plan tolerance", self.tolerance, 0.0, low_open=True, unit="m")
        check_number("intervals_per_metre", self.intervals_per_metre, 0.0, low_open=True)
        check_number("max_iter", self.max_iter, 1)
        check_number("solver_tol", self.solver_tol, 0.0, low_open=True)


class WindowReport(NamedTuple):
    """How one window was solved.

    Attributes:
        s0: Progress at its start [m]; length: its length [m]; kept: the length kept [m].
        status: Ipopt's status; iterations: its iterations (retries included);
        solve_time: wall time [s]; tolerance: the tube it was solved in [m].
    """

    s0: float
    length: float
    kept: float
    status: str
    iterations: int
    solve_time: float
    tolerance: float


class Plan(NamedTuple):
    """The stitched motion: M + 1 nodes, a held acceleration on each of the M intervals.

    Attributes:
        t: (M + 1,) node times [s] (the spacing changes from window to window).
        pose: (M + 1, 3) base pose x, y [m], θ [rad] (unwrapped).
        q_arm: (M + 1, n_arm) arm joints [rad or m].
        v: (M + 1, n) velocity [u, ω, q̇_arm].
        a: (M, n) acceleration held on each interval.
        s: (M + 1,) progress along the path [m].
        pieces: (W + 1,) node index where each kept window starts (and the last node).
        windows: One report per window.
        energy: The plan's energy, the meter's model on its motion [J] (bus scope).
        converged: Whether every window met Ipopt's convergence test.
        plan_time: Wall time of the whole plan [s].
    """

    t: np.ndarray
    pose: np.ndarray
    q_arm: np.ndarray
    v: np.ndarray
    a: np.ndarray
    s: np.ndarray
    pieces: np.ndarray
    windows: tuple[WindowReport, ...]
    energy: float
    converged: bool
    plan_time: float

    @property
    def status(self) -> str:
        """The first non-converged window's Ipopt status, else the last window's."""
        from ..bound.problem import CONVERGED_STATUSES

        for report in self.windows:
            if report.status not in CONVERGED_STATUSES:
                return report.status
        return self.windows[-1].status if self.windows else "empty"

    @property
    def failed_at(self) -> float:
        """Progress [m] where the first non-converged window starts (0 if none)."""
        from ..bound.problem import CONVERGED_STATUSES

        failed = [w.s0 for w in self.windows if w.status not in CONVERGED_STATUSES]
        return float(failed[0]) if failed else 0.0

    def piece(self, i: int) -> Trajectory:
        """The kept part of window i as a :class:`~mmqp.bound.problem.Trajectory` (t from 0)."""
        from ..bound.problem import Trajectory

        lo, hi = int(self.pieces[i]), int(self.pieces[i + 1])
        return Trajectory(
            t=self.t[lo : hi + 1] - self.t[lo],
            pose=self.pose[lo : hi + 1],
            q_arm=self.q_arm[lo : hi + 1],
            v=self.v[lo : hi + 1],
            a=self.a[lo:hi],
            s=self.s[lo : hi + 1],
        )


def plan_limits(sim: Simulation, model: ReducedModel) -> BoundLimits:
    """The limits the plan respects: the bound's (:func:`mmqp.bound.compute.bound_limits`)."""
    from ..bound.compute import bound_limits

    return bound_limits(sim, model)


class _State(NamedTuple):
    """Where the plan has got to: pose (3,) (θ unwrapped), q_arm, v (n,), s [m], t [s]."""

    pose: np.ndarray
    q_arm: np.ndarray
    v: np.ndarray
    s: float
    t: float


def _guess(warm: Run, sim: Simulation, state: _State, length: float, N: int) -> Trajectory:
    """The warm run between progress state.s and state.s + length, on N + 1 nodes.

    The pose is shifted so that the guess starts where the plan is, the heading by the
    offset between the plan's and the warm run's, the progress rescaled to the window.
    """
    from ..bound.problem import Trajectory

    t = np.asarray(warm["t"], dtype=float)
    s = np.asarray(warm["s_d"], dtype=float)
    t0 = float(np.interp(state.s, s, t))
    t1 = float(np.interp(state.s + length, s, t))
    if not t1 > t0:
        t1 = t0 + length / max(sim.scenario.v_max, 1e-9)
    nodes = np.linspace(t0, t1, N + 1)

    def sample(column: np.ndarray) -> np.ndarray:
        column = np.asarray(column, dtype=float).reshape(t.shape[0], -1)
        return np.column_stack([np.interp(nodes, t, column[:, j]) for j in range(column.shape[1])])

    pose = sample(warm["base"])
    pose[:, 2] = np.unwrap(pose[:, 2])
    pose += state.pose - pose[0]
    q_arm = sample(warm["q"])[:, sim.robot.arm_q_index]
    q_arm += state.q_arm - q_arm[0]
    q_arm = np.clip(q_arm, sim.robot.arm_lower, sim.robot.arm_upper)
    v = sample(warm["v"])
    v[0] = state.v
    ss = np.linspace(state.s, state.s + length, N + 1)
    dt = (t1 - t0) / N
    return Trajectory(t=nodes - t0, pose=pose, q_arm=q_arm, v=v, a=np.diff(v, axis=0) / dt, s=ss)


def _solve_window(
    sim: Simulation, model: ReducedModel, limits: BoundLimits, warm: Run, state: _State,
    length: float, settings: PlanSettings,
) -> tuple[Trajectory, WindowReport]:  # fmt: skip
    """Solve one window from ``state``; return its motion (θ unwrapped) and its report."""
    from ..bound.problem import BoundSettings, solve_bound

    N = max(4, math.ceil(settings.intervals_per_metre * length))
    robot = sim.robot
    x, y, theta = (float(c) for c in state.pose)
    q0 = robot.configuration(x, y, theta, state.q_arm)
    # The program holds its start node in the tube too: a start that a wider retry left
    # outside the tube widens this window's tube to it (else it is infeasible).
    start_error = float(np.linalg.norm(robot.fk(q0) - sim.path.sample(state.s).point))
    tolerance = max(settings.tolerance, start_error + START_MARGIN)
    bound_settings = BoundSettings(
        distance=length,
        v_max=sim.scenario.v_max,
        tolerance=tolerance,
        intervals=N,
        max_iter=settings.max_iter,
        solver_tol=settings.solver_tol,
    )
    guess = _guess(warm, sim, state, length, N)
    wrapped = robot.base_pose(q0)[2]
    offset = theta - wrapped  # the bound starts from the wrapped heading
    guess = guess._replace(pose=guess.pose - np.array([0.0, 0.0, offset]))
    solution = solve_bound(
        model, sim.path, (q0, state.s), limits, bound_settings, guess, start_velocity=state.v
    )
    traj = solution.trajectory
    traj = traj._replace(pose=traj.pose + np.array([0.0, 0.0, offset]))
    report = WindowReport(
        state.s, length, length, solution.status, solution.iterations, solution.solve_time,
        tolerance,
    )  # fmt: skip
    return traj, report


def _retries(settings: PlanSettings, length: float, last: bool) -> tuple[PlanSettings, ...]:
    """The settings a failed window is tried again with, in order.

    First the same window in a tube :data:`RETRY_TUBE` times as wide (measured: the
    30 m ellipse's window at 16.18 m fails at 1 mm and converges in 68 iterations at
    2 mm), then, unless it is the last, a window :data:`RETRY_FRACTION` times as long.
    """
    wider = dataclasses.replace(settings, tolerance=RETRY_TUBE * settings.tolerance)
    if last:
        return (wider,)
    shorter = max(RETRY_FRACTION * length, settings.overlap + 0.1)
    return (
        dataclasses.replace(wider, window=length),
        dataclasses.replace(settings, window=shorter),
    )


def _cut(traj: Trajectory, s_keep: float) -> int:
    """The first node index whose progress reaches s_keep (at least 1)."""
    reached = np.flatnonzero(traj.s >= s_keep - 1e-9)
    return int(max(1, reached[0] if reached.size else traj.s.shape[0] - 1))


def _piece_energy(model: ReducedModel, sim: Simulation, piece: Trajectory) -> float:
    """The meter's energy on one kept piece [J] (the bound's own metering)."""
    from ..bound.to_run import bound_run

    run = bound_run(
        model, sim.path, piece, scenario=sim.scenario.to_dict(), meta={}, status="completed"
    )
    energy = run.summary.energy
    return float(energy["energy"]) if energy is not None else math.nan


def solve_plan(sim: Simulation, model: ReducedModel, warm: Run, settings: PlanSettings) -> Plan:
    """Plan the motion from sim.q0 (at rest) to progress ``sim.scenario.distance``.

    Args:
        sim: The built simulation (robot, path, start, the dynamic plant's constants).
        model: Its reduced model (:func:`mmqp.bound.compute.reduced_model`).
        warm: A pinv + constant run over the distance (kinematic plant): the guess.
        settings: Windows, tube and solver settings.
    """
    from ..bound.problem import CONVERGED_STATUSES

    started = time.perf_counter()
    robot = sim.robot
    distance = float(sim.scenario.distance or sim.path.length)
    limits = plan_limits(sim, model)
    state = _State(
        np.array(robot.base_pose(sim.q0)), robot.arm_configuration(sim.q0).copy(),
        np.zeros(robot.n), 0.0, 0.0,
    )  # fmt: skip
    parts: list[tuple[Trajectory, int, float]] = []
    reports: list[WindowReport] = []
    while state.s < distance - 1e-9:
        remaining = distance - state.s
        last = remaining <= settings.window + 1e-9
        length = remaining if last else settings.window
        traj, report = _solve_window(sim, model, limits, warm, state, length, settings)
        for retry in _retries(settings, length, last):
            if report.status in CONVERGED_STATUSES:
                break
            logger.info("plan: window at %.2f m: %s; retrying (%s)", state.s, report.status, retry)
            length = retry.window if not last else length
            traj, again = _solve_window(sim, model, limits, warm, state, length, retry)
            report = again._replace(
                iterations=report.iterations + again.iterations,
                solve_time=report.solve_time + again.solve_time,
            )
        k = traj.s.shape[0] - 1 if last else _cut(traj, state.s + length - settings.overlap)
        reports.append(report._replace(kept=float(traj.s[k] - state.s)))
        logger.info(
            "plan: window at %.2f m, %s after %d iterations (%.2f s)",
            state.s, report.status, report.iterations, report.solve_time,
        )  # fmt: skip
        parts.append((traj, k, state.t))
        state = _State(
            traj.pose[k].copy(), traj.q_arm[k].copy(), traj.v[k].copy(), float(traj.s[k]),
            state.t + float(traj.t[k]),
        )  # fmt: skip
        if report.status not in CONVERGED_STATUSES:
            break
    plan = _stitch(parts, reports, time.perf_counter() - started)
    energy = sum(_piece_energy(model, sim, plan.piece(i)) for i in range(len(parts)))
    return plan._replace(energy=float(energy), plan_time=time.perf_counter() - started)


def _stitch(
    parts: list[tuple[Trajectory, int, float]], reports: list[WindowReport], elapsed: float
) -> Plan:
    """Concatenate the kept parts of the windows into one plan."""
    from ..bound.problem import CONVERGED_STATUSES

    t, pose, q_arm, v, a, s, pieces = [], [], [], [], [], [], [0]
    for i, (traj, k, t_start) in enumerate(parts):
        stop = k + 1 if i == len(parts) - 1 else k  # the next window starts at node k
        t.append(t_start + traj.t[:stop])
        pose.append(traj.pose[:stop])
        q_arm.append(traj.q_arm[:stop])
        v.append(traj.v[:stop])
        s.append(traj.s[:stop])
        a.append(traj.a[:k])
        pieces.append(pieces[-1] + k)
    converged = bool(reports) and all(r.status in CONVERGED_STATUSES for r in reports)
    return Plan(
        t=np.concatenate(t), pose=np.concatenate(pose), q_arm=np.concatenate(q_arm),
        v=np.concatenate(v), a=np.concatenate(a), s=np.concatenate(s),
        pieces=np.array(pieces, dtype=int), windows=tuple(reports), energy=math.nan,
        converged=converged, plan_time=elapsed,
    )  # fmt: skip


#: Scenario fields that only the controller reads: the planner builds its simulation
#: with their defaults, so that neither its guess nor its cache key depends on them.
CONTROLLER_FIELDS = (
    "speed_law", "k", "forgetting", "online_prior", "prior_params", "error_budget",
    "duration", "gains", "resolver", "solver", "weights", "platform_weight",
    "power_v0_weight", "slack", "fallback", "mpc_horizon", "mpc_steps", "mpc_proximal",
    "mpc_speed", "compensation", "W_v", "secondary", "damping", "saturate",
)  # fmt: skip


def plan_scenario(scenario: Scenario) -> Scenario:
    """The scenario the planner builds: the dynamic plant, the controller's defaults.

    The controller's fields (:data:`CONTROLLER_FIELDS`) are reset to their defaults and
    the secondary to ``none`` (the default start posture), the plant to ``dynamic``.
    """
    from ..scenario import Scenario

    defaults = Scenario()
    reset = {name: getattr(defaults, name) for name in CONTROLLER_FIELDS}
    reset.update(speed_law="constant", secondary="none", resolver="pinv", plant="dynamic")
    return dataclasses.replace(scenario, **reset)
