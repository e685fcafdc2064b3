"""Validation: replay a bound's motion through the dynamic plant and the energy meter.

The bound's velocity, tick by tick, is the reference of the plant's velocity loops
(through the scenario's compensation setting, as any controller's command), open loop:
no controller corrects the drift. The meter's energy on that replay against the bound's
modelled energy is the reduced model's error on the bound's own motion; the replay's
end-effector error says how closely the plant followed it.
"""

from __future__ import annotations

from typing import TYPE_CHECKING, NamedTuple

import numpy as np

from ..errors import ParameterError
from ..plant.base import PLANTS

if TYPE_CHECKING:
    from ..results.run import Run
    from ..robot.robot import Robot
    from ..scenario import Scenario

__all__ = ["MODEL_TOLERANCE", "Replay", "replay_bound"]

#: The bound's stated tolerance: the largest relative error of its modelled energy
#: against the plant and meter on a replay of its own motion that the tests accept
#: (measured: within 2 % on the compare presets, docs/bound.md). A controller "beats the
#: bound" only if it uses less than (1 − MODEL_TOLERANCE) times the bound's energy.
MODEL_TOLERANCE = 0.03


class Replay(NamedTuple):
    """A bound's motion replayed on the dynamic plant.

    Attributes:
        modelled: The bound's energy, the reduced model metered [J].
        metered: The plant and meter's energy on the replay [J].
        relative_error: (modelled − metered) / metered [-].
        max_deviation: Largest distance of the replay's end effector from the bound's [m].
    """

    modelled: float
    metered: float
    relative_error: float
    max_deviation: float


def replay_bound(bound: Run, scenario: Scenario, robot: Robot) -> Replay:
    """Replay ``bound`` (a bound's Run) open loop on the scenario's dynamic plant.

    Args:
        bound: The bound's Run.
        scenario: Its scenario (plant options, parameter set, T0).
        robot: The robot.
    """
    tracking = PLANTS.create("dynamic", scenario, robot)
    q = np.array(bound["q"][0], dtype=float)
    v = tracking.reset(q)
    deviation = 0.0
    commands = bound["v_c"]
    for k in range(commands.shape[0]):
        step = tracking.advance(q, v, np.array(commands[k], dtype=float))
        q, v = step.q, step.v
        if k + 1 < commands.shape[0]:
            h = robot.fk(q)
            deviation = max(deviation, float(np.linalg.norm(h - bound["h"][k + 1])))
    metered = float(tracking.meter.energy)
    energy = bound.summary.energy
    if energy is None:
        raise ParameterError(
            "bound = a Run without an energy summary is not accepted; "
            "accepted: the Run of mmqp bound"
        )
    modelled = float(energy["energy"])
    return Replay(modelled, metered, (modelled - metered) / metered, deviation)
