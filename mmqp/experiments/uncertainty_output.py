"""The uncertainty's outputs: the text table, uncertainty.json, the tornado plot, the report.

:func:`format_uncertainty` prints each saving's nominal value, median and 5–95 % interval
and same-sign share per scope; :func:`plot_tornado` draws, for each cell's headline-scope
saving, the Spearman rank correlation of every factor (the tornado: the longest bar is the
constant that drives the saving most); :func:`write_uncertainty` writes both and
uncertainty.json (:func:`~mmqp.experiments.uncertainty.uncertainty_document`).
"""

from __future__ import annotations

import os
from pathlib import Path as FilePath

import numpy as np

from ..energy.scopes import HEADLINE_SCOPE, SCOPES
from ..files.atomic import atomic_write, write_json
from ..results.plots import GRID_ALPHA, figure_png, pyplot
from ..results.report_html import Figure, Section, Table
from .tabular import text_table
from .uncertainty import UncertaintyResult, spearman, uncertainty_document

__all__ = [
    "baseline_interval_rows",
    "baseline_intervals_section",
    "format_baseline_intervals",
    "format_uncertainty",
    "paper_bands",
    "plot_tornado",
    "uncertainty_section",
    "uncertainty_table",
    "write_uncertainty",
]

#: Panels per row of the tornado figure.
_PANELS_PER_ROW = 3


def _percent(value: float | None) -> str:
    return "-" if value is None else f"{100 * value:+.2f}%"


def uncertainty_table(result: UncertaintyResult) -> tuple[list[str], list[list[str]]]:
    """Return (header, rows) of the intervals: one row per cell and scope."""
    header = ["cell", "scope", "nominal", "median", "5 %", "95 %", "same sign", "top driver"]
    body = []
    for cell, scopes in result.statistics.items():
        for scope in SCOPES:
            s = scopes.get(scope)
            if s is None:
                continue
            top = next(((f, r) for f, r in s.drivers if r is not None), None)
            driver = "-" if top is None else f"{top[0]} (ρ {top[1]:+.2f})"
            body.append(
                [
                    cell,
                    scope,
                    _percent(s.nominal),
                    _percent(s.median),
                    _percent(s.p05),
                    _percent(s.p95),
                    f"{100 * s.same_sign:.0f}%",
                    driver,
                ]
            )
    return header, body


def format_uncertainty(result: UncertaintyResult) -> str:
    """Return the intervals as a text table with its heading."""
    n = result.positions.shape[0]
    header, body = uncertainty_table(result)
    lines = text_table([header, *body], left=2)
    title = (
        f"uncertainty: {n} Latin-hypercube samples (seed {result.seed}) of "
        f"{len(result.factors)} estimated constants, {result.wall_time:.1f} s; saving against "
        f"pinv per scope (headline scope {HEADLINE_SCOPE}); same sign: share of samples "
        "with the nominal saving's sign"
    )
    failed = [f"failed: {', '.join(result.failed)}"] if result.failed else []
    return "\n".join([title, *lines, *failed])


def paper_bands(result: UncertaintyResult) -> dict[str, tuple[float, float]]:
    """Return cell id → the 5–95 % interval of its headline saving against the paper's law."""
    out = {}
    for cell, bases in result.baselines.items():
        s = (bases.get("paper") or {}).get(HEADLINE_SCOPE)
        if s is not None:
            out[cell] = (s.p05, s.p95)
    return out


def baseline_interval_rows(result: UncertaintyResult) -> tuple[list[str], list[list[str]]]:
    """Return (header, rows): each sampled cell's bus saving against each baseline."""
    header = ["cell", "against", "nominal", "median", "5 %", "95 %", "above 0"]
    body = []
    for cell, bases in result.baselines.items():
        for basis, scopes in bases.items():
            s = scopes.get(HEADLINE_SCOPE)
            if s is None:
                continue
            above = "yes" if s.p05 > 0 else "no"
            body.append([cell, basis, _percent(s.nominal), _percent(s.median),
                         _percent(s.p05), _percent(s.p95), above])  # fmt: skip
    return header, body


def format_baseline_intervals(result: UncertaintyResult, cells: int) -> str:
    """Return the 5–95 % intervals of the savings against the baselines, bus scope.

    Args:
        result: The samples (of the headline cells).
        cells: How many cells the matrix has (the heading says how many were sampled).
    """
    n = result.positions.shape[0]
    title = (
        f"intervals: {n} Latin-hypercube samples (seed {result.seed}) of "
        f"{len(result.factors)} estimated constants, of the headline cells only "
        f"({len(result.savings)} of {cells}: each path's paper-law cell, best constant-speed "
        "pinv cell and best savers); bus saving against each baseline of the same sample, "
        "5-95 %; other scopes in uncertainty.json"
    )
    header, body = baseline_interval_rows(result)
    return "\n".join([title, *text_table([header, *body], left=2)])


def baseline_intervals_section(result: UncertaintyResult, cells: int) -> Section:
    """The report's section of the intervals against the baselines."""
    header, body = baseline_interval_rows(result)
    title = format_baseline_intervals(result, cells).splitlines()[0]
    return Section("Intervals against the baselines", text=title, tables=(Table(header, body),))


def plot_tornado(result: UncertaintyResult, scope: str = HEADLINE_SCOPE) -> bytes:
    """Spearman ρ of every factor with each cell's saving in ``scope``; PNG bytes."""
    plt = pyplot()
    cells = [c for c, scopes in result.statistics.items() if scope in scopes]
    names = [f.entry for f in result.factors]
    cols = max(1, min(_PANELS_PER_ROW, len(cells)))
    rows = max(1, -(-len(cells) // cols))
    fig, axes = plt.subplots(
        rows, cols, figsize=(4.2 * cols, 0.35 * len(names) * rows + 1.2), squeeze=False
    )
    for ax, cell in zip(axes.flat, cells, strict=False):
        stats = result.statistics[cell][scope]
        values = result.savings[cell][scope]
        ok = np.isfinite(values)
        rho = {n: spearman(result.positions[ok, j], values[ok]) for j, n in enumerate(names)}
        order = sorted(names, key=lambda n: abs(rho.get(n) or 0.0))
        ax.barh(order, [rho.get(n) or 0.0 for n in order], color="tab:blue")
        ax.axvline(0.0, color="k", lw=0.6)
        ax.set_xlim(-1, 1)
        ax.set_title(
            f"{cell}\n{_percent(stats.median)} [{_percent(stats.p05)}, {_percent(stats.p95)}]",
            fontsize=8,
        )
        ax.tick_params(labelsize=7)
        ax.grid(axis="x", alpha=GRID_ALPHA)
    for ax in list(axes.flat)[len(cells) :]:
        ax.set_visible(False)
    fig.suptitle(f"What drives each saving ({scope} scope): Spearman ρ", fontsize=10)
    fig.tight_layout()
    return figure_png(fig)


def uncertainty_section(result: UncertaintyResult, tornado: bytes | None) -> Section:
    """The report's section: the intervals and the tornado plot."""
    header, body = uncertainty_table(result)
    figures = (Figure("Tornado: what drives each saving", tornado),) if tornado else ()
    return Section(
        "Uncertainty",
        text=format_uncertainty(result).splitlines()[0],
        tables=(Table(header, body),),
        figures=figures,
    )


def write_uncertainty(
    result: UncertaintyResult, folder: str | os.PathLike[str], *, plots: bool = True
) -> tuple[dict[str, FilePath], bytes | None]:
    """Write uncertainty.txt, uncertainty.json and (with ``plots``) plots/tornado.png.

    Returns:
        (file name → path, the tornado's PNG bytes or None).
    """
    out = FilePath(folder)
    files = {}
    with atomic_write(out / "uncertainty.txt") as f:
        f.write(format_uncertainty(result) + "\n")
    files["uncertainty.txt"] = out / "uncertainty.txt"
    write_json(out / "uncertainty.json", uncertainty_document(result))
    files["uncertainty.json"] = out / "uncertainty.json"
    png = None
    if plots and result.statistics:
        png = plot_tornado(result)
        with atomic_write(out / "plots" / "tornado.png", "wb") as f:
            f.write(png)
        files["plots/tornado.png"] = out / "plots" / "tornado.png"
    return files, png
