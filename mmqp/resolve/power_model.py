"""The modelled electrical power of a commanded velocity: the cost of ``qp-power``.

For v = [u, ω, q̇_arm] (n,) the motors turn at ω_m = A v (A: (k, n), the plant's
motor map, :func:`mmqp.plant.drive.motor_map`, with the *effective* skid-steer track
χ·B). Each motor j delivers the load torque τ_j and, by the meter's model
(:mod:`mmqp.energy`, output-shaft quantities, steady state, α = 0), draws while
motoring::

    τ_m = τ + b ω_m + τ_c sign(ω_m),   p = R τ_m²/k_t² + (k_e/k_t) τ_m ω_m,   p_s = p/η_d

Writing r = R/k_t², e = k_e/k_t and τ = h + τ_rr sign(ω_m) + τ_turn, the terms of p/η_d
that depend on ω_m are (:func:`build_power_model` derives each coefficient):

* quadratic: (r b² + e b) ω_m² — copper and viscous (and gearbox) losses of the
  viscous torque. Summed over motors: vᵀ H v with H = Aᵀ diag(c_q) A / η_d.
* gravity, linearised at the tick's configuration: a_j ω_m,j with
  a_j = (2 r b + e) h_j — the mechanical power h·ω_m of the holding torque
  h = ḡ(q) (arm joints) and the copper cross term 2 r h (b ω_m) of holding and motion
  torque. While lowering (a_j ω_m,j < 0) the motor brakes and the bus gets back only
  the fraction κ = λ η_d² of it (λ the regeneration factor), so the term is
  max(a ω, κ a ω) = a (1 + κ)/2 · ω + |a| (1 − κ)/2 · |ω|: a linear part and an L1
  part (:meth:`PowerModel.gravity_terms`), convex for every κ in [0, 1].
* |ω_m|-proportional (L1): (e + 2 r b)(τ_c + τ_rr) |ω_m| — Coulomb friction and the
  wheels' rolling resistance (nominal loads), their mechanical power and their copper
  cross term with the viscous torque.
* acceleration (rotor inertia): the inertial torque J_a α of the reflected rotor, with
  α ≈ (ω_m − ω_m,prev)/T0 over one control period, costs the copper loss
  r (J_a/T0)² (ω_m − ω_m,prev)²: vᵀ H_a v − 2 v_prevᵀ H_a v + const with
  H_a = Aᵀ diag(r J_a²/T0²) A / η_d (the links' own inertia is left out: it changes
  with q, and the reflected rotors dominate at gear ratios of 300–500).
* turning: the ground's yaw moment M(u, ω) (:mod:`mmqp.plant.ground`) seen at the
  side motors, τ_turn = A⁻ᵀ [0, M, 0…], costs Σ_j (e + 2 r b)_j τ_turn,j ω_m,j
  = γ_yaw M ω (identical side motors). M ω is modelled by the Huber function of ω
  with the ground model's slope D(u*) = ∂M/∂ω at ω = 0 and the previous command's
  forward speed u*, and its largest moment M_max: D ω² for |ω| ≤ M_max/(2D), then
  M_max |ω| − M_max²/(4D) (:func:`huber`): the turning resistance that falls with
  the radius (``combined-slip``), linear in |ω| for the radius-independent models.

Left out, on purpose (each is a constant or a step in sign(ω_m), not convex in v):
standby and electronics (time-proportional, the same for every v of one tick), the
holding copper r h², the Coulomb copper r τ_c² of a moving motor, the cross terms
2 r h τ_c sign(ω_m) and 2 r τ_c τ_turn (the latter cancels between the two sides),
the rotor's kinetic power (an acceleration term) and the friction losses that a
lowered load pays instead of the bus.
"""

from __future__ import annotations

from collections.abc import Callable
from dataclasses import dataclass
from typing import TYPE_CHECKING

import numpy as np

from ..actuators.table import DRIVE_ROLES, ROLE_ARM, ActuatorTable
from ..checks import check_number
from ..controller import DEFAULT_T0
from ..plant.drive import YAW, Drive, build_drive
from ..plant.ground import (
    GroundForces,
    com_in_base,
    ground_forces,
    wheel_loads,
    yaw_factor_function,
)
from ..plant.options import PlantOptions

if TYPE_CHECKING:
    import pinocchio as pin

    from ..robot.robot import Robot

__all__ = ["GRAVITY", "YAW_PROBE", "PowerModel", "build_power_model", "huber", "nominal_loads"]

#: Gravitational acceleration of the nominal wheel loads [m/s²].
GRAVITY = 9.81

#: Yaw rate of the finite difference of the turning slope D(u) [rad/s].
YAW_PROBE = 1e-6


@dataclass(frozen=True)
class PowerModel:
    """The power cost's coefficients for one robot and actuator table (module docstring).

    Arrays are read-only; k motors in table order, n velocities.

    Attributes:
        A: (k, n) motor map v → motor output speeds (effective track χ·B) [rad/s].
        quadratic: (n, n) H: the quadratic part of the power is vᵀ H v [W].
        inertial: (n, n) H_a of the acceleration term per control period T0 [W].
        gravity_gain: (k,) (2 r b + e)/η_d: linear power per unit holding torque and
            motor speed [W/(N·m·rad/s)].
        coulomb: (k,) L1 coefficients (e + 2 r b)(τ_c + τ_rr)/η_d [W/(rad/s)].
        yaw_gain: γ_yaw = (e + 2 r b)/η_d seen through the side motors: power per
            unit yaw moment and yaw rate [W/(N·m·rad/s)].
        efficiency: η_d, the drive's efficiency [-].
        ground: The ground model's constants at the nominal loads (its ``moment`` is
            the largest yaw moment [N·m]).
        arm_rows: Rows of A of the arm motors; arm_joints: their arm joint index.
        drive: The plant's drive (its ground model gives the turning moment).
    """

    A: np.ndarray
    quadratic: np.ndarray
    inertial: np.ndarray
    gravity_gain: np.ndarray
    coulomb: np.ndarray
    yaw_gain: float
    efficiency: float
    ground: GroundForces
    arm_rows: np.ndarray
    arm_joints: np.ndarray
    drive: Drive

    @property
    def n(self) -> int:
        """Number of controlled velocities."""
        return int(self.A.shape[1])

    def yaw_slope(self) -> Callable[[float], float]:
        """Return u ↦ D(u) = ∂M/∂ω at ω = 0 of the ground model [N·m·s/rad] (u in m/s)."""
        f = yaw_factor_function(self.drive, self.ground)
        to_left, to_right = self.A[self.drive.left, :2], self.A[self.drive.right, :2]
        moment = float(self.ground.moment)
        scale = moment / YAW_PROBE

        def slope(u: float) -> float:
            left = float(to_left[0] * u + to_left[1] * YAW_PROBE)
            right = float(to_right[0] * u + to_right[1] * YAW_PROBE)
            return scale * f(left, right)

        return slope

    def gravity_terms(
        self, g_arm: np.ndarray, regeneration: float = 0.0
    ) -> tuple[np.ndarray, np.ndarray]:
        """Return the gravity term's linear (n,) and L1 (k,) coefficients (module docstring).

        Args:
            g_arm: (n_arm,) gravity torques ḡ of the arm joints at the configuration [N·m].
            regeneration: λ in [0, 1]: the share of braking power returned to the bus.

        Returns:
            (c_v, c_m): cost c_vᵀ v + c_mᵀ |A v| [W].
        """
        h = np.zeros(self.A.shape[0])
        h[self.arm_rows] = g_arm[self.arm_joints]
        a = self.gravity_gain * h
        kappa = regeneration * self.efficiency**2
        return self.A.T @ (a * (1.0 + kappa) / 2.0), np.abs(a) * (1.0 - kappa) / 2.0

    def power(
        self, v: np.ndarray, g_arm: np.ndarray, u_star: float, regeneration: float = 0.0
    ) -> float:
        """Return the modelled power of v (n,) [W]: what ``qp-power`` minimises (s = 1, ε = 0).

        Args:
            v: (n,) command.
            g_arm: (n_arm,) arm gravity torques [N·m].
            u_star: Forward speed at which the turning slope D is taken [m/s].
            regeneration: λ in [0, 1].
        """
        w = self.A @ v
        linear, l1 = self.gravity_terms(g_arm, regeneration)
        turning = huber(float(v[YAW]), self.yaw_slope()(u_star), float(self.ground.moment))
        return float(
            v @ self.quadratic @ v
            + linear @ v
            + (self.coulomb + l1) @ np.abs(w)
            + self.yaw_gain * turning
        )


def huber(omega: float, slope: float, moment: float) -> float:
    """Return the turning power model: D ω² up to |ω| = M/(2D), then M|ω| − M²/(4D) [W/γ].

    Args:
        omega: Yaw rate ω [rad/s].
        slope: D ≥ 0 [N·m·s/rad] (0: no turning resistance).
        moment: M_max ≥ 0 [N·m].
    """
    if slope <= 0.0 or moment <= 0.0:
        return 0.0
    knee = moment / (2.0 * slope)
    if abs(omega) <= knee:
        return slope * omega * omega
    return moment * abs(omega) - moment * moment / (4.0 * slope)


def _arm_rows(robot: Robot, table: ActuatorTable) -> tuple[np.ndarray, np.ndarray]:
    """Rows of the arm motors in table order, and the arm joint index each turns."""
    rows, joints = [], []
    names = robot.arm_joint_names
    for row, spec in enumerate(table.actuators):
        if spec.role == ROLE_ARM:
            rows.append(row)
            joints.append(names.index(spec.joint))
    return np.array(rows, dtype=int), np.array(joints, dtype=int)


def _frozen(a: np.ndarray) -> np.ndarray:
    a = np.array(a, dtype=float)
    a.flags.writeable = False
    return a


def nominal_loads(robot: Robot, drive: Drive) -> np.ndarray:
    """Return the (4,) wheel loads [N] at the robot's neutral configuration (arm at 0).

    Args:
        robot: The robot (its mass and centre of mass).
        drive: The drive (wheelbase, track).
    """
    import pinocchio as pin

    q = robot.configuration(0.0, 0.0, 0.0, np.zeros(robot.arm_dofs))
    data: pin.Data = robot.model.createData()
    com = pin.centerOfMass(robot.model, data, q)
    mass = float(sum(inertia.mass for inertia in robot.model.inertias))
    return wheel_loads(drive, mass, GRAVITY, com_in_base(robot, com, q))


def build_power_model(
    robot: Robot,
    table: ActuatorTable,
    options: PlantOptions | None = None,
    T0: float = DEFAULT_T0,
) -> PowerModel:
    """Derive the power cost's coefficients from the actuator table and the plant's drive.

    Args:
        robot: The robot (geometry, mass, arm joints).
        table: The actuator table (after the scenario's parameter set).
        options: The plant's options (ground model, χ); None: the defaults.
        T0: Control period of the acceleration term [s], > 0.

    Returns:
        The coefficients of the module docstring.

    Raises:
        ParameterError: The table does not match the robot.
    """
    check_number("T0", T0, 0.0, low_open=True, unit="s")
    drive = build_drive(robot, table, options if options is not None else PlantOptions())
    specs = table.actuators
    r = np.array([s.resistance / s.k_t**2 for s in specs])
    e = np.array([s.k_e / s.k_t for s in specs])
    b = np.array([s.viscous_friction for s in specs])
    tc = np.array([s.coulomb_friction for s in specs])
    eta = table.drive_efficiency
    A = drive.A
    loads = nominal_loads(robot, drive)
    ground = ground_forces(drive, loads)
    tc_total = tc + ground.rolling  # rolling resistance: a load torque ∝ sign(ω) at a wheel
    linear = (e + 2.0 * r * b) / eta
    quadratic = A.T @ np.diag((r * b * b + e * b) / eta) @ A
    inertia = np.array([s.rotor_inertia for s in specs])
    inertial = A.T @ np.diag(r * (inertia / T0) ** 2 / eta) @ A
    sides = np.array([j for j, s in enumerate(specs) if s.role in DRIVE_ROLES], dtype=int)
    turn = drive.A_inv.T[:, YAW]  # motor torques per unit yaw moment
    yaw_gain = float(np.sum(linear[sides] * turn[sides] * A[sides, YAW]))
    rows, joints = _arm_rows(robot, table)
    return PowerModel(
        A=_frozen(A),
        quadratic=_frozen(0.5 * (quadratic + quadratic.T)),
        inertial=_frozen(0.5 * (inertial + inertial.T)),
        gravity_gain=_frozen(linear),
        coulomb=_frozen(linear * tc_total),
        yaw_gain=yaw_gain,
        efficiency=float(eta),
        ground=ground,
        arm_rows=rows,
        arm_joints=joints,
        drive=drive,
    )
