"""The paper's experiments of §5.2 on the dynamic plant: Tables 1 and 2 and experiment 2.

Acosta Núñez et al. (2019), §5.2, report three experiments; each is rebuilt here as
a set of :class:`~mmqp.scenario.Scenario` values run on the dynamic plant (rigid-body
dynamics, servo velocity loops, skid-steer ground forces, the energy meter), and a
table of the same quantities the paper prints, beside the paper's own numbers:

* **Experiment 1 / Table 1** (:func:`experiment1`): the ``ellipse`` preset over
  100 m at v_max = 0.5 m/s, without and with the ROC speed law, both with the
  paper's redundancy term (``secondary="paper"``). Saving with ROC =
  (E_without − E_with)/E_without.
* **Experiment 2** (:func:`experiment2`): equal-error comparison over 70 m, v_max
  0.25 m/s without ROC against 0.45 m/s with ROC, on the same ellipse (docs/model.md: the
  paper prints the experiment-1 formula for it). Energy, J/m, m/J and the distance
  a 500 J budget would buy.
* **Experiment 3 / Table 2** (:func:`experiment3`): four configurations on the
  ``sine`` preset (~33 m): (i) no manipulability term, no ROC; (ii) ROC without
  manipulability; (iii) manipulability without ROC; (iv) both (the reference).
  "Energy saved" = (E_ref − E_i)/E_i with E_ref the fourth (docs/model.md).

Units (docs/results.md): energy in J, charge in A·s, current in A,
power in W. Table 1's printed "Energy consumed [J]" column is a charge in A·s; the
paper's energy in joules is that charge × 29 V (:func:`mmqp.energy.charge_to_energy`).

Nothing here is tuned to match the paper: every number in our rows comes out of the
model as it is (docs/results.md).

Every row is a plain dict keyed by the ``key`` of the table's :class:`Quantity`
specs, plus ``key`` (configuration id), ``configuration`` (label), ``run`` (the
run's id ``<table>/<configuration>``), ``status`` and ``scenario`` (a dict). The
paper's rows use the same quantity keys, None where the paper prints nothing.

This module plans the runs (:func:`paper_plan`), runs them in this process on the
cell runner (:func:`mmqp.experiments.runner.run_cells`) and builds the tables
(:func:`run_paper`); the paper's numbers and the tables' quantities are in
:mod:`~mmqp.experiments.paper_data`, our rows and notes in
:mod:`~mmqp.experiments.paper_rows`.
"""

from __future__ import annotations

import logging
import platform
import time
from collections.abc import Callable, Iterable, Mapping, Sequence
from dataclasses import dataclass
from types import MappingProxyType
from typing import Any

from ..checks import check_number, reject
from ..errors import ConfigError
from ..results.run import Run
from ..scenario import Scenario
from .paper_data import (
    EXPERIMENT2_DISTANCE,
    EXPERIMENT2_PATH,
    EXPERIMENT2_V_MAX_CONSTANT,
    EXPERIMENT2_V_MAX_ROC,
    EXPERIMENT_NAMES,
    EXPERIMENTS,
    LOW_MANIPULABILITY,
    PAPER_BUDGET,
    PAPER_DERIVED,
    PAPER_EXPERIMENT2,
    PAPER_TABLE1,
    PAPER_TABLE1_SAVING,
    PAPER_TABLE2,
    QUANTITIES,
    START_TRANSIENT,
    TABLE1_DISTANCE,
    TABLE1_PATH,
    TABLE1_V_MAX,
    TABLE2_CONFIGS,
    TABLE2_DISTANCE,
    TABLE2_PATH,
    TIME_TERMS,
    Quantity,
)
from .paper_rows import (
    experiment2_notes,
    experiment2_rows,
    saving,
    table1_notes,
    table1_rows,
    table2_notes,
    table2_rows,
    table2_saving,
    term_differences,
)
from .paper_setup import paper_roc_gain, table2_v_max
from .runner import Task, run_cells

__all__ = [
    "EXPERIMENTS",
    "EXPERIMENT_NAMES",
    "LOW_MANIPULABILITY",
    "PAPER_BUDGET",
    "PAPER_EXPERIMENT2",
    "PAPER_TABLE1",
    "PAPER_TABLE1_SAVING",
    "PAPER_TABLE2",
    "QUANTITIES",
    "QUICK_SCALE",
    "START_TRANSIENT",
    "TIME_TERMS",
    "ExperimentResult",
    "PaperResults",
    "PlannedRun",
    "Quantity",
    "RunProgress",
    "experiment1",
    "experiment2",
    "experiment2_rows",
    "experiment3",
    "paper_plan",
    "run_paper",
    "saving",
    "table1_rows",
    "table2_rows",
    "table2_saving",
    "term_differences",
]

logger = logging.getLogger(__name__)

#: Distance scale of the quick mode (``mmqp paper --quick``): every distance × 0.1.
QUICK_SCALE = 0.1


@dataclass(frozen=True)
class PlannedRun:
    """One simulation of the paper's experiments.

    Attributes:
        experiment: Experiment number (1, 2 or 3).
        table: Name of its table (``table1``, ``experiment2``, ``table2``).
        key: Configuration id within the table (e.g. ``with_roc``, ``iv``).
        label: Configuration as printed (e.g. ``with ROC``).
        scenario: The settings.
    """

    experiment: int
    table: str
    key: str
    label: str
    scenario: Scenario

    @property
    def run_id(self) -> str:
        """``<table>/<key>``: the run's id and its folder under the output's ``runs/``."""
        return f"{self.table}/{self.key}"


@dataclass(frozen=True)
class RunProgress:
    """Where the paper's runs are, for a progress bar.

    Attributes:
        index: Index of the current run in the plan (0-based).
        runs: Number of runs in the plan.
        run_id: ``<table>/<key>`` of the current run.
        distance: Progress of the current run along its path [m].
        target: Distance at which the current run stops [m].
    """

    index: int
    runs: int
    run_id: str
    distance: float
    target: float


@dataclass(frozen=True)
class ExperimentResult:
    """One experiment: our table, the paper's, and the Runs behind ours.

    Attributes:
        experiment: Experiment number (1, 2 or 3).
        name: Table name (``table1``, ``experiment2``, ``table2``).
        title: One-line description.
        rows: Our rows, one per configuration (see the module docstring).
        paper: The paper's rows, same keys (None where the paper prints nothing).
        quantities: The table's lines, in print order.
        runs: Run id (``<table>/<key>``) → Run.
        notes: Sentences about the comparison (units, choices, inconsistencies).
    """

    experiment: int
    name: str
    title: str
    rows: tuple[dict[str, Any], ...]
    paper: tuple[Mapping[str, Any], ...]
    quantities: tuple[Quantity, ...]
    runs: Mapping[str, Run]
    notes: tuple[str, ...]

    @property
    def derived(self) -> tuple[str, ...]:
        """Keys of the paper's values that are derived from its printed ones."""
        return PAPER_DERIVED[self.name]


@dataclass(frozen=True)
class PaperResults:
    """All experiments run by :func:`run_paper`.

    Attributes:
        experiments: The experiments' results, in order.
        scale: Distance scale (1 for the paper's distances, :data:`QUICK_SCALE` quick).
        versions: Package name → version (and ``python``).
        wall_time: Wall-clock time of the runs [s].
    """

    experiments: tuple[ExperimentResult, ...]
    scale: float
    versions: Mapping[str, str]
    wall_time: float


def _scaled(distance: float, scale: float) -> float:
    return distance * scale


def _check_scale(scale: float) -> float:
    return check_number("scale", scale, 0, 1, low_open=True, error=ConfigError)


def _check_experiments(experiments: Iterable[int]) -> tuple[int, ...]:
    chosen = tuple(experiments)
    accepted = f"one or more of {', '.join(map(str, EXPERIMENTS))}"
    if not chosen:
        raise reject("experiments", chosen, accepted, error=ConfigError)
    for number in chosen:
        if number not in EXPERIMENTS:
            raise reject("experiment", number, accepted, error=ConfigError)
    return tuple(e for e in EXPERIMENTS if e in chosen)


def paper_plan(
    experiments: Iterable[int] = EXPERIMENTS, scale: float = 1.0, params: str = "default"
) -> tuple[PlannedRun, ...]:
    """Return the runs the chosen experiments need, in order.

    Args:
        experiments: Experiment numbers, any of 1, 2, 3.
        scale: Every distance is multiplied by this, in (0, 1] (1: the paper's).
        params: Parameter set of every run (:mod:`mmqp.actuators.param_sets`).

    Raises:
        ConfigError: An unknown experiment or a scale outside (0, 1].
    """
    scale = _check_scale(scale)
    k = paper_roc_gain()
    v_max2 = table2_v_max(k)
    plan: list[PlannedRun] = []
    for number in _check_experiments(experiments):
        table = EXPERIMENT_NAMES[number]
        if number == 1:
            base = Scenario(
                path=TABLE1_PATH,
                v_max=TABLE1_V_MAX,
                distance=_scaled(TABLE1_DISTANCE, scale),
                secondary="paper",
                k=k,
                params=params,
            )
            plan += [
                PlannedRun(
                    1, table, "without_roc", "without ROC", base.replace(speed_law="constant")
                ),
                PlannedRun(1, table, "with_roc", "with ROC", base.replace(speed_law="roc")),
            ]
        elif number == 2:
            base = Scenario(
                path=EXPERIMENT2_PATH,
                distance=_scaled(EXPERIMENT2_DISTANCE, scale),
                secondary="paper",
                k=k,
                params=params,
            )
            plan += [
                PlannedRun(
                    2,
                    table,
                    "without_roc",
                    f"without ROC, {EXPERIMENT2_V_MAX_CONSTANT} m/s",
                    base.replace(speed_law="constant", v_max=EXPERIMENT2_V_MAX_CONSTANT),
                ),
                PlannedRun(
                    2,
                    table,
                    "with_roc",
                    f"with ROC, {EXPERIMENT2_V_MAX_ROC} m/s",
                    base.replace(speed_law="roc", v_max=EXPERIMENT2_V_MAX_ROC),
                ),
            ]
        else:
            base = Scenario(
                path=TABLE2_PATH, distance=_scaled(TABLE2_DISTANCE, scale), k=k, params=params
            )
            plan += [
                PlannedRun(
                    3,
                    table,
                    key,
                    label,
                    base.replace(speed_law=law, secondary=secondary, v_max=v_max2[key]),
                )
                for key, label, law, secondary in TABLE2_CONFIGS
            ]
    return tuple(plan)


# --------------------------------------------------------------------------- running


def _run_all(
    plan: Sequence[PlannedRun], progress: Callable[[RunProgress], None] | None
) -> dict[str, Run]:
    """Run the plan in this process, in order; return run id → Run.

    Raises:
        MmqpError: A run failed (the error it raised).
        KeyboardInterrupt: A run was interrupted (Ctrl-C).
    """

    def event(index: int, distance: float) -> RunProgress:
        item = plan[index]
        return RunProgress(
            index, len(plan), item.run_id, distance, float(item.scenario.distance or 0.0)
        )

    def on_start(index: int) -> None:
        item = plan[index]
        logger.info("paper run %d/%d: %s (%s)", index + 1, len(plan), item.run_id, item.label)
        if progress is not None:
            progress(event(index, 0.0))

    def on_distance(index: int, distance: float) -> None:
        if progress is not None:  # always: on_distance is given only with a progress
            progress(event(index, distance))

    runs: dict[str, Run] = {}
    for outcome in run_cells(
        [Task(item.scenario) for item in plan],
        workers=1,
        keep_runs=True,
        on_start=on_start,
        on_distance=on_distance if progress is not None else None,
    ):
        item = plan[outcome.index]
        if outcome.error is not None:
            raise outcome.error
        run = outcome.run
        if run is None:  # cannot happen: with keep_runs, a cell without an error has its Run
            raise RuntimeError(f"{item.run_id}: the run came back without its Run")
        if run.summary.status != "completed":
            logger.warning("%s ended with status %s", item.run_id, run.summary.status)
        runs[item.run_id] = run
    return runs


def _result(number: int, runs: Mapping[str, Run]) -> ExperimentResult:
    name = EXPERIMENT_NAMES[number]
    mine = {rid.split("/", 1)[1]: run for rid, run in runs.items() if rid.startswith(f"{name}/")}
    rows: tuple[dict[str, Any], ...]
    paper: tuple[Mapping[str, Any], ...]
    if number == 1:
        rows = table1_rows(mine["without_roc"], mine["with_roc"])
        notes = table1_notes(rows)
        paper = PAPER_TABLE1
        title = (
            f"Experiment 1 / Table 1: {TABLE1_PATH}, {rows[0]['distance_m']:.0f} m at "
            f"v_max {TABLE1_V_MAX} m/s, without and with ROC (both with the redundancy term)"
        )
    elif number == 2:
        rows = experiment2_rows(mine["without_roc"], mine["with_roc"])
        notes = experiment2_notes(rows)
        paper = PAPER_EXPERIMENT2
        title = (
            f"Experiment 2: {EXPERIMENT2_PATH}, {rows[0]['distance_m']:.0f} m, "
            f"{EXPERIMENT2_V_MAX_CONSTANT} m/s without ROC vs {EXPERIMENT2_V_MAX_ROC} m/s with ROC"
        )
    else:
        rows = table2_rows(mine)
        notes = table2_notes(rows, runs)
        paper = PAPER_TABLE2
        title = (
            f"Experiment 3 / Table 2: {TABLE2_PATH}, {rows[0]['distance_m']:.1f} m, four "
            "configurations at the v_max of the paper's implied durations (reference: (iv))"
        )
    return ExperimentResult(
        experiment=number,
        name=name,
        title=title,
        rows=tuple(rows),
        paper=paper,
        quantities=QUANTITIES[name],
        runs=MappingProxyType(
            {rid: run for rid, run in runs.items() if rid.startswith(f"{name}/")}
        ),
        notes=notes,
    )


def _versions(runs: Mapping[str, Run]) -> dict[str, str]:
    out: dict[str, str] = {}
    for run in runs.values():
        out.update(run.meta.get("versions", {}))
        break
    out["python"] = platform.python_version()
    return out


def run_paper(
    experiments: Iterable[int] = EXPERIMENTS,
    scale: float = 1.0,
    *,
    progress: Callable[[RunProgress], None] | None = None,
    params: str = "default",
) -> PaperResults:
    """Run the chosen experiments of §5.2 and build their tables.

    Args:
        experiments: Experiment numbers, any of 1, 2, 3.
        scale: Every distance × this, in (0, 1] (:data:`QUICK_SCALE` for a quick look).
        progress: Called now and then with a :class:`RunProgress` (e.g. for a bar).
        params: Parameter set of every run (:mod:`mmqp.actuators.param_sets`).

    Raises:
        ConfigError: An unknown experiment or a bad scale.
        SimulationError: A run failed.
        KeyboardInterrupt: A run was interrupted (Ctrl-C).
    """
    plan = paper_plan(experiments, scale, params)
    start = time.perf_counter()
    runs = _run_all(plan, progress)
    wall = time.perf_counter() - start
    numbers = sorted({item.experiment for item in plan})
    return PaperResults(
        experiments=tuple(_result(n, runs) for n in numbers),
        scale=float(scale),
        versions=MappingProxyType(_versions(runs)),
        wall_time=wall,
    )


def experiment1(
    scale: float = 1.0, *, progress: Callable[[RunProgress], None] | None = None
) -> ExperimentResult:
    """Run experiment 1 (Table 1) and return its table and Runs.

    Args:
        scale: Distance scale in (0, 1].
        progress: Optional progress callback.
    """
    return run_paper((1,), scale, progress=progress).experiments[0]


def experiment2(
    scale: float = 1.0, *, progress: Callable[[RunProgress], None] | None = None
) -> ExperimentResult:
    """Run experiment 2 (equal-error comparison) and return its table and Runs.

    Args:
        scale: Distance scale in (0, 1].
        progress: Optional progress callback.
    """
    return run_paper((2,), scale, progress=progress).experiments[0]


def experiment3(
    scale: float = 1.0, *, progress: Callable[[RunProgress], None] | None = None
) -> ExperimentResult:
    """Run experiment 3 (Table 2) and return its table and Runs.

    Args:
        scale: Distance scale in (0, 1].
        progress: Optional progress callback.
    """
    return run_paper((3,), scale, progress=progress).experiments[0]
