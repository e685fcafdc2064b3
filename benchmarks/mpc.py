"""Real time of the ``mpc`` resolver: the whole controller tick along a path.

The default robot follows each path with ``--resolver mpc`` (its default horizon
and steps, the matrix's bound families velocity and position) on the kinematic
plant (v = v_c, the state each tick is where the last command took it), and
every ``KinematicController.step`` is timed: nearest point, speed law, eq. (7),
v0, bounds, the horizon's prediction and linearisation, the OSQP solve. The
figure that matters is the p99 against T0: a tick must end within its period.
Target (issue 12): p99 < T0 = 50 ms on every path measured.
"""

from __future__ import annotations

import gc
import math
import time

import numpy as np

from mmqp.build import build
from mmqp.scenario import Scenario

from .common import timing_stats

__all__ = ["MPC_PATHS", "measure_mpc"]

#: Paths timed: experiment 1's ellipse and the chair (the sharpest corners).
MPC_PATHS = ("ellipse", "chair")

#: Slowest mean progress [m/s] a timed run may make before it counts as stalled.
MIN_PROGRESS_SPEED = 0.02


def _ticks(path: str, distance: float) -> tuple[np.ndarray, dict]:
    """Time every controller tick of one kinematic run; return the times [s] and the scenario."""
    scenario = Scenario(
        path=path, resolver="mpc", plant="kinematic", distance=distance,
        limits=("velocity", "position"),
    )  # fmt: skip
    sim = build(scenario)
    ctrl, robot, q = sim.controller, sim.robot, sim.q0
    s_prev, v_prev, times = 0.0, None, []
    max_ticks = math.ceil(distance / (MIN_PROGRESS_SPEED * sim.scenario.T0))
    gc.disable()
    try:
        while s_prev < distance:
            if len(times) >= max_ticks:
                raise RuntimeError(
                    f"mpc bench on {path!r}: {s_prev:.2f} of {distance:g} m after "
                    f"{max_ticks} ticks: the run stalled"
                )
            start = time.perf_counter()
            tick = ctrl.step(q, s_prev, v_prev)
            times.append(time.perf_counter() - start)
            v_prev = tick.resolution.v
            q = robot.integrate(q, v_prev, ctrl.T0)
            s_prev = tick.s_d
    finally:
        gc.enable()
    return np.array(times), scenario.to_dict()


def measure_mpc(distance: float, paths: tuple[str, ...] = MPC_PATHS) -> dict:
    """Time the ``mpc`` controller tick along each path over ``distance`` m.

    Returns:
        Per path: ticks, median/p99/max [µs] and T0; ``worst_p99_ms`` over the paths
        and the target's bound (T0 [ms]).
    """
    rows = {}
    for path in paths:
        times, scenario = _ticks(path, distance)
        stats = timing_stats(times)
        rows[path] = {
            **stats,
            "ticks": int(times.size),
            "max_us": float(times.max() * 1e6),
            "T0_ms": scenario["T0"] * 1e3,
            "horizon_s": scenario["mpc_horizon"],
            "steps": scenario["mpc_steps"],
        }
    worst = max(row["p99_us"] for row in rows.values()) / 1e3
    return {"paths": rows, "distance_m": distance, "worst_p99_ms": worst,
            "T0_ms": Scenario().T0 * 1e3}  # fmt: skip
