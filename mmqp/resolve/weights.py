"""Weightings W = diag(w) of the redundancy resolution: identity, platform, energy.

Both resolvers (the weighted pseudo-inverse and the QP) minimise
½ (v − v0)ᵀ W (v − v0) subject to J v = b, so a large w_i makes component i
costly. :func:`weights` returns the diagonal w (n,) for v = [u, ω, q̇_arm]:

``identity``
    w = 1: eq. (11) exactly (the minimum-norm law).

``platform``
    w_u = w_ω = ``platform_weight`` (default 4), arm joints 1: the paper's
    energy criterion ii (Remark 2: the platform motors draw about four times
    what the first two arm joints draw), platform motion costlier than arm
    motion.

``energy``
    w from the actuator table (:func:`mmqp.actuators.load_actuator_table`):
    the velocity-quadratic part of each motor's dissipated power. For one
    servo at output speed ω_m whose load is its own viscous friction
    (torque τ = b ω_m, current i = τ / k_t), the winding dissipates
    R i² = R (b/k_t)² ω_m² (copper loss) and the friction b ω_m², so

        p = c ω_m²,      c = b + R (b / k_t)²      [W/(rad/s)²].

    An arm joint is driven directly, q̇_i = ω_m: w_i = c_i.

    The platform's two side motors each drive the two wheels of their side
    through a chain (chain ratio g = wheel speed / motor output speed), with
    wheel radius r and track t (the robot's own geometry):

        ω_L = (u − ω t/2) / (r g),      ω_R = (u + ω t/2) / (r g),

    so c_L ω_L² + c_R ω_R² = [(c_L + c_R) u² + (c_R − c_L) t u ω
    + (c_L + c_R) (t/2)² ω²] / (r g)². With identical side motors (the
    paper's robot: two H54-200) the cross term vanishes and the form is
    exactly diagonal:

        w_u = (c_L + c_R) / (r g)²,      w_ω = (c_L + c_R) t² / (4 (r g)²).

    When the two sides differ the cross term (c_R − c_L) t / (r g)² is
    dropped (W must be diagonal for both resolvers) and a warning is logged
    with its size relative to √(w_u w_ω).

    The weights are then normalised so the smallest is 1 (only ratios matter
    to the minimiser). What is left out, on purpose: terms that are not
    quadratic in the velocity (Coulomb friction τ_c |ω|, the copper loss of
    gravity and skid-steer turning torques, standby current) do not fit a
    quadratic cost on v, and inertial terms belong to accelerations, not to
    velocities.

    TIAGo and any robot whose joints the table does not drive: the energy
    weighting raises :class:`~mmqp.errors.ActuatorError` naming the joints
    without an actuator (there is no honest default for motors we know
    nothing about; use ``platform`` or pass a table that covers them).
"""

from __future__ import annotations

import logging
import math
from typing import TYPE_CHECKING, Protocol

import numpy as np

from ..actuators.table import (
    DRIVE_ROLES,
    ROLE_ARM,
    ActuatorSpec,
    ActuatorTable,
    load_actuator_table,
)
from ..checks import check_choice, check_number, reject
from ..errors import ActuatorError

if TYPE_CHECKING:
    from ..robot.robot import Robot

__all__ = [
    "DEFAULT_PLATFORM_WEIGHT",
    "PLATFORM_ACTUATORS",
    "WEIGHTING_NAMES",
    "WeightChoice",
    "energy_coefficient",
    "robot_actuators",
    "scenario_weights",
    "weights",
]

logger = logging.getLogger(__name__)

#: The weightings :func:`weights` knows.
WEIGHTING_NAMES = ("identity", "platform", "energy")

#: Cost ratio of platform to arm motion in the ``platform`` weighting (Remark 2).
DEFAULT_PLATFORM_WEIGHT = 4.0

#: Roles of the left and right platform side motors in an actuator table.
PLATFORM_ACTUATORS = DRIVE_ROLES

#: Relative size of the platform cross term above which its neglect is logged.
COUPLING_WARN_RATIO = 1e-9


def energy_coefficient(spec: ActuatorSpec) -> float:
    """Return c = b + R (b / k_t)² [W/(rad/s)²]: the motor's dissipation p = c ω_m².

    Args:
        spec: One servo (output-shaft figures).

    Returns:
        The viscous friction coefficient plus the copper loss of the current that
        balances it, per squared output speed.
    """
    b = spec.viscous_friction
    return b + spec.resistance * (b / spec.k_t) ** 2


def robot_actuators(robot: Robot, table: ActuatorTable) -> tuple[ActuatorSpec, ...]:
    """Return the motors of ``robot`` in the order of v: left side, right side, arm joints.

    Args:
        robot: The robot (its arm joint names are looked up as the ``joint`` of the
            table's motors of role ``"arm"``).
        table: The actuator table; its side motors are found by role
            (:data:`PLATFORM_ACTUATORS`), whatever their names.

    Returns:
        n specs: the ``drive-left`` and ``drive-right`` platform motors, then one per
        arm joint.

    Raises:
        ActuatorError: The table has no motor for one of these roles or joints (all
            are named).
    """
    by_role = {spec.role: spec for spec in table.actuators if spec.role in PLATFORM_ACTUATORS}
    arm = {spec.joint: spec for spec in table.actuators if spec.role == ROLE_ARM}
    missing = [role for role in PLATFORM_ACTUATORS if role not in by_role]
    missing += [joint for joint in robot.arm_joint_names if joint not in arm]
    if missing:
        raise ActuatorError(
            f"robot {robot.spec.name!r}: the actuator table drives no motor for "
            f"{', '.join(missing)}; accepted: a table with one [actuators.<name>] entry of "
            f"each role {', '.join(PLATFORM_ACTUATORS)} and one of role {ROLE_ARM!r} whose "
            f"joint is each of {', '.join(robot.arm_joint_names)}"
        )
    return (
        *(by_role[role] for role in PLATFORM_ACTUATORS),
        *(arm[joint] for joint in robot.arm_joint_names),
    )


def _energy(robot: Robot, table: ActuatorTable | None) -> np.ndarray:
    table = table if table is not None else load_actuator_table()
    try:
        specs = robot_actuators(robot, table)
    except ActuatorError as exc:
        raise ActuatorError(
            f"{exc}; the energy weighting cannot be derived without them (pass a table "
            "that covers them, or use the weighting 'identity' or 'platform')"
        ) from exc
    c = np.array([energy_coefficient(spec) for spec in specs])
    c_left, c_right, c_arm = c[0], c[1], c[2:]
    if np.any(c <= 0):
        zero = [spec for spec, ci in zip(specs, c, strict=True) if ci <= 0]
        raise reject(
            f"viscous_friction of {', '.join(spec.name for spec in zero)}",
            zero[0].viscous_friction,
            "a number > 0 [N·m·s/rad] for every motor (the energy weighting would give "
            "a motor without it the weight 0)",
            error=ActuatorError,
            where=f"robot {robot.spec.name!r}: ",
        )
    rg = robot.spec.wheel_radius * table.chain_ratio
    track = robot.spec.track
    w_u = (c_left + c_right) / rg**2
    w_omega = (c_left + c_right) * track**2 / (4.0 * rg**2)
    cross = (c_right - c_left) * track / rg**2
    ratio = abs(cross) / math.sqrt(w_u * w_omega)
    if ratio > COUPLING_WARN_RATIO:
        logger.warning(
            "robot %r: the side motors differ (c_L = %.4g, c_R = %.4g); the u-ω cross term "
            "%.4g of the energy form (%.2g of sqrt(w_u w_ω)) is dropped to keep W diagonal",
            robot.spec.name,
            c_left,
            c_right,
            cross,
            ratio,
        )
    w = np.concatenate(([w_u, w_omega], c_arm))
    return w / w.min()


def weights(
    name: str,
    robot: Robot,
    table: ActuatorTable | None = None,
    platform_weight: float = DEFAULT_PLATFORM_WEIGHT,
) -> np.ndarray:
    """Return the diagonal w (n,) of the weighting ``name`` for ``robot``.

    Args:
        name: One of :data:`WEIGHTING_NAMES` (see the module docstring).
        robot: The robot (n = 2 + arm joints; geometry for the energy weighting).
        table: Actuator table for ``energy``; None loads the shipped table of the
            paper's robot. Ignored by the other weightings.
        platform_weight: Cost ratio of platform to arm motion for ``platform``
            (finite, > 0).

    Returns:
        (n,) positive weights for v = [u (per (m/s)²), ω, q̇_arm]; for ``energy``
        normalised so the smallest is 1.

    Raises:
        ParameterError: ``name`` is not a weighting, or ``platform_weight`` is not a
            finite number > 0.
        ActuatorError: ``energy`` and the table has no motor for a joint of the robot.
    """
    check_choice("weighting", name, WEIGHTING_NAMES)
    check_number("platform_weight", platform_weight, 0.0, low_open=True)
    if name == "identity":
        return np.ones(robot.n)
    if name == "platform":
        w = np.ones(robot.n)
        w[:2] = platform_weight
        return w
    return _energy(robot, table)


class WeightChoice(Protocol):
    """What :func:`scenario_weights` reads of a :class:`~mmqp.scenario.Scenario`.

    (The Scenario is not named here: it reads :data:`WEIGHTING_NAMES` and
    :data:`DEFAULT_PLATFORM_WEIGHT` from this module, so naming it would close a
    circle of imports.)
    """

    @property
    def weights(self) -> str:
        """The weighting's name, one of :data:`WEIGHTING_NAMES`."""
        ...

    @property
    def platform_weight(self) -> float:
        """The cost ratio of platform to arm motion of the ``platform`` weighting."""
        ...


def scenario_weights(scenario: WeightChoice, robot: Robot) -> np.ndarray | None:
    """Return the weighting a scenario names for ``robot``, or None for W = I.

    None (rather than ones) lets the resolvers evaluate eq. (11) exactly.

    Args:
        scenario: Its ``weights`` and ``platform_weight`` are read.
        robot: The robot (and its actuator table, for ``energy``).
    """
    if scenario.weights == "identity":
        return None
    return weights(
        scenario.weights, robot, robot.actuators(), platform_weight=scenario.platform_weight
    )
