"""A speed law's interface, :class:`SpeedLaw`, and the registry that names the laws.

The kinematic reference of eq. (6)–(7) feeds forward ``v_d · t̂``, the desired
speed along the unit tangent of the path at the nearest point; a speed law
says what v_d is.

Laws are looked up by name in :data:`SPEED_LAWS`; a registered factory takes
the :class:`~mmqp.scenario.Scenario` and returns a :class:`SpeedLaw`. The
package's own laws are registered by ``"module:attribute"``, so that listing
the names (to check a scenario, to write ``--help``) imports none of them.
Other packages add laws through the entry-point group ``mmqp.speed_laws``.
"""

from __future__ import annotations

from abc import ABC, abstractmethod
from collections.abc import Callable

from ..registry import Registry

__all__ = ["SPEED_LAWS", "SpeedLaw"]


class SpeedLaw(ABC):
    """A desired end-effector speed as a function of the path curvature."""

    v_max: float

    @abstractmethod
    def __call__(self, curvature: float) -> float:
        """Return the desired speed v_d [m/s] at a point of curvature Γ [1/m]."""

    def at(self, s: float, curvature: float) -> float:
        """Return v_d [m/s] at progress s [m] along the path and curvature Γ [1/m].

        Laws of the curvature only (the default) ignore s; a law precomputed
        along the path (``energy``) reads its profile at s.
        """
        return self(curvature)


#: Speed laws by name: factory(scenario) -> SpeedLaw. (The factory's argument is
#: not typed here: the Scenario checks its names against this registry, so naming
#: its type would close a circle of imports.)
SPEED_LAWS: Registry[Callable[..., SpeedLaw]] = Registry("speed law", "mmqp.speed_laws")
SPEED_LAWS.register("constant", "mmqp.speed.laws:make_constant_law", doc="v_max everywhere.")
SPEED_LAWS.register(
    "roc",
    "mmqp.speed.laws:make_roc_law",
    doc="v_max/(1 + k tanh(curvature)): the paper's law, slower in curves.",
)
SPEED_LAWS.register(
    "energy",
    "mmqp.speed.energy.law:make_energy_law",
    doc="the profile along the path minimising the identified energy, within v_max, "
    "the wheels' limits in curves and an acceleration limit (docs/energy-law.md)",
)
SPEED_LAWS.register(
    "energy-online",
    "mmqp.speed.energy.online:make_online_law",
    doc="the energy law whose power model is re-identified from the meter as it runs "
    "(recursive least squares, forgetting), re-planned ahead when it moves "
    "(docs/energy-law.md#online-identification)",
)
SPEED_LAWS.register(
    "planned",
    "mmqp.plan.track:make_planned_speed",
    doc="the whole-path plan's timing (mmqp.plan, docs/planner.md); with secondary "
    "'planned', the plan's velocity as feed-forward under eq. (11)'s feedback",
)
