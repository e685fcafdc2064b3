"""mmqp.viz: the meshcat viewer of mmqp Runs (the folder ``viz/`` of the checkout).

Stroboscopic scenes of one or more Runs (the robot from its URDF, the desired
path, the end-effector and platform traces, translucent ghosts at even arc
length), their playback as a meshcat animation, a live viewer on 127.0.0.1 and
a static, self-contained HTML export. ``mmqp view`` is its command line.

Typical use::

    from mmqp.results.io import load_run
    from mmqp.viz import SceneOptions, build_scene, write_html

    scene = build_scene([("law", load_run("runs/a")), ("QP", load_run("runs/b"))],
                        SceneOptions(strobe=10, camera="top"))
    write_html(scene, "compare.html")

Install with ``pip install mmqp[viz]`` (meshcat 0.3.2).
"""

from __future__ import annotations

import logging
import warnings

with warnings.catch_warnings():  # meshcat 0.3.2 imports pyzmq's deprecated zmq.eventloop.ioloop
    warnings.simplefilter("ignore", DeprecationWarning)
    import meshcat  # noqa: F401

from .live import LiveViewer, ViewerError
from .page import live_html, static_html, write_html
from .scene import (
    CAMERA_NAMES,
    DEFAULT_STROBE,
    MAX_STROBE,
    RUN_COLORS,
    CameraPreset,
    Ghost,
    LegendEntry,
    Scene,
    SceneOptions,
    build_scene,
    decimate,
    default_labels,
    strobe_targets,
    strobe_ticks,
)
from .visuals import RobotVisuals, Visual, load_visuals

__all__ = [
    "CAMERA_NAMES",
    "DEFAULT_STROBE",
    "MAX_STROBE",
    "RUN_COLORS",
    "CameraPreset",
    "Ghost",
    "LegendEntry",
    "LiveViewer",
    "RobotVisuals",
    "Scene",
    "SceneOptions",
    "ViewerError",
    "Visual",
    "build_scene",
    "decimate",
    "default_labels",
    "live_html",
    "load_visuals",
    "static_html",
    "strobe_targets",
    "strobe_ticks",
    "write_html",
]

logging.getLogger(__name__).addHandler(logging.NullHandler())
