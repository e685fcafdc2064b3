"""Drawing the comparison's figures while the matrix runs, path by path.

Every figure is drawn per path (``plots/<kind>-<path>.png``):

* ``speed``: the speed law's speed v_d along the path (progress s_d) of the ``pinv``
  cells of every law of the matrix (the paper's ROC, the energy law, constant...),
  and the lower bound's when given (:func:`plot_speed`);
* ``platform``: the platform's line (base x–y) of every variant under the paper's law,
  the path's own line and the bound's platform line when given (:func:`plot_platform`);
* ``power`` and ``error``: bus power over time and tracking error along the path
  (:func:`~mmqp.experiments.compare_figures.plot_power`, ``plot_error``);
* ``tradeoff``: each cell's bus saving over its RMS error relative to the paper law's,
  the fair region and the Pareto front
  (:func:`~mmqp.experiments.compare_figures.plot_tradeoff`);
* ``energy``: energy per cell and its bus saving against the path's paper-law cell;
  ``breakdown_actuator`` and ``breakdown_term``: each cell's energy by actuator and by
  meter term (:func:`~mmqp.experiments.compare_figures.plot_energy`, ``plot_breakdown``).

A path's savings need only its own cells (its baselines are on it), so a
:class:`FigureDrawer` fed every finished cell (the runner's progress hook runs in this
process while the workers compute the other cells) draws all of a path's figures as
soon as its last cell is in: drawing overlaps with the runs, and nothing is left to
draw once the last cell is in but that last path's figures.
"""

from __future__ import annotations

import os
from collections.abc import Mapping, Sequence
from types import MappingProxyType
from typing import Any

from ..results.io import load_run
from ..results.plots import GRID_ALPHA, figure_png, pyplot
from ..results.run import Run
from .compare_bounds import Bound, match_bound
from .compare_figures import (
    COLORS,
    POWER_SMOOTHING,
    plot_breakdown,
    plot_energy,
    plot_error,
    plot_power,
    plot_tradeoff,
)
from .compare_plan import PAPER_LAW, REFERENCE_VARIANT, CompareCell
from .compare_run import annotate, drive_actuators, savings_of

__all__ = ["PNG", "FigureDrawer", "draw_all", "plot_platform", "plot_speed"]

#: One figure: (file name under plots/, caption, PNG bytes).
PNG = tuple[str, str, bytes]

#: Colour of the bound's lines.
BOUND_COLOR = "k"

#: Line colour of each speed law in the speed figure.
LAW_COLORS = MappingProxyType({"roc": "tab:blue", "energy": "tab:red", "constant": "tab:gray"})

#: Line style of each speed law in the speed figure (constant dotted: it can lie under
#: the energy law's line where that one is at the cap).
LAW_STYLES = MappingProxyType({"constant": ":"})


def _runs(rows: Sequence[Any]) -> dict[str, Run]:
    return {
        r.cell.id: load_run(r.run_dir)
        for r in rows
        if r.run_dir and os.path.isfile(os.path.join(r.run_dir, "run.npz"))
    }


def plot_speed(
    path: str, rows: Sequence[Any], runs: Mapping[str, Run], bound: Bound | None
) -> bytes:
    """The speed v_d [m/s] along the path s_d [m] of the pinv cells of each law; PNG."""
    plt = pyplot()
    fig, ax = plt.subplots(figsize=(8, 3.2))
    for row in rows:
        run = runs.get(row.cell.id)
        if run is None or row.cell.variant != REFERENCE_VARIANT:
            continue
        law = row.cell.speed_law
        label = f"{law} (paper's law)" if law == PAPER_LAW else law
        ax.plot(run["s_d"], run["v_d"], lw=1.4 if law == "constant" else 1.0, label=label,
                color=LAW_COLORS.get(law), ls=LAW_STYLES.get(law, "-"))  # fmt: skip
    if bound is not None:
        ax.plot(bound.run["s_d"], bound.run["v_d"], lw=1.2, ls="--", color=BOUND_COLOR,
                label="lower bound")  # fmt: skip
    ax.set_xlabel("progress along the path s_d [m]")
    ax.set_ylabel("speed v_d [m/s]")
    ax.set_title(f"{path}: speed along the path ({REFERENCE_VARIANT} cells)", fontsize=9)
    ax.grid(alpha=GRID_ALPHA)
    if ax.get_legend_handles_labels()[0]:
        ax.legend(fontsize=7, loc="lower right")
    fig.tight_layout()
    return figure_png(fig)


def plot_platform(
    path: str, rows: Sequence[Any], runs: Mapping[str, Run], bound: Bound | None
) -> bytes:
    """The platform's line (base x, y [m]) of every variant under the paper's law; PNG.

    Without a paper-law cell on the path, the lines are those of its first law.
    """
    plt = pyplot()
    fig, ax = plt.subplots(figsize=(5.5, 5.5))
    laws = [r.cell.speed_law for r in rows]
    law = PAPER_LAW if PAPER_LAW in laws or not laws else laws[0]
    drawn_path = False
    for row in rows:
        run = runs.get(row.cell.id)
        if run is None or row.cell.speed_law != law:
            continue
        if not drawn_path:
            ax.plot(run["h_d"][:, 0], run["h_d"][:, 1], lw=2.5, color="0.85", label="path")
            drawn_path = True
        base = run["base"]
        ax.plot(base[:, 0], base[:, 1], lw=0.9, label=row.cell.variant,
                color=COLORS.get(row.cell.variant))  # fmt: skip
    if bound is not None:
        base = bound.run["base"]
        ax.plot(base[:, 0], base[:, 1], lw=1.2, ls="--", color=BOUND_COLOR, label="lower bound")
    ax.set_aspect("equal", adjustable="datalim")
    ax.set_xlabel("x [m]")
    ax.set_ylabel("y [m]")
    ax.set_title(f"{path}: platform lines ({law} law)", fontsize=9)
    ax.grid(alpha=GRID_ALPHA)
    if ax.get_legend_handles_labels()[0]:
        ax.legend(fontsize=7)
    fig.tight_layout()
    return figure_png(fig)


def _path_figures(
    path: str, rows: Sequence[Any], bound: Bound | None, drives: frozenset[str]
) -> list[PNG]:
    runs = _runs(rows)
    metered = any(r.value("energy") is not None for r in rows)
    out: list[PNG] = []
    if metered:
        annotated = annotate(savings_of(rows), (), drives)[0]
        out += [
            (f"tradeoff-{path}.png", f"{path}: energy against tracking error, the fair region "
             "shaded and the Pareto front drawn", plot_tradeoff(path, annotated)),
            (f"energy-{path}.png", f"{path}: energy per cell and bus saving against the "
             "paper's law", plot_energy(annotated)),
            (f"breakdown_actuator-{path}.png", f"{path}: energy by actuator",
             plot_breakdown(annotated, "actuator")),
            (f"breakdown_term-{path}.png", f"{path}: energy by term",
             plot_breakdown(annotated, "term")),
        ]  # fmt: skip
    out += [
        (f"speed-{path}.png", f"{path}: speed along the path", plot_speed(path, rows, runs, bound)),
        (f"platform-{path}.png", f"{path}: platform lines",
         plot_platform(path, rows, runs, bound)),
    ]  # fmt: skip
    if metered:
        caption = f"{path}: bus power ({POWER_SMOOTHING:g} s moving average)"
        out.append((f"power-{path}.png", caption, plot_power(rows, runs)))
    out.append((f"error-{path}.png", f"{path}: tracking error", plot_error(rows, runs)))
    return out


class FigureDrawer:
    """Draws each path's figures as soon as its last cell is in (see the module docstring).

    Args:
        cells: The matrix's cells.
        bounds: Lower bounds (for the speed and platform figures).
    """

    def __init__(self, cells: Sequence[CompareCell], bounds: Sequence[Bound] = ()) -> None:
        self._left: dict[str, int] = {}
        for cell in cells:
            self._left[cell.path] = self._left.get(cell.path, 0) + 1
        self._rows: dict[str, list[Any]] = {path: [] for path in self._left}
        self._order = {cell.id: i for i, cell in enumerate(cells)}
        self._bounds = tuple(bounds)
        self._drives = drive_actuators(cells[0].scenario.robot) if cells else frozenset()
        self._drawn: dict[str, list[PNG]] = {}

    def add(self, row: Any) -> None:
        """Take one finished cell's row; draw its path's figures if it was the last."""
        path = row.cell.path
        self._rows[path].append(row)
        self._left[path] -= 1
        if self._left[path] == 0:
            rows = sorted(self._rows[path], key=lambda r: self._order[r.cell.id])
            sc = rows[0].cell.scenario
            bound = match_bound(self._bounds, path, sc.v_max, sc.distance)[0]
            self._drawn[path] = _path_figures(rows[0].cell.path_name, rows, bound, self._drives)

    def finish(self, result: Any) -> list[PNG]:
        """Return every path's figures (a path not drawn yet is drawn now), in path order."""
        out: list[PNG] = []
        for path in self._rows:
            if path not in self._drawn:  # a path whose cells did not all come in
                rows = [r for r in result.rows if r.cell.path == path]
                name = rows[0].cell.path_name
                self._drawn[path] = _path_figures(name, rows, None, self._drives)
            out += self._drawn[path]
        return out


def draw_all(result: Any) -> list[PNG]:
    """Draw every figure of a finished matrix now (no overlap with the runs)."""
    drawer = FigureDrawer([r.cell for r in result.rows], result.bounds)
    for row in result.rows:
        drawer.add(row)
    return drawer.finish(result)
