"""The optimal-control lower bound: the least energy to traverse a path (``mmqp bound``).

Direct multiple shooting (CasADi's Opti and Ipopt, the ``[bound]`` extra, imported
lazily) on a reduced model of the robot, a unicycle base plus the arm joints with
acceleration inputs, whose cost is the energy meter's own per-actuator model evaluated
on the reduced dynamics (:mod:`mmqp.bound.model`); warm-started from a pseudo-inverse
run at constant speed; saved as a Run (docs/bound.md).
"""

from __future__ import annotations

from .casadi_import import CASADI_HINT, MissingCasadiError, require_casadi
from .compute import BOUND_KIND, BoundResult, BoundSolveError, compute_bound
from .problem import DEFAULT_TOLERANCE, BoundSettings, BoundSolution, Trajectory
from .replay import MODEL_TOLERANCE, Replay, replay_bound

__all__ = [
    "BOUND_KIND",
    "CASADI_HINT",
    "DEFAULT_TOLERANCE",
    "MODEL_TOLERANCE",
    "BoundResult",
    "BoundSettings",
    "BoundSolution",
    "BoundSolveError",
    "MissingCasadiError",
    "Replay",
    "Trajectory",
    "compute_bound",
    "replay_bound",
    "require_casadi",
]
