"""The experiments: the paper's §5.2, the comparison matrix and sweeps.

This package's own names are the paper's (Tables 1 and 2, experiment 2):
:mod:`mmqp.experiments.paper` defines and runs the experiments and holds the paper's
printed numbers; :mod:`mmqp.experiments.report` writes the tables, Runs, figures and
a Markdown report. ``mmqp paper`` on the command line runs both.

The modules, each one concept:

* shared: :mod:`~mmqp.experiments.runner` (run cells here, on local workers or on
  Dask), :mod:`~mmqp.experiments.keys` (stable scenario keys),
  :mod:`~mmqp.experiments.tabular` (text, Markdown and CSV tables);
* the paper: :mod:`~mmqp.experiments.paper_data` (its numbers, the tables'
  quantities), :mod:`~mmqp.experiments.paper_rows` (our rows and notes),
  :mod:`~mmqp.experiments.paper` (plan and run), :mod:`~mmqp.experiments.report`
  (files), :mod:`~mmqp.experiments.paper_explain` (what drives the differences);
* the matrix (``mmqp compare``): :mod:`~mmqp.experiments.compare_plan`,
  :mod:`~mmqp.experiments.compare_run`, :mod:`~mmqp.experiments.compare_figures`,
  :mod:`~mmqp.experiments.compare_output`, joined in :mod:`~mmqp.experiments.compare`;
* sweeps (``mmqp sweep``): :mod:`~mmqp.experiments.sweep_spec`,
  :mod:`~mmqp.experiments.sweep_table`, :mod:`~mmqp.experiments.sweep_report`,
  joined in :mod:`~mmqp.experiments.sweep`.
"""

from __future__ import annotations

from .paper import (
    EXPERIMENTS,
    PAPER_EXPERIMENT2,
    PAPER_TABLE1,
    PAPER_TABLE2,
    QUICK_SCALE,
    ExperimentResult,
    PaperResults,
    PlannedRun,
    RunProgress,
    experiment1,
    experiment2,
    experiment3,
    paper_plan,
    run_paper,
)
from .report import format_table, write_paper

__all__ = [
    "EXPERIMENTS",
    "PAPER_EXPERIMENT2",
    "PAPER_TABLE1",
    "PAPER_TABLE2",
    "QUICK_SCALE",
    "ExperimentResult",
    "PaperResults",
    "PlannedRun",
    "RunProgress",
    "experiment1",
    "experiment2",
    "experiment3",
    "format_table",
    "paper_plan",
    "run_paper",
    "write_paper",
]
