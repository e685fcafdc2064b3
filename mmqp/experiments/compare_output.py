"""Writing the comparison matrix out: the verdict, text tables, CSV, JSON, figures, report.

:func:`write_compare` writes the files the module docstring of
:mod:`mmqp.experiments.compare` lists into the result's folder; :func:`format_compare_table`
is the text of the terminal (``narrow``) and of ``compare.txt`` (``wide``), the verdict
(:mod:`~mmqp.experiments.compare_verdict`) first.
"""

from __future__ import annotations

import math
import os
from collections.abc import Mapping, Sequence
from pathlib import Path as FilePath
from typing import Any

from ..checks import one_of, reject
from ..energy.scopes import BUS, HEADLINE_SCOPE, SCOPES, scope_label
from ..errors import ConfigError
from ..files.atomic import atomic_write, write_json
from ..results.report_html import Figure, Section, Table, write_report
from ..scenario import Scenario
from .compare_drawing import PNG, draw_all
from .compare_plan import variant
from .compare_report import MARK_CLASSES, header_groups
from .compare_run import CompareResult, CompareRow
from .compare_savings import (
    BASELINE_LABELS,
    BASELINES,
    FAIR_MAX_RATIO,
    FAIR_RMS_RATIO,
    GROUP_LABELS,
    SAVING_GROUPS,
)
from .compare_verdict import MARK_LEGEND, format_verdict, row_marks, verdict_document
from .tabular import csv_text, text_table

__all__ = [
    "BOUND_COLUMN",
    "BOUND_CSV_FIELDS",
    "COMPARE_FORMAT",
    "COMPARE_VERSION",
    "CSV_FIELDS",
    "NARROW_COLUMNS",
    "NO_INTERVALS",
    "TABLE_COLUMNS",
    "TABLE_LAYOUTS",
    "breakdown_rows",
    "compare_csv",
    "compare_document",
    "format_breakdown",
    "format_compare_table",
    "write_compare",
]

#: Identifies compare.json files.
COMPARE_FORMAT = "mmqp-compare"

#: Version of the compare.json layout (2: the baselines, fairness, breakdown, bounds;
#: 3: the verdict).
COMPARE_VERSION = 3

#: What the table says when no interval was computed.
NO_INTERVALS = (
    "intervals: none computed (--uncertainty N or --uncertainty-quick samples the "
    "estimated constants and gives each headline saving its 5-95 % interval)"
)

#: Columns of the text table: (header, metric key, scale, format). ``paper``: the saving
#: against the path's paper-law cell, ``const``: against its best constant-speed pinv
#: cell, each in the bus scope then the other scopes beside; ``pinv``: against the pinv
#: cell of the same path and law (bus).
TABLE_COLUMNS = (
    ("E [J]", "energy", 1.0, "{:.1f}"),
    ("J/m", "energy_per_metre", 1.0, "{:.2f}"),
    ("paper bus", "paper:bus", 100.0, "{:+.2f}%"),
    ("servos", "paper:servos", 100.0, "{:+.2f}%"),
    ("motion", "paper:motion", 100.0, "{:+.2f}%"),
    ("readings", "paper:servo-readings", 100.0, "{:+.2f}%"),
    ("const bus", "constant:bus", 100.0, "{:+.2f}%"),
    ("servos", "constant:servos", 100.0, "{:+.2f}%"),
    ("motion", "constant:motion", 100.0, "{:+.2f}%"),
    ("readings", "constant:servo-readings", 100.0, "{:+.2f}%"),
    ("pinv bus", "saving", 100.0, "{:+.2f}%"),
    ("fair", "fair", 1.0, "{}"),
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

#: Columns of the terminal's default table (``--table narrow``): what a reader compares.
NARROW_COLUMNS = (
    ("E [J]", "energy", 1.0, "{:.1f}"),
    ("J/m", "energy_per_metre", 1.0, "{:.2f}"),
    ("vs paper", "paper:bus", 100.0, "{:+.2f}%"),
    ("fair", "fair:short", 1.0, "{}"),
    ("RMS [mm]", "rms_error", 1e3, "{:.3f}"),
    ("max [mm]", "max_error", 1e3, "{:.3f}"),
    ("T [s]", "duration", 1.0, "{:.1f}"),
)

#: Table layouts of :func:`format_compare_table`: the terminal's default, every column.
TABLE_LAYOUTS = ("narrow", "wide")

#: The bound's column of the text table, after ``J/m`` (with bounds only).
BOUND_COLUMN = ("E/bound", "bound:bus", 1.0, "{:.3f}")

#: Leading columns of the text table (mark, path, law, resolver), aligned left.
_LABEL_COLUMNS = 4

#: Metric columns of compare.csv: (column, metric key or ``saving``).
CSV_FIELDS = (
    ("distance_m", "distance"),
    ("energy_J", "energy"),
    ("energy_per_metre_J_per_m", "energy_per_metre"),
    *(
        (f"saving_{scope.replace('-', '_')}_vs_{column}", f"{basis}:{scope}")
        for basis, column in (("paper", "paper_law"), ("constant", "best_constant"))
        for scope in SCOPES
    ),
    ("fair", "fair"),
    *(
        (f"saving_vs_{column}_{group}", f"group:{basis}:{group}")
        for basis, column in (("paper", "paper_law"), ("constant", "best_constant"))
        for group in SAVING_GROUPS
    ),
    ("saving_vs_pinv", "saving"),
    ("saving_servos_vs_pinv", "saving:servos"),
    ("saving_motion_vs_pinv", "saving:motion"),
    ("saving_servo_readings_vs_pinv", "saving:servo-readings"),
    ("energy_servos_J", "scope:servos"),
    ("energy_motion_J", "scope:motion"),
    ("energy_servo_readings_J", "scope:servo-readings"),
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

#: compare.csv's bound columns (with bounds only): energy per metre over the bound's.
BOUND_CSV_FIELDS = tuple(
    (f"energy_{scope.replace('-', '_')}_over_bound", f"bound:{scope}") for scope in SCOPES
)

#: Columns of compare.csv before and after the metrics.
_CSV_HEAD = (
    "id", "path", "speed_law", "variant", "resolver", "weights", "limits", "robot", "plant",
    "key", "status",
)  # fmt: skip
_CSV_TAIL = ("wall_time_s", "run", "error")


# --------------------------------------------------------------------------- the text table


def _metric(row: CompareRow, key: str) -> Any:
    """A metric, or one of the keys the tables add (see the cases)."""
    kind, _, scope = key.partition(":")
    if key == "saving":
        return row.saving
    if key in ("fair", "fair:short"):
        if row.fairness is None:
            return None
        if key == "fair":
            return "; ".join(row.fairness) or "ok"
        return ", ".join(f.removesuffix(" paper") for f in row.fairness) or "yes"
    if kind == "group":
        basis, _, group = scope.partition(":")
        return (row.breakdown.get(basis) or {}).get(group)
    mappings = {
        "saving": row.savings,
        "paper": row.vs_paper,
        "constant": row.vs_constant,
        "bound": row.bound_ratio,
    }
    if kind in mappings and scope:
        return mappings[kind].get(scope)
    if kind == "scope" and scope:
        return row.scope_energy(scope)
    return row.value(key)


def _cell_text(row: CompareRow, key: str, scale: float, fmt: str) -> str:
    value = _metric(row, key)
    if value is None or (isinstance(value, float) and not math.isfinite(value)):
        return "-"
    return fmt.format(value * scale if isinstance(value, (int, float)) else value)


_Column = tuple[str, str, float, str]


def _columns(result: CompareResult, layout: str = "wide") -> tuple[_Column, ...]:
    columns = TABLE_COLUMNS if layout == "wide" else NARROW_COLUMNS
    if not result.bounds:
        return columns
    return (*columns[:2], BOUND_COLUMN, *columns[2:])


def _table_rows(result: CompareResult, layout: str = "wide") -> tuple[list[str], list[list[str]]]:
    columns = _columns(result, layout)
    marks = row_marks(result)
    header = ["", "path", "law", "resolver", *(c[0] for c in columns)]
    body = []
    for row in result.rows:
        cells = [marks.get(row.cell.id, ""), row.cell.path, row.cell.speed_law, row.cell.variant]
        if row.status != "completed" and not row.metrics:
            cells += ["failed"] + ["-"] * (len(columns) - 1)
        else:
            cells += [_cell_text(row, key, scale, fmt) for _, key, scale, fmt in columns]
        body.append(cells)
    return header, body


def breakdown_rows(result: CompareResult) -> tuple[list[str], list[list[str]]]:
    """Return (header, rows): each cell's bus saving against the paper's law by group."""
    header = ["path", "law", "resolver", "saving", *SAVING_GROUPS, "sum"]
    body = []
    for row in result.rows:
        shares = row.breakdown.get("paper")
        if not shares:
            continue
        total = sum(shares.values())
        body.append(
            [
                row.cell.path,
                row.cell.speed_law,
                row.cell.variant,
                _percent(row.vs_paper.get(BUS)),
                *(_percent(shares[g]) for g in SAVING_GROUPS),
                _percent(total),
            ]
        )
    return header, body


def _percent(value: float | None) -> str:
    return "-" if value is None else f"{100 * value:+.2f}%"


def _first(result: CompareResult) -> Scenario:
    return result.rows[0].cell.scenario if result.rows else Scenario()


def _baseline_lines(result: CompareResult) -> list[str]:
    lines = []
    for basis in BASELINES:
        cells = [f"{ids.get(basis) or '-'}" for ids in result.baselines.values()]
        lines.append(f"{basis}: {BASELINE_LABELS[basis]}: {', '.join(cells)}")
    return lines


def _short_baselines(result: CompareResult) -> list[str]:
    cells = {b: [ids.get(b) or "-" for ids in result.baselines.values()] for b in BASELINES}
    return [
        f"paper-law cells (=): {', '.join(cells['paper'])}",
        f"best constant-speed pinv cells: {', '.join(cells['constant'])}",
    ]


def _title(result: CompareResult) -> str:
    first = _first(result)
    title = (
        f"mmqp compare: {first.robot} robot, {first.plant} plant, {len(result.rows)} cells to "
        f"{first.distance:g} m each, v_max {first.v_max:g} m/s. Savings (E_base − E)/E_base, "
        f"headline scope {scope_label(HEADLINE_SCOPE)}, then servos, motion, readings: the "
        "same saving in those scopes (docs/energy.md). paper: against the path's paper-law "
        "cell; const: against its best constant-speed pinv cell; pinv bus: against pinv on "
        f"the same path and law. fair: RMS error ≤ {FAIR_RMS_RATIO:g}× and max error ≤ "
        f"{FAIR_MAX_RATIO:g}× the paper law's (else which is over)"
    )
    if result.bounds:
        title += "; E/bound: bus energy per metre over the path's lower bound's"
    if any(row.value("actuators") == "estimated" for row in result.rows):
        title += "; energies from ESTIMATED actuators (docs/own-robot.md)"
    return title


def format_breakdown(result: CompareResult) -> str:
    """Return the breakdown table: where each bus saving against the paper's law comes from."""
    header, body = breakdown_rows(result)
    if not body:
        return "breakdown: no saving against the paper's law to break down"
    lines = text_table([header, *body], left=3)
    title = (
        "where the bus saving against the paper's law comes from: each group's "
        "(E_paper,g − E_g)/E_paper, adding up to the saving (sum)"
    )
    legend = [f"  {g}: {GROUP_LABELS[g]}" for g in SAVING_GROUPS]
    return "\n".join([title, *legend, *lines])


def _short_title(result: CompareResult) -> str:
    first = _first(result)
    return (
        f"the matrix: {first.robot} robot, {first.plant} plant, {len(result.rows)} cells to "
        f"{first.distance:g} m, v_max {first.v_max:g} m/s (every column: --table wide)"
    )


def format_compare_table(
    result: CompareResult,
    intervals: str | None = None,
    *,
    layout: str = "wide",
    bands: Mapping[str, tuple[float, float]] | None = None,
) -> str:
    """Return the verdict, then the matrix as an aligned table, one block per path and law.

    Args:
        result: The matrix.
        intervals: The intervals' text (:mod:`~mmqp.experiments.uncertainty_output`), or
            None: the table then says that no interval was computed.
        layout: ``wide`` (every column, with the breakdown: compare.txt) or ``narrow``
            (:data:`NARROW_COLUMNS`, within 120 columns: the terminal's default).
        bands: Cell id → the 5–95 % interval of its saving against the paper's law, for
            the verdict (:func:`~mmqp.experiments.uncertainty_output.paper_bands`).
    """
    if layout not in TABLE_LAYOUTS:
        raise reject("table layout", layout, one_of(TABLE_LAYOUTS), error=ConfigError)
    header, body = _table_rows(result, layout)
    head, *lines = text_table([header, *body], left=_LABEL_COLUMNS)
    rule = "-" * len(head)
    title = _title(result) if layout == "wide" else _short_title(result)
    out = [format_verdict(result, bands), "", title, rule, head, rule]
    previous = None
    for row, line in zip(result.rows, lines, strict=True):
        group = (row.cell.path, row.cell.speed_law)
        if previous is not None and group != previous:
            out.append("")
        previous = group
        out.append(line)
    out.append(rule)
    out.append(MARK_LEGEND)
    out.append(f"wall time {result.wall_time:.1f} s on {result.workers}")
    out += _baseline_lines(result) if layout == "wide" else _short_baselines(result)
    out += result.notes
    if layout == "wide":
        out += ["", format_breakdown(result)]
    out.append("")
    out.append(intervals if intervals is not None else NO_INTERVALS)
    return "\n".join(out)


# --------------------------------------------------------------------------- CSV and JSON


def _run_link(row: CompareRow, result: CompareResult) -> str | None:
    return os.path.relpath(row.run_dir, result.folder) if row.run_dir else None


def compare_csv(result: CompareResult) -> str:
    """Return compare.csv: one line per cell, full-precision numbers, SI units in the names."""
    fields = (*CSV_FIELDS, *BOUND_CSV_FIELDS) if result.bounds else CSV_FIELDS
    lines = []
    for row in result.rows:
        sc = row.cell.scenario
        cell = row.cell
        values = [_metric(row, key) for _, key in fields]
        lines.append(
            [
                cell.id,
                cell.path,
                cell.speed_law,
                cell.variant,
                sc.resolver,
                sc.weights,
                "+".join(sc.limits),
                sc.robot,
                sc.plant,
                cell.key,
                row.status,
                *values,
                row.wall_time,
                _run_link(row, result) or "",
                row.error or "",
            ]
        )
    return csv_text([*_CSV_HEAD, *(c for c, _ in fields), *_CSV_TAIL], lines)


def compare_document(
    result: CompareResult, bands: Mapping[str, tuple[float, float]] | None = None
) -> dict[str, Any]:
    """Return compare.json's content: the verdict, settings, versions, notes and every cell.

    ``bands``: the verdict's intervals (:func:`format_compare_table`).
    """
    return {
        "format": COMPARE_FORMAT,
        "version": COMPARE_VERSION,
        "verdict": verdict_document(result, bands),
        "settings": dict(result.settings),
        "versions": dict(result.versions),
        "machine": dict(result.machine),
        "workers": result.workers,
        "wall_time_s": result.wall_time,
        "notes": list(result.notes),
        "baselines": {
            "definitions": dict(BASELINE_LABELS),
            "cells": {path: dict(ids) for path, ids in result.baselines.items()},
        },
        "fairness": {"rms_ratio": FAIR_RMS_RATIO, "max_ratio": FAIR_MAX_RATIO},
        "breakdown_groups": dict(GROUP_LABELS),
        "bounds": [
            {
                "path": b.path,
                "distance": b.distance,
                "v_max": b.v_max,
                "scopes": dict(b.scopes),
                "run": str(b.folder),
            }
            for b in result.bounds
        ],
        "cells": [
            {
                "id": row.cell.id,
                "path": row.cell.path,
                "speed_law": row.cell.speed_law,
                "variant": row.cell.variant,
                "label": variant(row.cell.variant).label,
                "key": row.cell.key,
                "status": row.status,
                "error": row.error,
                "saving": row.saving,
                "saving_scope": HEADLINE_SCOPE,
                "savings": dict(row.savings),
                "savings_vs_paper_law": dict(row.vs_paper),
                "savings_vs_best_constant": dict(row.vs_constant),
                "breakdown": {b: dict(g) for b, g in row.breakdown.items()},
                "fairness_flags": None if row.fairness is None else list(row.fairness),
                "energy_over_bound": dict(row.bound_ratio) if result.bounds else None,
                "run": _run_link(row, result),
                "wall_time_s": row.wall_time,
                "metrics": dict(row.metrics),
                "scenario": row.cell.scenario.to_dict(),
                "summary": row.summary,
            }
            for row in result.rows
        ],
    }


# --------------------------------------------------------------------------- writing


def _scenario_text(scenario: Scenario) -> str:
    return "\n".join(f"{k} = {v!r}" for k, v in scenario.to_dict().items())


def _sections(
    result: CompareResult,
    figures: list[Figure],
    bands: Mapping[str, tuple[float, float]] | None = None,
    tradeoffs: Sequence[Figure] = (),
) -> list[Section]:
    header, body = _table_rows(result)
    fair = header.index("fair")
    for row, cells in zip(result.rows, body, strict=True):  # "RMS 1.59×": no wrapping
        cells[fair] = _cell_text(row, "fair:short", 1.0, "{}") if cells[fair] != "-" else "-"
    first = _first(result)
    settings = result.settings
    intro = (
        f"{len(result.rows)} cells: resolver variants {', '.join(settings['variants'])} × "
        f"speed laws {', '.join(settings['speed_laws'])} × paths "
        f"{', '.join(settings['paths'])}, each to {first.distance:g} m on the "
        f"{first.robot} robot ({first.plant} plant). {_title(result)}. Wall time "
        f"{result.wall_time:.1f} s on {result.workers}."
    )
    b_header, b_body = breakdown_rows(result)
    breakdown = format_breakdown(result).splitlines()
    details = "details: the matrix and the figures below; every Run in runs/<cell id>/"
    marks = row_marks(result)
    classes = [MARK_CLASSES.get(marks.get(row.cell.id, ""), "") for row in result.rows]
    groups = header_groups(_LABEL_COLUMNS, [key for _, key, _, _ in _columns(result)])
    table = Table(header, body, groups=groups, row_classes=classes, scroll=True)
    trade_off = [Section("Energy against tracking error", figures=tuple(tradeoffs))]
    trade_off = trade_off if tradeoffs else []
    sections = [
        Section("Verdict", preformatted=format_verdict(result, bands, details)),
        *trade_off,
        Section("The matrix", text=MARK_LEGEND.replace("\n", "\n\n"), tables=(table,)),
        Section(
            "How the matrix was run, its baselines, notes",
            text="\n\n".join([intro, *_baseline_lines(result), *result.notes]),
        ),
        Section(
            "Where the savings come from",
            text="\n\n".join(breakdown[: 1 + len(SAVING_GROUPS)]) if b_body else breakdown[0],
            tables=(Table(b_header, b_body),) if b_body else (),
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
    return sections


def _meta(result: CompareResult) -> Mapping[str, Any]:
    return {**result.versions, **{f"machine {k}": v for k, v in result.machine.items()}}


def write_compare(
    result: CompareResult,
    *,
    plots: bool = True,
    extra: Sequence[Section] = (),
    figures: Sequence[PNG] | None = None,
    intervals: str | None = None,
    bands: Mapping[str, tuple[float, float]] | None = None,
) -> dict[str, FilePath]:
    """Write the table (txt, CSV, JSON), the PNGs (with ``plots``) and report.html.

    ``extra`` sections (e.g. the uncertainty's) go into report.html after the matrix.
    ``figures`` are the PNGs drawn while the matrix ran
    (:class:`~mmqp.experiments.compare_drawing.FigureDrawer`); None draws them now.
    ``intervals`` is the intervals' text for compare.txt (None: none computed), ``bands``
    the verdict's intervals (:func:`format_compare_table`).

    Returns:
        File name -> path of every file written (the Runs are already in ``runs/``).
    """
    folder = result.folder
    files: dict[str, FilePath] = {}
    with atomic_write(folder / "compare.txt") as f:
        f.write(format_compare_table(result, intervals, bands=bands) + "\n")
    files["compare.txt"] = folder / "compare.txt"
    with atomic_write(folder / "compare.csv") as f:
        f.write(compare_csv(result))
    files["compare.csv"] = folder / "compare.csv"
    write_json(folder / "compare.json", compare_document(result, bands))
    files["compare.json"] = folder / "compare.json"
    if plots and figures is None:
        figures = draw_all(result)
    pngs = figures if plots and figures is not None else ()
    figures_out: list[Figure] = []
    tradeoffs: list[Figure] = []  # the report's first figures, after the verdict
    for name, caption, png in pngs:
        path = folder / "plots" / name
        with atomic_write(path, "wb") as f:
            f.write(png)
        files[f"plots/{name}"] = path
        (tradeoffs if name.startswith("tradeoff-") else figures_out).append(Figure(caption, png))
    sections = _sections(result, figures_out, bands, tradeoffs)
    write_report(
        folder / "report.html", "mmqp compare", [*sections[:-1], *extra, sections[-1]],
        meta=_meta(result),
    )  # fmt: skip
    files["report.html"] = folder / "report.html"
    return files
