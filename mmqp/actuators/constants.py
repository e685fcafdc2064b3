"""Every constant of an actuator table with its provenance: what ``mmqp params`` prints.

A constant is **sourced** (its table's ``source`` string names the datasheet, the paper
or the derivation) or **estimated** (the table's ``[estimated]`` entry gives a range
[low, high] and the reasoning; :mod:`mmqp.actuators.estimates`). :func:`parameter_rows` lists them
in file order, :func:`format_parameters` as an aligned text table (estimated ones
flagged, long texts cut), :func:`parameters_document` as JSON with the full texts.
"""

from __future__ import annotations

from dataclasses import asdict, dataclass
from typing import Any

from .table import ActuatorTable

__all__ = [
    "ESTIMATED",
    "PARAMS_FORMAT",
    "SOURCED",
    "ParameterRow",
    "format_parameters",
    "parameter_rows",
    "parameters_document",
]

#: Status of a constant a source gives.
SOURCED = "sourced"

#: Status of a constant with a stated range instead of a source.
ESTIMATED = "ESTIMATED"

#: Identifies the JSON document of :func:`parameters_document`.
PARAMS_FORMAT = "mmqp-params"

#: Longest note the text table prints before cutting it (the JSON has it whole).
_NOTE_WIDTH = 72


@dataclass(frozen=True)
class ParameterRow:
    """One constant of an actuator table.

    Attributes:
        name: Dotted name (``drive.efficiency``, ``actuators.left.k_t``).
        value: The table's value, in ``unit``.
        unit: Its unit (``-`` for a ratio).
        status: :data:`SOURCED` or :data:`ESTIMATED`.
        low: Lowest plausible value (estimated constants), else None.
        high: Highest plausible value (estimated constants), else None.
        note: The reasoning for the range (estimated) or the table's source text.
    """

    name: str
    value: float
    unit: str
    status: str
    low: float | None
    high: float | None
    note: str


def _source_of(table: ActuatorTable, name: str) -> str:
    section, _, rest = name.partition(".")
    if section == "drive":
        return table.drive_source
    if section == "platform":
        return table.platform_source
    if section == "actuators":
        return table.by_name(rest.rpartition(".")[0]).source
    return table.source


def parameter_rows(table: ActuatorTable) -> tuple[ParameterRow, ...]:
    """Return every numeric constant of ``table`` with its provenance, in file order."""
    estimates = {e.name: e for e in table.estimates}
    rows = []
    for name, (value, _, unit) in table.constants().items():
        estimate = estimates.get(name)
        if estimate is None:
            row = ParameterRow(name, value, unit, SOURCED, None, None, _source_of(table, name))
        else:
            row = ParameterRow(
                name, value, unit, ESTIMATED, estimate.low, estimate.high, estimate.reason
            )
        rows.append(row)
    return tuple(rows)


def _cut(text: str) -> str:
    text = " ".join(text.split())
    return text if len(text) <= _NOTE_WIDTH else text[: _NOTE_WIDTH - 1] + "…"


def format_parameters(rows: tuple[ParameterRow, ...], origin: str) -> str:
    """Return the rows as an aligned text table, headed by the table's file.

    Args:
        rows: :func:`parameter_rows` of the table.
        origin: The table's file, for the heading.
    """
    header = ("constant", "value", "unit", "status", "range", "source or reasoning")
    body = []
    for r in rows:
        span = "" if r.low is None else f"[{r.low:.4g}, {r.high:.4g}]"
        body.append((r.name, f"{r.value:.6g}", r.unit, r.status, span, _cut(r.note)))
    widths = [max(len(line[i]) for line in (header, *body)) for i in range(len(header) - 1)]

    def line(cells: tuple[str, ...]) -> str:
        lead = (c.ljust(w) for c, w in zip(cells[:-1], widths, strict=True))
        return "  ".join((*lead, cells[-1]))

    n_est = sum(r.status == ESTIMATED for r in rows)
    return "\n".join(
        [
            f"constants of {origin}: {len(rows)}, of which {n_est} {ESTIMATED} (a range, "
            "no source); --json gives every text in full",
            line(header),
            *(line(cells) for cells in body),
        ]
    )


def parameters_document(rows: tuple[ParameterRow, ...], origin: str) -> dict[str, Any]:
    """Return the rows as a JSON-ready document (``format``, ``table``, ``constants``)."""
    return {"format": PARAMS_FORMAT, "table": origin, "constants": [asdict(r) for r in rows]}
