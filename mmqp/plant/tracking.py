"""How the robot follows the kinematic command v_c over one control period.

Two kinds, chosen by ``Scenario.plant``:

* :class:`PerfectTracking` (``"kinematic"``): v = v_c exactly; the configuration
  moves with ``pin.integrate``. Nothing is metered.
* :class:`DynamicTracking` (``"dynamic"``): the dynamic compensation of eq. (24)
  (optional) turns v_c into v_ref; the plant (rigid-body dynamics, the servos'
  velocity loops with torque and voltage saturation, skid-steer ground forces)
  follows v_ref for T0 on its 1 ms internal step; the energy meter integrates
  every internal step of every motor.

Both have the interface the simulation loop needs, :class:`~mmqp.plant.base.Tracking`;
:data:`~mmqp.plant.base.PLANTS` names them (:func:`dynamic_tracking` and
:func:`perfect_tracking` are their factories).
"""

from __future__ import annotations

from typing import TYPE_CHECKING

import numpy as np

from ..errors import ConfigError, ParameterError, SimulationError
from .base import Advance

if TYPE_CHECKING:
    from ..energy.meter import EnergyMeter, EnergySummary
    from ..robot.robot import Robot
    from ..scenario import Scenario
    from .compensation import Compensator
    from .plant import Plant

__all__ = ["DynamicTracking", "PerfectTracking", "dynamic_tracking", "perfect_tracking"]


class PerfectTracking:
    """Kinematic simulation: the robot moves with exactly the commanded velocity.

    Args:
        robot: The robot.
        T0: Control period [s].
    """

    kind = "kinematic"
    metered = False
    actuator_names: tuple[str, ...] = ()

    def __init__(self, robot: Robot, T0: float) -> None:
        self.robot = robot
        self.T0 = T0

    def reset(self, q: np.ndarray) -> np.ndarray:
        """Start at q (nq,) at rest; return the initial velocity (n,)."""
        return np.zeros(self.robot.n)

    def advance(self, q: np.ndarray, v: np.ndarray, v_c: np.ndarray) -> Advance:
        """Move for T0 with v = v_c."""
        return Advance(self.robot.integrate(q, v_c, self.T0), v_c, v_c, None, None, 0.0, 0.0)

    def energy_summary(self, distance: float) -> EnergySummary | None:
        """Kinematic runs are not metered."""
        return None


class DynamicTracking:
    """Dynamic simulation: compensation → velocity loops → plant → energy meter.

    Args:
        plant: The simulated robot.
        compensator: Eq. (24) (or a pass-through when disabled).
        meter: The energy meter (its actuator order must be the plant's).
        T0: Control period [s].
    """

    kind = "dynamic"
    metered = True

    def __init__(
        self, plant: Plant, compensator: Compensator, meter: EnergyMeter, T0: float
    ) -> None:
        self.plant = plant
        self.compensator = compensator
        self.meter = meter
        self.T0 = T0
        self._dt = plant.options.dt

    @property
    def actuator_names(self) -> tuple[str, ...]:
        """Names of the metered actuators, the column order of tau_m and bus_current."""
        return tuple(self.plant.actuator_names)

    def reset(self, q: np.ndarray) -> np.ndarray:
        """Start at q (nq,) at rest (servos holding it); return the initial velocity (n,)."""
        self.plant.reset(q)
        self.compensator.reset()
        self.meter.reset()
        return self.plant.v

    def advance(self, q: np.ndarray, v: np.ndarray, v_c: np.ndarray) -> Advance:
        """Follow v_c for T0 through compensation, the loops and the plant; meter it."""
        v_ref = self.compensator(q, v, v_c)
        if not np.isfinite(v_ref).all():
            raise SimulationError(f"the velocity reference is not finite ({v_ref.tolist()})")
        step = self.plant.step(v_ref, self.T0)  # raises SimulationError if it diverges
        if not (np.isfinite(step.v).all() and np.isfinite(step.tau).all()):
            raise SimulationError("the plant's state went non-finite")
        try:
            power = self.meter.add_tick(step.tau, step.omega, step.alpha, self._dt)
        except ParameterError as exc:
            raise SimulationError(
                f"the plant's torques and speeds are not physical: {exc}"
            ) from exc
        bus_current = power.servo_power / self.meter.model.bus_voltage
        return Advance(
            step.q,
            step.v,
            v_ref,
            step.tau_m.mean(axis=0),
            bus_current,
            power.bus_power,
            float(self.meter.energy),
        )

    def energy_summary(self, distance: float) -> EnergySummary | None:
        """The meter's summary for ``distance`` metres of progress along the path."""
        return self.meter.summary(distance)


def dynamic_tracking(scenario: Scenario, robot: Robot) -> DynamicTracking:
    """Rigid-body dynamics, servo velocity loops, skid-steer ground forces and the energy meter."""
    from ..actuators.param_sets import parameter_table
    from ..energy.meter import EnergyMeter, EnergyModel
    from .compensation import Compensator, InputModel
    from .options import PlantOptions
    from .plant import Plant

    table = robot.actuators()
    if table is None:
        raise ConfigError(
            f"robot {robot.spec.name!r} has no actuator table (RobotSpec.actuator_table), so it "
            "cannot run on the dynamic plant; use plant = kinematic (--plant kinematic) for it"
        )
    table = parameter_table(table, scenario.params)
    disturbance = None
    if scenario.disturbance > 0:
        disturbance = (scenario.disturbance,) * robot.n
    options = PlantOptions(
        ground=scenario.ground,
        mass_scale=scenario.mass_scale,
        disturbance=disturbance,
        seed=scenario.seed,
    )
    try:
        plant = Plant(robot.copy(), table, options)
    except ParameterError as exc:
        raise ConfigError(
            f"robot {robot.spec.name!r} cannot run on the dynamic plant: {exc}. Use "
            "plant = kinematic (--plant kinematic) for it"
        ) from exc
    model = InputModel(robot.copy(), table, options)
    compensator = Compensator(model, scenario.W_v, scenario.T0, enabled=scenario.compensation)
    meter = EnergyMeter(EnergyModel(table, regeneration=scenario.regeneration))
    return DynamicTracking(plant, compensator, meter, scenario.T0)


def perfect_tracking(scenario: Scenario, robot: Robot) -> PerfectTracking:
    """Perfect velocity tracking: fast, not metered."""
    return PerfectTracking(robot, scenario.T0)
