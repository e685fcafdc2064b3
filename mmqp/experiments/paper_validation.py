"""Fit and validation: the paper's figures beside mmqp's, under ``default`` and ``paper-fit``.

Each figure the paper printed is set beside mmqp's figure **in the scope that measures
the same thing**, servo-readings (:mod:`mmqp.energy.scopes`: the paper read the servos'
present-current registers), under the table's own constants (``default``) and under the
``paper-fit`` set (:mod:`mmqp.experiments.paper_fit`), with the relative error
(mmqp − paper)/paper of each. Table 1's two powers are what ``paper-fit`` was fitted to
(**fit**); Table 2's powers and experiment 2's energy per metre played no part in it
(**validation**). :func:`table1_signs` gives the sign of Table 1's saving in every scope.
"""

from __future__ import annotations

import math
from collections.abc import Mapping, Sequence
from typing import Any

from ..energy.scopes import SCOPES
from .paper import PaperResults
from .paper_rows import SCOPE_SAVINGS
from .tabular import text_table

__all__ = [
    "VALIDATION_FIGURES",
    "format_validation",
    "table1_signs",
    "validation_rows",
]

#: (table, paper's key, mmqp's key in the matching scope, what, role).
VALIDATION_FIGURES = (
    ("table1", "mean_power_W", "readings_power_W", "mean power [W]", "fit"),
    ("table2", "mean_power_W", "readings_power_W", "mean power [W]", "validation"),
    (
        "experiment2",
        "energy_per_metre_J_per_m",
        "readings_per_metre_J_per_m",
        "energy per metre [J/m]",
        "validation",
    ),
)


def _relative(ours: Any, paper: Any) -> float | None:
    if ours is None or paper is None or not math.isfinite(float(ours)) or float(paper) == 0:
        return None
    return (float(ours) - float(paper)) / float(paper)


def _by_name(results: PaperResults | None) -> Mapping[str, Any]:
    return {} if results is None else {r.name: r for r in results.experiments}


def validation_rows(
    default: PaperResults, fitted: PaperResults | None
) -> tuple[dict[str, Any], ...]:
    """Return one row per printed figure: the paper's, mmqp's under each set, the errors.

    Args:
        default: The experiments under ``default`` (or the run's own set).
        fitted: The same experiments under ``paper-fit``, or None (columns left empty).
    """
    ours, fits = _by_name(default), _by_name(fitted)
    rows = []
    for table, paper_key, our_key, what, role in VALIDATION_FIGURES:
        if table not in ours:
            continue
        result = ours[table]
        fit_rows = fits[table].rows if table in fits else (None,) * len(result.rows)
        for row, paper, fit_row in zip(result.rows, result.paper, fit_rows, strict=True):
            p = paper.get(paper_key)
            d = row.get(our_key)
            f = fit_row.get(our_key) if fit_row is not None else None
            rows.append(
                {
                    "table": table,
                    "configuration": row["configuration"],
                    "quantity": f"{what}, servo-readings",
                    "role": role,
                    "paper": p,
                    "default": d,
                    "paper_fit": f,
                    "default_error": _relative(d, p),
                    "paper_fit_error": _relative(f, p),
                }
            )
    return tuple(rows)


def table1_signs(results: PaperResults) -> dict[str, float | None]:
    """Return scope → Table 1's saving with ROC [%] (None without Table 1)."""
    table = _by_name(results).get("table1")
    if table is None:
        return dict.fromkeys(SCOPES)
    return {scope: table.rows[1].get(SCOPE_SAVINGS[scope]) for scope in SCOPES}


def _cell(value: float | None, fmt: str) -> str:
    return "-" if value is None else format(value, fmt)


def format_validation(
    rows: Sequence[Mapping[str, Any]],
    signs: Mapping[str, float | None],
    intervals: Mapping[str, tuple[float, float]] | None = None,
) -> str:
    """Return the fit/validation table and Table 1's saving per scope as text.

    Args:
        rows: :func:`validation_rows`.
        signs: :func:`table1_signs` (under the run's own set).
        intervals: Scope → (5 %, 95 %) of Table 1's saving [%], when the uncertainty ran.
    """
    header = ["table", "configuration", "role", "paper", "default", "error", "paper-fit", "error"]
    body = [
        [
            r["table"],
            r["configuration"],
            r["role"],
            _cell(r["paper"], ".2f"),
            _cell(r["default"], ".2f"),
            _cell(None if r["default_error"] is None else 100 * r["default_error"], "+.1f") + "%",
            _cell(r["paper_fit"], ".2f"),
            _cell(None if r["paper_fit_error"] is None else 100 * r["paper_fit_error"], "+.1f")
            + "%",
        ]
        for r in rows
    ]
    lines = (
        [
            "Fit and validation: the paper's figures against mmqp's in the servo-readings "
            "scope (what the paper measured); Table 1's powers were fitted, the rest were not",
            *text_table([header, *body], left=3),
            "",
        ]
        if body
        else []
    )
    lines.append("Table 1's saving with ROC in each scope (the paper: +8.76 %):")
    for scope, value in signs.items():
        band = ""
        if intervals and scope in intervals:
            low, high = intervals[scope]
            band = f", 5-95 % [{low:+.2f} %, {high:+.2f} %]"
        verdict = "-" if value is None else ("saves" if value > 0 else "spends more")
        lines.append(f"  {scope:<15} {_cell(value, '+.2f')} % ({verdict}{band})")
    return "\n".join(lines)
