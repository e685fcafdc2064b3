"""Where the online energy law's power model starts: its prior.

Three sources (scenario option ``online_prior``), for the robot and the
parameter set ``prior_params`` (``plant``: the plant's own ``params``):

* ``ident``: the offline identification of :mod:`mmqp.speed.energy.ident`
  (read from its cache, or run: a few seconds to minutes);
* ``table``: :func:`table_model`, an estimate from the actuator table alone
  (nothing is run);
* ``auto`` (the default): the offline identification if it is already in the
  cache, else the table estimate.

**Table estimate** (:func:`table_model`), a straight line at steady speed v,
the arm still:

* p0 = electronics power + V_bus·Σ standby currents of every servo, plus the
  copper loss of the drive motors' constant torque (below);
* each side motor turns at ω = κ·v with κ = 1/(r·chain ratio) and carries
  τ = A + B·v, with A = its Coulomb friction plus half the rolling resistance
  μ_r·m·g referred to the motor (·r·chain ratio) and B = b·κ its viscous
  friction; its power R·(τ/k_t)² + k_e·ω·τ/k_t over the drive efficiency
  gives p0, c1 and c2 by expanding in v;
* d1 = d2 = 0 (turning is not estimated) and nothing for holding the arm
  against gravity or the gearboxes: the online fit learns those;
* m is the robot's total mass, as in the offline identification.
"""

from __future__ import annotations

import logging
from typing import TYPE_CHECKING, NamedTuple

import pinocchio as pin

from ...actuators.param_sets import parameter_table
from ...actuators.table import DRIVE_ROLES, ActuatorTable
from ...errors import ConfigError
from .ident import cached_fit, identify
from .model import SpeedPowerModel

if TYPE_CHECKING:
    from ...robot.robot import Robot
    from ...scenario import Scenario

__all__ = ["GRAVITY", "Prior", "prior_model", "table_model"]

logger = logging.getLogger(__name__)

#: Standard gravity [m/s²].
GRAVITY = 9.80665


class Prior(NamedTuple):
    """A prior power model and where it came from.

    Attributes:
        model: The coefficients.
        source: ``"ident"`` (offline identification) or ``"table"`` (actuator table).
        params: The parameter set it is for.
    """

    model: SpeedPowerModel
    source: str
    params: str


def table_model(table: ActuatorTable, mass: float) -> SpeedPowerModel:
    """Return the actuator-table estimate of the power model (module docstring).

    Args:
        table: The actuator table (with the parameter set applied).
        mass: The robot's total mass [kg].
    """
    p0 = table.electronics_power + table.bus_voltage * sum(
        a.standby_current for a in table.actuators
    )
    c1 = c2 = 0.0
    kappa = 1.0 / (table.wheel_radius * table.chain_ratio)
    rolling = 0.5 * table.rolling_resistance * mass * GRAVITY * table.wheel_radius
    for role in DRIVE_ROLES:
        motor = table.by_role(role)
        a = motor.coulomb_friction + rolling * table.chain_ratio
        b = motor.viscous_friction * kappa
        cu = motor.resistance / motor.k_t**2
        emf = motor.k_e / motor.k_t * kappa
        eta = table.drive_efficiency
        p0 += cu * a * a / eta
        c1 += (2.0 * cu * a * b + emf * a) / eta
        c2 += (cu * b * b + emf * b) / eta
    return SpeedPowerModel(p0, c1, c2, 0.0, 0.0, mass=mass)


def prior_model(scenario: Scenario, robot: Robot) -> Prior:
    """Return the prior the scenario's ``online_prior`` and ``prior_params`` name.

    Raises:
        ConfigError: The robot has no actuator table (``table``, or ``auto``
            with nothing cached).
        IdentificationError: ``ident`` and the identification fails.
    """
    params = scenario.prior_parameter_set
    source = scenario.replace(params=params)
    if scenario.online_prior != "table":
        fit = cached_fit(source, robot)
        if fit is None and scenario.online_prior == "ident":
            fit = identify(source, robot)
        if fit is not None:
            logger.info(
                "energy-online prior: the offline identification of robot %r, parameter set %r: %s",
                robot.spec.name,
                params,
                fit.model.to_dict(),
            )
            return Prior(fit.model, "ident", params)
    table = robot.actuators()
    if table is None:
        raise ConfigError(
            f"online_prior = {scenario.online_prior!r} is not accepted for robot "
            f"{robot.spec.name!r} (no actuator table, nothing cached); accepted: ident"
        )
    model = table_model(parameter_table(table, params), float(pin.computeTotalMass(robot.model)))
    logger.info(
        "energy-online prior: the actuator-table estimate for parameter set %r (no cached "
        "identification used): %s",
        params,
        model.to_dict(),
    )
    return Prior(model, "table", params)
