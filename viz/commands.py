"""Lowered meshcat commands: the dicts meshcat sends over its socket, and their pieces.

Each helper returns one command ``set_object``, ``set_transform`` or
``set_property`` already lowered (``Command.lower()``), addressed by a scene
path such as ``/meshcat/mmqp/run1/ee_trace``; :func:`line_object` and the colour
helpers build what they carry. :mod:`mmqp.viz.scene` orders them into a scene.
"""

from __future__ import annotations

from typing import Any

import meshcat.geometry as mg
import numpy as np
from meshcat.commands import SetObject, SetProperty, SetTransform
from meshcat.path import Path as MeshcatPath
from numpy.typing import ArrayLike

from mmqp.checks import reject

from .visuals import color_int, set_uuids

__all__ = [
    "hex_rgb",
    "lighten",
    "line_object",
    "scene_path",
    "set_object",
    "set_property",
    "set_transform",
    "translation",
]

#: Hexadecimal digits of a ``#rrggbb`` colour.
_HEX_DIGITS = "0123456789abcdefABCDEF"


def hex_rgb(color: str) -> tuple[float, float, float]:
    """Return the (r, g, b) in [0, 1] of a ``#rrggbb`` colour (ParameterError otherwise)."""
    text = color.lstrip("#")
    if len(text) != 6 or any(c not in _HEX_DIGITS for c in text):
        raise reject("colour", color, "a hex colour '#rrggbb'")
    r, g, b = (int(text[i : i + 2], 16) / 255.0 for i in (0, 2, 4))
    return r, g, b


def scene_path(text: str) -> MeshcatPath:
    """Return the meshcat path of a scene path ``/a/b/c``."""
    return MeshcatPath(tuple(p for p in text.split("/") if p))


def set_object(path: str, obj: mg.Object) -> dict[str, Any]:
    """Return ``set_object`` of ``obj`` at ``path`` (its uuids made stable from the path)."""
    return SetObject(set_uuids(obj, path), path=scene_path(path)).lower()


def set_transform(path: str, matrix: np.ndarray) -> dict[str, Any]:
    """Return ``set_transform`` of the (4, 4) homogeneous ``matrix`` at ``path``."""
    lowered = SetTransform(np.asarray(matrix, dtype=float), scene_path(path)).lower()
    lowered["matrix"] = [float(x) for x in lowered["matrix"]]
    return lowered


def set_property(path: str, key: str, value: Any) -> dict[str, Any]:
    """Return ``set_property`` of ``key`` to ``value`` at ``path``."""
    return SetProperty(key, value, scene_path(path)).lower()


def line_object(points: np.ndarray, color: str) -> mg.Line:
    """Return a line through ``points`` (K, 3) [m] in the ``#rrggbb`` colour."""
    geometry = mg.PointsGeometry(np.ascontiguousarray(points.T, dtype=np.float32))
    return mg.Line(geometry, mg.LineBasicMaterial(color=color_int(hex_rgb(color))))


def translation(p: ArrayLike) -> np.ndarray:
    """Return the (4, 4) homogeneous translation by ``p`` (3,) [m]."""
    m = np.eye(4)
    m[:3, 3] = p
    return m


def lighten(color: str, amount: float) -> str:
    """Return ``#rrggbb`` mixed towards white by ``amount`` in [0, 1]."""
    rgb = np.array(hex_rgb(color))
    mixed = rgb + (1.0 - rgb) * amount
    return f"#{color_int(mixed):06x}"
