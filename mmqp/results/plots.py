"""Figures as PNG files or bytes (matplotlib, imported only when a figure is drawn).

The helpers every figure of the package uses:

* :func:`pyplot`: matplotlib.pyplot on the Agg backend, or an error naming the
  package to install;
* :func:`figure_png`: a figure rendered to PNG bytes (at :data:`DPI`) and closed;
* :func:`label_panel`: title, axis labels, grid and legend of one axes.

Each ``plot_*`` function takes one or more labelled Runs and writes one PNG atomically:

* :func:`plot_errors`: end-effector error per axis over time (the paper's Figs. 9, 16);
* :func:`plot_velocities`: platform (u, ω) and arm joint commands (Figs. 11, 20);
* :func:`plot_currents`: current drawn from the bus per actuator and in total (Figs. 14, 19);
* :func:`plot_power`: bus power over time;
* :func:`plot_top_view`: the path, the end effector's trace and the platform's
  trace seen from above, with the arm drawn as strokes from the base to the end
  effector at even arc-length spacing (Fig. 12).

Install matplotlib with ``pip install mmqp[plot]``.
"""

from __future__ import annotations

import io
import os
from collections.abc import Mapping, Sequence
from pathlib import Path as FilePath
from typing import Any

import numpy as np

from ..errors import MmqpError
from ..files.atomic import atomic_write
from .run import Run

__all__ = [
    "DPI",
    "GRID_ALPHA",
    "INSTALL_HINT",
    "TOP_VIEW_STROKES",
    "figure_png",
    "label_panel",
    "plot_currents",
    "plot_errors",
    "plot_power",
    "plot_top_view",
    "plot_velocities",
    "pyplot",
]

#: Resolution of the PNG files [dots per inch].
DPI = 120

#: Number of arm strokes drawn along the path in the top view.
TOP_VIEW_STROKES = 40

#: Opacity of every axes' grid lines.
GRID_ALPHA = 0.3

#: What the error says when matplotlib is missing.
INSTALL_HINT = "drawing figures needs matplotlib; install it with `pip install mmqp[plot]`"

Labelled = Sequence[tuple[str, Run]]


def pyplot() -> Any:
    """Return matplotlib.pyplot on the Agg backend.

    Raises:
        MmqpError: matplotlib is not installed (the message says how to install it).
    """
    try:
        import matplotlib

        matplotlib.use("Agg")
        import matplotlib.pyplot as plt
    except ImportError as exc:  # pragma: no cover - depends on the environment
        raise MmqpError(INSTALL_HINT) from exc
    return plt


def figure_png(fig: Any) -> bytes:
    """Render a matplotlib figure to PNG bytes (at :data:`DPI`, tight box) and close it."""
    plt = pyplot()
    buffer = io.BytesIO()
    fig.savefig(buffer, format="png", dpi=DPI, bbox_inches="tight")
    plt.close(fig)
    return buffer.getvalue()


def label_panel(
    ax: Any,
    *,
    title: str | None = None,
    xlabel: str | None = None,
    ylabel: str | None = None,
    title_size: float | None = None,
    legend: Mapping[str, Any] | None = None,
) -> None:
    """Title, label, grid and legend one axes (the parts given).

    Args:
        ax: A matplotlib axes.
        title: Its title, or None for none.
        xlabel: Its x-axis label, or None.
        ylabel: Its y-axis label, or None.
        title_size: Font size of the title (None: matplotlib's default).
        legend: Keyword arguments of ``ax.legend`` (an empty mapping for its
            defaults), or None for no legend.
    """
    if title is not None:
        if title_size is None:
            ax.set_title(title)
        else:
            ax.set_title(title, fontsize=title_size)
    if xlabel is not None:
        ax.set_xlabel(xlabel)
    if ylabel is not None:
        ax.set_ylabel(ylabel)
    ax.grid(alpha=GRID_ALPHA)
    if legend is not None:
        ax.legend(**legend)


def _save(fig: Any, path: str | os.PathLike[str]) -> FilePath:
    png = figure_png(fig)
    with atomic_write(path, "wb") as f:
        f.write(png)
    return FilePath(path)


def plot_errors(runs: Labelled, path: str | os.PathLike[str]) -> FilePath:
    """Plot h_d − h per axis [mm] over time for each labelled Run; return the PNG's path."""
    plt = pyplot()
    fig, axes = plt.subplots(len(runs), 1, figsize=(8, 2.6 * len(runs)), squeeze=False)
    for ax, (label, run) in zip(axes[:, 0], runs, strict=True):
        err = (run["h_d"] - run["h"]) * 1e3
        for k, axis in enumerate("xyz"):
            ax.plot(run["t"], err[:, k], lw=0.8, label=f"error {axis}")
        label_panel(
            ax,
            title=label,
            xlabel="time [s]",
            ylabel="error [mm]",
            legend={"loc": "upper right", "fontsize": 8},
        )
    fig.tight_layout()
    return _save(fig, path)


def plot_velocities(runs: Labelled, path: str | os.PathLike[str]) -> FilePath:
    """Plot the platform commands (u, ω) and the arm joint commands of each Run."""
    plt = pyplot()
    fig, axes = plt.subplots(len(runs), 2, figsize=(11, 2.8 * len(runs)), squeeze=False)
    for row, (label, run) in zip(axes, runs, strict=True):
        v = run["v_c"]
        row[0].plot(run["t"], v[:, 0], lw=0.8, label="u [m/s]")
        row[0].plot(run["t"], v[:, 1], lw=0.8, label="ω [rad/s]")
        row[0].set_title(f"{label}: platform")
        for k in range(2, v.shape[1]):
            row[1].plot(run["t"], v[:, k], lw=0.7, label=f"q̇{k - 1}")
        row[1].set_title(f"{label}: arm [rad/s]")
        for ax in row:
            label_panel(
                ax, xlabel="time [s]", legend={"loc": "upper right", "fontsize": 7, "ncol": 2}
            )
    fig.tight_layout()
    return _save(fig, path)


def _require(run: Run, key: str, label: str) -> np.ndarray:
    if key not in run.arrays:
        raise MmqpError(
            f"Run {label!r} has no {key!r} array: it was not metered (run it with the dynamic "
            "plant and the energy meter)"
        )
    return run[key]


def plot_currents(runs: Labelled, path: str | os.PathLike[str], names: Sequence[str]) -> FilePath:
    """Plot the bus current per actuator and in total [A] for each metered Run.

    Args:
        runs: Labelled Runs holding ``bus_current`` (K, n_actuators) [A].
        path: Output PNG.
        names: Actuator names, in the columns' order.
    """
    plt = pyplot()
    fig, axes = plt.subplots(len(runs), 1, figsize=(8, 2.8 * len(runs)), squeeze=False)
    for ax, (label, run) in zip(axes[:, 0], runs, strict=True):
        current = _require(run, "bus_current", label)
        for k, name in enumerate(names):
            ax.plot(run["t"], current[:, k], lw=0.6, label=name)
        ax.plot(run["t"], current.sum(axis=1), lw=1.0, color="k", label="total")
        label_panel(
            ax,
            title=label,
            xlabel="time [s]",
            ylabel="current [A]",
            legend={"loc": "upper right", "fontsize": 7, "ncol": 3},
        )
    fig.tight_layout()
    return _save(fig, path)


def plot_power(runs: Labelled, path: str | os.PathLike[str]) -> FilePath:
    """Plot the bus power [W] over time of each metered Run in one axes."""
    plt = pyplot()
    fig, ax = plt.subplots(figsize=(8, 3.2))
    for label, run in runs:
        ax.plot(run["t"], _require(run, "bus_power", label), lw=0.7, label=label)
    label_panel(
        ax, xlabel="time [s]", ylabel="bus power [W]", legend={"loc": "upper right", "fontsize": 8}
    )
    fig.tight_layout()
    return _save(fig, path)


def plot_top_view(
    runs: Labelled, path: str | os.PathLike[str], strokes: int = TOP_VIEW_STROKES
) -> FilePath:
    """Draw each Run from above: path, end-effector and platform traces, arm strokes.

    The strokes (base → end effector) are placed at ``strokes`` even steps of
    progress along the path (over the last loop of a closed path), like the
    stroboscopic views of the paper's Fig. 12.
    """
    plt = pyplot()
    fig, axes = plt.subplots(1, len(runs), figsize=(5.5 * len(runs), 5.5), squeeze=False)
    for ax, (label, run) in zip(axes[0], runs, strict=True):
        h, hd, base, s = run["h"], run["h_d"], run["base"], run["s_d"]
        ax.plot(hd[:, 0], hd[:, 1], color="0.6", lw=2.5, label="path")
        ax.plot(base[:, 0], base[:, 1], color="tab:blue", lw=0.9, label="platform")
        ax.plot(h[:, 0], h[:, 1], color="tab:red", lw=0.9, label="end effector")
        start = s[0]
        loop = float(run.meta.get("path_length", 0.0))
        if run.meta.get("path_closed") and s[-1] - s[0] > loop > 0:
            start = s[-1] - loop  # strokes over the last loop, not piled up lap over lap
        marks = np.searchsorted(s, np.linspace(start, s[-1], strokes))
        marks = np.clip(marks, 0, len(s) - 1)
        for k in marks:
            ax.plot([base[k, 0], h[k, 0]], [base[k, 1], h[k, 1]], color="tab:green", lw=0.8)
            c, si = np.cos(base[k, 2]), np.sin(base[k, 2])
            ax.arrow(base[k, 0], base[k, 1], 0.15 * c, 0.15 * si, width=0.01, color="tab:blue")
        ax.set_aspect("equal")
        label_panel(
            ax,
            title=label,
            xlabel="x [m]",
            ylabel="y [m]",
            legend={"loc": "upper right", "fontsize": 8},
        )
    fig.tight_layout()
    return _save(fig, path)
