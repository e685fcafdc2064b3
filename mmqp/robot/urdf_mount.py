"""Mount a URDF on the mobile base: a fixed mount pose and an optional chassis body.

The planar root joint of :mod:`mmqp.robot.model` attaches the URDF's root link to
the world at floor level (z = 0). An arm-only URDF (a UR5, a Panda) would then
stand on the floor with no base under it. :func:`mounted_urdf` returns the URDF
text with a new root link ``mmqp_base`` (the base frame: on the floor, under the
axle centre, x forward) carrying

* the URDF's own root link through a fixed joint ``mmqp_mount`` placed at the
  mount pose (xyz [m], roll-pitch-yaw [rad] of the arm's root in the base frame);
* optionally a :class:`Chassis`: a solid box with a mass (the platform's body,
  wheels and batteries lumped), so that the dynamic plant and the ground model see
  the platform's weight.

With a zero mount pose and no chassis the text is returned unchanged.
"""

from __future__ import annotations

import xml.etree.ElementTree as ET
from dataclasses import dataclass

from ..errors import RobotModelError

__all__ = ["BASE_LINK", "CHASSIS_LINK", "MOUNT_JOINT", "NO_MOUNT", "Chassis", "mounted_urdf"]

#: Name of the link added as the new root (the base frame).
BASE_LINK = "mmqp_base"

#: Name of the fixed joint from the base frame to the URDF's root link.
MOUNT_JOINT = "mmqp_mount"

#: Name of the chassis link (fixed to the base frame).
CHASSIS_LINK = "mmqp_chassis"

#: The identity mount pose (x, y, z [m], roll, pitch, yaw [rad]).
NO_MOUNT = (0.0, 0.0, 0.0, 0.0, 0.0, 0.0)


@dataclass(frozen=True)
class Chassis:
    """A uniform solid box fixed to the base frame: the platform's lumped body.

    Attributes:
        mass: Mass of the platform without the arm [kg], > 0.
        size: Box length (x), width (y) and height (z) [m], each > 0.
        z: Height of the box's centre above the floor [m].
    """

    mass: float
    size: tuple[float, float, float]
    z: float

    def inertia(self) -> tuple[float, float, float]:
        """Return the box's principal moments (ixx, iyy, izz) about its centre [kg·m²]."""
        lx, ly, lz = self.size
        k = self.mass / 12.0
        return k * (ly**2 + lz**2), k * (lx**2 + lz**2), k * (lx**2 + ly**2)


def _root_link(root: ET.Element) -> str:
    """The name of the URDF's root link (the one link that is no joint's child)."""
    links = [link.get("name", "") for link in root.findall("link")]
    children = {child.get("link") for child in root.findall("joint/child")}
    roots = [name for name in links if name not in children]
    if len(roots) != 1:
        raise RobotModelError(
            f"the URDF has {len(roots)} root links ({', '.join(roots) or 'none'}); "
            "accepted: exactly one link that is no joint's child"
        )
    return roots[0]


def _chassis_link(chassis: Chassis) -> ET.Element:
    link = ET.Element("link", name=CHASSIS_LINK)
    inertial = ET.SubElement(link, "inertial")
    ET.SubElement(inertial, "origin", xyz="0 0 0", rpy="0 0 0")
    ET.SubElement(inertial, "mass", value=repr(chassis.mass))
    ixx, iyy, izz = chassis.inertia()
    ET.SubElement(
        inertial, "inertia",
        ixx=repr(ixx), ixy="0", ixz="0", iyy=repr(iyy), iyz="0", izz=repr(izz),
    )  # fmt: skip
    visual = ET.SubElement(link, "visual")
    ET.SubElement(visual, "origin", xyz="0 0 0", rpy="0 0 0")
    geometry = ET.SubElement(visual, "geometry")
    ET.SubElement(geometry, "box", size=" ".join(repr(s) for s in chassis.size))
    return link


def _fixed_joint(name: str, parent: str, child: str, pose: tuple[float, ...]) -> ET.Element:
    joint = ET.Element("joint", name=name, type="fixed")
    ET.SubElement(joint, "parent", link=parent)
    ET.SubElement(joint, "child", link=child)
    xyz, rpy = pose[:3], pose[3:]
    ET.SubElement(
        joint, "origin", xyz=" ".join(repr(float(c)) for c in xyz),
        rpy=" ".join(repr(float(c)) for c in rpy),
    )  # fmt: skip
    return joint


def mounted_urdf(
    text: str, mount: tuple[float, ...] = NO_MOUNT, chassis: Chassis | None = None
) -> str:
    """Return the URDF text with its root link mounted on a base frame (see the module).

    Args:
        text: The URDF's XML.
        mount: (6,) pose of the URDF's root link in the base frame: x, y, z [m],
            roll, pitch, yaw [rad].
        chassis: The platform body to add, or None.

    Returns:
        The new URDF text (``text`` itself for a zero mount and no chassis).

    Raises:
        RobotModelError: The XML is malformed, has not exactly one root link, or
            already holds a link or joint of the names this function adds.
    """
    if tuple(mount) == NO_MOUNT and chassis is None:
        return text
    try:
        root = ET.fromstring(text)
    except ET.ParseError as exc:
        raise RobotModelError(f"the URDF is not well-formed XML: {exc}") from exc
    arm_root = _root_link(root)
    names = {el.get("name") for el in (*root.findall("link"), *root.findall("joint"))}
    taken = names & {BASE_LINK, MOUNT_JOINT, CHASSIS_LINK, f"{CHASSIS_LINK}_joint"}
    if taken:
        raise RobotModelError(
            f"the URDF already has {', '.join(sorted(str(t) for t in taken))}; these names "
            "are reserved for the mount mmqp adds"
        )
    root.insert(0, ET.Element("link", name=BASE_LINK))
    root.append(_fixed_joint(MOUNT_JOINT, BASE_LINK, arm_root, tuple(mount)))
    if chassis is not None:
        root.append(_chassis_link(chassis))
        pose = (0.0, 0.0, chassis.z, 0.0, 0.0, 0.0)
        root.append(_fixed_joint(f"{CHASSIS_LINK}_joint", BASE_LINK, CHASSIS_LINK, pose))
    return ET.tostring(root, encoding="unicode")
