"""The bound's reduced model: unicycle base + arm joints, and the meter's power on it.

State: base pose (x, y, θ), arm joints q_arm, controlled velocity v = [u, ω, q̇_arm];
input: the acceleration a = v̇. Per actuator j (the energy meter's model,
:mod:`mmqp.energy`), with ω_act = A v and α_act = A a the motors' output speeds and
accelerations (A the plant's motor map, :func:`mmqp.plant.drive.motor_map`, with the
effective track χ·B)::

    τ_load = A⁻ᵀ (M̄ a + ḡ(q_arm)) + τ_rr tanh(ω_act/ω_ε,plant) + A⁻ᵀ e_ω M_yaw f(u, ω)
    τ_m    = τ_load + J_a α_act + b ω_act + τ_c tanh(ω_act/ω_ε)
    p      = R (τ_m/k_t)² + k_e ω_act τ_m/k_t
    P      = Σ_j [V_bus I_standby,j + d(p_j)] + P_electronics

with d(p) = p/η_d when motoring and λ η_d p when braking. Simplifications (the
validation replays the result through the full plant and meter and reports the error):

* M̄ is the rigid bodies' mass matrix reduced through S (rotors left out: the meter
  adds J_a α), held at the starting configuration; Coriolis and centrifugal terms are
  left out (the arm moves slowly; the base's are zero in its own frame).
* ḡ is exact (the symbolic chain's potential energy, :mod:`mmqp.bound.kinematics`).
* The ground: rolling resistance τ_rr and the largest yaw moment M_yaw from the plant's
  ground model at the wheel loads of the starting configuration
  (:func:`mmqp.plant.ground.ground_forces`); the yaw factor f(u, ω) is the model's own
  (:func:`mmqp.plant.ground.yaw_factor`), written symbolically.
* Smoothing for the solver only: |p| and the drive's switch at p = 0 through
  √(p² + ε_p²), and the Coulomb tanh at ``nlp_smoothing`` rad/s; the reported energy
  is the meter's own model on the solution (:meth:`ReducedModel.actuator_samples`).
"""

from __future__ import annotations

from dataclasses import dataclass
from typing import TYPE_CHECKING, Any

import numpy as np
import pinocchio as pin

from ..plant.drive import YAW, Drive
from ..plant.ground import GroundForces, slip_arm, yaw_smoothing
from .casadi_import import require_casadi
from .kinematics import SymbolicKinematics, symbolic_kinematics

if TYPE_CHECKING:
    from ..energy.meter import EnergyModel
    from ..robot.robot import Robot

__all__ = ["NLP_COULOMB_SMOOTHING", "POWER_SMOOTHING", "ReducedModel"]

#: Smoothing speed of the Coulomb tanh in the solver's cost [rad/s] (the meter: 0.01).
NLP_COULOMB_SMOOTHING = 0.05

#: Smoothing ε_p of the drive's motoring/braking switch in the solver's cost [W].
POWER_SMOOTHING = 0.05


def _meter_constants(energy: EnergyModel) -> dict[str, Any]:
    """The per-actuator constants (n_act,) and bus constants of the meter's model."""
    table = energy.table

    def column(attr: str) -> np.ndarray:
        return np.array([getattr(spec, attr) for spec in table.actuators], dtype=float)

    eta = table.drive_efficiency
    return {
        "inertia": column("rotor_inertia") if energy.include_rotor_inertia else 0.0 * column("k_t"),
        "viscous": column("viscous_friction"),
        "coulomb": column("coulomb_friction"),
        "inv_kt": 1.0 / column("k_t"),
        "resistance": column("resistance"),
        "k_e": column("k_e"),
        "standby": table.bus_voltage * column("standby_current"),
        "motoring": 1.0 / eta,
        "braking": energy.regeneration * eta,
        "electronics": table.electronics_power,
    }


@dataclass(frozen=True)
class ReducedModel:
    """The reduced dynamics and power model (see the module docstring).

    Attributes:
        robot: The robot.
        drive: The plant's drive (motor map, χ, ground coefficients).
        ground: The ground constants at the starting configuration.
        energy: The meter's electrical model.
        mass_matrix: (n, n) M̄ of the rigid bodies at the start [kg, kg·m, kg·m²].
        kin: The symbolic kinematics.
    """

    robot: Robot
    drive: Drive
    ground: GroundForces
    energy: EnergyModel
    mass_matrix: np.ndarray
    kin: SymbolicKinematics

    @classmethod
    def build(
        cls, robot: Robot, drive: Drive, ground: GroundForces, energy: EnergyModel, q0: np.ndarray
    ) -> ReducedModel:
        """Build the model around the starting configuration q0 (nq,)."""
        M = pin.crba(robot.model, robot.model.createData(), q0)
        M = np.triu(M) + np.triu(M, 1).T - np.diag(robot.model.armature)
        M_bar = robot.S.T @ M @ robot.S
        return cls(robot, drive, ground, energy, M_bar, symbolic_kinematics(robot))

    def yaw_factor(self, ca: Any, u: Any, w: Any) -> Any:
        """The ground model's yaw factor f(u, ω) ∈ (−1, 1), symbolic."""
        model = self.drive.options.ground
        if model == "none":
            return 0.0 * w
        if model != "combined-slip":
            return ca.tanh(w / yaw_smoothing(self.drive))
        # The constants of the combined-slip model (mmqp.plant.ground's docstring).
        kr = self.drive.options.slip_stiffness * slip_arm(self.drive)
        half = self.drive.chi * self.drive.track / 2.0
        eps2 = (0.5 * kr * yaw_smoothing(self.drive)) ** 2
        share = self.ground.left_share
        total = 0.0
        for sign, weight in ((-1.0, share), (1.0, 1.0 - share)):
            speed = ca.sqrt((u + sign * half * w) ** 2 + eps2)
            a = kr * ca.sqrt(w * w + 1e-12) / speed
            phi_over_a = ca.if_else(
                a < 1e-3, 0.5 - a / 6.0 + a * a / 24.0, (a - 1.0 + ca.exp(-a)) / (a * a)
            )
            total = total + weight * kr * phi_over_a / speed
        return w * total

    def load_torques(self, ca: Any, pose: Any, q_arm: Any, v: Any, a: Any) -> Any:
        """τ_load (n_act,) [N·m] at the outputs, symbolic in pose, q_arm, v, a."""
        d, n = self.drive, self.robot.n
        A_inv_T = ca.DM(np.asarray(d.A_inv).T)
        g = ca.vertcat(ca.DM.zeros(2, 1), self.kin.gravity(pose, q_arm))
        generalised = ca.DM(self.mass_matrix) @ a + g
        yaw = ca.DM.zeros(n, 1)
        yaw[YAW] = 1.0
        generalised = generalised + yaw * self.ground.moment * self.yaw_factor(ca, v[0], v[1])
        omega = ca.DM(np.asarray(d.A)) @ v
        rolling = ca.DM(self.ground.rolling) * ca.tanh(omega / d.options.friction_speed)
        return A_inv_T @ generalised + rolling

    def bus_power(self, ca: Any, pose: Any, q_arm: Any, v: Any, a: Any) -> Any:
        """The solver's smoothed bus power P [W], symbolic (the module docstring)."""
        k = _meter_constants(self.energy)
        A = ca.DM(np.asarray(self.drive.A))
        omega, alpha = A @ v, A @ a
        tau = self.load_torques(ca, pose, q_arm, v, a)
        tau_m = (
            tau
            + ca.DM(k["inertia"]) * alpha
            + ca.DM(k["viscous"]) * omega
            + ca.DM(k["coulomb"]) * ca.tanh(omega / NLP_COULOMB_SMOOTHING)
        )
        i = tau_m * ca.DM(k["inv_kt"])
        p = ca.DM(k["resistance"]) * i * i + ca.DM(k["k_e"]) * omega * i
        root = ca.sqrt(p * p + POWER_SMOOTHING**2)
        motoring, braking = 0.5 * (p + root), 0.5 * (root - p)  # p⁺ and p⁻ (≥ 0)
        drive = k["motoring"] * motoring - k["braking"] * braking
        return ca.sum1(ca.DM(k["standby"]) + drive) + k["electronics"]

    def actuator_samples(
        self, pose: np.ndarray, q_arm: np.ndarray, v: np.ndarray, a: np.ndarray
    ) -> tuple[np.ndarray, np.ndarray, np.ndarray]:
        """The meter's inputs (τ_load, ω_act, α_act), each (k, n_act), at k samples.

        Args:
            pose: (k, 3) base poses [m, m, rad].
            q_arm: (k, n_arm) arm joints [rad or m].
            v: (k, n) velocities [m/s, rad/s].
            a: (k, n) accelerations [m/s², rad/s²].
        """
        ca = require_casadi()
        P, Q = ca.SX.sym("p", 3), ca.SX.sym("q", self.robot.arm_dofs)
        V, Acc = ca.SX.sym("v", self.robot.n), ca.SX.sym("a", self.robot.n)
        f = ca.Function("tau", [P, Q, V, Acc], [self.load_torques(ca, P, Q, V, Acc)])
        tau = np.array(f.map(pose.shape[0])(pose.T, q_arm.T, v.T, a.T)).T
        A = np.asarray(self.drive.A)
        return tau, v @ A.T, a @ A.T
