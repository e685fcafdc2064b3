"""Sweeps: many scenarios from one spec, run in parallel, resumable, summarised.

A sweep is three parts, each a module of its own, joined by :func:`run_sweep`:

* **the spec** (:mod:`mmqp.experiments.sweep_spec`): a TOML file with a ``[base]``
  scenario, a ``[grid]`` of values and/or seeded ``[random]`` samples over any
  scenario keys (:func:`load_sweep_spec`), expanded to its cells
  (:meth:`SweepSpec.cells`);
* **the results table** (:mod:`mmqp.experiments.sweep_table`): ``results.jsonl``
  (one fsync'ed line per finished cell), ``results.csv``, ``sweep.json`` and the
  folder's ``.lock`` (:class:`ResultsTable`);
* **the report** (:mod:`mmqp.experiments.sweep_report`): the best cells and the
  Pareto front of energy against RMS error (:func:`sweep_report`,
  :func:`write_sweep_report`).

**Cells and their keys.** Each cell is one Scenario; its key is a stable hash
(:func:`cell_key`, SHA-256 of the scenario's canonical JSON, 16 hex digits) of
every field, a path file standing for the SHA-256 of its bytes, so the same
scenario has the same key in every sweep, folder and machine, an edited path file
is a new cell, and a cell is never run twice for one results folder. The key does not
hold mmqp's version: rows kept from an older version stay (each row records the
package versions that produced it); start a new folder to recompute them.

**Execution** (:mod:`mmqp.experiments.runner`). Cells run on local worker
processes (``spawn`` start method; one worker runs them in this process) or, given
the address of a scheduler, on a Dask cluster (``dask.distributed``; ``pip install
mmqp[sweep]``). Either way the worker function is :func:`run_cell`, which
simulates one scenario and returns its row; this process alone writes the results
(with ``save_runs`` the workers save the Runs themselves, so on a cluster the
output folder must be on a shared file system). Scripts that run local workers
need the usual ``if __name__ == "__main__":`` guard.

The local workers die with this process (:mod:`mmqp.experiments.lifeline`), so
after a SIGKILL nothing goes on computing cells that nobody records. A sweep
started again on the same folder (after Ctrl-C, SIGKILL, a lost worker)
reads the table, skips every cell whose key it holds, and runs the rest. Cells
that failed with an mmqp error (an unreachable path, a QP failure) are finished
cells with status ``failed``: they are not retried. Infrastructure failures (a
worker process lost) are not recorded, so those cells run on the next start.

This module also gives the names of the three parts and of the runner, as it did
before they were split out.
"""

from __future__ import annotations

import logging
import os
import time
from collections.abc import Callable, Mapping, Sequence
from dataclasses import dataclass
from pathlib import Path as FilePath
from typing import Any

from ..files.provenance import versions
from .keys import KEY_VERSION, canonical_json, cell_key
from .runner import (
    ENERGY_METRICS,
    METRIC_KEYS,
    RESULTS_FORMAT,
    WORKER_ENVIRONMENT,
    SweepError,
    Task,
    execute,
    metrics_of,
    run_cell,
    run_cells,
)
from .sweep_report import (
    SweepReport,
    best_cells,
    format_sweep_report,
    pareto_front,
    plot_pareto,
    sweep_report,
    write_sweep_report,
)
from .sweep_spec import DISTRIBUTIONS, Cell, Distribution, SweepSpec, load_sweep_spec
from .sweep_table import CSV_REFRESH_SECONDS, TIMING_COLUMNS, ResultsTable

__all__ = [
    "CSV_REFRESH_SECONDS",
    "DISTRIBUTIONS",
    "ENERGY_METRICS",
    "KEY_VERSION",
    "METRIC_KEYS",
    "RESULTS_FORMAT",
    "TIMING_COLUMNS",
    "WORKER_ENVIRONMENT",
    "Cell",
    "Distribution",
    "ResultsTable",
    "SweepError",
    "SweepReport",
    "SweepResult",
    "SweepSpec",
    "best_cells",
    "canonical_json",
    "cell_key",
    "execute",
    "format_sweep_report",
    "load_sweep_spec",
    "metrics_of",
    "pareto_front",
    "plot_pareto",
    "run_cell",
    "run_sweep",
    "sweep_report",
    "versions",
    "write_sweep_report",
]

logger = logging.getLogger(__name__)

#: Folder of the saved Runs inside a sweep folder (one per cell key).
RUNS_FOLDER = "runs"


@dataclass(frozen=True)
class SweepResult:
    """What one call of :func:`run_sweep` did.

    Attributes:
        folder: The output folder.
        cells: The spec's cells.
        rows: Key -> row of every finished cell of the spec.
        computed: Cells run by this call.
        skipped: Cells found finished on disk and not run again.
        wall_time: Wall time of this call [s].
    """

    folder: FilePath
    cells: tuple[Cell, ...]
    rows: Mapping[str, Mapping[str, Any]]
    computed: int
    skipped: int
    wall_time: float

    @property
    def failed(self) -> int:
        """Cells whose status is not ``completed``."""
        return sum(1 for r in self.rows.values() if r.get("status") != "completed")


def run_sweep(
    spec: SweepSpec,
    folder: str | os.PathLike[str],
    *,
    workers: int | None = None,
    scheduler: str | None = None,
    save_runs: bool = False,
    progress: Callable[[Mapping[str, Any], int, int], None] | None = None,
) -> SweepResult:
    """Run the cells of ``spec`` not yet in ``folder``'s table; stream results to disk.

    Args:
        spec: The sweep.
        folder: Output folder (results.jsonl, results.csv, sweep.json; runs/ with
            ``save_runs``).
        workers: Local worker processes (see :func:`mmqp.experiments.runner.run_cells`).
        scheduler: Dask scheduler address, or None for local processes.
        save_runs: Save each cell's Run in ``folder/runs/<key>/``.
        progress: Called after each finished cell with (row, done, total), ``done``
            counting the cells found on disk too.

    Raises:
        SweepError: The folder is in use, the table is damaged, or a worker was lost.
        KeyboardInterrupt: Ctrl-C (the finished cells are on disk).
    """
    start = time.perf_counter()
    folder = FilePath(folder)
    cells = spec.cells()
    table = ResultsTable(folder)
    with table.lock():
        done = table.load()
        _log_orphans(table, done, cells)
        table.write_manifest(spec, cells)
        todo = [c for c in cells if c.key not in done]
        skipped = len(cells) - len(todo)
        if skipped:
            logger.info(
                "%d of %d cells are already in %s; running %d",
                skipped,
                len(cells),
                table.path,
                len(todo),
            )
        runs = folder / RUNS_FOLDER
        tasks = [Task(c.scenario.to_dict(), str(runs / c.key) if save_runs else None) for c in todo]
        computed = _stream(
            table,
            cells,
            done,
            tasks,
            skipped,
            workers=workers,
            scheduler=scheduler,
            progress=progress,
        )
    rows = {c.key: done[c.key] for c in cells if c.key in done}
    return SweepResult(folder, cells, rows, computed, skipped, time.perf_counter() - start)


def _log_orphans(table: ResultsTable, done: Mapping[str, Any], cells: Sequence[Cell]) -> None:
    mine = {c.key for c in cells}
    orphans = [k for k in done if k not in mine]
    if orphans:
        logger.info(
            "%d rows of %s belong to no cell of this spec; kept, not reported",
            len(orphans),
            table.path,
        )


def _stream(
    table: ResultsTable,
    cells: Sequence[Cell],
    done: dict[str, Any],
    tasks: Sequence[Task],
    skipped: int,
    *,
    workers: int | None,
    scheduler: str | None,
    progress: Callable[[Mapping[str, Any], int, int], None] | None,
) -> int:
    """Run the tasks, appending each row as it comes; return how many were run.

    ``done`` (key -> row) gains every finished row; results.csv is rewritten at most
    every :data:`CSV_REFRESH_SECONDS` and once at the end, Ctrl-C or not.
    """
    finished = skipped
    last_csv = 0.0
    computed = 0
    try:
        for outcome in run_cells(tasks, workers=workers, scheduler=scheduler):
            row = outcome.row
            table.append(row)
            done[row["key"]] = row
            computed += 1
            finished += 1
            now = time.perf_counter()
            if now - last_csv >= CSV_REFRESH_SECONDS:
                table.write_csv(cells, done)
                last_csv = now
            if progress is not None:
                progress(row, finished, len(cells))
    finally:
        table.write_csv(cells, done)
    return computed
