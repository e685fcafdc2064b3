"""Per-tick box bounds on the controlled velocity v = [u, ω, q̇_arm].

Three families, each switched on or off in :class:`Limits`, intersected every
tick by :meth:`Limits.bounds` into one :class:`~mmqp.resolve.Bounds`:

velocity
    |v_i| ≤ ``robot.velocity_limit``: u and ω from the wheel speed limit
    (u_max = r·ω_wheel, ω_max = 2 u_max / track), the arm joints from the URDF
    ``<limit velocity=..>`` (the actuator table's no-load speed for the paper's
    robot).

position
    The arm joints must not leave [q_min, q_max] within one tick of length T0:
    (q_min − q)/T0 ≤ q̇ ≤ (q_max − q)/T0. The platform has no position limit.

acceleration
    |v − v_prev| ≤ a_max · T0, with a_max (n,) in :attr:`Limits.accel_limit`.

Feasibility (every bound returned has lower ≤ upper):

* The velocity box always contains 0.
* The position interval is widened to contain 0: a joint already beyond a
  limit (after a disturbance, or a start outside the range) may stop or move
  back into range, but not further out, instead of being asked to jump back
  within one tick (which could exceed its velocity limit and empty the box).
  Inside the range the interval contains 0 anyway.
* Acceleration yields to the other two (those are hard: actuator speed and
  joint range). Where |v − v_prev| ≤ a_max·T0 does not meet the velocity ∩
  position interval (a joint that cannot brake in time before its limit),
  that component is held at the point of the interval nearest to v_prev, the
  smallest violation of the acceleration bound (e.g. the joint stops exactly at
  its limit). A held component has lower = upper.

Default a_max (:func:`default_accel_limit`), for a robot whose motors are all in
the actuator table (the paper's robot with the shipped table):

    a_max,i = ACCEL_TORQUE_SHARE · Q_max,i / (M_ii + J_rot,i)

* Q_max,i: the largest generalised force of component i from the continuous
  torque limits: an arm joint its own motor's ``torque_limit``; for the
  platform, with chain ratio g (wheel speed / motor speed), wheel radius r and
  track t, u gets (τ_L + τ_R)/(r g) [N] and ω gets (τ_L + τ_R) t/(2 r g) [N·m].
* M_ii: the largest diagonal entry of the reduced mass matrix Sᵀ M(q) S over
  ACCEL_SAMPLES seeded arm configurations within the limits (link inertia as
  seen by each joint, the robot's mass and yaw inertia with the wheels' spin
  for u and ω), computed on a copy of the model with its armature zeroed so
  the rotor inertias enter once, from the table.
* J_rot,i: the reflected rotor inertia of the table (``rotor_inertia``) for an
  arm joint; for the platform (J_L + J_R)/(r g)² for u and (J_L + J_R) (t/2)²/(r g)²
  for ω (the side motors' speeds are (u ∓ ω t/2)/(r g)).
* ACCEL_TORQUE_SHARE = 0.5: half of the continuous torque is budgeted for
  accelerating, the other half is kept for the loads this estimate leaves out:
  gravity on the arm (at most 14.4 N·m on joint 2 of the paper's robot, under
  its 22.4 N·m reserve), rolling resistance (μ_r m g ≈ 5 N on u) and the
  skid-steer turning moment (≈ μ_l m g l/2 ≈ 28 N·m on ω, under its 57 N·m
  reserve).

For the paper's robot this gives about 3.2 m/s² (u), 12 rad/s² (ω) and
15–68 rad/s² on the arm joints (each reaches its speed limit in 0.06–0.28 s).

A robot without actuator data (TIAGo): a_max,i = velocity_limit_i /
ACCEL_RISE_TIME, i.e. each component may go from rest to its speed limit in
0.25 s (five ticks at the default T0 = 0.05 s), the order the paper robot's
derived figures give.
"""

from __future__ import annotations

from dataclasses import dataclass
from typing import TYPE_CHECKING

import numpy as np

from ..actuators.table import ActuatorTable, load_actuator_table
from ..checks import check_flag, check_number
from ..errors import ActuatorError, ParameterError
from ..resolve.weights import robot_actuators
from .box import Bounds, TickLimits

if TYPE_CHECKING:
    from ..robot.robot import Robot

__all__ = [
    "ACCEL_RISE_TIME",
    "ACCEL_SAMPLES",
    "ACCEL_SEED",
    "ACCEL_TORQUE_SHARE",
    "DEFAULT_FAMILIES",
    "LIMIT_FAMILIES",
    "Limits",
    "default_accel_limit",
]

#: The bound families, in the order they are listed and applied.
LIMIT_FAMILIES = ("velocity", "position", "acceleration")

#: Families on by default: actuator speeds and joint ranges.
DEFAULT_FAMILIES = ("velocity", "position")

#: Fraction of each motor's continuous torque budgeted for acceleration.
ACCEL_TORQUE_SHARE = 0.5

#: Rest-to-speed-limit time of the fallback rule for robots without actuator data [s].
ACCEL_RISE_TIME = 0.25

#: Seeded arm configurations over which the largest mass-matrix diagonal is taken.
ACCEL_SAMPLES = 64

#: Seed of that sampling (the default limits are reproducible).
ACCEL_SEED = 20240611


def _platform_and_arm_force(robot: Robot, table: ActuatorTable) -> tuple[np.ndarray, np.ndarray]:
    """Return Q_max (n,) [N, N·m, N·m...] and J_rot (n,) [kg, kg·m², kg·m²...] from the table."""
    specs = robot_actuators(robot, table)
    left, right, arm = specs[0], specs[1], specs[2:]
    rg = robot.spec.wheel_radius * table.chain_ratio
    half = robot.spec.track / 2.0
    tau = left.torque_limit + right.torque_limit
    rotor = left.rotor_inertia + right.rotor_inertia
    force = np.array([tau / rg, tau * half / rg, *(s.torque_limit for s in arm)])
    inertia = np.array([rotor / rg**2, rotor * half**2 / rg**2, *(s.rotor_inertia for s in arm)])
    return force, inertia


def _largest_mass_diagonal(robot: Robot) -> np.ndarray:
    """Return max over seeded arm configurations of diag(Sᵀ M(q) S) (n,), links only.

    The model's armature (rotor inertias a Robot may carry) is zeroed on a copy of
    the model, so the rotor terms come from the actuator table alone, once.
    """
    import pinocchio as pin

    model = pin.Model(robot.model)
    model.armature[:] = 0.0
    data = model.createData()
    rng = np.random.default_rng(ACCEL_SEED)
    samples = rng.uniform(robot.arm_lower, robot.arm_upper, (ACCEL_SAMPLES, robot.arm_dofs))
    S = robot.S
    largest = np.zeros(robot.n)
    for qa in samples:
        M = pin.crba(model, data, robot.configuration(0.0, 0.0, 0.0, qa))
        M = np.triu(M) + np.triu(M, 1).T  # crba fills the upper triangle
        np.maximum(largest, np.einsum("ij,ik,kj->j", S, M, S), out=largest)
    return largest


def _covers(robot: Robot, table: ActuatorTable) -> bool:
    try:
        robot_actuators(robot, table)
    except ActuatorError:
        return False
    return True


def default_accel_limit(robot: Robot, table: ActuatorTable | None = None) -> np.ndarray:
    """Return the default acceleration limits a_max (n,) of ``robot`` (module docstring).

    Args:
        robot: The robot.
        table: Its actuator table. None: the shipped table when it has a motor for
            every joint of the robot (the paper's robot), else the rise-time rule.

    Returns:
        (n,) a_max: u [m/s²], ω [rad/s²], arm [rad/s² or m/s²], all > 0.

    Raises:
        ActuatorError: ``table`` is given but has no motor for a joint of the robot,
            or a component has neither link nor rotor inertia.
    """
    if table is None:
        shipped = load_actuator_table()
        if not _covers(robot, shipped):
            return np.asarray(robot.velocity_limit, dtype=float) / ACCEL_RISE_TIME
        table = shipped
    force, rotor = _platform_and_arm_force(robot, table)
    inertia = _largest_mass_diagonal(robot) + rotor
    if np.any(inertia <= 0):
        names = ("u", "ω", *robot.arm_joint_names)
        bad = [names[i] for i in np.flatnonzero(inertia <= 0)]
        raise ActuatorError(
            f"robot {robot.spec.name!r}: {', '.join(bad)} have neither link nor rotor inertia; "
            "accepted: a rotor_inertia > 0 in the table or links with mass"
        )
    return ACCEL_TORQUE_SHARE * force / inertia


def _check_flag(key: str, value: object) -> None:
    check_flag(f"Limits.{key}", value)


@dataclass(frozen=True, eq=False)
class Limits:
    """Which bound families apply, and the acceleration limits (module docstring).

    Attributes:
        velocity: Apply |v| ≤ ``robot.velocity_limit`` (default on).
        position: Apply the arm joints' position limits as rate bounds (default on).
        acceleration: Apply |v − v_prev| ≤ a_max·T0 (default off: the paper's
            controller has no acceleration limit, and a_max depends on the robot;
            :meth:`for_robot` turns it on with :func:`default_accel_limit`).
        accel_limit: (n,) a_max, u [m/s²], ω [rad/s²], arm [rad/s²]; each > 0
            (``inf`` leaves a component free). Required when ``acceleration``.

    Raises:
        ParameterError: A switch is not a bool, ``accel_limit`` is not a 1-D array
            of numbers > 0, or ``acceleration`` is on without ``accel_limit``.
    """

    velocity: bool = True
    position: bool = True
    acceleration: bool = False
    accel_limit: np.ndarray | None = None

    def __post_init__(self) -> None:
        for key in ("velocity", "position", "acceleration"):
            _check_flag(key, getattr(self, key))
        if self.accel_limit is not None:
            a = np.array(self.accel_limit, dtype=float)
            if a.ndim != 1 or a.size == 0 or np.any(np.isnan(a)) or np.any(a <= 0):
                raise ParameterError(
                    f"accel_limit = {np.asarray(self.accel_limit).tolist()} is not accepted; "
                    "give a (n,) array of numbers > 0 (inf for no limit) [m/s², rad/s²]"
                )
            a.flags.writeable = False
            object.__setattr__(self, "accel_limit", a)
            self._accel: tuple[float, ...]  # frozen: set below, for the per-tick loop
            object.__setattr__(self, "_accel", tuple(a.tolist()))
        elif self.acceleration:
            raise ParameterError(
                "acceleration = True needs accel_limit (a (n,) array of numbers > 0); "
                "build the limits with Limits.for_robot(robot) to derive it from the robot"
            )

    def __eq__(self, other: object) -> bool:
        if not isinstance(other, Limits):
            return NotImplemented
        a, b = self.accel_limit, other.accel_limit
        same_accel = (a is None and b is None) or (
            a is not None and b is not None and np.array_equal(a, b)
        )
        return (
            self.velocity == other.velocity
            and self.position == other.position
            and self.acceleration == other.acceleration
            and same_accel
        )

    __hash__ = None  # type: ignore[assignment]  # holds an array

    @classmethod
    def for_robot(
        cls,
        robot: Robot,
        *,
        velocity: bool = True,
        position: bool = True,
        acceleration: bool = True,
        table: ActuatorTable | None = None,
    ) -> Limits:
        """Return limits with a_max = :func:`default_accel_limit` (robot, table).

        Args:
            robot: The robot whose actuators set a_max.
            velocity: Apply the velocity family.
            position: Apply the position family.
            acceleration: Apply the acceleration family (default on here).
            table: Actuator table (None: see :func:`default_accel_limit`).
        """
        return cls(velocity, position, acceleration, default_accel_limit(robot, table))

    def for_tick(self, robot: Robot, T0: float) -> TickLimits:
        """Return these families prepared for ``robot`` at control period T0 (in-place filling).

        The controller builds it once and fills its resolver's bound buffers with it
        every tick (:meth:`mmqp.limits.box.TickLimits.fill`); the floats are those of
        :meth:`bounds`.

        Raises:
            ParameterError: T0 is not a finite number > 0, or accel_limit has not n
                entries.
        """
        check_number("T0", T0, 0.0, low_open=True, unit="s")
        T0 = float(T0)
        n = robot.n
        step = None
        if self.acceleration:
            if len(self._accel) != n:
                raise ParameterError(
                    f"accel_limit has {len(self._accel)} entries; robot {robot.spec.name!r} "
                    f"needs n = {n}"
                )
            step = np.array([a * T0 for a in self._accel])
        return TickLimits(
            robot.arm_q_index,
            robot.model.nq,
            robot.velocity_limit if self.velocity else None,
            (robot.arm_lower, robot.arm_upper) if self.position else None,
            step,
            T0,
        )

    def bounds(self, robot: Robot, q: np.ndarray, v_prev: np.ndarray | None, T0: float) -> Bounds:
        """Return this tick's bounds on v (the intersection of the active families).

        Args:
            robot: The robot.
            q: (nq,) measured configuration (arm joints [rad or m]).
            v_prev: (n,) velocity of the previous tick [u m/s, ω rad/s, arm rad/s],
                or None for a robot at rest (zeros). Used by the acceleration family.
            T0: Control period [s], finite and > 0.

        Returns:
            The box lower ≤ v ≤ upper (±inf where no family applies), new arrays.

        Raises:
            ParameterError: T0 is not a finite number > 0, q or v_prev has the wrong
                shape or a non-finite entry, or accel_limit has not n entries.
        """
        tick = self.for_tick(robot, T0)
        lower, upper = np.empty(robot.n), np.empty(robot.n)
        tick.fill(q, v_prev, lower, upper)
        return Bounds.trusted(lower, upper)
