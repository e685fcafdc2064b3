"""The simulated robot: rigid-body dynamics, per-motor velocity loops, skid-steer ground forces.

The package's modules, each one idea:

* ``base`` — :class:`Tracking`, what the loop needs of a plant, and :data:`PLANTS`;
* ``tracking`` — the plants ``kinematic`` (perfect tracking) and ``dynamic``;
* ``options`` — :class:`PlantOptions`, the ground models and the defaults (no Pinocchio);
* ``plant`` — :class:`Plant` (the equations of motion) and :class:`PlantStep`;
* ``drive`` — the motor map A, the chain, the motors' constants, the loops' gains;
* ``ground`` — wheel loads, rolling resistance, the lateral friction moment;
* ``stepping`` — the internal steps of one segment: the loops, the integrator;
* ``assembly`` — compiled array work around the internal steps;
* ``kernel`` — the compiled internal-step loops;
* ``compensation`` — eq. (24)'s dynamic compensation: v_c to the loops' reference v_ref.

The names below are loaded lazily (PEP 562): ``from mmqp.plant import PLANTS``
imports :mod:`mmqp.plant.base` and what it needs, nothing else.
"""

from __future__ import annotations

from typing import TYPE_CHECKING

from ..registry import lazy_face

if TYPE_CHECKING:
    from .base import PLANTS, Advance, Tracking
    from .compensation import Compensator, InputModel
    from .drive import default_track_factor, motor_map
    from .options import DEFAULT_DT, FRICTION_SPEED, GROUND_MODELS, INTEGRAL_TIME, PlantOptions
    from .plant import Plant, PlantStep
    from .tracking import DynamicTracking, PerfectTracking

__all__ = [
    "DEFAULT_DT",
    "FRICTION_SPEED",
    "GROUND_MODELS",
    "INTEGRAL_TIME",
    "PLANTS",
    "Advance",
    "Compensator",
    "DynamicTracking",
    "InputModel",
    "PerfectTracking",
    "Plant",
    "PlantOptions",
    "PlantStep",
    "Tracking",
    "default_track_factor",
    "motor_map",
]

#: Public name -> the submodule that defines it.
_SOURCES = {
    "DEFAULT_DT": "options",
    "FRICTION_SPEED": "options",
    "GROUND_MODELS": "options",
    "INTEGRAL_TIME": "options",
    "PLANTS": "base",
    "Advance": "base",
    "Compensator": "compensation",
    "DynamicTracking": "tracking",
    "InputModel": "compensation",
    "PerfectTracking": "tracking",
    "Plant": "plant",
    "PlantOptions": "options",
    "PlantStep": "plant",
    "Tracking": "base",
    "default_track_factor": "drive",
    "motor_map": "drive",
}

__getattr__, __dir__ = lazy_face(__name__, _SOURCES)
