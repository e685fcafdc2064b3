"""Table 1's saving over the estimated constants' ranges (``mmqp paper --uncertainty N``).

The two runs of Table 1 are re-run under N Latin-hypercube samples of the estimated
constants, exactly as the comparison matrix is (:mod:`mmqp.experiments.uncertainty`:
the same factors, sample files and statistics), and the saving with ROC,
100 · (E_without − E_with)/E_without, is summarised in every meter scope.
"""

from __future__ import annotations

import math
import os
from pathlib import Path as FilePath

import numpy as np

from ..actuators.table import ActuatorTable
from ..checks import reject
from ..energy.scopes import SCOPES
from ..errors import ConfigError
from .paper import paper_plan
from .runner import Task, run_cells
from .uncertainty import (
    SavingStatistics,
    factors_of,
    latin_hypercube,
    saving_statistics,
    write_sample,
)

__all__ = ["table1_uncertainty"]


def table1_uncertainty(
    table: ActuatorTable,
    folder: str | os.PathLike[str],
    samples: int,
    *,
    scale: float = 1.0,
    seed: int = 0,
    nominal: dict[str, float | None] | None = None,
    workers: int | None = None,
) -> dict[str, SavingStatistics]:
    """Return scope → statistics of Table 1's saving with ROC [%] over ``samples`` samples.

    Args:
        table: The paper robot's actuator table (its ``[estimated]`` entries).
        folder: Where the sample parameter sets are written (``samples/``).
        samples: N, ≥ 2.
        scale: Distance scale of the runs, as ``mmqp paper``'s.
        seed: Seed of the Latin hypercube.
        nominal: Scope → the saving under the table's values [%] (for the same-sign share).
        workers: Local worker processes.

    Raises:
        ConfigError: Fewer than 2 samples.
    """
    if isinstance(samples, bool) or not isinstance(samples, int) or samples < 2:
        raise reject("uncertainty", samples, "an integer ≥ 2 (samples)", error=ConfigError)
    factors = factors_of(table)
    positions = latin_hypercube(len(factors), samples, seed)
    out = FilePath(folder)
    files = [write_sample(out, i, table, factors, positions[i]) for i in range(samples)]
    plan = paper_plan(experiments=(1,), scale=scale)
    tasks = [Task(run.scenario.replace(params=f).to_dict(), None) for f in files for run in plan]
    energy: dict[int, dict[str, float]] = {}
    for outcome in run_cells(tasks, workers=workers):
        summary = (outcome.row.get("summary") or {}).get("energy") or {}
        if summary:
            energy[outcome.index] = summary["scopes"]
    out_stats = {}
    for scope in SCOPES:
        values = np.full(samples, math.nan)
        for i in range(samples):
            without, with_roc = energy.get(2 * i), energy.get(2 * i + 1)
            if without and with_roc and without[scope]:
                values[i] = 100.0 * (without[scope] - with_roc[scope]) / without[scope]
        ok = np.isfinite(values)
        if ok.any():
            base = (nominal or {}).get(scope)
            out_stats[scope] = saving_statistics(values[ok], positions[ok], factors, base)
    return out_stats
