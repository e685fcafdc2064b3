"""The Pinocchio model of a :class:`~mmqp.robot.RobotSpec`, built in named steps.

:class:`mmqp.robot.Robot` runs them in order:

0. :func:`urdf_source`: the URDF's text, its physics checked
   (:mod:`mmqp.robot.urdf_check`), mounted on the base frame (:mod:`mmqp.robot.urdf_mount`);
1. :func:`build_full_model`: the URDF with a planar root joint (nq = 4: x, y,
   cos θ, sin θ; nv = 3: body-frame vx, vy, ωz);
2. :func:`check_roles`: every movable joint is exactly one of arm, locked or wheel;
3. :func:`reduced_model`: the locked joints removed (``pinocchio.buildReducedModel``;
   the user's model is never mutated) and the rotor inertias on the armature;
4. :func:`ee_frame_id`: the end-effector frame;
5. :func:`velocity_layout`: the constant no-side-slip map S (nv × n) from
   v = [u, ω, q̇_arm] to Pinocchio's velocity, wheel spin rates included, and
   the arm joints' indices;
6. :func:`joint_limits`: the arm's position, velocity and effort limits and the
   base's speed limits.

Each step raises :class:`~mmqp.errors.RobotModelError` (the frame step
:class:`~mmqp.errors.FrameNotFoundError`) naming the robot and what is wrong.
"""

from __future__ import annotations

import math
from pathlib import Path
from typing import TYPE_CHECKING, NamedTuple

import numpy as np
import pinocchio as pin

from ..errors import FrameNotFoundError, RobotModelError
from .urdf_check import check_urdf
from .urdf_mount import mounted_urdf

if TYPE_CHECKING:
    from .spec import RobotSpec

__all__ = [
    "ESTIMATED",
    "ROOT_JOINT",
    "JointLimits",
    "VelocityLayout",
    "build_full_model",
    "check_roles",
    "ee_frame_id",
    "joint_limits",
    "reduced_model",
    "urdf_source",
    "velocity_layout",
]

#: ``RobotSpec.actuator_table`` value asking for actuators estimated from the URDF.
ESTIMATED = "estimated"

#: Name Pinocchio gives the planar root joint added on load.
ROOT_JOINT = "root_joint"


def urdf_source(spec: RobotSpec) -> str:
    """Return the URDF text of ``spec``, checked and mounted on its base frame.

    The text is ``spec.urdf_text`` if given, else the file ``spec.urdf``. Its
    physics is checked (:func:`mmqp.robot.urdf_check.check_urdf`), then the mount pose
    and chassis are applied (:func:`mmqp.robot.urdf_mount.mounted_urdf`).

    Raises:
        RobotModelError: The file is missing or unreadable, is not a URDF, or
            fails a check; the message names the robot and the file.
    """
    path = Path(spec.urdf)
    where = f"robot {spec.name!r}: "
    if spec.urdf_text is not None:
        text = spec.urdf_text
    else:
        if not path.is_file():
            raise RobotModelError(f"{where}URDF file {str(path)!r} does not exist")
        try:
            text = path.read_text(encoding="utf-8")
        except (OSError, UnicodeDecodeError) as exc:
            raise RobotModelError(f"{where}URDF file {str(path)!r} cannot be read: {exc}") from exc
    if "<robot" not in text:
        raise RobotModelError(f"{where}{str(path)!r} is not a URDF (no <robot> element)")
    check_urdf(text, where, repr(str(path)))
    try:
        return mounted_urdf(text, spec.mount, spec.chassis)
    except RobotModelError as exc:
        raise RobotModelError(f"{where}{str(path)!r}: {exc}") from exc


def build_full_model(spec: RobotSpec, text: str | None = None) -> pin.Model:
    """Load the URDF of ``spec`` with a planar root joint (errors name the file).

    Args:
        spec: The robot's spec.
        text: Its URDF text from :func:`urdf_source` (default: computed here).
    """
    text = urdf_source(spec) if text is None else text
    try:
        return pin.buildModelFromXML(text, pin.JointModelPlanar())
    except (RuntimeError, ValueError) as exc:
        first = str(exc).strip().splitlines()[0] if str(exc).strip() else type(exc).__name__
        raise RobotModelError(
            f"robot {spec.name!r}: URDF file {spec.urdf!r} is malformed: {first}"
        ) from exc


def _joint_id(model: pin.Model, name: str, spec: RobotSpec, role: str) -> int:
    """Return the id of joint ``name``, or raise RobotModelError listing the movable joints."""
    if not model.existJointName(name):
        movable = [n for n in list(model.names)[1:] if n != ROOT_JOINT]
        raise RobotModelError(
            f"robot {spec.name!r}: {role} joint {name!r} is not in {spec.urdf!r}; "
            f"its movable joints are {', '.join(movable)}"
        )
    return model.getJointId(name)


class VelocityLayout(NamedTuple):
    """Where v = [u, ω, q̇_arm] (n,) goes in Pinocchio's configuration and velocity.

    Attributes:
        S: (nv, n) read-only map from v to Pinocchio's velocity.
        root_q: Index of the planar root joint's x in q.
        arm_q: (n − 2,) indices of the arm joints in q.
        arm_v: (n − 2,) indices of the arm joints in Pinocchio's velocity.
    """

    S: np.ndarray
    root_q: int
    arm_q: np.ndarray
    arm_v: np.ndarray


class JointLimits(NamedTuple):
    """The limits of the controlled velocities, read-only (see :class:`Robot`)."""

    arm_lower: np.ndarray
    arm_upper: np.ndarray
    velocity_limit: np.ndarray
    effort_limit: np.ndarray


def check_roles(full: pin.Model, spec: RobotSpec) -> None:
    """Check that every movable joint of the URDF has exactly one role (arm, locked, wheel)."""
    roles: dict[str, str] = {}
    for role, names in (
        ("arm", spec.arm_joints),
        ("locked", tuple(name for name, _ in spec.locked_joints)),
        ("wheel", spec.left_wheels + spec.right_wheels),
    ):
        for name in names:
            _joint_id(full, name, spec, role)
            if name in roles:
                raise RobotModelError(
                    f"robot {spec.name!r}: joint {name!r} is listed as both "
                    f"{roles[name]} and {role}; each joint takes one role"
                )
            roles[name] = role
    unassigned = [name for name in list(full.names)[1:] if name != ROOT_JOINT and name not in roles]
    if unassigned:
        raise RobotModelError(
            f"robot {spec.name!r}: joints {', '.join(unassigned)} are neither arm, wheel "
            "nor locked joints; add each to arm_joints, left/right_wheels or locked_joints"
        )


def reduced_model(full: pin.Model, spec: RobotSpec) -> pin.Model:
    """Return the model with the locked joints removed and the rotor inertias set.

    ``full`` is not mutated when a joint is locked (``buildReducedModel`` makes a
    new model); without locked joints it is the model returned.
    """
    q_ref = pin.neutral(full)
    for name, value in spec.locked_joints:
        joint = full.joints[full.getJointId(name)]
        if joint.nq == 1:
            q_ref[joint.idx_q] = value
        elif joint.nq == 2:  # continuous joint stored as (cos, sin)
            q_ref[joint.idx_q : joint.idx_q + 2] = (math.cos(value), math.sin(value))
        else:
            raise RobotModelError(
                f"robot {spec.name!r}: cannot lock joint {name!r} with nq = {joint.nq}; "
                "only 1-DoF joints can be locked"
            )
    locked_ids = [full.getJointId(name) for name, _ in spec.locked_joints]
    model = pin.buildReducedModel(full, locked_ids, q_ref) if locked_ids else full
    for name, inertia in spec.armature:
        if not model.existJointName(name):
            raise RobotModelError(
                f"robot {spec.name!r}: armature names joint {name!r}, which is not a "
                "controlled or wheel joint of the model"
            )
        joint = model.joints[model.getJointId(name)]
        model.armature[joint.idx_v : joint.idx_v + joint.nv] = inertia
    return model


def ee_frame_id(model: pin.Model, spec: RobotSpec) -> int:
    """Return the id of the end-effector frame, or raise FrameNotFoundError listing the frames."""
    matches = [i for i, f in enumerate(model.frames) if f.name == spec.ee_frame]
    if not matches:
        frames = sorted({f.name for f in model.frames if f.name != "universe"})
        raise FrameNotFoundError(
            f"robot {spec.name!r}: end-effector frame {spec.ee_frame!r} is not in "
            f"{spec.urdf!r}; its frames are {', '.join(frames)}"
        )
    if len(matches) > 1:
        kinds = ", ".join(
            f"{model.frames[i].type.name.lower()} frame on joint "
            f"{model.names[model.frames[i].parentJoint]!r}"
            for i in matches
        )
        raise FrameNotFoundError(
            f"robot {spec.name!r}: end-effector frame {spec.ee_frame!r} matches "
            f"{len(matches)} frames ({kinds}); accepted: a name that one frame has "
            "(rename the link or the joint in the URDF)"
        )
    return matches[0]


def velocity_layout(model: pin.Model, spec: RobotSpec) -> VelocityLayout:
    """Build the no-side-slip map S (nv, n) and the arm joints' indices."""
    n = 2 + len(spec.arm_joints)
    root = model.joints[model.getJointId(ROOT_JOINT)]
    S = np.zeros((model.nv, n))
    S[root.idx_v + 0, 0] = 1.0  # body vx = u
    S[root.idx_v + 2, 1] = 1.0  # body ωz = ω (vy = 0: no side slip)
    for names, sign in ((spec.left_wheels, -1.0), (spec.right_wheels, 1.0)):
        for name in names:
            if not spec.wheeled:
                raise RobotModelError(
                    f"robot {spec.name!r}: wheel joint {name!r} needs the wheel radius and "
                    "the track; accepted: a skid-steer base with both, or no wheel joints"
                )
            half = spec.track / 2.0
            joint = model.joints[model.getJointId(name)]
            if joint.nv != 1:
                raise RobotModelError(
                    f"robot {spec.name!r}: wheel joint {name!r} has nv = {joint.nv}; "
                    "a wheel must be a revolute or continuous joint"
                )
            S[joint.idx_v, 0] = 1.0 / spec.wheel_radius
            S[joint.idx_v, 1] = sign * half / spec.wheel_radius
    arm_q, arm_v = [], []
    for name in spec.arm_joints:
        joint = model.joints[model.getJointId(name)]
        if joint.nq != 1 or joint.nv != 1:
            raise RobotModelError(
                f"robot {spec.name!r}: arm joint {name!r} has nq = {joint.nq}, "
                f"nv = {joint.nv}; arm joints must be revolute or prismatic with limits"
            )
        arm_q.append(joint.idx_q)
        arm_v.append(joint.idx_v)
    for k, idx_v in enumerate(arm_v):
        S[idx_v, 2 + k] = 1.0
    S.flags.writeable = False
    return VelocityLayout(S, root.idx_q, np.array(arm_q, dtype=int), np.array(arm_v, dtype=int))


def joint_limits(model: pin.Model, spec: RobotSpec, layout: VelocityLayout) -> JointLimits:
    """Read the arm's position, velocity and effort limits; derive the base's speed limits.

    The base's limits are ``spec.base_limits`` if given, else follow from the
    wheels': u_max = wheel_speed_limit · r [m/s] and ω_max = 2 u_max / track [rad/s].
    """
    lower = model.lowerPositionLimit[layout.arm_q].copy()
    upper = model.upperPositionLimit[layout.arm_q].copy()
    bad = [
        name
        for name, lo, hi in zip(spec.arm_joints, lower, upper, strict=True)
        if not (np.isfinite(lo) and np.isfinite(hi) and lo < hi)
    ]
    if bad:
        raise RobotModelError(
            f"robot {spec.name!r}: arm joints {', '.join(bad)} have no finite position "
            "limits (lower < upper) in the URDF; give each a <limit lower=.. upper=..>"
        )
    if spec.base_limits is not None:
        u_max, w_max = spec.base_limits
    else:
        u_max = spec.wheel_speed_limit * spec.wheel_radius
        w_max = 2.0 * u_max / spec.track
    arm_speed = model.velocityLimit[layout.arm_v].copy()
    if not np.all(np.isfinite(arm_speed) & (arm_speed > 0)):
        raise RobotModelError(
            f"robot {spec.name!r}: arm joint velocity limits {arm_speed.tolist()} must all "
            "be finite and > 0 (URDF <limit velocity=..>)"
        )
    return JointLimits(
        _frozen(lower),
        _frozen(upper),
        _frozen(np.concatenate(([u_max, w_max], arm_speed))),
        _frozen(model.effortLimit[layout.arm_v].copy()),
    )


def _frozen(array: np.ndarray) -> np.ndarray:
    array = np.asarray(array, dtype=float)
    array.flags.writeable = False
    return array
