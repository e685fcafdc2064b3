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

:func:`run_compare` runs the cells in parallel (:func:`mmqp.experiments.sweep.execute`:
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
"""

from __future__ import annotations

import csv
import io
import logging
import math
import os
import platform
import time
from collections.abc import Callable, Mapping, Sequence
from dataclasses import dataclass
from pathlib import Path as FilePath
from typing import Any

import numpy as np

from ..errors import ConfigError, MmqpError
from ..io import atomic_write, load_run, write_json
from ..run import Run
from ..scenario import Scenario
from .sweep import cell_key, execute, versions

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
    "write_compare",
]

logger = logging.getLogger(__name__)

#: Identifies compare.json files.
COMPARE_FORMAT = "mmqp-compare"

#: Bound families of every cell of the matrix.
MATRIX_LIMITS = ("velocity", "position")


@dataclass(frozen=True)
class Variant:
    """One resolver row of the matrix.

    Attributes:
        name: Short name (``pinv``, ``qp``, ``qp-platform``, ``qp-energy``).
        label: What it is, for tables.
        resolver: Scenario ``resolver``.
        weights: Scenario ``weights``.
    """

    name: str
    label: str
    resolver: str
    weights: str


#: The resolver variants, the reference first.
VARIANTS = (
    Variant("pinv", "pseudo-inverse, eq. (11)", "pinv", "identity"),
    Variant("qp", "QP mirror", "qp", "identity"),
    Variant("qp-platform", "QP, platform-weighted", "qp", "platform"),
    Variant("qp-energy", "QP, energy-weighted", "qp", "energy"),
)

#: Names of the variants.
VARIANT_NAMES = tuple(v.name for v in VARIANTS)

#: The variant every saving is measured against.
REFERENCE_VARIANT = "pinv"

#: Speed laws of the matrix.
SPEED_LAWS = ("constant", "roc")

#: Paths of the matrix.
PATHS = ("ellipse", "flower", "chair", "sine")

#: Paths of the quick subset.
QUICK_PATHS = ("ellipse", "sine")

#: Distance every cell runs along its path [m] (the open sine path is 33.25 m long).
DEFAULT_DISTANCE = 30.0

#: Distance of the quick subset [m].
QUICK_DISTANCE = 4.0

#: Moving-average window of the power plot [s].
POWER_SMOOTHING = 1.0

#: Distance an open path must extend past the target, so the run stops on distance [m].
OPEN_PATH_MARGIN = 0.5


@dataclass(frozen=True)
class CompareCell:
    """One cell of the matrix.

    Attributes:
        id: ``<path>-<speed law>-<variant>``; also the Run's folder name.
        path: Path preset (or file).
        speed_law: Speed law.
        variant: Variant name.
        scenario: The full scenario.
    """

    id: str
    path: str
    speed_law: str
    variant: str
    scenario: Scenario

    @property
    def key(self) -> str:
        """The scenario's stable hash (:func:`mmqp.experiments.sweep.cell_key`)."""
        return cell_key(self.scenario)


def _variant(name: str) -> Variant:
    for variant in VARIANTS:
        if variant.name == name:
            return variant
    raise ConfigError(f"unknown resolver variant {name!r}; choose from {', '.join(VARIANT_NAMES)}")


def _choose(kind: str, names: Sequence[str], accepted: Sequence[str] | None) -> tuple[str, ...]:
    names = tuple(names)
    if not names:
        raise ConfigError(f"no {kind} given; accepted: {', '.join(accepted or ())}")
    if accepted is not None:
        for name in names:
            if name not in accepted:
                raise ConfigError(f"unknown {kind} {name!r}; choose from {', '.join(accepted)}")
    if len(set(names)) != len(names):
        raise ConfigError(f"{kind} {', '.join(names)} names one twice; give each once")
    return names


def compare_plan(
    base: Scenario | None = None,
    *,
    paths: Sequence[str] | None = None,
    speed_laws: Sequence[str] = SPEED_LAWS,
    variants: Sequence[str] = VARIANT_NAMES,
    distance: float | None = None,
    quick: bool = False,
) -> tuple[CompareCell, ...]:
    """Return the cells of the matrix (paths outermost, then speed laws, then variants).

    Args:
        base: Scenario every cell starts from (default: the embedded defaults).
        paths: Path presets or files (default :data:`PATHS`, or :data:`QUICK_PATHS`).
        speed_laws: Speed laws.
        variants: Variant names (:data:`VARIANT_NAMES`).
        distance: Distance of every cell [m] (default :data:`DEFAULT_DISTANCE`, or
            :data:`QUICK_DISTANCE` with ``quick``).
        quick: The compact subset.

    Raises:
        ConfigError: An unknown name, or an open path shorter than the distance.
    """
    from ..presets import load_path
    from ..speed import SPEED_LAW_NAMES

    base = base if base is not None else Scenario()
    paths = _choose("path", paths if paths is not None else (QUICK_PATHS if quick else PATHS), None)
    speed_laws = _choose("speed law", speed_laws, SPEED_LAW_NAMES)
    chosen = [_variant(v) for v in _choose("resolver variant", variants, VARIANT_NAMES)]
    if distance is None:
        distance = QUICK_DISTANCE if quick else DEFAULT_DISTANCE
    for path in paths:
        loaded = load_path(path)
        longest = loaded.length - OPEN_PATH_MARGIN
        if not loaded.closed and distance > longest:
            raise ConfigError(
                f"path {path!r} is open and {loaded.length:.2f} m long, so its cells cannot all "
                f"run {distance:g} m; choose a distance <= {longest:.2f} m or leave the path out"
            )
    cells = []
    for path in paths:
        for law in speed_laws:
            for variant in chosen:
                scenario = base.replace(
                    path=path,
                    speed_law=law,
                    resolver=variant.resolver,
                    weights=variant.weights,
                    limits=MATRIX_LIMITS,
                    distance=float(distance),
                    duration=None,
                )
                name = FilePath(path).stem if os.sep in path or "." in path else path
                cells.append(
                    CompareCell(f"{name}-{law}-{variant.name}", path, law, variant.name, scenario)
                )
    return tuple(cells)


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
            or None (no energy, or no reference).
        run_dir: Folder of the saved Run, or None.
        wall_time: Wall time of the cell on its worker [s].
    """

    cell: CompareCell
    status: str
    error: str | None
    summary: Mapping[str, Any] | None
    metrics: Mapping[str, Any]
    saving: float | None
    run_dir: str | None
    wall_time: float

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
        notes: Remarks (pinv/QP agreement, failures).
    """

    rows: tuple[CompareRow, ...]
    folder: FilePath
    settings: Mapping[str, Any]
    versions: Mapping[str, str]
    machine: Mapping[str, Any]
    workers: str
    wall_time: float
    notes: tuple[str, ...]

    @property
    def failed(self) -> tuple[CompareRow, ...]:
        """Rows whose cell failed."""
        return tuple(r for r in self.rows if r.status != "completed")


def _machine() -> dict[str, Any]:
    return {
        "cpu_count": os.cpu_count(),
        "processor": platform.processor() or platform.machine(),
        "platform": platform.platform(),
    }


def _savings(rows: Sequence[CompareRow]) -> list[CompareRow]:
    reference: dict[tuple[str, str], float] = {}
    for row in rows:
        energy = row.value("energy")
        if row.cell.variant == REFERENCE_VARIANT and row.status == "completed" and energy:
            reference[(row.cell.path, row.cell.speed_law)] = float(energy)
    out = []
    for row in rows:
        ref = reference.get((row.cell.path, row.cell.speed_law))
        energy = row.value("energy")
        saving = None
        if ref and energy is not None and row.status == "completed":
            saving = (ref - float(energy)) / ref
        out.append(
            CompareRow(
                row.cell,
                row.status,
                row.error,
                row.summary,
                row.metrics,
                saving,
                row.run_dir,
                row.wall_time,
            )
        )
    return out


def _notes(rows: Sequence[CompareRow]) -> tuple[str, ...]:
    notes = []
    by_cell = {(r.cell.path, r.cell.speed_law, r.cell.variant): r for r in rows}
    diffs = []
    bounded = []
    for (path, law, variant), row in by_cell.items():
        if variant != "qp":
            continue
        ref = by_cell.get((path, law, REFERENCE_VARIANT))
        if ref is None or ref.status != "completed" or row.status != "completed":
            continue
        e_ref, e_qp = ref.value("energy"), row.value("energy")
        if e_ref is None or e_qp is None:
            continue
        rel = abs(e_qp - e_ref) / abs(e_ref)
        active = (ref.value("saturated_ticks") or 0) + (row.value("saturated_ticks") or 0)
        (bounded if active else diffs).append((f"{path}/{law}", rel, active))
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


def run_compare(
    cells: Sequence[CompareCell],
    folder: str | os.PathLike[str],
    *,
    workers: int | None = None,
    scheduler: str | None = None,
    progress: Callable[[CompareRow, int, int], None] | None = None,
) -> CompareResult:
    """Run the cells in parallel, saving each Run in ``folder/runs/<cell id>/``.

    Args:
        cells: From :func:`compare_plan`.
        folder: Output folder.
        workers: Local worker processes (default: one per CPU, at most one per cell).
        scheduler: Dask scheduler address, or None for local processes.
        progress: Called after each finished cell with (row, done, total).

    Raises:
        SweepError: A worker was lost or the scheduler cannot be reached.
        KeyboardInterrupt: Ctrl-C (finished Runs are on disk).
    """
    folder = FilePath(folder)
    ids = [c.id for c in cells]
    if len(set(ids)) != len(ids):
        raise ConfigError("two cells share an id; give each path, law and variant once")
    by_key = {c.key: c for c in cells}
    tasks = [(c.scenario.to_dict(), str(folder / "runs" / c.id)) for c in cells]
    start = time.perf_counter()
    done: dict[str, CompareRow] = {}
    for row in execute(tasks, workers=workers, scheduler=scheduler):
        cell = by_key[row["key"]]
        result = CompareRow(
            cell=cell,
            status=row["status"],
            error=row["error"],
            summary=row["summary"],
            metrics=row["metrics"] or {},
            saving=None,
            run_dir=row["run"],
            wall_time=float(row["wall_time"]),
        )
        done[cell.id] = result
        if progress is not None:
            progress(result, len(done), len(cells))
    wall = time.perf_counter() - start
    rows = _savings([done[c.id] for c in cells])
    count = workers if workers is not None else min(os.cpu_count() or 1, len(cells))
    first = cells[0].scenario if cells else Scenario()
    settings = {
        "robot": first.robot,
        "distance": first.distance,
        "paths": list(dict.fromkeys(c.path for c in cells)),
        "speed_laws": list(dict.fromkeys(c.speed_law for c in cells)),
        "variants": list(dict.fromkeys(c.variant for c in cells)),
        "base": first.to_dict(),
    }
    return CompareResult(
        rows=tuple(rows),
        folder=folder,
        settings=settings,
        versions=versions(),
        machine=_machine(),
        workers=scheduler if scheduler is not None else f"{count} local processes",
        wall_time=wall,
        notes=_notes(rows),
    )


# --------------------------------------------------------------------------- tables

_COLUMNS = (
    # (header, metric key, scale, format)
    ("E [J]", "energy", 1.0, "{:.1f}"),
    ("J/m", "energy_per_metre", 1.0, "{:.2f}"),
    ("saving", "saving", 100.0, "{:+.2f}%"),
    ("Q [A·s]", "charge", 1.0, "{:.2f}"),
    ("T [s]", "duration", 1.0, "{:.1f}"),
    ("RMS [mm]", "rms_error", 1e3, "{:.3f}"),
    ("max [mm]", "max_error", 1e3, "{:.3f}"),
    ("plat [m]", "platform_distance", 1.0, "{:.2f}"),
    ("arm [rad]", "arm_joint_travel", 1.0, "{:.2f}"),
    ("lim n", "limit_violations", 1.0, "{:.0f}"),
    ("lim worst", "worst_limit_violation", 1.0, "{:.2g}"),
    ("vel n", "velocity_violations", 1.0, "{:.0f}"),
    ("slack n", "slack_ticks", 1.0, "{:.0f}"),
    ("slack max", "max_slack", 1.0, "{:.2g}"),
    ("solve med [µs]", "solve_time_median", 1e6, "{:.1f}"),
    ("p99 [µs]", "solve_time_p99", 1e6, "{:.1f}"),
)


def _cell_text(row: CompareRow, key: str, scale: float, fmt: str) -> str:
    value = row.saving if key == "saving" else row.value(key)
    if value is None or (isinstance(value, float) and not math.isfinite(value)):
        return "-"
    return fmt.format(value * scale)


def _table_rows(result: CompareResult) -> tuple[list[str], list[list[str]]]:
    header = ["path", "law", "resolver", *(c[0] for c in _COLUMNS)]
    body = []
    for row in result.rows:
        cells = [row.cell.path, row.cell.speed_law, row.cell.variant]
        if row.status != "completed" and not row.metrics:
            cells += ["failed"] + ["-"] * (len(_COLUMNS) - 1)
        else:
            cells += [_cell_text(row, key, scale, fmt) for _, key, scale, fmt in _COLUMNS]
        body.append(cells)
    return header, body


def format_compare_table(result: CompareResult) -> str:
    """Return the matrix as an aligned text table, one block per path and speed law."""
    header, body = _table_rows(result)
    widths = [max(len(r[i]) for r in [header, *body]) for i in range(len(header))]

    def line(cells: Sequence[str]) -> str:
        return "  ".join(
            c.ljust(w) if i < 3 else c.rjust(w)
            for i, (c, w) in enumerate(zip(cells, widths, strict=True))
        ).rstrip()

    first = result.rows[0].cell.scenario if result.rows else Scenario()
    title = (
        f"mmqp compare: {first.robot} robot, {first.plant} plant, {len(result.rows)} cells to "
        f"{first.distance:g} m each, v_max {first.v_max:g} m/s; saving against "
        f"{REFERENCE_VARIANT} on the same path and law"
    )
    rule = "-" * len(line(header))
    out = [title, rule, line(header), rule]
    previous = None
    for row, cells in zip(result.rows, body, strict=True):
        group = (row.cell.path, row.cell.speed_law)
        if previous is not None and group != previous:
            out.append("")
        previous = group
        out.append(line(cells))
    out.append(rule)
    out.append(f"wall time {result.wall_time:.1f} s on {result.workers}")
    out += result.notes
    return "\n".join(out)


_CSV_FIELDS = (
    # (column, metric key or attribute)
    ("distance_m", "distance"),
    ("energy_J", "energy"),
    ("energy_per_metre_J_per_m", "energy_per_metre"),
    ("saving_vs_pinv", "saving"),
    ("charge_A_s", "charge"),
    ("duration_s", "duration"),
    ("rms_error_m", "rms_error"),
    ("max_error_m", "max_error"),
    ("platform_distance_m", "platform_distance"),
    ("arm_joint_travel_rad", "arm_joint_travel"),
    ("limit_violations", "limit_violations"),
    ("worst_limit_violation", "worst_limit_violation"),
    ("velocity_violations", "velocity_violations"),
    ("saturated_ticks", "saturated_ticks"),
    ("slack_ticks", "slack_ticks"),
    ("max_slack_m_per_s", "max_slack"),
    ("solve_time_median_s", "solve_time_median"),
    ("solve_time_p99_s", "solve_time_p99"),
    ("mean_power_W", "mean_power"),
    ("peak_power_W", "peak_power"),
    ("energy_regen_bound_J", "energy_regen_bound"),
    ("ticks", "ticks"),
)


def _csv_text(value: Any) -> str:
    if value is None:
        return ""
    if isinstance(value, float):
        return repr(value)
    return str(value)


def _compare_csv(result: CompareResult) -> str:
    buffer = io.StringIO()
    writer = csv.writer(buffer, lineterminator="\n")
    writer.writerow(
        [
            "id",
            "path",
            "speed_law",
            "variant",
            "resolver",
            "weights",
            "limits",
            "robot",
            "plant",
            "key",
            "status",
            *(c for c, _ in _CSV_FIELDS),
            "wall_time_s",
            "run",
            "error",
        ]
    )
    for row in result.rows:
        sc = row.cell.scenario
        values = [row.saving if key == "saving" else row.value(key) for _, key in _CSV_FIELDS]
        run = os.path.relpath(row.run_dir, result.folder) if row.run_dir else ""
        writer.writerow(
            [
                row.cell.id,
                row.cell.path,
                row.cell.speed_law,
                row.cell.variant,
                sc.resolver,
                sc.weights,
                "+".join(sc.limits),
                sc.robot,
                sc.plant,
                row.cell.key,
                row.status,
                *(_csv_text(v) for v in values),
                _csv_text(row.wall_time),
                run,
                row.error or "",
            ]
        )
    return buffer.getvalue()


def _compare_json(result: CompareResult) -> dict[str, Any]:
    return {
        "format": COMPARE_FORMAT,
        "version": 1,
        "settings": dict(result.settings),
        "versions": dict(result.versions),
        "machine": dict(result.machine),
        "workers": result.workers,
        "wall_time_s": result.wall_time,
        "notes": list(result.notes),
        "cells": [
            {
                "id": row.cell.id,
                "path": row.cell.path,
                "speed_law": row.cell.speed_law,
                "variant": row.cell.variant,
                "label": _variant(row.cell.variant).label,
                "key": row.cell.key,
                "status": row.status,
                "error": row.error,
                "saving": row.saving,
                "run": os.path.relpath(row.run_dir, result.folder) if row.run_dir else None,
                "wall_time_s": row.wall_time,
                "metrics": dict(row.metrics),
                "scenario": row.cell.scenario.to_dict(),
                "summary": row.summary,
            }
            for row in result.rows
        ],
    }


# --------------------------------------------------------------------------- figures


def pyplot() -> Any:
    """Return matplotlib.pyplot on the Agg backend (raises with an install hint)."""
    try:
        import matplotlib

        matplotlib.use("Agg")
        import matplotlib.pyplot as plt
    except ImportError as exc:  # pragma: no cover - depends on the environment
        raise MmqpError(
            "drawing figures needs matplotlib; install it with `pip install mmqp[plot]`"
        ) from exc
    return plt


def figure_png(fig: Any) -> bytes:
    """Render a matplotlib figure to PNG bytes and close it."""
    from ..plots import DPI

    plt = pyplot()
    buffer = io.BytesIO()
    fig.savefig(buffer, format="png", dpi=DPI, bbox_inches="tight")
    plt.close(fig)
    return buffer.getvalue()


_COLORS = {
    "pinv": "tab:blue",
    "qp": "tab:orange",
    "qp-platform": "tab:green",
    "qp-energy": "tab:red",
}


def _groups(result: CompareResult) -> list[tuple[str, str]]:
    return list(dict.fromkeys((r.cell.path, r.cell.speed_law) for r in result.rows))


def _variants(result: CompareResult) -> list[str]:
    return list(dict.fromkeys(r.cell.variant for r in result.rows))


def plot_energy(result: CompareResult) -> bytes:
    """Bars of energy per cell [J] and of the saving against ``pinv`` [%]; PNG bytes."""
    plt = pyplot()
    groups, variants = _groups(result), _variants(result)
    cells = {(r.cell.path, r.cell.speed_law, r.cell.variant): r for r in result.rows}
    width = 0.8 / len(variants)
    x = np.arange(len(groups))
    fig, (ax_e, ax_s) = plt.subplots(2, 1, figsize=(max(7.0, 1.3 * len(groups)), 7), sharex=True)
    for i, variant in enumerate(variants):
        energy = [cells.get((*g, variant)) for g in groups]
        e = [r.value("energy") if r and r.value("energy") is not None else np.nan for r in energy]
        s = [100 * r.saving if r and r.saving is not None else np.nan for r in energy]
        offset = (i - (len(variants) - 1) / 2) * width
        color = _COLORS.get(variant)
        ax_e.bar(x + offset, e, width, label=variant, color=color)
        ax_s.bar(x + offset, s, width, label=variant, color=color)
    ax_e.set_ylabel("energy [J]")
    ax_e.set_title("energy per cell")
    ax_s.set_ylabel(f"saving vs {REFERENCE_VARIANT} [%]")
    ax_s.axhline(0.0, color="k", lw=0.6)
    ax_s.set_xticks(x, [f"{p}\n{law}" for p, law in groups])
    for ax in (ax_e, ax_s):
        ax.grid(axis="y", alpha=0.3)
        ax.legend(fontsize=8, ncol=len(variants))
    fig.tight_layout()
    return figure_png(fig)


def _grid(result: CompareResult) -> tuple[Any, Any, list[str], list[str]]:
    plt = pyplot()
    paths = list(dict.fromkeys(r.cell.path for r in result.rows))
    laws = list(dict.fromkeys(r.cell.speed_law for r in result.rows))
    fig, axes = plt.subplots(
        len(paths), len(laws), figsize=(5.5 * len(laws), 2.6 * len(paths)), squeeze=False
    )
    return fig, axes, paths, laws


def _smooth(values: np.ndarray, window: int) -> np.ndarray:
    if window <= 1 or values.size < window:
        return values
    kernel = np.ones(window)
    counts = np.convolve(np.ones_like(values), kernel, mode="same")  # shorter at the ends
    return np.convolve(values, kernel, mode="same") / counts


def plot_power(result: CompareResult, runs: Mapping[str, Run]) -> bytes:
    """Bus power over time [W] (moving average of POWER_SMOOTHING), per path and law; PNG."""
    fig, axes, paths, laws = _grid(result)
    for row in result.rows:
        run = runs.get(row.cell.id)
        if run is None or "bus_power" not in run.arrays:
            continue
        ax = axes[paths.index(row.cell.path), laws.index(row.cell.speed_law)]
        window = max(1, round(POWER_SMOOTHING / float(row.cell.scenario.T0)))
        ax.plot(
            run["t"],
            _smooth(run["bus_power"], window),
            lw=0.8,
            label=row.cell.variant,
            color=_COLORS.get(row.cell.variant),
        )
    _label_panels(axes, paths, laws, "time [s]", "bus power [W]")
    fig.tight_layout()
    return figure_png(fig)


def _label_panels(axes: Any, paths: list[str], laws: list[str], xlabel: str, ylabel: str) -> None:
    """Title, label, grid and legend every (path, law) panel of a figure grid."""
    for i, path in enumerate(paths):
        for j, law in enumerate(laws):
            ax = axes[i, j]
            ax.set_title(f"{path}, {law} law", fontsize=9)
            ax.set_xlabel(xlabel)
            ax.set_ylabel(ylabel)
            ax.grid(alpha=0.3)
            ax.legend(fontsize=7, loc="upper right")


def plot_error(result: CompareResult, runs: Mapping[str, Run]) -> bytes:
    """Tracking error |h_d − h| [mm] along the path (s_d [m]), per path and law; PNG."""
    fig, axes, paths, laws = _grid(result)
    for row in result.rows:
        run = runs.get(row.cell.id)
        if run is None:
            continue
        ax = axes[paths.index(row.cell.path), laws.index(row.cell.speed_law)]
        err = np.linalg.norm(run["h_d"] - run["h"], axis=1) * 1e3
        ax.plot(
            run["s_d"], err, lw=0.7, label=row.cell.variant, color=_COLORS.get(row.cell.variant)
        )
    _label_panels(axes, paths, laws, "progress along the path [m]", "error [mm]")
    fig.tight_layout()
    return figure_png(fig)


def plot_breakdown(result: CompareResult, by: str) -> bytes:
    """Stacked bars of each cell's energy [J] by actuator (``by="actuator"``) or by term; PNG."""
    if by not in ("actuator", "term"):
        raise ConfigError(f"by = {by!r} is not accepted; choose actuator or term")
    plt = pyplot()
    rows = [r for r in result.rows if r.summary and r.summary.get("energy")]
    key = "by_actuator" if by == "actuator" else "by_term"
    parts: list[str] = []
    for row in rows:
        for name in row.summary["energy"][key]:
            if name not in parts:
                parts.append(name)
    if by == "actuator":
        parts.append("electronics")
    fig, ax = plt.subplots(figsize=(9, 0.3 * max(len(rows), 4) + 1.5))
    y = np.arange(len(rows))
    left = np.zeros(len(rows))
    cmap = plt.get_cmap("tab20")
    for k, part in enumerate(parts):
        values = []
        for row in rows:
            energy = row.summary["energy"]
            if by == "actuator" and part == "electronics":
                values.append(energy["by_term"].get("electronics") or 0.0)
            else:
                values.append(energy[key].get(part) or 0.0)
        values = np.asarray(values, dtype=float)
        ax.barh(y, values, left=left, label=part, color=cmap(k % 20))
        left += np.where(values > 0, values, 0.0)
    ax.set_yticks(y, [r.cell.id for r in rows], fontsize=7)
    ax.invert_yaxis()
    ax.set_xlabel("energy [J]")
    ax.set_title(f"energy by {by}")
    ax.grid(axis="x", alpha=0.3)
    ax.legend(fontsize=7, ncol=4, loc="lower center", bbox_to_anchor=(0.5, 1.04))
    fig.tight_layout()
    return figure_png(fig)


# --------------------------------------------------------------------------- writing


def write_compare(result: CompareResult, *, plots: bool = True) -> dict[str, FilePath]:
    """Write the table (txt, CSV, JSON), the PNGs (with ``plots``) and report.html.

    Returns:
        File name -> path of every file written (the Runs are already in ``runs/``).
    """
    from ..report_html import Figure, Section, Table, write_report

    folder = result.folder
    files: dict[str, FilePath] = {}
    text = format_compare_table(result)
    with atomic_write(folder / "compare.txt") as f:
        f.write(text + "\n")
    files["compare.txt"] = folder / "compare.txt"
    with atomic_write(folder / "compare.csv") as f:
        f.write(_compare_csv(result))
    files["compare.csv"] = folder / "compare.csv"
    write_json(folder / "compare.json", _compare_json(result))
    files["compare.json"] = folder / "compare.json"
    figures: list[Figure] = []
    metered = any(r.value("energy") is not None for r in result.rows)
    if plots:
        runs = {}
        for row in result.rows:
            if row.run_dir and os.path.isfile(os.path.join(row.run_dir, "run.npz")):
                runs[row.cell.id] = load_run(row.run_dir)
        pngs: list[tuple[str, str, bytes]] = []
        if metered:
            pngs.append(
                (
                    "energy.png",
                    "Energy per cell and saving against the paper's law",
                    plot_energy(result),
                )
            )
            pngs.append(
                (
                    "power.png",
                    f"Bus power ({POWER_SMOOTHING:g} s moving average)",
                    plot_power(result, runs),
                )
            )
        pngs.append(("error.png", "Tracking error along the path", plot_error(result, runs)))
        if metered:
            pngs.append(
                ("breakdown_actuator.png", "Energy by actuator", plot_breakdown(result, "actuator"))
            )
            pngs.append(("breakdown_term.png", "Energy by term", plot_breakdown(result, "term")))
        for name, caption, png in pngs:
            path = folder / "plots" / name
            with atomic_write(path, "wb") as f:
                f.write(png)
            files[f"plots/{name}"] = path
            figures.append(Figure(caption, png))
    header, body = _table_rows(result)
    first = result.rows[0].cell.scenario if result.rows else Scenario()
    intro = (
        f"{len(result.rows)} cells: resolver variants {', '.join(result.settings['variants'])} × "
        f"speed laws {', '.join(result.settings['speed_laws'])} × paths "
        f"{', '.join(result.settings['paths'])}, each to {first.distance:g} m on the "
        f"{first.robot} robot ({first.plant} plant). Saving = (E_pinv − E)/E_pinv on the same "
        f"path and law. Wall time {result.wall_time:.1f} s on {result.workers}."
    )
    sections = [
        Section(
            "The matrix",
            text=intro + "\n\n" + "\n\n".join(result.notes),
            tables=(Table(header, body),),
        ),
    ]
    if figures:
        sections.append(Section("Figures", figures=tuple(figures)))
    sections.append(
        Section(
            "Cells",
            text="Each cell's scenario (the Runs are in runs/<cell id>/ for the viewer).",
            details=tuple((row.cell.id, _scenario_text(row.cell.scenario)) for row in result.rows),
        )
    )
    meta = {**result.versions, **{f"machine {k}": v for k, v in result.machine.items()}}
    write_report(folder / "report.html", "mmqp compare", sections, meta=meta)
    files["report.html"] = folder / "report.html"
    return files


def _scenario_text(scenario: Scenario) -> str:
    return "\n".join(f"{k} = {v!r}" for k, v in scenario.to_dict().items())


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
