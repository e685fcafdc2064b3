"""Estimated actuators for a robot with no actuator table, from its URDF.

The dynamic plant and the energy meter need one servo per arm joint and one per
platform side (:mod:`mmqp.actuators`). A robot file that says
``actuators = "estimated"`` gets them from this module, by one documented rule
(nothing here is tuned to any result):

**Servo classes.** The reference classes are the servos of the shipped table
(``urdf/actuators.toml``: ROBOTIS Dynamixel Pro H54-200, H54-100, H42-20, with
their published figures). A joint with URDF effort limit τ [N·m] and velocity
limit ω [rad/s] takes the class of the most similar continuous torque (nearest
in log ratio), and keeps that class's dimensionless figures:

* the stall-to-continuous torque ratio σ = k_t·V/(R·τ_rated) at the class's bus;
* the friction share (Coulomb and viscous at the no-load speed, over τ_rated);
* the mechanical time constant J·R/(k_t·k_e) and the ratio k_e/k_t;
* the standby power.

**Scaling.** The estimated servo is that class rewound and re-geared for the
joint on a :data:`BUS_VOLTAGE` bus: torque limit τ; k_e such that the no-load
speed is :data:`SPEED_MARGIN`·ω; k_t = k_e/(k_e/k_t)_class; R = k_t·V/(σ·τ);
Coulomb friction and viscous friction (at the no-load speed) the class's shares
of τ; rotor inertia from the time constant; gear ratio the class's scaled with
k_e; standby current the class's standby power at V; mass the class's scaled
with τ (informational).

**Drive motors** (one per side of a skid-steer base): τ = :data:`DRIVE_MARGIN`·
χ·μ·(L/2)·m·g·r/(B·chain) at the motor's output, where χ·μ·(L/2)·m·g is the
moment that resists turning on the spot in the plant's ground model
(:mod:`mmqp.plant.ground`, χ = 1 + (L/B)²) and r/B turns it into one side's wheel
torque: m the robot's mass, μ :data:`LATERAL_FRICTION`, L the wheelbase, B the
track, r the wheel radius. The margin leaves as much again for accelerating.
ω = wheel speed limit / chain ratio.

**Ranges.** Every estimated constant has a range [low, high]
(:attr:`ActuatorEstimate.ranges`, key ``"<actuator>.<field>"`` or
``"drive.<field>"`` / ``"platform.<field>"``), the value times the factors of
:data:`RANGE_FACTORS` or the absolute ranges of :data:`ABSOLUTE_RANGES`, for the
uncertainty analysis to sample.
"""

from __future__ import annotations

import dataclasses
import math
from dataclasses import dataclass
from typing import TYPE_CHECKING, Any, Protocol

import numpy as np

from ..actuators.table import (
    ROLE_ARM,
    ROLE_DRIVE_LEFT,
    ROLE_DRIVE_RIGHT,
    ActuatorSpec,
    ActuatorTable,
    load_actuator_table,
)
from ..errors import ActuatorError

if TYPE_CHECKING:
    from .spec import RobotSpec

__all__ = [
    "ABSOLUTE_RANGES",
    "BUS_VOLTAGE",
    "DRIVE_EFFICIENCY",
    "DRIVE_MARGIN",
    "ELECTRONICS_POWER",
    "GRAVITY",
    "LATERAL_FRICTION",
    "RANGE_FACTORS",
    "ROLLING_RESISTANCE",
    "SPEED_MARGIN",
    "ActuatorEstimate",
    "BuiltRobot",
    "estimate_actuators",
    "estimate_servo",
]

#: Bus voltage of an estimated table [V]: the 48 V DC of UR and Franka arms, an estimate.
BUS_VOLTAGE = 48.0

#: No-load speed of an estimated servo over the joint's URDF velocity limit [-].
SPEED_MARGIN = 1.25

#: Servo electronics efficiency of an estimated table [-] (the shipped table's estimate).
DRIVE_EFFICIENCY = 0.9

#: Computer and boards of an estimated table [W] (the shipped table's estimate).
ELECTRONICS_POWER = 20.0

#: Rolling-resistance coefficient of an estimated platform [-] (hard floor, 0.01-0.03).
ROLLING_RESISTANCE = 0.02

#: Lateral (sliding) friction coefficient of an estimated platform [-] (rubber, 0.5-0.8).
LATERAL_FRICTION = 0.6

#: Drive motor torque over the torque that turning on the spot needs [-].
DRIVE_MARGIN = 2.0

#: Standard gravity [m/s²].
GRAVITY = 9.80665

#: Field -> (low, high) factors on an estimated servo's value.
RANGE_FACTORS: dict[str, tuple[float, float]] = {
    "k_t": (0.9, 1.1),
    "k_e": (0.9, 1.1),
    "resistance": (0.7, 1.4),
    "standby_current": (0.5, 2.0),
    "viscous_friction": (0.5, 2.0),
    "coulomb_friction": (0.5, 2.0),
    "rotor_inertia": (0.5, 2.0),
}

#: Table-wide estimated constants -> (low, high) in their units.
ABSOLUTE_RANGES: dict[str, tuple[float, float]] = {
    "drive.efficiency": (0.8, 0.95),
    "drive.electronics_power": (10.0, 60.0),
    "platform.rolling_resistance": (0.01, 0.03),
    "platform.lateral_friction": (0.5, 0.8),
}


@dataclass(frozen=True)
class ActuatorEstimate:
    """An estimated actuator table with what it was estimated from.

    Attributes:
        table: The table (``estimated`` is True), as the plant and meter take it.
        classes: Actuator name -> the reference servo class it was scaled from.
        ranges: Constant name (``"<actuator>.<field>"``, ``"drive.<field>"``,
            ``"platform.<field>"``) -> (low, high) in the constant's unit.
    """

    table: ActuatorTable
    classes: dict[str, str]
    ranges: dict[str, tuple[float, float]]


def _classes() -> dict[str, tuple[ActuatorSpec, float]]:
    """Model -> (a servo of that model, its table's bus voltage [V]) of the shipped table."""
    table = load_actuator_table()
    out: dict[str, tuple[ActuatorSpec, float]] = {}
    for spec in table.actuators:
        out.setdefault(spec.model, (spec, table.bus_voltage))
    return out


def _nearest(torque: float, classes: dict[str, tuple[ActuatorSpec, float]]) -> str:
    return min(classes, key=lambda m: abs(math.log(torque / classes[m][0].torque_limit)))


def estimate_servo(
    name: str, joint: str, role: str, torque: float, speed: float, voltage: float = BUS_VOLTAGE
) -> tuple[ActuatorSpec, str]:
    """Return a servo scaled from the class of the most similar torque (see the module).

    Args:
        name: Actuator name.
        joint: The joint it drives (or a platform side's label).
        role: Its role (:data:`mmqp.actuators.ACTUATOR_ROLES`).
        torque: Continuous output torque it must give [N·m] (> 0).
        speed: Output speed it must reach [rad/s] (> 0).
        voltage: Bus voltage [V].

    Returns:
        The servo and the model name of its reference class.
    """
    classes = _classes()
    model = _nearest(torque, classes)
    ref, v_ref = classes[model]
    sigma = ref.k_t * v_ref / (ref.resistance * ref.torque_limit)
    w0_ref = ref.no_load_speed(v_ref)
    coulomb_share = ref.coulomb_friction / ref.torque_limit
    viscous_share = ref.viscous_friction * w0_ref / ref.torque_limit
    t_mech = ref.rotor_inertia * ref.resistance / (ref.k_t * ref.k_e)
    w0 = SPEED_MARGIN * speed
    k_e = voltage / w0
    k_t = k_e * ref.k_t / ref.k_e
    resistance = k_t * voltage / (sigma * torque)
    servo = ActuatorSpec(
        name=name,
        model=f"estimate: {model} class scaled to {torque:.3g} N·m, {speed:.3g} rad/s",
        joint=joint,
        role=role,
        gear_ratio=ref.gear_ratio * k_e / ref.k_e,
        k_t=k_t,
        resistance=resistance,
        k_e=k_e,
        standby_current=ref.standby_current * v_ref / voltage,
        viscous_friction=viscous_share * torque / w0,
        coulomb_friction=coulomb_share * torque,
        rotor_inertia=t_mech * k_t * k_e / resistance,
        torque_limit=torque,
        speed_limit=w0,  # replaced by the model's no-load speed below
        mass=ref.mass * torque / ref.torque_limit,
        source=(
            f"estimated by mmqp.robot.actuator_estimate from the {model} class "
            "(urdf/actuators.toml)"
        ),
    )
    return dataclasses.replace(servo, speed_limit=servo.no_load_speed(voltage)), model


class BuiltRobot(Protocol):
    """What the estimate reads of a :class:`~mmqp.robot.robot.Robot`.

    (The Robot is not named here: it calls :func:`estimate_actuators` when its spec
    asks for estimated actuators, so naming it would close a circle of imports.)
    """

    @property
    def spec(self) -> RobotSpec:
        """The spec the robot was built from (its base's geometry and limits)."""
        ...

    @property
    def model(self) -> Any:
        """The Pinocchio model (its inertias give the robot's mass)."""
        ...

    @property
    def arm_joint_names(self) -> tuple[str, ...]:
        """The controlled arm joints, in the order of v[2:]."""
        ...

    @property
    def effort_limit(self) -> np.ndarray:
        """(n − 2,) arm joint effort limits [N·m or N] from the URDF."""
        ...

    @property
    def velocity_limit(self) -> np.ndarray:
        """(n,) largest |v_i|: u [m/s], ω [rad/s], arm [rad/s or m/s]."""
        ...


def _arm_servos(robot: BuiltRobot) -> list[tuple[ActuatorSpec, str]]:
    out = []
    for k, joint in enumerate(robot.arm_joint_names):
        torque, speed = float(robot.effort_limit[k]), float(robot.velocity_limit[2 + k])
        if not (np.isfinite(torque) and torque > 0):
            raise ActuatorError(
                f"robot {robot.spec.name!r}: joint {joint!r} effort = {torque!r} is not "
                "accepted for estimated actuators; accepted: a URDF <limit effort=..> > 0 [N·m]"
            )
        out.append(estimate_servo(joint, joint, ROLE_ARM, torque, speed))
    return out


def estimate_actuators(robot: BuiltRobot) -> ActuatorEstimate:
    """Estimate the actuator table of ``robot`` from its URDF (see the module).

    Args:
        robot: A robot with a wheeled base (wheel radius, track, wheel speed limit).

    Raises:
        ActuatorError: The base has no wheel geometry, or an arm joint has no
            positive effort limit.
    """
    spec = robot.spec
    if not spec.wheeled:
        raise ActuatorError(
            f"robot {spec.name!r}: actuators = 'estimated' is not accepted for a base without "
            "wheels; accepted: a skid-steer base (wheel radius, track, chain ratio, speed limit)"
        )
    mass = float(sum(inertia.mass for inertia in robot.model.inertias))
    chain = spec.chain_ratio
    wheelbase = spec.wheelbase if spec.wheelbase is not None else spec.track
    chi = 1.0 + (wheelbase / spec.track) ** 2
    turning = chi * LATERAL_FRICTION * wheelbase / 2.0 * mass * GRAVITY  # [N·m] about z
    side_torque = DRIVE_MARGIN * turning * spec.wheel_radius / (spec.track * chain)
    side_speed = spec.wheel_speed_limit / chain
    servos = [
        estimate_servo(label, label, role, side_torque, side_speed)
        for label, role in (("left", ROLE_DRIVE_LEFT), ("right", ROLE_DRIVE_RIGHT))
    ]
    servos += _arm_servos(robot)
    table = ActuatorTable(
        bus_voltage=BUS_VOLTAGE,
        drive_efficiency=DRIVE_EFFICIENCY,
        electronics_power=ELECTRONICS_POWER,
        actuators=tuple(servo for servo, _ in servos),
        chain_ratio=chain,
        wheel_radius=spec.wheel_radius,
        track=spec.track,
        wheelbase=wheelbase,
        rolling_resistance=ROLLING_RESISTANCE,
        lateral_friction=LATERAL_FRICTION,
        drive_source="estimated by mmqp.robot.actuator_estimate",
        platform_source="the robot file's base; friction coefficients estimated",
        estimated=True,
    )
    ranges = dict(ABSOLUTE_RANGES)
    for servo, _ in servos:
        for key, (low, high) in RANGE_FACTORS.items():
            value = getattr(servo, key)
            ranges[f"{servo.name}.{key}"] = (low * value, high * value)
    return ActuatorEstimate(table, {servo.name: model for servo, model in servos}, ranges)
