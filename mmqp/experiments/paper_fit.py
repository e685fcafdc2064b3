"""The ``paper-fit`` parameter set: estimated constants fitted to Table 1's power figures.

The fit is open and reproducible (``python tools/fit_paper.py`` writes
``urdf/paper_fit.toml``); nothing else in mmqp is tuned to the paper.

* **Targets**: Table 1's mean power as the paper measured it, through the servos'
  present-current readings (scope ``servo-readings``, :mod:`mmqp.energy.scopes`): 75.777 W
  without ROC and 40.571 W with ROC (the printed 2.613 A and 1.399 A at 29 V are the
  same two numbers, so they add no information).
* **Free constants**: the independent ``[estimated]`` factors
  (:func:`~mmqp.experiments.uncertainty.factors_of`) that can change a motor current;
  the drive efficiency and the electronics' power cannot (the readings see neither), so
  they keep their values.
* **Runs**: Table 1's two runs (the calibrated ROC gain,
  :mod:`~mmqp.experiments.paper_setup`) over :data:`FIT_DISTANCE` metres, shorter than
  the paper's 100 m so that the fit takes minutes; the mean power of a longer run
  differs by the start transient's share.
* **Method**: :func:`scipy.optimize.least_squares` (trust-region reflective, bounds =
  the stated ranges) on the positions u ∈ [0, 1] of the free factors, minimising the
  relative errors of the two powers plus :data:`REGULARIZATION` × (u − u_table): two
  figures cannot pin five constants, so among the constants that fit equally well the
  one nearest the table's values is chosen.

Validation: the fitted set is then run, unchanged, on Table 2 and experiment 2
(``mmqp paper --params paper-fit``), whose figures played no part in the fit.
"""

from __future__ import annotations

import math
from collections.abc import Callable, Sequence
from dataclasses import dataclass
from pathlib import Path as FilePath
from typing import Any

import numpy as np

from ..actuators.table import ActuatorTable
from ..energy.scopes import SERVO_READINGS
from ..files.atomic import atomic_write
from .paper import paper_plan
from .paper_data import PAPER_TABLE1, TABLE1_DISTANCE
from .runner import Task, run_cells
from .uncertainty import Factor, factors_of, sample_values

__all__ = [
    "FIT_DISTANCE",
    "MAX_ITERATIONS",
    "NOT_IN_READINGS",
    "REGULARIZATION",
    "PaperFit",
    "fit_paper",
    "fit_targets",
    "table1_readings_power",
    "write_paper_fit",
]

#: Distance of the two Table 1 runs the fit simulates [m].
FIT_DISTANCE = 10.0

#: Weight of the pull toward the table's own positions (see the module docstring).
REGULARIZATION = 0.05

#: Factors that no servo reading can see (they stay at the table's values).
NOT_IN_READINGS = ("drive.efficiency", "drive.electronics_power")

#: Iterations of the least-squares search (each one also spends a finite-difference
#: Jacobian: one evaluation per free factor).
MAX_ITERATIONS = 6

#: Tolerance on the relative change of the cost and of the positions that stops the search.
TOLERANCE = 1e-3


def fit_targets() -> tuple[float, float]:
    """Table 1's mean power in the servo-readings scope [W], without and with ROC."""
    return tuple(float(row["readings_power_W"]) for row in PAPER_TABLE1)  # type: ignore[return-value]


@dataclass(frozen=True)
class PaperFit:
    """The outcome of the fit.

    Attributes:
        factors: The free factors, in column order of ``positions``.
        positions: Their fitted positions in [0, 1].
        values: Dotted constant name → fitted value (every estimated constant).
        powers: mmqp's mean servo-readings power of Table 1's two runs under the fit [W].
        targets: The paper's figures [W].
        default_powers: The same two powers under the table's own values [W].
        evaluations: Pairs of runs simulated.
        distance: Distance of each run [m].
    """

    factors: tuple[Factor, ...]
    positions: tuple[float, ...]
    values: dict[str, float]
    powers: tuple[float, float]
    targets: tuple[float, float]
    default_powers: tuple[float, float]
    evaluations: int
    distance: float

    @property
    def errors(self) -> tuple[float, float]:
        """Relative errors of the fitted powers against the paper's, (mmqp − paper)/paper."""
        return tuple((p - t) / t for p, t in zip(self.powers, self.targets, strict=True))  # type: ignore[return-value]


def table1_readings_power(
    params: str, distance: float = FIT_DISTANCE, workers: int | None = None
) -> tuple[float, float]:
    """Run Table 1's two runs under a parameter set; return their servo-readings power [W].

    Raises:
        ConfigError: A bad parameter set. A failed run gives NaN for its power.
    """
    plan = paper_plan(experiments=(1,), scale=distance / TABLE1_DISTANCE)
    tasks = [Task(run.scenario.replace(params=params).to_dict(), None) for run in plan]
    powers = [math.nan, math.nan]
    for outcome in run_cells(tasks, workers=workers):
        energy = (outcome.row.get("summary") or {}).get("energy") or {}
        if energy:
            powers[outcome.index] = energy["scopes"][SERVO_READINGS] / energy["duration"]
    return powers[0], powers[1]


def _positions_file(
    table: ActuatorTable, factors: Sequence[Factor], u: np.ndarray, folder: FilePath, i: int
) -> str:
    path = folder / f"fit-{i:03d}.toml"
    values = sample_values(table, factors, u)
    with atomic_write(path) as f:
        f.write("[values]\n" + "".join(f'"{k}" = {v!r}\n' for k, v in values.items()))
    return str(path.resolve())


def _table_positions(table: ActuatorTable, factors: Sequence[Factor]) -> np.ndarray:
    by_entry = {e.entry: e for e in table.estimates}
    return np.array(
        [
            (by_entry[f.entry].value - by_entry[f.entry].low) / by_entry[f.entry].width
            if by_entry[f.entry].width > 0
            else 0.5
            for f in factors
        ]
    )


def fit_paper(
    table: ActuatorTable,
    folder: str | FilePath,
    *,
    distance: float = FIT_DISTANCE,
    workers: int | None = None,
    max_iterations: int = MAX_ITERATIONS,
    log: Callable[[str], None] | None = None,
) -> PaperFit:
    """Fit the free estimated constants to Table 1's servo-readings powers.

    Args:
        table: The robot's actuator table (its ``[estimated]`` ranges bound the fit).
        folder: Scratch folder for the trial parameter sets.
        distance: Distance of each Table 1 run [m].
        workers: Local worker processes for the two runs of each evaluation.
        max_iterations: Largest number of least-squares iterations.
        log: Called with one line per evaluation.
    """
    from scipy.optimize import least_squares

    scratch = FilePath(folder)
    everything = factors_of(table)
    free = [j for j, f in enumerate(everything) if f.entry not in NOT_IN_READINGS]
    u_table = _table_positions(table, everything)
    targets = np.array(fit_targets())
    count = [0]

    def full(x: np.ndarray) -> np.ndarray:
        u = u_table.copy()
        u[free] = np.clip(x, 0.0, 1.0)
        return u

    def powers_at(x: np.ndarray) -> np.ndarray:
        name = _positions_file(table, everything, full(x), scratch, count[0])
        count[0] += 1
        p = np.array(table1_readings_power(name, distance, workers))
        if log is not None:
            log(f"evaluation {count[0]}: u = {np.round(x, 4).tolist()}, P = {np.round(p, 2)} W")
        return p

    def residuals(x: np.ndarray) -> np.ndarray:
        p = powers_at(x)
        rel = np.where(np.isfinite(p), (p - targets) / targets, 10.0)
        return np.concatenate([rel, REGULARIZATION * (x - u_table[free])])

    x0 = u_table[free]
    default_powers = powers_at(x0)
    solution = least_squares(
        residuals,
        x0,
        bounds=(0.0, 1.0),
        diff_step=0.05,
        max_nfev=max_iterations,
        ftol=TOLERANCE,
        xtol=TOLERANCE,
    )
    x = np.clip(solution.x, 0.0, 1.0)
    u = full(x)
    fitted = powers_at(x)
    return PaperFit(
        factors=tuple(everything[j] for j in free),
        positions=tuple(float(v) for v in x),
        values=sample_values(table, everything, u),
        powers=(float(fitted[0]), float(fitted[1])),
        targets=(float(targets[0]), float(targets[1])),
        default_powers=(float(default_powers[0]), float(default_powers[1])),
        evaluations=count[0],
        distance=distance,
    )


def write_paper_fit(fit: PaperFit, path: str | FilePath) -> None:
    """Write the fitted set as a parameter-set TOML file with its ``[fit]`` record."""
    record: dict[str, Any] = {
        "targets_W": list(fit.targets),
        "fitted_W": list(fit.powers),
        "default_W": list(fit.default_powers),
        "relative_errors": list(fit.errors),
        "distance_m": fit.distance,
        "evaluations": fit.evaluations,
        "regularization": REGULARIZATION,
    }
    lines = [
        "# The paper-fit parameter set: written by tools/fit_paper.py (mmqp.experiments.",
        "# paper_fit); Table 1's servo-readings powers fitted, docs/uncertainty.md. Do not edit.",
        "[values]",
        *(f'"{k}" = {v!r}' for k, v in fit.values.items()),
        "",
        "[fit]",
        *(f"{k} = {v!r}" for k, v in record.items()),
        "free = [" + ", ".join(f'"{f.entry}"' for f in fit.factors) + "]",
        "positions = " + repr(list(fit.positions)),
    ]
    with atomic_write(FilePath(path)) as f:
        f.write("\n".join(lines) + "\n")
