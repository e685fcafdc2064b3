"""The camera presets of a scene: a 3D view from the south-west and a top view.

meshcat 0.3.2's orbit controls always look at the viewer's origin, so a scene
is shifted by −centre (its floor extent's centre) under its root and the
presets are offsets from the origin; :class:`CameraPreset` reports world
coordinates.
"""

from __future__ import annotations

import math
from dataclasses import dataclass
from typing import Any

import meshcat.geometry as mg
import numpy as np
from meshcat.commands import SetObject

from .commands import scene_path, set_property, set_transform

__all__ = [
    "CAMERA_3D_DIRECTION",
    "CAMERA_3D_ZOOM",
    "CAMERA_ASPECT",
    "CAMERA_FOV",
    "CAMERA_MARGIN",
    "CAMERA_NAMES",
    "CameraPreset",
    "camera_object",
    "camera_presets",
]

#: Camera presets: a 3D view from the south-west and a top view (x right, y up).
CAMERA_NAMES = ("3d", "top")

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


def camera_presets(
    points: np.ndarray, height: float
) -> tuple[np.ndarray, tuple[CameraPreset, ...]]:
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
            set_transform("/Cameras/default", np.eye(4)),
            set_property("/Cameras/default/rotated/<object>", "position", local),
        )
        presets.append(
            CameraPreset(
                name,
                _xyz(center),
                _xyz(center + offset),
                commands,
            )
        )
    return center, tuple(presets)


def _xyz(point: np.ndarray) -> tuple[float, float, float]:
    x, y, z = (float(v) for v in point)
    return x, y, z


def camera_object(far: float) -> dict[str, Any]:
    """Return the command setting the perspective camera, its far plane at ``far`` [m]."""
    camera = mg.PerspectiveCamera(fov=CAMERA_FOV, aspect=CAMERA_ASPECT, near=0.01, far=far)
    camera.uuid = "mmqp-camera"
    return SetObject(camera, path=scene_path("/Cameras/default/rotated")).lower()
