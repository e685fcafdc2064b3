"""Tables as text: the aligned terminal table and the CSV text every experiment writes.

* :func:`text_table` and :func:`format_row`: columns padded to a common width,
  the first ``left`` columns aligned left and the others right, separated by
  ``gap`` spaces (or a gap per column boundary), trailing blanks removed;
* :func:`markdown_table`: a Markdown table, the first column aligned left;
* :func:`csv_text` and :func:`write_csv`: RFC 4180 text with newline line ends,
  each value by :func:`csv_value` (None empty, floats by repr so that they read
  back exactly, lists and tables as canonical JSON).
"""

from __future__ import annotations

import csv
import io
import os
from collections.abc import Iterable, Sequence
from pathlib import Path as FilePath
from typing import Any

from ..files.atomic import atomic_write
from .keys import canonical_json

__all__ = [
    "ALIGN_CENTRE",
    "ALIGN_LEFT",
    "ALIGN_RIGHT",
    "GAP",
    "RULE",
    "column_widths",
    "csv_text",
    "csv_value",
    "format_row",
    "markdown_table",
    "text_table",
    "write_csv",
]

#: Spaces between two columns of a text table.
GAP = 2

#: The character of a table's rules.
RULE = "-"

#: Alignments of :func:`format_row`'s ``align``: left, right, centred.
ALIGN_LEFT, ALIGN_RIGHT, ALIGN_CENTRE = "l", "r", "c"


def column_widths(rows: Sequence[Sequence[str]], minimum: Sequence[int] | None = None) -> list[int]:
    """Return the width of each column: its longest cell (at least ``minimum``'s entry)."""
    widths = [max(len(row[i]) for row in rows) for i in range(len(rows[0]))]
    if minimum is not None:
        widths = [max(w, m) for w, m in zip(widths, minimum, strict=True)]
    return widths


def _pad(cell: str, width: int, align: str) -> str:
    if align == ALIGN_LEFT:
        return cell.ljust(width)
    if align == ALIGN_CENTRE:
        return cell.center(width)
    return cell.rjust(width)


def format_row(
    cells: Sequence[str],
    widths: Sequence[int],
    *,
    left: int = 1,
    gaps: int | Sequence[int] = GAP,
    align: str | None = None,
) -> str:
    """Return one line: each cell padded to its width, without trailing blanks.

    Args:
        cells: The row's cells.
        widths: Each column's width.
        left: How many leading columns are aligned left (the others right).
        gaps: Spaces between columns: one count for all, or one per boundary
            (``len(cells) - 1`` counts).
        align: One letter per column, ``l`` (left), ``r`` (right) or ``c`` (centred),
            instead of ``left``.
    """
    if align is None:
        align = ALIGN_LEFT * left + ALIGN_RIGHT * (len(cells) - left)
    padded = [_pad(c, w, a) for c, w, a in zip(cells, widths, align, strict=True)]
    if isinstance(gaps, int):
        return (" " * gaps).join(padded).rstrip()
    parts = [padded[0]]
    for gap, cell in zip(gaps, padded[1:], strict=True):
        parts += [" " * gap, cell]
    return "".join(parts).rstrip()


def text_table(
    rows: Sequence[Sequence[str]], *, left: int = 1, gap: int = GAP, rule: bool = False
) -> list[str]:
    """Return the lines of an aligned table (the first row is the header).

    Args:
        rows: Header, then body rows, all of one length.
        left: How many leading columns are aligned left.
        gap: Spaces between columns.
        rule: Put a rule (a run of dashes per column) under the header.
    """
    widths = column_widths(rows)
    lines = [format_row(row, widths, left=left, gaps=gap) for row in rows]
    if rule:
        lines.insert(1, (" " * gap).join(RULE * w for w in widths))
    return lines


def markdown_table(header: Sequence[str], rows: Iterable[Sequence[str]]) -> str:
    """Return a Markdown table: the first column aligned left, the others right.

    A ``|`` in a body cell is escaped with a backslash; the header is taken as it is.
    """
    lines = [
        "| " + " | ".join(header) + " |",
        "|" + "|".join(["---"] + ["---:"] * (len(header) - 1)) + "|",
    ]
    for row in rows:
        lines.append("| " + " | ".join(c.replace("|", "\\|") for c in row) + " |")
    return "\n".join(lines)


def csv_value(value: Any) -> str:
    """Return one CSV cell: empty for None, floats by repr, lists and dicts as canonical JSON."""
    if value is None:
        return ""
    if isinstance(value, float):
        return float.__repr__(value)
    if isinstance(value, (list, tuple, dict)):
        return canonical_json(value)
    return str(value)


def csv_text(header: Sequence[str], rows: Iterable[Sequence[Any]]) -> str:
    """Return a CSV document: the header, then one line per row (values by :func:`csv_value`)."""
    buffer = io.StringIO()
    writer = csv.writer(buffer, lineterminator="\n")
    writer.writerow(header)
    for row in rows:
        writer.writerow([csv_value(v) for v in row])
    return buffer.getvalue()


def write_csv(
    path: str | os.PathLike[str], header: Sequence[str], rows: Iterable[Sequence[Any]]
) -> FilePath:
    """Write :func:`csv_text` to ``path`` atomically; return the path."""
    text = csv_text(header, rows)
    with atomic_write(path) as f:
        f.write(text)
    return FilePath(path)
