"""The bound's motion as a Run: sampled every T0, metered by the energy meter itself.

The Run has every column of :data:`mmqp.results.columns.COLUMNS` (the commanded, reference and
measured velocities are the bound's own v), so ``mmqp.results.io`` saves and loads it, ``mmqp
view`` shows and overlays it, and its energy summary has the structure of every metered
Run (bus energy and the other scopes). The motion between nodes is the program's own:
a held acceleration, the arm joints and the heading integrated exactly, the base
position linearly between nodes. The meter integrates :data:`METER_SUBSTEPS` samples per
tick (rectangle rule at their midpoints) of the reduced model's torques.
"""

from __future__ import annotations

import math
from typing import TYPE_CHECKING, Any, NamedTuple

import numpy as np

from ..energy.meter import EnergyMeter
from ..resolve.base import Status
from ..results.run import Run, summarize

if TYPE_CHECKING:
    from ..path.path import Path
    from .model import ReducedModel
    from .problem import Trajectory

__all__ = ["METER_SUBSTEPS", "MotionSamples", "bound_run", "motion_at"]

#: Meter samples per control tick.
METER_SUBSTEPS = 10


class MotionSamples(NamedTuple):
    """A trajectory evaluated at k times.

    Attributes:
        pose: (k, 3) base pose [m, m, rad]; q_arm: (k, n_arm) arm joints;
        v: (k, n) velocity; a: (k, n) acceleration; s: (k,) progress [m].
    """

    pose: np.ndarray
    q_arm: np.ndarray
    v: np.ndarray
    a: np.ndarray
    s: np.ndarray


def motion_at(traj: Trajectory, t: np.ndarray) -> MotionSamples:
    """Evaluate the piecewise motion at times t (k,) [s] in [0, T]."""
    t = np.clip(np.asarray(t, dtype=float), 0.0, traj.t[-1])
    N = traj.a.shape[0]
    h = traj.t[-1] / N
    j = np.minimum((t / h).astype(int), N - 1)
    tau = (t - j * h)[:, None]
    a = traj.a[j]
    v = traj.v[j] + a * tau
    step = traj.v[j] * tau + 0.5 * a * tau * tau
    q_arm = traj.q_arm[j] + step[:, 2:]
    theta = traj.pose[j, 2] + step[:, 1]
    frac = tau[:, 0] / h
    xy = traj.pose[j, :2] * (1.0 - frac[:, None]) + traj.pose[j + 1, :2] * frac[:, None]
    s = traj.s[j] * (1.0 - frac) + traj.s[j + 1] * frac
    return MotionSamples(np.column_stack([xy, theta]), q_arm, v, a, s)


def _tick_arrays(
    model: ReducedModel, path: Path, traj: Trajectory, T0: float
) -> tuple[dict[str, np.ndarray], np.ndarray]:
    """The per-tick kinematic columns; also the tick lengths (K,) [s]."""
    robot = model.robot
    T = float(traj.t[-1])
    K = max(1, math.ceil(T / T0 - 1e-9))
    t = np.arange(K) * T0
    spans = np.minimum(T0, T - t)
    m = motion_at(traj, t)
    q = np.array(
        [robot.configuration(p[0], p[1], p[2], qa) for p, qa in zip(m.pose, m.q_arm, strict=True)]
    )
    h, w, w_arm = np.empty((K, 3)), np.empty(K), np.empty(K)
    for k in range(K):
        h[k], J = robot.kinematics(q[k])
        w[k], w_arm[k] = robot.manipulability(J), robot.arm_manipulability(J)
    s_near = np.empty(K)
    previous = float(m.s[0])
    for k in range(K):  # the nearest path point, as every Run's error is measured
        previous = path.nearest(h[k], previous)
        s_near[k] = previous
    samples = [path.sample(s) for s in s_near]
    v_d = np.gradient(m.s, t) if K > 1 else np.zeros(K)  # the bound's own progress rate
    n = robot.n
    arrays = {
        "t": t,
        "q": q,
        "v_c": m.v,
        "v": m.v,
        "v0": np.zeros((K, n)),
        "h": h,
        "h_d": np.array([p.point for p in samples]),
        "s_d": s_near,
        "curvature": np.array([p.curvature for p in samples]),
        "v_d": v_d,
        "base": m.pose,
        "w": w,
        "w_arm": w_arm,
        "solve_time": np.zeros(K),
        "active": np.zeros((K, n), dtype=bool),
        "slack": np.zeros((K, 3)),
        "status": np.full(K, Status.OK.code, dtype=np.int8),
        "v_ref": m.v,
    }
    return arrays, spans


def _meter(
    model: ReducedModel, traj: Trajectory, arrays: dict[str, np.ndarray], spans: np.ndarray
) -> EnergyMeter:
    """Meter the motion tick by tick; add the metered columns to ``arrays``."""
    meter = EnergyMeter(model.energy)
    K = spans.shape[0]
    n_act = len(meter.names)
    cols = {
        "tau_m": np.empty((K, n_act)),
        "bus_current": np.empty((K, n_act)),
        "bus_power": np.empty(K),
        "energy": np.empty(K),
    }
    frac = (np.arange(METER_SUBSTEPS) + 0.5) / METER_SUBSTEPS
    times = (arrays["t"][:, None] + frac[None, :] * spans[:, None]).ravel()
    m = motion_at(traj, times)
    tau, omega, alpha = model.actuator_samples(m.pose, m.q_arm, m.v, m.a)
    k_t = np.array([spec.k_t for spec in model.energy.table.actuators])
    v_bus = model.energy.bus_voltage
    for k in range(K):
        rows = slice(k * METER_SUBSTEPS, (k + 1) * METER_SUBSTEPS)
        ev = meter.add(tau[rows], omega[rows], alpha[rows], spans[k] / METER_SUBSTEPS)
        cols["tau_m"][k] = (ev.current * k_t).mean(axis=0)
        cols["bus_current"][k] = ev.servo_power.mean(axis=0) / v_bus
        cols["bus_power"][k] = ev.bus_power.mean()
        cols["energy"][k] = meter.energy
    arrays.update(cols)
    return meter


def bound_run(
    model: ReducedModel,
    path: Path,
    traj: Trajectory,
    *,
    scenario: dict[str, Any],
    meta: dict[str, Any],
    status: str,
) -> Run:
    """Return the bound's motion as a metered Run.

    Args:
        model: The reduced model (its energy model meters the motion).
        path: The path.
        traj: The bound's motion.
        scenario: The scenario dict to record.
        meta: The Run's metadata (robot, path, versions; ``kind`` and ``bound`` set by
            the caller).
        status: The Run's status (``completed``, ``failed`` or ``interrupted``).
    """
    T0 = float(scenario["T0"])
    arrays, spans = _tick_arrays(model, path, traj, T0)
    meter = _meter(model, traj, arrays, spans)
    distance = float(traj.s[-1] - traj.s[0])
    robot = model.robot
    summary = summarize(
        arrays,
        energy=meter.summary(max(distance, 0.0)).to_dict(),
        status=status,
        T0=T0,
        path_length=path.length,
        closed=path.closed,
        arm_lower=robot.arm_lower,
        arm_upper=robot.arm_upper,
        velocity_limit=robot.velocity_limit,
        arm_index=robot.arm_q_index,
        s_start=float(traj.s[0]),
    )
    for array in arrays.values():
        array.flags.writeable = False
    return Run(scenario, arrays, summary, meta)
