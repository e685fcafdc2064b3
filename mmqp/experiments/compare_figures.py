"""Figures of the comparison matrix, as PNG bytes.

* :func:`plot_energy`: energy per cell and its bus saving against the path's paper-law
  cell (:mod:`~mmqp.experiments.compare_savings`);
* :func:`plot_power`: bus power over time (moving average of :data:`POWER_SMOOTHING`),
  one panel per path and speed law of the rows given;
* :func:`plot_error`: tracking error along the path, one panel per path and law;
* :func:`plot_breakdown`: each cell's energy by actuator or by loss term;
* :func:`plot_tradeoff`: the trade-off: each cell's bus saving against the paper's law
  over its RMS tracking error relative to the paper law's, the fair region shaded
  (RMS ≤ :data:`~mmqp.experiments.compare_savings.FAIR_RMS_RATIO`×; a cell in it can
  still be unfair on its max error, drawn hollow), the Pareto front (no other cell
  saves more at a lower error) drawn, the markers' shape the speed law.
"""

from __future__ import annotations

from collections.abc import Mapping, Sequence
from types import MappingProxyType
from typing import Any

import numpy as np

from ..checks import check_choice
from ..energy.scopes import BUS
from ..errors import ConfigError
from ..results.plots import GRID_ALPHA, figure_png, label_panel, pyplot
from ..results.run import Run
from .compare_run import CompareResult, CompareRow
from .compare_savings import FAIR_RMS_RATIO, baselines_of

__all__ = [
    "BREAKDOWNS",
    "COLORS",
    "POWER_SMOOTHING",
    "pareto_front",
    "plot_breakdown",
    "plot_energy",
    "plot_error",
    "plot_power",
    "plot_tradeoff",
]

#: Moving-average window of the power plot [s].
POWER_SMOOTHING = 1.0

#: What :func:`plot_breakdown` can split the energy by.
BREAKDOWNS = ("actuator", "term")

#: Colour of each variant's bars and lines.
COLORS = MappingProxyType(
    {
        "pinv": "tab:blue",
        "qp": "tab:orange",
        "qp-platform": "tab:green",
        "qp-energy": "tab:red",
        "qp-power": "tab:purple",
        "mpc": "tab:brown",
    }
)


def _rows(rows: CompareResult | Sequence[CompareRow]) -> Sequence[CompareRow]:
    """The rows of a result, or the rows given."""
    return rows.rows if isinstance(rows, CompareResult) else rows


def _groups(rows: Sequence[CompareRow]) -> list[tuple[str, str]]:
    return list(dict.fromkeys((r.cell.path, r.cell.speed_law) for r in rows))


def _variants(rows: Sequence[CompareRow]) -> list[str]:
    return list(dict.fromkeys(r.cell.variant for r in rows))


def plot_energy(result: CompareResult | Sequence[CompareRow]) -> bytes:
    """Bars of energy per cell [J] and of the bus saving against the paper's law [%]; PNG."""
    plt = pyplot()
    rows = _rows(result)
    groups, variants = _groups(rows), _variants(rows)
    cells = {(r.cell.path, r.cell.speed_law, r.cell.variant): r for r in rows}
    width = 0.8 / len(variants)
    x = np.arange(len(groups))
    fig, (ax_e, ax_s) = plt.subplots(2, 1, figsize=(max(7.0, 1.3 * len(groups)), 7), sharex=True)
    for i, variant in enumerate(variants):
        energy = [cells.get((*g, variant)) for g in groups]
        e = [r.value("energy") if r and r.value("energy") is not None else np.nan for r in energy]
        s = [100 * (r.vs_paper.get(BUS) or np.nan) if r else np.nan for r in energy]
        offset = (i - (len(variants) - 1) / 2) * width
        color = COLORS.get(variant)
        ax_e.bar(x + offset, e, width, label=variant, color=color)
        ax_s.bar(x + offset, s, width, label=variant, color=color)
    ax_e.set_ylabel("energy [J]")
    ax_e.set_title("energy per cell")
    ax_s.set_ylabel("bus saving vs the paper's law [%]")
    ax_s.axhline(0.0, color="k", lw=0.6)
    ax_s.set_xticks(x, [f"{p}\n{law}" for p, law in groups])
    for ax in (ax_e, ax_s):
        ax.grid(axis="y", alpha=GRID_ALPHA)
        ax.legend(fontsize=8, ncol=len(variants))
    fig.tight_layout()
    return figure_png(fig)


def _grid(rows: Sequence[CompareRow]) -> tuple[Any, Any, list[str], list[str]]:
    plt = pyplot()
    paths = list(dict.fromkeys(r.cell.path for r in rows))
    laws = list(dict.fromkeys(r.cell.speed_law for r in rows))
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


def plot_power(rows: Sequence[CompareRow], runs: Mapping[str, Run]) -> bytes:
    """Bus power over time [W] (moving average of POWER_SMOOTHING), per path and law; PNG."""
    fig, axes, paths, laws = _grid(rows)
    for row in rows:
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
            color=COLORS.get(row.cell.variant),
        )
    _label_panels(axes, paths, laws, "time [s]", "bus power [W]")
    fig.tight_layout()
    return figure_png(fig)


def _label_panels(axes: Any, paths: list[str], laws: list[str], xlabel: str, ylabel: str) -> None:
    """Title, label, grid and legend every (path, law) panel of a figure grid."""
    for i, path in enumerate(paths):
        for j, law in enumerate(laws):
            label_panel(
                axes[i, j],
                title=f"{path}, {law} law",
                title_size=9,
                xlabel=xlabel,
                ylabel=ylabel,
                legend={"fontsize": 7, "loc": "upper right"},
            )


def plot_error(rows: Sequence[CompareRow], runs: Mapping[str, Run]) -> bytes:
    """Tracking error |h_d − h| [mm] along the path (s_d [m]), per path and law; PNG."""
    fig, axes, paths, laws = _grid(rows)
    for row in rows:
        run = runs.get(row.cell.id)
        if run is None:
            continue
        ax = axes[paths.index(row.cell.path), laws.index(row.cell.speed_law)]
        err = np.linalg.norm(run["h_d"] - run["h"], axis=1) * 1e3
        ax.plot(run["s_d"], err, lw=0.7, label=row.cell.variant, color=COLORS.get(row.cell.variant))
    _label_panels(axes, paths, laws, "progress along the path [m]", "error [mm]")
    fig.tight_layout()
    return figure_png(fig)


def plot_breakdown(result: CompareResult | Sequence[CompareRow], by: str) -> bytes:
    """Stacked bars of each cell's energy [J] by actuator (``by="actuator"``) or by term; PNG."""
    check_choice("by", by, BREAKDOWNS, error=ConfigError)
    plt = pyplot()
    metered = [
        (r, r.summary["energy"]) for r in _rows(result) if r.summary and r.summary.get("energy")
    ]
    rows = [r for r, _ in metered]
    key = "by_actuator" if by == "actuator" else "by_term"
    parts: list[str] = []
    for _, energy in metered:
        for name in energy[key]:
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
        for _, energy in metered:
            if by == "actuator" and part == "electronics":
                values.append(energy["by_term"].get("electronics") or 0.0)
            else:
                values.append(energy[key].get(part) or 0.0)
        widths = np.asarray(values, dtype=float)
        ax.barh(y, widths, left=left, label=part, color=cmap(k % 20))
        left += np.where(widths > 0, widths, 0.0)
    ax.set_yticks(y, [r.cell.id for r in rows], fontsize=7)
    ax.invert_yaxis()
    ax.set_xlabel("energy [J]")
    ax.set_title(f"energy by {by}")
    ax.grid(axis="x", alpha=GRID_ALPHA)
    ax.legend(fontsize=7, ncol=4, loc="lower center", bbox_to_anchor=(0.5, 1.04))
    fig.tight_layout()
    return figure_png(fig)


#: Marker of each speed law in the trade-off figure (any other law: a diamond).
LAW_MARKERS = MappingProxyType({"constant": "s", "roc": "o", "energy": "^"})


def pareto_front(points: Sequence[tuple[float, float]]) -> list[int]:
    """Return the indices of the (error, saving) points no other point beats, by error.

    A point is on the front when no other has an error as low or lower and a saving as
    high or higher, one of them strictly.
    """
    order = sorted(range(len(points)), key=lambda i: (points[i][0], -points[i][1]))
    front, best = [], -np.inf
    for i in order:
        if points[i][1] > best:
            front.append(i)
            best = points[i][1]
    return front


def plot_tradeoff(path: str, rows: Sequence[CompareRow]) -> bytes:
    """Bus saving vs the paper's law [%] over RMS error / the paper law's, one path; PNG.

    Args:
        path: The path's name (the title).
        rows: The path's annotated rows (their paper-law cell among them).
    """
    plt = pyplot()
    paper = next((r for r in rows if r.cell.id in _paper_ids(rows)), None)
    fig, ax = plt.subplots(figsize=(8, 4.6))
    ref_rms = paper.value("rms_error") if paper is not None else None
    points: list[tuple[float, float]] = []
    names: list[str] = []
    for r in rows:
        saving, rms = r.vs_paper.get(BUS), r.value("rms_error")
        if r is paper:
            saving = 0.0
        if saving is None or rms is None or not ref_rms:
            continue
        x, y = rms / ref_rms, 100 * saving
        points.append((x, y))
        names.append(f"{r.cell.variant}/{r.cell.speed_law}")
        color = COLORS.get(r.cell.variant, "tab:gray")
        fair = r.fairness == () or r is paper
        marker = LAW_MARKERS.get(r.cell.speed_law, "D")
        face = color if fair else "none"
        ax.scatter(x, y, s=42, marker=marker, zorder=3, facecolors=face, edgecolors=color)
    if points:
        xs = [p[0] for p in points]
        low, high = min(min(xs), 1.0), max(max(xs), FAIR_RMS_RATIO)
        pad = 0.05 * (high - low or 1.0)
        ax.set_xlim(low - pad, high + 3 * pad)  # room for the labels on the right
        ax.axvspan(low - pad, FAIR_RMS_RATIO, color="tab:green", alpha=0.08, lw=0)
        ax.axvline(FAIR_RMS_RATIO, color="tab:green", lw=0.8, ls="--")
        front = pareto_front(points)
        ax.plot([points[i][0] for i in front], [points[i][1] for i in front], color="k",
                lw=0.9, ls="-", zorder=2, drawstyle="steps-post")  # fmt: skip
        _label_front([(points[i], names[i]) for i in front], ax, high - low + 4 * pad)
    if paper is not None and ref_rms:
        ax.scatter(1.0, 0.0, s=140, marker="*", color="k", zorder=4, label="the paper's law")
    ax.axhline(0.0, color="k", lw=0.6)
    ax.set_xlabel("RMS tracking error / the paper law's [-]")
    ax.set_ylabel("bus saving vs the paper's law [%]")
    ax.set_title(f"{path}: energy against tracking error", fontsize=9)
    ax.grid(alpha=GRID_ALPHA)
    handles = [
        plt.Line2D([], [], ls="", marker="o", color=COLORS[v], label=v)
        for v in dict.fromkeys(r.cell.variant for r in rows) if v in COLORS
    ] + [
        plt.Line2D([], [], ls="", marker=m, color="k", mfc="none", label=f"{law} law")
        for law, m in LAW_MARKERS.items() if any(r.cell.speed_law == law for r in rows)
    ] + [
        plt.Line2D([], [], ls="", marker="*", ms=10, color="k", label="the paper's law"),
        plt.Line2D([], [], color="k", lw=0.9, label="Pareto front"),
        plt.Rectangle((0, 0), 1, 1, color="tab:green", alpha=0.15,
                      label=f"fair region: RMS ≤ {FAIR_RMS_RATIO:g}× (hollow: unfair)"),
    ]  # fmt: skip
    ax.legend(handles=handles, fontsize=7, loc="upper left", bbox_to_anchor=(1.01, 1.0))
    fig.tight_layout()
    return figure_png(fig)


def _label_front(cells: Sequence[tuple[tuple[float, float], str]], ax: Any, width: float) -> None:
    """Name the front's cells; cells on one spot share a label, crowded ones get none."""
    ys = [p[1] for p, _ in cells]
    height = (max(ys) - min(ys)) or 1.0
    placed: list[tuple[float, float, list[str]]] = []
    for (x, y), name in cells:
        near = next(
            (p for p in placed if abs(p[0] - x) < 0.16 * width and abs(p[1] - y) < 0.07 * height),
            None,
        )
        if near is None:
            placed.append((x, y, [name]))
        elif (near[0], near[1]) == (x, y):
            near[2].append(name)  # the same spot (pinv and its exact mirror)
    for x, y, here in placed:
        ax.annotate(" = ".join(here), (x, y), fontsize=7, xytext=(4, 4), textcoords="offset points")


def _paper_ids(rows: Sequence[CompareRow]) -> set[str]:
    return {b.paper.cell.id for b in baselines_of(rows).values() if b.paper is not None}
