"""The simulated robot: rigid-body dynamics, per-motor velocity loops, skid-steer ground forces.

The package's modules, each one idea:

* :mod:`mmqp.plant.options` — :class:`PlantOptions`, :data:`GROUND_MODELS` and the
  defaults (numpy only: no Pinocchio);
* :mod:`mmqp.plant.drive` — the motor map A, the chain, the motors' constants and the
  velocity loops' gains;
* :mod:`mmqp.plant.ground` — wheel loads, rolling resistance and the lateral friction
  moment of the ground models;
* :mod:`mmqp.plant.stepping` — the internal steps of one segment (the loops and the
  semi-implicit integrator);
* :mod:`mmqp.plant.plant` — :class:`Plant` (the equations of motion) and
  :class:`PlantStep`.

The names below are loaded lazily (PEP 562): ``from mmqp.plant import GROUND_MODELS``
imports :mod:`mmqp.plant.options` only, ``from mmqp.plant import Plant`` the dynamics.
"""

from __future__ import annotations

import importlib
from typing import TYPE_CHECKING, Any

if TYPE_CHECKING:
    from .drive import default_track_factor, motor_map
    from .options import DEFAULT_DT, FRICTION_SPEED, GROUND_MODELS, INTEGRAL_TIME, PlantOptions
    from .plant import Plant, PlantStep

__all__ = [
    "DEFAULT_DT",
    "FRICTION_SPEED",
    "GROUND_MODELS",
    "INTEGRAL_TIME",
    "Plant",
    "PlantOptions",
    "PlantStep",
    "default_track_factor",
    "motor_map",
]

#: Public name -> the submodule that defines it.
_SOURCES = {
    "DEFAULT_DT": "options",
    "FRICTION_SPEED": "options",
    "GROUND_MODELS": "options",
    "INTEGRAL_TIME": "options",
    "Plant": "plant",
    "PlantOptions": "options",
    "PlantStep": "plant",
    "default_track_factor": "drive",
    "motor_map": "drive",
}


def __getattr__(name: str) -> Any:
    """Import the submodule that defines ``name`` and return it (PEP 562)."""
    source = _SOURCES.get(name)
    if source is None:
        raise AttributeError(f"module {__name__!r} has no attribute {name!r}")
    return getattr(importlib.import_module(f"{__name__}.{source}"), name)


def __dir__() -> list[str]:
    return sorted({*globals(), *__all__})
