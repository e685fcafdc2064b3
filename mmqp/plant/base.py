"""What the simulation loop needs of a plant (:class:`Tracking`), and the registry of plants.

A plant is how the robot follows the kinematic command v_c over one control
period: the loop resets it once, then asks it each tick to advance from the
measured state under v_c, and reads what the period cost (:class:`Advance`).
:mod:`mmqp.plant.tracking` has the two kinds the package ships, ``kinematic``
(perfect tracking) and ``dynamic`` (eq. (24), the servos' loops, the rigid-body
plant and the energy meter).

Kinds are looked up by name in :data:`PLANTS`; a registered factory takes
``(scenario, robot)`` and returns a :class:`Tracking`. The package's own kinds
are registered by ``"module:attribute"``, so that listing the names imports
none of them. Other packages add plants through the entry-point group
``mmqp.plants``.
"""

from __future__ import annotations

from collections.abc import Callable
from typing import TYPE_CHECKING, NamedTuple, Protocol

import numpy as np

from ..registry import Registry

if TYPE_CHECKING:
    from ..energy.summary import EnergySummary

__all__ = ["PLANTS", "Advance", "Tracking"]


class Advance(NamedTuple):
    """The state after one control period and what it cost.

    Attributes:
        q: (nq,) configuration at the end of the period.
        v: (n,) velocity at the end of the period (measured at the next tick).
        v_ref: (n,) the reference given to the velocity loops.
        tau_m: (n_act,) mean motor torque over the period [N·m], or None.
        bus_current: (n_act,) mean current drawn from the bus per servo [A], or None.
        bus_power: Mean bus power over the period [W] (0 when not metered).
        energy: Energy drawn since the start [J] (0 when not metered).
    """

    q: np.ndarray
    v: np.ndarray
    v_ref: np.ndarray
    tau_m: np.ndarray | None
    bus_current: np.ndarray | None
    bus_power: float
    energy: float


class Tracking(Protocol):
    """What :func:`mmqp.sim.simulate` needs of a plant."""

    @property
    def kind(self) -> str:
        """The plant's name in a Run's header (``"kinematic"``, ``"dynamic"``)."""
        ...

    @property
    def metered(self) -> bool:
        """Whether :meth:`advance` meters the energy.

        A metered plant's Run logs torque, current and power per actuator, and
        an energy summary.
        """
        ...

    @property
    def actuator_names(self) -> tuple[str, ...]:
        """The metered actuators: the column order of ``tau_m`` and ``bus_current``."""
        ...

    def reset(self, q: np.ndarray) -> np.ndarray:
        """Start at q (nq,) at rest; return the initial velocity (n,)."""
        ...

    def advance(self, q: np.ndarray, v: np.ndarray, v_c: np.ndarray) -> Advance:
        """Follow v_c (n,) for one period from q (nq,) and the measured v (n,)."""
        ...

    def energy_summary(self, distance: float) -> EnergySummary | None:
        """The energy summary for ``distance`` metres of progress, or None if not metered."""
        ...


#: How the robot follows v_c, by name: factory(scenario, robot) -> Tracking. (The
#: factory's arguments are not typed here: the Scenario checks its names against
#: this registry, so naming its type would close a circle of imports.)
PLANTS: Registry[Callable[..., Tracking]] = Registry("plant", "mmqp.plants")
PLANTS.register(
    "dynamic",
    "mmqp.plant.tracking:dynamic_tracking",
    doc="Rigid-body dynamics, servo velocity loops, skid-steer ground forces and the energy meter.",
)
PLANTS.register(
    "kinematic",
    "mmqp.plant.tracking:perfect_tracking",
    doc="Perfect velocity tracking: fast, not metered.",
)
