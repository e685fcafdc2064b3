"""Physical sanity checks of a Scenario against its robot, path and plant.

The Scenario checks each value on its own (T0 > 0, v_max > 0); :func:`check_sanity`
checks what only makes sense together, before any tick runs, so that nonsense
stops in one line (exit 2) instead of running to a "completed" Run that tracked
nothing, or hanging:

* T0 at most :data:`MAX_T0`, and on the dynamic plant a whole number of the
  plant's internal steps;
* v_max at most the platform's forward speed limit (the robot's
  ``velocity_limit[0]``, from the wheel speed), and v_max·T0 at most
  :data:`MAX_TICK_STEP`;
* the estimated tick count (distance / lowest desired speed / T0, or
  duration / T0) at most :data:`MAX_TICKS`.

Every message names the limit and the estimate it was checked against.
"""

from __future__ import annotations

import math
from typing import Any

from .checks import accepted_number, reject
from .errors import ParameterError

__all__ = [
    "MAX_T0",
    "MAX_TICKS",
    "MAX_TICK_STEP",
    "STEP_TOLERANCE",
    "check_sanity",
    "estimated_ticks",
]

#: Longest control period [s]. The resolver's first-order step (eq. 11) and the
#: servos' velocity loops (≈ 8 ms) are tuned for T0 = 50 ms; past 0.2 s the
#: controller sees the end effector too rarely to close the path error (T0 = 100 s
#: ran to an RMS error of 6.9 m).
MAX_T0 = 0.2

#: Longest end-effector step in one control period, v_max·T0 [m]: beyond 10 cm the
#: straight step of a tick cuts the presets' curves (radii down to ~0.5 m).
MAX_TICK_STEP = 0.1

#: Largest estimated number of control ticks. The estimate takes the lowest desired
#: speed, so it is an upper bound; 1e7 ticks is a 100 km run at T0 = 50 ms (a long
#: run stopped by Ctrl-C) and a log of a few GB; T0 = 1e-9 s asked for 4e11 ticks
#: (a hang) and k = 1e300 for 4e303. An unbounded run (no distance, no duration,
#: a closed path) is the user's explicit choice and is not refused.
MAX_TICKS = 10_000_000

#: Relative tolerance of "T0 is a whole number of the plant's internal steps".
STEP_TOLERANCE = 1e-9


def lowest_speed(scenario: Any) -> float:
    """The lowest desired speed of the scenario's speed law [m/s] (ROC: v_max/(1 + k))."""
    if scenario.speed_law == "roc":
        return scenario.v_max / (1.0 + scenario.k)  # tanh Γ <= 1
    return scenario.v_max


def estimated_ticks(scenario: Any, path_length: float, closed: bool) -> float:
    """Estimate the ticks a scenario runs: the tighter of its distance and duration."""
    T0 = scenario.T0
    estimates = []
    if scenario.duration is not None:
        estimates.append(scenario.duration / T0)
    distance = scenario.distance
    if distance is None and not closed:
        distance = path_length
    if distance is not None:
        estimates.append(distance / lowest_speed(scenario) / T0)
    return min(estimates) if estimates else math.inf


def check_sanity(scenario: Any, robot: Any, path: Any, internal_step: float | None) -> None:
    """Refuse a scenario whose values cannot give a meaningful run.

    Args:
        scenario: The settings.
        robot: The robot (its ``velocity_limit[0]`` is the forward speed limit).
        path: The path (its length bounds an open path's run).
        internal_step: The plant's internal step dt [s], or None (kinematic plant).

    Raises:
        ParameterError: T0, v_max or the run's length is out of bounds (one wording).
    """
    T0 = scenario.T0
    if T0 > MAX_T0:
        raise reject("T0", T0, accepted_number(0.0, MAX_T0, low_open=True, unit="s"))
    if internal_step is not None:
        k = round(T0 / internal_step)
        if k < 1 or abs(k * internal_step - T0) > STEP_TOLERANCE * max(T0, internal_step):
            raise reject(
                "T0", T0,
                f"a whole number (>= 1) of the dynamic plant's internal steps "
                f"dt = {internal_step:g} s, e.g. {max(k, 1) * internal_step:g} s",
            )  # fmt: skip
    u_max = float(robot.velocity_limit[0])
    if scenario.v_max > u_max:
        raise reject(
            "v_max", scenario.v_max,
            accepted_number(0.0, u_max, low_open=True, unit="m/s")
            + f" (the platform's forward speed limit of robot {robot.spec.name!r})",
        )  # fmt: skip
    if scenario.v_max * T0 > MAX_TICK_STEP:
        raise reject(
            "v_max", scenario.v_max,
            accepted_number(0.0, MAX_TICK_STEP / T0, low_open=True, unit="m/s")
            + f" at T0 = {T0:g} s (at most {MAX_TICK_STEP:g} m per control tick)",
        )  # fmt: skip
    ticks = estimated_ticks(scenario, path.length, path.closed)
    if math.isfinite(ticks) and ticks > MAX_TICKS:
        raise ParameterError(
            f"the run would take about {ticks:.3g} control ticks (distance / lowest desired "
            f"speed {lowest_speed(scenario):.3g} m/s / T0 = {T0:g} s, or duration / T0), "
            f"more than the {MAX_TICKS:,} accepted; shorten the distance or duration, "
            "raise T0 or v_max, or lower k"
        )
