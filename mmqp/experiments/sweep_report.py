"""The report of a sweep folder: the best cells and the Pareto front of energy vs error.

:func:`sweep_report` reads a folder's manifest and results table;
:func:`write_sweep_report` writes, into the folder, the best cells by energy and by
RMS error and the Pareto front of energy against RMS error (both minimised) as a
table (``report.txt``, ``pareto.csv``), a PNG (``pareto.png``) and ``report.html``.
On the kinematic plant (no energy) the front is drawn against platform distance
instead.
"""

from __future__ import annotations

import math
import os
from collections.abc import Mapping, Sequence
from dataclasses import dataclass
from pathlib import Path as FilePath
from types import MappingProxyType
from typing import Any

from ..files.atomic import atomic_write
from ..files.provenance import versions
from ..results.plots import figure_png, label_panel, pyplot
from ..results.report_html import Figure, Section, Table, write_report
from .runner import METRIC_KEYS
from .sweep_spec import short_value
from .sweep_table import ResultsTable
from .tabular import text_table, write_csv

__all__ = [
    "REPORT_BEST",
    "UNITS",
    "SweepReport",
    "best_cells",
    "format_sweep_report",
    "pareto_front",
    "plot_pareto",
    "sweep_report",
    "write_sweep_report",
]

#: How many best cells the report lists per criterion.
REPORT_BEST = 5

#: Metric -> (name, scale to the unit, unit) of the report's columns.
UNITS = MappingProxyType(
    {
        "energy": ("energy", 1.0, "J"),
        "platform_distance": ("platform distance", 1.0, "m"),
        "rms_error": ("RMS error", 1e3, "mm"),
        "energy_per_metre": ("J/m", 1.0, "J/m"),
        "max_error": ("max error", 1e3, "mm"),
    }
)

#: Columns before the metrics in the report's tables (aligned left).
_LABEL_COLUMNS = 2


def pareto_front(
    rows: Sequence[Mapping[str, Any]], x: str = "energy", y: str = "rms_error"
) -> list[Mapping[str, Any]]:
    """Return the rows no other row beats in both metrics (both minimised), by rising x.

    Args:
        rows: Result rows (their ``metrics``); rows with a missing or non-finite x or
            y are left out.
        x: First metric key.
        y: Second metric key.
    """
    points = []
    for row in rows:
        metrics = row.get("metrics") or {}
        vx, vy = metrics.get(x), metrics.get(y)
        if vx is None or vy is None or not (math.isfinite(vx) and math.isfinite(vy)):
            continue
        points.append((float(vx), float(vy), row))
    points.sort(key=lambda p: (p[0], p[1]))
    front = []
    best_y = math.inf
    for _vx, vy, row in points:
        if vy < best_y:
            front.append(row)
            best_y = vy
    return front


def best_cells(
    rows: Sequence[Mapping[str, Any]], metric: str, count: int = REPORT_BEST
) -> list[Mapping[str, Any]]:
    """Return the ``count`` completed rows with the lowest ``metric``."""
    ok = [
        r
        for r in rows
        if r.get("status") == "completed"
        and (r.get("metrics") or {}).get(metric) is not None
        and math.isfinite((r.get("metrics") or {})[metric])
    ]
    return sorted(ok, key=lambda r: r["metrics"][metric])[:count]


@dataclass(frozen=True)
class SweepReport:
    """The summary of a sweep folder.

    Attributes:
        folder: The sweep folder.
        name: The sweep's name.
        cells: Number of cells in the spec.
        rows: Finished rows in spec order, each with ``index`` and ``label`` added.
        x: Metric on the Pareto front's x axis (``energy``, or ``platform_distance``
            when no cell was metered).
        y: Metric on its y axis (``rms_error``).
        front: The Pareto front (rows), by rising x.
        best: Metric -> its best rows.
    """

    folder: FilePath
    name: str
    cells: int
    rows: tuple[Mapping[str, Any], ...]
    x: str
    y: str
    front: tuple[Mapping[str, Any], ...]
    best: Mapping[str, tuple[Mapping[str, Any], ...]]


def sweep_report(folder: str | os.PathLike[str]) -> SweepReport:
    """Summarise a sweep folder (its manifest and table).

    Raises:
        SweepError: The folder holds no sweep (no sweep.json).
    """
    folder = FilePath(folder)
    table = ResultsTable(folder)
    manifest = table.manifest()
    done = table.load()
    rows = []
    for cell in manifest["cells"]:
        row = done.get(cell["key"])
        if row is None:
            continue
        values = cell.get("values", {})
        label = ", ".join(f"{k}={short_value(v)}" for k, v in values.items()) or "base"
        rows.append({**row, "index": cell["index"], "label": label, "values": values})
    metered = any((r.get("metrics") or {}).get("energy") is not None for r in rows)
    x = "energy" if metered else "platform_distance"
    front = pareto_front(rows, x, "rms_error")
    best = {metric: tuple(best_cells(rows, metric)) for metric in (x, "rms_error")}
    return SweepReport(
        folder=folder,
        name=str(manifest.get("spec", {}).get("name", folder.name)),
        cells=len(manifest["cells"]),
        rows=tuple(rows),
        x=x,
        y="rms_error",
        front=tuple(front),
        best=best,
    )


def _report_table(rows: Sequence[Mapping[str, Any]], columns: Sequence[str]) -> list[list[str]]:
    out = [["#", "cell", *(f"{UNITS[c][0]} [{UNITS[c][2]}]" for c in columns), "status"]]
    for row in rows:
        metrics = row.get("metrics") or {}
        cells = []
        for column in columns:
            value = metrics.get(column)
            cells.append("-" if value is None else f"{value * UNITS[column][1]:.4g}")
        out.append([str(row.get("index")), str(row.get("label")), *cells, str(row.get("status"))])
    return out


def _columns(report: SweepReport) -> list[str]:
    return [report.x, "rms_error", "max_error"]


def _text(rows: Sequence[Mapping[str, Any]], columns: Sequence[str]) -> str:
    return "\n".join(text_table(_report_table(rows, columns), left=_LABEL_COLUMNS, rule=True))


def format_sweep_report(report: SweepReport) -> str:
    """Return the report as text (counts, best cells, the Pareto front)."""
    columns = _columns(report)
    failed = sum(1 for r in report.rows if r.get("status") != "completed")
    parts = [
        f"sweep {report.name!r} in {report.folder}: {len(report.rows)} of {report.cells} cells "
        f"finished ({failed} failed)",
    ]
    for metric, rows in report.best.items():
        if rows:
            parts += ["", f"best cells by {UNITS[metric][0]}:", _text(rows, columns)]
    if report.front:
        parts += [
            "",
            f"Pareto front ({UNITS[report.x][0]} vs RMS error, both minimised; "
            f"{len(report.front)} cells):",
            _text(report.front, columns),
        ]
    return "\n".join(parts)


def plot_pareto(report: SweepReport) -> bytes:
    """Draw every cell and the Pareto front (x: the report's x metric, y: RMS error); PNG bytes."""
    plt = pyplot()
    name_x, scale_x, unit_x = UNITS[report.x]
    scale_y = UNITS["rms_error"][1]
    fig, ax = plt.subplots(figsize=(7, 4.5))
    xs, ys = [], []
    for row in report.rows:
        m = row.get("metrics") or {}
        if m.get(report.x) is not None and m.get("rms_error") is not None:
            xs.append(m[report.x] * scale_x)
            ys.append(m["rms_error"] * scale_y)
    ax.scatter(xs, ys, s=14, color="0.6", label="cells")
    fx = [r["metrics"][report.x] * scale_x for r in report.front]
    fy = [r["metrics"]["rms_error"] * scale_y for r in report.front]
    ax.plot(fx, fy, "o-", color="tab:red", ms=5, label="Pareto front")
    for row, px, py in zip(report.front, fx, fy, strict=True):
        ax.annotate(
            str(row["index"]), (px, py), textcoords="offset points", xytext=(4, 4), fontsize=7
        )
    label_panel(
        ax,
        title=f"sweep {report.name}: {name_x} vs RMS error",
        xlabel=f"{name_x} [{unit_x}]",
        ylabel="RMS error [mm]",
        legend={},
    )
    return figure_png(fig)


def _write_pareto_csv(report: SweepReport, path: FilePath) -> FilePath:
    varied = sorted({k for r in report.rows for k in r.get("values", {})})
    rows = []
    for row in report.front:
        metrics = row.get("metrics") or {}
        rows.append(
            [row["index"], row["key"], *(row["values"].get(k) for k in varied)]
            + [metrics.get(k) for k in METRIC_KEYS]
        )
    return write_csv(path, ["index", "key", *varied, *METRIC_KEYS], rows)


def _html_sections(report: SweepReport, text: str, figures: Sequence[Figure]) -> list[Section]:
    columns = _columns(report)

    def table(rows: Sequence[Mapping[str, Any]]) -> tuple[Table, ...]:
        lines = _report_table(rows, columns)
        return (Table(lines[0], lines[1:]),)

    sections = [Section("Summary", text=text.splitlines()[0])]
    for metric, rows in report.best.items():
        sections.append(Section(f"Best cells by {UNITS[metric][0]}", tables=table(rows)))
    sections.append(Section("Pareto front", tables=table(report.front), figures=tuple(figures)))
    sections.append(Section("All cells", tables=table(report.rows)))
    return sections


def write_sweep_report(report: SweepReport, *, plots: bool = True) -> dict[str, FilePath]:
    """Write report.txt, pareto.csv, pareto.png (with ``plots``) and report.html to the folder.

    Returns:
        Name -> path of each file written.
    """
    folder = report.folder
    files: dict[str, FilePath] = {}
    text = format_sweep_report(report)
    with atomic_write(folder / "report.txt") as f:
        f.write(text + "\n")
    files["report.txt"] = folder / "report.txt"
    files["pareto.csv"] = _write_pareto_csv(report, folder / "pareto.csv")
    figures = []
    if plots and report.rows:
        png = plot_pareto(report)
        with atomic_write(folder / "pareto.png", "wb") as f:
            f.write(png)
        files["pareto.png"] = folder / "pareto.png"
        figures.append(Figure("Pareto front", png))
    sections = _html_sections(report, text, figures)
    write_report(folder / "report.html", f"mmqp sweep {report.name}", sections, meta=versions())
    files["report.html"] = folder / "report.html"
    return files
