"""Secondary objectives: the velocity v0 for the null space of the task (eq. 13).

The package's modules, each one idea:

* ``base`` — :class:`Secondary`, the interface, and :data:`SECONDARIES`, the registry;
* ``objectives`` — the paper's eq. (13), the manipulability gradient, none; the q_dm search;
* ``polish`` — Newton's method to full precision on the q_dm search's minima;
* ``posture_cache`` — a disk cache of searched postures, shared by processes and runs.

The names below are loaded lazily (PEP 562): ``from mmqp.secondary import SECONDARIES``
imports :mod:`mmqp.secondary.base` and what it needs, nothing else.
"""

from __future__ import annotations

from typing import TYPE_CHECKING

from ..registry import lazy_face

if TYPE_CHECKING:
    from .base import SECONDARIES, Secondary
    from .objectives import (
        ManipulabilityGradient,
        NoSecondary,
        PaperSecondary,
        max_manipulability_posture,
        search_posture,
    )
    from .posture_cache import cached_posture

__all__ = [
    "SECONDARIES",
    "ManipulabilityGradient",
    "NoSecondary",
    "PaperSecondary",
    "Secondary",
    "cached_posture",
    "max_manipulability_posture",
    "search_posture",
]

#: Public name -> the submodule that defines it.
_SOURCES = {
    "SECONDARIES": "base",
    "ManipulabilityGradient": "objectives",
    "NoSecondary": "objectives",
    "PaperSecondary": "objectives",
    "Secondary": "base",
    "cached_posture": "posture_cache",
    "max_manipulability_posture": "objectives",
    "search_posture": "objectives",
}

__getattr__, __dir__ = lazy_face(__name__, _SOURCES)
