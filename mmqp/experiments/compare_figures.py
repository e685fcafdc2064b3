"""Figures of the comparison matrix, as PNG bytes.

* :func:`plot_energy`: energy per cell and its bus saving against the path's paper-law
  cell (:mod:`~mmqp.experiments.compare_savings`);
* :func:`plot_power`: bus power over time (moving average of :data:`POWER_SMOOTHING`),
  one panel per path and speed law of the rows given;
* :func:`plot_error`: tracking error along the path, one panel per path and law;
* :func:`plot_breakdown`: each cell's energy by actuator or by loss term.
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

__all__ = [
    "BREAKDOWNS",
    "COLORS",
    "POWER_SMOOTHING",
    "plot_breakdown",
    "plot_energy",
    "plot_error",
    "plot_power",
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
