"""One self-contained HTML report: tables and PNG figures in a single file.

The figures are embedded as ``data:image/png;base64`` URIs and the style sheet
is inline, so the file opens offline, can be mailed, and needs no folder beside
it. Nothing is fetched: no scripts, fonts or links to other files.

A report is a title, a list of :class:`Section` values, each holding text,
:class:`Table` values and :class:`Figure` values, and at the end a few
metadata pairs (package versions, settings: the provenance)::

    write_report("report.html", "mmqp compare", [
        Section("Energy", tables=(Table(("cell", "E [J]"), (("ellipse", "812.3"),)),),
                figures=(Figure("energy per cell", png_bytes),)),
    ], meta={"mmqp": "0.1.0"})
"""

from __future__ import annotations

import base64
import html
import os
import time
from collections.abc import Mapping, Sequence
from dataclasses import dataclass, field
from pathlib import Path as FilePath
from typing import Any

from ..errors import ParameterError
from ..files.atomic import atomic_write

__all__ = [
    "PNG_SIGNATURE",
    "Figure",
    "Section",
    "Table",
    "render_report",
    "write_report",
]

#: The first bytes of every PNG file.
PNG_SIGNATURE = b"\x89PNG\r\n\x1a\n"

_STYLE = """
body { font-family: -apple-system, "Segoe UI", Helvetica, Arial, sans-serif; margin: 1.2em;
       color: #222; max-width: 1400px; }
.wide { max-width: 100%; overflow: auto; max-height: 80vh; border: 1px solid #ddd; }
.wide table { margin: 0; font-size: 0.7em; } .wide td { white-space: nowrap; }
.wide th, .wide td { padding: 0.12em 0.25em; }
pre.lead { font-size: 0.95em; line-height: 1.35; }
.wide th { position: sticky; top: 0; z-index: 1; }
.wide tr.groups + tr th { top: 1.9em; }
tr.mark-best td { background: #e3f4e3; font-weight: 600; } tr.mark-ref td { background: #eef2fb; }
tr.mark-any td { background: #fdf3dc; }
h1 { font-size: 1.5em; } h2 { font-size: 1.2em; margin-top: 2em; border-bottom: 1px solid #ccc; }
table { border-collapse: collapse; margin: 0.8em 0; font-size: 0.85em; }
th, td { border: 1px solid #ccc; padding: 0.25em 0.6em; }
th { background: #f2f2f2; } td.num { text-align: right; font-variant-numeric: tabular-nums; }
figure { margin: 1em 0; } figcaption { font-size: 0.85em; color: #555; }
img { max-width: 100%; height: auto; border: 1px solid #eee; }
pre { background: #f7f7f7; padding: 0.6em; overflow-x: auto; font-size: 0.8em; }
.meta td { border: none; padding: 0.1em 0.8em 0.1em 0; }
details { margin: 0.3em 0; }
"""


@dataclass(frozen=True)
class Table:
    """A table of text cells.

    Attributes:
        header: Column titles.
        rows: One sequence of cells (already formatted as text) per row.
        caption: Optional caption.
        groups: Optional (title, columns) pairs over the header, left to right, their
            columns adding up to the header's (a row of grouped headers).
        row_classes: Optional CSS class of each row (``""`` for none): ``mark-ref``,
            ``mark-best`` and ``mark-any`` are highlighted.
        scroll: Put the table in a box that scrolls within the page, its header
            sticky, instead of widening the page.
    """

    header: Sequence[str]
    rows: Sequence[Sequence[Any]]
    caption: str = ""
    groups: Sequence[tuple[str, int]] = ()
    row_classes: Sequence[str] = ()
    scroll: bool = False

    def __post_init__(self) -> None:
        if self.groups and sum(n for _, n in self.groups) != len(self.header):
            raise ParameterError(
                f"Table.groups span {sum(n for _, n in self.groups)} columns; accepted: "
                f"groups spanning the header's {len(self.header)}"
            )


@dataclass(frozen=True)
class Figure:
    """A PNG figure.

    Attributes:
        caption: Caption under the figure.
        png: The PNG file's bytes.
    """

    caption: str
    png: bytes

    def __post_init__(self) -> None:
        if not isinstance(self.png, (bytes, bytearray)) or not bytes(self.png).startswith(
            PNG_SIGNATURE
        ):
            raise ParameterError(
                f"figure {self.caption!r}: png must be the bytes of a PNG file (they start "
                f"with {PNG_SIGNATURE!r})"
            )


@dataclass(frozen=True)
class Section:
    """A titled part of the report.

    Attributes:
        title: Heading.
        text: Paragraphs (plain text; blank lines separate paragraphs).
        tables: Tables, in order.
        figures: Figures, after the tables.
        details: (summary, preformatted text) pairs shown collapsed.
        preformatted: Text shown as is (monospaced, lines kept), before the paragraphs.
    """

    title: str
    text: str = ""
    tables: Sequence[Table] = ()
    figures: Sequence[Figure] = ()
    details: Sequence[tuple[str, str]] = field(default=())
    preformatted: str = ""


def _is_number(text: str) -> bool:
    try:
        float(text.replace("%", "").replace("+", ""))
    except ValueError:
        return False
    return True


def _table(table: Table) -> str:
    out = ['<div class="wide"><table>' if table.scroll else "<table>"]
    if table.caption:
        out.append(f"<caption>{html.escape(table.caption)}</caption>")
    if table.groups:
        spans = "".join(f'<th colspan="{n}">{html.escape(title)}</th>' for title, n in table.groups)
        out.append(f'<tr class="groups">{spans}</tr>')
    out.append("<tr>" + "".join(f"<th>{html.escape(str(h))}</th>" for h in table.header) + "</tr>")
    for k, row in enumerate(table.rows):
        cells = []
        for value in row:
            text = str(value)
            cls = ' class="num"' if _is_number(text) else ""
            cells.append(f"<td{cls}>{html.escape(text)}</td>")
        mark = table.row_classes[k] if k < len(table.row_classes) else ""
        attr = f' class="{html.escape(mark)}"' if mark else ""
        out.append(f"<tr{attr}>" + "".join(cells) + "</tr>")
    out.append("</table></div>" if table.scroll else "</table>")
    return "\n".join(out)


def _figure(figure: Figure) -> str:
    data = base64.b64encode(bytes(figure.png)).decode("ascii")
    caption = html.escape(figure.caption)
    return (
        f'<figure><img alt="{caption}" src="data:image/png;base64,{data}">'
        f"<figcaption>{caption}</figcaption></figure>"
    )


def render_report(
    title: str, sections: Sequence[Section], *, meta: Mapping[str, Any] | None = None
) -> str:
    """Return the report as one HTML document (UTF-8 text, no external resources).

    Args:
        title: Page title and heading.
        sections: The sections, in order.
        meta: Key/value pairs shown at the end, under "Provenance" (e.g. package
            versions, the machine).
    """
    parts = [
        "<!DOCTYPE html>",
        '<html lang="en"><head><meta charset="utf-8">',
        f"<title>{html.escape(title)}</title>",
        f"<style>{_STYLE}</style></head><body>",
        f"<h1>{html.escape(title)}</h1>",
        f"<p>Written {html.escape(time.strftime('%Y-%m-%d %H:%M:%S'))}.</p>",
    ]
    for section in sections:
        parts.append(f"<h2>{html.escape(section.title)}</h2>")
        if section.preformatted:
            parts.append(f'<pre class="lead">{html.escape(section.preformatted)}</pre>')
        for paragraph in section.text.split("\n\n"):
            if paragraph.strip():
                parts.append(f"<p>{html.escape(paragraph.strip())}</p>")
        parts += [_table(t) for t in section.tables]
        parts += [_figure(f) for f in section.figures]
        for summary, body in section.details:
            parts.append(
                f"<details><summary>{html.escape(summary)}</summary>"
                f"<pre>{html.escape(body)}</pre></details>"
            )
    if meta:
        rows = "".join(
            f"<tr><td>{html.escape(str(k))}</td><td>{html.escape(str(v))}</td></tr>"
            for k, v in meta.items()
        )
        parts.append(f'<h2>Provenance</h2><table class="meta">{rows}</table>')
    parts.append("</body></html>")
    return "\n".join(parts) + "\n"


def write_report(
    path: str | os.PathLike[str],
    title: str,
    sections: Sequence[Section],
    *,
    meta: Mapping[str, Any] | None = None,
) -> FilePath:
    """Write :func:`render_report`'s document to ``path`` atomically; return the path."""
    path = FilePath(path)
    with atomic_write(path) as f:
        f.write(render_report(title, sections, meta=meta))
    return path
