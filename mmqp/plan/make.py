"""``plan_for``: a scenario's plan, from the disk cache or solved (and then stored).

Within one process the last plans are also kept in memory, so that the ``planned``
speed law and secondary of one scenario share one plan.
"""

from __future__ import annotations

import logging
from typing import TYPE_CHECKING

from .cache import plan_key, read_plan, write_plan
from .windows import Plan, PlanSettings, plan_scenario, solve_plan

if TYPE_CHECKING:
    from ..scenario import Scenario

__all__ = ["MEMORY_PLANS", "plan_for"]

logger = logging.getLogger(__name__)

#: How many plans one process keeps in memory.
MEMORY_PLANS = 8

_memory: dict[str, Plan] = {}
_keys: dict[tuple[Scenario, PlanSettings], str] = {}


def plan_for(
    scenario: Scenario, settings: PlanSettings | None = None, *, use_cache: bool = True
) -> Plan:
    """Return the plan of a scenario's robot, path, distance, cap and plant constants.

    Args:
        scenario: The scenario (its controller fields do not enter the plan).
        settings: The planner's settings (default :class:`PlanSettings`).
        use_cache: Read and write the disk and memory caches.

    Raises:
        MissingCasadiError: CasADi is not installed.
        MmqpError: The robot or path cannot be loaded, or the scenario is not plannable.
    """
    from ..bound.compute import _check, reduced_model
    from ..bound.warm import warm_run
    from ..build import build

    settings = settings if settings is not None else PlanSettings()
    scenario = plan_scenario(scenario)
    _check(scenario)
    known = _keys.get((scenario, settings))
    if use_cache and known is not None and known in _memory:
        return _memory[known]
    sim = build(scenario)
    key = plan_key(sim, settings)
    _keys[(scenario, settings)] = key
    if use_cache:
        if key in _memory:
            return _memory[key]
        found = read_plan(key)
        if found is not None:
            logger.info("plan read from the cache (%s)", key[:12])
            _remember(key, found)
            return found
    model = reduced_model(sim)
    warm = warm_run(scenario)
    plan = solve_plan(sim, model, warm, settings)
    logger.info(
        "plan: %d windows, %s, %.1f s, %.1f J predicted",
        len(plan.windows), "converged" if plan.converged else plan.status, plan.plan_time,
        plan.energy,
    )  # fmt: skip
    if use_cache:
        write_plan(key, plan)
        _remember(key, plan)
    return plan


def _remember(key: str, plan: Plan) -> None:
    _memory[key] = plan
    while len(_memory) > MEMORY_PLANS:
        _memory.pop(next(iter(_memory)))
