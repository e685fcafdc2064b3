"""Desired-speed laws: how fast the end effector should move along the path.

The package's modules, each one idea:

* ``base`` — :class:`SpeedLaw`, the interface, and :data:`SPEED_LAWS`, the registry;
* ``laws`` — the constant and ROC laws;
* ``energy`` — the laws ``energy`` and ``energy-online`` (a package).

The energy law and its online variant are in :mod:`mmqp.speed.energy`.

The names below are loaded lazily (PEP 562): ``from mmqp.speed import SPEED_LAWS``
imports :mod:`mmqp.speed.base` and what it needs, nothing else.
"""

from __future__ import annotations

from typing import TYPE_CHECKING

from ..registry import lazy_face

if TYPE_CHECKING:
    from .base import SPEED_LAWS, SpeedLaw
    from .laws import SPEED_LAW_NAMES, ConstantSpeed, CurvatureSpeed, make_speed_law

__all__ = [
    "SPEED_LAWS",
    "SPEED_LAW_NAMES",
    "ConstantSpeed",
    "CurvatureSpeed",
    "SpeedLaw",
    "make_speed_law",
]

#: Public name -> the submodule that defines it.
_SOURCES = {
    "SPEED_LAWS": "base",
    "SPEED_LAW_NAMES": "laws",
    "ConstantSpeed": "laws",
    "CurvatureSpeed": "laws",
    "SpeedLaw": "base",
    "make_speed_law": "laws",
}

__getattr__, __dir__ = lazy_face(__name__, _SOURCES)
