"""The comparison matrix: the paper's pseudo-inverse law against its QP mirrors, on energy.

:func:`compare_plan` builds the matrix of cells, resolver variant × speed law × path,
each to the same distance along its path, from a base scenario (the embedded
defaults: the paper's robot on the dynamic plant with the energy meter):

=============  ========================================  ========  ==========  ===================
variant        what                                      resolver  weights     limits
=============  ========================================  ========  ==========  ===================
``pinv``       the paper's law, eq. (11), saturated      pinv      identity    velocity, position
``qp``         its QP mirror, bounds as constraints      qp        identity    velocity, position
``qp-platform`` the QP, platform motion 4× costlier      qp        platform    velocity, position
``qp-energy``  the QP, W from the actuators' losses      qp        energy      velocity, position
=============  ========================================  ========  ==========  ===================

× speed laws ``constant`` and ``roc`` × paths ``ellipse``, ``flower``, ``chair``,
``sine`` (32 cells) to :data:`DEFAULT_DISTANCE` = 30 m (the open ``sine`` path is
33.25 m long, which bounds the common distance). ``quick`` is the compact subset:
every variant and law on ``ellipse`` and ``sine`` to :data:`QUICK_DISTANCE`.
The matrix owns the path, speed law, resolver, weights and limits of each cell;
everything else (robot, v_max, k, T0, gains, plant options...) comes from the base.

:func:`run_compare` runs the cells in parallel (:func:`mmqp.experiments.runner.run_cells`:
local processes, or a Dask cluster), each worker saving its Run in
``<out>/runs/<cell id>/`` (on a cluster, ``<out>`` must be a folder the workers
can write: a shared file system); :func:`write_compare` writes, into ``<out>``:

* ``compare.txt``: the terminal table (:func:`format_compare_table`);
* ``compare.csv``: one row per cell, full-precision numbers, SI units in the names;
* ``compare.json``: the same with each cell's scenario, summary, the package
  versions, the machine and the wall time;
* ``plots/energy.png`` (energy per cell and saving against ``pinv``),
  ``plots/power.png`` (bus power over time), ``plots/error.png`` (tracking error
  along the path), ``plots/breakdown_actuator.png`` and ``plots/breakdown_term.png``
  (where the energy goes);
* ``report.html``: all of it in one self-contained file (:mod:`mmqp.report_html`).

The **saving** of a row is (E_pinv − E)/E_pinv against the ``pinv`` cell of the
same path and speed law: positive when the row uses less energy than the paper's law.

The parts are modules of their own: the plan (:mod:`~mmqp.experiments.compare_plan`),
the run (:mod:`~mmqp.experiments.compare_run`), the figures
(:mod:`~mmqp.experiments.compare_figures`) and the files
(:mod:`~mmqp.experiments.compare_output`); this module joins them in :func:`compare`
and gives their names.
"""

from __future__ import annotations

import os
from collections.abc import Callable, Sequence

from ..plots import figure_png, pyplot
from ..scenario import Scenario
from .compare_figures import POWER_SMOOTHING, plot_breakdown, plot_energy, plot_error, plot_power
from .compare_output import COMPARE_FORMAT, format_compare_table, write_compare
from .compare_plan import (
    DEFAULT_DISTANCE,
    MATRIX_LIMITS,
    PATHS,
    QUICK_DISTANCE,
    QUICK_PATHS,
    REFERENCE_VARIANT,
    SPEED_LAWS,
    VARIANT_NAMES,
    VARIANTS,
    CompareCell,
    Variant,
    compare_plan,
    variant,
)
from .compare_run import CompareResult, CompareRow, run_compare

__all__ = [
    "COMPARE_FORMAT",
    "DEFAULT_DISTANCE",
    "MATRIX_LIMITS",
    "PATHS",
    "POWER_SMOOTHING",
    "QUICK_DISTANCE",
    "QUICK_PATHS",
    "REFERENCE_VARIANT",
    "SPEED_LAWS",
    "VARIANTS",
    "VARIANT_NAMES",
    "CompareCell",
    "CompareResult",
    "CompareRow",
    "Variant",
    "compare",
    "compare_plan",
    "figure_png",
    "format_compare_table",
    "plot_breakdown",
    "plot_energy",
    "plot_error",
    "plot_power",
    "pyplot",
    "run_compare",
    "variant",
    "write_compare",
]


def compare(
    base: Scenario | None = None,
    folder: str | os.PathLike[str] = "compare",
    *,
    quick: bool = False,
    paths: Sequence[str] | None = None,
    speed_laws: Sequence[str] = SPEED_LAWS,
    variants: Sequence[str] = VARIANT_NAMES,
    distance: float | None = None,
    workers: int | None = None,
    scheduler: str | None = None,
    plots: bool = True,
    progress: Callable[[CompareRow, int, int], None] | None = None,
) -> CompareResult:
    """Plan, run and write the matrix (see the module docstring); return its result."""
    cells = compare_plan(
        base, paths=paths, speed_laws=speed_laws, variants=variants, distance=distance, quick=quick
    )
    result = run_compare(cells, folder, workers=workers, scheduler=scheduler, progress=progress)
    write_compare(result, plots=plots)
    return result
