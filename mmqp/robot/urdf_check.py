"""Checks of a URDF's physics that Pinocchio's parser does not make.

Pinocchio reads a URDF leniently: a link whose ``<mass value=..>`` is not a
number loses its whole ``<inertial>`` without a word, and a negative mass or an
indefinite inertia tensor loads and simulates. :func:`urdf_problems` reads the
XML itself and returns one line per problem, each naming the link or joint:

* a mass that is not a number or is negative, or a zero mass with a non-zero
  inertia;
* an inertia tensor (about the link's centre of mass) that is not a number, is
  not positive definite, or whose principal moments break the triangle
  inequality (each moment ≤ the sum of the other two, the condition for a
  physical mass distribution);
* a joint whose lower position limit exceeds its upper one.

Real URDFs hold placeholders that are not errors, and these pass: a massless
link (mass 0 and a zero inertia: a frame), a point mass (mass > 0 and a zero
inertia: tool frames), and links lighter than :data:`NEGLIGIBLE_MASS` (TIAGo's
antennas: 1 mg with an indefinite tensor), whose inertia is below anything the
dynamics resolves and is not checked.

:func:`check_urdf` raises the first of them as a
:class:`~mmqp.errors.RobotModelError`.
"""

from __future__ import annotations

import math
import xml.etree.ElementTree as ET

import numpy as np

from ..errors import RobotModelError

__all__ = [
    "INERTIA_KEYS",
    "NEGLIGIBLE_MASS",
    "TRIANGLE_TOLERANCE",
    "check_urdf",
    "urdf_problems",
]

#: The attributes of ``<inertia>``, in the order of the symmetric tensor's upper triangle.
INERTIA_KEYS = ("ixx", "ixy", "ixz", "iyy", "iyz", "izz")

#: Relative slack of the definiteness and triangle-inequality checks (exporters round).
TRIANGLE_TOLERANCE = 1e-6

#: Links lighter than this are placeholders whose inertia is not checked [kg].
NEGLIGIBLE_MASS = 1e-3


def _number(text: str | None) -> float | None:
    """Return the float ``text`` holds, or None when it is missing or not a finite number."""
    if text is None:
        return None
    try:
        value = float(text)
    except ValueError:
        return None
    return value if math.isfinite(value) else None


def _inertial_problems(link: ET.Element) -> list[str]:
    """The problems of one link's ``<inertial>`` (none when it has no inertial).

    Args:
        link: The ``<link>`` element.

    Returns:
        One line per problem, naming the link.
    """
    name = link.get("name", "?")
    inertial = link.find("inertial")
    if inertial is None:
        return []
    problems = []
    mass_el = inertial.find("mass")
    raw = None if mass_el is None else mass_el.get("value")
    mass = _number(raw)
    if mass is None:
        problems.append(
            f"link {name!r}: mass = {raw!r} is not accepted; accepted: a number > 0 [kg]"
        )
    elif mass < 0.0:
        problems.append(f"link {name!r}: mass = {raw} is not accepted; accepted: a number > 0 [kg]")
    inertia_el = inertial.find("inertia")
    if inertia_el is None or problems:
        return problems
    values = {key: _number(inertia_el.get(key, "0")) for key in INERTIA_KEYS}
    bad = [key for key, value in values.items() if value is None]
    if bad:
        shown = ", ".join(f"{key} = {inertia_el.get(key)!r}" for key in bad)
        problems.append(
            f"link {name!r}: inertia {shown} is not accepted; accepted: numbers [kg·m²]"
        )
        return problems
    tensor = {key: float(v or 0.0) for key, v in values.items()}
    if not any(tensor.values()):
        return problems  # a massless frame or a point mass
    if mass == 0.0:
        return [
            f"link {name!r}: mass = {raw} with a non-zero inertia is not accepted; accepted: "
            "a mass > 0 [kg], or mass 0 with a zero inertia (a massless link)"
        ]
    if mass is not None and mass < NEGLIGIBLE_MASS:
        return problems
    return _tensor_problems(name, tensor)


def _tensor_problems(name: str, v: dict[str, float]) -> list[str]:
    """Positive definiteness and the triangle inequality of one inertia tensor [kg·m²]."""
    tensor = np.array(
        [
            [v["ixx"], v["ixy"], v["ixz"]],
            [v["ixy"], v["iyy"], v["iyz"]],
            [v["ixz"], v["iyz"], v["izz"]],
        ]
    )
    moments = np.linalg.eigvalsh(tensor)
    shown = ", ".join(f"{m:.4g}" for m in moments)
    if moments[0] <= -TRIANGLE_TOLERANCE * abs(moments[-1]) or moments[-1] <= 0.0:
        return [
            f"link {name!r}: inertia with principal moments [{shown}] kg·m² is not accepted; "
            "accepted: a positive-definite tensor (every principal moment > 0)"
        ]
    total = float(moments.sum())
    if 2.0 * moments[-1] > total * (1.0 + TRIANGLE_TOLERANCE):
        return [
            f"link {name!r}: inertia with principal moments [{shown}] kg·m² is not accepted; "
            "accepted: moments that satisfy the triangle inequality (each ≤ the sum of the "
            "other two)"
        ]
    return []


def _joint_problems(joint: ET.Element) -> list[str]:
    """A joint whose limit has lower > upper (or a non-numeric bound)."""
    name = joint.get("name", "?")
    limit = joint.find("limit")
    if limit is None or joint.get("type") not in ("revolute", "prismatic"):
        return []
    lower_raw, upper_raw = limit.get("lower", "0"), limit.get("upper", "0")
    lower, upper = _number(lower_raw), _number(upper_raw)
    if lower is None or upper is None:
        return [
            f"joint {name!r}: limit lower = {lower_raw!r}, upper = {upper_raw!r} is not "
            "accepted; accepted: finite numbers with lower <= upper"
        ]
    if lower > upper:
        return [
            f"joint {name!r}: limit lower = {lower_raw} > upper = {upper_raw} is not accepted; "
            "accepted: lower <= upper"
        ]
    return []


def urdf_problems(text: str, origin: str = "URDF") -> list[str]:
    """Return one line per physics problem of a URDF's text (empty if none).

    Args:
        text: The URDF's XML.
        origin: Name of the file for the XML error's message.

    Returns:
        The problems, in file order (links, then joints).
    """
    try:
        root = ET.fromstring(text)
    except ET.ParseError as exc:
        return [f"URDF file {origin} is malformed: {exc}"]
    problems: list[str] = []
    for link in root.iter("link"):
        problems += _inertial_problems(link)
    for joint in root.iter("joint"):
        problems += _joint_problems(joint)
    return problems


def check_urdf(text: str, where: str, origin: str = "URDF") -> None:
    """Raise the first problem :func:`urdf_problems` finds, prefixed by ``where``.

    Args:
        text: The URDF's XML.
        where: Message prefix naming the robot (``"robot 'ur5': "``).
        origin: Name of the file, for messages.

    Raises:
        RobotModelError: The URDF has a problem (the message says how many more).
    """
    problems = urdf_problems(text, origin)
    if problems:
        more = f" (and {len(problems) - 1} more problems)" if len(problems) > 1 else ""
        first = problems[0]
        if not first.startswith("URDF file"):
            first = f"URDF file {origin}: {first}"
        raise RobotModelError(f"{where}{first}{more}")
