"""Meshcat scenes of Runs: robot, path, traces, stroboscopic ghosts and playback.

:func:`build_scene` turns one or more labelled Runs into a :class:`Scene`: an
ordered tuple of lowered meshcat commands (the dicts meshcat sends over its
socket) plus the legend and the camera presets. The same commands feed the
live viewer (:mod:`mmqp.viz.live`) and the static HTML export (:mod:`mmqp.viz.page`).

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

Each ``<joint>`` node is placed at the joint's world pose (:mod:`mmqp.viz.drawing`).
``/meshcat/mmqp`` itself is shifted by (−c_x, −c_y, 0),
c the centre of the scene's floor extent: meshcat 0.3.2's orbit controls always
look at the viewer's origin, so the scene is brought there (the axes triad
``/Axes`` is shifted alike and marks the world origin).

**Ghosts** (the paper's Figs. 12, 13, 22): ``strobe`` copies at even arc-length
spacing: the targets ``s_j = s_a + j (s_b − s_a)/(strobe − 1)`` span the
progress range shared by every Run (``s_a`` the largest first ``s_d``, ``s_b``
the smallest last ``max s_d``), so the ghosts of two Runs stand at the same path
points; each ghost is the first tick whose running maximum of ``s_d`` reaches
``s_j`` (:mod:`mmqp.viz.sampling`). (Runs that share no progress range each get their
own spacing.)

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
from typing import Any, NamedTuple

import numpy as np
import pinocchio as pin
from meshcat.animation import Animation, AnimationClip, AnimationTrack
from meshcat.commands import SetAnimation
from meshcat.path import Path as MeshcatPath

from mmqp.checks import check_choice, check_integer, check_number, one_of, reject
from mmqp.errors import MmqpError, ParameterError, RunFileError
from mmqp.path.presets import load_path
from mmqp.results.run import Run
from mmqp.robot.file import robot_from_meta

from .cameras import CAMERA_NAMES, CameraPreset, camera_object, camera_presets
from .commands import (
    hex_rgb,
    lighten,
    line_object,
    scene_path,
    set_object,
    set_property,
    set_transform,
    translation,
)
from .drawing import FLOOR_LIFT, PreparedRun, footprint, joint_names, joint_poses, robot_commands
from .sampling import decimate, strobe_targets, strobe_ticks
from .visuals import RobotVisuals, load_visuals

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

#: Default opacity of the ghosts.
GHOST_OPACITY = 0.3

#: Default cap on the points of one trace.
MAX_TRACE_POINTS = 4000

#: Default cap on the keyframes of one Run's playback.
MAX_FRAMES = 1200

#: Default keyframe rate of the playback [keyframes per second of run time].
FRAME_RATE = 30.0

#: Background gradient (top, bottom) as (r, g, b) in [0, 1]: paper-like white.
BACKGROUND = ((1.0, 1.0, 1.0), (0.86, 0.88, 0.91))

#: Colour of the desired path.
PATH_COLOR = "#000000"

#: How far the platform trace's colour is mixed towards white.
PLATFORM_TRACE_LIGHTEN = 0.45

#: Arrays a Run needs to be drawn.
NEEDED_ARRAYS = ("t", "q", "h", "s_d", "base")

#: Fewest ticks a trace or a playback may be cut to (its first and last).
MIN_DRAWN_TICKS = 2

Labelled = Sequence["Run | tuple[str, Run]"]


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
        check_integer("strobe", self.strobe, 0, MAX_STROBE)
        check_choice("camera", self.camera, CAMERA_NAMES)
        check_number("ghost_opacity", self.ghost_opacity, 0.0, 1.0, low_open=True)
        for key in ("max_trace_points", "max_frames"):
            check_integer(key, getattr(self, key), MIN_DRAWN_TICKS)
        check_number("fps", self.fps, 0.0, low_open=True)
        if not self.colors:
            raise reject("colors", self.colors, "at least one '#rrggbb' colour")
        for color in self.colors:
            hex_rgb(color)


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
        raise reject("camera", name, one_of(CAMERA_NAMES))

    def find(self, kind: str, path: str) -> list[dict[str, Any]]:
        """Return the commands of type ``kind`` (``set_object``, …) whose path is ``path``."""
        return [c for c in self.commands if c["type"] == kind and c["path"] == path]


def default_labels(runs: Sequence[Run]) -> list[str]:
    """Return a label per Run from its scenario (``pinv, identity W``), made unique.

    The Run of ``mmqp bound`` (``meta["kind"] == "bound"``) is labelled ``bound``.
    """
    labels = []
    for run in runs:
        sc = run.scenario or {}
        if (run.meta or {}).get("kind") == "bound":
            labels.append("bound")
            continue
        labels.append(f"{sc.get('resolver', '?')}, {sc.get('weights', '?')} W")
    if len(set(labels)) < len(labels):
        labels = [f"{label} [{i + 1}]" for i, label in enumerate(labels)]
    return labels


def _prepare(
    index: int, label: str, run: Run, color: str, cache: dict[str, RobotVisuals]
) -> PreparedRun:
    """Check a Run, load its robot's visuals (once per robot) and keep its finite ticks."""
    missing = [key for key in NEEDED_ARRAYS if key not in run.arrays]
    if missing:
        raise RunFileError(f"Run {label!r} lacks the arrays {', '.join(missing)}")
    if run.ticks == 0:
        raise RunFileError(f"Run {label!r} has no ticks; there is nothing to draw")
    name = str((run.meta or {}).get("robot", (run.scenario or {}).get("robot", "")))
    key = f"{name}\n{(run.meta or {}).get('robot_file', '')}"  # two robot files, one name
    if key not in cache:
        cache[key] = load_visuals(robot_from_meta({"robot": name, **(run.meta or {})}))
    visuals = cache[key]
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
    return PreparedRun(f"run{index + 1}", label, color, run, keep, visuals, joints, root)


def _desired_path(prep: PreparedRun) -> tuple[str, np.ndarray]:
    """Return (key, (N, 3) points) of the Run's path: the full path if it can be rebuilt."""
    scenario = prep.run.scenario or {}
    spec = str(scenario.get("path", ""))
    try:  # the path as the Run followed it: the same smoothing and closedness
        path = load_path(spec, noise=scenario.get("path_noise"), closed=scenario.get("path_closed"))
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


def _legend(prep: PreparedRun) -> LegendEntry:
    """Return the Run's legend line: its key figures from the summary."""
    s = prep.run.summary
    parts = []
    if s is not None:
        parts.append(f"{s.distance:.2f} m in {s.duration:.1f} s")
        parts.append(f"RMS error {s.rms_error * 1e3:.2f} mm")
        parts.append(f"platform {s.platform_distance:.2f} m")
        if s.energy:
            parts.append(f"energy {s.energy['energy']:.1f} J")
    return LegendEntry(prep.key, prep.label, prep.color, ", ".join(parts))


class _DrawnRun(NamedTuple):
    """What one Run adds to a scene (see :func:`_draw_run`)."""

    commands: list[dict[str, Any]]
    ghosts: list[Ghost]
    trace_ticks: np.ndarray
    frame_ticks: np.ndarray
    clips: dict[MeshcatPath, AnimationClip]
    extent: list[np.ndarray]
    height: float


def _labelled(runs: Labelled, options: SceneOptions) -> tuple[list[str], list[Run]]:
    """Return the label and the Run of each item (unlabelled ones from their scenario)."""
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
    return labels, plain


def _path_commands(
    preps: list[PreparedRun], options: SceneOptions
) -> tuple[list[dict[str, Any]], list[np.ndarray]]:
    """Draw each distinct desired path once; return the commands and the points drawn."""
    paths: dict[str, np.ndarray] = {}
    for prep in preps:
        key, points = _desired_path(prep)
        paths.setdefault(key, points)
    commands, extent = [], []
    for i, points in enumerate(paths.values()):
        points = points[decimate(points.shape[0], options.max_trace_points)]
        commands.append(set_object(f"{ROOT}/paths/{i}", line_object(points, PATH_COLOR)))
        extent.append(points)
    return commands, extent


def _ghost_targets(preps: list[PreparedRun], options: SceneOptions) -> list[np.ndarray]:
    """Return each Run's ghost targets s_j [m]: shared by all Runs when their progress overlaps."""
    try:
        targets = strobe_targets([p.array("s_d") for p in preps], options.strobe)
        return [targets] * len(preps)
    except ParameterError:
        logger.warning("the Runs share no progress range; each gets its own ghost spacing")
        return [strobe_targets([p.array("s_d")], options.strobe) for p in preps]


def _playback(
    prep: PreparedRun, group: str, options: SceneOptions
) -> tuple[list[dict[str, Any]], np.ndarray, dict[MeshcatPath, AnimationClip]]:
    """Draw the animated robot and its footprint; return the commands, keyframe ticks and clips."""
    t = prep.array("t")
    n = prep.keep.size
    duration = float(t[-1] - t[0])
    count = min(n, options.max_frames, math.floor(duration * options.fps) + 1)
    frames = decimate(n, max(count, MIN_DRAWN_TICKS)) if n > 1 else np.arange(1)
    poses = joint_poses(prep, frames)
    commands = robot_commands(
        prep, f"{group}/robot", poses[0], color=None, opacity=None, boxes=not options.meshes
    )
    commands += footprint(prep, f"{group}/robot")
    key_times = [float((t[k] - t[0]) * options.fps) for k in frames]
    clips: dict[MeshcatPath, AnimationClip] = {}
    for j, name in enumerate(joint_names(prep)):
        positions = [[float(x) for x in m[:3, 3]] for m in poses[:, j]]
        quats = [[float(x) for x in pin.Quaternion(m[:3, :3]).coeffs()] for m in poses[:, j]]
        clip = AnimationClip(fps=options.fps)
        clip.tracks["position"] = AnimationTrack("position", "vector3", key_times, positions)
        clip.tracks["quaternion"] = AnimationTrack("quaternion", "quaternion", key_times, quats)
        clips[scene_path(f"{group}/robot/{name}")] = clip
    return commands, prep.keep[frames], clips


def _draw_run(r: int, prep: PreparedRun, targets: np.ndarray, options: SceneOptions) -> _DrawnRun:
    """Draw Run ``r``: its two traces, its animated robot and its ghosts at ``targets`` [m]."""
    group = f"{ROOT}/{prep.key}"
    h, base = prep.array("h"), prep.array("base")
    ticks = decimate(prep.keep.size, options.max_trace_points)
    commands = [set_object(f"{group}/ee_trace", line_object(h[ticks], prep.color))]
    floor = np.column_stack([base[ticks, 0], base[ticks, 1], np.full(len(ticks), FLOOR_LIFT)])
    light = lighten(prep.color, PLATFORM_TRACE_LIGHTEN)
    commands.append(set_object(f"{group}/platform_trace", line_object(floor, light)))
    robot, frame_ticks, clips = _playback(prep, group, options)
    commands += robot
    g_ticks = strobe_ticks(prep.array("s_d"), targets)
    g_poses = joint_poses(prep, g_ticks)
    rgb = hex_rgb(prep.color)
    ghosts = []
    for g, (k, s) in enumerate(zip(g_ticks, targets, strict=True)):
        path = f"{group}/ghosts/{g:02d}"
        ghosts.append(Ghost(r, g, int(prep.keep[k]), float(s), path))
        commands += robot_commands(
            prep, path, g_poses[g], color=rgb, opacity=options.ghost_opacity, boxes=True
        )
    height = float(np.max(h[:, 2]))
    return _DrawnRun(
        commands, ghosts, prep.keep[ticks], frame_ticks, clips, [h[ticks], floor], height
    )


def _view_commands(
    cameras: tuple[CameraPreset, ...], center: np.ndarray, options: SceneOptions
) -> list[dict[str, Any]]:
    """Shift the scene to the origin, set the camera and place it at the initial preset."""
    shift = translation(-center)
    commands = [
        set_transform(ROOT, shift),
        set_transform("/Axes", shift),  # the triad stays at the world origin
    ]
    reach = max(math.dist(c.target, c.position) for c in cameras)
    commands.append(camera_object(far=max(100.0, 10.0 * reach)))
    initial = next(c for c in cameras if c.name == options.camera)
    return commands + list(initial.commands)


def _title(
    preps: list[PreparedRun], options: SceneOptions, targets: np.ndarray, ghosts: int
) -> str:
    """One line naming the robots, the paths and the ghosts' spacing."""
    robots = sorted({p.visuals.robot.spec.name for p in preps})
    path_names = sorted({str((p.run.scenario or {}).get("path", "?")) for p in preps})
    title = f"mmqp: {', '.join(robots)} on {', '.join(path_names)}"
    if options.strobe and ghosts:
        spacing = (targets[-1] - targets[0]) / max(options.strobe - 1, 1)
        title += f"; {options.strobe} ghosts per run, every {spacing:.2f} m of path"
    return title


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
    labels, plain = _labelled(runs, options)
    cache: dict[str, RobotVisuals] = {}
    preps = [_prepare(i, labels[i], run, options.colors[i], cache) for i, run in enumerate(plain)]
    commands: list[dict[str, Any]] = [
        set_property("/Background", "top_color", list(BACKGROUND[0])),
        set_property("/Background", "bottom_color", list(BACKGROUND[1])),
    ]
    path_commands, extent = _path_commands(preps, options)
    commands += path_commands
    shared = _ghost_targets(preps, options)
    drawn = [_draw_run(r, prep, shared[r], options) for r, prep in enumerate(preps)]
    clips: dict[MeshcatPath, AnimationClip] = {}
    height = 0.0
    for run in drawn:
        commands += run.commands
        extent += run.extent
        clips.update(run.clips)
        height = max(height, run.height)
    center, cameras = camera_presets(np.vstack(extent), height)
    commands += _view_commands(cameras, center, options)
    commands.append(
        SetAnimation(
            Animation(clips=clips, default_framerate=options.fps), play=options.play
        ).lower()
    )
    ghosts = [g for run in drawn for g in run.ghosts]
    return Scene(
        title=_title(preps, options, shared[0], len(ghosts)),
        commands=tuple(commands),
        legend=tuple(_legend(p) for p in preps),
        cameras=cameras,
        camera=options.camera,
        ghosts=tuple(ghosts),
        trace_ticks=tuple(run.trace_ticks for run in drawn),
        frame_ticks=tuple(run.frame_ticks for run in drawn),
        fps=options.fps,
    )
