"""How report.html shows the comparison matrix: grouped headers and highlighted rows.

The wide table's columns are grouped under one header each (:data:`HEADER_GROUPS`:
the energy, the saving against the paper's law in every scope, the same against the
best constant-speed pinv cell, against pinv, the tracking error), so that the scopes'
``servos``, ``motion`` and ``readings`` read under their baseline; the rows the table
marks (:data:`~mmqp.experiments.compare_verdict.MARKS`) get a class that
:mod:`mmqp.results.report_html` highlights (:data:`MARK_CLASSES`).
"""

from __future__ import annotations

from collections.abc import Mapping, Sequence
from types import MappingProxyType

__all__ = ["HEADER_GROUPS", "MARK_CLASSES", "header_groups"]

#: Mark → the report's row class.
MARK_CLASSES: Mapping[str, str] = MappingProxyType(
    {"=": "mark-ref", "*": "mark-best", "+": "mark-any"}
)

#: Grouped headers of the wide table: (title, the metric keys it spans).
HEADER_GROUPS = (
    ("energy", ("energy", "energy_per_metre", "bound:bus")),
    ("saving vs the paper law", ("paper:bus", "paper:servos", "paper:motion",
                                   "paper:servo-readings")),
    ("saving vs best constant pinv", ("constant:bus", "constant:servos",
                                                "constant:motion", "constant:servo-readings")),
    ("vs pinv", ("saving",)),
    ("tracking error", ("rms_error", "max_error")),
)  # fmt: skip


def header_groups(labels: int, keys: Sequence[str]) -> list[tuple[str, int]]:
    """Return (title, columns) over a table: ``cell`` over the labels, then runs of keys.

    Args:
        labels: How many label columns lead the table.
        keys: The metric key of each further column; neighbours in one group of
            :data:`HEADER_GROUPS` share its title, the others have none ("").
    """
    titles = {key: title for title, group in HEADER_GROUPS for key in group}
    out: list[tuple[str, int]] = [("cell", labels)]
    for key in keys:
        title = titles.get(key, "")
        if title and out[-1][0] == title:
            out[-1] = (title, out[-1][1] + 1)
        else:
            out.append((title, 1))
    return out
