"""A mobile manipulator on a unicycle base, loaded from a URDF into Pinocchio.

The URDF's root link is attached to the world by a planar joint (nq = 4:
x, y, cos θ, sin θ; nv = 3: body-frame vx, vy, ωz). The controlled velocity is

    v = [u, ω, q̇_arm]        (n = 2 + number of arm joints)

with u the forward speed [m/s] and ω the yaw rate [rad/s] of the base. The
lateral body velocity vy is zero by construction (no side slip at the axle
centre): the constant selection matrix ``S`` (nv × n) maps v to Pinocchio's
velocity, including the wheel spin rates of a differential or skid-steer base
(left wheels (u − ω·track/2)/r, right wheels (u + ω·track/2)/r).

Joints that are neither controlled nor wheels are locked at a given value with
``pinocchio.buildReducedModel``; the user's model is never mutated and every
``Robot`` holds its own ``Data``.
"""

from __future__ import annotations

import logging
import math
from typing import TYPE_CHECKING, NamedTuple

import numpy as np
import pinocchio as pin

from .model import (
    ESTIMATED,
    build_full_model,
    check_roles,
    ee_frame_id,
    joint_limits,
    reduced_model,
    urdf_source,
    velocity_layout,
)
from .model import ROOT_JOINT as ROOT_JOINT  # where it was defined before
from .spec import RobotSpec, robot_spec

if TYPE_CHECKING:
    from ..actuators.table import ActuatorTable

__all__ = ["Dynamics", "Robot", "load_robot"]

logger = logging.getLogger(__name__)


#: Number of seeded samples used to estimate the reachable end-effector heights.
HEIGHT_SAMPLES = 4096

#: Seed of the height-range sampling (results are reproducible).
HEIGHT_SEED = 20191001


def load_robot(robot: str | RobotSpec) -> Robot:
    """Load a robot by name (``"paper"``, ``"tiago"``, or a registered one) or from a spec.

    Args:
        robot: A name of :data:`ROBOTS` (:func:`robot_names`), or a :class:`RobotSpec`.

    Raises:
        RobotModelError: The name is unknown or the model cannot be built.
    """
    if isinstance(robot, RobotSpec):
        return Robot(robot)
    return Robot(robot_spec(robot))


class Dynamics(NamedTuple):
    """Reduced rigid-body dynamics M̄ v̇ + c̄ + ḡ = Sᵀ τ at one state (see ``Robot.dynamics``).

    Attributes:
        M: (n, n) symmetric positive-definite mass matrix.
        c: (n,) Coriolis and centrifugal terms C̄(q, v) v.
        g: (n,) gravity terms.
    """

    M: np.ndarray
    c: np.ndarray
    g: np.ndarray


class Robot:
    """A mobile manipulator: Pinocchio model, unicycle map S, kinematics and limits.

    Attributes:
        spec: The spec this robot was built from.
        model: Pinocchio model (planar root, locked joints removed). Not mutated.
        data: This robot's own Pinocchio scratch data.
        n: Number of controlled velocities, 2 + number of arm joints.
        S: (nv, n) constant map from v = [u, ω, q̇_arm] to Pinocchio's velocity.
        arm_lower: (n − 2,) lower position limits of the arm joints [rad or m].
        arm_upper: (n − 2,) upper position limits of the arm joints [rad or m].
        velocity_limit: (n,) largest |v_i|: u [m/s], ω [rad/s], arm [rad/s or m/s].
        effort_limit: (n − 2,) arm joint effort limits [N·m or N] from the URDF.
        urdf_xml: The URDF text the model was built from, mounted and with its
            chassis (:func:`mmqp.robot.model.urdf_source`); viewers read it.
    """

    def __init__(self, spec: RobotSpec) -> None:
        self.urdf_xml: str = urdf_source(spec)
        full = build_full_model(spec, self.urdf_xml)
        check_roles(full, spec)
        model = reduced_model(full, spec)
        self.spec = spec
        self.model: pin.Model = model
        self.data: pin.Data = model.createData()
        self.ee_frame_id: int = ee_frame_id(model, spec)
        layout = velocity_layout(model, spec)
        self.n: int = layout.S.shape[1]
        self.S: np.ndarray = layout.S
        self._root_q = layout.root_q
        self._arm_q = layout.arm_q
        self._arm_v = layout.arm_v
        limits = joint_limits(model, spec, layout)
        self.arm_lower = limits.arm_lower
        self.arm_upper = limits.arm_upper
        self.velocity_limit = limits.velocity_limit
        self.effort_limit = limits.effort_limit
        self._height_range: tuple[float, float] | None = None
        self._actuators: ActuatorTable | None = None

    # ------------------------------------------------------------------ configurations
    @property
    def arm_dofs(self) -> int:
        """Number of controlled arm joints."""
        return self.n - 2

    @property
    def arm_joint_names(self) -> tuple[str, ...]:
        """Names of the controlled arm joints, in the order of v[2:]."""
        return self.spec.arm_joints

    @property
    def arm_q_index(self) -> np.ndarray:
        """(n − 2,) indices of the arm joints in the configuration vector q."""
        return self._arm_q.copy()

    def configuration(self, x: float, y: float, theta: float, q_arm: np.ndarray) -> np.ndarray:
        """Return the Pinocchio configuration (nq,) for a base pose and arm joint positions.

        Args:
            x: Base position along the world x axis [m].
            y: Base position along the world y axis [m].
            theta: Base heading about +z [rad].
            q_arm: (n − 2,) arm joint positions [rad or m].
        """
        q = pin.neutral(self.model)
        r = self._root_q
        q[r : r + 4] = (x, y, math.cos(theta), math.sin(theta))
        q[self._arm_q] = np.asarray(q_arm, dtype=float)
        return q

    def base_pose(self, q: np.ndarray) -> tuple[float, float, float]:
        """Return the base pose (x [m], y [m], θ [rad]) of configuration q (nq,)."""
        r = self._root_q
        return float(q[r]), float(q[r + 1]), math.atan2(q[r + 3], q[r + 2])

    def arm_configuration(self, q: np.ndarray) -> np.ndarray:
        """Return the (n − 2,) arm joint positions held in configuration q (nq,)."""
        return q[self._arm_q]

    def integrate(self, q: np.ndarray, v: np.ndarray, dt: float) -> np.ndarray:
        """Move q (nq,) with the constant controlled velocity v (n,) for dt [s].

        Uses ``pin.integrate``: the base follows the exact arc of the constant
        body twist (u, 0, ω), so the no-side-slip constraint holds exactly.
        """
        return pin.integrate(self.model, q, self.S @ (np.asarray(v) * dt))

    def actuators(self) -> ActuatorTable | None:
        """Return the robot's actuator table (loaded or estimated once), or None if it has none."""
        if self.spec.actuator_table is None:
            return None
        if self._actuators is None:
            if self.spec.actuator_table == ESTIMATED:
                from .actuator_estimate import estimate_actuators

                self._actuators = estimate_actuators(self).table
            else:
                from ..actuators.table import load_actuator_table

                self._actuators = load_actuator_table(self.spec.actuator_table)
        return self._actuators

    # ------------------------------------------------------------------ dynamics
    def dynamics(self, q: np.ndarray, v: np.ndarray) -> Dynamics:
        """Return the rigid-body dynamics reduced to v = [u, ω, q̇_arm] at (q, v).

        With S the constant no-side-slip map (v_full = S v, so v̇_full = S v̇):
        M̄ = Sᵀ M S (M from CRBA, rotor inertias on its diagonal), c̄ = Sᵀ C(q, Sv) S v,
        ḡ = Sᵀ g(q). The lateral constraint force lies in the null space of Sᵀ
        and drops out, so M̄ v̇ + c̄ + ḡ = Sᵀ τ is the reduced equation of motion.

        Args:
            q: (nq,) configuration.
            v: (n,) controlled velocity.

        Returns:
            M (n, n) [kg, kg·m, kg·m²], c (n,) and g (n,) [N or N·m].
        """
        m, d, S = self.model, self.data, self.S
        M = pin.crba(m, d, q)
        M = np.triu(M) + np.triu(M, 1).T
        g = pin.computeGeneralizedGravity(m, d, q)
        nle = pin.nonLinearEffects(m, d, q, S @ v)
        return Dynamics(S.T @ M @ S, S.T @ (nle - g), S.T @ g)

    # ------------------------------------------------------------------ kinematics
    def kinematics(self, q: np.ndarray) -> tuple[np.ndarray, np.ndarray]:
        """Return the end-effector position h (3,) [m] and Jacobian J (3, n) at q (nq,).

        J maps v = [u, ω, q̇_arm] to the end-effector velocity in the world frame:
        ḣ = J v. One Pinocchio pass computes both.
        """
        J6 = pin.computeFrameJacobian(
            self.model, self.data, q, self.ee_frame_id, pin.LOCAL_WORLD_ALIGNED
        )
        h = self.data.oMf[self.ee_frame_id].translation.copy()
        return h, J6[:3] @ self.S

    def fk(self, q: np.ndarray) -> np.ndarray:
        """Return the end-effector position h (3,) in the world frame [m] at q (nq,)."""
        pin.framesForwardKinematics(self.model, self.data, q)
        return self.data.oMf[self.ee_frame_id].translation.copy()

    def jacobian(self, q: np.ndarray) -> np.ndarray:
        """Return the (3, n) end-effector position Jacobian at q (nq,)."""
        return self.kinematics(q)[1]

    @staticmethod
    def manipulability(J: np.ndarray) -> float:
        """Return Yoshikawa's manipulability w = sqrt(det(J Jᵀ)) of a (3, k) Jacobian (eq. 12)."""
        A = J @ J.T
        if A.shape == (3, 3):  # the rule of Sarrus: ~10x cheaper than np.linalg.det here
            (a, b, c), (d, e, f), (g, h, i) = A.tolist()
            det = a * (e * i - f * h) - b * (d * i - f * g) + c * (d * h - e * g)
        else:
            det = float(np.linalg.det(A))
        return math.sqrt(max(det, 0.0))

    def arm_manipulability(self, J: np.ndarray) -> float:
        """Return the manipulability of the arm alone, from the arm columns J[:, 2:] of J (3, n)."""
        return self.manipulability(J[:, 2:])

    def within_limits(self, q: np.ndarray, tol: float = 0.0) -> bool:
        """Whether the arm joints of q (nq,) lie within their position limits (± tol)."""
        qa = q[self._arm_q]
        return bool(np.all(qa >= self.arm_lower - tol) and np.all(qa <= self.arm_upper + tol))

    def height_range(self) -> tuple[float, float]:
        """Return the lowest and highest end-effector height [m] over the arm's joint ranges.

        Estimated once (then cached) from HEIGHT_SAMPLES seeded samples of the
        arm joints within their limits, with the base at the origin. Heights
        outside this range cannot be reached; heights inside may still need a
        stretched arm.
        """
        if self._height_range is None:
            rng = np.random.default_rng(HEIGHT_SEED)
            samples = rng.uniform(self.arm_lower, self.arm_upper, (HEIGHT_SAMPLES, self.arm_dofs))
            heights = np.empty(HEIGHT_SAMPLES)
            for k, qa in enumerate(samples):
                heights[k] = self.fk(self.configuration(0.0, 0.0, 0.0, qa))[2]
            self._height_range = (float(heights.min()), float(heights.max()))
        return self._height_range

    def copy(self) -> Robot:
        """Return a robot on the same model with its own scratch data (for another thread)."""
        other = object.__new__(Robot)
        other.__dict__.update(self.__dict__)
        other.data = self.model.createData()
        return other

    def __repr__(self) -> str:
        return (
            f"Robot({self.spec.name!r}, n={self.n}, arm={list(self.spec.arm_joints)}, "
            f"ee={self.spec.ee_frame!r})"
        )
