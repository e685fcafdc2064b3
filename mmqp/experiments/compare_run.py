"""Running the comparison matrix: each cell's row, the savings against the paper's law, notes.

:func:`run_compare` runs the cells of :func:`mmqp.experiments.compare_plan.compare_plan`
on the cell runner (:func:`mmqp.experiments.runner.run_cells`: local processes or
a Dask cluster), each worker saving its Run in ``<out>/runs/<cell id>/``, and
returns a :class:`CompareResult`: one :class:`CompareRow` per cell with its
**saving** (E_ref − E)/E_ref against the reference cell (``pinv``) of the same
path and speed law, the versions, the machine and remarks on the pinv/QP agreement.
The saving is computed in every meter scope (:mod:`mmqp.energy.scopes`); ``saving`` is the
headline scope's (:data:`mmqp.energy.scopes.HEADLINE_SCOPE`).

:func:`annotate` adds who saves energy (:mod:`~mmqp.experiments.compare_savings`): each
row's saving against its path's paper-law cell and best constant-speed pinv cell, the
fairness flags, the breakdown of both savings by group of meter terms and, with bounds
(:mod:`~mmqp.experiments.compare_bounds`), the ratio to its path's lower bound.
"""

from __future__ import annotations

import os
import time
from collections.abc import Callable, Mapping, Sequence
from dataclasses import dataclass, field, replace
from pathlib import Path as FilePath
from types import MappingProxyType
from typing import Any, NamedTuple

from ..energy.scopes import BUS, HEADLINE_SCOPE, SCOPES
from ..errors import ConfigError
from ..files.provenance import machine, versions
from ..scenario import Scenario
from .cell_warnings import warning_lines
from .compare_bounds import Bound, bound_ratios, match_bound
from .compare_plan import REFERENCE_VARIANT, CompareCell
from .compare_savings import (
    baselines_of,
    fairness_flags,
    relative_savings,
    saving_breakdown,
)
from .runner import Task, run_cells, workers_label

__all__ = [
    "RUNS_FOLDER",
    "CompareResult",
    "CompareRow",
    "MirrorPair",
    "annotate",
    "drive_actuators",
    "mirror_pairs",
    "row_of",
    "run_compare",
    "savings_of",
    "warning_summary",
]

_EMPTY: Mapping[str, Any] = MappingProxyType({})

#: Folder of the cells' Runs inside the output folder.
RUNS_FOLDER = "runs"


@dataclass(frozen=True)
class CompareRow:
    """The outcome of one cell.

    Attributes:
        cell: The cell.
        status: ``completed`` or ``failed``.
        error: The error message of a failed cell, or None.
        summary: The Run's summary (``RunSummary.to_dict()``), or None.
        metrics: :func:`mmqp.experiments.sweep.metrics_of` of the summary (empty if None).
        saving: (E_ref − E)/E_ref against the reference cell of the same path and law,
            in the headline scope (:data:`mmqp.energy.scopes.HEADLINE_SCOPE`), or None (no
            energy, or no reference).
        run_dir: Folder of the saved Run, or None.
        wall_time: Wall time of the cell on its worker [s].
        savings: Scope of :data:`mmqp.energy.scopes.SCOPES` → the same saving in that scope
            (None where ``saving`` is None).
        vs_paper: Scope → (E_paper − E)/E_paper against the path's paper-law cell
            (None where unknown; empty before :func:`annotate`).
        vs_constant: Scope → the same against the path's best constant-speed pinv cell.
        breakdown: Baseline (``paper``, ``constant``) → group of
            :data:`~mmqp.experiments.compare_savings.SAVING_GROUPS` → its share of the
            bus saving against that baseline (the shares add up to the saving).
        fairness: Fairness flags against the paper law's errors: () fair, None unknown.
        bound_ratio: Scope → energy per metre over the path's bound's (empty without
            bounds; None in a scope without a bound).
        warnings: The cell's warnings counted by kind (``logger``, first ``message``,
            ``count``; :mod:`~mmqp.experiments.cell_warnings`).
    """

    cell: CompareCell
    status: str
    error: str | None
    summary: Mapping[str, Any] | None
    metrics: Mapping[str, Any]
    saving: float | None
    run_dir: str | None
    wall_time: float
    savings: Mapping[str, float | None] = field(default_factory=lambda: _EMPTY)
    vs_paper: Mapping[str, float | None] = field(default_factory=lambda: _EMPTY)
    vs_constant: Mapping[str, float | None] = field(default_factory=lambda: _EMPTY)
    breakdown: Mapping[str, Mapping[str, float]] = field(default_factory=lambda: _EMPTY)
    fairness: tuple[str, ...] | None = None
    bound_ratio: Mapping[str, float | None] = field(default_factory=lambda: _EMPTY)
    warnings: tuple[Mapping[str, Any], ...] = ()

    def scope_energy(self, scope: str) -> float | None:
        """Return the cell's energy in one scope [J] (None if not metered)."""
        energy = (self.summary or {}).get("energy") or {}
        value = (energy.get("scopes") or {}).get(scope)
        return None if value is None else float(value)

    def value(self, key: str) -> Any:
        """Return metric ``key`` (None if missing)."""
        return self.metrics.get(key)


@dataclass(frozen=True)
class CompareResult:
    """The matrix's rows and how they were run.

    Attributes:
        rows: One per cell, in plan order.
        folder: Output folder.
        settings: Robot, distance, paths, laws, variants and the base scenario.
        versions: Package versions.
        machine: CPU count, processor, platform.
        workers: Worker processes used (or the scheduler's address).
        wall_time: Wall time of running the matrix [s].
        notes: Remarks (pinv/QP agreement, failures, baselines, bounds).
        baselines: Path → baseline (``paper``, ``constant``) → its cell id, or None.
        bounds: The lower bounds given (``--bounds``), or ().
    """

    rows: tuple[CompareRow, ...]
    folder: FilePath
    settings: Mapping[str, Any]
    versions: Mapping[str, str]
    machine: Mapping[str, Any]
    workers: str
    wall_time: float
    notes: tuple[str, ...]
    baselines: Mapping[str, Mapping[str, str | None]] = field(default_factory=lambda: _EMPTY)
    bounds: tuple[Bound, ...] = ()

    @property
    def failed(self) -> tuple[CompareRow, ...]:
        """Rows whose cell failed."""
        return tuple(r for r in self.rows if r.status != "completed")


def savings_of(rows: Sequence[CompareRow]) -> list[CompareRow]:
    """Return the rows with their savings in every scope against their reference cells."""
    reference: dict[tuple[str, str], CompareRow] = {}
    for row in rows:
        if row.cell.variant == REFERENCE_VARIANT and row.status == "completed":
            reference[(row.cell.path, row.cell.speed_law)] = row
    out = []
    for row in rows:
        ref = reference.get((row.cell.path, row.cell.speed_law))
        savings: dict[str, float | None] = dict.fromkeys(SCOPES)
        if ref is not None and row.status == "completed":
            for scope in SCOPES:
                e_ref, energy = ref.scope_energy(scope), row.scope_energy(scope)
                if e_ref and energy is not None:
                    savings[scope] = (e_ref - energy) / e_ref
        out.append(replace(row, saving=savings[HEADLINE_SCOPE], savings=MappingProxyType(savings)))
    return out


def drive_actuators(robot: str) -> frozenset[str]:
    """Return the names of the robot's actuators with a drive role (none without a table)."""
    from ..actuators.table import DRIVE_ROLES, load_actuator_table
    from ..robot.spec import robot_spec

    spec = robot_spec(robot)
    if spec.actuator_table is None:
        return frozenset()
    table = load_actuator_table(spec.actuator_table)
    return frozenset(a.name for a in table.actuators if a.role in DRIVE_ROLES)


def _breakdowns(
    row: CompareRow, bases: Mapping[str, Any], drives: frozenset[str]
) -> dict[str, Mapping[str, float]]:
    energy = (row.summary or {}).get("energy")
    out: dict[str, Mapping[str, float]] = {}
    for basis, base in bases.items():
        theirs = (base.summary or {}).get("energy") if base is not None else None
        if energy and theirs and base is not row and row.status == "completed":
            out[basis] = MappingProxyType(saving_breakdown(energy, theirs, drives))
    return out


def annotate(
    rows: Sequence[CompareRow], bounds: Sequence[Bound] = (), drives: frozenset[str] = frozenset()
) -> tuple[list[CompareRow], dict[str, dict[str, str | None]], list[str]]:
    """Add the savings against the baselines, fairness, breakdowns and bound ratios.

    Args:
        rows: The matrix's rows (with their savings against pinv, :func:`savings_of`).
        bounds: Lower bounds (:func:`mmqp.experiments.compare_bounds.load_bounds`).
        drives: Drive actuators' names (:func:`drive_actuators`).

    Returns:
        (the rows, path → baseline → cell id or None, notes on missing baselines and
        unused bounds).
    """
    baselines = baselines_of(rows)
    notes: list[str] = []
    ids: dict[str, dict[str, str | None]] = {}
    for path, base in baselines.items():
        ids[path] = {b: (r.cell.id if r is not None else None) for b, r in base._asdict().items()}
        for basis, row in base._asdict().items():
            if row is None:
                notes.append(f"path {path}: no {basis} baseline cell, no saving against it")
    matched: dict[str, tuple[Bound | None, str | None]] = {}
    out = []
    for row in rows:
        base = baselines[row.cell.path]
        sc = row.cell.scenario
        if bounds and row.cell.path not in matched:
            distance = sc.distance if sc.distance is not None else 0.0  # cells always have one
            matched[row.cell.path] = match_bound(bounds, row.cell.path, sc.v_max, distance)
        bound = matched.get(row.cell.path, (None, None))[0]
        scopes = {s: row.scope_energy(s) for s in SCOPES}
        ratio = bound_ratios(scopes, row.value("distance"), bound) if bounds else _EMPTY
        row = replace(
            row,
            vs_paper=MappingProxyType(relative_savings(row, base.paper)),
            vs_constant=MappingProxyType(relative_savings(row, base.constant)),
            breakdown=MappingProxyType(_breakdowns(row, base._asdict(), drives)),
            fairness=fairness_flags(row, base.paper),
            bound_ratio=MappingProxyType(dict(ratio)),
        )
        out.append(row)
        below = row.bound_ratio.get(BUS)
        if below is not None and below < 1.0:
            notes.append(
                f"cell {row.cell.id} uses {100 * (1 - below):.2f} % less bus energy per metre "
                "than its path's lower bound: check the bound's solver tolerance and model"
            )
    for path, (bound, why) in matched.items():
        if why is not None:
            notes.append(why)
        elif bound is None:
            notes.append(f"path {path}: no bound at this v_max in --bounds, no ratio")
    return out, ids, notes


class MirrorPair(NamedTuple):
    """The paper's law (``pinv``) against its QP mirror (``qp``) on one path and law.

    Attributes:
        path: The path.
        law: The speed law.
        difference: |E_qp − E_pinv| / |E_pinv| [-].
        active: Ticks where a bound limited either cell's command (pinv's + qp's).
    """

    path: str
    law: str
    difference: float
    active: int


def mirror_pairs(rows: Sequence[CompareRow]) -> list[MirrorPair]:
    """Return every path and law with completed, metered ``pinv`` and ``qp`` cells, in order."""
    by_cell = {(r.cell.path, r.cell.speed_law, r.cell.variant): r for r in rows}
    out = []
    for (path, law, variant), row in by_cell.items():
        if variant != "qp":
            continue
        ref = by_cell.get((path, law, REFERENCE_VARIANT))
        if ref is None or ref.status != "completed" or row.status != "completed":
            continue
        e_ref, e_qp = ref.value("energy"), row.value("energy")
        if e_ref is None or e_qp is None:
            continue
        active = (ref.value("saturated_ticks") or 0) + (row.value("saturated_ticks") or 0)
        out.append(MirrorPair(path, law, abs(e_qp - e_ref) / abs(e_ref), int(active)))
    return out


def _notes(rows: Sequence[CompareRow]) -> tuple[str, ...]:
    notes = []
    pairs = mirror_pairs(rows)
    diffs = [(f"{p.path}/{p.law}", p.difference, p.active) for p in pairs if not p.active]
    bounded = [(f"{p.path}/{p.law}", p.difference, p.active) for p in pairs if p.active]
    if diffs:
        worst = max(d[1] for d in diffs)
        notes.append(
            f"pinv vs QP mirror with no active bound ({len(diffs)} path/law pairs): largest "
            f"relative energy difference {worst:.2e}"
        )
    for name, rel, active in bounded:
        notes.append(
            f"pinv vs QP mirror on {name}: a bound was active in {active} ticks; relative "
            f"energy difference {rel:.2e} (the two handle bounds differently)"
        )
    for row in rows:
        if row.status != "completed":
            notes.append(f"cell {row.cell.id} failed: {row.error}")
        elif row.value("status_run") not in (None, "completed"):
            notes.append(f"cell {row.cell.id} ended with status {row.value('status_run')}")
    return tuple(notes)


def warning_summary(rows: Sequence[CompareRow]) -> list[str]:
    """Return the cells' warnings, one line per cell and kind, with the slack counters."""
    cells = []
    for row in rows:
        if not row.warnings:
            continue
        slack, peak = row.value("slack_ticks"), row.value("max_slack")
        fallback = row.value("fallback_ticks")
        counters = []
        if fallback:
            counters.append(f"fallback ticks {fallback}")
        if slack is not None and peak:
            counters.append(f"slack ticks {slack}, max slack {peak:.2g} m/s")
        cells.append((row.cell.id, row.warnings, ", ".join(counters)))
    return warning_lines(cells)


def row_of(cell: CompareCell, row: Mapping[str, Any]) -> CompareRow:
    """The CompareRow of a runner row (its savings are set later, by :func:`savings_of`)."""
    return CompareRow(
        cell=cell,
        status=row["status"],
        error=row["error"],
        summary=row["summary"],
        metrics=row["metrics"] or {},
        saving=None,
        run_dir=row["run"],
        wall_time=float(row["wall_time"]),
        warnings=tuple(row.get("warnings") or ()),
    )


def _settings(cells: Sequence[CompareCell]) -> dict[str, Any]:
    first = cells[0].scenario if cells else Scenario()
    return {
        "robot": first.robot,
        "distance": first.distance,
        "paths": list(dict.fromkeys(c.path for c in cells)),
        "speed_laws": list(dict.fromkeys(c.speed_law for c in cells)),
        "variants": list(dict.fromkeys(c.variant for c in cells)),
        "base": first.to_dict(),
    }


def run_compare(
    cells: Sequence[CompareCell],
    folder: str | os.PathLike[str],
    *,
    workers: int | None = None,
    scheduler: str | None = None,
    progress: Callable[[CompareRow, int, int], None] | None = None,
    bounds: Sequence[Bound] = (),
) -> CompareResult:
    """Run the cells in parallel, saving each Run in ``folder/runs/<cell id>/``.

    Args:
        cells: From :func:`mmqp.experiments.compare_plan.compare_plan`.
        folder: Output folder.
        workers: Local worker processes (default: one per CPU, at most one per cell).
        scheduler: Dask scheduler address, or None for local processes.
        progress: Called after each finished cell with (row, done, total), in this
            process while the other cells run (the figures are drawn there).
        bounds: Lower bounds of the paths, for the bound ratios (:func:`annotate`).

    Raises:
        SweepError: A worker was lost or the scheduler cannot be reached.
        KeyboardInterrupt: Ctrl-C (finished Runs are on disk).
    """
    folder = FilePath(folder)
    ids = [c.id for c in cells]
    if len(set(ids)) != len(ids):
        raise ConfigError("two cells share an id; give each path, law and variant once")
    tasks = [Task(c.scenario.to_dict(), str(folder / RUNS_FOLDER / c.id)) for c in cells]
    start = time.perf_counter()
    done: dict[str, CompareRow] = {}
    for outcome in run_cells(tasks, workers=workers, scheduler=scheduler):
        result = row_of(cells[outcome.index], outcome.row)
        done[result.cell.id] = result
        if progress is not None:
            progress(result, len(done), len(cells))
    wall = time.perf_counter() - start
    rows = savings_of([done[c.id] for c in cells])
    drives = drive_actuators(cells[0].scenario.robot) if cells else frozenset()
    rows, baselines, notes = annotate(rows, bounds, drives)
    return CompareResult(
        rows=tuple(rows),
        folder=folder,
        settings=_settings(cells),
        versions=versions(),
        machine=machine().record(),
        workers=workers_label(workers, scheduler, len(cells)),
        wall_time=wall,
        notes=(*_notes(rows), *notes),
        baselines=MappingProxyType(baselines),
        bounds=tuple(bounds),
    )
