"""One Run's robot in a scene: its joint poses, a drawn copy of it, its footprint.

A :class:`PreparedRun` is a Run checked and cut to its finite ticks, with its
robot's visuals (:mod:`mmqp.viz.visuals`). Each joint node of a drawn copy is placed
at the joint's world pose ``oMi`` from Pinocchio's forward kinematics at the
Run's configuration q, and each visual element below it at its fixed placement
in the joint frame (so its world pose is Pinocchio's ``oMg``).
"""

from __future__ import annotations

from dataclasses import dataclass
from typing import Any

import meshcat.geometry as mg
import numpy as np
import pinocchio as pin
from meshcat.commands import SetObject

from mmqp.results.run import Run

from .commands import hex_rgb, scene_path, set_object, set_transform, translation
from .visuals import RobotVisuals, color_int, safe_name, visual_object

__all__ = [
    "FLOOR_LIFT",
    "FOOTPRINT_HEIGHT",
    "FOOTPRINT_OPACITY",
    "PreparedRun",
    "footprint",
    "joint_names",
    "joint_poses",
    "robot_commands",
]

#: Height of the floor traces and footprints above the grid (no z-fighting) [m].
FLOOR_LIFT = 0.003

#: Thickness and opacity of the footprint disc under each animated robot.
FOOTPRINT_HEIGHT = 0.004
FOOTPRINT_OPACITY = 0.55

#: Radius of the footprint when the root joint has no visual [m].
DEFAULT_FOOTPRINT_RADIUS = 0.3

#: Rotation taking three.js's y-axis cylinders onto the z axis.
Y_TO_Z = np.array([[1.0, 0, 0, 0], [0, 0, -1.0, 0], [0, 1.0, 0, 0], [0, 0, 0, 1.0]])


@dataclass(frozen=True)
class PreparedRun:
    """A Run checked and cut to its finite ticks, with its robot's visuals."""

    key: str
    label: str
    color: str
    run: Run
    keep: np.ndarray  # ticks kept (finite rows)
    visuals: RobotVisuals
    joints: tuple[int, ...]  # joints drawn: those with visuals, and the root
    root: int

    def array(self, name: str) -> np.ndarray:
        """Return the Run's array ``name`` at the kept ticks."""
        values = np.asarray(self.run[name])
        return values if self.keep.size == values.shape[0] else values[self.keep]


def joint_poses(prep: PreparedRun, ticks: np.ndarray) -> np.ndarray:
    """Return (len(ticks), len(joints), 4, 4) world poses oMi of the drawn joints."""
    model = prep.visuals.robot.model
    data = model.createData()
    q = prep.array("q")
    out = np.empty((len(ticks), len(prep.joints), 4, 4))
    for i, k in enumerate(ticks):
        pin.forwardKinematics(model, data, q[k])
        for j, joint in enumerate(prep.joints):
            out[i, j] = data.oMi[joint].homogeneous
    return out


def joint_names(prep: PreparedRun) -> list[str]:
    """Return the scene-path names of the drawn joints, in the order of ``prep.joints``."""
    model = prep.visuals.robot.model
    return [safe_name(model.names[j]) for j in prep.joints]


def robot_commands(
    prep: PreparedRun,
    group: str,
    poses: np.ndarray,
    *,
    color: tuple[float, ...] | None,
    opacity: float | None,
    boxes: bool,
) -> list[dict[str, Any]]:
    """Commands drawing one copy of the robot under ``group`` at joint poses (J, 4, 4)."""
    names = joint_names(prep)
    commands = []
    for j, name in enumerate(names):
        commands.append(set_transform(f"{group}/{name}", poses[j]))
    for visual in prep.visuals.visuals:
        node = f"{group}/{names[prep.joints.index(visual.joint)]}/{visual.name}"
        obj = visual_object(visual, node, color=color, opacity=opacity, as_box=boxes)
        commands.append(SetObject(obj, path=scene_path(node)).lower())
        commands.append(set_transform(node, visual.placement))
    return commands


def footprint(prep: PreparedRun, group: str) -> list[dict[str, Any]]:
    """A disc in the run colour around the base, on the floor, moving with the root joint."""
    radius = 0.0
    for visual in prep.visuals.visuals:
        if visual.joint != prep.root:
            continue
        half = visual.box_size / 2.0
        corners = np.array([[sx, sy, sz] for sx in (-1, 1) for sy in (-1, 1) for sz in (-1, 1)])
        local = visual.box_center + corners * half
        world = local @ visual.placement[:3, :3].T + visual.placement[:3, 3]
        radius = max(radius, float(np.max(np.hypot(world[:, 0], world[:, 1]))))
    radius = radius or DEFAULT_FOOTPRINT_RADIUS
    material = mg.MeshPhongMaterial(
        color=color_int(hex_rgb(prep.color)), opacity=FOOTPRINT_OPACITY, transparent=True
    )
    disc = mg.Mesh(mg.Cylinder(height=FOOTPRINT_HEIGHT, radius=radius), material)
    node = f"{group}/{joint_names(prep)[prep.joints.index(prep.root)]}/footprint"
    lift = translation([0.0, 0.0, FLOOR_LIFT + FOOTPRINT_HEIGHT / 2.0])
    return [set_object(node, disc), set_transform(node, lift @ Y_TO_Z)]
