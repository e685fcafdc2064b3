"""A robot's visual geometry, read with Pinocchio, as meshcat objects.

:func:`load_visuals` builds Pinocchio's VISUAL ``GeometryModel`` of a
:class:`mmqp.robot.Robot` (``pin.buildGeomFromUrdf``) and keeps, for every
visual element, its parent joint, its placement in that joint's frame, its
URDF colour and its shape:

* URDF primitives (box, cylinder, sphere) are drawn exactly;
* meshes (STL, DAE, OBJ: anything Pinocchio's geometry library loads) are drawn
  as the triangles Pinocchio loaded, already scaled by the URDF's ``scale``.
  A mesh of more than :data:`MAX_MESH_TRIANGLES` triangles, and any other shape
  (capsule, cone, convex), is drawn as its bounding box;
* a translucent "ghost" copy always draws meshes as their bounding boxes, so a
  stroboscopic scene of a mesh robot (TIAGo) stays a few MB (each ghost would
  otherwise carry its own copy of every mesh).

The scene places a node per joint at the joint's world pose ``oMi`` (Pinocchio
forward kinematics) and each element below it at its fixed placement, so the
element's world pose is ``oMi · placement``, Pinocchio's ``oMg``.
"""

from __future__ import annotations

import dataclasses
import logging
import re
import uuid
from dataclasses import dataclass
from typing import Any, TypedDict

import meshcat.geometry as mg
import numpy as np
import pinocchio as pin
from numpy.typing import ArrayLike

from mmqp.errors import RobotModelError
from mmqp.robot.robot import Robot

__all__ = [
    "DEFAULT_COLOR",
    "MAX_MESH_TRIANGLES",
    "SHAPES",
    "RobotVisuals",
    "Visual",
    "color_int",
    "load_visuals",
    "safe_name",
    "set_uuids",
    "visual_object",
]

logger = logging.getLogger(__name__)

#: Shapes a :class:`Visual` can have; ``"box"`` also stands for a bounding box.
SHAPES = ("box", "cylinder", "sphere", "mesh")

#: Meshes with more triangles than this are drawn as their bounding box.
MAX_MESH_TRIANGLES = 200_000

#: Colour of an element whose URDF gives none (light grey, opaque).
DEFAULT_COLOR = (0.7, 0.7, 0.7, 1.0)

#: Namespace of the deterministic uuids of scene objects.
_UUID_NAMESPACE = uuid.UUID("6d6d7170-7669-7a00-8000-000000000000")

#: three.js cylinders lie along y; URDF cylinders along z: rotate +90° about x.
_CYLINDER_TO_Z = np.array(
    [[1.0, 0.0, 0.0, 0.0], [0.0, 0.0, -1.0, 0.0], [0.0, 1.0, 0.0, 0.0], [0.0, 0.0, 0.0, 1.0]]
)

_UNSAFE = re.compile(r"[^A-Za-z0-9_.-]")


def _frozen(array: ArrayLike) -> np.ndarray:
    array = np.array(array, copy=True)
    array.flags.writeable = False
    return array


@dataclass(frozen=True)
class Visual:
    """One visual element of a robot link.

    Attributes:
        name: The element's name, made safe for a scene path.
        joint: Index of its parent joint in the robot's Pinocchio model.
        placement: (4, 4) pose of the element in its joint's frame [m].
        shape: One of :data:`SHAPES` (``"box"`` for a bounding-box fallback).
        size: Box: (lx, ly, lz) [m]; cylinder: (radius, length) [m];
            sphere: (radius,) [m]; mesh: ().
        color: (r, g, b, a) URDF material colour, each in [0, 1].
        box_center: (3,) centre of the element's bounding box in its frame [m].
        box_size: (3,) edge lengths of that bounding box [m].
        vertices: (V, 3) float32 mesh vertices in the element frame [m] (mesh only).
        faces: (F, 3) uint32 vertex indices of the triangles (mesh only).
    """

    name: str
    joint: int
    placement: np.ndarray
    shape: str
    size: tuple[float, ...]
    color: tuple[float, float, float, float]
    box_center: np.ndarray
    box_size: np.ndarray
    vertices: np.ndarray | None = None
    faces: np.ndarray | None = None


@dataclass(frozen=True)
class RobotVisuals:
    """The visual elements of a robot and the joints that carry them.

    Attributes:
        robot: The robot (its Pinocchio model is not mutated).
        joints: Indices of the joints that carry at least one element, ascending.
        joint_names: Their names in the model, made safe for a scene path.
        visuals: Every element, in the GeometryModel's order.
    """

    robot: Robot
    joints: tuple[int, ...]
    joint_names: tuple[str, ...]
    visuals: tuple[Visual, ...]

    def joint_name(self, joint: int) -> str:
        """Return the scene-path name of the joint with model index ``joint``."""
        return self.joint_names[self.joints.index(joint)]


def safe_name(name: str) -> str:
    """Return ``name`` with every character outside ``[A-Za-z0-9_.-]`` replaced by ``_``."""
    return _UNSAFE.sub("_", name) or "_"


def _homogeneous(placement: pin.SE3) -> np.ndarray:
    return np.array(placement.homogeneous, dtype=float)


def _mesh_arrays(geometry: Any) -> tuple[np.ndarray, np.ndarray] | None:
    """Return (vertices, faces) of a loaded BVH mesh, or None if it is not a mesh."""
    if not hasattr(geometry, "num_tris") or not hasattr(geometry, "tri_indices"):
        return None
    n_tris = int(geometry.num_tris)
    vertices = np.asarray(geometry.vertices(), dtype=np.float32).reshape(-1, 3)
    if n_tris == 0 or vertices.shape[0] == 0 or n_tris > MAX_MESH_TRIANGLES:
        return vertices, np.zeros((0, 3), dtype=np.uint32)
    faces = np.empty((n_tris, 3), dtype=np.uint32)
    for i in range(n_tris):
        tri = geometry.tri_indices(i)
        faces[i] = (tri[0], tri[1], tri[2])
    return vertices, faces


def _aabb(geometry: Any) -> tuple[np.ndarray, np.ndarray] | None:
    try:
        geometry.computeLocalAABB()
        low = np.asarray(geometry.aabb_local.min_, dtype=float)
        high = np.asarray(geometry.aabb_local.max_, dtype=float)
    except (AttributeError, RuntimeError):
        return None
    if not (np.all(np.isfinite(low)) and np.all(np.isfinite(high)) and np.all(high >= low)):
        return None
    return (low + high) / 2.0, high - low


_RGBA = tuple[float, float, float, float]


class _Common(TypedDict):
    """The fields of :class:`Visual` that every shape sets alike."""

    name: str
    joint: int
    placement: np.ndarray
    color: _RGBA


def _visual(obj: pin.GeometryObject, color_default: _RGBA) -> Visual | None:
    geometry = obj.geometry
    kind = type(geometry).__name__
    rgba = tuple(float(c) for c in np.clip(np.asarray(obj.meshColor, dtype=float), 0.0, 1.0))
    color = rgba if len(rgba) == 4 else color_default
    common: _Common = {
        "name": safe_name(obj.name),
        "joint": int(obj.parentJoint),
        "placement": _frozen(_homogeneous(obj.placement)),
        "color": color,
    }
    zero = np.zeros(3)
    if kind == "Box":
        lengths = 2.0 * np.asarray(geometry.halfSide, dtype=float)
        return Visual(
            shape="box",
            size=tuple(lengths.tolist()),
            box_center=_frozen(zero),
            box_size=_frozen(lengths),
            **common,
        )
    if kind == "Cylinder":
        radius, length = float(geometry.radius), 2.0 * float(geometry.halfLength)
        return Visual(
            shape="cylinder",
            size=(radius, length),
            box_center=_frozen(zero),
            box_size=_frozen([2 * radius, 2 * radius, length]),
            **common,
        )
    if kind == "Sphere":
        radius = float(geometry.radius)
        return Visual(
            shape="sphere",
            size=(radius,),
            box_center=_frozen(zero),
            box_size=_frozen([2 * radius] * 3),
            **common,
        )
    mesh = _mesh_arrays(geometry)
    if mesh is not None and mesh[0].shape[0] > 0:
        vertices, faces = mesh
        low, high = vertices.min(axis=0).astype(float), vertices.max(axis=0).astype(float)
        center, size = (low + high) / 2.0, high - low
        if faces.shape[0] > 0:
            return Visual(
                shape="mesh",
                size=(),
                box_center=_frozen(center),
                box_size=_frozen(size),
                vertices=_frozen(vertices),
                faces=_frozen(faces),
                **common,
            )
        logger.info(
            "visual %r: mesh of %d triangles (more than %d) drawn as its bounding box",
            obj.name,
            int(geometry.num_tris),
            MAX_MESH_TRIANGLES,
        )
        return Visual(
            shape="box",
            size=tuple(size.tolist()),
            box_center=_frozen(center),
            box_size=_frozen(size),
            **common,
        )
    box = _aabb(geometry) if geometry is not None else None
    if box is None:
        logger.warning("visual %r: shape %s cannot be drawn; it is left out", obj.name, kind)
        return None
    logger.info("visual %r: shape %s drawn as its bounding box", obj.name, kind)
    center, size = box
    return Visual(
        shape="box",
        size=tuple(size.tolist()),
        box_center=_frozen(center),
        box_size=_frozen(size),
        **common,
    )


def load_visuals(robot: Robot) -> RobotVisuals:
    """Read the VISUAL geometry of ``robot``'s URDF with Pinocchio.

    Args:
        robot: The robot; its URDF is ``robot.spec.urdf`` and ``package://``
            URIs are searched in ``robot.spec.package_dirs``.

    Raises:
        RobotModelError: Pinocchio cannot build the geometry model.
    """
    spec = robot.spec
    try:
        geom = pin.buildGeomFromUrdfString(
            robot.model, robot.urdf_xml, pin.GeometryType.VISUAL,
            package_dirs=list(spec.package_dirs),
        )  # fmt: skip
    except (RuntimeError, ValueError, OSError) as exc:
        first = str(exc).strip().splitlines()[0] if str(exc).strip() else type(exc).__name__
        raise RobotModelError(
            f"robot {spec.name!r}: the visual geometry of {spec.urdf!r} cannot be read: {first}"
        ) from exc
    visuals: list[Visual] = []
    taken: set[str] = set()
    for obj in geom.geometryObjects:
        visual = _visual(obj, DEFAULT_COLOR)
        if visual is None:
            continue
        name, k = visual.name, 1
        while name in taken:  # scene paths must be unique per joint node
            name, k = f"{visual.name}_{k}", k + 1
        taken.add(name)
        if name != visual.name:
            visual = dataclasses.replace(visual, name=name)
        visuals.append(visual)
    if not visuals:
        raise RobotModelError(
            f"robot {spec.name!r}: {spec.urdf!r} has no visual element that can be drawn"
        )
    joints = tuple(sorted({v.joint for v in visuals}))
    names = tuple(safe_name(robot.model.names[j]) for j in joints)
    return RobotVisuals(robot=robot, joints=joints, joint_names=names, visuals=tuple(visuals))


class _PlacedObject(mg.Mesh):
    """A meshcat mesh object with an intrinsic (4, 4) matrix, lowered column-major."""

    def __init__(self, geometry: mg.Geometry, material: mg.Material, matrix: np.ndarray) -> None:
        super().__init__(geometry, material)
        self.matrix = np.asarray(matrix, dtype=float)

    def lower(self) -> dict[str, Any]:
        data = super().lower()
        data["object"]["matrix"] = [float(x) for x in self.matrix.T.flatten()]
        return data


def color_int(rgb: tuple[float, ...] | np.ndarray) -> int:
    """Return a (r, g, b) colour in [0, 1] as the integer 0xRRGGBB."""
    r, g, b = (round(255 * min(max(float(c), 0.0), 1.0)) for c in rgb[:3])
    return (r << 16) | (g << 8) | b


def visual_object(
    visual: Visual,
    uid: str,
    *,
    color: tuple[float, ...] | None = None,
    opacity: float | None = None,
    as_box: bool = False,
) -> mg.Mesh:
    """Return a meshcat object drawing ``visual`` in its element frame.

    Args:
        visual: The element.
        uid: Prefix of the object's deterministic uuids (e.g. its scene path),
            so the same scene always lowers to the same bytes.
        color: (r, g, b) in [0, 1] instead of the URDF colour.
        opacity: Opacity in (0, 1] instead of the URDF alpha.
        as_box: Draw the element's bounding box (ghosts draw meshes so).
    """
    rgb = visual.color[:3] if color is None else color
    alpha = visual.color[3] if opacity is None else opacity
    material = mg.MeshPhongMaterial(
        color=color_int(rgb), opacity=float(alpha), transparent=bool(alpha < 1.0)
    )
    if alpha < 1.0:
        material.properties["depthWrite"] = False  # ghosts do not hide one another
    matrix = np.eye(4)
    if visual.shape == "box" or (as_box and visual.shape == "mesh"):
        geometry = mg.Box(visual.box_size.tolist())
        matrix[:3, 3] = visual.box_center
    elif visual.shape == "cylinder":
        radius, length = visual.size
        geometry = mg.Cylinder(height=length, radius=radius)
        matrix = _CYLINDER_TO_Z.copy()
    elif visual.shape == "sphere":
        geometry = mg.Sphere(visual.size[0])
    else:
        geometry = mg.TriangularMeshGeometry(visual.vertices, visual.faces)
    return set_uuids(_PlacedObject(geometry, material, matrix), uid)


def set_uuids(obj: mg.Object, key: str) -> mg.Object:
    """Give ``obj``, its geometry and its material uuids derived from ``key``; return ``obj``.

    meshcat draws fresh ``uuid1`` values (time and host address); deterministic
    ones make a scene lower to the same bytes every time.
    """
    obj.uuid, obj.geometry.uuid, obj.material.uuid = (
        str(uuid.uuid5(_UUID_NAMESPACE, f"{key}#{part}"))
        for part in ("object", "geometry", "material")
    )
    return obj
