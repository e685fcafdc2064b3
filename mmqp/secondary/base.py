"""A secondary objective's interface, :class:`Secondary`, and the registry that names them.

A secondary objective is the velocity v0 that eq. (11) projects into the null
space of the task Jacobian J: ``secondary(robot, q, J, sample) -> v0 (n,)``.

Objectives are looked up by name in :data:`SECONDARIES`; a registered factory
takes ``(scenario, robot, path)`` and returns a :class:`Secondary`. The
package's own objectives (:mod:`mmqp.secondary.objectives`) are registered by
``"module:attribute"``, so that listing the names imports none of them. Other
packages add objectives through the entry-point group ``mmqp.secondaries``.
"""

from __future__ import annotations

from abc import ABC, abstractmethod
from collections.abc import Callable
from typing import TYPE_CHECKING

import numpy as np

from ..registry import Registry

if TYPE_CHECKING:
    from ..path.path import PathSample
    from ..robot.robot import Robot

__all__ = ["SECONDARIES", "Secondary"]


class Secondary(ABC):
    """A secondary velocity v0 for the null space of the task."""

    def start_posture(self) -> np.ndarray | None:
        """Return the arm posture (n_arm,) [rad] a run starts from, or None for the default.

        The default (None) is the posture of maximum manipulability at the
        height of the path's first point.
        """
        return None

    @abstractmethod
    def __call__(
        self, robot: Robot, q: np.ndarray, J: np.ndarray, sample: PathSample
    ) -> np.ndarray:
        """Return v0 (n,) at configuration q (nq,), Jacobian J (3, n) and path sample."""


#: Secondary objectives by name: factory(scenario, robot, path) -> Secondary. (The
#: factory's arguments are not typed here: the Scenario checks its names against
#: this registry, so naming its type would close a circle of imports.)
SECONDARIES: Registry[Callable[..., Secondary]] = Registry(
    "secondary objective", "mmqp.secondaries"
)
SECONDARIES.register(
    "paper",
    "mmqp.secondary.objectives:make_paper",
    doc="Eq. (13): favour arm motion and the posture of maximum manipulability.",
)
SECONDARIES.register(
    "gradient",
    "mmqp.secondary.objectives:make_gradient",
    doc="The gradient of the arm's manipulability.",
)
SECONDARIES.register(
    "none", "mmqp.secondary.objectives:make_none", doc="v0 = 0: the plain minimum-norm law."
)
SECONDARIES.register(
    "planned",
    "mmqp.plan.track:make_planned_secondary",
    doc="the whole-path plan's velocity as v0 (mmqp.plan, docs/planner.md; with speed "
    "law 'planned')",
)
