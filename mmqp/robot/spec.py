"""What a robot is, as plain values: :class:`RobotSpec`, the built-in robots, :data:`ROBOTS`.

A :class:`RobotSpec` names a URDF, the end-effector frame, the controlled arm
joints, the joints to lock, the wheels and the base's geometry and limits, and
the actuator table; :class:`mmqp.robot.robot.Robot` builds the Pinocchio model
from it. The package ships two robots, the paper's (:func:`paper_robot_spec`)
and PAL Robotics' TIAGo (:func:`tiago_spec`); :data:`ROBOTS` names them, and
other packages add robots through the ``mmqp.robots`` entry-point group.
"""

from __future__ import annotations

import importlib.metadata
import importlib.resources
import math
from collections.abc import Callable
from dataclasses import dataclass, field
from pathlib import Path

from ..checks import check_number, reject
from ..errors import ConfigError, RobotModelError
from ..registry import Registry, RegistryError
from .urdf_mount import NO_MOUNT, Chassis

__all__ = [
    "ROBOTS",
    "ROBOT_NAMES",
    "TIAGO_ARM_JOINTS",
    "TIAGO_LOCKED",
    "RobotSpec",
    "paper_robot_spec",
    "robot_names",
    "robot_spec",
    "tiago_spec",
]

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
