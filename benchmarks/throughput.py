"""Throughput: simulated seconds per wall second, and the whole default comparison.

* ``kinematic`` / ``dynamic``: the paper's experiment 1 (the embedded defaults:
  paper robot, ellipse, ROC law, v_max 0.5 m/s, 100 m) simulated with perfect
  tracking, and on the dynamic plant (velocity loops, ground forces, energy
  meter). The real-time factor is simulated time over wall time of
  ``simulate`` (building the scenario excluded). Target: dynamic ≥ 50×.
* ``compare``: the whole default ``mmqp compare`` matrix (the variants × speed
  laws × paths of :mod:`mmqp.experiments.compare_plan`, 72 cells of 30 m since
  ``qp-power``, ``mpc`` and the energy law joined it; 32 when the ≤ 12 s target
  was set), on local processes, plots and report included, wall time from the
  plan to the written report.
"""

from __future__ import annotations

import tempfile
import time

from mmqp.build import build
from mmqp.scenario import Scenario
from mmqp.sim import simulate

from .states import require_completed

__all__ = ["TARGET_DYNAMIC_REAL_TIME", "measure_compare", "measure_simulation"]

#: The issue's target for the dynamic simulation [× real time].
TARGET_DYNAMIC_REAL_TIME = 50.0


def measure_simulation(plant: str, distance: float, robot: str = "paper") -> dict:
    """Simulate the defaults on ``plant`` (``kinematic`` or ``dynamic``) over ``distance`` m."""
    sim = build(Scenario(robot=robot, plant=plant, distance=distance))
    start = time.perf_counter()
    run = simulate(sim)
    wall = time.perf_counter() - start
    require_completed(run, f"the {plant} simulation")
    return {
        "robot": robot,
        "plant": plant,
        "distance_m": float(run.summary.distance),
        "simulated_s": float(run.summary.duration),
        "wall_s": wall,
        "real_time_factor": float(run.summary.duration) / wall,
        "ticks": int(run.ticks),
        "us_per_tick": wall / run.ticks * 1e6,
        "status": run.summary.status,
    }


def measure_compare(quick: bool = False, workers: int | None = None) -> dict:
    """Run ``mmqp compare`` (the default matrix, or ``--quick``'s) in a temporary folder."""
    from mmqp.experiments.compare import compare_plan, run_compare, write_compare

    cells = compare_plan(Scenario(), quick=quick)
    with tempfile.TemporaryDirectory(prefix="mmqp-bench-compare-") as folder:
        start = time.perf_counter()
        result = run_compare(cells, folder, workers=workers)
        write_compare(result)
        wall = time.perf_counter() - start
    simulated = sum(
        float(row.summary["duration"]) for row in result.rows if row.summary is not None
    )
    failed = [row.cell.id for row in result.rows if row.status != "completed"]
    return {
        "quick": quick,
        "cells": len(cells),
        "workers": result.workers,
        "wall_s": wall,
        "simulated_s": simulated,
        "real_time_factor": simulated / wall,
        "cells_not_completed": failed,
    }
