"""The bound's warm start: a pseudo-inverse run at constant speed on the same path."""

from __future__ import annotations

import dataclasses
from typing import TYPE_CHECKING

import numpy as np

from .problem import Trajectory

if TYPE_CHECKING:
    from ..results.run import Run
    from ..robot.robot import Robot
    from ..scenario import Scenario

__all__ = ["WARM_PLANT", "warm_run", "warm_trajectory"]

#: The plant of the warm-start run (perfect tracking: fast, and the bound's own
#: dynamics are velocity-level anyway).
WARM_PLANT = "kinematic"


def warm_run(scenario: Scenario) -> Run:
    """Simulate ``pinv`` + ``constant`` on the scenario's path, robot, cap and distance.

    Args:
        scenario: The bound's scenario (its path, robot, v_max, distance, gains, T0).
    """
    from ..sim import simulate

    warm = dataclasses.replace(
        scenario, resolver="pinv", speed_law="constant", plant=WARM_PLANT, duration=None
    )
    return simulate(warm)


def warm_trajectory(
    run: Run, robot: Robot, intervals: int, distance: float, s0: float = 0.0
) -> Trajectory:
    """Sample a Run at N + 1 evenly spaced times: the bound's initial guess.

    The velocity starts at 0 (the bound starts at rest), the acceleration is the
    velocity's difference quotient, and the progress is rescaled to end at s0 + D.

    Args:
        run: The warm-start Run.
        robot: Its robot (which entries of q are the arm's).
        intervals: N.
        distance: D [m].
        s0: Starting progress [m].
    """
    t = np.asarray(run["t"], dtype=float)
    T = float(t[-1])
    nodes = np.linspace(0.0, T, intervals + 1)

    def sample(column: np.ndarray) -> np.ndarray:
        column = np.asarray(column, dtype=float).reshape(t.shape[0], -1)
        return np.column_stack([np.interp(nodes, t, column[:, j]) for j in range(column.shape[1])])

    q_arm = sample(run["q"])[:, robot.arm_q_index]
    v = sample(run["v"])
    v[0] = 0.0
    s = sample(run["s_d"]).ravel()
    span = s[-1] - s[0]
    s = s0 + (s - s[0]) * (distance / span if span > 0 else 0.0)
    s = np.maximum.accumulate(s)
    dt = T / intervals
    return Trajectory(
        t=nodes,
        pose=sample(run["base"]),
        q_arm=q_arm,
        v=v,
        a=np.diff(v, axis=0) / dt,
        s=s,
    )
