"""A simulation's results: the Run, its columns and tick log, its files, figures and report.

The package's modules, each one idea:

* ``run`` — :class:`Run` and :class:`RunSummary`: everything one simulation logged;
* ``columns`` — the per-tick columns of a Run, defined once;
* ``ticklog`` — the per-tick log of a simulation: bounded memory, however long;
* ``io`` — saving and loading Runs, with atomic writes;
* ``plots`` — figures as PNG files or bytes (matplotlib, imported when drawn);
* ``report_html`` — one self-contained HTML report.

The names below are loaded lazily (PEP 562): ``from mmqp.results import Run``
imports :mod:`mmqp.results.run` and what it needs, nothing else.
"""

from __future__ import annotations

from typing import TYPE_CHECKING

from ..registry import lazy_face

if TYPE_CHECKING:
    from .columns import COLUMNS, CSV_COLUMNS, Column
    from .io import RUN_FORMAT, RUN_FORMAT_VERSION, load_run, save_run
    from .report_html import render_report, write_report
    from .run import Run, RunSummary, summarize
    from .ticklog import TickLog

__all__ = [
    "COLUMNS",
    "CSV_COLUMNS",
    "RUN_FORMAT",
    "RUN_FORMAT_VERSION",
    "Column",
    "Run",
    "RunSummary",
    "TickLog",
    "load_run",
    "render_report",
    "save_run",
    "summarize",
    "write_report",
]

#: Public name -> the submodule that defines it.
_SOURCES = {
    "COLUMNS": "columns",
    "CSV_COLUMNS": "columns",
    "RUN_FORMAT": "io",
    "RUN_FORMAT_VERSION": "io",
    "Column": "columns",
    "Run": "run",
    "RunSummary": "run",
    "TickLog": "ticklog",
    "load_run": "io",
    "render_report": "report_html",
    "save_run": "io",
    "summarize": "run",
    "write_report": "report_html",
}

__getattr__, __dir__ = lazy_face(__name__, _SOURCES)
