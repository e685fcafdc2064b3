"""The path: a 3D point set, not parameterised in time, and what is measured on it.

The package's modules, each one idea:

* ``path`` — :class:`Path` and :class:`PathSample`: arc length, nearest point, curvature;
* ``sample`` — the path sample at one arc length, compiled;
* ``nearest`` — the nearest point of a polyline, searched in an arc-length window;
* ``curvature`` — tangent, curvature Γ and ζ at every point;
* ``smoothing`` — smoothing of measured point sets before the curvature is taken;
* ``pointset`` — a point set read from a file, checked, repeated points dropped;
* ``presets`` — the named paths: the paper's ellipse, flower, chair, sine.

The names below are loaded lazily (PEP 562): ``from mmqp.path import MAX_SMOOTHED_POINTS``
imports :mod:`mmqp.path.path` and what it needs, nothing else.
"""

from __future__ import annotations

from typing import TYPE_CHECKING

from ..registry import lazy_face

if TYPE_CHECKING:
    from .curvature import CurvatureProfile, curvature_profile
    from .path import MAX_SMOOTHED_POINTS, Path, PathSample
    from .pointset import read_points
    from .presets import PRESET_NAMES, load_path, preset, preset_info
    from .smoothing import Smoothing, smooth_points

__all__ = [
    "MAX_SMOOTHED_POINTS",
    "PRESET_NAMES",
    "CurvatureProfile",
    "Path",
    "PathSample",
    "Smoothing",
    "curvature_profile",
    "load_path",
    "preset",
    "preset_info",
    "read_points",
    "smooth_points",
]

#: Public name -> the submodule that defines it.
_SOURCES = {
    "MAX_SMOOTHED_POINTS": "path",
    "PRESET_NAMES": "presets",
    "CurvatureProfile": "curvature",
    "Path": "path",
    "PathSample": "path",
    "Smoothing": "smoothing",
    "curvature_profile": "curvature",
    "load_path": "presets",
    "preset": "presets",
    "preset_info": "presets",
    "read_points": "pointset",
    "smooth_points": "smoothing",
}

__getattr__, __dir__ = lazy_face(__name__, _SOURCES)
