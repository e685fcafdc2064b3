"""``planned``: track the plan in closed loop.

Two registered kinds that work together (``speed_law = "planned"``,
``secondary = "planned"``), under any resolver (``pinv`` is eq. 11):

* :class:`PlannedSpeed`: the plan's timing as the speed law, v_d(s) = ṡ of the plan at
  the progress s of the nearest path point (indexed by progress, not by time, so a
  robot that lags is not hurried on);
* :class:`PlannedSecondary`: the plan's velocity [u, ω, q̇_arm] at s as v0. Under
  eq. (11), v = J⁺b + (I − J⁺J)v0 and J v0 ≈ v_d t̂ on the plan, so the command is the
  plan's velocity plus J⁺ W(h̃)h̃/T0: the plan's feed-forward with eq. (11)'s feedback on
  the end-effector error.

When the plan does not converge, both fall back to the paper's law (ROC speed law,
eq. 13 secondary) with one warning naming Ipopt's status; beyond the plan's end the
speed law is the ROC law too.
"""

from __future__ import annotations

import logging
from typing import TYPE_CHECKING

import numpy as np

from ..secondary.base import Secondary
from ..speed.base import SpeedLaw
from ..speed.laws import CurvatureSpeed

if TYPE_CHECKING:
    from ..path.path import Path, PathSample
    from ..robot.robot import Robot
    from ..scenario import Scenario
    from .windows import Plan

__all__ = [
    "PlannedSecondary",
    "PlannedSpeed",
    "make_planned_secondary",
    "make_planned_speed",
    "node_speeds",
]

logger = logging.getLogger(__name__)

_warned: set[tuple[str, str]] = set()


def node_speeds(plan: Plan) -> np.ndarray:
    """The plan's progress rate ṡ (M + 1,) [m/s] at its nodes.

    The mean rate of the adjacent intervals (of the first and last interval at the
    ends: the start is at rest, but its first interval's mean rate starts the robot).
    """
    rate = np.diff(plan.s) / np.maximum(np.diff(plan.t), 1e-12)
    out = np.empty(plan.s.shape[0])
    out[0], out[-1] = rate[0], rate[-1]
    out[1:-1] = 0.5 * (rate[:-1] + rate[1:])
    return out


def _progress(plan: Plan) -> np.ndarray:
    """The plan's progress (M + 1,) made strictly increasing for interpolation [m]."""
    s = np.maximum.accumulate(np.asarray(plan.s, dtype=float))
    return s + 1e-12 * np.arange(s.shape[0])


class PlannedSpeed(SpeedLaw):
    """v_d(s): the plan's progress rate at the nearest point's progress s.

    Args:
        plan: The plan.
        fallback: The law beyond the plan's end (the paper's ROC law).
    """

    def __init__(self, plan: Plan, fallback: SpeedLaw) -> None:
        self.plan = plan
        self.fallback = fallback
        self.v_max = fallback.v_max
        self._s = _progress(plan)
        self._rate = node_speeds(plan)

    def __call__(self, curvature: float) -> float:
        """The fallback's speed [m/s] (the plan is read by progress, :meth:`at`)."""
        return self.fallback(curvature)

    def at(self, s: float, curvature: float) -> float:
        """Return v_d [m/s] at progress s [m]: the plan's rate, or the fallback's past its end."""
        if s > self._s[-1]:
            return self.fallback(curvature)
        return float(np.interp(s, self._s, self._rate))


class PlannedSecondary(Secondary):
    """v0(s): the plan's velocity (n,) at the nearest point's progress s.

    Args:
        plan: The plan.
    """

    def __init__(self, plan: Plan) -> None:
        self.plan = plan
        self._s = _progress(plan)
        self._v = np.asarray(plan.v, dtype=float)

    def start_posture(self) -> np.ndarray | None:
        """The plan's starting arm posture (n_arm,)."""
        return np.array(self.plan.q_arm[0], dtype=float)

    def __call__(
        self, robot: Robot, q: np.ndarray, J: np.ndarray, sample: PathSample
    ) -> np.ndarray:
        """Return the plan's velocity (n,) at the sample's progress (its last past the end)."""
        s = min(max(float(sample.s), self._s[0]), self._s[-1])
        return np.array([np.interp(s, self._s, self._v[:, j]) for j in range(self._v.shape[1])])


def _usable_plan(scenario: Scenario) -> Plan | None:
    """The scenario's plan, or None (one warning with Ipopt's status) if it did not converge."""
    from .make import plan_for

    plan = plan_for(scenario)
    if plan.converged:
        return plan
    where = plan.failed_at
    key = (scenario.path, plan.status)
    if key not in _warned:
        _warned.add(key)
        logger.warning(
            "planned: the plan of path %r did not converge (Ipopt status %s in the window "
            "at %.2f m); running the paper's law (roc speed law, paper secondary) instead",
            scenario.path, plan.status, where,
        )  # fmt: skip
    return None


def make_planned_speed(scenario: Scenario) -> SpeedLaw:
    """The plan's timing as the speed law (the ROC law if the plan did not converge)."""
    fallback = CurvatureSpeed(scenario.v_max, scenario.k)
    plan = _usable_plan(scenario)
    return fallback if plan is None else PlannedSpeed(plan, fallback)


def make_planned_secondary(scenario: Scenario, robot: Robot, path: Path) -> Secondary:
    """The plan's velocity as v0 (eq. 13's secondary if the plan did not converge)."""
    plan = _usable_plan(scenario)
    if plan is None:
        from ..secondary.objectives import make_paper

        return make_paper(scenario, robot, path)
    return PlannedSecondary(plan)
