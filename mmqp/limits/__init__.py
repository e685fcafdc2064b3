"""The tick's limits: boxes on the controlled velocity v = [u, ω, q̇_arm].

The package's modules, each one idea:

* ``families`` — :class:`Limits`: the velocity, position and acceleration families;
* ``box`` — :class:`Bounds`, the box lower ≤ v ≤ upper, and :class:`TickLimits`, which fills it;
* ``kernel`` — the compiled loop of that fill.

(``mmqp.bound`` is the optimal-control energy bound, another thing.)

The names below are loaded lazily (PEP 562): ``from mmqp.limits import DEFAULT_FAMILIES``
imports :mod:`mmqp.limits.families` and what it needs, nothing else.
"""

from __future__ import annotations

from typing import TYPE_CHECKING

from ..registry import lazy_face

if TYPE_CHECKING:
    from .box import Bounds, TickLimits
    from .families import DEFAULT_FAMILIES, LIMIT_FAMILIES, Limits, default_accel_limit

__all__ = [
    "DEFAULT_FAMILIES",
    "LIMIT_FAMILIES",
    "Bounds",
    "Limits",
    "TickLimits",
    "default_accel_limit",
]

#: Public name -> the submodule that defines it.
_SOURCES = {
    "DEFAULT_FAMILIES": "families",
    "LIMIT_FAMILIES": "families",
    "Bounds": "box",
    "Limits": "families",
    "TickLimits": "box",
    "default_accel_limit": "families",
}

__getattr__, __dir__ = lazy_face(__name__, _SOURCES)
