"""The drive: the motors seen from v, their chain, their constants and their loops' gains.

Motor map. ``A`` (n × n) maps v = [u, ω, q̇_arm] to the n motors' OUTPUT speeds
ω = A v, in the actuator table's order. An arm motor turns its joint 1:1; a side motor
turns the two wheels of its side through a chain, ω_side = w_side / chain_ratio, with
the skid-steer wheel speeds w_L,R = (u ∓ ω·χ·track/2) / r (:mod:`mmqp.plant.ground`
explains the track factor χ).

Default gains. ROBOTIS publishes the control table's velocity gains in internal units
only, with no SI conversion, so they cannot be read from the datasheet. A Dynamixel
drives its winding voltage (PWM), u = K_VP e + (integral); the current is then
(u − k_e ω)/R, so seen as a torque loop its proportional gain is
(k_t/R)(K_VP + k_e) ≥ k_t k_e/R: the back-EMF damping every voltage-driven servo has.
The defaults take that lower bound (a Dynamixel with no proportional gain of its
own) and an integral time τ_i = :data:`~mmqp.plant.options.INTEGRAL_TIME` = 0.05 s::

    K_P = k_t k_e / R   [N·m·s/rad],      K_I = K_P / τ_i   [N·m/rad]

(H54-200: K_P = 104, K_I = 2082; H54-100: 58.9, 1179; H42-20: 13.9, 278). On the
reflected rotor inertias (which dominate the loads at gear ratios of 300–500) that is
a velocity time constant J_a/K_P of 8 ms (H54), 3 ms (H42-20), far shorter than the
control period: a velocity step overshoots by up to 11 % (the integral's zero) and
settles within 1 % in about 0.2 s (``tests/test_plant.py`` checks < 0.3 s); a load
change ΔL is held with a position lag ΔL/K_I of a few mrad.
"""

from __future__ import annotations

from dataclasses import dataclass
from typing import TYPE_CHECKING

import numpy as np

from ..actuators.table import (
    DRIVE_ROLES,
    ROLE_ARM,
    ROLE_DRIVE_LEFT,
    ROLE_DRIVE_RIGHT,
    ActuatorTable,
)
from ..checks import check_number, reject
from ..errors import ParameterError
from .options import PlantOptions

if TYPE_CHECKING:
    from ..robot.robot import Robot

__all__ = [
    "YAW",
    "Drive",
    "build_drive",
    "default_track_factor",
    "motor_map",
]

#: Index of ω in v = [u, ω, q̇_arm].
YAW = 1

#: Actuator constants the plant needs, as key -> (lower bound, bound excluded, unit).
_TABLE_RULES: dict[str, tuple[float, bool, str]] = {
    "k_t": (0.0, True, "N·m/A"),
    "resistance": (0.0, True, "Ω"),
    "k_e": (0.0, False, "V·s/rad"),
    "viscous_friction": (0.0, False, "N·m·s/rad"),
    "coulomb_friction": (0.0, False, "N·m"),
    "rotor_inertia": (0.0, False, "kg·m²"),
    "torque_limit": (0.0, True, "N·m"),
}


def default_track_factor(wheelbase: float, track: float) -> float:
    """Return the default effective track factor χ = 1 + (wheelbase/track)² (≥ 1).

    The steady state of a skid-steer turning on the spot with uniform loads and
    isotropic Coulomb friction: the contact of the wheel at (L/2, B/2) slides with
    ((χ − 1)·ω·B/2, ω·L/2), and the yaw moment of its friction force,
    ∝ (χ − 1)(B/2)² − (L/2)², vanishes for χ = 1 + (L/B)².

    Args:
        wheelbase: Distance L between front and rear wheel centres [m].
        track: Distance B between left and right wheel contact lines [m].
    """
    return 1.0 + (wheelbase / track) ** 2


@dataclass(frozen=True)
class Drive:
    """The motors seen from v: the map A, the loops' gains and the motors' constants.

    Arrays are (n,) in table order unless noted; all are read-only.

    Attributes:
        names: Actuator names, in table order.
        A: (n, n) map from v to the motors' output speeds.
        A_inv: (n, n) its inverse.
        left: Row of the left side motor in A.
        right: Row of the right side motor in A.
        kp: Proportional gains [N·m·s/rad].
        ki: Integral gains [N·m/rad].
        J: Rotor inertia at the output [kg·m²].
        b: Viscous friction [N·m·s/rad] (0 when motor friction is off).
        tc: Coulomb friction [N·m] (0 when motor friction is off).
        kt: Torque constants [N·m/A].
        R: Winding resistances [Ω].
        ke: Back-EMF constants [V·s/rad].
        torque_limit: Torque limits [N·m] (inf when torque saturation is off).
        bus_voltage: Bus voltage [V].
        r: Wheel radius [m].
        chain: Chain ratio, wheel speed / motor output speed [-].
        track: Distance between the left and right wheel contact lines [m].
        wheelbase: Distance between front and rear wheel centres [m].
        chi: Effective track factor χ [-].
        mu_rr: Rolling-resistance coefficient [-].
        mu_lat: Lateral friction coefficient [-].
        rotor_fix: (n, n) Aᵀ diag(J) A − Sᵀ diag(armature) S: the rotors at their true
            speed A v in place of Pinocchio's armature at the geometric rate of S.
        options: The plant's options.
    """

    names: tuple[str, ...]
    A: np.ndarray
    A_inv: np.ndarray
    left: int
    right: int
    kp: np.ndarray
    ki: np.ndarray
    J: np.ndarray
    b: np.ndarray
    tc: np.ndarray
    kt: np.ndarray
    R: np.ndarray
    ke: np.ndarray
    torque_limit: np.ndarray
    bus_voltage: float
    r: float
    chain: float
    track: float
    wheelbase: float
    chi: float
    mu_rr: float
    mu_lat: float
    rotor_fix: np.ndarray
    options: PlantOptions


def _frozen(array: np.ndarray) -> np.ndarray:
    array = np.array(array, dtype=float)
    array.flags.writeable = False
    return array


def motor_map(robot: Robot, table: ActuatorTable, track_factor: float) -> np.ndarray:
    """Return A (n_actuators, n): v = [u, ω, q̇_arm] → the motors' output speeds [rad/s].

    Row j belongs to the table's j-th actuator. An arm motor's row picks its joint's
    speed; a side motor's row (role ``"drive-left"`` or ``"drive-right"``, whatever its
    name and joint label) gives the wheel speed of its side over the chain ratio,
    ((u ∓ ω·χ·track/2)/r) / chain_ratio (− left, + right).

    Args:
        robot: The robot (its arm joints, wheel radius r and track).
        table: The actuator table; it must have one motor of each drive role and one
            arm motor on every arm joint, and nothing else.
        track_factor: χ ≥ 1.

    Raises:
        ParameterError: The table and the robot do not match (the message lists what
            is missing or extra).
    """
    arm = robot.spec.arm_joints
    specs = table.actuators
    _check_fit(robot, table)
    r, half = robot.spec.wheel_radius, track_factor * robot.spec.track / 2.0
    chain = table.chain_ratio
    A = np.zeros((len(specs), robot.n))
    for row, spec in enumerate(specs):
        if spec.role in DRIVE_ROLES:
            sign = -1.0 if spec.role == ROLE_DRIVE_LEFT else 1.0
            A[row, 0] = 1.0 / (r * chain)
            A[row, YAW] = sign * half / (r * chain)
        else:
            A[row, 2 + arm.index(spec.joint)] = 1.0
    return A


def _check_fit(robot: Robot, table: ActuatorTable) -> None:
    """Raise ParameterError unless the table has each drive role and each arm joint once."""
    arm = robot.spec.arm_joints
    roles = [spec.role for spec in table.actuators]
    driven = [spec.joint for spec in table.actuators if spec.role == ROLE_ARM]
    missing = [role for role in DRIVE_ROLES if role not in roles]
    missing += [joint for joint in arm if joint not in driven]
    extra = [joint for joint in driven if joint not in arm]
    if missing or extra:
        raise ParameterError(
            f"the actuator table does not match robot {robot.spec.name!r}: "
            f"roles or arm joints without a motor: {missing or 'none'}; arm motors on "
            f"unknown joints: {extra or 'none'}; accepted: one motor of each role "
            f"{', '.join(DRIVE_ROLES)} and one of role {ROLE_ARM!r} for each arm joint "
            f"({', '.join(arm)})"
        )


def _check_table(table: ActuatorTable) -> None:
    """Reject physical constants the plant cannot use (whatever built the table)."""
    check_number("bus_voltage", table.bus_voltage, 0.0, low_open=True, unit="V")
    check_number("chain_ratio", table.chain_ratio, 0.0, low_open=True, unit="-")
    check_number("wheelbase", table.wheelbase, 0.0, low_open=True, unit="m")
    for spec in table.actuators:
        for key, (low, low_open, unit) in _TABLE_RULES.items():
            value = getattr(spec, key)
            check_number(key, value, low, low_open=low_open, unit=unit, where=_where(spec.name))


def _where(name: str) -> str:
    return f"actuator {name!r}: "


def _gains(table: ActuatorTable, options: PlantOptions) -> tuple[np.ndarray, np.ndarray]:
    """The loops' (kp, ki), each (n,) in table order: the options', or the defaults."""
    specs = table.actuators
    n = len(specs)

    def column(attr: str) -> np.ndarray:
        return np.array([getattr(s, attr) for s in specs], dtype=float)

    if options.kp is None:
        kp = column("k_t") * column("k_e") / column("resistance")
    else:
        kp = np.array(options.kp, dtype=float)
    ki = kp / options.integral_time if options.ki is None else np.array(options.ki, dtype=float)
    for key, gains in (("kp", kp), ("ki", ki)):
        if gains.shape != (n,):
            accepted = f"one gain per actuator ({n}: {', '.join(table.names)})"
            raise reject(f"PlantOptions.{key}", getattr(options, key), accepted)
    return kp, ki


def build_drive(robot: Robot, table: ActuatorTable, options: PlantOptions) -> Drive:
    """Return the drive of ``robot`` with the motors of ``table`` under ``options``.

    Args:
        robot: The robot (its nominal model: S and the armature Pinocchio holds).
        table: The actuator table.
        options: The plant's options (gains, χ, friction, saturation, ground).

    Raises:
        ParameterError: A constant of the table or an option is not accepted, or the
            table does not match the robot.
    """
    _check_table(table)
    chi = (
        options.track_factor
        if options.track_factor is not None
        else default_track_factor(table.wheelbase, robot.spec.track)
    )
    A = motor_map(robot, table, chi)
    specs = table.actuators
    n = len(specs)
    left = next(j for j, s in enumerate(specs) if s.role == ROLE_DRIVE_LEFT)
    right = next(j for j, s in enumerate(specs) if s.role == ROLE_DRIVE_RIGHT)

    def column(attr: str) -> np.ndarray:
        return np.array([getattr(s, attr) for s in specs], dtype=float)

    J = column("rotor_inertia")
    kp, ki = _gains(table, options)
    if options.disturbance is not None and len(options.disturbance) != robot.n:
        accepted = f"one amplitude per coordinate of v ({robot.n})"
        raise reject("PlantOptions.disturbance", options.disturbance, accepted)
    friction = 1.0 if options.motor_friction else 0.0
    limit = column("torque_limit") if options.torque_saturation else np.full(n, np.inf)
    S = robot.S
    armature = np.asarray(robot.model.armature, dtype=float)
    dM = A.T @ (J[:, None] * A) - S.T @ (armature[:, None] * S)
    mu_rr = (
        table.rolling_resistance
        if options.rolling_resistance is None
        else options.rolling_resistance
    )
    mu_lat = (
        table.lateral_friction if options.lateral_friction is None else options.lateral_friction
    )
    return Drive(
        names=table.names,
        A=_frozen(A),
        A_inv=_frozen(np.linalg.inv(A)),
        left=left,
        right=right,
        kp=_frozen(kp),
        ki=_frozen(ki),
        J=_frozen(J),
        b=_frozen(friction * column("viscous_friction")),
        tc=_frozen(friction * column("coulomb_friction")),
        kt=_frozen(column("k_t")),
        R=_frozen(column("resistance")),
        ke=_frozen(column("k_e")),
        torque_limit=_frozen(limit),
        bus_voltage=float(table.bus_voltage),
        r=float(robot.spec.wheel_radius),
        chain=float(table.chain_ratio),
        track=float(robot.spec.track),
        wheelbase=float(table.wheelbase),
        chi=float(chi),
        mu_rr=float(mu_rr),
        mu_lat=float(mu_lat),
        rotor_fix=_frozen(dM),
        options=options,
    )
