"""Meshcat scenes of Runs: robot, path, traces, stroboscopic ghosts and playback.

:func:`build_scene` turns one or more labelled Runs into a :class:`Scene`: an
ordered tuple of lowered meshcat commands (the dicts meshcat sends over its
socket) plus the legend and the camera presets. The same commands feed the
live viewer (:mod:`viz.live`) and the static HTML export (:mod:`viz.page`).

Scene tree (``<run>`` is ``run1``, ``run2``, …; ``<joint>`` a joint of the
robot's Pinocchio model; ``<element>`` one of its visual elements):

=================================================  ==========================================
path                                               what
=================================================  ==========================================
``/meshcat/mmqp/paths/<i>``                        desired path (black line; one per path)
``/meshcat/mmqp/<run>/ee_trace``                   end-effector trace h (run colour)
``/meshcat/mmqp/<run>/platform_trace``             base trace (x, y) on the floor (lighter)
``/meshcat/mmqp/<run>/robot/<joint>/<element>``    the robot in its URDF colours, animated
``/meshcat/mmqp/<run>/robot/<root>/footprint``     a disc in the run colour under its base
``/meshcat/mmqp/<run>/ghosts/<jj>/<joint>/<el.>``  ghost jj: translucent, in the run colour
=================================================  ==========================================

Each ``<joint>`` node is placed at the joint's world pose ``oMi`` from
Pinocchio's forward kinematics at the Run's configuration q, and each element
below it at its fixed placement in the joint frame (so its world pose is
Pinocchio's ``oMg``). ``/meshcat/mmqp`` itself is shifted by (−c_x, −c_y, 0),
c the centre of the scene's floor extent: meshcat 0.3.2's orbit controls always
look at the viewer's origin, so the scene is brought there (the axes triad
``/Axes`` is shifted alike and marks the world origin).

**Ghosts** (the paper's Figs. 12, 13, 22): ``strobe`` copies at even arc-length
spacing: the targets ``s_j = s_a + j (s_b − s_a)/(strobe − 1)`` span the
progress range shared by every Run (``s_a`` the largest first ``s_d``, ``s_b``
the smallest last ``max s_d``), so the ghosts of two Runs stand at the same path
points; each ghost is the first tick whose running maximum of ``s_d`` reaches
``s_j``. (Runs that share no progress range each get their own spacing.)

**Decimation** (a Run of any length is drawn, never refused): traces keep at
most ``max_trace_points`` ticks, evenly spaced in tick index with the first and
last included; the playback keeps at most ``max_frames`` keyframes, evenly
spaced in time at up to ``fps`` keyframes per second of run time.

**Playback**: one meshcat animation moves every Run's robot; its clip time is
the Run's time (timeScale 1 = real time). In the viewer: Open Controls →
Animations → play / pause / reset, the ``time`` slider to scrub and
``timeScale`` for the speed.
"""

from __future__ import annotations

import logging
import math
from collections.abc import Sequence
from dataclasses import dataclass, field
from typing import Any

import meshcat.geometry as mg
import numpy as np
import pinocchio as pin
from meshcat.animation import Animation, AnimationClip, AnimationTrack
from meshcat.commands import SetAnimation, SetObject, SetProperty, SetTransform
from meshcat.path import Path as MeshcatPath

from mmqp.errors import MmqpError, ParameterError, RunFileError
from mmqp.presets import load_path
from mmqp.robot import load_robot
from mmqp.run import Run

from .visuals import RobotVisuals, color_int, load_visuals, safe_name, set_uuids, visual_object

__all__ = [
    "CAMERA_NAMES",
    "DEFAULT_STROBE",
    "FLOOR_LIFT",
    "MAX_STROBE",
    "ROOT",
    "RUN_COLORS",
    "CameraPreset",
    "Ghost",
    "LegendEntry",
    "Scene",
    "SceneOptions",
    "build_scene",
    "decimate",
    "default_labels",
    "strobe_targets",
    "strobe_ticks",
]

logger = logging.getLogger(__name__)

#: Scene path under which every object of a Run scene lives.
ROOT = "/meshcat/mmqp"

#: Default number of ghosts per Run.
DEFAULT_STROBE = 12

#: Largest number of ghosts per Run.
MAX_STROBE = 200

#: Colours of the Runs, in order (hex); far in hue from the paper robot's
#: orange, greys and blue so a screenshot tells them apart.
RUN_COLORS = ("#2a9d3f", "#8e24aa", "#e6a100", "#00838f", "#c62828", "#5d4037")

#: Camera presets: a 3D view from the south-west and a top view (x right, y up).
CAMERA_NAMES = ("3d", "top")

#: Height of the floor traces and footprints above the grid (no z-fighting) [m].
FLOOR_LIFT = 0.003

#: Default opacity of the ghosts.
GHOST_OPACITY = 0.3

#: Default cap on the points of one trace.
MAX_TRACE_POINTS = 4000

#: Default cap on the keyframes of one Run's playback.
MAX_FRAMES = 1200

#: Default keyframe rate of the playback [keyframes per second of run time].
FRAME_RATE = 30.0

#: Vertical field of view of the camera [deg].
CAMERA_FOV = 45.0

#: Aspect ratio the camera presets frame the scene for (1280 × 800).
CAMERA_ASPECT = 1.6

#: Room left around the scene by the camera presets (factor on the extent).
CAMERA_MARGIN = 1.15

#: Distance of the 3D preset's camera over the one that would fit the scene's
#: bounding sphere in its field of view (the oblique view needs less).
CAMERA_3D_ZOOM = 0.72

#: Direction from the target to the camera of the 3D preset (world frame).
CAMERA_3D_DIRECTION = (-0.55, -0.8, 0.62)

#: Background gradient (top, bottom) as (r, g, b) in [0, 1]: paper-like white.
BACKGROUND = ((1.0, 1.0, 1.0), (0.86, 0.88, 0.91))

#: Colour of the desired path.
PATH_COLOR = "#000000"

#: Thickness and opacity of the footprint disc under each animated robot.
FOOTPRINT_HEIGHT = 0.004
FOOTPRINT_OPACITY = 0.55

#: How far the platform trace's colour is mixed towards white.
PLATFORM_TRACE_LIGHTEN = 0.45

#: Rotation taking three.js's y-axis cylinders onto the z axis.
_Y_TO_Z = np.array([[1.0, 0, 0, 0], [0, 0, -1.0, 0], [0, 1.0, 0, 0], [0, 0, 0, 1.0]])

#: Arrays a Run needs to be drawn.
NEEDED_ARRAYS = ("t", "q", "h", "s_d", "base")

Labelled = Sequence["Run | tuple[str, Run]"]


def _hex_rgb(color: str) -> tuple[float, float, float]:
    text = color.lstrip("#")
    if len(text) != 6 or any(c not in "0123456789abcdefABCDEF" for c in text):
        raise ParameterError(f"colour {color!r} is not accepted; give it as '#rrggbb'")
    return tuple(int(text[i : i + 2], 16) / 255.0 for i in (0, 2, 4))  # type: ignore[return-value]


@dataclass(frozen=True)
class SceneOptions:
    """How a scene is drawn.

    Attributes:
        strobe: Ghosts per Run, 0 … :data:`MAX_STROBE`.
        camera: Initial camera preset, one of :data:`CAMERA_NAMES`.
        ghost_opacity: Opacity of the ghosts, in (0, 1].
        max_trace_points: Largest number of points of one trace (≥ 2).
        max_frames: Largest number of playback keyframes of one Run (≥ 2).
        fps: Keyframes per second of run time at most, > 0.
        play: Start the playback when the page opens.
        meshes: Draw meshes as meshes on the animated robot (False: as their
            bounding boxes, a much smaller scene for mesh robots).
        colors: Run colours, in order, as ``#rrggbb``.
    """

    strobe: int = DEFAULT_STROBE
    camera: str = "3d"
    ghost_opacity: float = GHOST_OPACITY
    max_trace_points: int = MAX_TRACE_POINTS
    max_frames: int = MAX_FRAMES
    fps: float = FRAME_RATE
    play: bool = False
    meshes: bool = True
    colors: tuple[str, ...] = RUN_COLORS

    def __post_init__(self) -> None:
        if not (isinstance(self.strobe, int) and 0 <= self.strobe <= MAX_STROBE):
            raise ParameterError(
                f"strobe = {self.strobe!r} is not accepted; give a whole number of ghosts "
                f"from 0 to {MAX_STROBE}"
            )
        if self.camera not in CAMERA_NAMES:
            raise ParameterError(
                f"camera {self.camera!r} is not a preset; choose from {', '.join(CAMERA_NAMES)}"
            )
        if not (_finite(self.ghost_opacity) and 0.0 < self.ghost_opacity <= 1.0):
            raise ParameterError(
                f"ghost_opacity = {self.ghost_opacity!r} is not accepted; it must be in (0, 1]"
            )
        for key in ("max_trace_points", "max_frames"):
            value = getattr(self, key)
            if not (isinstance(value, int) and value >= 2):
                raise ParameterError(f"{key} = {value!r} is not accepted; it must be an int ≥ 2")
        if not (_finite(self.fps) and self.fps > 0):
            raise ParameterError(f"fps = {self.fps!r} is not accepted; it must be a number > 0")
        if not self.colors:
            raise ParameterError("colors is empty; give at least one '#rrggbb' colour")
        for color in self.colors:
            _hex_rgb(color)


def _finite(value: Any) -> bool:
    return isinstance(value, (int, float)) and math.isfinite(value)


@dataclass(frozen=True)
class Ghost:
    """One stroboscopic copy of a Run's robot.

    Attributes:
        run: Index of the Run in the scene.
        index: Index of the ghost along the Run (0 first).
        tick: The Run's tick the ghost shows.
        s: The target progress s_j it stands for [m].
        path: Scene path of the ghost's group.
    """

    run: int
    index: int
    tick: int
    s: float
    path: str


@dataclass(frozen=True)
class LegendEntry:
    """A Run's line in the legend.

    Attributes:
        key: Scene path element of the Run (``run1``, …).
        label: The Run's label.
        color: Its colour, ``#rrggbb``.
        details: Its key figures (distance, error, platform travel, energy).
    """

    key: str
    label: str
    color: str
    details: str


@dataclass(frozen=True)
class CameraPreset:
    """A camera placement.

    Attributes:
        name: One of :data:`CAMERA_NAMES`.
        target: (3,) point the camera orbits and looks at (world frame) [m].
        position: (3,) camera position (world frame) [m].
        commands: The meshcat commands that place the camera.
    """

    name: str
    target: tuple[float, float, float]
    position: tuple[float, float, float]
    commands: tuple[dict[str, Any], ...]


@dataclass(frozen=True)
class Scene:
    """A scene of Runs, ready for the live viewer or the static export.

    Attributes:
        title: One line naming the robot(s), path(s) and ghosts.
        commands: Lowered meshcat commands, in the order they must be applied.
        legend: One entry per Run.
        cameras: The camera presets, in :data:`CAMERA_NAMES` order.
        camera: Name of the preset the scene opens with.
        ghosts: Every ghost of every Run.
        trace_ticks: Per Run, the ticks kept in its traces.
        frame_ticks: Per Run, the ticks of its playback keyframes.
        fps: Keyframe rate of the animation clips [1/s].
    """

    title: str
    commands: tuple[dict[str, Any], ...]
    legend: tuple[LegendEntry, ...]
    cameras: tuple[CameraPreset, ...]
    camera: str
    ghosts: tuple[Ghost, ...]
    trace_ticks: tuple[np.ndarray, ...] = field(repr=False)
    frame_ticks: tuple[np.ndarray, ...] = field(repr=False)
    fps: float = FRAME_RATE

    def preset(self, name: str) -> CameraPreset:
        """Return the camera preset ``name``."""
        for preset in self.cameras:
            if preset.name == name:
                return preset
        raise ParameterError(
            f"camera {name!r} is not a preset; choose from {', '.join(CAMERA_NAMES)}"
        )

    def find(self, kind: str, path: str) -> list[dict[str, Any]]:
        """Return the commands of type ``kind`` (``set_object``, …) whose path is ``path``."""
        return [c for c in self.commands if c["type"] == kind and c["path"] == path]


# --------------------------------------------------------------------- sampling


def decimate(n_ticks: int, max_points: int) -> np.ndarray:
    """Return at most ``max_points`` tick indices of ``n_ticks``, evenly spaced, ends included.

    Args:
        n_ticks: Number of ticks (≥ 0).
        max_points: Largest number of indices (≥ 2).
    """
    if n_ticks <= max_points:
        return np.arange(n_ticks)
    return np.unique(np.round(np.linspace(0, n_ticks - 1, max_points)).astype(np.int64))


def strobe_targets(progress: Sequence[np.ndarray], n: int) -> np.ndarray:
    """Return ``n`` evenly spaced progress values s_j shared by every Run [m].

    Args:
        progress: Per Run, its (K,) progress s_d [m].
        n: Number of targets (0 gives none, 1 the start of the shared range).
    """
    if n == 0:
        return np.zeros(0)
    starts = [float(s[0]) for s in progress]
    ends = [float(np.max(s)) for s in progress]
    lo, hi = max(starts), min(ends)
    if hi < lo:
        raise ParameterError(
            f"the Runs share no progress range (starts {starts}, ends {ends} m); "
            "draw their ghosts separately"
        )
    if n == 1:
        return np.array([lo])
    return np.linspace(lo, hi, n)


def strobe_ticks(s_d: np.ndarray, targets: np.ndarray) -> np.ndarray:
    """Return, for each target s_j, the first tick whose running max of ``s_d`` reaches it.

    Args:
        s_d: (K,) progress along the path [m] (unwrapped; may dip back a little).
        targets: (n,) progress values [m].
    """
    reached = np.maximum.accumulate(np.asarray(s_d, dtype=float))
    ticks = np.searchsorted(reached, np.asarray(targets, dtype=float), side="left")
    return np.minimum(ticks, reached.shape[0] - 1).astype(np.int64)


def default_labels(runs: Sequence[Run]) -> list[str]:
    """Return a label per Run from its scenario (``pinv, identity W``), made unique."""
    labels = []
    for run in runs:
        sc = run.scenario or {}
        labels.append(f"{sc.get('resolver', '?')}, {sc.get('weights', '?')} W")
    if len(set(labels)) < len(labels):
        labels = [f"{label} [{i + 1}]" for i, label in enumerate(labels)]
    return labels


# --------------------------------------------------------------------- commands


def _path(text: str) -> MeshcatPath:
    return MeshcatPath(tuple(p for p in text.split("/") if p))


def _set_object(path: str, obj: mg.Object) -> dict[str, Any]:
    return SetObject(set_uuids(obj, path), path=_path(path)).lower()


def _set_transform(path: str, matrix: np.ndarray) -> dict[str, Any]:
    lowered = SetTransform(np.asarray(matrix, dtype=float), _path(path)).lower()
    lowered["matrix"] = [float(x) for x in lowered["matrix"]]
    return lowered


def _set_property(path: str, key: str, value: Any) -> dict[str, Any]:
    return SetProperty(key, value, _path(path)).lower()


def _line(points: np.ndarray, color: str) -> mg.Line:
    geometry = mg.PointsGeometry(np.ascontiguousarray(points.T, dtype=np.float32))
    return mg.Line(geometry, mg.LineBasicMaterial(color=color_int(_hex_rgb(color))))


def _translation(p: Sequence[float]) -> np.ndarray:
    m = np.eye(4)
    m[:3, 3] = p
    return m


def _lighten(color: str, amount: float) -> str:
    rgb = np.array(_hex_rgb(color))
    mixed = rgb + (1.0 - rgb) * amount
    return f"#{color_int(mixed):06x}"


@dataclass(frozen=True)
class _Prepared:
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
        values = np.asarray(self.run[name])
        return values if self.keep.size == values.shape[0] else values[self.keep]


def _prepare(
    index: int, label: str, run: Run, color: str, cache: dict[str, RobotVisuals]
) -> _Prepared:
    missing = [key for key in NEEDED_ARRAYS if key not in run.arrays]
    if missing:
        raise RunFileError(f"Run {label!r} lacks the arrays {', '.join(missing)}")
    if run.ticks == 0:
        raise RunFileError(f"Run {label!r} has no ticks; there is nothing to draw")
    name = str((run.meta or {}).get("robot", (run.scenario or {}).get("robot", "")))
    if name not in cache:
        cache[name] = load_visuals(load_robot(name))
    visuals = cache[name]
    model = visuals.robot.model
    q = np.asarray(run["q"])
    if q.ndim != 2 or q.shape[1] != model.nq:
        raise RunFileError(
            f"Run {label!r}: q has shape {q.shape}, but robot {name!r} has nq = {model.nq}; "
            "the Run was made with another model of the robot"
        )
    finite = np.ones(run.ticks, dtype=bool)
    for key in NEEDED_ARRAYS:
        values = np.asarray(run[key], dtype=float).reshape(run.ticks, -1)
        finite &= np.isfinite(values).all(axis=1)
    keep = np.flatnonzero(finite)
    if keep.size == 0:
        raise RunFileError(f"Run {label!r} has no tick with finite values; nothing to draw")
    if keep.size < run.ticks:
        logger.warning(
            "Run %r: %d ticks with non-finite values are not drawn", label, run.ticks - keep.size
        )
    root = next(j for j in range(1, model.njoints) if model.parents[j] == 0)
    joints = tuple(sorted(set(visuals.joints) | {root}))
    return _Prepared(f"run{index + 1}", label, color, run, keep, visuals, joints, root)


def _poses(prep: _Prepared, ticks: np.ndarray) -> np.ndarray:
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


def _joint_names(prep: _Prepared) -> list[str]:
    model = prep.visuals.robot.model
    return [safe_name(model.names[j]) for j in prep.joints]


def _robot_commands(
    prep: _Prepared,
    group: str,
    poses: np.ndarray,
    *,
    color: tuple[float, ...] | None,
    opacity: float | None,
    boxes: bool,
) -> list[dict[str, Any]]:
    """Commands drawing one copy of the robot under ``group`` at joint poses (J, 4, 4)."""
    names = _joint_names(prep)
    commands = []
    for j, name in enumerate(names):
        commands.append(_set_transform(f"{group}/{name}", poses[j]))
    for visual in prep.visuals.visuals:
        node = f"{group}/{names[prep.joints.index(visual.joint)]}/{visual.name}"
        obj = visual_object(visual, node, color=color, opacity=opacity, as_box=boxes)
        commands.append(SetObject(obj, path=_path(node)).lower())
        commands.append(_set_transform(node, visual.placement))
    return commands


def _footprint(prep: _Prepared, group: str) -> list[dict[str, Any]]:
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
    radius = radius or 0.3
    material = mg.MeshPhongMaterial(
        color=color_int(_hex_rgb(prep.color)), opacity=FOOTPRINT_OPACITY, transparent=True
    )
    disc = mg.Mesh(mg.Cylinder(height=FOOTPRINT_HEIGHT, radius=radius), material)
    node = f"{group}/{_joint_names(prep)[prep.joints.index(prep.root)]}/footprint"
    lift = _translation([0.0, 0.0, FLOOR_LIFT + FOOTPRINT_HEIGHT / 2.0])
    return [_set_object(node, disc), _set_transform(node, lift @ _Y_TO_Z)]


def _desired_path(prep: _Prepared) -> tuple[str, np.ndarray]:
    """Return (key, (N, 3) points) of the Run's path: the full path if it can be rebuilt."""
    spec = str((prep.run.scenario or {}).get("path", ""))
    try:
        path = load_path(spec)
        points = np.asarray(path.points, dtype=float)
        if path.closed:
            points = np.vstack([points, points[:1]])
        return spec, points
    except (MmqpError, OSError, ValueError) as exc:
        logger.warning(
            "Run %r: path %r cannot be rebuilt (%s); drawing the path points it tracked",
            prep.label,
            spec,
            exc,
        )
        return f"{prep.key}:h_d", prep.array("h_d") if "h_d" in prep.run.arrays else prep.array("h")


def _legend(prep: _Prepared) -> LegendEntry:
    s = prep.run.summary
    parts = []
    if s is not None:
        parts.append(f"{s.distance:.2f} m in {s.duration:.1f} s")
        parts.append(f"RMS error {s.rms_error * 1e3:.2f} mm")
        parts.append(f"platform {s.platform_distance:.2f} m")
        if s.energy:
            parts.append(f"energy {s.energy['energy']:.1f} J")
    return LegendEntry(prep.key, prep.label, prep.color, ", ".join(parts))


def _cameras(points: np.ndarray, height: float) -> tuple[np.ndarray, tuple[CameraPreset, ...]]:
    """Return the scene centre (x, y, 0) and the camera presets framing ``points`` (N, 3).

    meshcat 0.3.2's orbit controls always look at the viewer's origin, so the
    scene is shifted by −centre under :data:`ROOT` and the presets are offsets
    from the origin; the presets report world coordinates.
    """
    lo, hi = points.min(axis=0), points.max(axis=0)
    center = np.array([(lo[0] + hi[0]) / 2.0, (lo[1] + hi[1]) / 2.0, 0.0])
    half = np.maximum((hi - lo) / 2.0, 0.25) * CAMERA_MARGIN + 0.4
    tan = math.tan(math.radians(CAMERA_FOV) / 2.0)
    top_height = max(half[1], half[0] / CAMERA_ASPECT) / tan + height
    direction = np.asarray(CAMERA_3D_DIRECTION) / np.linalg.norm(CAMERA_3D_DIRECTION)
    reach = math.sqrt(half[0] ** 2 + half[1] ** 2 + (height / 2.0) ** 2)
    offsets = {
        "3d": direction * (reach / tan) * CAMERA_3D_ZOOM,
        "top": np.array([0.0, -1e-3 * top_height, top_height]),
    }
    presets = []
    for name in CAMERA_NAMES:
        offset = offsets[name]
        # The camera sits in /Cameras/default/rotated (three.js, y up): a world
        # offset (x, y, z) is (x, z, −y) there.
        local = [float(offset[0]), float(offset[2]), float(-offset[1])]
        commands = (
            _set_transform("/Cameras/default", np.eye(4)),
            _set_property("/Cameras/default/rotated/<object>", "position", local),
        )
        presets.append(
            CameraPreset(
                name,
                tuple(float(x) for x in center),
                tuple(float(x) for x in center + offset),
                commands,
            )
        )
    return center, tuple(presets)


def _camera_object(far: float) -> dict[str, Any]:
    camera = mg.PerspectiveCamera(fov=CAMERA_FOV, aspect=CAMERA_ASPECT, near=0.01, far=far)
    camera.uuid = "mmqp-camera"
    return SetObject(camera, path=_path("/Cameras/default/rotated")).lower()


def build_scene(runs: Labelled, options: SceneOptions | None = None) -> Scene:
    """Build the scene of one or more Runs (see the module docstring for its layout).

    Args:
        runs: Runs, each alone or as ``(label, run)``; unlabelled Runs are
            labelled from their scenario (:func:`default_labels`).
        options: How to draw; defaults to :class:`SceneOptions`.

    Raises:
        ParameterError: No Run, more Runs than colours, or a bad option.
        RunFileError: A Run lacks arrays, has no finite tick, or does not fit its robot.
        RobotModelError: A Run's robot cannot be loaded.
    """
    options = options or SceneOptions()
    items = list(runs)
    if not items:
        raise ParameterError("no Run to draw; give at least one")
    if len(items) > len(options.colors):
        raise ParameterError(
            f"{len(items)} Runs but {len(options.colors)} colours; give at most "
            f"{len(options.colors)} Runs or more colours"
        )
    plain = [item[1] if isinstance(item, tuple) else item for item in items]
    defaults = default_labels(plain)
    labels = [
        str(item[0]) if isinstance(item, tuple) else defaults[i] for i, item in enumerate(items)
    ]
    cache: dict[str, RobotVisuals] = {}
    preps = [_prepare(i, labels[i], run, options.colors[i], cache) for i, run in enumerate(plain)]

    commands: list[dict[str, Any]] = []
    commands += [
        _set_property("/Background", "top_color", list(BACKGROUND[0])),
        _set_property("/Background", "bottom_color", list(BACKGROUND[1])),
    ]
    extent: list[np.ndarray] = []
    paths: dict[str, np.ndarray] = {}
    for prep in preps:
        key, points = _desired_path(prep)
        paths.setdefault(key, points)
    for i, points in enumerate(paths.values()):
        points = points[decimate(points.shape[0], options.max_trace_points)]
        commands.append(_set_object(f"{ROOT}/paths/{i}", _line(points, PATH_COLOR)))
        extent.append(points)

    try:
        targets = strobe_targets([p.array("s_d") for p in preps], options.strobe)
        shared = [targets] * len(preps)
    except ParameterError:
        logger.warning("the Runs share no progress range; each gets its own ghost spacing")
        shared = [strobe_targets([p.array("s_d")], options.strobe) for p in preps]

    ghosts: list[Ghost] = []
    trace_ticks: list[np.ndarray] = []
    frame_ticks: list[np.ndarray] = []
    clips: dict[MeshcatPath, AnimationClip] = {}
    height = 0.0
    for r, prep in enumerate(preps):
        group = f"{ROOT}/{prep.key}"
        n = prep.keep.size
        t, h, base = prep.array("t"), prep.array("h"), prep.array("base")
        ticks = decimate(n, options.max_trace_points)
        trace_ticks.append(prep.keep[ticks])
        commands.append(_set_object(f"{group}/ee_trace", _line(h[ticks], prep.color)))
        floor = np.column_stack([base[ticks, 0], base[ticks, 1], np.full(len(ticks), FLOOR_LIFT)])
        light = _lighten(prep.color, PLATFORM_TRACE_LIGHTEN)
        commands.append(_set_object(f"{group}/platform_trace", _line(floor, light)))
        extent += [h[ticks], floor]
        height = max(height, float(np.max(h[:, 2])))

        # playback keyframes
        duration = float(t[-1] - t[0])
        count = min(n, options.max_frames, math.floor(duration * options.fps) + 1)
        frames = decimate(n, max(count, 2)) if n > 1 else np.arange(1)
        frame_ticks.append(prep.keep[frames])
        poses = _poses(prep, frames)
        commands += _robot_commands(
            prep, f"{group}/robot", poses[0], color=None, opacity=None, boxes=not options.meshes
        )
        commands += _footprint(prep, f"{group}/robot")
        key_times = [float((t[k] - t[0]) * options.fps) for k in frames]
        for j, name in enumerate(_joint_names(prep)):
            positions = [[float(x) for x in m[:3, 3]] for m in poses[:, j]]
            quats = [[float(x) for x in pin.Quaternion(m[:3, :3]).coeffs()] for m in poses[:, j]]
            clip = AnimationClip(fps=options.fps)
            clip.tracks["position"] = AnimationTrack("position", "vector3", key_times, positions)
            clip.tracks["quaternion"] = AnimationTrack("quaternion", "quaternion", key_times, quats)
            clips[_path(f"{group}/robot/{name}")] = clip

        # ghosts
        g_ticks = strobe_ticks(prep.array("s_d"), shared[r])
        g_poses = _poses(prep, g_ticks)
        rgb = _hex_rgb(prep.color)
        for g, (k, s) in enumerate(zip(g_ticks, shared[r], strict=True)):
            path = f"{group}/ghosts/{g:02d}"
            ghosts.append(Ghost(r, g, int(prep.keep[k]), float(s), path))
            commands += _robot_commands(
                prep, path, g_poses[g], color=rgb, opacity=options.ghost_opacity, boxes=True
            )

    center, cameras = _cameras(np.vstack(extent), height)
    shift = _translation(-center)
    commands.append(_set_transform(ROOT, shift))
    commands.append(_set_transform("/Axes", shift))  # the triad stays at the world origin
    reach = max(math.dist(c.target, c.position) for c in cameras)
    commands.append(_camera_object(far=max(100.0, 10.0 * reach)))
    initial = next(c for c in cameras if c.name == options.camera)
    commands += list(initial.commands)
    commands.append(
        SetAnimation(
            Animation(clips=clips, default_framerate=options.fps), play=options.play
        ).lower()
    )

    robots = sorted({p.visuals.robot.spec.name for p in preps})
    path_names = sorted({str((p.run.scenario or {}).get("path", "?")) for p in preps})
    title = f"mmqp: {', '.join(robots)} on {', '.join(path_names)}"
    if options.strobe and ghosts:
        spacing = (shared[0][-1] - shared[0][0]) / max(options.strobe - 1, 1)
        title += f"; {options.strobe} ghosts per run, every {spacing:.2f} m of path"
    return Scene(
        title=title,
        commands=tuple(commands),
        legend=tuple(_legend(p) for p in preps),
        cameras=cameras,
        camera=options.camera,
        ghosts=tuple(ghosts),
        trace_ticks=tuple(trace_ticks),
        frame_ticks=tuple(frame_ticks),
        fps=options.fps,
    )
