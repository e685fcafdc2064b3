"""The targets of the performance issues, read off one ``mmqp bench`` report.

Each :class:`Target` names where its figure lives in the report (a ratio of two
medians, or one value), its bound and the issue that set it;
:func:`evaluate_targets` returns one row per target and robot (or per target
for a figure of the whole run), with the value, ``met`` and, where the report
lacks the section, ``value = None`` (``met = None``: not measured). Adding a
target is one more entry in :data:`TARGETS`.

The ``control tick`` targets compare ``KinematicController.step`` with the
resolver's tick from q (kinematics + v0 + bounds + law): ``control_tick_pinv``
against ``eq11_limits_tick`` and ``control_tick_qp`` against ``qp_tick``; what
the controller adds is the nearest-point search, the path sample, the speed law
and eq. (7).
"""

from __future__ import annotations

from collections.abc import Callable
from dataclasses import dataclass
from typing import Any

__all__ = ["TARGETS", "Target", "evaluate_targets"]

#: Backends of the ≥ 1.5× Pink target (active-set methods and OSQP).
FAST_BACKENDS = ("daqp", "quadprog", "osqp")


@dataclass(frozen=True)
class Target:
    """One target.

    Attributes:
        name: What is measured, e.g. ``"qp_tick / eq11_tick"``.
        sense: ``"<="`` or ``">="``.
        bound: The bound.
        issue: The issue that set it.
        value: f(robot entry) → the figure or None, for a per-robot target;
            None for a whole-run one.
        run_value: f(report) → the figure or None, for a whole-run target.
        unit: Unit of the figure (``"×"`` for a ratio).
    """

    name: str
    sense: str
    bound: float
    issue: int
    value: Callable[[dict], float | None] | None = None
    run_value: Callable[[dict], float | None] | None = None
    unit: str = "×"


def _stage_ratio(num: str, den: str) -> Callable[[dict], float | None]:
    def value(entry: dict) -> float | None:
        stages = entry.get("stages", {}).get("stages")
        if not stages or num not in stages or den not in stages:
            return None
        return float(stages[num]["median_us"] / stages[den]["median_us"])

    return value


def _pink_ratio(label: str) -> Callable[[dict], float | None]:
    def value(entry: dict) -> float | None:
        row = entry.get("pink", {}).get(label)
        return None if row is None else float(row["tick_ratio"])

    return value


def _dynamic_real_time(report: dict) -> float | None:
    th = report.get("throughput")
    return None if th is None else float(th["dynamic"]["real_time_factor"])


def _compare_wall(report: dict) -> float | None:
    cmp = report.get("compare")
    return None if cmp is None or cmp["quick"] else float(cmp["wall_s"])


def _mpc_p99(report: dict) -> float | None:
    mpc = report.get("mpc")
    return None if mpc is None else float(mpc["worst_p99_ms"])


#: The targets, in the order they are printed.
TARGETS: tuple[Target, ...] = (
    Target("dynamic simulation, experiment 1", ">=", 200.0, 15, run_value=_dynamic_real_time,
           unit="× real time"),
    Target("mmqp compare, default matrix", "<=", 12.0, 15, run_value=_compare_wall, unit="s"),
    Target("mpc controller tick p99 (T0 = 50 ms)", "<=", 50.0, 12, run_value=_mpc_p99, unit="ms"),
    Target("control_tick_pinv / eq11_limits_tick", "<=", 1.25, 15,
           _stage_ratio("control_tick_pinv", "eq11_limits_tick")),
    Target("control_tick_qp / qp_tick", "<=", 1.25, 15, _stage_ratio("control_tick_qp", "qp_tick")),
    Target("qp_tick / eq11_tick", "<=", 1.5, 15, _stage_ratio("qp_tick", "eq11_tick")),
    Target("Pink tick / mmqp tick, daqp", ">=", 5.0, 15, _pink_ratio("daqp")),
    *(
        Target(f"Pink tick / mmqp tick, {b}", ">=", 1.5 if b in FAST_BACKENDS else 1.0, 15,
               _pink_ratio(b))
        for b in ("quadprog", "osqp", "proxqp", "piqp", "clarabel")
    ),
)  # fmt: skip


def _row(target: Target, robot: str | None, value: float | None) -> dict[str, Any]:
    met = None
    if value is not None:
        met = value <= target.bound if target.sense == "<=" else value >= target.bound
    return {
        "name": target.name,
        "robot": robot,
        "value": value,
        "unit": target.unit,
        "target": f"{target.sense} {target.bound:g}",
        "met": met,
        "issue": target.issue,
    }


def evaluate_targets(report: dict) -> list[dict[str, Any]]:
    """Return one row per target (and robot): name, robot, value, unit, target, met, issue."""
    rows = []
    robots = report.get("robots", {})
    for target in TARGETS:
        if target.run_value is not None:
            rows.append(_row(target, None, target.run_value(report)))
        if target.value is not None:
            rows += [_row(target, r, target.value(e)) for r, e in robots.items()]
    return rows
