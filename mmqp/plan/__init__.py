"""The whole-path plan (the bound's program, window by window) and the ``planned`` controller.

The package's modules, each one idea:

* ``windows`` — :class:`Plan`, :class:`PlanSettings` and :func:`solve_plan`: the
  optimal-control problem of :mod:`mmqp.bound` over the whole path in overlapping,
  warm-started windows;
* ``cache`` — a disk cache of plans keyed by everything a plan depends on;
* ``make`` — :func:`plan_for`: a scenario's plan, cached or solved;
* ``track`` — the ``planned`` speed law and secondary: the plan's timing and velocity
  as feed-forward under eq. (11)'s feedback, with the paper's law as the fallback.

The names below are loaded lazily (PEP 562): ``import mmqp.plan`` imports nothing else.
"""

from __future__ import annotations

from typing import TYPE_CHECKING

from ..registry import lazy_face

if TYPE_CHECKING:
    from .cache import plan_key, read_plan, write_plan
    from .make import plan_for
    from .track import PlannedSecondary, PlannedSpeed
    from .windows import Plan, PlanSettings, WindowReport, solve_plan

__all__ = [
    "Plan",
    "PlanSettings",
    "PlannedSecondary",
    "PlannedSpeed",
    "WindowReport",
    "plan_for",
    "plan_key",
    "read_plan",
    "solve_plan",
    "write_plan",
]

#: Public name -> the submodule that defines it.
_SOURCES = {
    "Plan": "windows",
    "PlanSettings": "windows",
    "PlannedSecondary": "track",
    "PlannedSpeed": "track",
    "WindowReport": "windows",
    "plan_for": "make",
    "plan_key": "cache",
    "read_plan": "cache",
    "solve_plan": "windows",
    "write_plan": "cache",
}

__getattr__, __dir__ = lazy_face(__name__, _SOURCES)
