"""Symbolic forward kinematics of a Robot, built from its Pinocchio model for CasADi.

The pip wheel of Pinocchio has no ``pinocchio.casadi``, so the chain is rebuilt here
from the model's joint placements, joint types and axes: ``oMi = oMi[parent] ·
placement · X_joint(q)`` with X_joint a rotation about the joint's axis (revolute) or a
translation along it (prismatic) and the planar root's (x, y, θ). Joints that are not
controlled (the wheels) sit at their neutral value: a wheel's spin moves neither the end
effector nor (its centre of mass being on its axle) the robot's potential energy.

What it gives, as CasADi functions of the base pose (x, y, θ) [m, m, rad] and the arm
joints q_arm (n_arm,) [rad or m]:

* ``ee``: the end-effector position (3,) [m] in the world frame;
* ``potential``: the robot's gravitational potential energy [J];
* ``gravity``: its gradient along q_arm, the arm's gravity torques (n_arm,) [N·m or N]
  (the base is planar: gravity does no work along x, y, θ).
"""

from __future__ import annotations

from types import MappingProxyType
from typing import TYPE_CHECKING, Any, NamedTuple

import numpy as np

from ..errors import RobotModelError
from .casadi_import import require_casadi

if TYPE_CHECKING:
    from ..robot.robot import Robot

__all__ = ["SymbolicKinematics", "symbolic_kinematics"]

#: Pinocchio joint types by axis letter.
_AXES = MappingProxyType({"X": (1.0, 0.0, 0.0), "Y": (0.0, 1.0, 0.0), "Z": (0.0, 0.0, 1.0)})


class SymbolicKinematics(NamedTuple):
    """CasADi functions of (pose (3,), q_arm (n_arm,)) (see the module docstring).

    Attributes:
        ee: Function (pose, q_arm) -> (3,) end-effector position [m].
        potential: Function (pose, q_arm) -> gravitational potential energy [J].
        gravity: Function (pose, q_arm) -> (n_arm,) gravity torques ∂V/∂q_arm.
        n_arm: Number of arm joints.
    """

    ee: Any
    potential: Any
    gravity: Any
    n_arm: int


def _rotation(ca: Any, axis: np.ndarray, angle: Any) -> Any:
    """Rodrigues' rotation (3, 3) about the unit ``axis`` by the symbolic ``angle``."""
    k = ca.DM(axis.reshape(3, 1))
    K = ca.skew(k)
    return ca.DM.eye(3) + ca.sin(angle) * K + (1.0 - ca.cos(angle)) * (K @ K)


def _joint_axis(joint: Any, kind: str) -> np.ndarray | None:
    """The unit axis of a 1-DoF revolute or prismatic joint, or None for another type."""
    for prefix in ("JointModelR", "JointModelP"):
        letter = kind[len(prefix) :]
        if kind.startswith(prefix) and letter in _AXES:
            return np.array(_AXES[letter])
    if kind in ("JointModelRevoluteUnaligned", "JointModelPrismaticUnaligned"):
        axis = np.asarray(joint.extract().axis, dtype=float).reshape(3)
        return axis / np.linalg.norm(axis)
    return None


def _joint_motion(ca: Any, robot: Robot, j: int, variables: dict[int, Any], pose: Any) -> Any:
    """(R (3, 3), p (3,)) of joint j's motion at its symbolic or neutral value."""
    model = robot.model
    joint = model.joints[j]
    kind = joint.shortname()
    eye, zero = ca.DM.eye(3), ca.DM.zeros(3, 1)
    if kind == "JointModelPlanar":
        rot = _rotation(ca, np.array(_AXES["Z"]), pose[2])
        return rot, ca.vertcat(pose[0], pose[1], 0.0)
    if j not in variables:  # an uncontrolled joint (a wheel) at its neutral value
        if kind.startswith(("JointModelRUB", "JointModelR", "JointModelP")):
            return eye, zero
        raise RobotModelError(
            f"robot {robot.spec.name!r}: joint {model.names[j]!r} of type {kind} is not "
            "accepted by the bound's kinematics; accepted: planar root, revolute, prismatic"
        )
    axis = _joint_axis(joint, kind)
    if axis is None:
        raise RobotModelError(
            f"robot {robot.spec.name!r}: arm joint {model.names[j]!r} of type {kind} is not "
            "accepted by the bound's kinematics; accepted: revolute or prismatic (1 DoF)"
        )
    if kind.startswith("JointModelP"):
        return eye, ca.DM(axis.reshape(3, 1)) * variables[j]
    return _rotation(ca, axis, variables[j]), zero


def symbolic_kinematics(robot: Robot) -> SymbolicKinematics:
    """Build the symbolic end-effector position, potential energy and gravity torques.

    Args:
        robot: The robot (its Pinocchio model is read, never mutated).

    Returns:
        The CasADi functions (see :class:`SymbolicKinematics`).

    Raises:
        MissingCasadiError: CasADi is not installed.
        RobotModelError: The model holds a joint type the chain does not handle.
    """
    ca = require_casadi()
    model = robot.model
    pose = ca.SX.sym("pose", 3)
    q_arm = ca.SX.sym("q_arm", robot.arm_dofs)
    arm_q = [int(i) for i in robot.arm_q_index]
    variables = {
        j: q_arm[arm_q.index(model.joints[j].idx_q)]
        for j in range(1, model.njoints)
        if model.joints[j].idx_q in arm_q
    }
    rotations: list[Any] = [ca.DM.eye(3)]
    positions: list[Any] = [ca.DM.zeros(3, 1)]
    gravity = ca.DM(np.asarray(model.gravity.linear, dtype=float).reshape(3, 1))
    potential = ca.SX(0.0)
    for j in range(1, model.njoints):
        parent = model.parents[j]
        place = model.jointPlacements[j]
        r_fix, p_fix = ca.DM(place.rotation), ca.DM(place.translation.reshape(3, 1))
        r_mot, p_mot = _joint_motion(ca, robot, j, variables, pose)
        r_par, p_par = rotations[parent], positions[parent]
        rot = r_par @ r_fix @ r_mot
        pos = p_par + r_par @ (p_fix + r_fix @ p_mot)
        rotations.append(rot)
        positions.append(pos)
        inertia = model.inertias[j]
        com = pos + rot @ ca.DM(np.asarray(inertia.lever, dtype=float).reshape(3, 1))
        potential -= float(inertia.mass) * ca.dot(gravity, com)
    frame = model.frames[robot.ee_frame_id]
    j = frame.parentJoint
    ee = positions[j] + rotations[j] @ ca.DM(frame.placement.translation.reshape(3, 1))
    grad = ca.gradient(potential, q_arm)
    return SymbolicKinematics(
        ee=ca.Function("ee", [pose, q_arm], [ee], ["pose", "q_arm"], ["h"]),
        potential=ca.Function("potential", [pose, q_arm], [potential], ["pose", "q_arm"], ["V"]),
        gravity=ca.Function("gravity", [pose, q_arm], [grad], ["pose", "q_arm"], ["g"]),
        n_arm=robot.arm_dofs,
    )
