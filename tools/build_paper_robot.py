"""Generate ``paper_robot.urdf``, the paper's mobile manipulator, from named dimensions.

A development tool, not installed: run ``python tools/build_paper_robot.py`` from a checkout
(with mmqp installed, e.g. ``pip install -e .``) to rewrite ``urdf/paper_robot.urdf`` from
``urdf/actuators.toml``, or ``python tools/build_paper_robot.py --output PATH`` to write
elsewhere. ``tests/test_urdf.py`` checks that the committed URDF is this script's output.

The robot is the one of Acosta Núñez et al., "Energy-Saver Mobile Manipulator Based on
Numerical Methods", Electronics 8(10):1100, 2019, sec. 5.1: a skid-steer ("unicycle")
platform whose two ROBOTIS H54-200 servos each drive the two wheels of one side through a
chain, carrying a six-joint arm built from ROBOTIS Manipulator-H parts (H54-200 servos at
joints 1-2, H54-100 at 3-4, H42-20 at 5-6), powered by a 7S 15 Ah LiPo. The paper prints
no dimensions; the constants below say where each figure comes from.

Every mass is a named constant (servo masses come from ``actuators.toml``); every inertia
is computed from solid boxes and cylinders, moved to the link's centre of mass with the
parallel-axis theorem. Joint effort and velocity limits, and the wheel radius, track and
wheelbase, come from ``actuators.toml``; a wheel turns ``chain_ratio`` times faster than
its side's motor and receives at most the motor torque divided by ``chain_ratio``.

Frames: x forward, y left, z up. Every joint frame is aligned with its parent's at zero
configuration, so at q = 0 the upper arm points up and the forearm points forward.
"""

from __future__ import annotations

import argparse
import math
import sys
from collections.abc import Iterable, Sequence
from dataclasses import dataclass
from pathlib import Path

import numpy as np

from mmqp.actuators import ActuatorTable, load_actuator_table

__all__ = ["DEFAULT_OUTPUT", "DEFAULT_TABLE", "ROBOT_NAME", "build_urdf", "main"]

URDF_DIR = Path(__file__).resolve().parents[1] / "urdf"
DEFAULT_TABLE = URDF_DIR / "actuators.toml"
DEFAULT_OUTPUT = URDF_DIR / "paper_robot.urdf"
ROBOT_NAME = "paper_mobile_manipulator"

# --- platform ------------------------------------------------------------------------
# Wheel radius (0.10 m), track (0.45 m) and wheelbase (0.40 m) are read from the
# [platform] table of actuators.toml, so that the URDF and the drive model share them.
WHEEL_WIDTH = 0.06  # [m] estimate for a 0.2 m rubber wheel
WHEEL_MASS = 0.60  # [kg] rubber tyre on a hub, estimate (0.5-0.7 kg for this size)
CHASSIS_SIZE = (0.55, 0.38, 0.20)  # [m] length, width, height of the casing (brief: about
#   0.55 x 0.40 x 0.20); 0.38 wide leaves 5 mm to the wheels' inner faces (0.45 - 0.06 = 0.39)
CHASSIS_Z = 0.05  # [m] casing centre above the axle: 5 cm ground clearance, top 0.25 m up
CHASSIS_MASS = 11.0  # [kg] frame, casing, chains and sprockets, computer and boards,
#   estimate chosen so that the platform (with battery, motors, wheels) weighs 17.7 kg
BATTERY_SIZE = (0.20, 0.13, 0.05)  # [m] 7S 15 Ah LiPo pack (388 Wh), estimate
BATTERY_MASS = 2.6  # [kg] 388 Wh at ~150 Wh/kg, a typical LiPo pack figure
BATTERY_X = -0.05  # [m] on the casing floor, behind the centre to offset the arm
CASING_FLOOR = 0.01  # [m] floor plate thickness under the battery
H54_200_SIZE = 0.126  # [m] long side of the H54-200 (54 x 126 x 54 mm, e-Manual)
H54_100_SIZE = 0.108  # [m] long side of the H54-100 (54 x 108 x 54 mm, e-Manual)
H54_SECTION = 0.054  # [m] square section of the H54 servos
H42_SIZE = 0.084  # [m] long side of the H42-20 (42 x 84 x 42 mm, e-Manual)
H42_SECTION = 0.042  # [m] square section of the H42-20
PLATFORM_MOTOR_Y = 0.12  # [m] each side motor lies along x between its two sprockets

# --- arm: ROBOTIS Manipulator-H joint layout ---------------------------------------------
# Joint offsets are those of ROBOTIS' manipulator_h_description (joint1 0.126 m above the
# base, joint2 0.033 m above joint1, joint2->joint3 (0.030, 0.264) m, joint3->joint4
# (0.195, 0.030) m, joint4->joint5 0.063 m, joint5->joint6 0.123 m), with their sideways
# (y) offsets, which cancel along the chain, dropped: axes 4, 5, 6 meet at the wrist centre.
ARM_MOUNT_X = 0.15  # [m] arm base ahead of the platform centre (casing front at 0.275 m)
ARM_PLATE_SIZE = (0.12, 0.12, 0.006)  # [m] aluminium base plate on the casing top
ARM_PLATE_MASS = 0.15  # [kg] 0.12 x 0.12 x 0.006 m of aluminium is 0.23 kg; lightened
BASE_TO_JOINT1 = 0.126  # [m]
JOINT1_TO_JOINT2 = 0.033  # [m]
UPPER_ARM = (0.030, 0.264)  # [m] (x, z) from joint2 to joint3
FOREARM = (0.195, 0.030)  # [m] (x, z) from joint3 to joint4
JOINT4_TO_JOINT5 = 0.063  # [m] along x, to the wrist centre
JOINT5_TO_JOINT6 = 0.123  # [m] along x, to the tool flange
TOOL_LENGTH = 0.035  # [m] flange to the tool-centre point (flange plate and tool block)
FLANGE_RADIUS = 0.035  # [m]
FLANGE_THICKNESS = 0.010  # [m]
TOOL_SECTION = 0.07  # [m] square section of the tool block
SHOULDER_PLATE_SIZE = (0.07, 0.07, 0.006)  # [m] horn plate between joint1 and its servo
UPPER_ARM_SECTION = (0.05, 0.07)  # [m] (x, y) section of the upper-arm side plates
FOREARM_SECTION = (0.07, 0.05)  # [m] (y, z) section of the forearm bracket
WRIST_SECTION = 0.05  # [m] square (y, z) section of the wrist brackets

# Structural masses beside each link's servo. ROBOTIS' description gives link masses of
# 0.86, 0.95, 1.30, 1.16, 0.45, 0.43 kg and a 0.5 kg gripper (5.7 kg in all); each link
# below is its servo plus the remainder, as an estimate.
SHOULDER_BRACKET_MASS = 0.10  # [kg] link1: horn plate under the joint2 servo
UPPER_ARM_FRAME_MASS = 0.55  # [kg] link2: side plates from joint2 to joint3
FOREARM_FRAME_MASS = 0.42  # [kg] link3: bracket from joint3 to the joint4 servo
WRIST_BRACKET_MASS = 0.10  # [kg] link4
WRIST_FRAME_MASS = 0.09  # [kg] link5
FLANGE_MASS = 0.10  # [kg] link6 flange
TOOL_MASS = 0.33  # [kg] link6 tool block, standing in for the Manipulator-H's gripper

# Joint limits [rad]: yaw and rolls turn a full circle; the shoulder keeps the real
# arm's ±π/2; elbow and wrist pitch get ±0.75π (ROBOTIS' description: ±π/2) so that the
# end effector can be held 0.45-0.75 m above the ground beside and ahead of the platform.
JOINT_LIMITS = {
    "joint1": (-math.pi, math.pi),
    "joint2": (-0.5 * math.pi, 0.5 * math.pi),
    "joint3": (-0.75 * math.pi, 0.75 * math.pi),
    "joint4": (-math.pi, math.pi),
    "joint5": (-0.75 * math.pi, 0.75 * math.pi),
    "joint6": (-math.pi, math.pi),
}

MATERIALS = {  # name -> rgba
    "dark_grey": (0.25, 0.25, 0.27, 1.0),  # chassis
    "black": (0.05, 0.05, 0.05, 1.0),  # wheels
    "battery_blue": (0.15, 0.30, 0.60, 1.0),
    "light_grey": (0.80, 0.80, 0.82, 1.0),  # arm structure
    "accent": (0.95, 0.45, 0.10, 1.0),  # servos
}

_AXES = {"x": (1.0, 0.0, 0.0), "y": (0.0, 1.0, 0.0), "z": (0.0, 0.0, 1.0)}
# rpy turning a URDF cylinder (axis z) onto the named axis
_CYLINDER_RPY = {"x": (0.0, math.pi / 2, 0.0), "y": (math.pi / 2, 0.0, 0.0), "z": (0.0, 0.0, 0.0)}


@dataclass(frozen=True)
class Solid:
    """A homogeneous solid in its link's frame, axis-aligned.

    Attributes:
        name: Name of its visual and collision elements.
        shape: ``"box"`` or ``"cylinder"``.
        size: Box edge lengths (x, y, z) [m], or cylinder (radius, length) [m].
        mass: Its mass [kg].
        centre: Its centre in the link frame [m].
        material: A key of :data:`MATERIALS`.
        axis: The cylinder's axis, ``"x"``, ``"y"`` or ``"z"`` (ignored for boxes).
    """

    name: str
    shape: str
    size: tuple[float, ...]
    mass: float
    centre: tuple[float, float, float]
    material: str
    axis: str = "z"

    def inertia(self) -> np.ndarray:
        """(3, 3) inertia tensor about its own centre, in the link axes [kg·m²]."""
        m = self.mass
        if self.shape == "box":
            lx, ly, lz = self.size
            return np.diag([ly**2 + lz**2, lx**2 + lz**2, lx**2 + ly**2]) * m / 12.0
        radius, length = self.size
        along = 0.5 * m * radius**2
        across = m * (3.0 * radius**2 + length**2) / 12.0
        return np.diag([along if self.axis == a else across for a in "xyz"])

    def geometry(self) -> str:
        """The URDF ``<geometry>`` element."""
        if self.shape == "box":
            return f'<geometry><box size="{_vec(self.size)}"/></geometry>'
        radius, length = self.size
        return f'<geometry><cylinder radius="{_f(radius)}" length="{_f(length)}"/></geometry>'

    def rpy(self) -> tuple[float, float, float]:
        """Orientation of the geometry in the link frame (roll, pitch, yaw) [rad]."""
        return _CYLINDER_RPY[self.axis] if self.shape == "cylinder" else (0.0, 0.0, 0.0)


def box(
    name: str, size: Sequence[float], mass: float, centre: Sequence[float], material: str
) -> Solid:
    """A solid box (see :class:`Solid`)."""
    return Solid(name, "box", tuple(size), mass, tuple(centre), material)


def cylinder(
    name: str,
    radius: float,
    length: float,
    axis: str,
    mass: float,
    centre: Sequence[float],
    material: str,
) -> Solid:
    """A solid cylinder along ``axis`` (see :class:`Solid`)."""
    return Solid(name, "cylinder", (radius, length), mass, tuple(centre), material, axis)


def composite(solids: Iterable[Solid]) -> tuple[float, np.ndarray, np.ndarray]:
    """Mass, centre of mass and inertia about it of a set of solids.

    Args:
        solids: The parts of one link.

    Returns:
        ``(mass [kg], com (3,) [m], inertia (3, 3) about the com [kg·m²])``, by the
        parallel-axis theorem ``I = Σ (I_i + m_i (|d_i|² E − d_i d_iᵀ))``.
    """
    parts = list(solids)
    mass = sum(p.mass for p in parts)
    com = sum(p.mass * np.asarray(p.centre) for p in parts) / mass
    inertia = np.zeros((3, 3))
    for p in parts:
        d = np.asarray(p.centre) - com
        inertia += p.inertia() + p.mass * (d @ d * np.eye(3) - np.outer(d, d))
    return mass, com, inertia


def _f(x: float) -> str:
    """Format a number for the URDF (12 significant digits, no negative zero)."""
    x = float(x)
    return "0" if abs(x) < 1e-15 else format(x, ".12g")


def _vec(values: Iterable[float]) -> str:
    return " ".join(_f(v) for v in values)


def _origin(xyz: Sequence[float], rpy: Sequence[float] = (0.0, 0.0, 0.0)) -> str:
    return f'<origin xyz="{_vec(xyz)}" rpy="{_vec(rpy)}"/>'


def link_xml(name: str, solids: Sequence[Solid], markers: Sequence[Solid] = ()) -> list[str]:
    """URDF lines of a link: inertia of ``solids``, visual and collision of each.

    Args:
        name: Link name.
        solids: Its massive parts; none for a massless frame.
        markers: Visual-only parts (mass ignored).

    Returns:
        The ``<link>`` element, one line per child element.
    """
    lines = [f'  <link name="{name}">']
    if solids:
        mass, com, inertia = composite(solids)
        (ixx, ixy, ixz), (_, iyy, iyz), (_, _, izz) = inertia
        lines += [
            "    <inertial>",
            f"      {_origin(com)}",
            f'      <mass value="{_f(mass)}"/>',
            f'      <inertia ixx="{_f(ixx)}" ixy="{_f(ixy)}" ixz="{_f(ixz)}" '
            f'iyy="{_f(iyy)}" iyz="{_f(iyz)}" izz="{_f(izz)}"/>',
            "    </inertial>",
        ]
    for part in (*solids, *markers):
        lines += [
            f'    <visual name="{part.name}">',
            f"      {_origin(part.centre, part.rpy())}",
            f"      {part.geometry()}",
            f'      <material name="{part.material}"/>',
            "    </visual>",
        ]
    for part in solids:
        lines += [
            f'    <collision name="{part.name}">',
            f"      {_origin(part.centre, part.rpy())}",
            f"      {part.geometry()}",
            "    </collision>",
        ]
    lines.append("  </link>")
    return lines


def joint_xml(
    name: str,
    kind: str,
    parent: str,
    child: str,
    xyz: Sequence[float],
    axis: str | None = None,
    effort: float | None = None,
    velocity: float | None = None,
) -> list[str]:
    """URDF lines of a joint.

    Args:
        name: Joint name.
        kind: ``"fixed"``, ``"revolute"`` or ``"continuous"``.
        parent: Parent link.
        child: Child link.
        xyz: Child frame origin in the parent frame [m] (frames stay aligned).
        axis: Rotation axis, ``"x"``, ``"y"`` or ``"z"``, for moving joints.
        effort: Torque limit [N·m], for moving joints.
        velocity: Speed limit [rad/s], for moving joints.

    Returns:
        The ``<joint>`` element, one line per child element.
    """
    lines = [
        f'  <joint name="{name}" type="{kind}">',
        f"    {_origin(xyz)}",
        f'    <parent link="{parent}"/>',
        f'    <child link="{child}"/>',
    ]
    if kind != "fixed":
        lines.append(f'    <axis xyz="{_vec(_AXES[axis])}"/>')
        bounds = ""
        if kind == "revolute":
            lower, upper = JOINT_LIMITS[name]
            bounds = f' lower="{_f(lower)}" upper="{_f(upper)}"'
        lines.append(f'    <limit effort="{_f(effort)}" velocity="{_f(velocity)}"{bounds}/>')
    lines.append("  </joint>")
    return lines


def _platform(table: ActuatorTable) -> list[str]:
    chain = table.chain_ratio
    casing_bottom = CHASSIS_Z - CHASSIS_SIZE[2] / 2
    lines = link_xml("base_footprint", ())
    lines += joint_xml(
        "base_footprint_joint", "fixed", "base_footprint", "base_link", (0, 0, table.wheel_radius)
    )
    lines += link_xml(
        "base_link", [box("chassis", CHASSIS_SIZE, CHASSIS_MASS, (0, 0, CHASSIS_Z), "dark_grey")]
    )
    battery_z = casing_bottom + CASING_FLOOR + BATTERY_SIZE[2] / 2
    lines += joint_xml(
        "battery_joint", "fixed", "base_link", "battery_link", (BATTERY_X, 0.0, battery_z)
    )
    lines += link_xml(
        "battery_link", [box("battery", BATTERY_SIZE, BATTERY_MASS, (0, 0, 0), "battery_blue")]
    )
    motor_size = (H54_200_SIZE, H54_SECTION, H54_SECTION)
    for side, sign in (("left", 1.0), ("right", -1.0)):
        motor = table.by_joint(side)
        lines += joint_xml(
            f"motor_{side}_joint",
            "fixed",
            "base_link",
            f"motor_{side}_link",
            (0.0, sign * PLATFORM_MOTOR_Y, 0.0),
        )
        lines += link_xml(
            f"motor_{side}_link",
            [box(f"motor_{side}", motor_size, motor.mass, (0, 0, 0), "accent")],
        )
    for wheel, x, side, sign in (
        ("fl", 1.0, "left", 1.0),
        ("rl", -1.0, "left", 1.0),
        ("fr", 1.0, "right", -1.0),
        ("rr", -1.0, "right", -1.0),
    ):
        motor = table.by_joint(side)
        lines += joint_xml(
            f"wheel_{wheel}_joint",
            "continuous",
            "base_link",
            f"wheel_{wheel}_link",
            (x * table.wheelbase / 2, sign * table.track / 2, 0.0),
            axis="y",
            effort=motor.torque_limit / chain,
            velocity=motor.speed_limit * chain,
        )
        tyre = cylinder(
            f"wheel_{wheel}", table.wheel_radius, WHEEL_WIDTH, "y", WHEEL_MASS, (0, 0, 0), "black"
        )
        lines += link_xml(f"wheel_{wheel}_link", [tyre])
    return lines


def _arm(table: ActuatorTable) -> list[str]:
    def motor(name: str, joint: str, long: float, section: float, axis: str, centre):
        size = tuple(long if a == axis else section for a in "xyz")
        return box(name, size, table.by_joint(joint).mass, centre, "accent")

    def moving(joint: str, parent: str, child: str, xyz, axis: str) -> list[str]:
        spec = table.by_joint(joint)
        return joint_xml(
            joint,
            "revolute",
            parent,
            child,
            xyz,
            axis=axis,
            effort=spec.torque_limit,
            velocity=spec.speed_limit,
        )

    plate_top = CHASSIS_Z + CHASSIS_SIZE[2] / 2 + ARM_PLATE_SIZE[2]
    ux, uz = UPPER_ARM
    fx, fz = FOREARM
    lines = joint_xml(
        "arm_mount_joint", "fixed", "base_link", "arm_base_link", (ARM_MOUNT_X, 0.0, plate_top)
    )
    lines += link_xml(
        "arm_base_link",
        [
            box(
                "arm_plate",
                ARM_PLATE_SIZE,
                ARM_PLATE_MASS,
                (0, 0, -ARM_PLATE_SIZE[2] / 2),
                "light_grey",
            ),
            motor("motor1", "joint1", H54_200_SIZE, H54_SECTION, "z", (0, 0, H54_200_SIZE / 2)),
        ],
    )
    lines += moving("joint1", "arm_base_link", "link1", (0, 0, BASE_TO_JOINT1), "z")
    lines += link_xml(
        "link1",
        [
            box(
                "shoulder_plate",
                SHOULDER_PLATE_SIZE,
                SHOULDER_BRACKET_MASS,
                (0, 0, SHOULDER_PLATE_SIZE[2] / 2),
                "light_grey",
            ),
            motor("motor2", "joint2", H54_200_SIZE, H54_SECTION, "y", (0, 0, JOINT1_TO_JOINT2)),
        ],
    )
    lines += moving("joint2", "link1", "link2", (0, 0, JOINT1_TO_JOINT2), "y")
    frame_bottom = H54_SECTION / 2  # the upper-arm plates start above the joint2 servo
    frame_top = uz - H54_SECTION / 2  # and end below the joint3 servo
    lines += link_xml(
        "link2",
        [
            box(
                "upper_arm",
                (*UPPER_ARM_SECTION, frame_top - frame_bottom),
                UPPER_ARM_FRAME_MASS,
                (ux / 2, 0, (frame_top + frame_bottom) / 2),
                "light_grey",
            ),
            motor("motor3", "joint3", H54_100_SIZE, H54_SECTION, "y", (ux, 0, uz)),
        ],
    )
    lines += moving("joint3", "link2", "link3", (ux, 0, uz), "y")
    motor4_back = fx - H54_100_SIZE  # the joint4 servo ends at the joint4 output
    lines += link_xml(
        "link3",
        [
            box(
                "forearm",
                (motor4_back - H54_SECTION / 2, *FOREARM_SECTION),
                FOREARM_FRAME_MASS,
                ((motor4_back + H54_SECTION / 2) / 2, 0, fz / 2),
                "light_grey",
            ),
            motor(
                "motor4", "joint4", H54_100_SIZE, H54_SECTION, "x", (fx - H54_100_SIZE / 2, 0, fz)
            ),
        ],
    )
    lines += moving("joint4", "link3", "link4", (fx, 0, fz), "x")
    bracket4 = JOINT4_TO_JOINT5 - H42_SECTION / 2
    lines += link_xml(
        "link4",
        [
            box(
                "wrist_bracket",
                (bracket4, WRIST_SECTION, WRIST_SECTION),
                WRIST_BRACKET_MASS,
                (bracket4 / 2, 0, 0),
                "light_grey",
            ),
            motor("motor5", "joint5", H42_SIZE, H42_SECTION, "y", (JOINT4_TO_JOINT5, 0, 0)),
        ],
    )
    lines += moving("joint5", "link4", "link5", (JOINT4_TO_JOINT5, 0, 0), "y")
    motor6_back = JOINT5_TO_JOINT6 - H42_SIZE
    lines += link_xml(
        "link5",
        [
            box(
                "wrist_frame",
                (motor6_back - H42_SECTION / 2, WRIST_SECTION, WRIST_SECTION),
                WRIST_FRAME_MASS,
                ((motor6_back + H42_SECTION / 2) / 2, 0, 0),
                "light_grey",
            ),
            motor(
                "motor6",
                "joint6",
                H42_SIZE,
                H42_SECTION,
                "x",
                (JOINT5_TO_JOINT6 - H42_SIZE / 2, 0, 0),
            ),
        ],
    )
    lines += moving("joint6", "link5", "link6", (JOINT5_TO_JOINT6, 0, 0), "x")
    tool_length = TOOL_LENGTH - FLANGE_THICKNESS
    lines += link_xml(
        "link6",
        [
            cylinder(
                "flange",
                FLANGE_RADIUS,
                FLANGE_THICKNESS,
                "x",
                FLANGE_MASS,
                (FLANGE_THICKNESS / 2, 0, 0),
                "light_grey",
            ),
            box(
                "tool",
                (tool_length, TOOL_SECTION, TOOL_SECTION),
                TOOL_MASS,
                (FLANGE_THICKNESS + tool_length / 2, 0, 0),
                "light_grey",
            ),
        ],
    )
    lines += joint_xml("ee_joint", "fixed", "link6", "ee_link", (TOOL_LENGTH, 0, 0))
    tcp = Solid("tcp_marker", "box", (0.01, 0.01, 0.01), 0.0, (0, 0, 0), "accent")
    lines += link_xml("ee_link", (), markers=[tcp])
    return lines


def build_urdf(table: ActuatorTable) -> str:
    """The URDF text of the paper's robot.

    Args:
        table: The actuator table giving servo masses and joint limits.

    Returns:
        The complete URDF document.
    """
    lines = [
        '<?xml version="1.0"?>',
        "<!-- Generated by tools/build_paper_robot.py from named dimensions and",
        "     urdf/actuators.toml. Do not edit: change the script and run it again. -->",
        f'<robot name="{ROBOT_NAME}">',
    ]
    for name, rgba in MATERIALS.items():
        lines.append(f'  <material name="{name}"><color rgba="{_vec(rgba)}"/></material>')
    lines += _platform(table)
    lines += _arm(table)
    lines.append("</robot>")
    return "\n".join(lines) + "\n"


def main(argv: Sequence[str] | None = None) -> int:
    """Write the URDF; see the module docstring for the command line.

    Args:
        argv: Command-line arguments (default: ``sys.argv[1:]``).

    Returns:
        The exit status, 0.
    """
    parser = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    parser.add_argument("--output", type=Path, default=DEFAULT_OUTPUT, help="URDF to write")
    parser.add_argument("--table", type=Path, default=DEFAULT_TABLE, help="actuator table")
    args = parser.parse_args(argv)
    text = build_urdf(load_actuator_table(args.table))
    args.output.write_text(text, encoding="utf-8")
    print(f"wrote {args.output}")
    return 0


if __name__ == "__main__":
    sys.exit(main())
