"""Running cells: a list of scenarios on this process, local workers or a Dask cluster.

Every experiment runs its scenarios (cells) here: ``mmqp paper`` in this process,
``mmqp compare`` and ``mmqp sweep`` on local worker processes or a Dask cluster.

* A :class:`Task` is one cell: its scenario (``Scenario.to_dict()``, or the
  Scenario) and the folder to save its Run in, or None.
* :func:`run_cell` is the worker function: it simulates one scenario and returns
  its **row**, a JSON-ready dict (key, scenario, status, error, metrics, summary,
  run folder, wall time, host, pid, versions, and its warnings counted by kind:
  :mod:`~mmqp.experiments.cell_warnings`). A cell that fails with an mmqp
  error (an unreachable path, a QP failure) is a finished cell with status
  ``failed``; anything else (a bug, a lost worker) is not, and propagates.
* :func:`run_cells` runs tasks and yields a :class:`CellOutcome` per finished
  cell, in completion order: on one worker in this process (in order, with
  progress callbacks and, with ``keep_runs``, the Run itself), on a
  ``ProcessPoolExecutor`` with the ``spawn`` start method (each worker with one
  BLAS thread, :data:`WORKER_ENVIRONMENT`), or on the Dask scheduler at an
  address (``pip install mmqp[sweep]``; the address is checked first,
  :func:`check_scheduler_address`). Each local worker ends within about a second
  of this process's death, SIGKILL included (:mod:`mmqp.experiments.lifeline`),
  so no orphan goes on computing cells whose results nobody records. With a run
  folder the worker saves the Run itself, so on a cluster the folder must be on
  a shared file system.

Ctrl-C raises KeyboardInterrupt out of the iterator; the cells already yielded
(and their saved Runs) are kept, the pending ones are cancelled. Scripts that run
local workers need the usual ``if __name__ == "__main__":`` guard (the ``spawn``
start method imports the main module in every worker).
"""

from __future__ import annotations

import concurrent.futures
import contextlib
import logging
import multiprocessing
import os
import socket
import time
from collections.abc import Callable, Iterator, Mapping, Sequence
from types import MappingProxyType
from typing import TYPE_CHECKING, Any, NamedTuple

from ..checks import check_integer, one_of, reject
from ..errors import ConfigError, MmqpError, SimulationError
from ..files.provenance import versions
from ..scenario import Scenario
from .cell_warnings import run_cause, tally_warnings
from .keys import cell_key
from .lifeline import watch_parent

if TYPE_CHECKING:
    from ..results.run import Run

__all__ = [
    "DASK_CONNECT_TIMEOUT",
    "ENERGY_METRICS",
    "METRIC_KEYS",
    "RESULTS_FORMAT",
    "SCHEDULER_SCHEMES",
    "WORKER_ENVIRONMENT",
    "CellOutcome",
    "SweepError",
    "Task",
    "check_scheduler_address",
    "execute",
    "local_workers",
    "metrics_of",
    "run_cell",
    "run_cells",
    "workers_label",
]

logger = logging.getLogger(__name__)

#: Identifies mmqp result rows (and the sweep files holding them).
RESULTS_FORMAT = "mmqp-sweep"

#: Row metrics: the summary's figures every table shows (energy ones None if not metered).
METRIC_KEYS = (
    "status_run", "ticks", "distance", "duration", "energy", "energy_per_metre", "charge",
    "mean_power", "peak_power", "energy_regen_bound", "rms_error", "max_error",
    "platform_distance", "arm_joint_travel", "limit_violations", "worst_limit_violation",
    "velocity_violations", "saturated_ticks", "slack_ticks", "max_slack", "fallback_ticks",
    "solve_time_median", "solve_time_p99",
)  # fmt: skip

#: The metrics taken from the energy meter's summary.
ENERGY_METRICS = (
    "energy", "energy_per_metre", "charge", "mean_power", "peak_power", "energy_regen_bound",
)  # fmt: skip

#: Environment of local worker processes (unless already set): one BLAS/OpenMP thread
#: each, since the pool supplies the parallelism (threaded BLAS on small matrices
#: over-subscribes the cores; measured: 3.4 s against 0.8 s to build one simulation).
WORKER_ENVIRONMENT = MappingProxyType(
    {"OMP_NUM_THREADS": "1", "OPENBLAS_NUM_THREADS": "1", "MKL_NUM_THREADS": "1"}
)

#: Seconds to wait for a Dask scheduler to answer.
DASK_CONNECT_TIMEOUT = 30.0

#: Address schemes of a Dask scheduler (``inproc`` needs no host and port).
SCHEDULER_SCHEMES = ("tcp", "tls", "ucx", "ws", "wss", "inproc")

_ADDRESS_ACCEPTED = (
    f"a Dask scheduler address scheme://host:port, scheme {one_of(SCHEDULER_SCHEMES)} "
    "and port 1-65535, e.g. tcp://127.0.0.1:8786"
)


def check_scheduler_address(address: Any, name: str = "scheduler") -> str:
    """Return a Dask scheduler address once its scheme, host and port are checked.

    Raises:
        ConfigError: Not ``scheme://host:port`` with a known scheme (one line, in the
            one wording), before anything connects.
    """
    if not isinstance(address, str):
        raise reject(name, address, _ADDRESS_ACCEPTED, error=ConfigError)
    scheme, sep, rest = address.partition("://")
    if not sep or scheme not in SCHEDULER_SCHEMES:
        raise reject(name, address, _ADDRESS_ACCEPTED, error=ConfigError)
    if scheme == "inproc":
        if not rest:
            raise reject(name, address, _ADDRESS_ACCEPTED, error=ConfigError)
        return address
    host, colon, port = rest.rpartition(":")
    host = host[1:-1] if host.startswith("[") and host.endswith("]") else host
    valid_host = bool(host) and not any(c in host for c in "/?#@ ")
    if not colon or not valid_host or not port.isdigit() or not 1 <= int(port) <= 65535:
        raise reject(name, address, _ADDRESS_ACCEPTED, error=ConfigError)
    return address


class SweepError(MmqpError):
    """Cells could not run: a busy folder, a lost worker, an unreachable scheduler."""


class Task(NamedTuple):
    """One cell to run.

    Attributes:
        scenario: The scenario (``Scenario.to_dict()``, or the Scenario itself).
        run_dir: Folder the worker saves the Run in, or None.
    """

    scenario: Mapping[str, Any] | Scenario
    run_dir: str | None = None


class CellOutcome(NamedTuple):
    """One finished cell.

    Attributes:
        index: Position of its task in the list given to :func:`run_cells`.
        row: Its row (:func:`run_cell`).
        run: The Run, when asked for with ``keep_runs`` (else None).
        error: The mmqp error a failed cell raised, when it ran in this process
            (else None; the row's ``error`` holds its message either way).
    """

    # The field shadows tuple.index, which mypy reports; the name is public API.
    index: int  # type: ignore[assignment]
    row: dict[str, Any]
    run: Run | None = None
    error: MmqpError | None = None


def metrics_of(summary: Mapping[str, Any]) -> dict[str, Any]:
    """Return the row metrics (:data:`METRIC_KEYS`) of a RunSummary dict.

    The energy figures come from the summary's ``energy`` (None when the run was not
    metered), the others from the summary itself; ``status_run`` is the Run's status.
    """
    energy = summary.get("energy") or {}
    out: dict[str, Any] = {"status_run": summary.get("status")}
    for key in METRIC_KEYS[1:]:
        out[key] = energy.get(key) if key in ENERGY_METRICS else summary.get(key)
    if energy.get("actuators") == "estimated":  # only then, so other rows keep their keys
        out["actuators"] = "estimated"
    return out


def _simulate(
    scenario: Mapping[str, Any] | Scenario, progress: Callable[[float], None] | None
) -> tuple[Run | None, MmqpError | None]:
    """Simulate; return the Run (None if none) and the mmqp error it raised (or None)."""
    from ..sim import simulate

    try:
        if not isinstance(scenario, Scenario):
            scenario = Scenario.from_dict(dict(scenario))
        return simulate(scenario, progress=progress), None
    except MmqpError as exc:
        return (exc.run if isinstance(exc, SimulationError) else None), exc


def _cell(
    scenario: Mapping[str, Any] | Scenario,
    run_dir: str | None,
    progress: Callable[[float], None] | None = None,
) -> tuple[dict[str, Any], Run | None, MmqpError | None]:
    """Run one cell; return its row, its Run (or None) and its mmqp error (or None)."""
    from ..results.io import save_run

    start = time.perf_counter()
    data = _plain(scenario)
    row: dict[str, Any] = {
        "format": RESULTS_FORMAT,
        "key": cell_key(data),
        "scenario": data,
        "status": "completed",
        "error": None,
        "metrics": None,
        "summary": None,
        "run": None,
    }
    with tally_warnings() as tally:
        run, error = _simulate(scenario if isinstance(scenario, Scenario) else data, progress)
    row["warnings"] = tally.records()
    if run is not None and row["warnings"]:
        cause = run_cause(run)
        for record in row["warnings"]:
            record["cause"] = cause
    if error is not None:
        row["status"] = "failed"
        row["error"] = f"{type(error).__name__}: {error}"
    if run is not None:
        summary = run.summary.to_dict()
        row["summary"] = summary
        row["metrics"] = metrics_of(summary)
        if run.summary.status == "interrupted":
            raise KeyboardInterrupt
        if run_dir is not None:
            save_run(run, run_dir)
            row["run"] = str(run_dir)
    row["wall_time"] = time.perf_counter() - start
    row["host"] = socket.gethostname()
    row["pid"] = os.getpid()
    row["versions"] = versions()
    return row, run, error


def run_cell(
    scenario: Mapping[str, Any] | Scenario,
    run_dir: str | None = None,
    *,
    progress: Callable[[float], None] | None = None,
) -> dict[str, Any]:
    """Simulate one scenario and return its result row (the worker function).

    Args:
        scenario: The scenario as a dict (``Scenario.to_dict()``) or a Scenario.
        run_dir: Folder to save the Run in (``mmqp.results.io.save_run``), or None.
        progress: Called now and then with the progress along the path [m].

    Returns:
        A JSON-ready row: ``format``, ``key``, ``scenario``, ``status``
        (``completed``, ``failed``), ``error`` (the message, or None), ``metrics``
        (:func:`metrics_of`), ``summary`` (the full RunSummary dict or None),
        ``run`` (run_dir or None), ``wall_time`` [s], ``host``, ``pid``,
        ``versions``, ``warnings`` (per kind: ``logger``, first ``message``, ``count``;
        :func:`~mmqp.experiments.cell_warnings.tally_warnings`).

    Raises:
        KeyboardInterrupt: The run was interrupted (Ctrl-C); the cell is not recorded.
        Exception: Anything that is not an :class:`~mmqp.errors.MmqpError` (a bug):
            the cell is then not recorded, and runs again on the next start.
    """
    return _cell(scenario, run_dir, progress)[0]


def _pool_cell(
    scenario: Mapping[str, Any], run_dir: str | None, keep_run: bool
) -> tuple[dict[str, Any], Run | None]:
    """The function a worker process runs: the row, and the Run if it is wanted back."""
    row, run, _ = _cell(scenario, run_dir)
    return row, run if keep_run else None


def local_workers(workers: int | None, cells: int) -> int:
    """Return how many local processes run ``cells`` cells (default: one per CPU, <= cells).

    Raises:
        ConfigError: ``workers`` is not an integer >= 1.
    """
    if workers is not None:
        check_integer("workers", workers, 1, error=ConfigError)
    count = workers if workers is not None else (os.cpu_count() or 1)
    return min(count, cells)


def workers_label(workers: int | None, scheduler: str | None, cells: int) -> str:
    """Say where cells run: the scheduler's address, or ``<n> local processes``."""
    if scheduler is not None:
        return scheduler
    count = workers if workers is not None else min(os.cpu_count() or 1, cells)
    return f"{count} local processes"


def run_cells(
    tasks: Sequence[Task | tuple[Mapping[str, Any], str | None]],
    *,
    workers: int | None = None,
    scheduler: str | None = None,
    keep_runs: bool = False,
    on_start: Callable[[int], None] | None = None,
    on_distance: Callable[[int, float], None] | None = None,
) -> Iterator[CellOutcome]:
    """Run cells and yield each as it finishes (in completion order).

    Args:
        tasks: The cells (:class:`Task`, or (scenario, run folder) pairs).
        workers: Local worker processes (default: one per CPU, at most one per task;
            1 runs the cells in this process, in order). Ignored with ``scheduler``.
        scheduler: Address of a Dask scheduler (``tcp://host:8786``), or None for
            local processes.
        keep_runs: Hand each cell's Run back in its outcome (from other processes
            it travels pickled).
        on_start: Called with a task's index when it starts (in this process only).
        on_distance: Called with a task's index and its progress along the path [m]
            now and then while it runs (in this process only).

    Raises:
        ConfigError: ``workers`` is not an integer >= 1, or ``scheduler`` is not an
            address (:func:`check_scheduler_address`).
        SweepError: The scheduler cannot be reached or a worker was lost.
        KeyboardInterrupt: Ctrl-C; pending cells are cancelled.
    """
    if scheduler is not None:
        check_scheduler_address(scheduler)
    cells = [Task(*task) for task in tasks]
    if not cells:
        return
    if scheduler is not None:
        yield from _run_dask(cells, scheduler, keep_runs)
        return
    count = local_workers(workers, len(cells))
    if count == 1:
        yield from _run_here(cells, keep_runs, on_start, on_distance)
        return
    yield from _run_pool(cells, count, keep_runs)


def execute(
    tasks: Sequence[Task | tuple[Mapping[str, Any], str | None]],
    *,
    workers: int | None = None,
    scheduler: str | None = None,
) -> Iterator[dict[str, Any]]:
    """Run cells and yield their rows as they finish (:func:`run_cells`, rows only)."""
    for outcome in run_cells(tasks, workers=workers, scheduler=scheduler):
        yield outcome.row


def _run_here(
    tasks: Sequence[Task],
    keep_runs: bool,
    on_start: Callable[[int], None] | None,
    on_distance: Callable[[int, float], None] | None,
) -> Iterator[CellOutcome]:
    for index, task in enumerate(tasks):
        if on_start is not None:
            on_start(index)
        progress = None
        if on_distance is not None:

            def progress(s: float, _index: int = index) -> None:
                on_distance(_index, s)

        row, run, error = _cell(task.scenario, task.run_dir, progress)
        yield CellOutcome(index, row, run if keep_runs else None, error)


def _run_pool(tasks: Sequence[Task], count: int, keep_runs: bool) -> Iterator[CellOutcome]:
    context = multiprocessing.get_context("spawn")
    pool = concurrent.futures.ProcessPoolExecutor(
        max_workers=count, mp_context=context, initializer=watch_parent, initargs=(os.getpid(),)
    )
    try:
        with _worker_environment():  # the workers start on the first submissions
            futures = {
                pool.submit(_pool_cell, _plain(t.scenario), t.run_dir, keep_runs): index
                for index, t in enumerate(tasks)
            }
        for future in concurrent.futures.as_completed(futures):
            try:
                row, run = future.result()
            except concurrent.futures.process.BrokenProcessPool as exc:
                raise SweepError(
                    f"a local worker process died ({exc}); the finished cells are kept, "
                    "start the sweep again to run the rest"
                ) from exc
            yield CellOutcome(futures[future], row, run)
    finally:
        pool.shutdown(wait=True, cancel_futures=True)


def _plain(scenario: Mapping[str, Any] | Scenario) -> dict[str, Any]:
    """The scenario as a dict (what travels to another process)."""
    return scenario.to_dict() if isinstance(scenario, Scenario) else dict(scenario)


@contextlib.contextmanager
def _worker_environment() -> Iterator[None]:
    """Set :data:`WORKER_ENVIRONMENT` (where unset) while worker processes are started."""
    added = [k for k in WORKER_ENVIRONMENT if k not in os.environ]
    for key in added:
        os.environ[key] = WORKER_ENVIRONMENT[key]
    try:
        yield
    finally:
        for key in added:
            os.environ.pop(key, None)


def _dask_client(scheduler: str) -> Any:
    try:
        from distributed import Client
    except ImportError as exc:  # pragma: no cover - depends on the environment
        raise SweepError(
            "running on a Dask cluster needs dask.distributed; install it with "
            "`pip install mmqp[sweep]`"
        ) from exc
    try:
        return Client(scheduler, timeout=DASK_CONNECT_TIMEOUT, set_as_default=False)
    except (OSError, TimeoutError, ValueError) as exc:
        reason = " ".join(str(exc).split()) or type(exc).__name__  # one line
        raise SweepError(
            f"cannot reach the Dask scheduler at {scheduler!r} within "
            f"{DASK_CONNECT_TIMEOUT:g} s ({reason}); give the address a running scheduler "
            "prints, e.g. tcp://127.0.0.1:8786"
        ) from exc


def _run_dask(tasks: Sequence[Task], scheduler: str, keep_runs: bool) -> Iterator[CellOutcome]:
    client = _dask_client(scheduler)
    from distributed import as_completed

    try:
        futures = {
            client.submit(_pool_cell, _plain(t.scenario), t.run_dir, keep_runs, pure=False): index
            for index, t in enumerate(tasks)
        }
        try:
            for future in as_completed(list(futures), loop=client.loop):
                yield CellOutcome(futures[future], *_dask_result(future))
        finally:
            client.cancel(list(futures))
    finally:
        client.close()


def _dask_result(future: Any) -> tuple[dict[str, Any], Run | None]:
    try:
        return future.result()
    except MmqpError:
        raise
    except Exception as exc:
        if type(exc).__name__ == "KilledWorker":
            raise SweepError(
                f"a Dask worker was lost while running a cell ({exc}); the finished "
                "cells are kept, start the sweep again to run the rest"
            ) from exc
        raise
