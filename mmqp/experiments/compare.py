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
``qp-power``   the QP of least modelled electrical power qp-power  identity    velocity, position
``mpc``        receding horizon, energy-weighted         mpc       energy      velocity, position
=============  ========================================  ========  ==========  ===================

× speed laws :data:`SPEED_LAWS` (``constant``, ``roc``, ``energy``) × paths
:data:`PATHS` (``ellipse``, ``flower``, ``chair``, ``sine``) to :data:`DEFAULT_DISTANCE`
= 30 m (the open ``sine`` path is 33.25 m long, which bounds the common distance).
``quick`` is the compact subset: every variant and law on ``ellipse`` and ``sine`` to
:data:`QUICK_DISTANCE`.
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
* ``plots/<kind>-<path>.png``: per path, the energy per cell and its bus saving
  against the paper's law (``energy``), where the energy goes (``breakdown_actuator``,
  ``breakdown_term``), the speed along the path per law and the bound's (``speed``),
  the platform's line of each variant (``platform``), bus power over time (``power``)
  and tracking error along the path (``error``), drawn while the other paths run
  (:mod:`~mmqp.experiments.compare_drawing`);
* ``report.html``: all of it in one self-contained file (:mod:`mmqp.results.report_html`).

Each row's **savings** (E_base − E)/E_base, positive when the row uses less energy, in
every meter scope (``bus`` the headline): against the path's **paper-law** cell (pinv +
roc), against its **best constant-speed pinv** cell (the lowest bus energy of its pinv
cells at a constant speed), and against the ``pinv`` cell of the same path and law; with
fairness flags, the breakdown of the saving by group of meter terms and, with bounds,
the ratio to the path's lower bound (:mod:`~mmqp.experiments.compare_savings`,
:mod:`~mmqp.experiments.compare_bounds`).

The parts are modules of their own: the plan (:mod:`~mmqp.experiments.compare_plan`),
the run (:mod:`~mmqp.experiments.compare_run`), the figures
(:mod:`~mmqp.experiments.compare_figures`) and the files
(:mod:`~mmqp.experiments.compare_output`); this module joins them in :func:`compare`
and gives their names.
"""

from __future__ import annotations

import os
from collections.abc import Callable, Sequence

from ..results.plots import figure_png, pyplot
from ..scenario import Scenario
from .compare_bounds import Bound, load_bounds
from .compare_drawing import FigureDrawer
from .compare_figures import POWER_SMOOTHING, plot_breakdown, plot_energy, plot_error, plot_power
from .compare_output import COMPARE_FORMAT, format_compare_table, write_compare
from .compare_plan import (
    CONSTANT_SPEED_LAWS,
    DEFAULT_DISTANCE,
    MATRIX_LIMITS,
    PAPER_LAW,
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
    "CONSTANT_SPEED_LAWS",
    "DEFAULT_DISTANCE",
    "MATRIX_LIMITS",
    "PAPER_LAW",
    "PATHS",
    "POWER_SMOOTHING",
    "QUICK_DISTANCE",
    "QUICK_PATHS",
    "REFERENCE_VARIANT",
    "SPEED_LAWS",
    "VARIANTS",
    "VARIANT_NAMES",
    "Bound",
    "CompareCell",
    "CompareResult",
    "CompareRow",
    "Variant",
    "compare",
    "compare_plan",
    "figure_png",
    "format_compare_table",
    "load_bounds",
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
    bounds: Sequence[Bound] = (),
) -> CompareResult:
    """Plan, run and write the matrix (see the module docstring); return its result.

    ``bounds`` (:func:`load_bounds`) add each cell's ratio to its path's lower bound.
    """
    cells = compare_plan(
        base, paths=paths, speed_laws=speed_laws, variants=variants, distance=distance, quick=quick
    )
    drawer = FigureDrawer(cells, bounds) if plots else None

    def finished(row: CompareRow, done: int, total: int) -> None:
        if drawer is not None:
            drawer.add(row)
        if progress is not None:
            progress(row, done, total)

    result = run_compare(
        cells, folder, workers=workers, scheduler=scheduler, progress=finished, bounds=bounds
    )
    write_compare(result, plots=plots, figures=drawer.finish(result) if drawer else None)
    return result
