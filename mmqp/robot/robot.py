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

import importlib.metadata
import importlib.resources
import logging
import math
from collections.abc import Callable
from dataclasses import dataclass, field
from pathlib import Path
from typing import TYPE_CHECKING, NamedTuple

import numpy as np
import pinocchio as pin

from ..checks import check_number, reject
from ..errors import ConfigError, RobotModelError
from ..registry import Registry, RegistryError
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
from .urdf_mount import NO_MOUNT, Chassis

if TYPE_CHECKING:
    from ..actuators.table import ActuatorTable

__all__ = [
    "ROBOTS",
    "ROBOT_NAMES",
    "Dynamics",
    "Robot",
    "RobotSpec",
    "load_robot",
    "paper_robot_spec",
    "robot_names",
    "robot_spec",
    "tiago_spec",
]

logger = logging.getLogger(__name__)


#: Number of seeded samples used to estimate the reachable end-effector heights.
HEIGHT_SAMPLES = 4096

#: Seed of the height-range sampling (results are reproducible).
HEIGHT_SEED = 20191001

# Paper robot geometry (see tools/build_paper_robot.py and urdf/actuators.toml).
PAPER_URDF = "paper_robot.urdf"
PAPER_ARM_JOINTS = ("joint1", "joint2", "joint3", "joint4", "joint5", "joint6")
PAPER_LEFT_WHEELS = ("wheel_fl_joint", "wheel_rl_joint")
PAPER_RIGHT_WHEELS = ("wheel_fr_joint", "wheel_rr_joint")

# TIAGo (PAL Robotics), from example-robot-data's tiago_no_hand.urdf: wheel
# radius = the wheel collision cylinder (0.0985 m), track = 2 × 0.2022 m
# (wheel joint origins), wheel speed limit 10.152 rad/s (joint limit).
TIAGO_URDF = "robots/tiago_description/robots/tiago_no_hand.urdf"
TIAGO_ARM_JOINTS = (
    "torso_lift_joint",
    "arm_1_joint",
    "arm_2_joint",
    "arm_3_joint",
    "arm_4_joint",
    "arm_5_joint",
    "arm_6_joint",
    "arm_7_joint",
)
TIAGO_LOCKED = (
    ("head_1_joint", 0.0),
    ("head_2_joint", 0.0),
    ("wheel_left_joint", 0.0),
    ("wheel_right_joint", 0.0),
)
TIAGO_WHEEL_RADIUS = 0.0985
TIAGO_TRACK = 0.4044
TIAGO_WHEEL_SPEED = 10.152284264


@dataclass(frozen=True)
class RobotSpec:
    """What mmqp needs to know about a mobile manipulator besides its URDF.

    Attributes:
        name: Short name used in logs and reports.
        urdf: Path of the URDF file.
        ee_frame: Name of the end-effector frame (a link or frame of the URDF).
        arm_joints: Controlled 1-DoF joints, in the order of v[2:].
        locked_joints: (joint, value) pairs held fixed [rad or m]; a continuous
            joint is locked at the given angle.
        left_wheels: Wheel joints of the left side (spin (u − ω·track/2)/r).
        right_wheels: Wheel joints of the right side (spin (u + ω·track/2)/r).
        wheel_radius: Wheel radius r [m] (NaN, the default, for a kinematic base
            given by ``base_limits``; see :attr:`wheeled`).
        track: Distance between the left and right wheel contact lines [m] (NaN: idem).
        wheel_speed_limit: Largest wheel spin rate [rad/s] (NaN: idem).
        package_dirs: Folders searched for ``package://`` URIs (meshes only).
        armature: (joint, inertia) pairs: rotor inertia reflected to the joint's
            velocity [kg·m² or kg], added to the diagonal of the mass matrix.
        actuator_table: TOML file of the robot's motors (``mmqp.actuators``), needed by
            the dynamic plant, the energy meter and the energy weighting; ``"estimated"``:
            estimated from the URDF (:mod:`mmqp.robot.actuator_estimate`); None: none.
        base_limits: (speed [m/s], turn rate [rad/s]) limits of a kinematic unicycle
            base with no wheel geometry; None: derived from the wheels.
        mount: (6,) pose of the URDF's root link on the base frame: x, y, z [m],
            roll, pitch, yaw [rad] (:mod:`mmqp.robot.urdf_mount`).
        chassis: A platform body added under the mount, or None.
        urdf_text: The URDF's XML, used instead of reading ``urdf`` (a reopened Run).
        robot_file: The text of the robot file this spec was read from, or None.
        chain_ratio: Wheel speed / drive motor output speed [-] (estimated actuators).
        wheelbase: Front-to-rear wheel distance [m] for estimated actuators (None: track).
    """

    name: str
    urdf: str
    ee_frame: str
    arm_joints: tuple[str, ...]
    wheel_radius: float = math.nan
    track: float = math.nan
    wheel_speed_limit: float = math.nan
    locked_joints: tuple[tuple[str, float], ...] = ()
    left_wheels: tuple[str, ...] = ()
    right_wheels: tuple[str, ...] = ()
    package_dirs: tuple[str, ...] = field(default=())
    armature: tuple[tuple[str, float], ...] = ()
    actuator_table: str | None = None
    base_limits: tuple[float, float] | None = None
    mount: tuple[float, ...] = NO_MOUNT
    chassis: Chassis | None = None
    urdf_text: str | None = None
    robot_file: str | None = None
    chain_ratio: float = 1.0
    wheelbase: float | None = None

    def __post_init__(self) -> None:
        where = f"robot {self.name!r}: "
        wheeled = ("wheel_radius", "track", "wheel_speed_limit")
        if self.base_limits is None or not all(math.isnan(getattr(self, k)) for k in wheeled):
            for key, unit in zip(wheeled, ("m", "m", "rad/s"), strict=True):
                check_number(
                    key, getattr(self, key), 0.0, low_open=True, unit=unit,
                    error=RobotModelError, where=where,
                )  # fmt: skip
        if self.base_limits is not None:
            for key, value, unit in zip(
                ("speed limit", "turn rate limit"), self.base_limits, ("m/s", "rad/s"), strict=True
            ):
                check_number(
                    key, value, 0.0, low_open=True, unit=unit, error=RobotModelError, where=where
                )
        if len(self.mount) != len(NO_MOUNT):
            raise reject(
                "mount", self.mount, "6 numbers: x, y, z [m], roll, pitch, yaw [rad]",
                error=RobotModelError, where=where,
            )  # fmt: skip
        for key, value in zip(("x", "y", "z", "roll", "pitch", "yaw"), self.mount, strict=True):
            check_number(f"mount {key}", value, error=RobotModelError, where=where)
        for joint, inertia in self.armature:
            check_number(
                f"armature of {joint!r}", inertia, 0.0, unit="kg·m² or kg",
                error=RobotModelError, where=where,
            )  # fmt: skip
        if not self.arm_joints:
            raise reject(
                "arm_joints", self.arm_joints, "at least one controlled joint",
                error=RobotModelError, where=where,
            )  # fmt: skip

    @property
    def wheeled(self) -> bool:
        """Whether the base has wheel geometry (radius, track, speed limit), not only limits."""
        return not math.isnan(self.wheel_radius)


def _example_robot_data_dir() -> Path:
    """Return the folder of example-robot-data's robots (the pip package ships no loader)."""
    try:
        dist = importlib.metadata.distribution("example-robot-data")
    except importlib.metadata.PackageNotFoundError as exc:  # pragma: no cover - a dependency
        raise RobotModelError(
            "example-robot-data is not installed; install it with `pip install example-robot-data`"
        ) from exc
    return Path(str(dist.locate_file("cmeel.prefix/share/example-robot-data")))


def paper_robot_spec() -> RobotSpec:
    """Return the spec of the paper's robot shipped in ``urdf/`` (skid-steer + 6R arm).

    Wheel radius, track and the wheel speed limit (motor speed × chain ratio)
    come from the actuator table ``urdf/actuators.toml``.
    """
    from ..actuators.table import load_actuator_table

    table = load_actuator_table()
    side = table.by_name("left")
    urdf = importlib.resources.files("mmqp.urdf") / PAPER_URDF
    # Each side motor turns its two wheels through the chain: its reflected rotor
    # inertia J_a seen at the wheel speed is J_a / chain_ratio², shared by two wheels.
    armature = [(joint, table.by_joint(joint).rotor_inertia) for joint in PAPER_ARM_JOINTS]
    for wheels, motor in ((PAPER_LEFT_WHEELS, "left"), (PAPER_RIGHT_WHEELS, "right")):
        per_wheel = table.by_name(motor).rotor_inertia / table.chain_ratio**2 / len(wheels)
        armature += [(wheel, per_wheel) for wheel in wheels]
    return RobotSpec(
        name="paper",
        urdf=str(urdf),
        ee_frame="ee_link",
        arm_joints=PAPER_ARM_JOINTS,
        left_wheels=PAPER_LEFT_WHEELS,
        right_wheels=PAPER_RIGHT_WHEELS,
        wheel_radius=table.wheel_radius,
        track=table.track,
        wheel_speed_limit=side.speed_limit * table.chain_ratio,
        armature=tuple(armature),
        actuator_table=str(importlib.resources.files("mmqp.urdf") / "actuators.toml"),
    )


def tiago_spec(
    arm_joints: tuple[str, ...] = TIAGO_ARM_JOINTS,
    locked_joints: tuple[tuple[str, float], ...] = TIAGO_LOCKED,
) -> RobotSpec:
    """Return the spec of PAL Robotics' TIAGo (``tiago_no_hand`` of example-robot-data).

    By default the torso lift and the seven arm joints are controlled and the
    head and the two drive wheels are locked: the head does not move the end
    effector, and the wheels are represented by the unicycle velocity [u, ω]
    of the planar base (their spin does not change any frame above the base).
    Pass other tuples to control or lock a different set; every movable joint
    must be in exactly one of them.

    Args:
        arm_joints: Controlled joints, in order.
        locked_joints: (joint, value) pairs held fixed.
    """
    base = _example_robot_data_dir()
    return RobotSpec(
        name="tiago",
        urdf=str(base / TIAGO_URDF),
        ee_frame="arm_tool_link",
        arm_joints=tuple(arm_joints),
        locked_joints=tuple(locked_joints),
        wheel_radius=TIAGO_WHEEL_RADIUS,
        track=TIAGO_TRACK,
        wheel_speed_limit=TIAGO_WHEEL_SPEED,
        package_dirs=(str(base.parent),),
        actuator_table=str(importlib.resources.files("mmqp.urdf") / "tiago_actuators.toml"),
    )


#: The robots mmqp ships: name -> (factory of its RobotSpec, one line for listings).
_BUILT_IN_ROBOTS = {
    "paper": (paper_robot_spec, "the paper's skid-steer platform with a 6R arm (urdf/)"),
    "tiago": (tiago_spec, "PAL Robotics' TIAGo, torso lift and 7-DoF arm (example-robot-data)"),
}

#: Robot names -> factories returning a :class:`RobotSpec`; other packages add
#: robots through the ``mmqp.robots`` entry-point group.
ROBOTS: Registry[Callable[[], RobotSpec]] = Registry("robot", "mmqp.robots")
for _name, (_factory, _doc) in _BUILT_IN_ROBOTS.items():
    ROBOTS.register(_name, _factory, doc=_doc)
del _name, _factory, _doc

#: The robots mmqp ships, by name (:func:`robot_names` adds the registered ones).
ROBOT_NAMES = tuple(_BUILT_IN_ROBOTS)


def robot_names() -> tuple[str, ...]:
    """Return every robot name :func:`load_robot` accepts: the built-in ones, then plugins'."""
    return ROBOTS.names()


def robot_spec(name: str) -> RobotSpec:
    """Return the :class:`RobotSpec` that the robot registered as ``name`` builds.

    Raises:
        RobotModelError: The name is not registered (the message lists the
            names), its factory cannot be imported, or it returns no RobotSpec.
    """
    try:
        factory = ROBOTS.get(name)
    except (ConfigError, RegistryError) as exc:
        raise RobotModelError(str(exc)) from exc
    spec = factory()
    if not isinstance(spec, RobotSpec):
        raise RobotModelError(
            f"robot {name!r}: its factory returned {type(spec).__name__}; accepted: a RobotSpec"
        )
    return spec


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
